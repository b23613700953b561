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

import math

import numpy as np

from . import segment_batch
from .kernel import phase_cubics_many, ramp_distance, ramp_distance_many
from .profile import max_reachable_speed, segment_profile
from .tolerances import FIT_SLACK
from .trajectory import as_pieces, N_COEFFS, Pieces, TrackPieces, Trajectory

#: Passes of the fast mode's stop-or-blend comparison (a switch changes its neighbours').
STOP_SWITCH_PASSES = 4
#: A segment's seven constant-jerk phases: their jerks in units of the track's j_max.
_SEGMENT_JERK_SIGNS = np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])
_SEGMENT_PHASES = _SEGMENT_JERK_SIGNS.size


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


def _fits_many(v0, v1, length, a_max, j_max):
    """Return fits elementwise: (K,) bool for arrays (K,) of speeds, lengths and limits."""
    return ramp_distance_many(v0, v1, a_max, j_max) <= length * (1.0 + FIT_SLACK)


def _track_arrays(path):
    """Return (lengths, v_track, a_track, j_track) of path as arrays (M - 1,)."""
    return path.track_arrays


def stop_everywhere_time(path):
    """Return the motion time in s of stopping at every waypoint of path."""
    lengths, v_track, a_track, j_track = _track_arrays(path)
    zeros = np.zeros(path.segment_count)
    return sum(segment_batch.durations(lengths, zeros, zeros, v_track, a_track,
                                       j_track).tolist())


def speeds_fast(path, corners, speculate=True):
    """
    Choose blend speeds for the time-optimal blend; see the module docstring.

    corners: the path's :class:`~pickplace_ros.planner.fast_blend.Corners`.
    Returns (start, end): lists (M - 1) of each segment's boundary speeds.
    speculate: take each forward step's outcome from the batch of
    :func:`_forward_guess` where that batch proves it, and test the backward
    sweep's fits at once (False: every step scalar, as a reference; the
    same speeds bit for bit).
    """
    n = path.segment_count
    start = [0.0] * n
    end = [0.0] * n
    head = [0.0] * n
    tail = [0.0] * n
    caps_in, caps_out = path.corner_caps_all()
    inner_in = np.array(caps_in[1:n])
    scaled = [0.0] + (corners.joint_scales(inner_in, np.array(caps_out[1:n]))
                      * inner_in).tolist() + [0.0]
    # Where the segment before is long enough, v_in is the scaled cap: search v_out for all
    # those corners at once and use the result where the sweep finds that v_in.
    guess = [math.nan] + corners.max_speeds_out(np.arange(n - 1), np.array(scaled[1:n]),
                                                np.array(caps_out[1:n])).tolist()
    sure, spec_start, spec_head, spec_tail = _forward_guess(path, corners, scaled, guess)
    if not speculate:
        sure = [False] * n
    # Whether the segment before corner m starts as the batch assumed (start and head).
    as_guessed = True
    for m in range(1, n):
        if corners.blocked[m]:
            as_guessed = True  # the next segment starts at rest, as the batch assumed
            continue
        k = m - 1
        if as_guessed and sure[m]:
            end[k], start[m], tail[k], head[m] = scaled[m], guess[m], spec_tail[m], spec_head[m]
            continue
        corner = corners.each[m]
        cap_out = caps_out[m]
        avail = path.lengths[k] - head[k]
        v_in = min(scaled[m], _reach(path, k, start[k], avail))
        v_out = guess[m] if v_in == scaled[m] else corner.max_speed(v_in, cap_out, 'out')
        if v_out is None or v_out != v_out:  # None, or NaN from the batch: 0 does not fit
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
        as_guessed = v_out == spec_start[m] and d_out == spec_head[m]
    _backward_sweep(path, corners, start, end, head, tail, speculate)
    # A switch changes the neighbours' comparisons: revisit those until none changes.
    todo = range(1, n)
    for _ in range(STOP_SWITCH_PASSES):
        switched = _stop_where_faster(path, corners, start, end, head, tail, todo)
        todo = sorted({j for m in switched for j in (m - 1, m + 1) if 0 < j < n})
        if not todo:
            break
    return start, end


#: Relative margin by which the batch of _forward_guess must find a ramp shorter than its
#: length before it trusts the scalar max_reachable_speed to reach the speed (that root is
#: exact to a few ulps; the margin is many orders above that).
_GUESS_MARGIN = 1e-6


def _forward_guess(path, corners, scaled, guess):
    """
    Return the forward sweep's likely outcome at every corner, computed at once.

    The guess: each corner m blends at (scaled[m], guess[m]), the segment
    before it starting as the guess at m - 1 left it (at rest after a
    blocked corner).  Returns lists (M - 1): sure[m], whether the scalar step
    at m provably gives exactly that outcome when segment m - 1 starts as
    guessed (v_in = scaled[m] because the segment reaches it with margin, or
    starts at least that fast; v_out = guess[m] a number; the ramp fits
    after the reserved length), and the guessed start[m], head[m] (the
    out-speed and reserved length of corner m) and tail[m - 1] (as tail[m]).
    """
    n = path.segment_count
    lengths, v_track, a_track, j_track = _track_arrays(path)
    rows = np.arange(n - 1)
    v_in = np.array(scaled[1:n])
    v_out = np.array(guess[1:n])
    blocked = np.array(corners.blocked[1:n], dtype=bool)
    valid = ~blocked & (v_out == v_out)
    with np.errstate(invalid='ignore'):
        d_in, d_out = corners.reaches(rows, v_in, np.where(valid, v_out, 0.0))
    d_in, d_out = np.where(valid, d_in, 0.0), np.where(valid, d_out, 0.0)
    # The segment before corner m (index m - 1) starts at the guess of corner m - 1.
    s0 = np.concatenate(([0.0], np.where(valid, v_out, 0.0)[:-1]))
    h0 = np.concatenate(([0.0], d_out[:-1]))
    avail = lengths[:-1] - h0
    k_v, k_a, k_j = v_track[:-1], a_track[:-1], j_track[:-1]
    with np.errstate(invalid='ignore'):
        reached = (v_in <= s0) | (ramp_distance_many(s0, v_in, k_a, k_j)
                                  <= np.maximum(0.0, avail) * (1.0 - _GUESS_MARGIN))
        fit = (v_in <= s0) | _fits_many(s0, v_in, avail - d_in, k_a, k_j)
    sure = valid & reached & fit & (v_in <= k_v) & (0.0 <= s0) & (s0 <= k_v)
    pad = [False]
    return (pad + sure.tolist(), [0.0] + np.where(valid, v_out, 0.0).tolist(),
            [0.0] + d_out.tolist(), [0.0] + d_in.tolist())


def _backward_sweep(path, corners, start, end, head, tail, batch=True):
    """
    Lower the higher speed of every segment whose ramp does not fit (in place, lists).

    The fit of every segment is tested at once; a segment is tested again
    alone only where the step after it changed its tail (batch False: every
    segment alone; the same result).
    """
    n = path.segment_count
    lengths, _, a_track, j_track = _track_arrays(path)
    fit = _fits_many(np.array(start), np.array(end), lengths - np.array(head) - np.array(tail),
                     a_track, j_track).tolist() if batch else [False] * n
    changed = False
    for k in range(n - 1, -1, -1):
        avail = path.lengths[k] - head[k] - tail[k]
        if not changed and fit[k]:
            continue
        changed = False
        if fits(start[k], end[k], avail, path.a_track[k], path.j_track[k]):
            continue
        if end[k] > start[k]:
            end[k] = _reach(path, k, start[k], avail)
            tail[k], head[k + 1] = corners.each[k + 1].reach(end[k], start[k + 1])
        else:
            start[k] = _reach(path, k, end[k], avail)
            if k > 0:
                tail[k - 1], head[k] = corners.each[k].reach(end[k - 1], start[k])
                changed = True


def _stop_where_faster(path, corners, start, end, head, tail, todo):
    """
    Stop at the corners where blending is slower than stopping (in place).

    A blend adds a velocity change with jerk phases of its own, while a
    segment that decelerates to rest anyway saves only about v / a by ending
    at speed v instead.  For slow blends (small spheres, sharp reversals)
    stopping is therefore faster: compare both locally, with the outer
    speeds of the two adjacent segments fixed, and keep the faster.
    todo: the corners to examine, in order.  Returns the switched corners.

    Of what a switch changes, corner m reads only what a switch at m - 1
    sets to 0 (its out-speed start[m - 1] and reserved length head[m - 1]),
    so both outcomes of every comparison are computed at once, and the pass
    in order picks the one its predecessor's choice calls for.
    """
    todo = list(todo)
    arrays = _track_arrays(path) + tuple(np.asarray(x, dtype=float)
                                         for x in (start, end, head, tail))
    both = _stop_faster_many(corners, arrays, todo + todo, [False] * len(todo)
                             + [True] * len(todo)).tolist()
    faster, faster_after = both[:len(todo)], both[len(todo):]
    switched = []
    for m, stop, stop_after in zip(todo, faster, faster_after):
        if switched and switched[-1] == m - 1:
            stop = stop_after
        if stop:
            end[m - 1] = start[m] = 0.0
            tail[m - 1] = head[m] = 0.0
            switched.append(m)
    return switched


def _stop_faster_many(corners, arrays, todo, after_switch):
    """
    Return (T,) bool: whether stopping at each corner of todo (T,) beats its blend.

    arrays: (lengths, v_track, a_track, j_track, start, end, head, tail) as
    arrays; after_switch: (T,) bool, compare as if the previous corner had
    switched to a stop (its out-speed and reserved length 0).
    """
    m = np.asarray(todo, dtype=int)
    lengths, v_track, a_track, j_track, start, end, head, tail = arrays
    k0, k1 = m - 1, m
    a, b = end[k0], start[k1]
    zeros = np.zeros(m.size)
    after_switch = np.asarray(after_switch, dtype=bool)
    v_from = np.where(after_switch, 0.0, start[k0])
    len0 = lengths[k0] - np.where(after_switch, 0.0, head[k0])
    len1 = lengths[k1] - tail[k1]
    # Blending where stopping does not fit either is kept, as is a corner already at rest.
    ok = (~((a <= 0.0) & (b <= 0.0))
          & _fits_many(v_from, zeros, len0, a_track[k0], j_track[k0])
          & _fits_many(zeros, end[k1], len1, a_track[k1], j_track[k1]))
    out = np.zeros(m.size, dtype=bool)
    rows = np.flatnonzero(ok)
    if rows.size == 0:
        return out
    k0, k1, a, b, len0, len1, zeros, v_from = (
        x[rows] for x in (k0, k1, a, b, len0, len1, zeros, v_from))
    t_blend = corners.exact_time(k0, a, b)
    d_in, d_out = 0.5 * a * t_blend, 0.5 * b * t_blend
    # Four segment times per corner: blended in and out, stopped in and out.
    ks = np.concatenate((k0, k1, k0, k1))
    times = segment_batch.durations(
        np.maximum(0.0, np.concatenate((len0 - d_in, len1 - d_out, len0, len1))),
        np.concatenate((v_from, b, v_from, zeros)),
        np.concatenate((a, end[k1], zeros, end[k1])), v_track[ks], a_track[ks], j_track[ks])
    t_in, t_out, s_in, s_out = times.reshape(4, rows.size)
    out[rows] = s_in + s_out < t_blend + t_in + t_out
    return out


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


class Blends:
    """
    The blends of one plan, all laid down at once.

    corners: (B,) the waypoint of each blend, increasing; d_in, d_out: (B,)
    the lengths each takes from the end of its incoming and the start of its
    outgoing segment (axes' units); durations (Q,) s and coeffs (Q, 7, D):
    every blend piece, a blend's pieces consecutive and in time order;
    owner (Q,): the position in corners of each piece's blend.  A blend may
    have no pieces (speeds that need no blend).
    """

    __slots__ = ('corners', 'd_in', 'd_out', 'durations', 'coeffs', 'owner')

    def __init__(self, corners, d_in, d_out, durations, coeffs, owner):
        self.corners = np.asarray(corners, dtype=int).reshape(-1)
        self.d_in = np.asarray(d_in, dtype=float).reshape(-1)
        self.d_out = np.asarray(d_out, dtype=float).reshape(-1)
        self.durations = np.asarray(durations, dtype=float).reshape(-1)
        self.coeffs = as_pieces(coeffs)
        self.owner = np.asarray(owner, dtype=int).reshape(-1)

    @classmethod
    def none(cls, dim):
        """Return no blends at all (D = dim axes): the motion rests at every waypoint."""
        return cls([], [], [], [], np.zeros((0, N_COEFFS, dim)), [])


def _segment_tables(path, start, end, length):
    """Return the phase durations (S, 7) of every segment; RuntimeError names a bad one."""
    _, v_track, a_track, j_track = path.track_arrays
    try:
        return segment_batch.phase_durations(length, start, end, v_track, a_track, j_track)[3]
    except ValueError:
        pass
    # A planner defect, not bad input: say where (the first segment the scalar solver rejects).
    for k in range(path.segment_count):
        try:
            segment_profile(length[k], start[k], end[k], v_track[k], a_track[k], j_track[k])
        except ValueError as exc:
            raise RuntimeError(f'segment {k}: {exc}') from exc
    raise RuntimeError('segment profiles: rejected in a batch, accepted one by one')


def assemble(path, mode, start, end, blends):
    """
    Turn chosen speeds and blends into polynomial pieces and a Trajectory.

    start, end: (M - 1) segment boundary speeds (m/s or units/s);
    blends: the :class:`Blends` of the plan (waypoints without one are
    passed at rest: the ends, or a stop); mode: the law's name, stored on
    the Trajectory.  Every segment's profile and piece is computed at once.
    """
    n = path.segment_count
    dim = path.points.shape[1]
    start = np.asarray(start, dtype=float)
    end = np.asarray(end, dtype=float)
    head = np.zeros(n)
    tail = np.zeros(n)
    tail[blends.corners - 1] = blends.d_in
    head[blends.corners] = blends.d_out
    length = np.maximum(0.0, path.track_arrays[0] - head - tail)
    table = _segment_tables(path, start, end, length)
    jerks = path.track_arrays[3][:, None] * _SEGMENT_JERK_SIGNS
    rows, kept = phase_cubics_many(table, jerks, start)
    e = path.directions
    seg_index = np.broadcast_to(np.arange(n)[:, None], kept.shape)[kept]
    # Segment k is slot 2k, the blend at waypoint m slot 2m - 1: the order of the motion.
    slots = np.concatenate((2 * seg_index, 2 * blends.corners[blends.owner] - 1))
    order = np.argsort(slots, kind='stable')
    durations = np.concatenate((table[kept], blends.durations))[order]
    # Each piece at its place in the motion, the phases of non-zero length only; the segments'
    # coefficients are built only for the pieces sampled (TrackPieces).
    is_blend = order >= seg_index.size
    head_points = path.points[:-1] + e * head[:, None]
    pieces = Pieces([TrackPieces(seg_index, rows[kept], e, head_points), blends.coeffs],
                    is_blend, np.where(is_blend, order - seg_index.size, order), dim)
    indices = np.concatenate((seg_index, blends.corners[blends.owner]))[order]
    return Trajectory(durations, pieces, is_blend, indices, path.points, path.input_radii,
                      path.limits, mode)
