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
The per-axis jerk-limited brake: the stop that always exists within the limits.

Each limited axis is brought from its current velocity v0 and acceleration
a0 to rest (v = a = 0) by its own time-optimal profile, as Ruckig's velocity
interface does: the acceleration moves at the full jerk J from a0 to a peak
a_p of the braking sign d, holds a_p (if |a_p| reaches A), and returns at
jerk J to 0.  With v_r = v0 + a0 |a0| / (2 J) the velocity the axis reaches
if its acceleration is removed at once (it cannot do better), d = -sign(v_r)
and, in the frame where d = +1 (a' = d a0, dv = -d v0 >= 0)::

    a_p^2 = (2 J dv + a'^2) / 2          (no constant phase)
    a_p = A,  T2 = (dv - (2 A^2 - a'^2) / (2 J)) / A     (otherwise)
    T1 = (a_p - a') / J,  T3 = a_p / J

|v| never exceeds max(|v0|, |v_r|), and a plan that keeps the velocity
limit has |v_r| <= V (it cannot remove its acceleration faster either), so
the brake keeps v, a and j within the limits from any state of the plan.

The axes are not synchronised to one rest time: on the paths where this
brake is needed (densely blended, the direction turning every few
millimetres) a common rest time does not put the motion back on the path,
stretching a brake lengthens the stop, and stretching an axis that carries
an acceleration away from rest needs a lower jerk, which overshoots its
velocity (v_r grows as J falls).  The cost is a deviation from the path,
which the stop measures and reports.

Orientation (pose plans): the axes 3-5 are the world-frame angular rates
omega, alpha, omega'' and brake the same way; the quaternion follows
q' = omega q / 2 (omega as a pure quaternion), integrated by the fourth
order Magnus step with two Gauss points (rotation vector h (w1 + w2) / 2 +
sqrt(3) h^2 (w2 x w1) / 12) on a grid of ORIENTATION_STEP, and between grid
times by one step of the same rule from the grid time before.
"""

import math

import numpy as np

from . import rotation

#: Grid step of the orientation integration (s): Magnus error ~ h^5 |omega''|^2 per step.
ORIENTATION_STEP = 1e-3
_GAUSS = (0.5 - math.sqrt(3.0) / 6.0, 0.5 + math.sqrt(3.0) / 6.0)


def axis_brakes(v0, a0, vmax, amax, jmax):
    """
    Return (durations (D, 3) s, jerks (D, 3)) of each axis's time-optimal brake to rest.

    v0, a0: (D,) the current velocity and acceleration; vmax, amax, jmax:
    (D,) the limits (vmax does not enter: see the module docstring).
    """
    v0, a0, amax, jmax = (np.asarray(x, dtype=float) for x in (v0, a0, amax, jmax))
    v_rest = v0 + a0 * np.abs(a0) / (2.0 * jmax)
    d = np.where(v_rest > 0.0, -1.0, 1.0)
    a_start = d * a0
    dv = -d * v0
    peak = np.sqrt(np.maximum(0.5 * (2.0 * jmax * dv + a_start * a_start), 0.0))
    # An acceleration above the limit (tighter limits than the plan's) cannot drop at once.
    cap = np.maximum(amax, a_start)
    capped = peak > cap
    peak = np.where(capped, cap, peak)
    hold = np.where(capped, (dv - (2.0 * peak * peak - a_start * a_start) / (2.0 * jmax))
                    / np.maximum(peak, 1e-300), 0.0)
    durations = np.column_stack([np.maximum(peak - a_start, 0.0) / jmax, np.maximum(hold, 0.0),
                                 peak / jmax])
    jerks = np.column_stack([d * jmax, np.zeros_like(d), -d * jmax])
    return durations, jerks


class Brake:
    """
    Every axis braked to rest by its own jerk-limited profile (see the module docstring).

    p0: (L,) the start position of the L linear axes (all D axes of a
    D-axis plan, the 3 of a pose plan); q0: (4,) the start orientation of a
    pose plan (axes L..D-1 are then its angular rates) or None; v0, a0:
    (D,) the start rates; limits: the Limits kept.  duration: s until every
    axis rests; phase_ends: (E,) s, where some axis's jerk jumps.
    """

    def __init__(self, p0, q0, v0, a0, limits):
        self.p0 = np.asarray(p0, dtype=float)
        self.linear = self.p0.size
        self.durations, self.jerks = axis_brakes(v0, a0, limits.velocity, limits.acceleration,
                                                 limits.jerk)
        self.starts = np.concatenate([np.zeros((len(v0), 1)),
                                      np.cumsum(self.durations, axis=1)[:, :2]], axis=1)
        self.ends = self.starts[:, 2] + self.durations[:, 2]
        self.duration = float(self.ends.max()) if self.ends.size else 0.0
        ends = np.cumsum(self.durations, axis=1)[self.durations > 0.0]
        self.phase_ends = np.unique(ends)
        # (p, v, a) at each phase start, per axis.
        self._state = np.zeros((len(v0), 3, 3))
        p, v, a = np.zeros(len(v0)), np.array(v0, dtype=float), np.array(a0, dtype=float)
        p[:self.linear] = self.p0
        for k in range(3):
            self._state[:, k] = np.column_stack([p, v, a])
            dt, j = self.durations[:, k], self.jerks[:, k]
            p = p + dt * (v + dt * (0.5 * a + dt * j / 6.0))
            v = v + dt * (a + 0.5 * dt * j)
            a = a + dt * j
        self._end = p
        self.end_position = p[:self.linear].copy()
        self.q0 = None if q0 is None else np.asarray(q0, dtype=float)
        # The orientation grid is integrated on first use: a stop that keeps the
        # time-scaling builds its Brake only to compare durations.
        self._grid = self._grid_q = None

    @property
    def end_orientation(self):
        """Return the rest orientation (4,) (pose plans)."""
        return self._orientation(np.array([self.duration]))[0]

    def axis_states(self, tau):
        """Return (x, v, a, j) (K, D) at times tau (K,) s from the braking start."""
        tau = np.asarray(tau, dtype=float)
        k = np.empty((tau.size, self.starts.shape[0]), dtype=int)
        for i, starts in enumerate(self.starts):
            k[:, i] = np.clip(np.searchsorted(starts, tau, side='right') - 1, 0, 2)
        axes = np.arange(self.starts.shape[0])[None, :]
        u = np.clip(tau[:, None] - self.starts[axes, k], 0.0, self.durations[axes, k])
        x0, v0, a0 = (self._state[axes, k, m] for m in range(3))
        j = self.jerks[axes, k]
        x = x0 + u * (v0 + u * (0.5 * a0 + u * j / 6.0))
        v = v0 + u * (a0 + 0.5 * u * j)
        a = a0 + u * j
        rest = tau[:, None] >= self.ends[None, :]
        x = np.where(rest, self._end[None, :], x)
        for arr in (v, a, j):
            arr[rest] = 0.0
        return x, v, a, np.where(rest, 0.0, j)

    def _omega(self, tau):
        """Return the angular velocity (K, 3) at times tau (K,) s."""
        return self.axis_states(tau)[1][:, self.linear:]

    def _steps(self, t0, h):
        """Return the unit quaternions (K, 4) of Magnus steps of length h (K,) from t0 (K,) s."""
        w1 = self._omega(t0 + _GAUSS[0] * h)
        w2 = self._omega(t0 + _GAUSS[1] * h)
        theta = (0.5 * h[:, None] * (w1 + w2)
                 + (math.sqrt(3.0) / 12.0) * (h * h)[:, None] * np.cross(w2, w1))
        return rotation.exp(theta)

    def _integrate_grid(self):
        """Return the orientations (G, 4) at the grid times."""
        steps = self._steps(self._grid[:-1], np.diff(self._grid)).tolist()
        out = [tuple(self.q0.tolist())]
        for x1, y1, z1, w1 in steps:
            # Only the chain of products is sequential: the Hamilton product in scalars
            # (numpy's per-call cost would dominate), renormalised against drift.
            x2, y2, z2, w2 = out[-1]
            q = (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                 w1 * y2 + y1 * w2 + z1 * x2 - x1 * z2,
                 w1 * z2 + z1 * w2 + x1 * y2 - y1 * x2,
                 w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)
            norm = math.sqrt(sum(c * c for c in q))
            out.append(tuple(c / norm for c in q))
        return np.array(out)

    def _orientation(self, tau):
        """Return the orientations (K, 4) at times tau (K,) s (clipped to [0, duration])."""
        if self._grid is None:
            self._grid = np.arange(0.0, self.duration + ORIENTATION_STEP, ORIENTATION_STEP)
            self._grid_q = self._integrate_grid()
        tau = np.clip(tau, 0.0, self.duration)
        k = np.clip(np.searchsorted(self._grid, tau, side='right') - 1, 0, self._grid.size - 1)
        q = rotation.multiply(self._steps(self._grid[k], tau - self._grid[k]), self._grid_q[k])
        return q / np.linalg.norm(q, axis=1)[:, None]

    def state(self, tau):
        """
        Return (position (K, L), orientation (K, 4) or None, v, a, j (K, D)) at tau (K,) s.

        After an axis's own rest it stays there (rates exactly 0).
        """
        tau = np.asarray(tau, dtype=float)
        x, v, a, j = self.axis_states(tau)
        quat = None if self.q0 is None else self._orientation(tau)
        return x[:, :self.linear], quat, v, a, j
