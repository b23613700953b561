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
The ``optimal`` mode's chain of constant-jerk phases, seeded from the fast plan.

:class:`PhaseChain` cuts a path into its phases (:mod:`.phase_lp`):
segment 0, blend 1, segment 1, ... Every constant-jerk piece of the fast
plan becomes a group of STEPS_SEGMENT (segment) or STEPS_BLEND (blend)
equal steps sharing one duration, the piece's duration divided among them
(the seed); a corner where fast stops gets a blend group of STEPS_NEW_BLEND
steps of its own.  Where two spheres touch (their radii cover the segment
between them, :func:`_point_junctions`) the segment has no phase: the blend
before ends at the touching point where the one after starts, and fast's
pieces on that segment go to the two blends, split where fast passes the
point (:func:`_split_at`), a short piece next to it merged away
(:func:`_touching_side`).  :mod:`.optimal` optimises the durations.
"""

import math

import numpy as np

from .phase_lp import BlendPhase, SegmentPhase
from .profile import track_limits_many

#: Steps per constant-jerk piece of the fast plan, on segments and in blends.
STEPS_SEGMENT = 2
STEPS_BLEND = 3
#: Steps of the blend group at a corner where the fast plan stops.
STEPS_NEW_BLEND = 8
#: Relative gap of a segment's outside part under which its two spheres touch (a point junction).
TOUCH_TOL = 1e-10
#: The least part of fast's piece at a touching point split off into a step group of its own.
SPLIT_LEAST = 0.25


def _blend_basis(e_in, e_out):
    """Return an orthonormal basis (D, q) of the corner's plane, q = 2 (1 in 1-D)."""
    dim = len(e_in)
    b1 = e_in
    w = e_out - (e_out @ b1) * b1
    if np.linalg.norm(w) <= 1e-9:
        if dim == 1:
            return b1[:, None]
        # A reversal: turn in the plane of the axis least along the segment.
        w = np.zeros(dim)
        w[int(np.argmin(np.abs(b1)))] = 1.0
        w -= (w @ b1) * b1
    return np.stack([b1, w / np.linalg.norm(w)], axis=1)


def _fast_groups(fast):
    """Return {(kind, index): [piece durations]} of the fast plan, s."""
    bounds = fast.piece_boundaries
    out = {}
    for kind, index, t0, t1 in fast.intervals:
        i0 = int(np.searchsorted(bounds, t0 - 1e-12))
        i1 = int(np.searchsorted(bounds, t1 - 1e-12))
        durs = np.diff(bounds[i0:i1 + 1])
        out[(kind, index)] = [float(d) for d in durs if d > 1e-9]
    return out


def _point_junctions(points, lengths, dirs, blend, balls, bases):
    """
    Return {k: touching point (D,)} of the segments left with no straight part.

    Segment k (between the blends of its two waypoints) is a point junction
    when the two spheres' radii cover it (to a relative TOUCH_TOL), the two
    blends move in the same plane (always in 2-D) and the point lies in
    every ball of both corners: the path must pass through that point and
    nowhere else on the segment, so its velocity there is free, not pinned
    to the segment's direction.  (Blends in different planes could only
    meet on their common line, the segment: those keep the segment phase.)
    """
    out = {}
    for k in range(1, len(lengths) - 1):
        if not (blend[k] and blend[k + 1]):
            continue
        r0 = min(r for _, r in balls[k])
        r1 = min(r for _, r in balls[k + 1])
        if r0 + r1 < lengths[k] * (1.0 - TOUCH_TOL):
            continue
        b0, b1 = bases[k], bases[k + 1]
        if b0.shape != b1.shape or np.abs(b1 - b0 @ (b0.T @ b1)).max() > 1e-9:
            continue
        point = points[k] + dirs[k] * (lengths[k] * r0 / (r0 + r1))
        inside = all(np.linalg.norm((point - points[m])[axes]) <= radius * (1.0 + 1e-12)
                     for m in (k, k + 1) for axes, radius in balls[m])
        if inside:
            out[k] = point
    return out


def _split_at(fast, durations, k, offset):
    """
    Return (before, after, t) of fast's pieces on segment k split where it passes a point.

    durations: fast's piece durations on the segment (s), or None (fast has
    no segment phase there); offset: the point's offset (D,) from the
    segment's start.  before / after: the durations up to / from the time
    t (s) fast passes it (None: no pieces), the piece there split in two
    unless a part would be shorter than SPLIT_LEAST of it.
    """
    if not durations:
        return [], [], None
    (t0, t1), = [(a, b) for kind, index, a, b in fast.intervals
                 if kind == 'segment' and index == k]
    e = offset / np.linalg.norm(offset)
    times = np.linspace(t0, t1, 65)
    s = (fast.sample(times)[0] - fast.waypoints[k]) @ e
    t = float(np.interp(float(offset @ e), s, times))       # s grows along the segment
    bounds = t0 + np.concatenate([[0.0], np.cumsum(durations)])
    piece = int(np.clip(np.searchsorted(bounds, t) - 1, 0, len(durations) - 1))
    part = (t - bounds[piece]) / durations[piece]
    if SPLIT_LEAST <= part <= 1.0 - SPLIT_LEAST:
        return (list(durations[:piece]) + [t - bounds[piece]],
                [bounds[piece + 1] - t] + list(durations[piece + 1:]), t)
    # A short part would be a short step at the touching point, where the knot after it
    # must be the polygon's bulge margin inside: cut at the nearer piece boundary instead.
    cut = piece + int(part > 0.5)
    return list(durations[:cut]), list(durations[cut:]), float(bounds[cut])


def _touching_side(pieces, outer, before=True):
    """
    Return (pieces, moved s): fast's pieces on one side of a touching point, short ones merged.

    pieces: durations (s) in time order, between the point and the blend
    before it (before=True) or after it (before=False); outer: that blend's
    own piece next to them (s).  The piece next to the point, while shorter
    than SPLIT_LEAST of the longest of them and outer, is merged into its
    neighbour away from the point, or, if that is the blend's piece, taken
    out and its time returned (moved: for the blend's piece; 0.0 when
    none is): the knot between a short and a long step would be an interior
    knot practically at the touching point, which must keep the bulge
    margin of the longer step inside the sphere, for any durations.  (Fast
    blends nearly fill touching spheres: on zigzag-21x0.05 its segments
    between them last 2e-5 s against 0.08 s for its blend pieces, and the
    chain with those steps had no feasible seed at any of optimal's SEED_SCALES.)
    The pieces are returned in time order.
    """
    out = list(pieces) if before else list(pieces)[::-1]   # the point's side last
    while out and out[-1] < SPLIT_LEAST * max(out[:-1] + [outer]):
        if len(out) > 1:
            short = out.pop()
            out[-1] += short
        else:
            return [], out.pop()
    return (out if before else out[::-1]), 0.0


class PhaseChain:
    """
    The phases of a path and the seed durations of their step groups.

    points (N, D), lengths (N-1,) and dirs (N-1, D): the waypoints, the
    segments' lengths and unit directions (m); points_at: {k: (D,)} the
    touching point of every segment k with no phase of its own (a point
    junction; none when built with touching=False); phases: the
    SegmentPhase / BlendPhase objects in path order; seed (G,): every
    group's step duration (s); fast_start: {(kind, index): s} when fast
    starts each of its intervals (a blend after a touching point: when fast
    passes the point).
    """

    def __init__(self, points, eps_in, eps_out, balls, corner_limits, limits, fast,
                 touching=True):
        """
        Cut the path into phases seeded from the fast plan.

        points: (N, D) waypoints; eps_in / eps_out: (N,) the blends' extents
        along the segments in and out (m); balls: per waypoint, a list of
        (axes, radius) the blend must stay in; corner_limits(m): the (D,)
        velocity, acceleration and jerk limits of blend m; limits: the
        path's Limits; fast: the fast plan (Trajectory).
        """
        self.points = points
        delta = np.diff(points, axis=0)
        self.lengths = np.linalg.norm(delta, axis=1)
        self.dirs = delta / self.lengths[:, None]
        vt, at, jt = track_limits_many(self.dirs, limits.velocity, limits.acceleration,
                                       limits.jerk)
        n_seg = len(self.lengths)
        blend = [0 < m < n_seg and eps_in[m] > 0.0 and eps_out[m] > 0.0 and bool(balls[m])
                 for m in range(n_seg + 1)]
        bases = {m: _blend_basis(self.dirs[m - 1], self.dirs[m]) for m in range(n_seg + 1)
                 if blend[m]}
        self.points_at = (_point_junctions(points, self.lengths, self.dirs, blend, balls, bases)
                          if touching else {})
        pieces = _fast_groups(fast)
        self.fast_start = {(kind, index): t0 for kind, index, t0, _ in fast.intervals}
        self.phases, self.seed = [], []
        for k in range(n_seg):
            m = k + 1
            lead, moved = [], 0.0
            if k in self.points_at:
                lead, moved = self._touching_point(k, bases[k], fast, pieces)
            else:
                durs = pieces.get(('segment', k)) or [1e-3 * fast.duration / n_seg]
                if len(durs) == 1:
                    # Two groups at least: a window may cut the segment between them.
                    durs = [0.5 * durs[0], 0.5 * durs[0]]
                self.phases.append(SegmentPhase(
                    k, self.lengths[k], vt[k], at[k], jt[k], not blend[k],
                    eps_out[k] if blend[k] else 0.0, not blend[m],
                    self.lengths[k] - eps_in[m] if blend[m] else 0.0,
                    self._groups(durs, STEPS_SEGMENT)))
            if m < n_seg and blend[m]:
                durs = list(pieces.get(('blend', m), []))
                if durs:
                    durs[0] += moved
                    ids = lead + self._groups(durs, STEPS_BLEND)
                else:
                    # Fast stops here: about the time to cross the sphere from rest.
                    radius = min(eps_in[m], eps_out[m])
                    ids = lead + self._groups([4.0 * math.sqrt(radius / min(at[k], at[m]))],
                                              STEPS_NEW_BLEND)
                self.phases.append(self._blend_phase(m, bases[m], corner_limits(m), balls[m],
                                                     ids))
                if k in self.points_at:
                    self.phases[-1].start_point = bases[m].T @ (self.points_at[k] - points[m])
        self.seed = np.array(self.seed)

    def _groups(self, durations, steps):
        """Return the ids of new groups, steps each, one per duration (s) / steps of seed."""
        ids = []
        for d in durations:
            ids += [len(self.seed)] * steps
            self.seed.append(d / steps)
        return ids

    def _touching_point(self, k, basis, fast, pieces):
        """
        End the blend before segment k at its touching point; return the blend after's lead.

        basis: (D, q) the blend before's basis; pieces: fast's piece
        durations by interval (:func:`_fast_groups`).  Fast's pieces on the
        segment (it blends inside smaller spheres) go to the two blends,
        split where fast passes the point; those before it are appended to
        the blend before, the time of a short one merged away added to its
        last piece.  Returns (group ids, moved s): the groups after the
        point, which start the blend after, and the time to add to that
        blend's first piece.
        """
        point = self.points_at[k] - self.points[k]
        prev = self.phases[-1]
        prev.end_point = basis.T @ point
        before, after, t_touch = _split_at(fast, pieces.get(('segment', k)), k, point)
        if t_touch is not None:
            self.fast_start[('blend', k + 1)] = t_touch
        last, steps = prev.groups[-1], np.count_nonzero(prev.groups == prev.groups[-1])
        before, moved = _touching_side(before, self.seed[last] * steps)
        self.seed[last] += moved / steps
        prev.groups = np.concatenate([prev.groups, self._groups(before, STEPS_SEGMENT)]
                                     ).astype(int)
        own = pieces.get(('blend', k + 1))
        if not own:
            return self._groups(after, STEPS_SEGMENT), 0.0
        after, moved = _touching_side(after, own[0], before=False)
        return self._groups(after, STEPS_SEGMENT), moved

    def _blend_phase(self, m, basis, limits_m, balls_m, ids):
        """Return blend m's BlendPhase: basis (D, q), limits_m its (vmax, amax, jmax) (D,)."""
        vmax, amax, jmax = limits_m
        ball_rows = [(basis[axes], radius, float(np.linalg.norm(amax[axes])))
                     for axes, radius in balls_m]
        return BlendPhase(m, basis, basis.T @ self.dirs[m - 1], basis.T @ self.dirs[m],
                          vmax, amax, jmax, ball_rows, ids)
