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
The path brake's path speed in time: quintic Hermite pieces between knots, a tail to rest.

The LP of :mod:`.path_brake` gives the path speed s = sqrt(b) and its rates
at its knots (s of plan time); here it becomes pieces in time.  Per
interval, the quintic Hermite of (s, s', s'') at its knots whose integral is
the interval's sigma length (:func:`hermite_piece`), so every knot is met.
Near rest b vanishes like d^(4/3) (d the distance to go) and no chain of
quadratics has a finite time to rest with zero acceleration, so the last
part is a time-domain tail: from the last knot where s is still above
TAIL_SPEED, s brakes to 0 by the 1-D time-optimal jerk-limited profile of
:func:`.braking.axis_brakes` (s as the velocity, s' the acceleration) under
a share TAIL_SHARE of the path direction's acceleration and jerk limits.
That share ignores the terms x''' s^3 and 3 x'' s s', sound where the tail
starts slow; where the LP's s falls to 0 within a knot or two the tail
starts at s ~ 0.8, so there a tail whose limits bound every term
(:func:`_bounded_tail`) is tried from the knot that rests first.

The lp argument of these functions is a :class:`.path_brake.PathBrakeLP`
(its knots, intervals h, limits amax and jmax, the plan's rates at its
points).
"""

import math

import numpy as np

from .braking import axis_brakes

#: The tail starts at the last knot before s falls to this (s' small enough for its limits).
TAIL_SPEED = 0.05
#: Share of the path direction's acceleration and jerk limits the tail's s' and s'' take.
TAIL_SHARE = 0.5
#: Fractions of the largest a_s that _bounded_tail tries (a larger a_s leaves less of the
#: jerk limit to j_s).
TAIL_CUTS = np.array([1.0, 0.5, 0.25])
#: Newton steps on a Hermite piece's duration (from length / mean speed).
HERMITE_NEWTON = 8


def hermite_piece(length, ends):
    """
    Return (T s, coeffs (6,)) of the quintic s(u) through ends covering length, or None.

    ends: ((s0, d0, e0), (s1, d1, e1)): path speed (1), its rate (1/s) and
    second rate (1/s^2) at the ends; length: its integral (s of plan
    time).  The integral of the quintic Hermite over T is T (s0 + s1) / 2 +
    T^2 (d0 - d1) / 10 + T^3 (e0 + e1) / 120; T is its root next to length /
    the mean speed, by Newton steps.
    """
    (s0, d0, e0), (s1, d1, e1) = ends
    p, q, r = 0.5 * (s0 + s1), 0.1 * (d0 - d1), (e0 + e1) / 120.0
    if p <= 0.0:
        return None
    t = length / p
    for _ in range(HERMITE_NEWTON):
        t -= (t * (p + t * (q + t * r)) - length) / (p + t * (2.0 * q + 3.0 * t * r))
    if not t > 0.0 or abs(t * (p + t * (q + t * r)) - length) > 1e-12 * (1.0 + length):
        return None
    dp, m0, m1, n0, n1 = s1 - s0, t * d0, t * d1, t * t * e0, t * t * e1
    a = np.array([s0, m0, 0.5 * n0,
                  10.0 * dp - 6.0 * m0 - 4.0 * m1 - 1.5 * n0 + 0.5 * n1,
                  -15.0 * dp + 8.0 * m0 + 7.0 * m1 + 1.5 * n0 - n1,
                  6.0 * dp - 3.0 * m0 - 3.0 * m1 - 0.5 * n0 + 0.5 * n1])
    return t, a / t ** np.arange(6)


def tail_pieces(s0, d0, a_s, j_s):
    """Return [(T, coeffs (6,))] of the 1-D jerk-limited brake of s from (s0, d0) to rest."""
    durations, jerks = axis_brakes([s0], [d0], [math.inf], [a_s], [j_s])
    out = []
    s, d = s0, d0
    for t, j in zip(durations[0], jerks[0]):
        if t > 0.0:
            out.append((t, np.array([s, d, 0.5 * j, 0.0, 0.0, 0.0])))
            s, d = s + t * (d + 0.5 * t * j), d + t * j
    return out


def _hermite_pieces(h, s, ds, dds_right, dds_left, count):
    """
    Return [(T s, coeffs (6,))] of the first count intervals' quintics, to the first that fails.

    h: (N,) the intervals (s of plan time); s, ds: (N + 1,) at the knots;
    dds_right, dds_left: (N,) s'' at each interval's start and end.
    """
    pieces = []
    for i in range(count):
        piece = hermite_piece(h[i], ((s[i], ds[i], dds_right[i]),
                                     (s[i + 1], ds[i + 1], dds_left[i])))
        if piece is None:
            break
        pieces.append(piece)
    return pieces


def _suffix_peaks(lp):
    """Return (V1, V2, V3) (N, D): per knot k the largest |x'|, |x''|, |x'''| at points >= k."""
    out = []
    for rate in lp.rates:
        peak = np.zeros((lp.n, rate.shape[1]))
        np.maximum.at(peak, lp.k, np.abs(rate))
        out.append(np.maximum.accumulate(peak[::-1], axis=0)[::-1])
    return out


def _window_peaks(lp, start, length):
    """Return (V1, V2, V3) (M, D): the largest |x'|, |x''|, |x'''| at points in each window."""
    sigma = lp.sigma[None, :]
    inside = (sigma >= start[:, None]) & (sigma <= (start + length)[:, None])
    return [np.max(np.where(inside[:, :, None], np.abs(rate)[None], 0.0), axis=1)
            for rate in lp.rates]


def _tail_limits(lp, s0, d0, peaks, factor):
    """
    Return (ok, a_s, j_s) (M, C): the bounded tails from (s0, d0) (M,) per TAIL_CUTS.

    peaks: (V1, V2, V3) (M, D) over the part of the path each tail covers
    (see _bounded_tail).
    """
    v1, v2, v3 = peaks
    s0, d0 = s0[:, None], np.abs(d0)[:, None]
    with np.errstate(divide='ignore', invalid='ignore'):
        inv = np.where(v1 > 0.0, 1.0 / v1, np.inf)
        a_s = np.min((factor * lp.amax - v2 * s0 * s0) * inv, axis=1)[:, None] * TAIL_CUTS
        top = np.maximum(a_s, d0)[:, :, None]
        s3 = s0[:, :, None]
        j_s = np.min((factor * lp.jmax - v3[:, None, :] * s3 ** 3
                      - 3.0 * v2[:, None, :] * s3 * top) * inv[:, None, :], axis=2)
    ok = ((a_s > 0.0) & (j_s > 0.0) & np.isfinite(a_s) & np.isfinite(j_s)
          & (2.0 * s0 * j_s >= d0 * d0))
    return ok, np.where(ok, a_s, 1.0), np.where(ok, j_s, 1.0)


def _bounded_tail(lp, s, ds, elapsed, factor):
    """
    Return (m, a_s, j_s) of the tail resting first whose limits bound every term, or None.

    s, ds: (N + 1,) s and s' at the knots; elapsed: (M + 1,) s, the time of
    the curve at knots 0..M (the tail may start at any of them where s
    falls, s' <= 0).  From knot m on (s <= s0 = s[m], |s'| <= D, |s''| <=
    j_s), with V1, V2, V3 each axis's largest |x'|, |x''|, |x'''| over the
    sigma the tail covers: |y''| <= V2 s0^2 + V1 D and |y'''| <= V3 s0^3 +
    3 V2 s0 D + V1 j_s, so a_s (D = max(a_s, |s'(m)|), the brake holding
    an s' beyond a_s) and j_s are the largest keeping factor times the
    limits (TAIL_CUTS of that a_s tried); s must reach rest without turning
    back, s0 >= s'(m)^2 / (2 j_s).  The peaks are first those from knot m
    to the horizon, then those over sigma(m) + s0 T (T that tail's
    duration: the tail covers less, s <= s0), whose tail is faster still.
    """
    m = np.flatnonzero((ds[:elapsed.size] <= 0.0) & (s[:elapsed.size] < 1.0)
                       & (s[:elapsed.size] > 0.0))
    if m.size == 0:
        return None
    cuts = TAIL_CUTS.size
    best = None
    peaks = [peak[np.minimum(m, lp.n - 1)] for peak in _suffix_peaks(lp)]
    for _ in range(2):
        ok, a_s, j_s = _tail_limits(lp, s[m], ds[m], peaks, factor)
        durations = axis_brakes(np.repeat(s[m], cuts), np.repeat(ds[m], cuts),
                                np.full(m.size * cuts, math.inf), a_s.ravel(),
                                j_s.ravel())[0].sum(axis=1).reshape(m.size, cuts)
        durations = np.where(ok, durations, np.inf)
        rest = elapsed[m][:, None] + durations
        pick = np.unravel_index(int(np.argmin(rest)), rest.shape)
        if not np.isfinite(rest[pick]):
            break
        if best is None or rest[pick] < best[0]:
            best = (rest[pick], int(m[pick[0]]), float(a_s[pick]), float(j_s[pick]))
        # The second pass: each tail's peaks over the sigma it covers at most (its fastest).
        length = s[m] * np.min(durations, axis=1)
        keep = np.isfinite(length)
        m, length = m[keep], length[keep]
        if m.size == 0:
            break
        peaks = _window_peaks(lp, lp.knots[m], length)
    return None if best is None else best[1:]


def pieces_to_rest(lp, s, ds, dds, factor, bounded):
    """
    Return (pieces [(T s, coeffs (6,))], m) of the curve to rest from the LP's knots, or None.

    s, ds: (N + 1,) s and s' at the knots; dds: (s'' at each interval's
    start, at its end), each (N,); factor: the limits' margin; m: the knot
    where the tail starts (the pieces before it are Hermite ones).  The
    tail starts at the last knot before s first falls to TAIL_SPEED (or an
    earlier one, from which s can brake monotonically to 0).  bounded:
    instead the tail of _bounded_tail, whose limits bound every term of y''
    and y''' (for where that one starts at a speed s far above TAIL_SPEED,
    its terms in s then large).
    """
    dds_right, dds_left = dds
    below = np.flatnonzero(s <= TAIL_SPEED)
    if below.size == 0 or below[0] == 0:
        return None
    if bounded:
        # Every Hermite piece before the first knot below TAIL_SPEED: the tail may start
        # at any of those knots, the one resting first is taken.
        pieces = _hermite_pieces(lp.h, s, ds, dds_right, dds_left, int(below[0]) - 1)
        elapsed = np.concatenate(([0.0], np.cumsum([p[0] for p in pieces])))
        tail = _bounded_tail(lp, s, ds, elapsed, factor)
        if tail is None:
            return None
        m, a_s, j_s = tail
        pieces = pieces[:m]
    else:
        # The tail's limits for s', s'': every axis's |y''| ~ |x'| |s'|, |y'''| ~ |x'|
        # |s''| (the other terms carry a factor s <= TAIL_SPEED), |x'| its largest over
        # the horizon.
        top = np.maximum(np.abs(lp.rates[0]).max(axis=0), 1e-12)
        a_s = TAIL_SHARE * factor * float(np.min(lp.amax / top))
        j_s = TAIL_SHARE * factor * float(np.min(lp.jmax / top))
        m = int(below[0]) - 1
        while m > 0 and not (ds[m] <= 0.0 and s[m] - ds[m] * ds[m] / (2.0 * j_s) >= 0.0):
            m -= 1
        pieces = _hermite_pieces(lp.h, s, ds, dds_right, dds_left, m)
        if len(pieces) < m:
            return None
    pieces.extend(tail_pieces(s[m], ds[m], a_s, j_s))
    return pieces, m
