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

The machinery every blend law shares (:mod:`~pickplace_ros.planner.blend_laws`):
the speed sweeps over a :class:`~pickplace_ros.planner.path.Path` and the
assembly of chosen speeds and blends into a
:class:`~pickplace_ros.planner.trajectory.Trajectory`.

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

from .kernel import phase_cubics, ramp_distance
from .profile import max_reachable_speed, segment_duration, segment_profile
from .tolerances import FIT_SLACK
from .trajectory import PieceBuilder, Trajectory

#: Passes of the fast mode's stop-or-blend comparison (a switch changes its neighbours').
STOP_SWITCH_PASSES = 4


def fits(v0, v1, length, a_max, j_max):
    """
    Return whether the ramp v0 -> v1 (m/s) fits in length (m), up to FIT_SLACK.

    Stricter than segment_profile's own test (LENGTH_SLACK), so a segment the
    sweeps accept never fails there; no absolute slack, which a short segment
    (a few 1e-8 m) could exceed its relative one by.
    """
    return ramp_distance(v0, v1, a_max, j_max) <= length * (1.0 + FIT_SLACK)


def _reach(path, k, v_from, length):
    return max_reachable_speed(v_from, max(0.0, length), path.v_track[k], path.a_track[k],
                               path.j_track[k])


def segment_time(path, k, v0, v1, length):
    """Return the time in s of segment k's profile from v0 to v1 (m/s) over length (m)."""
    return segment_duration(max(0.0, length), v0, v1, path.v_track[k], path.a_track[k],
                            path.j_track[k])


def stop_everywhere_time(path):
    """Return the motion time in s of stopping at every waypoint of path."""
    return sum(segment_time(path, k, 0.0, 0.0, path.lengths[k])
               for k in range(path.segment_count))


def speeds_fast(path, corners):
    """
    Choose blend speeds for the time-optimal blend; see the module docstring.

    corners: list (M) of None (the ends) or the
    :class:`~pickplace_ros.planner.fast_blend.Corner` at each waypoint.
    Returns (start, end): lists (M - 1) of each segment's boundary speeds.
    """
    n = path.segment_count
    start = [0.0] * n
    end = [0.0] * n
    head = [0.0] * n
    tail = [0.0] * n
    caps_in, caps_out = path.corner_caps_all()
    for m in range(1, n):
        corner = corners[m]
        if corner.blocked:
            continue
        k = m - 1
        cap_in, cap_out = caps_in[m], caps_out[m]
        lam = corner.joint_scale(cap_in, cap_out)
        avail = path.lengths[k] - head[k]
        v_in = min(lam * cap_in, _reach(path, k, start[k], avail))
        v_out = corner.max_speed(v_in, cap_out, 'out')
        if v_out is None:
            v_in = corner.max_speed(0.0, v_in, 'in')
            v_out = corner.max_speed(v_in, cap_out, 'out')
        d_in, d_out = corner.reach(v_in, v_out)
        if v_in > start[k] and not fits(start[k], v_in, avail - d_in, path.a_track[k],
                                        path.j_track[k]):
            # The reserved length shrinks with v_in: solving with the current
            # one keeps the result on the safe side.
            v_in = _reach(path, k, start[k], avail - d_in)
            d_in, d_out = corner.reach(v_in, v_out)
        end[k], start[m], tail[k], head[m] = v_in, v_out, d_in, d_out
    for k in range(n - 1, -1, -1):
        avail = path.lengths[k] - head[k] - tail[k]
        if fits(start[k], end[k], avail, path.a_track[k], path.j_track[k]):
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
    for _ in range(STOP_SWITCH_PASSES):
        switched = _stop_where_faster(path, corners, start, end, head, tail, todo)
        todo = sorted({j for m in switched for j in (m - 1, m + 1) if 0 < j < n})
        if not todo:
            break
    return start, end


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
        if not (fits(start[k0], 0.0, len0, path.a_track[k0], path.j_track[k0])
                and fits(0.0, end[k1], len1, path.a_track[k1], path.j_track[k1])):
            continue
        t_blend = corners[m].exact_time(a, b)
        d_in, d_out = 0.5 * a * t_blend, 0.5 * b * t_blend
        blended = (t_blend + segment_time(path, k0, start[k0], a, len0 - d_in)
                   + segment_time(path, k1, b, end[k1], len1 - d_out))
        stopped = (segment_time(path, k0, start[k0], 0.0, len0)
                   + segment_time(path, k1, 0.0, end[k1], len1))
        if stopped < blended:
            end[m - 1] = start[m] = 0.0
            tail[k0] = head[k1] = 0.0
            switched.append(m)
    return switched


def speeds_equal(path, caps, head, tail):
    """
    Choose equal in/out blend speeds (Lloyd-Hayward); caps[m] per waypoint.

    head[k] and tail[k] are the lengths the blends take from the start and
    the end of segment k (fixed: they do not depend on the speed).  Returns
    v: list (M) of the blend speed at each waypoint (0 at the ends).
    """
    n = path.segment_count
    v = [0.0] * (n + 1)
    for m in range(1, n):
        k = m - 1
        v[m] = min(caps[m], _reach(path, k, v[k], path.lengths[k] - head[k] - tail[k]))
    for k in range(n - 1, 0, -1):
        avail = path.lengths[k] - head[k] - tail[k]
        if v[k] > v[k + 1] and not fits(v[k], v[k + 1], avail, path.a_track[k],
                                        path.j_track[k]):
            v[k] = _reach(path, k, v[k + 1], avail)
    return v


class Blend:
    """
    One blend to lay down between two segments.

    d_in, d_out: the lengths it takes from the end of the incoming and the
    start of the outgoing segment (axes' units); add: callable(builder)
    that adds its pieces to a :class:`~pickplace_ros.planner.trajectory.PieceBuilder`.
    """

    __slots__ = ('d_in', 'd_out', 'add')

    def __init__(self, d_in, d_out, add):
        self.d_in = d_in
        self.d_out = d_out
        self.add = add


def assemble(path, mode, start, end, blends):
    """
    Turn chosen speeds and blends into polynomial pieces and a Trajectory.

    start, end: lists (M - 1) of segment boundary speeds; blends: list (M)
    of None (no blend: the ends, or a stop) or a :class:`Blend` per
    waypoint; mode: the law's name, stored on the Trajectory.
    """
    n = path.segment_count
    builder = PieceBuilder(path.points.shape[1])
    head = 0.0
    for k in range(n):
        blend = blends[k + 1] if k + 1 < n else None
        tail = 0.0 if blend is None else blend.d_in
        e = path.directions[k]
        length = path.lengths[k] - head - tail
        try:
            prof = segment_profile(max(0.0, length), start[k], end[k], path.v_track[k],
                                   path.a_track[k], path.j_track[k])
        except ValueError as exc:  # a planner defect, not bad input: say where
            raise RuntimeError(f'segment {k}: {exc}') from exc
        dur, rows, _ = phase_cubics(prof.durations, prof.jerks, start[k])
        builder.add_track('segment', k, path.points[k] + e * head, dur, e, rows)
        if blend is not None:
            blend.add(builder)
        head = 0.0 if blend is None else blend.d_out
    durations, coeffs, kinds, indices = builder.build()
    return Trajectory(durations, coeffs, kinds, indices, path.points, path.input_radii,
                      path.limits, mode)
