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
Sequencing of segments and blends into one trajectory (seed 000, ch. 4).

Notation: the cleaned path has waypoints 0..M-1 and segments 0..S-1
(S = M - 1).  Segment k starts at speed ``start[k]`` (the out-speed of the
blend at waypoint k, 0 at the pick) and ends at ``end[k]`` (the in-speed of
the blend at waypoint k + 1, 0 at the place).  A blend reserves ``head[k]`` of
segment k's length at its start and ``tail[k]`` at its end; the straight part
left, ``L_k - head[k] - tail[k]``, must hold a jerk-limited ramp between the
two speeds.

Speeds are chosen in two sweeps (the seed's sequential planning with
back-propagation over short segments, fig. 4.5, in the form CNC look-ahead
planners use):

1. Forward: each blend gets the largest speeds its sphere admits, its
   in-speed capped by what the previous segment can reach (acceleration).
2. Backward: a segment that cannot decelerate from its start speed to its end
   speed lowers the higher of the two.  Lowering the higher speed always
   shortens the ramp (lowering the lower one need not: jerk-limited ramps are
   not monotone in their start speed), blends stay admissible when a speed
   drops, and their reserved lengths only shrink, so one backward sweep
   leaves every segment feasible.  Cost O(n).
"""

import numpy as np

from . import lloyd_hayward
from .blend import add_blend, Corner
from .errors import PlanningError
from .limits import Limits
from .optimal import plan_optimal
from .profile import (max_reachable_speed, ramp_distance, segment_duration, segment_profile,
                      track_limits_many)
from .trajectory import PieceBuilder, track_coeffs, Trajectory
from .waypoints import clean_path

#: The blend modes: seed 000's time-optimal blend, the Lloyd-Hayward blend
#: (two variants), stopping at every waypoint, and the minimum-time motion
#: inside the blend spheres (:mod:`.optimal`, seeded by and never slower than fast).
MODES = ('fast', 'normal', 'special', 'stop', 'optimal')

# Relative slack for a ramp that fits "exactly" (rounding of the solvers).
_FIT = 1e-12


def _fits(v0, v1, length, acc, jerk):
    return ramp_distance(v0, v1, acc, jerk) <= length * (1.0 + _FIT) + 1e-15


class Geometry:
    """
    A cleaned path as the speed planning sees it.

    points: (M, D) waypoints; eps_in, eps_out: (M,) how far the blend at
    each waypoint may reach back along the incoming segment and forward along
    the outgoing one (0 at the ends, at most half of each adjacent segment);
    input_radii: (N,) what to report per input waypoint.  corner_limits:
    None, or a list (M) of None or (vmax, amax, jmax) arrays (D,) that
    replace the limits inside the blend at that waypoint (the orientation
    blends use it to keep the true angular rates within the limits).
    """

    def __init__(self, points, eps_in, eps_out, input_radii, corner_limits=None):
        self.points = np.asarray(points, dtype=float)
        self.eps_in = np.asarray(eps_in, dtype=float)
        self.eps_out = np.asarray(eps_out, dtype=float)
        self.input_radii = np.asarray(input_radii, dtype=float)
        self.corner_limits = corner_limits


class _Path:
    """Per-segment geometry and track limits of a Geometry."""

    def __init__(self, geometry, limits):
        self.geometry = geometry
        self.points = geometry.points
        delta = np.diff(self.points, axis=0)
        lengths = np.linalg.norm(delta, axis=1)
        self.lengths = lengths.tolist()
        self.dirs = delta / lengths[:, None]
        self.eps_in = geometry.eps_in.tolist()
        self.eps_out = geometry.eps_out.tolist()
        tl = track_limits_many(self.dirs, limits.velocity, limits.acceleration, limits.jerk)
        self.vt, self.at, self.jt = (x.tolist() for x in tl)
        self.n_seg = len(self.lengths)
        self.limits = limits

    def corner_limits(self, m):
        """Return (vmax, amax, jmax) (D,) in force inside the blend at waypoint m."""
        special = self.geometry.corner_limits
        if special is not None and special[m] is not None:
            return special[m]
        return self.limits.velocity, self.limits.acceleration, self.limits.jerk

    def corner_caps(self, m):
        """Return the largest blend speeds (in, out) at waypoint m from its velocity limits."""
        special = self.geometry.corner_limits
        if special is None or special[m] is None:
            return self.vt[m - 1], self.vt[m]
        vmax = special[m][0]
        caps = track_limits_many(self.dirs[m - 1:m + 1], vmax, vmax, vmax)[0]
        return min(self.vt[m - 1], caps[0]), min(self.vt[m], caps[1])


def _reach(path, k, v_from, length):
    return max_reachable_speed(v_from, max(0.0, length), path.vt[k], path.at[k], path.jt[k])


def _speeds_fast(path, limits):
    """Choose blend speeds for the time-optimal blend; see the module docstring."""
    n = path.n_seg
    start = [0.0] * n
    end = [0.0] * n
    head = [0.0] * n
    tail = [0.0] * n
    corners = [None] * (n + 1)
    for m in range(1, n):
        _, amax, jmax = path.corner_limits(m)
        corner = Corner(path.dirs[m - 1], path.dirs[m], amax, jmax, path.eps_in[m],
                        path.eps_out[m])
        corners[m] = corner
        if corner.blocked:
            continue
        k = m - 1
        cap_in, cap_out = path.corner_caps(m)
        lam = corner.joint_scale(cap_in, cap_out)
        avail = path.lengths[k] - head[k]
        v_in = min(lam * cap_in, _reach(path, k, start[k], avail))
        if corner.max_speed(v_in, cap_out, 'out') is None:
            v_in = corner.max_speed(0.0, v_in, 'in')
        v_out = corner.max_speed(v_in, cap_out, 'out')
        d_in, d_out = corner.reach(v_in, v_out)
        if v_in > start[k] and not _fits(start[k], v_in, avail - d_in, path.at[k], path.jt[k]):
            # The reserved length shrinks with v_in: solving with the current
            # one keeps the result on the safe side.
            v_in = _reach(path, k, start[k], avail - d_in)
            d_in, d_out = corner.reach(v_in, v_out)
        end[k], start[m], tail[k], head[m] = v_in, v_out, d_in, d_out
    for k in range(n - 1, -1, -1):
        avail = path.lengths[k] - head[k] - tail[k]
        if _fits(start[k], end[k], avail, path.at[k], path.jt[k]):
            continue
        if end[k] > start[k]:
            end[k] = _reach(path, k, start[k], avail)
            tail[k], head[k + 1] = corners[k + 1].reach(end[k], start[k + 1])
        else:
            start[k] = _reach(path, k, end[k], avail)
            if k > 0:
                tail[k - 1], head[k] = corners[k].reach(end[k - 1], start[k])
    # A switch changes the neighbours' comparisons: revisit those until none changes.
    todo = range(1, n)
    for _ in range(4):
        switched = _stop_where_faster(path, corners, start, end, head, tail, todo)
        todo = sorted({j for m in switched for j in (m - 1, m + 1) if 0 < j < n})
        if not todo:
            break
    return start, end, corners


def _segment_time(path, k, v0, v1, length):
    return segment_duration(max(0.0, length), v0, v1, path.vt[k], path.at[k], path.jt[k])


def _stop_where_faster(path, corners, start, end, head, tail, todo):
    """
    Stop at the corners where blending is slower than stopping (in place).

    A blend adds a velocity change with jerk phases of its own, while a
    segment that decelerates to rest anyway saves only about v / a by ending
    at speed v instead.  For slow blends (small spheres, sharp reversals)
    stopping is therefore faster: compare both locally, with the outer
    speeds of the two adjacent segments fixed, and keep the faster.
    todo: the corners to examine, in order.  Returns the switched corners.
    """
    switched = []
    for m in todo:
        a, b = end[m - 1], start[m]
        if a <= 0.0 and b <= 0.0:
            continue
        k0, k1 = m - 1, m
        len0 = path.lengths[k0] - head[k0]
        len1 = path.lengths[k1] - tail[k1]
        if not (_fits(start[k0], 0.0, len0, path.at[k0], path.jt[k0])
                and _fits(0.0, end[k1], len1, path.at[k1], path.jt[k1])):
            continue
        t_blend, _ = corners[m].exact_time(a, b)
        d_in, d_out = 0.5 * a * t_blend, 0.5 * b * t_blend
        blended = (t_blend + _segment_time(path, k0, start[k0], a, len0 - d_in)
                   + _segment_time(path, k1, b, end[k1], len1 - d_out))
        stopped = (_segment_time(path, k0, start[k0], 0.0, len0)
                   + _segment_time(path, k1, 0.0, end[k1], len1))
        if stopped < blended:
            end[m - 1] = start[m] = 0.0
            tail[k0] = head[k1] = 0.0
            switched.append(m)
    return switched


def _speeds_equal(path, caps, head, tail):
    """
    Choose equal in/out blend speeds (Lloyd-Hayward); caps[m] per waypoint.

    head[k] and tail[k] are the lengths the blends take from the start and
    the end of segment k (fixed: they do not depend on the speed).
    """
    n = path.n_seg
    v = [0.0] * (n + 1)
    for m in range(1, n):
        k = m - 1
        v[m] = min(caps[m], _reach(path, k, v[k], path.lengths[k] - head[k] - tail[k]))
    for k in range(n - 1, 0, -1):
        avail = path.lengths[k] - head[k] - tail[k]
        if v[k] > v[k + 1] and not _fits(v[k], v[k + 1], avail, path.at[k], path.jt[k]):
            v[k] = _reach(path, k, v[k + 1], avail)
    return v


def plan(waypoints, blend_radii, limits, mode='fast'):
    """
    Plan a jerk-limited motion through waypoints.

    waypoints: (N, D) array, 2 <= N, 1 <= D <= 6, in the axes' units (m or
    rad).  blend_radii: (N,) sphere radius per waypoint (the first and last
    are ignored: pick and place are reached exactly, at rest).  limits:
    :class:`Limits` with D entries.  mode: one of :data:`MODES`.
    Returns a :class:`Trajectory`; raises :class:`PlanningError` on bad input.
    """
    if mode not in MODES:
        raise PlanningError(f'unknown blend mode {mode!r}; expected one of {", ".join(MODES)}',
                            value=mode)
    if not isinstance(limits, Limits):
        raise PlanningError(f'limits must be a Limits instance, got {type(limits).__name__}')
    clean = clean_path(waypoints, blend_radii, merge_colinear=mode != 'stop')
    dim = clean.points.shape[1]
    if limits.dimension != dim:
        raise PlanningError(f'limits have {limits.dimension} axes but the waypoints {dim}',
                            value=limits.dimension)
    geometry = Geometry(clean.points, clean.radii, clean.radii, clean.input_radii)
    return plan_geometry(geometry, limits, mode)


def plan_geometry(geometry, limits, mode):
    """Plan through an already cleaned :class:`Geometry` (see :func:`plan`)."""
    if mode == 'stop':
        geometry = Geometry(geometry.points, np.zeros(len(geometry.points)),
                            np.zeros(len(geometry.points)),
                            np.zeros_like(geometry.input_radii))
    if mode == 'optimal':
        return plan_optimal(geometry, limits, plan_geometry(geometry, limits, 'fast'))
    path = _Path(geometry, limits)
    n = path.n_seg
    if mode == 'fast':
        start, end, corners = _speeds_fast(path, limits)
        traj = _assemble(path, limits, mode, start, end, corners=corners)
        # The local choices are greedy; stopping everywhere is always
        # feasible, so never return anything slower than that.
        t_stop = sum(_segment_time(path, k, 0.0, 0.0, path.lengths[k]) for k in range(n))
        if traj.duration > t_stop:
            traj = _assemble(path, limits, mode, [0.0] * n, [0.0] * n, corners=corners)
        return traj
    caps = [0.0] * (n + 1)
    head = [0.0] * (n + 1)
    tail = [0.0] * (n + 1)
    eps = [min(a, b) for a, b in zip(path.eps_in, path.eps_out)]
    if mode != 'stop':
        for m in range(1, n):
            vmax, amax, jmax = path.corner_limits(m)
            caps[m] = min(*path.corner_caps(m), lloyd_hayward.max_blend_speed(
                path.dirs[m - 1], path.dirs[m], eps[m], vmax, amax, jmax, variant=mode))
            if caps[m] > 0.0:
                tail[m - 1], head[m] = lloyd_hayward.blend_extent(eps[m], variant=mode)
    v = _speeds_equal(path, caps, head, tail)
    return _assemble(path, limits, mode, v[:-1], v[1:], extents=(head, tail, eps))


def _assemble(path, limits, mode, start, end, corners=None, extents=None):
    """Turn chosen speeds into polynomial pieces and a Trajectory."""
    n = path.n_seg
    builder = PieceBuilder(path.points.shape[1])
    # A blend's extent fixes the straight part of the segment before it, so
    # each blend is solved before that segment is laid down.
    head = 0.0
    for k in range(n):
        m = k + 1
        blend = None
        tail = 0.0
        if m < n:
            p = path.points[m]
            if mode == 'fast':
                t_blend, _ = corners[m].exact_time(end[k], start[m])
                blend = 'fast'
                tail, next_head = 0.5 * end[k] * t_blend, 0.5 * start[m] * t_blend
            elif extents is not None and start[m] > 0.0:
                total, c = lloyd_hayward.blend_coefficients(
                    p, path.dirs[k], path.dirs[m], start[m], extents[2][m], variant=mode)
                blend = ([total], c[None])
                tail, next_head = extents[1][k], extents[0][m]
            else:
                next_head = 0.0
        e = path.dirs[k]
        length = path.lengths[k] - head - tail
        try:
            prof = segment_profile(max(0.0, length), start[k], end[k], path.vt[k], path.at[k],
                                   path.jt[k])
        except ValueError as exc:  # a planner defect, not bad input: say where
            raise RuntimeError(f'segment {k}: {exc}') from exc
        dur, rows = track_coeffs(prof.durations, prof.jerks, start[k])
        builder.add_track('segment', k, path.points[k] + e * head, dur, e, rows)
        if blend == 'fast':
            add_blend(builder, m, p, corners[m], end[k], start[m])
        elif blend is not None:
            builder.add_block('blend', m, *blend)
        head = next_head if m < n else 0.0
    durations, coeffs, kinds, indices = builder.build()
    return Trajectory(durations, coeffs, kinds, indices, path.points,
                      path.geometry.input_radii, limits, mode)
