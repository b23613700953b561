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
Time-optimal jerk-limited 1-D profiles along a straight segment.

The track coordinate s runs from 0 to the segment length L (m). The speed
v (m/s) starts at v0 and ends at v1, the acceleration (m/s^2) is zero at
both ends, and the track limits hold: |v| <= v_max, |acceleration| <= a_max,
|jerk| <= j_max (limits are ``*_max``; v0, v1, vp are states).  The
time-optimal profile (seed 000 app. A/B) has seven constant-jerk phases:

    1..3  speed ramp v0 -> vp    jerk +j_max, 0, -j_max
    4     cruise at vp           jerk 0
    5..7  speed ramp vp -> v1    jerk -j_max, 0, +j_max

with vp >= max(v0, v1). A ramp of size dv (zero acceleration at both ends)
reaches a_max iff dv >= a_max^2/j_max; it then takes dv/a_max + a_max/j_max,
else 2*sqrt(dv/j_max) (:mod:`~pickplace_ros.planner.kernel`). The ramp is
point-symmetric about its midpoint, so it covers (v_start + v_end)/2 times
its duration.

All scalar solvers are closed forms (quadratic, Cardano, trigonometric
cubic) except the peak speed of a segment whose two ramps are not both
acceleration-limited; that one is a Newton iteration on a convex increasing
function started from a closed-form upper bound, so it converges
monotonically in a handful of steps.
"""

import math

import numpy as np

from .kernel import phase_cubics, ramp_phases, ramp_time
from .kernel import ramp_distance as _ramp_distance
from .tolerances import (AXIS_COMPONENT_PRECISION, LENGTH_SLACK, PEAK_NEWTON_MAX_STEPS,
                         PEAK_NEWTON_PRECISION, SPEED_ROUNDING, SPEED_SLACK)


def _check_limits(a_max, j_max):
    if not (a_max > 0.0 and j_max > 0.0 and math.isfinite(a_max) and math.isfinite(j_max)):
        raise ValueError('acceleration and jerk limits must be finite and > 0, '
                         f'got {a_max}, {j_max}')


def _check_speed(v, v_max, name):
    """Return v clipped to [0, vmax]; raise ValueError if it is outside by more than rounding."""
    if not (v_max > 0.0 and math.isfinite(v_max)):
        raise ValueError(f'vmax must be finite and > 0, got {v_max}')
    slack = SPEED_SLACK * v_max
    if not (-slack <= v <= v_max + slack):
        raise ValueError(f'{name} = {v} outside [0, vmax = {v_max}]')
    return min(max(v, 0.0), v_max)


def _check_length(length):
    if not (length >= 0.0 and math.isfinite(length)):
        raise ValueError(f'length must be finite and >= 0, got {length}')


def ramp_distance(v_from, v_to, a_max, j_max):
    """
    Return the distance (m) covered by the time-optimal ramp v_from -> v_to (m/s).

    The ramp starts and ends at zero acceleration; being point-symmetric in
    (t, v) about its midpoint it covers (v_from + v_to)/2 * ramp_time.
    For fixed v_from the distance increases with v_to >= v_from, but for
    fixed v_to it is not monotone in v_from < v_to (see min_start_speed).
    """
    _check_limits(a_max, j_max)
    return _ramp_distance(v_from, v_to, a_max, j_max)


def _cubic_root(p, q):
    """Return the real root y >= 0 of y^3 + p*y = q for p, q >= 0 (Cardano, no cancellation)."""
    if q <= 0.0:
        return 0.0
    s = math.sqrt(0.25 * q * q + p * p * p / 27.0)
    big = math.cbrt(0.5 * q + s)
    small = p / (3.0 * big)
    # big - small, rewritten as (big^3 - small^3)/(...) = q/(...) to avoid cancellation.
    return q / (big * big + big * small + small * small)


def max_reachable_speed(v_from, length, v_max, a_max, j_max):
    """
    Return the largest speed (m/s) reachable from v_from (m/s) within length (m).

    The result is the largest v in [v_from, vmax] with
    ramp_distance(v_from, v) <= length; ramp_distance is increasing in v for
    v >= v_from, so this is the root of the acceleration-limited quadratic or
    of the jerk-limited cubic (2*v_from + x^2)*x = length*sqrt(j),
    x = sqrt(v - v_from). By time reversal it is also the largest start speed
    from which the speed can drop to v_from within length.  The bound holds
    in floating point too: ramp_distance(v_from, result) <= length exactly.
    Raises ValueError if v_from > vmax by more than rounding, or length < 0.
    """
    _check_limits(a_max, j_max)
    _check_length(length)
    u = _check_speed(v_from, v_max, 'v_from')
    if _ramp_distance(u, v_max, a_max, j_max) <= length:
        return v_max
    c = a_max * a_max / j_max
    if length >= (2.0 * u + c) * a_max / j_max:
        # Acceleration-limited: w^2 + c*w + (u*c - u^2 - 2*a*L) = 0; w >= c so no cancellation.
        w = 0.5 * (math.sqrt((c - 2.0 * u) ** 2 + 8.0 * a_max * length) - c)
    else:
        x = _cubic_root(2.0 * u, length * math.sqrt(j_max))
        w = u + x * x
    w = min(max(w, u), v_max)
    # The root is exact only to rounding, and segment_profile recomputes the ramp from the two
    # speeds, where w - u may have lost most of its digits (w and u 1e-12 apart): step w down
    # until that very computation fits, so the caller's segment is never too short by rounding.
    step = math.ulp(w)
    while w > u and _ramp_distance(u, w, a_max, j_max) > length:
        w = max(u, w - step)
        step *= 2.0
    return w


def _start_gap_distance(dv, w, a_max, j_max):
    """Return ramp_distance(w - dv, w) in m for 0 <= dv <= w (m/s)."""
    return 0.5 * (2.0 * w - dv) * ramp_time(dv, a_max, j_max)


def min_start_speed(v_end, length, v_max, a_max, j_max):
    """
    Return the smallest v0 (m/s) such that every start speed in [v0, v_end] reaches v_end.

    "Reaches" means ramp_distance(v0', v_end) <= length (m) for every v0' in
    [v0, v_end]. ramp_distance(v0, v_end) is NOT monotone in v0: with
    dv = v_end - v0 it equals (2*v_end - dv)/2 * ramp_time(dv), a strictly
    concave function of dv that rises from 0 at v0 = v_end to a peak at
    v0 = v_end/3 (jerk-limited ramp, dv = 2*v_end/3 < a^2/j) or at
    v0 = a^2/(2j) (acceleration-limited ramp), then falls towards v0 = 0. So
    if the peak fits in length every start speed works and the result is 0;
    otherwise it is the start speed nearest to v_end whose ramp takes exactly
    length (the smaller dv-root: trigonometric cubic or quadratic).
    Raises ValueError if v_end is outside [0, vmax] or length < 0.
    """
    _check_limits(a_max, j_max)
    _check_length(length)
    w = _check_speed(v_end, v_max, 'v_end')
    c = a_max * a_max / j_max
    dv_peak = 2.0 * w / 3.0 if 2.0 * w < 3.0 * c else w - 0.5 * c
    if _start_gap_distance(dv_peak, w, a_max, j_max) <= length:
        return 0.0
    if dv_peak <= c or length <= _start_gap_distance(c, w, a_max, j_max):
        # Jerk-limited: (2w - x^2)*x = L*sqrt(j), x = sqrt(dv): x^3 - 2w*x + L*sqrt(j) = 0.
        # Three real roots (the peak exceeds L): the two outer ones come from the trigonometric
        # form without cancellation; the smallest positive one then follows from Vieta.
        m = math.sqrt(2.0 * w / 3.0)
        q = length * math.sqrt(j_max)
        cos_arg = max(-1.0, min(1.0, -q / (2.0 * m * m * m)))
        theta = math.acos(cos_arg)
        r_big = 2.0 * m * math.cos(theta / 3.0)
        r_neg = 2.0 * m * math.cos(theta / 3.0 - 4.0 * math.pi / 3.0)
        x = -q / (r_big * r_neg)
        # One Newton step on the cubic removes the rounding of acos near its extremes.
        f = x * (x * x - 2.0 * w) + q
        df = 3.0 * x * x - 2.0 * w
        if df < 0.0:
            x -= f / df
        dv = min(x * x, dv_peak)
    else:
        # Acceleration-limited: (2w - dv)(dv + c) = 2aL; smaller root via the product of the
        # roots (their sum 2w - c is > 0 here), which avoids cancellation for dv << w.
        s = math.sqrt((2.0 * w + c) ** 2 - 8.0 * a_max * length)
        dv = 2.0 * (2.0 * a_max * length - 2.0 * w * c) / ((2.0 * w - c) + s)
        dv = min(max(dv, c), dv_peak)
    return max(w - dv, 0.0)


class _PeakSolution:
    """Speed increments of both ramps of a segment: dv_up = vp - v0, dv_down = vp - v1 (m/s)."""

    __slots__ = ('vpeak', 'dv_up', 'dv_down')

    def __init__(self, vpeak, dv_up, dv_down):
        self.vpeak = vpeak
        self.dv_up = dv_up
        self.dv_down = dv_down


def _two_ramp_distance(y, vh, vl, delta, a_max, j_max, c, sj):
    """
    Return F(y), dF/dy: distance (m) of the ramps between vh, vl and vp = vh + y^2 (m/s).

    Here vh >= vl are the two boundary speeds (in either order of the
    segment) and delta = vh - vl. F is C1, increasing and convex in y >= 0.
    """
    dv = y * y
    if dv < c:
        f = (2.0 * vh + dv) * y / sj
        df = (2.0 * vh + 3.0 * dv) / sj
    else:
        t = dv / a_max + a_max / j_max
        f = 0.5 * (2.0 * vh + dv) * t
        df = y * t + (2.0 * vh + dv) * y / a_max
    w = vh + dv
    dv = delta + dv
    if dv < c:
        r = math.sqrt(dv)
        f += (vl + w) * r / sj
        df += (2.0 * y * r + (vl + w) * y / r) / sj if r > 0.0 else (vl + w) / sj
    else:
        t = dv / a_max + a_max / j_max
        f += 0.5 * (vl + w) * t
        df += y * t + (vl + w) * y / a_max
    return f, df


def peak_bounds(vh, v_max, a_max, j_max, sqrt):
    """
    Return (c, sqrt(j_max), y_hi, y_b) of the peak-speed solve, y = sqrt(vp - vh).

    c = a_max^2 / j_max (m/s) is the speed change at which a ramp reaches
    a_max; y_hi = sqrt(v_max - vh) bounds y, y_b = sqrt(c) is where the
    higher ramp becomes acceleration-limited.  sqrt: math.sqrt for floats,
    numpy.sqrt for arrays (the batch solver shares this).
    """
    c = a_max * a_max / j_max
    return c, sqrt(j_max), sqrt(v_max - vh), sqrt(c)


def _solve_peak(length, v0, v1, v_max, a_max, j_max):
    """Return the _PeakSolution of the time-optimal profile (inputs already validated)."""
    vh, vl = (v0, v1) if v0 >= v1 else (v1, v0)
    delta = vh - vl
    direct = _ramp_distance(vl, vh, a_max, j_max)
    if length < direct * (1.0 - LENGTH_SLACK):
        if delta <= SPEED_ROUNDING * vh:
            return _PeakSolution(vh, 0.0, 0.0)  # one speed: no ramp (see SPEED_ROUNDING)
        raise ValueError(
            f'segment too short: length {length} m < {direct} m needed to ramp '
            f'{v0} -> {v1} m/s; change a boundary speed')
    if length <= direct:
        return _PeakSolution(vh, vh - v0, vh - v1)
    if (_ramp_distance(v0, v_max, a_max, j_max)
            + _ramp_distance(v_max, v1, a_max, j_max) <= length):
        return _PeakSolution(v_max, v_max - v0, v_max - v1)
    c, sj, y_hi, yb = peak_bounds(vh, v_max, a_max, j_max, math.sqrt)
    if yb < y_hi and _two_ramp_distance(yb, vh, vl, delta, a_max, j_max, c, sj)[0] <= length:
        # Both ramps acceleration-limited: vp^2 + c*vp + k = 0 with vp >= vh + c >= c.
        k = 0.5 * (vh + vl) * c - 0.5 * (vh * vh + vl * vl) - a_max * length
        vp = 0.5 * (math.sqrt(c * c - 4.0 * k) - c)
        vp = min(max(vp, vh), v_max)
        return _PeakSolution(vp, vp - v0, vp - v1)
    y_hi = min(y_hi, yb)
    # Upper bounds of the root from the jerk-limited ramp time 2*sqrt(dv/j), which never exceeds
    # the true ramp time: sqrt(delta + y^2) >= y gives the first, dropping the growth of the
    # lower ramp gives the second. They are tight when delta << y^2 and delta >> y^2 resp.
    y = min(y_hi,
            _cubic_root(0.5 * (3.0 * vh + vl), 0.5 * length * sj),
            _cubic_root(2.0 * vh, (length - direct) * sj))
    # Newton from the right of the root on a convex increasing function: monotone descent.
    for _ in range(PEAK_NEWTON_MAX_STEPS):
        f, df = _two_ramp_distance(y, vh, vl, delta, a_max, j_max, c, sj)
        r = f - length
        if r <= 0.0 or df <= 0.0:
            break
        step = r / df
        if step <= PEAK_NEWTON_PRECISION * y:
            break
        y -= step
    dv = y * y
    vp = min(vh + dv, v_max)
    if v0 >= v1:
        return _PeakSolution(vp, dv, delta + dv)
    return _PeakSolution(vp, delta + dv, dv)


def peak_speed(length, v0, v1, v_max, a_max, j_max):
    """
    Return the peak speed vp (m/s) of the time-optimal profile of a segment.

    vp = vmax if both ramps v0 -> vmax -> v1 plus a cruise fit in length (m),
    else the largest vp in [max(v0, v1), vmax] whose two ramps fit exactly.
    Speeds in m/s, a in m/s^2, j in m/s^3. Raises ValueError like
    segment_profile when length < ramp_distance(v0, v1).
    """
    return _phase_durations(length, v0, v1, v_max, a_max, j_max)[2]


class SegmentProfile:
    """
    Seven constant-jerk phases along a straight segment.

    Attributes: length (m) of the segment; v0, v1 the start and end speeds
    (m/s); vpeak the speed of the cruise phase (m/s); durations, ndarray
    (7,) of phase durations (s), zeros allowed; jerks, ndarray (7,) of the
    phase jerks along the track (m/s^3): +j_max, 0, -j_max, 0, -j_max, 0, +j_max.
    """

    __slots__ = ('length', 'v0', 'v1', 'vpeak', 'durations', 'jerks', '_bounds')

    def __init__(self, length, v0, v1, vpeak, durations, jerks):
        """Store the phase table; durations and jerks are sequences of 7 floats (s, m/s^3)."""
        self.length, self.v0, self.v1, self.vpeak = length, v0, v1, vpeak
        self.durations = np.asarray(durations, dtype=float)
        self.jerks = np.asarray(jerks, dtype=float)
        self._bounds = None

    @property
    def duration(self):
        """Return the total time in s."""
        return float(self.durations.sum())

    def _boundaries(self):
        if self._bounds is None:
            t = np.concatenate(([0.0], np.cumsum(self.durations)))
            _, rows, end = phase_cubics(self.durations, self.jerks, self.v0, keep_empty=True)
            s, v, half_acc, _ = (np.array(x) for x in zip(*rows))
            self._bounds = (t, np.append(s, end[0]), np.append(v, end[1]),
                            np.append(2.0 * half_acc, end[2]))
        return self._bounds

    def boundary_states(self):
        """Return (s, v, a) at the 8 phase boundaries: ndarrays (8,) in m, m/s, m/s^2 (copies)."""
        _, s, v, acc = self._boundaries()
        return s.copy(), v.copy(), acc.copy()

    def sample(self, t):
        """
        Return (s, v, a, j) at times t (s), each an ndarray of the shape of t.

        t is clipped to [0, duration]. Units m, m/s, m/s^2, m/s^3.
        """
        tb, sb, vb, ab = self._boundaries()
        t = np.clip(np.asarray(t, dtype=float), 0.0, tb[-1])
        k = np.searchsorted(tb[1:-1], t, side='right')
        jk = self.jerks[k]
        # Expand about the nearer end of the phase: exact boundary states at both ends (a = 0
        # exactly at t = duration) and half the rounding of t - tb inside long phases.
        dt = t - tb[k]
        dt_end = t - tb[k + 1]
        near_end = -dt_end < dt
        k = np.where(near_end, k + 1, k)
        dt = np.where(near_end, dt_end, dt)
        s = sb[k] + dt * (vb[k] + dt * (0.5 * ab[k] + dt * jk / 6.0))
        v = vb[k] + dt * (ab[k] + 0.5 * dt * jk)
        acc = ab[k] + dt * jk
        return s, v, acc, jk.copy()

    def __repr__(self):
        """Return a short description."""
        return (f'SegmentProfile(length={self.length!r}, v0={self.v0!r}, v1={self.v1!r}, '
                f'vpeak={self.vpeak!r}, duration={self.duration!r})')


def _phase_durations(length, v0, v1, v_max, a_max, j_max):
    """Return (v0, v1, vp, the 7 phase durations in s) of the time-optimal profile."""
    _check_limits(a_max, j_max)
    _check_length(length)
    v0 = _check_speed(v0, v_max, 'v0')
    v1 = _check_speed(v1, v_max, 'v1')
    sol = _solve_peak(length, v0, v1, v_max, a_max, j_max)
    vp = sol.vpeak
    tj_up, ta_up = ramp_phases(sol.dv_up / a_max, sol.dv_up / j_max)
    tj_dn, ta_dn = ramp_phases(sol.dv_down / a_max, sol.dv_down / j_max)
    ramps = (0.5 * (v0 + vp) * (2.0 * tj_up + ta_up)
             + 0.5 * (vp + v1) * (2.0 * tj_dn + ta_dn))
    cruise = (length - ramps) / vp if vp > 0.0 and length > ramps else 0.0
    return v0, v1, vp, (tj_up, ta_up, tj_up, cruise, tj_dn, ta_dn, tj_dn)


def segment_duration(length, v0, v1, v_max, a_max, j_max):
    """Return the duration in s of :func:`segment_profile` without building it (same args)."""
    return math.fsum(_phase_durations(length, v0, v1, v_max, a_max, j_max)[3])


def segment_profile(length, v0, v1, v_max, a_max, j_max):
    """
    Return the time-optimal SegmentProfile of a straight segment.

    length in m, v0/v1 (start/end speed) and vmax in m/s, a in m/s^2, j in
    m/s^3; zero acceleration at both ends. Raises ValueError when length <
    ramp_distance(v0, v1) by more than a relative 1e-9 (the caller must then
    change a boundary speed, see max_reachable_speed and min_start_speed);
    within that tolerance the direct ramp v0 -> v1 is returned and covers
    length up to that rounding. Otherwise the profile ends at s = length to
    rounding (the cruise absorbs the residual of the peak-speed solve).
    """
    v0, v1, vp, durations = _phase_durations(length, v0, v1, v_max, a_max, j_max)
    jerks = (j_max, 0.0, -j_max, 0.0, -j_max, 0.0, j_max)
    return SegmentProfile(length, v0, v1, vp, durations, jerks)


def track_limits(direction, v_max, a_max, j_max):
    """
    Return the (v, a, j) limits along a direction from per-axis limits.

    direction: ndarray (D,), normalised here; vmax, amax, jmax: per-axis
    limits, ndarrays (D,) or scalars (m/s, m/s^2, m/s^3, or rad for angular
    axes). Each limit is min_i limit_i/|e_i| over the axes with |e_i| >
    AXIS_COMPONENT_PRECISION.
    Raises ValueError for a zero or non-finite direction.
    """
    e = np.asarray(direction, dtype=float).reshape(-1)
    norm = float(np.linalg.norm(e))
    if not (norm > 0.0 and math.isfinite(norm)):
        raise ValueError(f'direction must be finite and non-zero, got {direction!r}')
    e = np.abs(e / norm)
    used = e > AXIS_COMPONENT_PRECISION
    out = []
    for lim in (v_max, a_max, j_max):
        lim = np.broadcast_to(np.asarray(lim, dtype=float), e.shape)
        out.append(float(np.min(lim[used] / e[used])))
    return tuple(out)


def track_limits_many(directions, v_max, a_max, j_max):
    """
    Vectorised :func:`track_limits` for many directions.

    directions: ndarray (S, D) of unit vectors; vmax, amax, jmax: (D,).
    Returns three ndarrays (S,): the track velocity, acceleration and jerk
    limits of each direction.
    """
    # Axis by axis (D, S): the minimum over the axes is one numpy call per axis.
    e = np.abs(np.asarray(directions, dtype=float).T)
    used = e > AXIS_COMPONENT_PRECISION
    safe = np.where(used, e, 1.0)
    unused = ~used
    out = []
    for lim in (v_max, a_max, j_max):
        ratio = np.broadcast_to(np.asarray(lim, dtype=float), (e.shape[0],))[:, None] / safe
        ratio[unused] = np.inf
        # Positive or inf: their minimum is the same in any order.
        best = ratio[0].copy()
        for row in ratio[1:]:
            np.minimum(best, row, out=best)
        out.append(best)
    return tuple(out)
