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
A jerk-limited stop: along the path (a path brake or a time-scaling), else a per-axis brake.

Stopping a running trajectory x(t) at t_stop must keep the position,
velocity and acceleration continuous (the controller follows the setpoints),
stay on the planned geometric path (the blends were chosen to clear
obstacles) and respect every axis's velocity, acceleration and jerk limit.
A time-scaling of the remaining path does all three::

    y(t_b + tau) = x(sigma(tau)),   sigma(0) = t_b, sigma'(0) = 1, sigma''(0) = 0

    y'   = x' s
    y''  = x'' s^2 + x' s'
    y''' = x''' s^3 + 3 x'' s s' + x' s''        with s = sigma'

where s falls from 1 to 0 along a jerk-limited S-curve (jerk -J_s, 0, +J_s;
peak deceleration A_s).  The velocity limits hold for any such s (0 <= s <=
1); acceleration and jerk need (A_s, J_s) small enough, and where the plan
is itself at an acceleration or jerk limit with the adverse sign (braking
hard already, or in a jerk phase) no S-curve can start at once.  So the stop
follows the plan from t_stop to a braking start t_b >= t_stop (t_stop
itself or a later piece boundary of the plan) and scales (A_s, J_s) =
lambda (A0, J0), with A0 = min_i A_i / |x'_i(t_b)| and J0 = min_i J_i /
|x'_i(t_b)| (the fastest stop on a straight line at constant speed, lambda =
1).  The search takes, over those braking starts, the largest lambda (to a
relative 0.2 %) for which the limits hold on a dense check, and keeps the
earliest rest.  The result is therefore "as fast as a time-scaling of the
planned path by this S-curve family allows", not a time-optimal stop.

Its limit: where the plan runs at a jerk limit with the adverse sign (x'''
= +J while x'' < 0, say), 3 x'' s s' adds to x''' s^3, and near the braking
start |s'| / (1 - s) ~ 2 / tau for every S-curve with s'(0) = 0; such a
phase must therefore come well after braking starts.  On densely blended
paths (waypoints millimetres apart) these phases recur every few
milliseconds and no braking start exists.  The search tries MAX_STARTS
starts and MAX_BRAKING s of braking at most.

The brake re-planned along the path (:mod:`~pickplace_ros.planner.path_brake`)
lifts the S-curve's rigidity: a path speed of any shape, from a phase-plane
LP over the remaining path, which follows the plan through the phases where
braking cannot start and brakes between them.  It is tried first (unless
the plan's own rest is already as early as the per-axis brake's, which no
stop can beat), and its rest bounds the time-scaling search after it; the
earlier rest of the two is kept (method 'path-brake' or 'time-scaling').
The search's cost is mostly the plan's sampling (a fixed cost per call),
so before it the scales it would try first at every start (MAX_STARTS of
them) are checked in one sampling; the starts where all fail (the usual
case once the path brake has rested early) are not searched.

The fallback that always exists: every axis braked from its state at
t_stop by its own time-optimal jerk-limited profile
(:mod:`~pickplace_ros.planner.braking`), which keeps every per-axis limit
from any state within them but leaves the path.  The stop is the path
brake, the time-scaling (or the plan's own next rest) if one rests within
PATH_PREFERENCE times the brake's time of t_stop, else the brake; the
result says which (``method``), when it rests (``rest_time``) and how far
the brake may stray from the remaining path (``path_deviation``, an upper
bound from samples, see :func:`path_deviation`; 0.0 along the path).  The
per-axis brake is left for the stops where the LP finds no rest within its
horizon (4 brake durations) or the dense check rejects its result at every
margin.

The dense check evaluates y', y'', y''' analytically (from the plan's own
derivatives) at CHECK_RATE samples per second of braking, CHECKS_PER_PHASE
inside every phase of the curve, at its phase changes (both sides, the plan
read on the same side) and where sigma crosses a piece boundary of the plan
(both sides), and accepts a peak of at most (1 + LIMIT_SLACK) times
each limit (the plan's own values at its limits carry rounding of that
order).

Pose plans (PoseTrajectory) stop the same way: y(t) = X(sigma(t)) on the
6-D plan, the orientation read at sigma, and the true angular rates
compose like the linear ones (omega is linear in the rate of the rotation
coordinates, so omega_y = omega_x(sigma) s, and so on by the chain rule);
the limits checked are the 6 of the pose plan, on the true angular rates.

If the plan comes to rest (at its place, or at a waypoint of the stop mode)
before any braking would, that rest is the stop.  Pose plans brake their
linear axes and their true angular rates per axis; the orientation is then
integrated from the angular velocity.  The plan's motion from t =
0 to t_stop is kept unchanged: the stop is a trajectory on the plan's time
base (sample(t) for t <= t_stop is the plan's), so a stream that has
published samples k / rate <= t_stop continues with the same k.
"""

import math

import numpy as np

from .braking import Brake
from .interface import first_of, MotionTrajectory
from .kernel import phase_cubics, ramp_phases, ramp_time
from .path_brake import path_brake
from .tolerances import (DIVISOR_FLOOR, LEFT_SIDE_PRECISION, LIMIT_SLACK, REST_PRECISION,
                         STOP_SCALE_PRECISION, STOP_SPEED_PRECISION)

#: Samples per second of braking in the dense limit check of the result (Hz).
CHECK_RATE = 5000.0
#: Bisection steps for the slowest S-curve within a budget (on its closed-form duration).
BUDGET_STEPS = 40
#: Samples inside every phase of a braking curve in the dense check, besides the rate's.
CHECKS_PER_PHASE = 8
#: Samples per second in the checks while searching (Hz); the result is checked at CHECK_RATE.
SEARCH_RATE = 1000.0
#: The largest scale tried, lambda (A0, J0): a plan that is slowing down by
#: itself allows braking harder than its current speed suggests.
MAX_SCALE = 8.0
#: Braking starts tried (t_stop and the next plan boundaries): a plan whose every piece is
#: at a jerk limit (dense blends) admits no braking start, and trying each of its 100,000
#: boundaries would take hours.  Since the per-axis brake always exists, 8 (not 32): the
#: search is most of a stop's cost, and a node computes the stop while the stream runs.
MAX_STARTS = 8
#: Longest braking considered (s); a stop that needs longer is none (see StopTrajectory.found).
MAX_BRAKING = 3.0
#: A stop along the path is kept if it rests within this many times the per-axis brake's
#: time (from t_stop): staying on the path (no deviation) is worth a somewhat longer stop.
PATH_PREFERENCE = 10.0
#: The path brake is tried where the best time-scaling rests later than the per-axis
#: brake's time (a lower bound of every stop) by more than this fraction of it.
PATH_BRAKE_GAIN = 0.01
#: Samples of the brake and of the plan in the deviation measure (see path_deviation).
DEVIATION_SAMPLES = 801
#: The part of the remaining plan the brake is compared with, in brake durations from t_stop.
DEVIATION_WINDOW = 3.0
#: Every DEVIATION_STRIDE-th brake sample is compared with the whole of that part, the
#: others with DEVIATION_BAND segments either side of their coarse neighbours' nearest ones
#: (see _distance_to_polyline): 801 x 800 point-segment distances took ~0.4 s of a stop.
DEVIATION_STRIDE = 16
DEVIATION_BAND = 8
#: Points of the S-curve's sigma(tau) table that locate where sigma crosses a plan boundary
#: (linear interpolation; 2^11 + 1 points: crossing times to ~1e-7 of the braking time).
CROSSING_GRID = 2049


def _left(t):
    """Return times just before t (s): the left-hand piece at a piece boundary."""
    return t - LEFT_SIDE_PRECISION * np.maximum(1.0, np.abs(t))


class SCurve:
    """
    The speed factor s = sigma' falling from 1 to 0 with jerk -J_s, 0, +J_s.

    a_s: peak |s'| in 1/s; j_s: |s''| in 1/s^2 (both > 0).  When
    a_s^2 / j_s > 1 the constant phase vanishes and the peak is sqrt(j_s).
    duration: T in s; distance: sigma(T) - sigma(0) = T / 2 in s (s is
    point-symmetric about T / 2).
    """

    def __init__(self, a_s, j_s):
        # s falls by 1 along a ramp with limits a_s, j_s: the kernel's ramp of size 1.
        t_jerk, t_const = ramp_phases(1.0 / a_s, 1.0 / j_s)
        # Per kept phase the cubic sigma - sigma(0) = r0 + r1 u + r2 u^2 + r3 u^3.
        durations, rows, _ = phase_cubics((t_jerk, t_const, t_jerk), (-j_s, 0.0, j_s), 1.0)
        self.durations = np.array(durations)
        self._rows = np.array(rows)
        self.starts = np.concatenate(([0.0], np.cumsum(self.durations)[:-1]))
        self.duration = float(self.durations.sum())
        self.distance = 0.5 * self.duration
        #: Plan times its pieces are tied to (a PathCurve's knots): none.
        self.plan_knots = np.zeros(0)

    @staticmethod
    def duration_of(a_s, j_s):
        """Return T in s for (a_s, j_s) without building the curve."""
        return ramp_time(1.0, a_s, j_s)

    def state(self, tau, side='right'):
        """
        Return (sigma - sigma(0), s, s', s'') at times tau (K,) in s from the braking start.

        side: which phase to take exactly at a phase change ('right' or
        'left').  Times are clipped to [0, T].  Shapes (K,).
        """
        tau = np.clip(tau, 0.0, self.duration)
        idx = np.clip(np.searchsorted(self.starts, tau, side=side) - 1, 0, self.starts.size - 1)
        u = np.clip(tau - self.starts[idx], 0.0, self.durations[idx])
        r0, r1, r2, r3 = self._rows[idx].T
        sigma = r0 + u * (r1 + u * (r2 + u * r3))
        s = np.maximum(r1 + u * (2.0 * r2 + 3.0 * u * r3), 0.0)
        ds = 2.0 * r2 + 6.0 * r3 * u
        dds = 6.0 * r3
        return sigma, s, ds, dds

    def along(self, t_b, tau, side='right'):
        """Return (sigma (K,) plan time s, s, s', s'') at tau (K,) s of braking from t_b."""
        sigma, s, ds, dds = self.state(tau, side)
        return t_b + sigma, s, ds, dds


def _compose(rates, s, ds, dds):
    """Return (y', y'', y''') (K, D) of y = x(sigma) from x's (v, a, j) (K, D) and s, s', s''."""
    xv, xa, xj = rates
    s = s[:, None]
    ds = ds[:, None]
    dds = dds[:, None]
    return (xv * s,
            xa * s * s + xv * ds,
            xj * s * s * s + 3.0 * xa * s * ds + xv * dds)


class _Problem:
    """A plan, its limits and the check settings, for the braking search."""

    def __init__(self, traj, limits, rate):
        self.traj = traj
        self.limits = limits
        self.vmax = np.asarray(limits.velocity, dtype=float)
        self.amax = np.asarray(limits.acceleration, dtype=float)
        self.jmax = np.asarray(limits.jerk, dtype=float)
        self.rate = float(rate)
        self.bounds = np.asarray(traj.piece_boundaries, dtype=float)

    def within(self, derivs):
        """Return (K,) True where (y', y'', y''') (K, D) keep every limit up to LIMIT_SLACK."""
        top = 1.0 + LIMIT_SLACK
        ok = np.ones(derivs[0].shape[0], dtype=bool)
        for y, lim in zip(derivs, (self.vmax, self.amax, self.jmax)):
            ok &= np.all(np.abs(y) <= lim * top, axis=1)
        return ok

    def check_points(self, t_b, curve, rate):
        """
        Return the dense check points of braking from t_b with curve.

        A list of (sigma (K,), s, s', s'') with the plan's derivatives taken
        on the right of sigma, and one list entry with them on the left (at
        the plan's piece boundaries crossed).
        """
        n = max(2, int(math.ceil(curve.duration * rate)) + 1)
        # And CHECKS_PER_PHASE inside every phase of the curve: a short stop (a path brake from
        # near rest lasts ~1 ms) would otherwise be checked at a handful of points only.
        inside = (np.arange(1, CHECKS_PER_PHASE + 1) / (CHECKS_PER_PHASE + 1.0))[None, :]
        tau = np.union1d(np.linspace(0.0, curve.duration, n),
                         (curve.starts[:, None] + curve.durations[:, None] * inside).ravel())
        grid = curve.along(t_b, tau)
        points = [grid]
        # Both sides of the curve's own phase changes (s'' jumps there), the plan read on the
        # same side (a path brake's phase changes include the plan's boundaries).
        inner = curve.starts[1:]
        for side in ('left', 'right'):
            sig, s, ds, dds = curve.along(t_b, inner, side)
            points.append((_left(sig) if side == 'left' else sig, s, ds, dds))
        # Where sigma crosses a piece boundary of the plan, both sides (the curve's own knots
        # at plan boundaries are phase changes, above).
        sigma_grid = grid[0]
        crossed = self.bounds[(self.bounds > t_b) & (self.bounds < sigma_grid[-1])]
        crossed = crossed[~np.isin(crossed, curve.plan_knots)]
        left = None
        if crossed.size:
            tau_c = np.interp(crossed, sigma_grid, tau)
            sig, s, _, _ = curve.state(tau_c)
            # One Newton step on sigma(tau) = boundary (s > 0 before the end).
            tau_c = tau_c - (t_b + sig - crossed) / np.maximum(s, DIVISOR_FLOOR)
            _, s, ds, dds = curve.state(tau_c)
            points.append((crossed, s, ds, dds))
            left = (_left(crossed),) + curve.state(tau_c, 'left')[1:]
        return points, left

    def feasible(self, t_b, curve, rate):
        """Return True if braking from t_b along curve keeps every limit, checked at rate (Hz)."""
        return self.feasible_each([(t_b, curve)], rate)[0]

    def violation(self, t_b, curve, rate):
        """Return the least plan time (s) where braking from t_b along curve fails, or None."""
        sigma, ok, _ = self._checked([(t_b, curve)], rate)
        return None if ok.all() else float(sigma[~ok].min())

    def feasible_each(self, brakes, rate):
        """
        Return [bool]: for each (t_b, curve) of brakes, whether it keeps every limit.

        Checked at rate (Hz), the plan sampled once for all (its per-call
        cost is most of a short check's).
        """
        _, ok, sizes = self._checked(brakes, rate)
        ends = np.cumsum(sizes)
        return [bool(ok[end - size:end].all()) for end, size in zip(ends.tolist(), sizes)]

    def _checked(self, brakes, rate):
        """
        Return (sigma (K,) s, ok (K,), sizes [int]) at every check point of brakes.

        sizes: how many of the K points are each brake's, in order.
        """
        parts = []
        for t_b, curve in brakes:
            points, left = self.check_points(t_b, curve, rate)
            parts.append(points if left is None else points + [left])
        sizes = [sum(p[0].size for p in points) for points in parts]
        flat = [p for points in parts for p in points]
        sigma = np.concatenate([p[0] for p in flat])
        s, ds, dds = (np.concatenate([p[k] for p in flat]) for k in (1, 2, 3))
        return sigma, self.within(_compose(self.traj.rates(sigma), s, ds, dds)), sizes

    def scale_base(self, xv):
        """Return (A0, J0) in 1/s, 1/s^2: the straight-line stop at velocity xv (D,)."""
        speed = np.maximum(np.abs(xv), STOP_SPEED_PRECISION * self.vmax)
        return float(np.min(self.amax / speed)), float(np.min(self.jmax / speed))

    def jerk_cap(self, rates):
        """
        Return the largest J_s the start of braking allows (s^-2; 0: cannot brake here).

        rates: the plan's (v, a, j) (D,) there.  Just after the start
        y''' = x''' - x' J_s must keep the jerk limit, and an axis at its
        acceleration limit must not be pushed beyond it.
        """
        xv, xa, xj = rates
        cap = math.inf
        top = self.jmax * (1.0 + LIMIT_SLACK)
        for i in range(xv.size):
            if xv[i] == 0.0:
                continue
            # |xj - xv J_s| <= top  <=>  J_s within [(xj - top) / xv, (xj + top) / xv].
            hi = max((xj[i] - top[i]) / xv[i], (xj[i] + top[i]) / xv[i])
            cap = min(cap, hi)
            if abs(xa[i]) >= self.amax[i] * (1.0 - LIMIT_SLACK):
                # y'' moves at rate xj - xv J_s: it must not push |y''| outward.
                sign = math.copysign(1.0, xa[i])
                if sign * xv[i] < 0.0:   # braking already: J_s adds to it
                    cap = min(cap, max(0.0, -sign * xj[i] / abs(xv[i])))
        return max(cap, 0.0)

    def scale_bracket(self, t_b, budget, rates):
        """
        Return (A0, J0, lam_lo, lam_hi) of braking from t_b, or None (none within budget).

        rates: the plan's (v, a, j) (D,) at t_b; lam_hi: the largest scale
        the start allows (jerk_cap, MAX_SCALE); lam_lo: the least whose
        braking is shorter than budget (s).
        """
        a0, j0 = self.scale_base(rates[0])
        lam_hi = min(MAX_SCALE, self.jerk_cap(rates) / j0)
        if not lam_hi > 0.0 or SCurve.duration_of(lam_hi * a0, lam_hi * j0) >= budget:
            return None
        return a0, j0, _slowest_scale(lambda lam: SCurve.duration_of(lam * a0, lam * j0),
                                      budget, lam_hi), lam_hi

    def fastest_brake(self, t_b, budget, rates):
        """
        Return the fastest SCurve for braking from t_b that keeps the limits, or None.

        budget: braking must be shorter than this (s); a longer one is of
        no use (the caller has an earlier rest already); rates: the plan's
        (v, a, j) (D,) at t_b.
        """
        a0, j0 = self.scale_base(rates[0])
        lam_hi = min(MAX_SCALE, self.jerk_cap(rates) / j0)

        def duration(lam):
            return SCurve.duration_of(lam * a0, lam * j0)

        if not lam_hi > 0.0 or duration(lam_hi) >= budget:
            return None
        search = min(SEARCH_RATE, self.rate)

        def slowest(lo, hi):
            """Return the least scale in [lo, hi] braking within the budget (duration(hi) < it)."""
            for _ in range(BUDGET_STEPS):
                mid = math.sqrt(lo * hi)
                lo, hi = (lo, mid) if duration(mid) < budget else (mid, hi)
            return hi

        def descend(lam, rate, divisor):
            """
            Return (curve, lam, above): the first scale from lam down feasible at rate.

            Divided by divisor each time, but never below the slowest scale
            within the budget (a stop along the path found first makes the
            budget tight: halving would jump past it); above: the last
            infeasible scale (None if lam itself is feasible).
            """
            above = None
            while True:
                curve = SCurve(lam * a0, lam * j0)
                if curve.duration >= budget:
                    return None, lam, above
                if self.feasible(t_b, curve, rate):
                    return curve, lam, above
                above, lam = lam, lam / divisor
                if duration(lam) >= budget:
                    lam = slowest(lam, above)
                    if lam >= above:
                        return None, lam, above

        # Divide lambda until the limits hold (or braking gets too long) ...
        curve, lam, above = descend(lam_hi, search, 2.0)
        if curve is None:
            return None
        # ... then close in on the largest feasible lambda between lam and above ...
        while above is not None and above > lam * STOP_SCALE_PRECISION:
            mid = math.sqrt(lam * above)
            if self.feasible(t_b, SCurve(mid * a0, mid * j0), search):
                lam = mid
            else:
                above = mid
        # ... and confirm it on the full-rate check, backing off if a peak fell between
        # the search's samples.  A scale found next to an infeasible one (above) brakes with
        # a peak at a limit, which may lie between the check's samples too (5.6e-5 over, seen
        # between 5 kHz samples): half a precision step below it keeps a margin of 1e-3.
        if above is not None:
            lam /= math.sqrt(STOP_SCALE_PRECISION)
        return descend(lam, self.rate, STOP_SCALE_PRECISION)[0]

    def first_rest(self, times, chunk=1024):
        """
        Return (t, rates): the first of times (ascending, s) where the plan rests, else its end.

        rates: the plan's (v, a, j) (K, D) at the first chunk of times.
        """
        head = None
        for k in range(0, len(times), chunk):
            t = np.asarray(times[k:k + chunk], dtype=float)
            xv, xa, xj = self.traj.rates(t)
            head = (xv, xa, xj) if head is None else head
            rest = (np.all(np.abs(xv) <= REST_PRECISION * self.vmax, axis=1)
                    & np.all(np.abs(xa) <= REST_PRECISION * self.amax, axis=1))
            if rest.any():
                return float(t[np.argmax(rest)]), head
        return float(self.traj.duration), head


def _hopeful_starts(problem, starts, limit, rates):
    """
    Return [(k, t_b)]: the braking starts where fastest_brake can find an S-curve before limit.

    starts (K,) s, rates: the plan's (v, a, j) (>= K, D) there.  The scales
    its descent tries (lam_hi halved, the slowest within the budget) are
    checked at SEARCH_RATE for all starts at once (the plan sampled once);
    where every one fails it returns None (on dense plans the usual case,
    the stop found so far being the better one), so it is not called.
    """
    brakes, owner, index = [], [], []
    for k, t_b in enumerate(starts.tolist()):
        if t_b >= limit:
            break
        bracket = problem.scale_bracket(t_b, limit - t_b, tuple(r[k] for r in rates))
        if bracket is None:
            continue
        # The scales fastest_brake tries before it gives up: lam_hi halved while braking
        # stays within the budget, then the slowest within it.
        a0, j0, slowest, lam = bracket
        while lam > slowest:
            brakes.append((t_b, SCurve(lam * a0, lam * j0)))
            owner.append(len(index))
            lam /= 2.0
        brakes.append((t_b, SCurve(slowest * a0, slowest * j0)))
        owner.append(len(index))
        index.append((k, t_b))
    if not brakes:
        return []
    ok = problem.feasible_each(brakes, min(SEARCH_RATE, problem.rate))
    hopeful = {i for i, good in zip(owner, ok) if good}
    return [item for i, item in enumerate(index) if i in hopeful]


def _slowest_scale(duration, budget, hi):
    """Return the least scale in (0, hi] whose braking is shorter than budget (s)."""
    lo = hi
    while duration(lo) < budget:
        lo /= 2.0
    for _ in range(BUDGET_STEPS):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if duration(mid) < budget else (mid, hi)
    return hi


def _configuration(sample):
    """Return (position (K, L), orientation (K, 4) or None) of an array sample of a plan."""
    orientation = getattr(sample, 'orientation', None)
    position = sample.position if orientation is not None else sample[0]
    return np.asarray(position, dtype=float), orientation


def _with_configuration(sample, position, orientation):
    """Return the array sample with its position (and orientation, pose plans) replaced."""
    if orientation is None:
        return (position,) + tuple(sample[1:])
    return sample._replace(position=position, orientation=orientation)


def _segment_distances(points, q0, d, dd):
    """
    Return the distances (K, S) of points (K, L) to segments q0 + lam d, lam in [0, 1].

    q0, d: (S, L) or (K, S, L) (each point its own S segments); dd: |d|^2, (S,) or (K, S).
    """
    rel = points[:, None, :] - q0
    lam = np.clip(np.sum(rel * d, axis=-1) / dd, 0.0, 1.0)
    gap = rel - lam[..., None] * d
    return np.sqrt(np.sum(gap * gap, axis=-1))


def _distance_to_polyline(points, vertices, stride=DEVIATION_STRIDE, band=DEVIATION_BAND):
    """
    Return an upper bound of the distance (K,) of points (K, L) to the polyline of vertices.

    points: consecutive samples of a motion, vertices (M, L) those of the
    plan.  Every stride-th point (and the last) is measured against every
    segment; the others only against the segments from band before the
    nearest segment of the coarse point before them to band after that of
    the coarse point after them.  A distance to some of the segments is at
    least the distance to all of them, so the result bounds it from above
    (and equals it wherever the nearest segment lies in that range, as it
    does along a motion that follows the path).
    """
    if len(vertices) < 2:
        return np.linalg.norm(points - vertices[0], axis=1)
    q0 = vertices[:-1]
    d = vertices[1:] - q0
    dd = np.maximum(np.sum(d * d, axis=1), DIVISOR_FLOOR)
    coarse = np.unique(np.append(np.arange(0, len(points), stride), len(points) - 1))
    nearest = np.argmin(_segment_distances(points[coarse], q0, d, dd), axis=1)
    # For each point, the coarse points on either side and the range of segments between.
    after = np.clip(np.searchsorted(coarse, np.arange(len(points))), 0, len(coarse) - 1)
    before = np.clip(after - 1, 0, len(coarse) - 1)
    lo = np.maximum(np.minimum(nearest[before], nearest[after]) - band, 0)
    hi = np.minimum(np.maximum(nearest[before], nearest[after]) + band, len(q0) - 1)
    idx = np.minimum(lo[:, None] + np.arange(int((hi - lo).max()) + 1)[None, :], hi[:, None])
    return _segment_distances(points, q0[idx], d[idx], dd[idx]).min(axis=1)


def path_deviation(traj, t_stop, brake, limits):
    """
    Return an upper bound (in the linear axes' units) of the brake's distance from the path.

    traj: the plan; brake: a Brake starting at t_stop (s).  The brake's
    positions at DEVIATION_SAMPLES times are compared with the polyline of
    the plan's positions at DEVIATION_SAMPLES times over [t_stop, t_stop +
    DEVIATION_WINDOW brake.duration] (a part of the remaining path: the
    distance to it bounds the distance to the whole).  Two margins make it a
    bound for every instant and for the plan's curve itself: a braking
    position between two samples dt apart is within (|v|_max + |a_max| dt)
    dt / 2 of one of them (|v|_max the largest sampled speed), and a chord
    of the plan within |a_max| dt^2 / 8 of its arc (|a_max| the norm of the
    linear axes' acceleration limits).
    """
    if brake.duration <= 0.0:
        return 0.0
    lin = brake.linear
    anorm = float(np.linalg.norm(limits.acceleration[:lin]))
    tau = np.linspace(0.0, brake.duration, DEVIATION_SAMPLES)
    points, _, velocity = brake.state(tau)[:3]
    dt = tau[1] - tau[0]
    speed = float(np.linalg.norm(velocity[:, :lin], axis=1).max()) + anorm * dt
    end = min(float(traj.duration), t_stop + DEVIATION_WINDOW * brake.duration)
    t_ref = np.linspace(t_stop, end, DEVIATION_SAMPLES)
    reference = _configuration(traj.sample(t_ref))[0]
    gap = float(_distance_to_polyline(points, reference).max())
    dt_ref = t_ref[1] - t_ref[0]
    return gap + 0.5 * speed * dt + 0.125 * anorm * dt_ref * dt_ref


def stop_trajectory(traj: MotionTrajectory, t_stop: float, limits=None,
                    rate: float = CHECK_RATE) -> 'StopTrajectory':
    """
    Return a StopTrajectory: traj followed until t_stop, then brought to rest.

    traj: a planned Trajectory or PoseTrajectory (duration, sample(t),
    piece_boundaries, limits); t_stop in s on traj's time base (clipped to
    [0, duration]); limits: the Limits to keep (default traj.limits; for a
    pose plan on x, y, z and the true angular rates); rate: samples per
    second of the dense limit check (Hz).  Along the path (a path brake or
    a time-scaling, the earlier rest) where one rests within PATH_PREFERENCE
    times the per-axis brake's time, else by that brake (see the module
    docstring).
    """
    limits = traj.limits if limits is None else limits
    duration = float(traj.duration)
    t_stop = min(max(float(t_stop), 0.0), duration)
    problem = _Problem(traj, limits, rate)
    now = traj.sample(np.array([t_stop]))
    position, orientation = _configuration(now)
    xv, xa, _ = traj.split_rates(now)
    brake = Brake(position[0], None if orientation is None else orientation[0], xv[0], xa[0],
                  limits)
    # The plan's own next rest (its end, or a waypoint of the stop mode) is a stop along the
    # path; look for an earlier one: first the brake along the path (path_brake.py), unless
    # that rest is already as early as the per-axis brake's (which no stop within the limits
    # can beat: each axis is time-optimal), then a time-scaling braking from one of the first
    # MAX_STARTS starts (the best rest so far bounds its search).
    deadline = t_stop + min(MAX_BRAKING, PATH_PREFERENCE * brake.duration)
    later = problem.bounds[(problem.bounds > t_stop) & (problem.bounds < duration)]
    starts = np.concatenate(([t_stop], later))
    best_rest, head = problem.first_rest(starts)
    best_start, best_curve, method = best_rest, None, None
    if best_rest > t_stop + brake.duration * (1.0 + PATH_BRAKE_GAIN):
        curve = path_brake(problem, t_stop, min(best_rest, deadline) - t_stop, brake.duration)
        if curve is not None:
            best_rest, best_start, best_curve = t_stop + curve.duration, t_stop, curve
            method = 'path-brake'
    for k, t_b in _hopeful_starts(problem, starts[:MAX_STARTS], min(best_rest, deadline), head):
        if t_b >= min(best_rest, deadline):
            break
        curve = problem.fastest_brake(t_b, min(best_rest, deadline) - t_b,
                                      tuple(r[k] for r in head))
        if curve is not None and t_b + curve.duration < best_rest:
            best_rest, best_start, best_curve = t_b + curve.duration, t_b, curve
            method = None
    if best_rest <= deadline:
        return StopTrajectory(traj, t_stop, best_start, best_curve, limits, method=method)
    return StopTrajectory(traj, t_stop, t_stop, None, limits, brake=brake,
                          deviation=path_deviation(traj, t_stop, brake, limits))


def _rest(original, brake_start, curve, brake):
    """
    Return where a stop rests: (duration s, sigma_end s or None, position (D,), orientation).

    orientation is the (4,) rest quaternion of a pose plan, else None;
    sigma_end is the plan time of the rest configuration (None for a brake).
    """
    if brake is not None:
        orientation = None if brake.q0 is None else brake.end_orientation.copy()
        return brake_start + brake.duration, None, brake.end_position.copy(), orientation
    duration = brake_start + (0.0 if curve is None else curve.duration)
    sigma_end = brake_start + (0.0 if curve is None else curve.distance)
    end = original.sample(sigma_end)
    orientation = getattr(end, 'orientation', None)
    if orientation is not None:
        orientation = np.array(orientation, dtype=float)
    return duration, sigma_end, np.array(end[0], dtype=float), orientation


class StopTrajectory(MotionTrajectory):
    """
    A plan followed until braking starts, then brought to rest within the limits.

    Built by :func:`stop_trajectory`.  Same time base and sampling API as
    the plan (a Trajectory's (p, v, a, j) tuples, or a PoseTrajectory's
    PoseSample with sample_uniform giving (t, PoseSample)):

    - method: 'time-scaling' (the plan's path, time-scaled to rest, or the
      plan's own next rest), 'path-brake' (the path re-timed from t_stop by
      the LP of :mod:`~pickplace_ros.planner.path_brake`; curve is then its
      PathCurve) or 'brake' (every axis braked by its own jerk-limited
      profile from t_stop, :mod:`~pickplace_ros.planner.braking`).
    - duration, rest_time: time of rest in s (from the plan's t = 0).
    - path_deviation: an upper bound of the distance of the braking
      positions from the planned path, in the linear axes' units (m for
      poses, position only); 0.0 for a time-scaling.
    - t_stop: when the stop was asked for, s; brake_start: when braking
      starts (>= t_stop; the plan is followed unchanged until then; t_stop
      for a brake); curve: the SCurve of sigma' (None when the plan's own
      rest or a brake is used); brake: the Brake or None; sigma_end: the
      plan time whose configuration is the rest (None for a brake).
    - found: True (a stop within the limits always exists; kept for
      callers of the time when it could be False).
    - end_position: (D,) the rest position (3 for a pose plan, whose
      end_orientation (4,) is the rest orientation); waypoints: (2, D) the
      pick and end_position.
    - original: the plan; limits, mode, effective_blend_radii,
      effective_blend_angles and input_index (pose plans): the plan's.
    """

    def __init__(self, original, t_stop, brake_start, curve, limits=None, brake=None,
                 deviation=0.0, method=None):
        self.original = original
        self.t_stop = float(t_stop)
        self.brake_start = float(brake_start)
        self.curve = curve
        self.brake = brake
        self.method = method or ('time-scaling' if brake is None else 'brake')
        self.path_deviation = float(deviation)
        self.limits = original.limits if limits is None else limits
        self.mode = original.mode
        self.effective_blend_radii = original.effective_blend_radii
        self.effective_blend_angles = getattr(original, 'effective_blend_angles', None)
        self.input_index = getattr(original, 'input_index', None)
        self.flat_uniform = original.flat_uniform
        self.found = True
        self.duration, self.sigma_end, self.end_position, orientation = _rest(
            original, self.brake_start, curve, brake)
        if orientation is not None:
            self.end_orientation = orientation
        self.rest_time = self.duration
        self.waypoints = np.vstack([original.sample(0.0)[0], self.end_position])

    @property
    def dimension(self):
        """Return the number of limited axes D (3 for a path, 6 for poses)."""
        return len(self.limits.velocity)

    @property
    def piece_boundaries(self) -> np.ndarray:
        """
        Return the times where a derivative may jump, the start and the rest, shape (P,), s.

        The plan's boundaries before braking, the braking start, the
        S-curve's phase changes and the times sigma crosses a plan boundary.
        """
        own = np.asarray(self.original.piece_boundaries, dtype=float)
        out = [own[own < self.brake_start], [self.brake_start]]
        if self.brake is not None:
            out.append(self.brake_start + self.brake.phase_ends)
        if self.curve is not None:
            out.append(self.brake_start + self.curve.starts[1:])
            crossed = own[(own > self.brake_start) & (own < self.sigma_end)]
            crossed = crossed[~np.isin(crossed, self.curve.plan_knots)]
            if crossed.size:
                tau = np.linspace(0.0, self.curve.duration, CROSSING_GRID)
                sigma = self.brake_start + self.curve.state(tau)[0]
                out.append(self.brake_start + np.interp(crossed, sigma, tau))
        out.append([self.duration])
        return np.unique(np.concatenate(out))

    def sample(self, t):
        """
        Sample at time(s) t in s (plan time base), in the plan's own sample type.

        Trajectory plans: (position, velocity, acceleration, jerk), shape
        (len(t), D) for an array of times, (D,) for a scalar; pose plans a
        PoseSample.  Before the braking start the plan's samples, exactly;
        while braking the plan's configuration at sigma(t) with the rates
        composed; at and after duration the rest configuration, rates 0.
        """
        scalar = np.ndim(t) == 0
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.brake is not None:
            out = self._sample_brake(t)
            return first_of(out) if scalar else out
        rest = t >= self.duration
        braking = (t >= self.brake_start) & ~rest
        # Where the plan is read: t before braking, sigma(t) while braking, the rest after.
        where = np.where(rest, self.sigma_end, t)
        s, ds, dds = np.ones(t.size), np.zeros(t.size), np.zeros(t.size)
        if braking.any():
            where[braking], s[braking], ds[braking], dds[braking] = self.curve.along(
                self.brake_start, t[braking] - self.brake_start)
        x = self.original.sample(where)
        rates = [np.array(r, dtype=float) for r in self.original.split_rates(x)]
        composed = _compose(tuple(r[braking] for r in rates), s[braking], ds[braking],
                            dds[braking])
        for r, value in zip(rates, composed):
            r[braking] = value
            r[rest] = 0.0
        out = self.original.join_rates(x, rates)
        return first_of(out) if scalar else out

    def _sample_brake(self, t):
        """Return the array sample at times t (K,) s of a stop by the per-axis brake."""
        braking = t >= self.brake_start
        x = self.original.sample(np.where(braking, self.brake_start, t))
        if not braking.any():
            return x
        position, orientation = _configuration(x)
        position = np.array(position, dtype=float)
        rates = [np.array(r, dtype=float) for r in self.original.split_rates(x)]
        # At and after duration exactly the rest (t - brake_start may round below it).
        tau = np.where(t >= self.duration, self.brake.duration, t - self.brake_start)
        p, q, v, a, j = self.brake.state(tau[braking])
        position[braking] = p
        if orientation is not None:
            orientation = np.array(orientation, dtype=float)
            orientation[braking] = q
        for r, value in zip(rates, (v, a, j)):
            r[braking] = value
        return self.original.join_rates(_with_configuration(x, position, orientation), rates)

    def split_rates(self, sample):
        """Return (v, a, j) (K, D) of a sample: the plan's limited rates."""
        return self.original.split_rates(sample)

    def join_rates(self, sample, rates):
        """Return the sample with its limited rates replaced (the plan's sample type)."""
        return self.original.join_rates(sample, rates)

    def dense_times(self, rate: float = CHECK_RATE) -> np.ndarray:
        """Return times every 1 / rate s over [0, duration] plus every piece boundary, (K,)."""
        count = max(2, int(math.ceil(self.duration * rate)) + 1)
        return np.union1d(np.linspace(0.0, self.duration, count), self.piece_boundaries)

    def stop_trajectory(self, t_stop: float) -> 'StopTrajectory':
        """Return a stop from t_stop: self once braking has started, else a new stop."""
        if t_stop >= self.brake_start:
            return self
        return stop_trajectory(self.original, t_stop, self.limits)
