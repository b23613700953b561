# Copyright 2026 The pickplace_ros Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The conventional Lloyd-Hayward corner blend ("normal" and "special").

Corner p (D,), unit incoming direction e1 (D,), unit outgoing direction e2
(D,), equal track speed v (m/s) in and out.  The unblended constant-velocity
motions through the corner, passing p at time t_c, are::

    x1(t) = p + e1 * v * (t - t_c)        x2(t) = p + e2 * v * (t - t_c)

and the blend replaces them on a window around t_c by::

    x(t) = x1(t) + alpha(s) * (x2(t) - x1(t)),   alpha(s) = 10 s^3 - 15 s^4 + 6 s^5

with s running from 0 to 1 over the window.  alpha and its first two
derivatives are 0 at s = 0 and (1, 0, 0) at s = 1, so the blend joins x1 and
x2 with continuous position, velocity and acceleration (C2); x1 and x2 are
straight lines, so x is a polynomial of degree 6 in time.  Because
``x - p = v (t - t_c) ((1 - alpha) e1 + alpha e2)`` and a convex combination of
unit vectors has norm <= 1, the blend never leaves the ball of radius
``v * max|t - t_c|`` around p.

The window is ``[t_c - c_halt * T, t_c + c_start * T]`` with ``T = eps / v``:
the incoming motion is halted ``c_halt * eps`` before p and the outgoing one
started ``c_start * eps`` after p (see :func:`blend_extent`); the blend stays
inside the sphere of radius eps around p.

``variant="normal"``: c_halt = c_start = 1.  The window is
``[t_c - T, t_c + T]``, duration 2T; the blend runs from ``p - e1 eps`` to
``p + e2 eps`` and passes through p at its midpoint.

``variant="special"``: c_halt = 1, c_start = 0.  The window is
``[t_c - T, t_c]``, duration T; the blend leaves the incoming segment at
``p - e1 eps`` (velocity ``v e1``, acceleration 0) and arrives exactly at the
waypoint p with velocity ``v e2`` and acceleration 0, coming in along the
backward extension of the outgoing segment, which then starts at p.  The
waypoint is reached exactly without stopping there.

Reading of the seed (report 000).  Appendix D and its Fig. D.6 are lost from
the extraction; two sentences of chapter 4 ("Check user inputs") survive:
"In case normal the blend function of Lloyd and Hayward is used, with both
the start component and the halt component are [digit lost], see Fig. D.6"
and "In case special also the blend function of Lloyd and Hayward is used,
but now the value of the start component is zero and the value of the halt
component is one".  Both cases use the same blend function and differ only
in two components valued 0 or 1.  This module reads them as the two halves
of the blend window in units of the blend radius: the "halt component" is
how far before p the incoming path is halted (left), the "start component"
how far after p the outgoing path is started (joined).  The lost digit of
"normal" is then 1: the symmetric blend the conventional planner uses.  Two
further fragments fit this reading: the incoming intersection point "p a,lh
[...] of Lloyd and Hayward, is always located at the edge of the predefined
sphere" (chapter 4; true for both variants here, as the halt component is 1
in both), and the flowchart of chapter 4 compares "eps a > eps b" (epsilon in
the seed) only under "Blendcase: norm / spec?", so the two distances can
differ.  Rejected
readings: (a) weights of the acceleration compensation term
``-kappa beta(s) 2T (c_start v e2 - c_halt v e1)`` of seed 001 eqs. 20-23
(kappa "controls the amount of acceleration compensation"): compensating
only the halting path adds motion along e1 even on a straight line, so the
blend would not keep constant speed through a colinear corner; (b) start /
halt speeds (a blend from or to rest): the blend has one speed v in and
out, and the seed says the Lloyd-Hayward blend "does not allow any track
velocity [change] in the blend".

Speed limit (seed 001 eqs. 24-29, re-derived).  With ``sigma = (t - t_start)
/ T``, ``x - p = eps * q(sigma)`` where q depends only on e1, e2 and the
variant.  Hence per axis i the velocity is ``v * q_i'``, the acceleration
``v^2 / eps * q_i''`` and the jerk ``v^3 / eps^2 * q_i'''``; with V_i, A_i, J_i
the peak magnitudes of those derivatives (:func:`normalized_peaks`) the
largest admissible speed is ``min_i(vmax_i / V_i, sqrt(amax_i eps / A_i),
cbrt(jmax_i eps^2 / J_i))`` (:func:`max_blend_speed`).  Closed forms, for
reference: "normal" has ``A_i = 15/8 |e2_i - e1_i|`` (at the midpoint) and
``J_i = 15/2 |e2_i - e1_i|`` (at both ends); "special" has ``A_i = 4.6218...
|e2_i - e1_i|`` (at sigma = (9 + sqrt 33) / 24) and ``J_i = 60 |e2_i - e1_i|``
(at sigma = 0, the start): for one eps, "special" needs 2.46 times the
acceleration and 8 times the jerk of "normal" at the same speed, so it is the
slower blend.  V_i has no simple form and can exceed ``max(|e1_i|, |e2_i|)``
(up to 1.35 for "normal", 2.56 for "special" near a reversal).
"""

import functools
import math

import numpy as np

from . import rowwise
from .tolerances import ROOT_IMAG_PRECISION, UNIT_PRECISION

# (c_halt, c_start) per variant, in units of the blend radius eps: how far
# before p the blend leaves the incoming segment and after p it joins the outgoing one.
_COMPONENTS = {'normal': (1.0, 1.0), 'special': (1.0, 0.0)}

# Roots whose imaginary part is below ROOT_IMAG_PRECISION are treated as real candidates;
# a spurious candidate inside the interval only evaluates the polynomial at
# one more admissible point, so being generous here cannot overstate a peak.

_ALPHA = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])


def _components(variant):
    """Return (c_halt, c_start) for a variant name; raise ValueError if unknown."""
    try:
        return _COMPONENTS[variant]
    except (KeyError, TypeError):
        raise ValueError(f'unknown Lloyd-Hayward variant {variant!r}; '
                         f'expected one of {", ".join(_COMPONENTS)}') from None


def _unit(e, name):
    """Return e as a float vector (D,); raise ValueError unless finite with |e| = 1."""
    e = np.asarray(e, dtype=float)
    if e.ndim != 1 or e.size == 0:
        raise ValueError(f'{name} must be a non-empty vector, got shape {e.shape}')
    if not np.all(np.isfinite(e)):
        raise ValueError(f'{name} must be finite, got {e}')
    if abs(np.linalg.norm(e) - 1.0) > UNIT_PRECISION:
        raise ValueError(f'{name} must be a unit vector, got norm {np.linalg.norm(e)!r}')
    return e


def _directions(e1, e2):
    """Check both directions; return them as float vectors (D,)."""
    e1 = _unit(e1, 'e1')
    e2 = _unit(e2, 'e2')
    if e1.shape != e2.shape:
        raise ValueError(f'e1 and e2 differ in dimension: {e1.shape} vs {e2.shape}')
    return e1, e2


def _shape(variant):
    """
    Return (width, lin, shape) of the blend with v = 1, eps = 1, for every axis.

    ``x - p = sum_k q[k] * sigma**k`` for sigma in [0, width] (width =
    c_halt + c_start, dimensionless; the blend lasts width * eps / v) with q
    (7, D) = lin (2,) times e1 on its first two rows plus shape (7,) times
    e2 - e1: every axis is one fixed polynomial scaled and shifted, so the
    peaks are found once per variant rather than per corner and axis.
    """
    c_halt, c_start = _components(variant)
    width = c_halt + c_start
    # alpha(sigma / width), ascending coefficients in sigma.
    alpha = _ALPHA / width ** np.arange(_ALPHA.size)
    # sigma - c_halt is v (t - t_c) / eps, the signed distance travelled past p.
    lin = np.array([-c_halt, 1.0])
    return width, lin, np.convolve(lin, alpha)


class BlendPieces:
    """
    C Lloyd-Hayward blends as polynomial pieces, their coefficients built when asked for.

    p, e1 (C, D) the corners and incoming directions, d = e2 - e1 (C, D),
    eps (C,) the radii and time_unit (C,) eps / v (s); variant the blend's.
    :meth:`coeffs` gives what :func:`coefficients_many` gives for those
    blends, by the same operations (so the same bits): a plan builds the
    (C, 7, D) coefficients only for the blends it samples.
    """

    __slots__ = ('p', 'e1', 'd', 'eps', 'time_unit', 'variant')

    def __init__(self, p, e1, d, eps, time_unit, variant):
        self.p, self.e1, self.d = p, e1, d
        self.eps, self.time_unit, self.variant = eps, time_unit, variant

    def __len__(self):
        """Return C, the number of blends (one piece each)."""
        return self.eps.size

    @property
    def dim(self):
        """Return the number of axes D."""
        return self.p.shape[1]

    def coeffs(self, which):
        """Return the coefficients (K, 7, D) of blends which (K,) int (tau^0 .. tau^6, s)."""
        _, lin, shape = _shape(self.variant)
        e1 = self.e1[which]
        q = np.zeros((e1.shape[0], 7, e1.shape[1]))
        q[:, :2] += lin[None, :, None] * e1[:, None, :]
        # Written on (e2 - e1) so a straight line gives exactly zero acceleration.
        q += shape[None, :, None] * self.d[which][:, None, :]
        time_unit = self.time_unit[which]
        coeffs = (self.eps[which][:, None, None] * q
                  / time_unit[:, None, None] ** np.arange(7)[None, :, None])
        coeffs[:, 0] += self.p[which]
        return coeffs


def _critical_values(c, width):
    """
    Return c (ascending coefficients) at its critical points in [0, width].

    Those are the end points and the real roots of c' inside (np.roots): the
    extrema of ``a + b c`` over [0, width], for any constants a, b, are
    among these values.
    """
    candidates = [0.0, width]
    d = np.polynomial.polynomial.polyder(c)
    if np.any(d != 0.0):
        roots = np.roots(d[::-1])
        real = roots.real[np.abs(roots.imag) <= ROOT_IMAG_PRECISION * (1.0 + np.abs(roots.real))]
        candidates.extend(np.clip(real, 0.0, width))
    return np.polynomial.polynomial.polyval(np.array(candidates), c)


@functools.lru_cache(maxsize=None)
def _shape_peaks(variant):
    """
    Return (rate (K,), acc, jerk) of the shape of a variant (see :func:`_shape`).

    Axis i's normalised velocity is ``e1_i + (e2_i - e1_i) s1``, its
    acceleration and jerk ``(e2_i - e1_i)`` times s2 and s3 (s1, s2, s3 the
    shape's first three derivatives): so the largest |velocity_i| is at one
    of the K critical points of s1 (rate holds s1 there), and the
    acceleration and jerk peaks are ``|e2_i - e1_i|`` times acc = max |s2|
    and jerk = max |s3|.
    """
    width, _, shape = _shape(variant)
    pder = np.polynomial.polynomial.polyder
    rate = _critical_values(pder(shape), width)
    acc = float(np.max(np.abs(_critical_values(pder(shape, 2), width))))
    jerk = float(np.max(np.abs(_critical_values(pder(shape, 3), width))))
    return rate, acc, jerk


def peaks_many(e1, e2, variant='normal'):
    """
    Return per-axis peaks (V, A, J), each (C, D), of C blends with v = 1 m/s, eps = 1 m.

    e1, e2: (C, D) unit directions, not checked (the planner's own); see
    :func:`normalized_peaks`.
    """
    rate, acc, jerk = _shape_peaks(variant)
    d = e2 - e1
    # |.| >= +0, no NaN: the largest in any order (rowwise).
    vel = rowwise.maxima(np.abs(e1[:, :, None] + d[:, :, None] * rate))
    size = np.abs(d)
    return vel, size * acc, size * jerk


def blend_extent(eps, variant='normal'):
    """
    Return (d_in, d_out), the lengths in m the blend takes from the segments.

    eps: blend radius in m (>= 0).  The blend starts d_in before the corner on
    the incoming segment and ends d_out after it on the outgoing one:
    (eps, eps) for "normal", (eps, 0) for "special".
    """
    c_halt, c_start = _components(variant)
    eps = float(eps)
    if not math.isfinite(eps) or eps < 0.0:
        raise ValueError(f'eps must be finite and >= 0, got {eps!r}')
    return c_halt * eps, c_start * eps


def blend_coefficients(p, e1, e2, v, eps, variant='normal'):
    """
    Return (duration, coeffs) of the blend polynomial.

    p: corner (D,) in m; e1, e2: unit incoming / outgoing directions (D,);
    v: track speed in m/s (> 0), the same in and out; eps: blend radius in m
    (> 0); variant: "normal" or "special" (see the module docstring).
    duration in s (2 eps / v for "normal", eps / v for "special"); coeffs
    (7, D) with ``x(tau) = sum_k coeffs[k] * tau**k`` (m, tau in s) for tau in
    [0, duration].  x starts at ``p - e1 d_in`` with velocity ``v e1`` and ends
    at ``p + e2 d_out`` with velocity ``v e2``, acceleration 0 at both ends,
    (d_in, d_out) = :func:`blend_extent`.
    """
    p = np.asarray(p, dtype=float)
    e1, e2 = _directions(e1, e2)
    if p.shape != e1.shape or not np.all(np.isfinite(p)):
        raise ValueError(f'p must be a finite vector of shape {e1.shape}, got {p}')
    v = float(v)
    eps = float(eps)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f'v must be finite and > 0, got {v!r}')
    if not (math.isfinite(eps) and eps > 0.0):
        raise ValueError(f'eps must be finite and > 0, got {eps!r}')
    durations, coeffs = coefficients_many(p[None], e1[None], e2[None], np.array([v]),
                                          np.array([eps]), variant)
    return float(durations[0]), coeffs[0]


def coefficients_many(p, e1, e2, v, eps, variant='normal'):
    """
    Vectorised :func:`blend_coefficients` of C blends, inputs not checked.

    p, e1, e2: (C, D); v, eps: (C,) > 0.  Returns (durations (C,) s, coeffs
    (C, 7, D)).
    """
    durations, pieces = blend_pieces_many(p, e1, e2, v, eps, variant)
    return durations, pieces.coeffs(np.arange(len(pieces)))


def blend_pieces_many(p, e1, e2, v, eps, variant='normal'):
    """Return (durations (C,) s, :class:`BlendPieces`): coefficients_many's, built when asked."""
    p, e1, e2, v, eps = (np.asarray(x, dtype=float) for x in (p, e1, e2, v, eps))
    width = _shape(variant)[0]
    time_unit = eps / v
    return width * time_unit, BlendPieces(p, e1, e2 - e1, eps, time_unit, variant)


def normalized_peaks(e1, e2, variant='normal'):
    """
    Return per-axis peaks (V, A, J) of the blend with v = 1 m/s, eps = 1 m.

    e1, e2: unit directions (D,).  V, A, J: arrays (D,) of the largest
    |velocity| (m/s), |acceleration| (m/s^2) and |jerk| (m/s^3) on each axis
    over the whole blend, computed exactly: extrema of each derivative
    polynomial at the real roots of the next derivative in the window and at
    its end points.  For speed v and radius eps the peaks are ``v V``,
    ``v^2 / eps A`` and ``v^3 / eps^2 J``.
    """
    e1, e2 = _directions(e1, e2)
    _components(variant)
    vel, acc, jerk = peaks_many(e1[None], e2[None], variant)
    return vel[0], acc[0], jerk[0]


def _per_axis(value, dim, name):
    """Broadcast a limit to (D,); raise ValueError unless every entry is > 0."""
    arr = np.broadcast_to(np.asarray(value, dtype=float), (dim,))
    if np.any(np.isnan(arr)) or np.any(arr <= 0.0):
        raise ValueError(f'{name} must be > 0 on every axis, got {arr}')
    return arr


def max_blend_speed(e1, e2, eps, vmax, amax, jmax, variant='normal'):
    """
    Return the largest track speed in m/s at which the blend obeys every limit.

    e1, e2: unit directions (D,); eps: blend radius in m (>= 0); vmax, amax,
    jmax: per-axis limits (D,) or scalars in m/s, m/s^2, m/s^3 (> 0, inf
    allowed).  The result v satisfies, on every axis i and over the whole
    blend, |velocity_i| <= vmax_i, |acceleration_i| <= amax_i and
    |jerk_i| <= jmax_i, and one of them holds with equality (inf if every
    limit that could bind is inf).  eps == 0
    returns 0.0 (no blend: the caller stops at the waypoint); colinear
    e1 == e2 returns the straight-line track limit min_i vmax_i / |e1_i|.
    """
    e1, e2 = _directions(e1, e2)
    eps = float(eps)
    if not math.isfinite(eps) or eps < 0.0:
        raise ValueError(f'eps must be finite and >= 0, got {eps!r}')
    _components(variant)
    dim = e1.size
    vmax = _per_axis(vmax, dim, 'vmax')
    amax = _per_axis(amax, dim, 'amax')
    jmax = _per_axis(jmax, dim, 'jmax')
    return float(max_blend_speeds(e1[None], e2[None], np.array([eps]), vmax[None], amax[None],
                                  jmax[None], variant)[0])


def max_blend_speeds(e1, e2, eps, vmax, amax, jmax, variant='normal'):
    """
    Vectorised :func:`max_blend_speed` of C corners, inputs not checked.

    e1, e2: (C, D) unit directions; eps: (C,) blend radii in m (>= 0);
    vmax, amax, jmax: (C, D) per-axis limits.  Returns (C,) speeds in m/s,
    0 where eps is 0.
    """
    vel, acc, jerk = peaks_many(e1, e2, variant)
    radius = eps[:, None]
    # A zero peak sets no bound; a subnormal one a bound that overflows to inf.
    with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
        bounds = np.minimum(np.minimum(vmax / vel, np.sqrt(amax * radius / acc)),
                            np.cbrt(jmax * radius * radius / jerk))
    # Positive or inf where eps > 0 (the rows kept): the least in any order (rowwise).
    return np.where(eps > 0.0, rowwise.minima(bounds), 0.0)
