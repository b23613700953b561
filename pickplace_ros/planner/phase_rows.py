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
The rows of the phase-chain LP (:mod:`.phase_lp`), assembled in bulk.

:class:`ChainLayout` numbers the variables (knot states, jerks, group
durations) and holds their bounds; :class:`StaticRows` holds the rows that
do not depend on the durations (junctions, blend limits, the blend
polygons); :class:`DynamicRows` the rows that do (the exact dynamics and the
velocity checks inside every step), built for given durations, linearised
in them on request.  Every block is assembled as whole numpy arrays (one
block per phase and row kind), so building a matrix costs a few array
operations per phase.  Rows are two-sided (lo <= A x <= hi, equal bounds for
an equality).  The phases and the polygon are :mod:`.phase_lp`'s.
"""

import numpy as np
from scipy import sparse

#: Where inside each step the velocity limits are imposed too (fractions of the step):
#: between check points a gap g leaves a peak of at most j (g h / 2)^2 / 2.
CHECK_FRACTIONS = (0.25, 0.5, 0.75)
#: Relative margin that keeps a junction inside its sphere despite the LP's tolerance.
JUNCTION_MARGIN = 1e-5
#: Static row entries below this are rounding noise of exact zeros (the entries are O(1)).
ROUNDING = 1e-12


class CsrPattern:
    """
    The CSR layout of COO entries whose positions stay while their values change.

    rows, cols (k,): the entries' positions (repeats are summed), shape
    (m, n).  :meth:`matrix` turns the values (k,) of those entries into the
    csr_array scipy would build from (vals, (rows, cols)), the same bits:
    the entries sorted by row and column once, so a matrix is one take of
    the values (measured: a tenth of scipy's COO to CSR conversion, which
    sorts every time).  Where no position repeats more than twice the sums
    have scipy's bits (two terms add in either order alike); with more
    repeats :meth:`matrix` leaves the conversion to scipy.
    """

    def __init__(self, rows, cols, shape):
        rows, cols = np.asarray(rows), np.asarray(cols)
        self.shape = shape
        self._rows, self._cols = rows, cols
        self._order = np.lexsort((cols, rows))
        r, c = rows[self._order], cols[self._order]
        first = np.ones(len(r), dtype=bool)
        first[1:] = (r[1:] != r[:-1]) | (c[1:] != c[:-1])
        self._starts = np.flatnonzero(first)
        self._repeats = bool(len(self._starts) < len(r))
        self._scipy = bool(np.any(np.diff(np.append(self._starts, len(r))) > 2))
        self._indices = c[first].astype(np.int32)
        self._indptr = np.searchsorted(r[first], np.arange(shape[0] + 1)).astype(np.int32)

    def matrix(self, vals):
        """Return the csr_array (m, n) of the entries with values vals (k,)."""
        if self._scipy:
            return sparse.csr_array((vals, (self._rows, self._cols)), shape=self.shape)
        data = vals[self._order]
        if self._repeats:
            data = np.add.reduceat(data, self._starts)
        return sparse.csr_array((data, self._indices, self._indptr), shape=self.shape)


def take_rows(A, rows):
    """
    Return the csr_array of rows (r,) of a csr_array A (m, n): A[rows], the same bits.

    rows: sorted, distinct (a working set); one gather of A's arrays,
    without scipy's checks of the indices (a few times faster).
    """
    rows = np.asarray(rows)
    start, end = A.indptr[rows], A.indptr[rows + 1]
    count = end - start
    indptr = np.zeros(len(rows) + 1, dtype=A.indptr.dtype)
    np.cumsum(count, out=indptr[1:])
    take = np.arange(indptr[-1]) + np.repeat(start - indptr[:-1], count)
    return sparse.csr_array((A.data[take], A.indices[take], indptr), shape=(len(rows), A.shape[1]))


def stack_rows(blocks):
    """
    Return the csr_array of the csr blocks' rows one below the other.

    Each block (m_i, n_i) is padded with zero columns to the widest n
    (padding a CSR block on the right changes none of its arrays). The
    same arrays as scipy's vstack of the padded blocks, by joining their
    CSR arrays: vstack goes through COO and sorts again (ten times the
    time; once per LP).
    """
    offsets = np.cumsum([0] + [block.nnz for block in blocks[:-1]])
    indptr = np.concatenate([blocks[0].indptr[:1]]
                            + [block.indptr[1:] + off for block, off in zip(blocks, offsets)])
    return sparse.csr_array((np.concatenate([block.data for block in blocks]),
                             np.concatenate([block.indices for block in blocks]).astype(np.int32),
                             indptr.astype(np.int32)),
                            shape=(sum(block.shape[0] for block in blocks),
                                   max(block.shape[1] for block in blocks)))


class RowBlocks:
    """
    An accumulator of sparse rows given block by block: (r, w) columns and values.

    Each block adds r rows of w entries each (cols, vals (r, w)) and their
    bounds lo, hi (r,); ``coo()`` returns the concatenated (rows, cols, vals)
    and ``bounds()`` (lo, hi).
    """

    def __init__(self, first_row=0):
        self.count = first_row
        self._rows, self._cols, self._vals, self._lo, self._hi = [], [], [], [], []

    def add(self, cols, vals, lo, hi):
        """Append rows; return the index of the first one."""
        cols = np.asarray(cols, dtype=int)
        if cols.ndim < 2:
            cols = cols.reshape(1, -1)
        r = cols.shape[0]
        first = self.count
        self._rows.append(np.repeat(first + np.arange(r), cols.shape[1]))
        self._cols.append(cols.ravel())
        # (Multiplying by ones broadcasts with the bits, -0.0 included, where np.broadcast_to
        # costs more than the rest of this call.)
        self._vals.append(np.multiply(np.ones(cols.shape), vals).ravel())
        self._lo.append(np.multiply(np.ones(r), lo))
        self._hi.append(np.multiply(np.ones(r), hi))
        self.count += r
        return first

    def coo(self):
        """Return (rows, cols, vals) of every entry added, rounding noise left out."""
        if not self._rows:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0)
        vals = np.concatenate(self._vals)
        # The entries are O(1) geometry (bases, directions, facets): a product of two
        # orthonormal bases of one plane leaves ~1e-17 where it is zero, and such entries
        # wreck HiGHS's scaling (measured: an LP of 2619 rows at a point junction took 20 s
        # and 216 iterations to fail, 0.1 s without them).
        keep = np.abs(vals) >= ROUNDING
        return (np.concatenate(self._rows)[keep], np.concatenate(self._cols)[keep], vals[keep])

    def bounds(self):
        """Return (lo, hi) of every row added."""
        if not self._lo:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(self._lo), np.concatenate(self._hi)


class ChainLayout:
    """
    The variables of a phase chain: per phase (pos, vel, acc (n + 1, c), jerk (n, c)).

    Attributes: index (per phase the four index arrays), n_state (state
    and jerk variables), n_var (n_state + n_groups: the durations last),
    lb, ub (n_state,) the state bounds (segment limits, rest, junction
    bounds, fixed cut states), group_steps (n_groups,) steps per group.
    """

    def __init__(self, phases, n_groups):
        offset = 0
        self.index, lb, ub = [], [], []
        for ph in phases:
            n, c = len(ph.groups), ph.dim
            knots = offset + np.arange((n + 1) * 3 * c).reshape(n + 1, 3, c)
            jerk = offset + (n + 1) * 3 * c + np.arange(n * c).reshape(n, c)
            offset += (n + 1) * 3 * c + n * c
            self.index.append((knots[:, 0], knots[:, 1], knots[:, 2], jerk))
            lo, hi = np.full((n + 1, 3, c), -np.inf), np.full((n + 1, 3, c), np.inf)
            jlo, jhi = np.full((n, c), -np.inf), np.full((n, c), np.inf)
            if ph.kind == 'segment':
                _segment_bounds(ph, lo, hi, jlo, jhi)
            else:
                # A window cut at a point junction: the state there is fixed.
                for knot, state in ((0, ph.start_state), (-1, ph.end_state)):
                    if state is not None:
                        lo[knot] = hi[knot] = state
            lb += [lo.ravel(), jlo.ravel()]
            ub += [hi.ravel(), jhi.ravel()]
        self.n_state = offset
        self.n_var = offset + n_groups
        self.lb, self.ub = np.concatenate(lb), np.concatenate(ub)
        self.group_steps = np.zeros(n_groups)
        for ph in phases:
            np.add.at(self.group_steps, ph.groups, 1.0)


def _segment_bounds(ph, lo, hi, jlo, jhi):
    """Fill the bounds of a segment phase's knots (n + 1, 3, 1) and jerks (n, 1) in place."""
    lo[:, 0], hi[:, 0] = 0.0, ph.length
    lo[:, 1], hi[:, 1] = 0.0, ph.vt
    lo[:, 2], hi[:, 2] = -ph.at, ph.at
    jlo[:], jhi[:] = -ph.jt, ph.jt
    if ph.start_rest:
        hi[0] = lo[0] = 0.0
    else:
        hi[0, 0] = ph.start_max * (1.0 - JUNCTION_MARGIN)
    if ph.end_rest:
        lo[-1] = hi[-1] = 0.0
        lo[-1, 0] = hi[-1, 0] = ph.length
    else:
        lo[-1, 0] = max(0.0, ph.end_min + (ph.length - ph.end_min) * JUNCTION_MARGIN)
    if ph.start_state is not None:
        lo[0, :, 0] = hi[0, :, 0] = ph.start_state
    if ph.end_state is not None:
        lo[-1, :, 0] = hi[-1, :, 0] = ph.end_state


class StaticRows:
    """
    The duration-free rows: junction equalities, blend limits and polygons.

    Attributes: coo (rows, cols, vals), lo, hi (n,), lazy (n,) bool (the
    inequalities, which the solver may leave out while they are slack),
    count.  ``hi_for(steps)`` gives hi with the polygon rows' bulge margins
    for the steps on either side of each knot.
    """

    def __init__(self, phases, layout, polygon):
        blocks = RowBlocks()
        lazy = []
        self._balls = []        # (first row, count, radius, amax_norm, phase)
        for p, ph in enumerate(phases):
            if ph.kind != 'blend':
                continue
            pos, vel, acc, jerk = layout.index[p]
            if p > 0 and phases[p - 1].kind == 'segment':
                _segment_junction(blocks, lazy, ph.g_in, (pos[0], vel[0], acc[0]),
                                  [i[-1, 0] for i in layout.index[p - 1][:3]],
                                  -phases[p - 1].length)
            # (A window's first or last phase may be a blend cut at a point junction, its
            # state there fixed by the bounds.)
            nxt = phases[p + 1] if p + 1 < len(phases) else None
            if nxt is not None and nxt.kind == 'segment':
                _segment_junction(blocks, lazy, ph.g_out, (pos[-1], vel[-1], acc[-1]),
                                  [i[0, 0] for i in layout.index[p + 1][:3]], 0.0)
            elif nxt is not None:
                _point_junction(blocks, lazy, ph, nxt, layout.index[p], layout.index[p + 1],
                                polygon)
            for d in np.flatnonzero(np.any(ph.basis != 0.0, axis=1)):
                for idx, lim in ((vel, ph.vmax[d]), (acc, ph.amax[d]), (jerk, ph.jmax[d])):
                    blocks.add(idx, ph.basis[d], -lim, lim)
                    lazy.append(np.ones(len(idx), dtype=bool))
            inner = pos[1:-1]
            for w, radius, anorm in ph.balls:
                facets = polygon(w, [-ph.g_in, ph.g_out])
                cols = np.repeat(inner, len(facets), axis=0)
                vals = np.tile(facets, (len(inner), 1))
                first = blocks.add(cols.reshape(-1, ph.dim), vals, -np.inf, 0.0)
                self._balls.append((first, len(facets), radius, anorm, p))
                lazy.append(np.ones(len(cols), dtype=bool))
        self.count = blocks.count
        self.coo = blocks.coo()
        self.lo, self.hi = blocks.bounds()
        self.lazy = np.concatenate(lazy) if lazy else np.zeros(0, dtype=bool)

    def hi_for(self, steps):
        """
        Return the upper bounds with each polygon at its radius less the bulge margin.

        steps: per phase (n,) its step durations, s.  Between two knots the
        cubic leaves their chord by at most |a_max| h^2 / 8, so an interior
        knot keeps the margin of the longer of its two steps (both chords
        then lie in the polygon shrunk by their own margin).  Per knot, not
        per phase: a knot one short step from where the path must reach the
        sphere (a point junction) would otherwise keep the margin of the
        phase's longest step, which no motion in that short step can meet.
        """
        hi = self.hi.copy()
        for first, n_facets, radius, anorm, p in self._balls:
            h = steps[p]
            longer = np.maximum(h[:-1], h[1:])
            bound = np.maximum(0.5 * radius, radius - anorm * longer ** 2 / 8.0)
            hi[first:first + n_facets * len(bound)] = np.repeat(bound, n_facets)
        return hi


def _segment_junction(blocks, lazy, g, mine, theirs, shift):
    """
    Add the rows joining a blend's end knot to a segment's: y = g (s + shift), y' = g s', ...

    g: (q,) the segment's direction in the blend's coordinates; mine: the
    blend knot's (pos, vel, acc) index arrays (q,); theirs: the segment
    knot's three indices; shift: -L at the segment's end, 0 at its start.
    """
    for idx, other, off in zip(mine, theirs, (shift, 0.0, 0.0)):
        cols = np.stack([idx, np.full(len(idx), other)], axis=1)
        blocks.add(cols, np.stack([np.ones(len(idx)), -g], axis=1), g * off, g * off)
        lazy.append(np.zeros(len(idx), dtype=bool))


def _point_junction(blocks, lazy, ph, nxt, index, next_index, polygon):
    """
    Add the rows of a point junction: blend ph ends, blend nxt starts at their touching point.

    Positions fixed at the point (ph.end_point, nxt.start_point), velocity
    and acceleration equal in the axes (z = B_next^T B y: the blends share
    their plane), and the velocity through the facets of every polygon that
    has the point as a vertex (F v >= 0 leaving ph, <= 0 entering nxt): a
    path touching the point tangentially would leave the spheres.
    """
    turn = nxt.basis.T @ ph.basis
    end, start = [i[-1] for i in index[:3]], [i[0] for i in next_index[:3]]
    for idx, point in ((end[0], ph.end_point), (start[0], nxt.start_point)):
        blocks.add(idx[:, None], 1.0, point, point)
        lazy.append(np.zeros(len(idx), dtype=bool))
    for mine, theirs in zip(end[1:], start[1:]):
        cols = np.hstack([theirs[:, None], np.tile(mine, (len(theirs), 1))])
        blocks.add(cols, np.hstack([np.ones((len(theirs), 1)), -turn]), 0.0, 0.0)
        lazy.append(np.zeros(len(theirs), dtype=bool))
    for phase, vel, point, sign in ((ph, end[1], ph.end_point, 1.0),
                                    (nxt, start[1], nxt.start_point, -1.0)):
        for w, radius, _ in phase.balls:
            facets = polygon(w, [-phase.g_in, phase.g_out])
            at = facets[facets @ point >= radius * (1.0 - 1e-9)]
            if len(at):
                blocks.add(np.tile(vel, (len(at), 1)), sign * at, 0.0, np.inf)
                lazy.append(np.ones(len(at), dtype=bool))


class DynamicRows:
    """
    The duration-dependent rows: exact dynamics per step, velocity checks inside steps.

    Rows are numbered from ``first`` on: 3 dynamics equalities per
    (phase, step, coordinate), then one check row per (phase, fraction,
    axis, step).  ``at(h, x_bar)`` returns their (rows, cols, vals), lo, hi.
    Attributes: count, lazy (count,) bool (the check rows), n_cs (number of
    (step, coordinate) pairs), jerk (n_cs,) and group (n_cs,) of each pair.
    """

    def __init__(self, phases, layout, first):
        parts = {k: [] for k in ('p0', 'p1', 'v0', 'v1', 'a0', 'a1', 'u', 'g')}
        mid = {k: [] for k in ('row', 'v', 'a', 'u', 'coef', 'frac')}
        mid_lo, mid_hi, mid_g = [], [], []
        n_mid = 0
        for p, ph in enumerate(phases):
            pos, vel, acc, jerk = layout.index[p]
            grp = np.repeat(ph.groups[:, None], ph.dim, axis=1)
            for key, arr in (('p0', pos[:-1]), ('p1', pos[1:]), ('v0', vel[:-1]),
                             ('v1', vel[1:]), ('a0', acc[:-1]), ('a1', acc[1:]), ('u', jerk),
                             ('g', grp)):
                parts[key].append(arr.ravel())
            # The velocity inside each step: the knots alone miss a peak between them.
            if ph.kind == 'segment':
                axes = [(np.ones(1), 0.0, ph.vt)]
            else:
                axes = [(ph.basis[d], -ph.vmax[d], ph.vmax[d]) for d in range(ph.basis.shape[0])
                        if np.any(ph.basis[d])]
            n = len(ph.groups)
            for frac in CHECK_FRACTIONS:
                for coef, low, high in axes:
                    rows = n_mid + np.arange(n)
                    for c in range(ph.dim):
                        for key, val in (('row', rows), ('v', vel[:-1, c]), ('a', acc[:-1, c]),
                                         ('u', jerk[:, c]), ('coef', np.full(n, coef[c])),
                                         ('frac', np.full(n, frac))):
                            mid[key].append(val)
                    mid_lo.append(np.full(n, low))
                    mid_hi.append(np.full(n, high))
                    mid_g.append(ph.groups)
                    n_mid += n
        self._dyn = {k: np.concatenate(v).astype(int) for k, v in parts.items()}
        self._mid = {k: np.concatenate(v) for k, v in mid.items()}
        for k in ('row', 'v', 'a', 'u'):
            self._mid[k] = self._mid[k].astype(int)
        self._mid_lo, self._mid_hi = np.concatenate(mid_lo), np.concatenate(mid_hi)
        self._mid_g = np.concatenate(mid_g).astype(int)[self._mid['row']]
        self.n_cs = len(self._dyn['u'])
        self.jerk, self.group = self._dyn['u'], self._dyn['g']
        self.first = first
        self.n_state = layout.n_state
        self.count = 3 * self.n_cs + n_mid
        self.lazy = np.concatenate([np.zeros(3 * self.n_cs, dtype=bool), np.ones(n_mid, bool)])

    def at(self, h, x_bar=None):
        """
        Return ((rows, cols, vals), lo, hi) of the rows at durations h (n_groups,) s.

        With x_bar (a solution at h) the rows are linearised in h around it
        (the cross terms of the state and duration changes dropped): the h
        columns and the shifted bounds of the first-order expansion.
        """
        d, m = self._dyn, self._mid
        n = self.n_cs
        hs = h[d['g']]
        h2, h3 = hs * hs / 2.0, hs ** 3 / 6.0
        one = np.ones(n)
        r_p = self.first + 3 * np.arange(n)
        r_v, r_a = r_p + 1, r_p + 2
        r_m = self.first + 3 * n + m['row']
        hm = h[self._mid_g] * m['frac']      # the check point's time in its step
        rows = [r_p] * 5 + [r_v] * 4 + [r_a] * 3 + [r_m] * 3
        cols = [d['p1'], d['p0'], d['v0'], d['a0'], d['u'], d['v1'], d['v0'], d['a0'], d['u'],
                d['a1'], d['a0'], d['u'], m['v'], m['a'], m['u']]
        vals = [one, -one, -hs, -h2, -h3, one, -one, -hs, -h2, one, -one, -hs,
                m['coef'], m['coef'] * hm, m['coef'] * hm * hm / 2.0]
        rhs = np.zeros(3 * n)
        shift = np.zeros(len(self._mid_lo))
        if x_bar is not None:
            v, a, u = x_bar[d['v0']], x_bar[d['a0']], x_bar[d['u']]
            phi = (-(v + hs * a + h2 * u), -(a + hs * u), -u)
            hcol = self.n_state + d['g']
            rows += [r_p, r_v, r_a]
            cols += [hcol] * 3
            vals += list(phi)
            rhs = np.stack([f * hs for f in phi], axis=1).ravel()
            phi_m = m['coef'] * m['frac'] * (x_bar[m['a']] + hm * x_bar[m['u']])
            rows.append(r_m)
            cols.append(self.n_state + self._mid_g)
            vals.append(phi_m)
            # Entries of one row share its group: the sparse matrix sums them.
            np.add.at(shift, m['row'], phi_m * h[self._mid_g])
        coo = (np.concatenate(rows), np.concatenate(cols), np.concatenate(vals))
        return coo, np.concatenate([rhs, self._mid_lo + shift]), np.concatenate(
            [rhs, self._mid_hi + shift])
