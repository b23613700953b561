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
The path: input checks, clean-up (seed 000, 4.2.1) and the one path object.

What industrial controllers do with a waypoint list, made explicit:
validate, drop adjacent duplicates, pass colinear waypoints straight, and
shrink blend radii so that blend spheres neither overlap nor swallow more
than half of a segment.  The result is a :class:`Path`, which the speed
planning (sequencing), the blend laws and the pose planner all read.
"""

import math

import numpy as np

from . import rowwise
from .errors import as_float_array, PlanningError
from .limits import Limits, MAX_AXES
from .profile import track_limits_many
from .tolerances import AXIS_COMPONENT_PRECISION, COLINEAR_PRECISION, DUPLICATE_PRECISION

#: Largest accepted coordinate magnitude: beyond it double precision cannot
#: resolve micrometres, so such input is a unit error rather than a path.
MAX_COORDINATE = 1e6


class Path:
    """
    A cleaned path with its blend budgets and track limits.

    - points: (M, D) waypoints (duplicates and straight-through points
      removed); lengths: list (M - 1) of segment lengths; directions:
      (M - 1, D) unit vectors; all in the axes' units.
    - eps_in, eps_out: lists (M) of how far the blend at each waypoint may
      reach back along the incoming segment and forward along the outgoing
      one (0 at the ends, at most half of each adjacent segment).
    - input_radii: (N,) the effective radius reported per input waypoint.
    - limits: the :class:`Limits` (D axes); v_track, a_track, j_track:
      lists (M - 1) of each segment's limits along its direction;
      track_arrays: (lengths, v_track, a_track, j_track) as read-only
      arrays (M - 1,).
    - corner_limits: None, or a list (M) of None or (v_max, a_max, j_max)
      arrays (D,) that replace the limits inside the blend at that
      waypoint (the orientation blends use it to keep the true angular
      rates within the limits).

    Lists rather than arrays for the per-segment values: the speed sweeps
    read them one at a time, where numpy scalars cost more.
    """

    def __init__(self, points, limits: Limits, eps_in=None, eps_out=None, input_radii=None,
                 corner_limits=None):
        self.points = np.asarray(points, dtype=float)
        self.limits = limits
        delta = np.diff(self.points, axis=0)
        lengths = rowwise.norms(delta)
        self.lengths = lengths.tolist()
        self.directions = delta / lengths[:, None]
        track = track_limits_many(self.directions, limits.velocity, limits.acceleration,
                                  limits.jerk)
        self.v_track, self.a_track, self.j_track = (x.tolist() for x in track)
        self.track_arrays = (lengths,) + tuple(track)
        for arr in self.track_arrays:
            arr.flags.writeable = False  # shared by every with_budgets copy
        self._set_budgets(eps_in, eps_out, input_radii, corner_limits)

    def _set_budgets(self, eps_in, eps_out, input_radii, corner_limits):
        zeros = np.zeros(len(self.points))
        self.eps_in = np.asarray(zeros if eps_in is None else eps_in, dtype=float).tolist()
        self.eps_out = np.asarray(zeros if eps_out is None else eps_out, dtype=float).tolist()
        self.input_radii = np.asarray(zeros if input_radii is None else input_radii,
                                      dtype=float)
        self.corner_limits = corner_limits

    def with_budgets(self, eps_in, eps_out, input_radii, corner_limits=None):
        """Return this path with other blend budgets (same arguments as the constructor)."""
        out = object.__new__(Path)
        out.__dict__.update(self.__dict__)
        out._set_budgets(eps_in, eps_out, input_radii, corner_limits)
        return out

    @property
    def segment_count(self):
        """Return the number of segments M - 1."""
        return len(self.lengths)

    def corner_limit_arrays(self, m):
        """Return (v_max, a_max, j_max) (D,) in force inside the blend at waypoint m."""
        special = self.corner_limits
        if special is not None and special[m] is not None:
            return special[m]
        return self.limits.velocity, self.limits.acceleration, self.limits.jerk

    def corner_limit_stack(self):
        """Return (v_max, a_max, j_max) (M - 2, D): corner_limit_arrays of the inner corners."""
        count = len(self.points) - 2
        out = [np.broadcast_to(lim, (count, lim.size)).copy()
               for lim in (self.limits.velocity, self.limits.acceleration, self.limits.jerk)]
        special = self.corner_limits
        if isinstance(special, CornerLimits):
            for i, arr in enumerate(out):
                arr[special.rows - 1] = special.stack[:, i]
        elif special is not None:
            rows = [m - 1 for m in range(1, count + 1) if special[m] is not None]
            if rows:
                for arr, i in zip(out, range(3)):
                    arr[rows] = [special[r + 1][i] for r in rows]
        return tuple(out)

    def corner_caps_all(self):
        """
        Return (cap_in, cap_out): lists (M) of the largest blend speeds in and out per waypoint.

        From the velocity limits in force at each corner: the segments'
        track limits, lowered by the corner limits' v_max projected on the
        two directions where there are some (0 at the ends).  One vectorised
        pass: this runs on every plan of up to 10,000 waypoints.
        """
        count = len(self.points)
        v_track = self.track_arrays[1]
        cap_in, cap_out = np.zeros(count), np.zeros(count)
        cap_in[1:-1] = v_track[:-1]
        cap_out[1:-1] = v_track[1:]
        special = self.corner_limits
        if isinstance(special, CornerLimits):
            rows, v_max = special.rows, special.stack[:, 0]
        else:
            rows = np.array([] if special is None else [m for m in range(1, count - 1)
                                                        if special[m] is not None], dtype=int)
            v_max = np.array([special[m][0] for m in rows.tolist()])
        for caps, dirs in ((cap_in, self.directions[rows - 1]), (cap_out, self.directions[rows])):
            if rows.size:
                e = np.abs(dirs)
                used = e > AXIS_COMPONENT_PRECISION
                limit = rowwise.minima(np.where(used, v_max / np.where(used, e, 1.0), np.inf))
                caps[rows] = np.minimum(caps[rows], limit)
        return cap_in.tolist(), cap_out.tolist()


class CornerLimits:
    """
    Path.corner_limits as arrays: a sequence (M) of None or (v_max, a_max, j_max) (D,) each.

    rows: (R,) the waypoints that have limits of their own, increasing;
    stack: (R, 3, D) their v_max, a_max, j_max.  Indexing gives what the
    list form holds (views of stack); Path reads the arrays directly.
    """

    def __init__(self, count, rows, stack):
        self.rows = np.asarray(rows, dtype=int)
        self.stack = np.asarray(stack, dtype=float)
        self._count = count
        self._where = None  # {waypoint: row}, built when first indexed

    def __len__(self):
        """Return M, the number of waypoints."""
        return self._count

    def __getitem__(self, m):
        """Return None or the (v_max, a_max, j_max) in force at waypoint m."""
        if not -self._count <= m < self._count:
            raise IndexError(m)
        if self._where is None:
            self._where = dict(zip(self.rows.tolist(), range(self.rows.size)))
        r = self._where.get(m % self._count)
        if r is None:
            return None
        v, a, j = self.stack[r]
        return v, a, j


def as_waypoints(waypoints, blend_radii):
    """
    Validate shapes and values; return float arrays (N, D) and (N,).

    Raises PlanningError naming the waypoint index and the value.
    """
    pts = as_float_array(waypoints, 'waypoints', '(N, D)')
    if pts.ndim == 1:
        pts = pts[:, None]
    if pts.ndim != 2:
        raise PlanningError(f'waypoints must have shape (N, D), got {pts.shape}')
    n, dim = pts.shape
    if n < 2:
        raise PlanningError(f'need at least 2 waypoints (pick and place), got {n}', value=n)
    if not 1 <= dim <= MAX_AXES:
        raise PlanningError(f'waypoints have {dim} axes; 1 to {MAX_AXES} are supported',
                            value=dim)
    bad = ~np.isfinite(pts)
    if bad.any():
        i, k = np.argwhere(bad)[0]
        raise PlanningError(f'waypoint {i}: coordinate {k} is {float(pts[i, k])!r}, not finite',
                            index=int(i), value=float(pts[i, k]))
    big = np.abs(pts) > MAX_COORDINATE
    if big.any():
        i, k = np.argwhere(big)[0]
        raise PlanningError(f'waypoint {i}: coordinate {k} = {pts[i, k]:g} exceeds '
                            f'{MAX_COORDINATE:g} in magnitude', index=int(i),
                            value=float(pts[i, k]))
    return pts, as_budgets(blend_radii, n, 'blend radius', 'blend radii')


def as_budgets(values, n, name, plural):
    """
    Validate per-waypoint budgets (blend radii, blend angles): (n,) finite, >= 0.

    name, plural: what to call one value and several in messages.  Returns
    floats (n,); raises PlanningError naming the waypoint and the value.
    """
    out = as_float_array(values, plural, '(N,)').reshape(-1)
    if out.size != n:
        raise PlanningError(f'{out.size} {plural} for {n} waypoints: need one per waypoint',
                            value=out.size)
    bad = np.flatnonzero(~(np.isfinite(out) & (out >= 0.0)))
    if bad.size:
        i = int(bad[0])
        x = float(out[i])
        what = 'is not finite' if not math.isfinite(x) else 'is negative'
        raise PlanningError(f'waypoint {i}: {name} {x!r} {what}', index=i, value=x)
    return out


def reduce_waypoints(points, merge_colinear=True):
    """
    Collapse adjacent duplicates and drop straight-through waypoints.

    points: (N, D) validated waypoints.  Returns a list with, per kept
    waypoint, the input indices it stands for (a run of duplicates; its
    first entry is the representative, the place keeps the last).  Dropped
    straight-through waypoints belong to no entry.  Raises PlanningError
    when all points coincide.
    """
    n = len(points)
    # Vectorised: this runs on every plan, 10,000 waypoints included.
    step = rowwise.norms(np.diff(points, axis=0))
    starts = np.flatnonzero(np.concatenate(([True], step > DUPLICATE_PRECISION)))
    if len(starts) < 2:
        raise PlanningError(f'all {n} waypoints are the same point {points[0].tolist()}: '
                            'pick and place coincide, nothing to move', index=0)
    keep = np.ones(len(starts), dtype=bool)
    if merge_colinear:
        delta = np.diff(points[starts], axis=0)
        unit = delta / rowwise.norms(delta)[:, None]
        # |u_out - u_in| = 2 sin(angle / 2): no cancellation, unlike 1 - cos.
        keep[1:-1] = rowwise.norms(unit[1:] - unit[:-1]) >= COLINEAR_PRECISION
    return Members(n, starts, keep)


class Members:
    """
    What reduce_waypoints returns: per kept waypoint, the input indices it stands for.

    A sequence (M) of lists of input indices (a run of duplicates, its first
    entry the representative; the place's run reversed, so that it keeps
    the last), with the same as arrays: ``first`` (M,) the representatives,
    and over all G runs of duplicates (kept or not) ``starts`` (G,), their
    first input index, ``sizes`` (G,) and ``keep`` (G,) bool.
    """

    def __init__(self, n, starts, keep):
        self.starts = np.asarray(starts, dtype=int)
        self.keep = np.asarray(keep, dtype=bool)
        self.sizes = np.diff(np.append(self.starts, n))
        self._lo = self.starts[self.keep]
        self._hi = self._lo + self.sizes[self.keep] - 1
        self.first = self._lo.copy()
        self.first[-1] = self._hi[-1]

    def __len__(self):
        """Return M, the number of kept waypoints."""
        return self._lo.size

    def __getitem__(self, i):
        """Return the input indices of kept waypoint i (a list, the place's reversed)."""
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        group = list(range(int(self._lo[i]), int(self._hi[i]) + 1))
        return group[::-1] if i % len(self) == len(self) - 1 else group

    def group_max(self, values):
        """Return (M,) the largest of values (N,) over each kept waypoint's inputs."""
        vals = np.asarray(values, dtype=float).reshape(-1)
        out = np.maximum.reduceat(vals, self.starts)
        # Python's max where a run has several inputs: its choice between equal values
        # (0.0 and -0.0) is the one this function has always made.
        for g in np.flatnonzero(self.sizes > 1).tolist():
            lo = int(self.starts[g])
            out[g] = max(vals[lo:lo + int(self.sizes[g])].tolist())
        return out[self.keep]

    def per_input(self, values):
        """Spread per-kept-waypoint values (M,) back to the inputs (N,), 0 for dropped ones."""
        runs = np.zeros(self.starts.size)
        runs[self.keep] = np.asarray(values, dtype=float).reshape(-1)
        return np.repeat(runs, self.sizes)


def clamp_radii(radii, lengths):
    """
    Shrink blend radii so that spheres neither overlap nor cover half a segment.

    radii: (M,) per kept waypoint (the ends are set to 0); lengths: (M - 1,)
    segment lengths in the same units.  Overlapping pairs shrink in
    proportion until tangent, then no radius exceeds half of either adjacent
    segment.  Returns the effective radii (M,).
    """
    r = np.array(radii, dtype=float)
    r[0] = r[-1] = 0.0
    pair = r[:-1] + r[1:]
    factor = np.where(pair > lengths, lengths / np.where(pair > 0, pair, 1.0), 1.0)
    r[1:-1] *= np.minimum(factor[:-1], factor[1:])
    r[1:-1] = np.minimum(r[1:-1], 0.5 * np.minimum(lengths[:-1], lengths[1:]))
    return r


def group_max(values, members):
    """Return (M,) the largest of values (N,) over each kept waypoint's members (Members)."""
    return members.group_max(values)


def per_input(values, members, n):
    """Spread per-kept-waypoint values (M,) back to the n inputs (0 for dropped ones)."""
    out = members.per_input(values)
    if out.size != n:
        raise ValueError(f'{out.size} inputs in members, {n} expected')
    out[0] = out[-1] = 0.0
    return out


def clean_path(waypoints, blend_radii, limits: Limits, merge_colinear=True) -> Path:
    """
    Validate and clean up a waypoint list.

    waypoints: (N, D); blend_radii: (N,) in the axes' units (the entries of
    the first and last waypoint are ignored: pick and place are exact);
    limits: :class:`Limits` with D axes.  merge_colinear: drop waypoints the
    path passes straight through (False when the motion must stop at every
    waypoint).  Returns a :class:`Path` whose budgets are the effective
    blend radii.
    """
    if not isinstance(limits, Limits):
        raise PlanningError(f'limits must be a Limits instance, got {type(limits).__name__}')
    pts, radii = as_waypoints(waypoints, blend_radii)
    if limits.dimension != pts.shape[1]:
        raise PlanningError(f'limits have {limits.dimension} axes but the waypoints '
                            f'{pts.shape[1]}', value=limits.dimension)
    members = reduce_waypoints(pts, merge_colinear)
    points = pts[members.first]
    lengths = rowwise.norms(np.diff(points, axis=0))
    r = clamp_radii(group_max(radii, members), lengths)
    return Path(points, limits, r, r, per_input(r, members, len(pts)))
