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
Blend laws: how a motion passes a waypoint, one strategy class per law.

A law turns a cleaned :class:`~pickplace_ros.planner.path.Path` into a
:class:`~pickplace_ros.planner.trajectory.Trajectory` (``plan``), using the
shared speed sweeps and assembly of :mod:`~pickplace_ros.planner.sequencing`.
The laws are chosen by name at the API edge (:func:`law_for`, used by
``plan`` and ``plan_poses``); :data:`MODES` is the registry's names.

- ``fast`` (:class:`FastLaw`): the time-optimal blend of seed 000, ch. 3.
- ``normal``, ``special`` (:class:`LloydHaywardLaw`): the conventional
  Lloyd-Hayward blend, two variants.
- ``stop`` (:class:`StopLaw`): rest at every waypoint.
- ``optimal`` (:class:`OptimalLaw`): the minimum-time motion inside the
  blend spheres (:mod:`~pickplace_ros.planner.optimal`).

Adding a law is one new class and one registry entry:

1. Subclass :class:`BlendLaw` (or a law to build on: a law that re-times or
   reshapes the fast plan subclasses :class:`FastLaw`, calls
   ``super().plan(path)`` and returns a new piecewise-polynomial
   ``Trajectory(durations, coeffs, kinds, indices, path.points,
   path.input_radii, path.limits, self.name)``).
2. Set ``name`` and, if it differs from the base, ``merge_colinear`` and
   ``blends``; implement ``plan(path)`` and, if the law blends, the
   orientation bound ``rate_bounds(path)`` that the pose planner needs
   (FastLaw's holds for any blend inside the triangle of its end points and
   the corner, with speeds at most the segments' track limits).
3. Add an instance to ``_LAWS`` below; ``MODES``, the CLI, the node's
   parameter check and ``plan``/``plan_poses`` follow.
"""

import abc

import numpy as np

from . import lloyd_hayward
from .errors import PlanningError
from .fast_blend import Corners
from .optimal import plan_optimal
from .path import Path
from .sequencing import assemble, Blends, speeds_equal, speeds_fast, stop_everywhere_time
from .trajectory import Trajectory


class BlendLaw(abc.ABC):
    """
    One way of passing the waypoints: the strategy interface.

    name: the mode name users pass; merge_colinear: whether straight-through
    waypoints are dropped before planning; blends: whether the law blends at
    all (False: the motion rests at every waypoint).
    """

    name = ''
    merge_colinear = True
    blends = True

    @abc.abstractmethod
    def plan(self, path: Path) -> Trajectory:
        """Return the trajectory through path (its budgets and limits) under this law."""

    def rate_bounds(self, path: Path):
        """
        Bound the rotation inside the blends of a pose path, for the true angular rates.

        Returns (theta, v0, w), each (M - 2,) over the inner corners: theta
        bounds |rho| in the blend (rad), and |rho'| <= min(v0, lam_v w) for
        rotational velocity limits scaled by lam_v (see poses.rate_scales).
        """
        raise NotImplementedError(f'the {self.name!r} law has no orientation bound')

    def __repr__(self):
        """Return the law's name."""
        return f'<blend law {self.name!r}>'


def _rotation_norms(path):
    """Return |e1_rot|, |e2_rot| (M - 2,) of the inner corners of a 6-D pose path."""
    rot = np.linalg.norm(path.directions[:, 3:], axis=1)
    return rot[:-1], rot[1:]


class FastLaw(BlendLaw):
    """The time-optimal blend (seed 000, ch. 3): speeds by two sweeps, see sequencing."""

    name = 'fast'

    def plan(self, path):
        """Return the fast plan: never slower than stopping at every waypoint."""
        n = path.segment_count
        corners = Corners(path)
        start, end = speeds_fast(path, corners)
        traj = self._assemble(path, corners, start, end)
        # The local choices are greedy; stopping everywhere is always
        # feasible, so never return anything slower than that.
        if traj.duration > stop_everywhere_time(path):
            traj = self._assemble(path, corners, [0.0] * n, [0.0] * n)
        return traj

    def _assemble(self, path, corners, start, end):
        """Assemble the segments and the exact blends at every inner corner (all at once)."""
        blends = Blends(np.arange(1, path.segment_count), *corners.pieces(end[:-1], start[1:]))
        return assemble(path, self.name, start, end, blends)

    def rate_bounds(self, path):
        """Bound the fast blend: inside its triangle, speeds within the track limits."""
        n1, n2 = _rotation_norms(path)
        eps_in, eps_out = np.asarray(path.eps_in[1:-1]), np.asarray(path.eps_out[1:-1])
        v_track = np.asarray(path.v_track)
        theta = np.maximum(eps_in * n1, eps_out * n2)
        v0 = np.maximum(v_track[:-1] * n1, v_track[1:] * n2)
        rot = path.directions[:, 3:]
        with np.errstate(divide='ignore', invalid='ignore'):
            # The largest rotation speed along each segment's direction (rotation axes only).
            along = (np.min(path.limits.velocity[3:] / np.abs(rot), axis=1)
                     * np.linalg.norm(rot, axis=1))
        along = np.where(np.isfinite(along), along, 0.0)
        return theta, v0, np.maximum(along[:-1], along[1:])


class LloydHaywardLaw(BlendLaw):
    """The Lloyd-Hayward blend (equal speed in and out); variant 'normal' or 'special'."""

    def __init__(self, variant):
        self.name = variant

    def plan(self, path):
        """Return the plan with Lloyd-Hayward blends inside the balls of min(eps_in, eps_out)."""
        n = path.segment_count
        caps = [0.0] * (n + 1)
        head = [0.0] * (n + 1)
        tail = [0.0] * (n + 1)
        eps = np.minimum(path.eps_in, path.eps_out)
        # Every corner at once: the peaks are one polynomial per variant, scaled per axis.
        speeds = lloyd_hayward.max_blend_speeds(
            path.directions[:-1], path.directions[1:], eps[1:-1], *path.corner_limit_stack(),
            variant=self.name).tolist()
        c_halt, c_start = lloyd_hayward.blend_extent(1.0, variant=self.name)
        eps = eps.tolist()
        caps_in, caps_out = path.corner_caps_all()
        for m in range(1, n):
            caps[m] = min(caps_in[m], caps_out[m], speeds[m - 1])
            if caps[m] > 0.0:
                tail[m - 1], head[m] = c_halt * eps[m], c_start * eps[m]
        v = speeds_equal(path, caps, head, tail)
        rows = np.array([m for m in range(1, n) if v[m] > 0.0], dtype=int)
        total, c = lloyd_hayward.blend_pieces_many(
            path.points[rows], path.directions[rows - 1], path.directions[rows],
            np.array(v)[rows], np.array(eps)[rows], self.name)
        # One polynomial piece per blend.
        blends = Blends(rows, np.array(tail)[rows - 1], np.array(head)[rows], total, c,
                        np.arange(rows.size))
        return assemble(path, self.name, v[:-1], v[1:], blends)

    def rate_bounds(self, path):
        """Bound the Lloyd-Hayward blend: inside the ball of its smaller extent."""
        n1, n2 = _rotation_norms(path)
        inner = np.minimum(path.eps_in[1:-1], path.eps_out[1:-1])
        theta = inner * np.maximum(n1, n2)
        speed = np.full(len(theta), float(np.linalg.norm(path.limits.velocity[3:])))
        return theta, speed, speed


class StopLaw(BlendLaw):
    """Rest at every waypoint: straight segments from rest to rest."""

    name = 'stop'
    merge_colinear = False
    blends = False

    def plan(self, path):
        """Return the motion from rest to rest at every waypoint (budgets, radii 0)."""
        zeros = np.zeros(len(path.points))
        path = path.with_budgets(zeros, zeros, np.zeros_like(path.input_radii))
        n = path.segment_count
        return assemble(path, self.name, [0.0] * n, [0.0] * n, Blends.none(path.points.shape[1]))


class OptimalLaw(FastLaw):
    """
    The minimum-time motion inside the blend spheres, seeded by and never slower than fast.

    See :mod:`~pickplace_ros.planner.optimal`; the orientation bound is
    fast's (the pose planner checks the true rates of the result too).
    """

    name = 'optimal'

    def plan(self, path, balls=None, peaks=None):
        """Return the optimal plan; balls and peaks as for optimal.plan_optimal."""
        return plan_optimal(path, path.limits, super().plan(path), balls=balls, peaks=peaks)


# The registry, in the order MODES lists the laws.
_LAWS = {law.name: law for law in (
    FastLaw(), LloydHaywardLaw('normal'), LloydHaywardLaw('special'), StopLaw(), OptimalLaw())}

#: The blend modes: seed 000's time-optimal blend, the Lloyd-Hayward blend
#: (two variants), stopping at every waypoint, and the minimum-time motion
#: inside the blend spheres (:mod:`.optimal`).
MODES = tuple(_LAWS)


def law_for(mode: str) -> BlendLaw:
    """Return the law registered as mode; raise PlanningError naming the known ones."""
    try:
        return _LAWS[mode]
    except (KeyError, TypeError):
        raise PlanningError(f'unknown blend mode {mode!r}; expected one of {", ".join(MODES)}',
                            value=mode) from None
