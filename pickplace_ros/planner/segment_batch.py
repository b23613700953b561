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
The time-optimal segment profiles of :mod:`~pickplace_ros.planner.profile`, many at once.

Where a plan knows all its segments' lengths and boundary speeds (the
assembly, the stop-or-blend comparison of every corner), the seven phase
durations of each are one array computation.  Every operation is the
scalar solver's (:func:`~pickplace_ros.planner.profile.segment_profile`),
elementwise and in the same order, so the results agree with it bit for bit
(up to the last-ulp behaviour of the cube root); the peak-speed Newton
iteration runs on the segments that need it until each meets the scalar
loop's own stopping rule.  Inputs are arrays (S,) in m, m/s, m/s^2, m/s^3.
"""

import math

import numpy as np

from .kernel import ramp_distance_many, ramp_shape_many
from .profile import peak_bounds, segment_profile
from .tolerances import LENGTH_SLACK, PEAK_NEWTON_MAX_STEPS, PEAK_NEWTON_PRECISION, SPEED_SLACK


def _cubic_root(p, q):
    """Return profile._cubic_root elementwise: y >= 0 with y^3 + p y = q (p, q >= 0)."""
    s = np.sqrt(0.25 * q * q + p * p * p / 27.0)
    big = np.cbrt(0.5 * q + s)
    small = p / (3.0 * big)
    return np.where(q <= 0.0, 0.0, q / (big * big + big * small + small * small))


def _two_ramp_distance(y, vh, vl, delta, a_max, j_max, c, sj):
    """Return profile._two_ramp_distance elementwise: (F(y), dF/dy), m and m per sqrt(m/s)."""
    dv = y * y
    jerk_up = dv < c
    t = dv / a_max + a_max / j_max
    f = np.where(jerk_up, (2.0 * vh + dv) * y / sj, 0.5 * (2.0 * vh + dv) * t)
    df = np.where(jerk_up, (2.0 * vh + 3.0 * dv) / sj, y * t + (2.0 * vh + dv) * y / a_max)
    w = vh + dv
    dv = delta + dv
    jerk_down = dv < c
    r = np.sqrt(np.where(jerk_down, dv, 0.0))
    t = dv / a_max + a_max / j_max
    f = f + np.where(jerk_down, (vl + w) * r / sj, 0.5 * (vl + w) * t)
    d_jerk = np.where(r > 0.0, (2.0 * y * r + (vl + w) * y / np.where(r > 0.0, r, 1.0)) / sj,
                      (vl + w) / sj)
    df = df + np.where(jerk_down, d_jerk, y * t + (vl + w) * y / a_max)
    return f, df


def _newton(y, length, vh, vl, delta, a_max, j_max, c, sj):
    """Run profile._solve_peak's Newton descent on every entry until its own rule stops it."""
    y = y.copy()
    active = np.arange(y.size)
    for _ in range(PEAK_NEWTON_MAX_STEPS):
        if active.size == 0:
            break
        ya = y[active]
        f, df = _two_ramp_distance(ya, vh[active], vl[active], delta[active], a_max[active],
                                   j_max[active], c[active], sj[active])
        r = f - length[active]
        go = (r > 0.0) & (df > 0.0)
        with np.errstate(divide='ignore', invalid='ignore'):
            step = r / df
        go &= ~(step <= PEAK_NEWTON_PRECISION * ya)
        y[active[go]] = ya[go] - step[go]
        active = active[go]
    return y


def _speeds_ok(v, v_max):
    """Return (S,) bool: where profile._check_speed accepts speed v (m/s) under v_max."""
    slack = SPEED_SLACK * v_max
    return (-slack <= v) & (v <= v_max + slack) & (v_max > 0.0) & np.isfinite(v_max)


def _peaks(length, v0, v1, v_max, a_max, j_max):
    """Return (vp, dv_up, dv_down) (S,) of profile._solve_peak, elementwise."""
    swap = v0 < v1
    vh = np.where(swap, v1, v0)
    vl = np.where(swap, v0, v1)
    delta = vh - vl
    direct = ramp_distance_many(vl, vh, a_max, j_max)
    short = length < direct * (1.0 - LENGTH_SLACK)
    if short.any():
        i = int(np.flatnonzero(short)[0])
        segment_profile(length[i], v0[i], v1[i], v_max[i], a_max[i], j_max[i])  # raises
    vp = vh.copy()
    tied = length <= direct
    cruise = ~tied & (ramp_distance_many(v0, v_max, a_max, j_max)
                      + ramp_distance_many(v_max, v1, a_max, j_max) <= length)
    vp[cruise] = v_max[cruise]
    dv_up = vp - v0
    dv_down = vp - v1
    rest = np.flatnonzero(~tied & ~cruise)
    if rest.size == 0:
        return vp, dv_up, dv_down
    r_len, r_vh, r_vl, r_delta, r_vmax, r_a, r_j, r_direct = (
        x[rest] for x in (length, vh, vl, delta, v_max, a_max, j_max, direct))
    c, sj, y_hi, yb = peak_bounds(r_vh, r_vmax, r_a, r_j, np.sqrt)
    both = (yb < y_hi) & (_two_ramp_distance(yb, r_vh, r_vl, r_delta, r_a, r_j, c, sj)[0]
                          <= r_len)
    # Both ramps acceleration-limited: the quadratic's closed form.
    k = 0.5 * (r_vh + r_vl) * c - 0.5 * (r_vh * r_vh + r_vl * r_vl) - r_a * r_len
    vp_closed = np.minimum(np.maximum(0.5 * (np.sqrt(c * c - 4.0 * k) - c), r_vh), r_vmax)
    rows = rest[both]
    vp[rows] = vp_closed[both]
    dv_up[rows] = vp[rows] - v0[rows]
    dv_down[rows] = vp[rows] - v1[rows]
    # Otherwise Newton from the smallest of the scalar solver's three upper bounds.
    new = ~both
    y_hi = np.minimum(y_hi, yb)
    y0 = np.minimum(np.minimum(y_hi, _cubic_root(0.5 * (3.0 * r_vh + r_vl), 0.5 * r_len * sj)),
                    _cubic_root(2.0 * r_vh, (r_len - r_direct) * sj))
    y = _newton(y0[new], r_len[new], r_vh[new], r_vl[new], r_delta[new], r_a[new], r_j[new],
                c[new], sj[new])
    rows = rest[new]
    dv = y * y
    vp[rows] = np.minimum(r_vh[new] + dv, r_vmax[new])
    flip = swap[rows]
    dv_up[rows] = np.where(flip, r_delta[new] + dv, dv)
    dv_down[rows] = np.where(flip, dv, r_delta[new] + dv)
    return vp, dv_up, dv_down


def phase_durations(length, v0, v1, v_max, a_max, j_max):
    """
    Return (v0, v1, vp (S,), durations (S, 7)): profile._phase_durations of S segments.

    length, v0, v1, v_max, a_max, j_max: (S,) arrays (m, m/s, m/s^2, m/s^3).
    v0 and v1 are returned clipped to [0, v_max] as the scalar solver clips
    them; durations are the seven phases in s.  Raises the ValueError of
    :func:`~pickplace_ros.planner.profile.segment_profile` for the first
    segment it rejects (bad limits, length or speed; too short).
    """
    length, v0, v1, v_max, a_max, j_max = (np.asarray(x, dtype=float).reshape(-1)
                                           for x in (length, v0, v1, v_max, a_max, j_max))
    bad = ~((a_max > 0.0) & (j_max > 0.0) & np.isfinite(a_max) & np.isfinite(j_max)
            & (length >= 0.0) & np.isfinite(length) & _speeds_ok(v0, v_max)
            & _speeds_ok(v1, v_max))
    if bad.any():
        # The scalar solver words the error (the first segment it rejects).
        i = int(np.flatnonzero(bad)[0])
        segment_profile(length[i], v0[i], v1[i], v_max[i], a_max[i], j_max[i])
    v0 = np.minimum(np.maximum(v0, 0.0), v_max)
    v1 = np.minimum(np.maximum(v1, 0.0), v_max)
    with np.errstate(divide='ignore', invalid='ignore'):
        vp, dv_up, dv_down = _peaks(length, v0, v1, v_max, a_max, j_max)
        tj_up, te_up = ramp_shape_many(dv_up / a_max, dv_up / j_max)
        tj_dn, te_dn = ramp_shape_many(dv_down / a_max, dv_down / j_max)
        ta_up = te_up - tj_up
        ta_dn = te_dn - tj_dn
        ramps = (0.5 * (v0 + vp) * (2.0 * tj_up + ta_up)
                 + 0.5 * (vp + v1) * (2.0 * tj_dn + ta_dn))
        cruise = np.where((vp > 0.0) & (length > ramps), (length - ramps) / vp, 0.0)
    return v0, v1, vp, np.stack([tj_up, ta_up, tj_up, cruise, tj_dn, ta_dn, tj_dn], axis=1)


def durations(length, v0, v1, v_max, a_max, j_max):
    """Return (S,) the segment times in s: profile.segment_duration of S segments."""
    table = phase_durations(length, v0, v1, v_max, a_max, j_max)[3]
    # Summed exactly, as the scalar segment_duration does (math.fsum): the sweeps compare
    # these times with one another.
    return exact_row_sums(table)


def _two_sum(a, b):
    """Return (s, e) elementwise: s = fl(a + b) and its exact rounding error e (Knuth)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def exact_row_sums(table):
    """
    Return (S,) math.fsum of every row of table (S, K) of finite floats: the same bits.

    The rows are summed with error-free transformations (every partial sum's
    rounding error kept), which is exact: sum = s + sum(errors).  The
    candidate fl(s + fl(sum(errors))) is the correctly rounded sum, which
    is what fsum returns, wherever the bound on what that candidate misses
    (its own rounding error plus a bound of the errors' rounding) stays
    below half the gap to either neighbouring float; the few rows where it
    does not (a near tie) are summed by fsum itself.
    """
    table = np.asarray(table, dtype=float)
    if table.shape[1] == 0:
        return np.zeros(table.shape[0])
    s = table[:, 0].copy()
    errors = []
    for q in range(1, table.shape[1]):
        s, e = _two_sum(s, table[:, q])
        errors.append(e)
    if not errors:
        return np.array([math.fsum(row) for row in table.tolist()])
    err = np.sum(errors, axis=0)
    bound = np.sum(np.abs(errors), axis=0) * (len(errors) * np.finfo(float).eps)
    out, miss = _two_sum(s, err)
    with np.errstate(invalid='ignore', over='ignore'):
        gap = np.minimum(np.abs(np.nextafter(out, np.inf) - out),
                         np.abs(out - np.nextafter(out, -np.inf)))
        # A zero sum too: fsum's sign of zero is its own.
        unsure = ~(np.abs(miss) + 2.0 * bound < 0.5 * gap) | (out == 0.0)
    for i in np.flatnonzero(unsure).tolist():
        out[i] = math.fsum(table[i].tolist())
    return out
