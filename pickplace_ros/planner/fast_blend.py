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
The time-optimal blend of seed 000, chapter 3 (the "fast" mode).

Around a corner p with incoming unit direction e1 and outgoing e2 the blend
takes the velocity from ``v_in * e1`` to ``v_out * e2`` (zero acceleration at
both ends) along one normalised jerk-limited shape s(t / T) shared by all
axes::

    v(t) = v_in * e1 + s(t / T) * (v_out * e2 - v_in * e1)

The shape has a jerk phase of fraction phi, a constant-acceleration phase
and a mirrored jerk phase.  Axis i needs ``dv_i / ((1 - phi) T) <= A_i`` and
``dv_i / (phi (1 - phi) T^2) <= J_i`` with ``dv_i = |v_out e2_i - v_in e1_i|``.
With ``alpha = max_i dv_i / A_i`` and ``beta = max_i dv_i / J_i`` the shortest
T for which one shape fits every axis is ``alpha + beta / alpha`` (phi =
beta / (alpha^2 + beta)) when ``beta <= alpha^2`` and ``2 sqrt(beta)`` (phi =
1/2) otherwise.  This replaces the seed's appendix C scaling, which lets a
non-dominant axis exceed its own jerk or acceleration limit when the limits
differ per axis.  The velocity is a convex combination of the end
velocities, so the velocity limits hold whenever both blend speeds respect
the adjacent segments' track limits.

Because s is point-symmetric the blend starts at ``p - e1 * v_in * T / 2``,
ends at ``p + e2 * v_out * T / 2`` and stays inside the triangle of those two
points and p, hence inside the sphere of radius ``max(v_in, v_out) * T / 2``.

The shape is a ramp of the normalised speed s from 0 to 1 with
acceleration limit 1 / alpha and jerk limit 1 / beta: the constant-jerk
kernel's ramp (:func:`~pickplace_ros.planner.kernel.ramp_phases` takes
exactly these ratios).

Choosing the speeds needs an admissibility test that only gets easier as a
speed drops.  The exact T is not monotone in the speeds (on a shallow corner
dv vanishes as v_in -> v_out), so speed selection uses the monotone bound
:func:`bound_time`, the largest T over all lower speed pairs; the blend that is
finally built uses the exact T, which is never longer, so it fits too.
"""

import math

import numpy as np

from .kernel import phase_cubics_many, ramp_duration, ramp_shape, ramp_shape_many
from .tolerances import (BLEND_BACKOFF_SLACK, BLEND_SCALE_SLACK, BLEND_SPEED_MAX_STEPS,
                         BLEND_SPEED_PRECISION)
from .trajectory import TrackPieces


class Corner:
    """
    One corner's geometry and limits, prepared for repeated speed queries.

    e1, e2: (D,) unit directions in and out; amax, jmax: (D,) per-axis
    limits; eps_in, eps_out: how far the blend may reach back along e1 and
    forward along e2 (both the blend radius for a plain sphere; with
    orientation they also encode the orientation zone).  The speed queries
    run in the planner's sequential sweeps, so they use scalar arithmetic
    over the few axes rather than numpy on tiny arrays.
    """

    def __init__(self, e1, e2, amax, jmax, eps_in, eps_out):
        self.e1 = np.asarray(e1, dtype=float)
        self.e2 = np.asarray(e2, dtype=float)
        self.eps_in = float(eps_in)
        self.eps_out = float(eps_out)
        self._axes = [(float(x1), float(x2), abs(float(x1)), abs(float(x2)), 1.0 / float(a),
                       1.0 / float(j)) for x1, x2, a, j in zip(self.e1, self.e2, amax, jmax)]

    def ratios(self, v_in, v_out):
        """Return (alpha, beta) = (max_i dv_i / A_i in s, max_i dv_i / J_i in s^2)."""
        alpha = beta = 0.0
        for x1, x2, _, _, ia, ij in self._axes:
            dv = abs(v_out * x2 - v_in * x1)
            alpha = max(alpha, dv * ia)
            beta = max(beta, dv * ij)
        return alpha, beta

    def exact_time(self, v_in, v_out):
        """Return the duration T in s of the blend from v_in to v_out (speeds in units/s)."""
        return ramp_duration(*self.ratios(v_in, v_out))

    def bound_time(self, v_in, v_out):
        """
        Monotone upper bound of the blend time, in s.

        The per-axis velocity change is bounded by its largest value over
        the rectangle [0, v_in] x [0, v_out] (a convex function peaks at a
        vertex), so the result never decreases when a speed grows.
        """
        return _free_time(v_out, *_fixed_terms(self._axes, v_in, True))

    def reach(self, v_in, v_out):
        """Reserved distances (d_in, d_out) along e1 and e2 under the bound time."""
        t = self.bound_time(v_in, v_out)
        return 0.5 * v_in * t, 0.5 * v_out * t

    @property
    def blocked(self):
        """Whether no blend fits at all (the motion stops at the corner)."""
        return self.eps_in <= 0.0 and self.eps_out <= 0.0

    def _excess(self, fixed, free, out=True):
        """
        Largest reserved distance over its budget: <= 0 when the pair is admissible.

        The pair is (v_in, v_out) = (fixed, free) when out, else (free, fixed).
        """
        v_in, v_out = (fixed, free) if out else (free, fixed)
        half = 0.5 * self.bound_time(v_in, v_out)
        return max(v_in * half - self.eps_in, v_out * half - self.eps_out)

    def joint_scale(self, cap_in, cap_out):
        """
        Largest lam in [0, 1] with (lam cap_in, lam cap_out) admissible.

        Under a common scale alpha and beta scale linearly, so the reserved
        distance grows monotonically with lam and has a closed form.
        """
        if (cap_in > 0.0 and self.eps_in <= 0.0) or (cap_out > 0.0 and self.eps_out <= 0.0):
            return 0.0
        # Budgets normalised to 1: the binding side's speed over its budget.
        m = max(cap_in / self.eps_in if cap_in > 0.0 else 0.0,
                cap_out / self.eps_out if cap_out > 0.0 else 0.0)
        if m <= 0.0:
            return 1.0
        a0 = b0 = 0.0
        for x1, x2, a1, a2, ia, ij in self._axes:
            dv = max(abs(cap_out * x2 - cap_in * x1), cap_in * a1, cap_out * a2)
            a0 = max(a0, dv * ia)
            b0 = max(b0, dv * ij)
        if a0 <= 0.0:
            return 1.0
        lam_switch = b0 / (a0 * a0)
        # Reserved distance m * lam * T(lam) / 2 on each branch.
        if lam_switch < 1.0 and m * lam_switch * (lam_switch * a0 + b0 / a0) <= 2.0:
            q = b0 * m / a0
            lam = (-q + math.sqrt(q * q + 8.0 * a0 * m)) / (2.0 * a0 * m)
        else:
            lam = (1.0 / (m * math.sqrt(b0))) ** (2.0 / 3.0)
        lam = min(1.0, lam * (1.0 - BLEND_SCALE_SLACK))
        # Guard the closed form against rounding: the result must fit.
        while lam > 0.0 and self._excess(lam * cap_in, lam * cap_out) > 0.0:
            lam *= 1.0 - BLEND_BACKOFF_SLACK
        return lam

    def max_speed(self, fixed, cap, side):
        """
        Largest free speed in [0, cap] that fits with the other speed fixed.

        side 'out': v_in = fixed, find v_out; side 'in': v_out = fixed, find
        v_in.  Returns None when even 0 does not fit (the fixed speed alone
        is too fast for the sphere); see :func:`search_speed`.
        """
        eps_fixed, eps_free = ((self.eps_in, self.eps_out) if side == 'out'
                               else (self.eps_out, self.eps_in))
        return search_speed(self._axes, fixed, cap, side == 'out', eps_fixed, eps_free)


class Corners:
    """
    Every inner corner of a path: arrays for the queries made on all at once.

    Built from a :class:`~pickplace_ros.planner.path.Path` with M
    waypoints: points, e1, e2 (M - 2, D), the per-axis reciprocal limits
    inv_a, inv_j (M - 2, D) in force in each blend (the corner limits where
    there are some), and ``each``, a list (M) of None (the ends) or the
    scalar :class:`Corner` at each waypoint, for the sequential sweeps.
    Row r holds the corner at waypoint r + 1.
    """

    def __init__(self, path):
        _, a_max, j_max = path.corner_limit_stack()
        self.points = path.points[1:-1]
        self.e1 = path.directions[:-1]
        self.e2 = path.directions[1:]
        self.inv_a = 1.0 / a_max
        self.inv_j = 1.0 / j_max
        self.eps_in = np.asarray(path.eps_in[1:-1], dtype=float)
        self.eps_out = np.asarray(path.eps_out[1:-1], dtype=float)
        #: (M,) whether no blend fits at the waypoint (Corner.blocked; the ends: False).
        self.blocked = [False] + ((self.eps_in <= 0.0) & (self.eps_out <= 0.0)).tolist() + [
            False]
        self.each = _CornerList(self)

    def _search_out(self, rows, v_in):
        """Return the _SpeedSearch of v_out at the corners in rows (R,), v_in (R,) fixed."""
        e1, e2 = self.e1[rows], self.e2[rows]
        # _fixed_terms with v_in fixed: per axis (y, c, b) = (e2, v_in e1, |e2|), k = v_in |e1|.
        terms = (e2, v_in[:, None] * e1, np.abs(e2), self.inv_a[rows], self.inv_j[rows])
        k = v_in[:, None] * np.abs(e1)
        alpha0 = np.maximum(0.0, np.max(k * terms[3], axis=1, initial=0.0))
        beta0 = np.maximum(0.0, np.max(k * terms[4], axis=1, initial=0.0))
        return _SpeedSearch(terms, alpha0, beta0, v_in, self.eps_in[rows], self.eps_out[rows])

    def joint_scales(self, cap_in, cap_out):
        """Return (M - 2,) Corner.joint_scale of every corner; caps (M - 2,) in units/s."""
        count = cap_in.size
        eps_in, eps_out = self.eps_in, self.eps_out
        with np.errstate(divide='ignore', invalid='ignore'):
            zero = ((cap_in > 0.0) & (eps_in <= 0.0)) | ((cap_out > 0.0) & (eps_out <= 0.0))
            m = np.maximum(np.where(cap_in > 0.0, cap_in / eps_in, 0.0),
                           np.where(cap_out > 0.0, cap_out / eps_out, 0.0))
            dv = np.maximum(np.maximum(np.abs(cap_out[:, None] * self.e2
                                              - cap_in[:, None] * self.e1),
                                       cap_in[:, None] * np.abs(self.e1)),
                            cap_out[:, None] * np.abs(self.e2))
            a0 = np.maximum(0.0, np.max(dv * self.inv_a, axis=1, initial=0.0))
            b0 = np.maximum(0.0, np.max(dv * self.inv_j, axis=1, initial=0.0))
            lam_switch = b0 / (a0 * a0)
            quad = (lam_switch < 1.0) & (m * lam_switch * (lam_switch * a0 + b0 / a0) <= 2.0)
            q = b0 * m / a0
            lam_quad = (-q + np.sqrt(q * q + 8.0 * a0 * m)) / (2.0 * a0 * m)
            # The power as Corner.joint_scale takes it (Python's float power, not numpy's).
            base = (1.0 / (m * np.sqrt(b0))).tolist()
            lam_pow = np.array([x ** (2.0 / 3.0) if x == x else x for x in base])
        lam = np.minimum(1.0, np.where(quad, lam_quad, lam_pow) * (1.0 - BLEND_SCALE_SLACK))
        lam = np.where(zero, 0.0, np.where((m <= 0.0) | (a0 <= 0.0), 1.0, lam))
        # Guard the closed form against rounding: the result must fit.
        rows = np.flatnonzero(~zero & (m > 0.0) & (a0 > 0.0) & (lam > 0.0))
        while rows.size:
            v_in = lam[rows] * cap_in[rows]
            over = self._search_out(rows, v_in).excess(lam[rows] * cap_out[rows],
                                                       np.arange(rows.size)) > 0.0
            rows = rows[over]
            lam[rows] *= 1.0 - BLEND_BACKOFF_SLACK
            rows = rows[lam[rows] > 0.0]
        return lam[:count]

    def ratios(self, rows, v_in, v_out):
        """Return (alpha, beta) (R,): Corner.ratios of the corners in rows (R,) at once."""
        size = np.abs(v_out[:, None] * self.e2[rows] - v_in[:, None] * self.e1[rows])
        return (np.maximum(0.0, np.max(size * self.inv_a[rows], axis=1, initial=0.0)),
                np.maximum(0.0, np.max(size * self.inv_j[rows], axis=1, initial=0.0)))

    def exact_time(self, rows, v_in, v_out):
        """Return (R,) Corner.exact_time of the corners in rows (R,), speeds (R,), in s."""
        t_jerk, t_edge = ramp_shape_many(*self.ratios(rows, v_in, v_out))
        return t_jerk + t_edge

    def max_speeds_out(self, rows, v_in, cap):
        """
        Return (R,) Corner.max_speed(v_in, cap, 'out') of the corners in rows, NaN for None.

        rows, v_in, cap: (R,).  The same regula falsi, step for step on
        every corner until its own bracket is narrow enough, so each result
        is the scalar search's bit for bit.
        """
        v_in = np.asarray(v_in, dtype=float)
        return self._search_out(rows, v_in).run(np.asarray(cap, dtype=float))

    def reaches(self, rows, v_in, v_out):
        """
        Return (d_in, d_out) (R,): Corner.reach of the corners in rows (R,) at once, bit for bit.

        v_in, v_out: (R,) blend speeds (units/s); the distances are the
        lengths reserved along e1 and e2 under the bound time.
        """
        v_in = np.asarray(v_in, dtype=float)
        v_out = np.asarray(v_out, dtype=float)
        t = self._search_out(rows, v_in).times(v_out, np.arange(v_in.size))
        return 0.5 * v_in * t, 0.5 * v_out * t

    def pieces(self, v_in, v_out):
        """
        Return the exact blends at every corner: (d_in, d_out (M - 2,), durations, coeffs, owner).

        v_in, v_out: (M - 2,) blend speeds (units/s).  d_in, d_out are the
        lengths each blend takes along e1 and e2 (Corner.exact_time's);
        durations (Q,) s, the pieces (Q) as
        :class:`~pickplace_ros.planner.trajectory.TrackPieces`, owner (Q,)
        their row.  Per blend the position is ``start + e1 v_in t + dv sigma(t)``,
        sigma the integral of the scalar shape s (a 1-D constant-jerk
        motion), from ``p - e1 d_in`` to ``p + e2 d_out``; a corner whose
        speeds need no blend has no pieces.
        """
        count = self.e1.shape[0]
        v_in = np.asarray(v_in, dtype=float)
        v_out = np.asarray(v_out, dtype=float)
        t_jerk, t_edge = ramp_shape_many(*self.ratios(np.arange(count), v_in, v_out))
        t_blend = t_jerk + t_edge
        d_in, d_out = 0.5 * v_in * t_blend, 0.5 * v_out * t_blend
        rows = np.flatnonzero(t_jerk > 0.0)
        t_jerk, t_const, v0 = t_jerk[rows], (t_edge - t_jerk)[rows], v_in[rows]
        e1 = self.e1[rows]
        dv = v_out[rows, None] * self.e2[rows] - v0[:, None] * e1
        # The shape's jerk: s rises by 1 over the ramp, 1 = jerk t_jerk (t_jerk + t_const).
        jerk = 1.0 / (t_jerk * (t_jerk + t_const))
        durations = np.stack([t_jerk, t_const, t_jerk], axis=1)
        zeros = np.zeros(rows.size)
        shape, kept = phase_cubics_many(durations, np.stack([jerk, zeros, -jerk], axis=1),
                                        zeros)
        cruise, _ = phase_cubics_many(durations, np.zeros_like(durations), v0)
        x0 = self.points[rows] - e1 * (0.5 * v0 * (2.0 * t_jerk + t_const))[:, None]
        owner = np.broadcast_to(rows[:, None], kept.shape)[kept]
        ref = np.broadcast_to(np.arange(rows.size)[:, None], kept.shape)[kept]
        pieces = TrackPieces(ref, cruise[kept], e1, x0, shape[kept], dv)
        return d_in, d_out, durations[kept], pieces, owner


class _CornerList:
    """
    Corners.each: a list (M) of None (the ends) or the scalar Corner at each waypoint.

    Each Corner is built when first asked for: the sweeps take most corners'
    outcome from the batch and never ask.
    """

    def __init__(self, corners):
        self._corners = corners
        self._made = {}

    def __len__(self):
        """Return M, the number of waypoints."""
        return len(self._corners.blocked)

    def __getitem__(self, m):
        """Return the Corner at waypoint m, None at the ends."""
        if not 0 < m < len(self) - 1:
            if -len(self) <= m < len(self):
                return None
            raise IndexError(m)
        made = self._made.get(m)
        if made is None:
            made = self._made[m] = self._corner(m)
        return made

    def _corner(self, m):
        """Return a new scalar Corner at waypoint m (1 <= m <= M - 2) of the Corners."""
        every, r = self._corners, m - 1
        corner = Corner.__new__(Corner)
        corner.e1, corner.e2 = every.e1[r], every.e2[r]
        corner.eps_in, corner.eps_out = float(every.eps_in[r]), float(every.eps_out[r])
        # Corner's axis table from lists (the same values as Corner() computes, built faster).
        columns = (every.e1[r], every.e2[r], np.abs(every.e1[r]), np.abs(every.e2[r]),
                   every.inv_a[r], every.inv_j[r])
        corner._axes = list(zip(*(c.tolist() for c in columns)))
        return corner


class _SpeedSearch:
    """search_speed on many corners at once (see Corners.max_speeds_out); arrays (R, D), (R,)."""

    def __init__(self, terms, alpha0, beta0, fixed, eps_fixed, eps_free):
        self.terms = terms
        self.alpha0, self.beta0 = alpha0, beta0
        self.fixed, self.eps_fixed, self.eps_free = fixed, eps_fixed, eps_free

    def times(self, x, rows):
        """Return _free_time elementwise (s) at free speeds x for the corners in rows."""
        y, c, b, ia, ij = (t[rows] for t in self.terms)
        dv = np.maximum(np.abs(x[:, None] * y - c), x[:, None] * b)
        alpha = np.maximum(self.alpha0[rows], np.max(dv * ia, axis=1, initial=0.0))
        beta = np.maximum(self.beta0[rows], np.max(dv * ij, axis=1, initial=0.0))
        t_jerk, t_edge = ramp_shape_many(alpha, beta)
        return t_jerk + t_edge

    def excess(self, x, rows):
        """Return _free_excess elementwise at free speeds x for the corners in rows."""
        half = 0.5 * self.times(x, rows)
        return np.maximum(self.fixed[rows] * half - self.eps_fixed[rows],
                          x * half - self.eps_free[rows])

    def run(self, cap):
        """Return the largest admissible free speed in [0, cap] (R,) per corner, NaN for None."""
        count = cap.size
        everyone = np.arange(count)
        f_hi = self.excess(cap, everyone)
        f_lo = self.excess(np.zeros(count), everyone)
        out = np.where(f_hi <= 0.0, cap, np.where(f_lo > 0.0, np.nan, 0.0))
        act = np.flatnonzero((f_hi > 0.0) & ~(f_lo > 0.0))
        lo, hi = np.zeros(act.size), cap[act].copy()
        f_lo, f_hi = f_lo[act], f_hi[act]
        side = np.zeros(act.size)
        width = hi - lo
        for _ in range(BLEND_SPEED_MAX_STEPS):
            going = ~(hi - lo <= BLEND_SPEED_PRECISION * cap[act])
            out[act[~going]] = lo[~going]
            act, lo, hi, f_lo, f_hi, side, width = (
                z[going] for z in (act, lo, hi, f_lo, f_hi, side, width))
            if act.size == 0:
                break
            with np.errstate(divide='ignore', invalid='ignore'):
                x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            x = np.where(~((lo < x) & (x < hi)) | (hi - lo > 0.5 * width), 0.5 * (lo + hi), x)
            width = hi - lo
            fx = self.excess(x, act)
            ok = fx <= 0.0
            f_hi = np.where(ok & (side == -1.0), f_hi * 0.5, f_hi)
            f_lo = np.where(~ok & (side == 1.0), f_lo * 0.5, f_lo)
            lo, f_lo = np.where(ok, x, lo), np.where(ok, fx, f_lo)
            hi, f_hi = np.where(ok, hi, x), np.where(ok, f_hi, fx)
            side = np.where(ok, -1.0, 1.0)
        out[act] = lo
        return out


def _fixed_terms(table, fixed, out):
    """
    Split Corner.bound_time's per-axis terms for one fixed speed: (axes, alpha0, beta0).

    table: a Corner's axis table.  With the free speed x, axis i's bound is
    ``max(|x y_i - c_i|, x b_i, k_i)`` (k_i the fixed speed's own term);
    axes holds (y_i, c_i, b_i, 1 / A_i, 1 / J_i), and alpha0, beta0 are the
    largest k_i / A_i and k_i / J_i, so each evaluation in the speed search
    loops over fewer terms and gives bound_time's value bit for bit
    (rounding is monotone, so the max of the scaled terms is the scaled max).
    """
    axes = []
    alpha0 = beta0 = 0.0
    for x1, x2, a1, a2, ia, ij in table:
        if out:
            axes.append((x2, fixed * x1, a2, ia, ij))
            k = fixed * a1
        else:
            axes.append((x1, fixed * x2, a1, ia, ij))
            k = fixed * a2
        alpha0 = max(alpha0, k * ia)
        beta0 = max(beta0, k * ij)
    return axes, alpha0, beta0


def search_speed(table, fixed, cap, out, eps_fixed, eps_free):
    """
    Return Corner.max_speed: the largest admissible free speed in [0, cap], or None.

    table: the Corner's axis table; out: whether the free speed is v_out;
    eps_fixed, eps_free: the budgets of the fixed and the free side.  The
    admissible set is an interval [0, v*] (the bound is monotone); regula
    falsi with the Illinois correction brackets v* and returns the
    admissible end, to BLEND_SPEED_PRECISION relative to cap.
    """
    axes, alpha0, beta0 = _fixed_terms(table, fixed, out)
    f_hi = _free_excess(cap, axes, alpha0, beta0, fixed, eps_fixed, eps_free)
    if f_hi <= 0.0:
        return cap
    f_lo = _free_excess(0.0, axes, alpha0, beta0, fixed, eps_fixed, eps_free)
    if f_lo > 0.0:
        return None
    lo, hi = 0.0, cap
    side_kept = 0
    width = hi - lo
    for _ in range(BLEND_SPEED_MAX_STEPS):
        if hi - lo <= BLEND_SPEED_PRECISION * cap:
            break
        x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        # Where the excess is flat (the fixed speed dominates), false
        # position crawls: bisect whenever the bracket did not halve.
        if not lo < x < hi or hi - lo > 0.5 * width:
            x = 0.5 * (lo + hi)
        width = hi - lo
        fx = _free_excess(x, axes, alpha0, beta0, fixed, eps_fixed, eps_free)
        if fx <= 0.0:
            lo, f_lo = x, fx
            if side_kept == -1:
                f_hi *= 0.5
            side_kept = -1
        else:
            hi, f_hi = x, fx
            if side_kept == 1:
                f_lo *= 0.5
            side_kept = 1
    return lo


def _free_time(x, axes, alpha, beta):
    """
    Return Corner.bound_time in s with the free speed x, from Corner._fixed_terms.

    axes, alpha, beta as _fixed_terms returns them.  Inline comparisons:
    this is the speed search's innermost evaluation.
    """
    for y, c, b, ia, ij in axes:
        dv = x * y - c
        if dv < 0.0:
            dv = -dv
        w = x * b
        if w > dv:
            dv = w
        if dv * ia > alpha:
            alpha = dv * ia
        if dv * ij > beta:
            beta = dv * ij
    t_jerk, t_edge = ramp_shape(alpha, beta)
    return t_jerk + t_edge


def _free_excess(x, axes, alpha, beta, fixed, eps_fixed, eps_free):
    """Return Corner._excess with the free speed x (see _free_time)."""
    half = 0.5 * _free_time(x, axes, alpha, beta)
    return max(fixed * half - eps_fixed, x * half - eps_free)
