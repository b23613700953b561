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


class TrackPieces:
    """
    Pieces along one or two straight tracks, kept as 1-D cubics until sampled.

    Piece q is ``origin[r] + vec_a[r] s_a(tau) + vec_b[r] s_b(tau)`` with
    r = ref[q] (Q,), s_a and s_b cubics in the piece's local time whose
    coefficients (tau^0 .. tau^3) are rows_a[q], rows_b[q] (Q, 4), and
    origin, vec_a, vec_b (R, D) in the axes' units (vec_b None: one track).
    What a plan assembles this way is O(Q) numbers rather than the O(Q D)
    of full coefficients; :meth:`coeffs` builds those of the pieces asked
    for, by the operations an eager build would do, so the same bits.
    """

    __slots__ = ('ref', 'rows_a', 'vec_a', 'origin', 'rows_b', 'vec_b')

    def __init__(self, ref, rows_a, vec_a, origin, rows_b=None, vec_b=None):
        self.ref = np.asarray(ref, dtype=int).reshape(-1)
        self.rows_a = np.asarray(rows_a, dtype=float)
        self.vec_a = np.asarray(vec_a, dtype=float)
        self.origin = np.asarray(origin, dtype=float)
        self.rows_b = None if rows_b is None else np.asarray(rows_b, dtype=float)
        self.vec_b = None if vec_b is None else np.asarray(vec_b, dtype=float)

    def __len__(self):
        """Return Q, the number of pieces."""
        return self.ref.size

    @property
    def dim(self):
        """Return the number of axes D."""
        return self.vec_a.shape[1]

    def coeffs(self, which):
        """Return the coefficients (K, 7, D) of pieces which (K,) int."""
        r = self.ref[which]
        out = np.zeros((r.size, N_COEFFS, self.vec_a.shape[1]))
        out[:, :4] = self.rows_a[which][:, :, None] * self.vec_a[r][:, None, :]
        if self.rows_b is not None:
            out[:, :4] += self.rows_b[which][:, :, None] * self.vec_b[r][:, None, :]
        out[:, 0] += self.origin[r]
        return out


class _Block:
    """Pieces with coefficients of their own, (Q, 7, D): the TrackPieces interface."""

    __slots__ = ('array',)

    def __init__(self, array):
        self.array = np.asarray(array, dtype=float)

    def __len__(self):
        """Return Q, the number of pieces."""
        return self.array.shape[0]

    @property
    def dim(self):
        """Return the number of axes D."""
        return self.array.shape[2]

    def coeffs(self, which):
        """Return the coefficients (K, 7, D) of pieces which (K,) int."""
        return self.array[which]


def as_pieces(coeffs):
    """
    Return coeffs as pieces: an array (Q, K <= 7, D) as a block, pieces as they are.

    Pieces are anything with ``len``, ``dim`` and ``coeffs(which)`` (the
    coefficients (K, 7, D) of pieces which (K,)): TrackPieces,
    :class:`~pickplace_ros.planner.lloyd_hayward.BlendPieces`.
    """
    if hasattr(coeffs, 'coeffs'):
        return coeffs
    arr = np.asarray(coeffs, dtype=float)
    if arr.shape[1] < N_COEFFS:
        arr = np.concatenate([arr, np.zeros((arr.shape[0], N_COEFFS - arr.shape[1],
                                             arr.shape[2]))], axis=1)
    return _Block(arr)


class Pieces:
    """
    The P pieces of a trajectory, gathered from parts (TrackPieces or coefficient blocks).

    parts: a sequence of pieces; part (P,) which part piece p is in, local
    (P,) its index there.  :meth:`take` returns full coefficients for any
    pieces, so a plan never builds those of all its pieces at once; a part
    sampled more often than it has pieces (dense checks) has all of them
    built once and kept.
    """

    __slots__ = ('parts', 'part', 'local', 'dim', '_full')

    def __init__(self, parts, part, local, dim):
        self.parts = [as_pieces(p) for p in parts]
        self.part = np.asarray(part, dtype=np.intp).reshape(-1)
        self.local = np.asarray(local, dtype=np.intp).reshape(-1)
        self.dim = dim
        # Every piece's coefficients per part, where built (a block's are its array).
        self._full = [getattr(p, 'array', None) for p in self.parts]

    @classmethod
    def of(cls, coeffs):
        """Return the Pieces of coeffs: a Pieces as it is, else one part (an array (P, 7, D))."""
        if isinstance(coeffs, Pieces):
            return coeffs
        one = as_pieces(coeffs)
        count = len(one)
        return cls([one], np.zeros(count, dtype=np.intp), np.arange(count), one.dim)

    def __len__(self):
        """Return P, the number of pieces."""
        return self.part.size

    def take(self, idx):
        """Return the coefficients (K, 7, D) of pieces idx (K,) int."""
        idx = np.asarray(idx, dtype=np.intp)
        local = self.local[idx]
        if len(self.parts) == 1:
            return self._coeffs(0, local)
        out = np.empty((idx.size, N_COEFFS, self.dim))
        part = self.part[idx]
        for p in range(len(self.parts)):
            sel = np.flatnonzero(part == p)
            if sel.size:
                out[sel] = self._coeffs(p, local[sel])
        return out

    def _coeffs(self, p, which):
        """Return the coefficients (K, 7, D) of pieces which (K,) of part p."""
        pieces, full = self.parts[p], self._full[p]
        if full is None and which.size > len(pieces):
            full = self._full[p] = pieces.coeffs(np.arange(len(pieces)))
        return pieces.coeffs(which) if full is None else full[which]

    def coefficients(self):
        """Return every piece's polynomial coefficients, (P, 7, D)."""
        return self.take(np.arange(len(self)))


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
    Evaluate pieces idx (K,) of columns (C, D, P) at their local times tau (K,): (K, D).

    The coefficients are stored power-major and piece-minor (see
    Trajectory.__init__) so that every step of the Horner scheme runs over K
    samples, not over D <= 6 axes: several times faster for D < 6, the same
    operations in the same order per element, so the same bits.  C <= 7:
    the columns end at the highest power any piece uses (see
    :func:`_derivative_columns`).
    """
    out = columns[-1][:, idx]
    for k in range(len(columns) - 2, -1, -1):
        out *= tau
        out += columns[k][:, idx]
    return np.ascontiguousarray(out.T)


def _derivative_columns(coeffs):
    """
    Return the columns (see :func:`_horner`) of coeffs (Q, 7, D) and of its 3 derivatives.

    Each ends at its highest power any piece uses: the cubic pieces of
    segments and fast blends have 4 of the 7 coefficients, so their Horner
    steps are 3 + 2 + 1 + 0 instead of 6 + 6 + 6 + 6.  Dropping leading zero
    coefficients leaves every value the same (only the sign of a zero may
    differ).
    """
    used = np.flatnonzero(np.any(coeffs != 0.0, axis=(0, 2)))
    degree = int(used[-1]) if used.size else 0
    out, c = [], coeffs
    for k in range(4):
        top = max(degree - k, 0)
        out.append(np.ascontiguousarray(c[:, :top + 1].transpose(1, 2, 0)))
        if k < 3:
            # The k-th derivative has degree at most 6 - k: its top k coefficients are 0.
            c = derivative_coeffs(c, N_COEFFS - 1 - k)
    return out


#: The kinds of piece, by their blend flag: False 'segment', True 'blend'.
KINDS = ('segment', 'blend')


def blend_flags(kinds):
    """
    Return (P,) bool, True where a piece is a blend, of kinds (P,).

    kinds: 'segment' and 'blend' strings, or those flags already (a bool
    array, what the assembly passes).  Raises ValueError on another kind.
    """
    arr = np.asarray(kinds)
    if arr.dtype == bool:
        return arr.reshape(-1)
    arr = arr.astype(str).reshape(-1)
    blend = arr == KINDS[1]
    odd = ~blend & (arr != KINDS[0])
    if odd.any():
        raise ValueError(f'piece {int(np.flatnonzero(odd)[0])}: kind '
                         f'{str(arr[odd][0])!r} is neither {KINDS[0]!r} nor {KINDS[1]!r}')
    return blend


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
                 indices: ArrayLike, waypoints: ArrayLike, effective_blend_radii: ArrayLike,
                 limits: Limits, mode: str) -> None:
        self._dur = np.asarray(durations, dtype=float)
        # Coefficients are built for the pieces sampled, when sampled (see Pieces).
        self._pieces = Pieces.of(coeffs)
        self._columns = None  # every piece's coefficients and derivatives, once needed
        self._t0 = np.concatenate(([0.0], np.cumsum(self._dur)[:-1]))[:self._dur.size]
        self.duration = float(self._dur.sum())
        self.waypoints = np.asarray(waypoints, dtype=float)
        self.effective_blend_radii = np.asarray(effective_blend_radii, dtype=float)
        self.limits = limits
        self.mode = mode
        # Arrays (P,): 10,000-waypoint plans have some 70,000 pieces.
        self._blend = blend_flags(kinds)
        self._indices = np.asarray(indices, dtype=int)
        self.intervals = self._group_intervals()

    @property
    def dimension(self) -> int:
        """Return the number of axes D."""
        return self.waypoints.shape[1]

    @property
    def piece_boundaries(self) -> np.ndarray:
        """Start times of all pieces plus the end time, shape (P + 1,), s."""
        return np.append(self._t0, self.duration)

    def interval_arrays(self):
        """Return the intervals' (is a blend (R,) bool, index (R,) int, t_start (R,) s)."""
        first = self._run_first
        return self._blend[first], self._indices[first], self._t0[first]

    def coefficients(self) -> np.ndarray:
        """Return every piece's polynomial (P, 7, D): coefficients of tau^0 .. tau^6 per axis."""
        return self._pieces.coefficients()

    def _coefficient_columns(self, idx):
        """
        Yield (columns (7, D, Q), rows (K,)): pieces idx (K,) and their 3 derivatives.

        The columns (see :func:`_horner`) of the pieces sampled only, or,
        when there are more samples than pieces, of every piece, built once
        and kept (the same numbers either way).
        """
        if idx.size > self._dur.size:
            if self._columns is None:
                self._columns = _derivative_columns(self._pieces.coefficients())
            for columns in self._columns:
                yield columns, idx
            return
        rows = np.arange(idx.size)
        for columns in _derivative_columns(self._pieces.take(idx)):
            yield columns, rows

    def _group_intervals(self):
        """Return the intervals: runs of consecutive pieces of the same kind and index."""
        count = self._dur.size
        self._run_first = np.zeros(0, dtype=int)
        if count == 0:
            return []
        blend, indices = self._blend, self._indices
        new = np.flatnonzero(np.concatenate((
            [True], (blend[1:] != blend[:-1]) | (indices[1:] != indices[:-1]))))
        self._run_first = new
        last = np.append(new[1:] - 1, count - 1)
        # A run ends where its last piece does: that piece's start plus its duration.
        ends = (self._t0[last] + self._dur[last]).tolist()
        kinds = [KINDS[b] for b in blend[new].tolist()]
        return list(zip(kinds, indices[new].tolist(), self._t0[new].tolist(), ends))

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
            out = tuple(_horner(c, rows, tau) for c, rows in self._coefficient_columns(idx))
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
