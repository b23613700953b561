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
Quaternions, rotation vectors and the SO(3) left Jacobian, vectorised.

Conventions: quaternions are arrays (..., 4) ordered (x, y, z, w), Hamilton
product, active rotations (geometry_msgs/Quaternion).  A rotation vector r
(..., 3) in rad is the axis times the angle.  Perturbations are in the world
frame: the orientation near a reference q_m is ``q = exp(r) * q_m``.

Shortest arc: :func:`log` returns the angle in [0, pi].  q and -q are the same
orientation; log uses the sign with w > 0.  For a half turn both signs are
equally short (a rotation by +pi about an axis is one by -pi about it); the
choice, made whenever ``|w| <=`` :data:`HALF_TURN_PRECISION` (within about
2e-12 rad of 180 degrees, so that rounding in the input cannot flip it), is
the sign that makes the first of (x, y, z) whose magnitude exceeds that
tolerance positive (:func:`canonical`): the turn is by +pi about the axis
whose first clear component is positive, e.g. +pi about +z for the
quaternions (0, 0, +-1, 0).  Near a half turn the angle may exceed pi by at
most 2 * HALF_TURN_PRECISION.  q and -q always give the same rotation
vector, bit for bit.

Angular rates.  With ``rho(t)`` a rotation vector and ``q = exp(rho) * q_m``
the world-frame angular velocity is ``omega = J_l(rho) rho'`` where::

    J_l(rho) u = u + A(s) rho x u + B(s) rho x (rho x u),   s = |rho|^2
    A = (1 - cos t) / t^2,   B = (t - sin t) / t^3,          t = |rho|

:func:`angular_rates` differentiates this twice more (angular acceleration
and jerk).  A and B and their first two derivatives in s are entire
functions of s; near 0 (t <= 4) they are evaluated from their power series,
which has no cancellation there, and from the closed forms beyond.
"""

import math

import numpy as np

from . import rowwise
from .errors import as_float_array, PlanningError
from .tolerances import HALF_TURN_PRECISION, MIN_QUATERNION_NORM
#: Rotation angles (rad) up to which the Jacobian coefficients use their power series.
SERIES_ANGLE = 4.0
_SERIES_TERMS = 30

# Power series in s = t^2: A(s) = sum_k (-1)^k s^k / (2k+2)!, B(s) = sum_k (-1)^k s^k / (2k+3)!.
_K = np.arange(_SERIES_TERMS, dtype=float)
_A_SERIES = np.array([(-1.0) ** k / math.factorial(2 * k + 2) for k in range(_SERIES_TERMS)])
_B_SERIES = np.array([(-1.0) ** k / math.factorial(2 * k + 3) for k in range(_SERIES_TERMS)])
# The series of A, dA/ds, d2A/ds2 and of B, dB/ds, d2B/ds2 (coefficients of s^0, s^1, ...).
_SERIES = tuple((c, _K[1:] * c[1:], _K[2:] * (_K[2:] - 1.0) * c[2:])
                for c in (_A_SERIES, _B_SERIES))

#: Values at 0 of A, B and of |dA/ds|, |dB/ds|, |d2A/ds2|, |d2B/ds2|.  Their
#: magnitudes decrease on [0, pi] (test_rotation checks), so these bound them there.
A0, B0 = 1.0 / 2.0, 1.0 / 6.0
AS0, BS0 = 1.0 / 24.0, 1.0 / 120.0
ASS0, BSS0 = 2.0 / 720.0, 2.0 / 5040.0


def normalize(quaternions, what='waypoint'):
    """
    Return unit quaternions (N, 4) x, y, z, w; the sign is kept.

    quaternions: (N, 4) or (4,).  Raises PlanningError naming the entry
    (``what`` and its index) when one is not finite or has a norm below
    :data:`MIN_QUATERNION_NORM`.
    """
    q = as_float_array(quaternions, 'quaternions', '(N, 4)')
    if q.ndim == 1:
        q = q[None]
    if q.ndim != 2 or q.shape[1] != 4:
        raise PlanningError(f'quaternions must have shape (N, 4) as x, y, z, w, got {q.shape}')
    finite = np.isfinite(q).all(axis=1)
    with np.errstate(invalid='ignore', over='ignore'):
        norms = rowwise.norms(q)
    # Checked all at once (10,000 poses a plan), reported for the first bad one.
    bad = np.flatnonzero(~finite | ~(norms >= MIN_QUATERNION_NORM))
    if bad.size:
        i = int(bad[0])
        row = q[i]
        if not finite[i]:
            raise PlanningError(f'{what} {i}: quaternion (x, y, z, w) = {tuple(row.tolist())} '
                                'is not finite', index=i, value=row.tolist())
        norm = float(np.linalg.norm(row))
        raise PlanningError(f'{what} {i}: quaternion (x, y, z, w) = {tuple(row.tolist())} '
                            f'has norm {norm:g}, not a rotation', index=i, value=row.tolist())
    return q / norms[:, None]


def multiply(q1, q2):
    """Return the Hamilton products q1 * q2, shapes (..., 4) broadcast."""
    q1 = np.asarray(q1, dtype=float)
    q2 = np.asarray(q2, dtype=float)
    x1, y1, z1, w1 = (q1[..., k] for k in range(4))
    x2, y2, z2, w2 = (q2[..., k] for k in range(4))
    out = np.empty(np.broadcast_shapes(q1.shape, q2.shape))
    # w1 v2 + w2 v1 + v1 x v2 and w1 w2 - v1 . v2 by component, in the order (and so with
    # the bits) of the vector form with np.cross and np.sum, without its per-row loops.
    out[..., 0] = (w1 * x2 + w2 * x1) + (y1 * z2 - z1 * y2)
    out[..., 1] = (w1 * y2 + w2 * y1) + (z1 * x2 - x1 * z2)
    out[..., 2] = (w1 * z2 + w2 * z1) + (x1 * y2 - y1 * x2)
    out[..., 3] = w1 * w2 - (((0.0 + x1 * x2) + y1 * y2) + z1 * z2)
    return out


def conjugate(q):
    """Return the conjugates (..., 4): the inverse rotations of unit quaternions."""
    out = np.array(q, dtype=float)
    out[..., :3] *= -1.0
    return out


def hemisphere_sign(q):
    """
    Return +1.0 or -1.0 (...,): the sign that makes q canonical.

    Canonical: w > HALF_TURN_PRECISION, or |w| <= HALF_TURN_PRECISION (a
    half turn) and the first of (x, y, z) with a magnitude above it positive
    (see the module docstring).  Symmetric: the sign of -q is minus that of q.
    """
    q = np.asarray(q, dtype=float)
    x, y, z, w = (q[..., k] for k in range(4))
    # The first component clear of the tolerance (x if none is).
    lead = np.where(np.abs(x) > HALF_TURN_PRECISION, x,
                    np.where(np.abs(y) > HALF_TURN_PRECISION, y,
                             np.where(np.abs(z) > HALF_TURN_PRECISION, z, x)))
    sign = np.where(w > 0.0, 1.0, -1.0)
    half = np.abs(w) <= HALF_TURN_PRECISION
    return np.where(half, np.where(lead >= 0.0, 1.0, -1.0), sign)


def canonical(q):
    """Return q (..., 4) with the canonical sign (see :func:`hemisphere_sign`)."""
    q = np.asarray(q, dtype=float)
    return q * hemisphere_sign(q)[..., None]


def exp(r):
    """Return the unit quaternions (..., 4) of rotation vectors r (..., 3) in rad."""
    r = np.asarray(r, dtype=float)
    t = rowwise.norms(r)[..., None]
    # sin(t / 2) / t without the 0 / 0 at t = 0: np.sinc(x) = sin(pi x) / (pi x).
    half_sinc = 0.5 * np.sinc(t / (2.0 * np.pi))
    return np.concatenate([half_sinc * r, np.cos(0.5 * t)], axis=-1)


def log(q):
    """
    Return the rotation vectors (..., 3) in rad of unit quaternions q (..., 4).

    The shortest arc: angle in [0, pi], the sign of q chosen by
    :func:`canonical` (q and -q give the same result).
    """
    return log_canonical(canonical(q))


def log_canonical(q):
    """Return :func:`log` of quaternions q (..., 4) already of the canonical sign."""
    q = np.asarray(q, dtype=float)
    vec = q[..., :3]
    n = rowwise.norms(vec)[..., None]
    w = q[..., 3:]
    with np.errstate(invalid='ignore', divide='ignore'):
        # 2 atan2(n, w) / n is accurate for small n; its limit at n = 0 is 2 / w.
        factor = np.where(n > 0.0, 2.0 * np.arctan2(n, w) / np.where(n > 0.0, n, 1.0),
                          2.0 / np.where(w > 0.0, w, 1.0))
    return factor * vec


def angle_between(q1, q2):
    """Return the rotation angles (...,) in [0, pi] rad between orientations q1 and q2."""
    d = multiply(q1, conjugate(q2))
    return 2.0 * np.arctan2(rowwise.norms(d[..., :3]), np.abs(d[..., 3]))


def jacobian_coefficients(s, derivatives=True):
    """
    Return (A, dA/ds, d2A/ds2, B, dB/ds, d2B/ds2) at s = |rho|^2 (any shape).

    A = (1 - cos t) / t^2 and B = (t - sin t) / t^3 with t = sqrt(s); power
    series for t <= :data:`SERIES_ANGLE`, closed forms beyond.  derivatives
    False: the derivatives are not computed (None in their places).
    """
    s = np.asarray(s, dtype=float)
    small = s <= SERIES_ANGLE ** 2
    wanted = (0, 1, 2, 3, 4, 5) if derivatives else (0, 3)
    out = [np.empty_like(s) if i in wanted else None for i in range(6)]
    if small.any():
        x = s[small]
        for base, series in zip((0, 3), _SERIES):
            for i in range(3 if derivatives else 1):
                out[base + i][small] = _polynomial(series[i], x)
    big = ~small
    if big.any():
        t = np.sqrt(s[big])
        c, sn = np.cos(t), np.sin(t)
        # f(t) = A, g(t) = B and their t-derivatives; d/ds = d/dt / (2 t).
        f = (1.0 - c) / t ** 2
        f1 = sn / t ** 2 - 2.0 * (1.0 - c) / t ** 3
        f2 = c / t ** 2 - 4.0 * sn / t ** 3 + 6.0 * (1.0 - c) / t ** 4
        g = (t - sn) / t ** 3
        g1 = (1.0 - c) / t ** 3 - 3.0 * (t - sn) / t ** 4
        g2 = sn / t ** 3 - 6.0 * (1.0 - c) / t ** 4 + 12.0 * (t - sn) / t ** 5
        for base, h, h1, h2 in ((0, f, f1, f2), (3, g, g1, g2)):
            out[base][big] = h
            if derivatives:
                out[base + 1][big] = h1 / (2.0 * t)
                out[base + 2][big] = (t * h2 - h1) / (4.0 * t ** 3)
    return tuple(out)


def _polynomial(coeffs, x):
    """
    Return sum_k coeffs[k] x^k (Horner) for x (N,).

    One multiply-add over N per term, where a table of powers x^k (N, 30)
    cost 5 times as much (pow per element, then matrix products).
    """
    out = np.full_like(x, coeffs[-1])
    for c in coeffs[-2::-1]:
        out *= x
        out += c
    return out


def left_jacobian(r):
    """Return J_l(r) (..., 3, 3) for rotation vectors r (..., 3): omega = J_l(r) r'."""
    r = np.asarray(r, dtype=float)
    a, _, _, b, _, _ = jacobian_coefficients(rowwise.sums(r * r), derivatives=False)
    k = np.zeros(r.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -r[..., 2], r[..., 1], -r[..., 0]
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = r[..., 2], -r[..., 1], r[..., 0]
    eye = np.broadcast_to(np.eye(3), k.shape)
    return eye + a[..., None, None] * k + b[..., None, None] * (k @ k)


def angular_rates(rho, rho_d, rho_dd, rho_ddd):
    """
    Return the world-frame angular velocity, acceleration and jerk (K, 3).

    rho: (K, 3) rotation vectors (rad) with ``q = exp(rho) * q_m``; rho_d,
    rho_dd, rho_ddd: their first three time derivatives (rad/s, rad/s^2,
    rad/s^3).  Results in rad/s, rad/s^2, rad/s^3: the exact derivatives of
    ``omega = J_l(rho) rho_d`` (see the module docstring).
    """
    rho, r1, r2, r3 = (np.asarray(x, dtype=float) for x in (rho, rho_d, rho_dd, rho_ddd))
    s = rowwise.sums(rho * rho)
    g = rowwise.sums(rho * r1)                         # s' / 2
    g1 = rowwise.sums(r1 * r1) + rowwise.sums(rho * r2)  # s'' / 2
    a, a_s, a_ss, b, b_s, b_ss = jacobian_coefficients(s)
    da = 2.0 * g * a_s
    dda = 4.0 * g * g * a_ss + 2.0 * g1 * a_s
    db = 2.0 * g * b_s
    ddb = 4.0 * g * g * b_ss + 2.0 * g1 * b_s
    c1 = rowwise.cross(rho, r1)
    c1d = rowwise.cross(rho, r2)
    c1dd = rowwise.cross(r1, r2) + rowwise.cross(rho, r3)
    c2 = rowwise.cross(rho, c1)
    c2d = rowwise.cross(r1, c1) + rowwise.cross(rho, c1d)
    c2dd = rowwise.cross(r2, c1) + 2.0 * rowwise.cross(r1, c1d) + rowwise.cross(rho, c1dd)

    def col(x):
        return x[..., None]

    omega = r1 + col(a) * c1 + col(b) * c2
    omega_d = r2 + col(da) * c1 + col(a) * c1d + col(db) * c2 + col(b) * c2d
    omega_dd = (r3 + col(dda) * c1 + 2.0 * col(da) * c1d + col(a) * c1dd
                + col(ddb) * c2 + 2.0 * col(db) * c2d + col(b) * c2dd)
    return omega, omega_d, omega_dd
