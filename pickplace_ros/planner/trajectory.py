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
A piecewise-polynomial trajectory: duration, sampling and limit checks.

Every piece is a polynomial of degree <= 6 in its local time, one column per
axis.  Straight segments and the time-optimal blends are cubic (constant jerk
per phase); the Lloyd-Hayward blend is of degree 6.  Sampling is vectorised
over any number of times.
"""

from typing import Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .interface import MotionTrajectory
from .limits import Limits
from .sampling import DENSE_PER_PIECE, piece_times
from .stopping import stop_trajectory, StopTrajectory

#: Polynomial coefficients stored per piece (degree 6 and lower).
N_COEFFS = 7

# Factors turning position coefficients into those of the derivatives.
_DERIV = np.arange(1, N_COEFFS, dtype=float)


class PieceBuilder:
    """
    Collect polynomial pieces in time order and build the arrays once.

    A track piece is x0 + e_a s_a(tau) + e_b s_b(tau) with cubic 1-D tracks
    s_a, s_b (segments use one term, the time-optimal blends two); a block
    piece brings its own coefficients.  Building all at the end keeps numpy
    off the per-piece path, which matters for 10,000-waypoint plans.
    """

    def __init__(self, dim):
        self._dim = dim
        self._dur, self._kinds, self._indices = [], [], []
        self._x0, self._ea, self._ca, self._eb, self._cb, self._rows = [], [], [], [], [], []
        self._blocks = []
        self._zero = np.zeros(dim)
        self._zero4 = (0.0, 0.0, 0.0, 0.0)

    def add_track(self, kind, index, x0, durations, e_a, rows_a, e_b=None, rows_b=None):
        """Add pieces x0 + e_a s_a + e_b s_b; rows from kernel.phase_cubics (same phases)."""
        for q, d in enumerate(durations):
            self._rows.append(len(self._dur))
            self._dur.append(d)
            self._kinds.append(kind)
            self._indices.append(index)
            self._x0.append(x0)
            self._ea.append(e_a)
            self._ca.append(rows_a[q])
            self._eb.append(self._zero if e_b is None else e_b)
            self._cb.append(self._zero4 if rows_b is None else rows_b[q])

    def add_block(self, kind, index, durations, coeffs):
        """Add pieces with their own coefficients, coeffs (Q, K, D) with K <= 7."""
        for q, d in enumerate(durations):
            self._blocks.append((len(self._dur), coeffs[q]))
            self._dur.append(float(d))
            self._kinds.append(kind)
            self._indices.append(index)

    def build(self):
        """Return (durations (P,), coeffs (P, 7, D), kinds, indices)."""
        coeffs = np.zeros((len(self._dur), N_COEFFS, self._dim))
        if self._rows:
            rows = np.array(self._rows)
            x0 = np.array(self._x0)
            ca = np.array(self._ca)
            cb = np.array(self._cb)
            block = ca[:, :, None] * np.array(self._ea)[:, None, :]
            block += cb[:, :, None] * np.array(self._eb)[:, None, :]
            block[:, 0] += x0
            coeffs[rows, :4] = block
        for row, c in self._blocks:
            coeffs[row, :c.shape[0]] = c
        return np.array(self._dur), coeffs, self._kinds, self._indices


def derivative_coeffs(coeffs, degree=N_COEFFS - 1):
    """
    Return the coefficients of the first derivative, same shape (P, 7, D).

    degree: a bound of the pieces' degree (coefficients above it are zero,
    and so are the derivative's from degree on, not computed).  Each row of
    a piece's coefficients is contiguous in memory, so the product runs
    over one contiguous block per piece.
    """
    count, size, dim = coeffs.shape
    flat = np.ascontiguousarray(coeffs).reshape(count, size * dim)
    out = np.empty((count, size * dim))
    keep = max(0, min(degree, size - 1)) * dim
    np.multiply(flat[:, dim:dim + keep], np.repeat(_DERIV[:keep // dim], dim), out=out[:, :keep])
    out[:, keep:] = 0.0
    return out.reshape(count, size, dim)


def _horner(columns, idx, tau):
    """
    Evaluate pieces idx (K,) of columns (7, D, P) at their local times tau (K,): (K, D).

    The coefficients are stored power-major and piece-minor (see
    Trajectory.__init__) so that every step of the Horner scheme runs over K
    samples, not over D <= 6 axes: several times faster for D < 6, the same
    operations in the same order per element, so the same bits.
    """
    out = columns[-1][:, idx]
    for k in range(N_COEFFS - 2, -1, -1):
        out *= tau
        out += columns[k][:, idx]
    return np.ascontiguousarray(out.T)


class Trajectory(MotionTrajectory):
    """
    A planned motion through waypoints, sampled on demand.

    Built by ``pickplace_ros.planner.plan``.  Attributes:

    - duration: motion time in s.
    - waypoints: (M, D) the waypoints actually planned through (after
      duplicate and colinear removal); effective_blend_radii: (N,) the
      blend radius used at each *input* waypoint, in the axes' units.
    - intervals: list of (kind, index, t_start, t_end), kind
      'segment' (index: segment i from waypoint i to i+1 of
      waypoints) or 'blend' (index: the waypoint of waypoints).
    - ``limits``: the ``Limits`` used;
      mode: the blend mode.
    """

    def __init__(self, durations: ArrayLike, coeffs: ArrayLike, kinds: Sequence[str],
                 indices: Sequence[int], waypoints: ArrayLike, effective_blend_radii: ArrayLike,
                 limits: Limits, mode: str) -> None:
        self._dur = np.asarray(durations, dtype=float)
        self._c = [np.asarray(coeffs, dtype=float)]
        for k in range(3):
            # The k-th derivative has degree at most 6 - k: its top k coefficients are zero.
            self._c.append(derivative_coeffs(self._c[-1], N_COEFFS - 1 - k))
        self._columns = [np.ascontiguousarray(c.transpose(1, 2, 0)) for c in self._c]
        self._t0 = np.concatenate(([0.0], np.cumsum(self._dur)[:-1]))[:self._dur.size]
        self.duration = float(self._dur.sum())
        self.waypoints = np.asarray(waypoints, dtype=float)
        self.effective_blend_radii = np.asarray(effective_blend_radii, dtype=float)
        self.limits = limits
        self.mode = mode
        self._kinds = list(kinds)
        self._indices = list(indices)
        self.intervals = self._group_intervals()

    @property
    def dimension(self) -> int:
        """Return the number of axes D."""
        return self.waypoints.shape[1]

    @property
    def piece_boundaries(self) -> np.ndarray:
        """Start times of all pieces plus the end time, shape (P + 1,), s."""
        return np.append(self._t0, self.duration)

    def _group_intervals(self):
        """Return the intervals: runs of consecutive pieces of the same kind and index."""
        count = self._dur.size
        if count == 0:
            return []
        kinds = np.array(self._kinds)
        indices = np.array(self._indices)
        new = np.flatnonzero(np.concatenate((
            [True], (kinds[1:] != kinds[:-1]) | (indices[1:] != indices[:-1]))))
        last = np.append(new[1:] - 1, count - 1)
        # A run ends where its last piece does: that piece's start plus its duration.
        ends = (self._t0[last] + self._dur[last]).tolist()
        return [(self._kinds[q], self._indices[q], t0, t1)
                for q, t0, t1 in zip(new.tolist(), self._t0[new].tolist(), ends)]

    def sample(self, t: ArrayLike) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """
        Sample at time(s) t in s.

        Returns (position, velocity, acceleration, jerk): shape (len(t), D)
        for an array of times, (D,) for a scalar.  Times are clipped to
        [0, duration]; at and after the end the place position at rest.
        """
        scalar = np.ndim(t) == 0
        t = np.atleast_1d(np.asarray(t, dtype=float))
        dim = self.dimension
        if self._dur.size == 0:
            p = np.broadcast_to(self.waypoints[-1], (t.size, dim)).copy()
            z = np.zeros_like(p)
            out = (p, z, z.copy(), z.copy())
        else:
            tc = np.clip(t, 0.0, self.duration)
            idx = np.clip(np.searchsorted(self._t0, tc, side='right') - 1, 0, self._dur.size - 1)
            tau = np.clip(tc - self._t0[idx], 0.0, self._dur[idx])
            out = tuple(_horner(c, idx, tau) for c in self._columns)
            # Pick and place are exact: the polynomials reproduce them only up to rounding.
            start = t <= 0.0
            out[0][start] = self.waypoints[0]
            end = t >= self.duration
            out[0][end] = self.waypoints[-1]
            for arr in out[1:]:
                arr[end] = 0.0
        if scalar:
            return tuple(arr[0] for arr in out)
        return out

    def split_rates(self, sample):
        """Return (v, a, j) (K, D) of a sample (position, velocity, acceleration, jerk)."""
        return tuple(sample[1:])

    def join_rates(self, sample, rates):
        """Return (position, *rates): the sample with its rates replaced."""
        return (sample[0],) + tuple(rates)

    def stop_trajectory(self, t_stop: float) -> 'StopTrajectory':
        """Return the jerk-limited stop along this path from t_stop in s (see stopping.py)."""
        return stop_trajectory(self, t_stop)

    def dense_times(self, per_piece: int = DENSE_PER_PIECE) -> np.ndarray:
        """Return per_piece times across every piece, both ends included, plus the end (K,)."""
        return piece_times(self._t0, self._dur, per_piece)
