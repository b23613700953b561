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
Sparse linear programs over a chain of constant-jerk phases (the optimal mode's kernel).

The motion is a chain of phases: segment 0, blend 1, segment 1, ..., the
last segment.  A segment phase is 1-D: the arc length s (m or rad) along
the segment's unit direction, from its start waypoint.  A blend phase moves
in the plane of its two segments, q = 2 coordinates y (q = 1 in 1-D) in an
orthonormal basis B (D, q) around the corner: x = P_m + B y.  Each phase is
a run of steps of piecewise-constant jerk; every step belongs to a *group*
whose steps share one duration h (s).  The state (position, velocity,
acceleration) is a variable at every knot, the jerk one per step, and

    p' = p + h v + h^2 a / 2 + h^3 u / 6,   v' = v + h a + h^2 u / 2,   a' = a + h u

exactly (per coordinate).  With all h fixed this is linear, so feasibility
(limits, geometry, junctions) is one sparse LP; :meth:`ChainLP.solve_fixed`
solves it.  :meth:`ChainLP.solve_step` is one step of sequential linear
programming on the durations: the dynamics linearised in h around a feasible
iterate (the cross terms dropped), the total time sum(n_g h_g) minimised
inside a trust region.  Its durations are then checked by solve_fixed (the
caller's loop), so every accepted iterate is exactly feasible.

Constraints, per phase kind:

- segment: s in [0, L], 0 <= v <= v_t, |a| <= a_t, |u| <= j_t (the track
  limits of the direction: every axis within its own limit), all variable
  bounds.  Where a segment meets a blend its end (start) is within eps_in
  (eps_out) of the corner: s >= L - eps_in (s <= eps_out).  Where it meets
  the pick, the place or a corner without a blend it is there at rest.
- blend: per axis d, |B_d . y'|, |B_d . y''| at the knots and |B_d . u| per
  step within that axis's limits (the corner's, which the pose planner may
  reduce); each interior knot inside every ball of the corner by a polygon
  inscribed in it (rows ``F y <= R``), R the radius less a bulge margin
  ``|a_max| h_max^2 / 8``: between two knots the cubic leaves their chord by
  at most that, and the chord lies in the polygon, which lies in the ball.
- junction segment k -> blend m: y_0 = g_in (s_N - L_k), y'_0 = g_in s'_N,
  y''_0 = g_in s''_N with g_in = B^T e_k (position on the line inside the
  sphere, velocity and acceleration along the segment, the acceleration
  free); blend -> segment likewise with g_out and the segment's start.
"""

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

# HiGHS status 0 is "optimal" (for a zero objective: feasible).
_OPTIMAL = 0
# Tight feasibility: the rows' residuals become the trajectory's drift from its LP states.
# (1e-9; at 1e-10 the dual simplex can crawl for a minute on an infeasible LP.)
_OPTIONS = {'primal_feasibility_tolerance': 1e-9, 'dual_feasibility_tolerance': 1e-7,
            'presolve': True}


class SegmentPhase:
    """
    A segment's 1-D phase: length L (m), track limits, junction bounds, step groups.

    start_rest / end_rest: at the waypoint at rest (pick, place, corner
    without a blend); otherwise start_max (end_min) bounds the junction
    position s.  groups: (n,) the group of every step.  start_state /
    end_state: None, or a fixed (s, v, a) there instead (a window of a
    longer chain cut inside this segment).
    """

    kind = 'segment'
    dim = 1

    def __init__(self, index, length, vt, at, jt, start_rest, start_max, end_rest, end_min,
                 groups):
        self.index = index
        self.length = float(length)
        self.vt, self.at, self.jt = float(vt), float(at), float(jt)
        self.start_rest, self.start_max = start_rest, float(start_max)
        self.end_rest, self.end_min = end_rest, float(end_min)
        self.groups = np.asarray(groups, dtype=int)
        self.start_state = self.end_state = None


class BlendPhase:
    """
    A blend's phase in the plane of its corner.

    basis: (D, q) orthonormal; g_in, g_out: (q,) the segments' directions in
    it; vmax, amax, jmax: (D,) the limits in force; balls: list of (W (r, q),
    radius, amax_norm): the knot z = W y must stay in the disc of that radius
    (W maps y to the ball's own coordinates); groups: (n,) as for segments.
    """

    kind = 'blend'

    def __init__(self, index, basis, g_in, g_out, vmax, amax, jmax, balls, groups):
        self.index = index
        self.basis = np.asarray(basis, dtype=float)
        self.dim = self.basis.shape[1]
        self.g_in = np.asarray(g_in, dtype=float)
        self.g_out = np.asarray(g_out, dtype=float)
        self.vmax, self.amax, self.jmax = (np.asarray(x, dtype=float) for x in (vmax, amax, jmax))
        self.balls = balls
        self.groups = np.asarray(groups, dtype=int)


def polygon_rows(w, directions, sides):
    """
    Return rows F (K, q) with {y : F y <= R} inside the disc |w y| <= R for every R >= 0.

    w: (r, q) with q in (1, 2); directions: extra unit directions (in the
    ball's coordinates z = w y, their first two entries) that become
    vertices on the circle, so lines through the centre reach it; sides: the
    regular polygon's vertex count.  Empty if w is 0.
    """
    w = np.asarray(w, dtype=float)
    q = w.shape[1]
    if not np.any(w):
        return np.zeros((0, q))
    if q == 1:
        scale = float(np.linalg.norm(w))
        return np.array([[scale], [-scale]])
    # Work in the disc's own plane: z = s v^T y with the SVD of w.
    _, sv, vt = np.linalg.svd(w, full_matrices=False)
    proj = sv[:, None] * vt        # (2, 2): y -> coordinates in the plane of w's image
    angles = list(2.0 * np.pi * np.arange(sides) / sides)
    for d in directions:
        z = proj @ d
        if np.linalg.norm(z) > 1e-12:
            angles.append(float(np.arctan2(z[1], z[0])) % (2.0 * np.pi))
    angles = np.unique(np.round(np.sort(angles), 12))
    gaps = np.diff(np.append(angles, angles[0] + 2.0 * np.pi))
    keep = gaps > 1e-9
    angles, gaps = angles[keep], gaps[keep]
    mid = angles + 0.5 * gaps
    normals = np.stack([np.cos(mid), np.sin(mid)], axis=1) / np.cos(0.5 * gaps)[:, None]
    return normals @ proj


class ChainLP:
    """
    The LP structure of a phase chain, built once; solved for many durations.

    phases: list of SegmentPhase / BlendPhase in path order; n_groups: the
    number of duration groups.  Attributes: n_var, group_steps (n_groups,)
    (steps per group).
    """

    def __init__(self, phases, n_groups):
        self.phases = phases
        self.n_groups = n_groups
        self._layout()
        self._static_rows()
        self._dynamics_pattern()

    # ---------------------------------------------------------------- layout

    def _layout(self):
        offset = 0
        self.index = []
        lb, ub = [], []
        for ph in self.phases:
            n, c = len(ph.groups), ph.dim
            knots = offset + np.arange((n + 1) * 3 * c).reshape(n + 1, 3, c)
            jerk = offset + (n + 1) * 3 * c + np.arange(n * c).reshape(n, c)
            offset += (n + 1) * 3 * c + n * c
            self.index.append((knots[:, 0], knots[:, 1], knots[:, 2], jerk))
            lo = np.full((n + 1, 3, c), -np.inf)
            hi = np.full((n + 1, 3, c), np.inf)
            jlo = np.full((n, c), -np.inf)
            jhi = np.full((n, c), np.inf)
            if ph.kind == 'segment':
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
            lb += [lo.ravel(), jlo.ravel()]
            ub += [hi.ravel(), jhi.ravel()]
        self.n_state = offset
        self.n_var = offset + self.n_groups
        self.lb = np.concatenate(lb)
        self.ub = np.concatenate(ub)
        steps = np.zeros(self.n_groups)
        for ph in self.phases:
            np.add.at(steps, ph.groups, 1.0)
        self.group_steps = steps

    # ---------------------------------------------------------------- rows

    def _static_rows(self):
        """Junctions (equalities), blend limits and polygons (inequalities)."""
        rows, cols, vals, lo, hi = [], [], [], [], []
        self._ball_rows = []        # (first row, count, phase, ball) for the polygon rhs
        count = 0

        def add(entries, low, high):
            nonlocal count
            for col, val in entries:
                rows.append(count)
                cols.append(int(col))
                vals.append(float(val))
            lo.append(low)
            hi.append(high)
            count += 1

        for p, ph in enumerate(self.phases):
            if ph.kind != 'blend':
                continue
            pos, vel, acc, jerk = self.index[p]
            spos, svel, sacc, _ = self.index[p - 1]
            npos, nvel, nacc, _ = self.index[p + 1]
            length = self.phases[p - 1].length
            for c in range(ph.dim):
                gi, go = ph.g_in[c], ph.g_out[c]
                add([(pos[0, c], 1.0), (spos[-1, 0], -gi)], -gi * length, -gi * length)
                add([(vel[0, c], 1.0), (svel[-1, 0], -gi)], 0.0, 0.0)
                add([(acc[0, c], 1.0), (sacc[-1, 0], -gi)], 0.0, 0.0)
                add([(pos[-1, c], 1.0), (npos[0, 0], -go)], 0.0, 0.0)
                add([(vel[-1, c], 1.0), (nvel[0, 0], -go)], 0.0, 0.0)
                add([(acc[-1, c], 1.0), (nacc[0, 0], -go)], 0.0, 0.0)
            for d in range(ph.basis.shape[0]):
                coef = ph.basis[d]
                if not np.any(coef):
                    continue
                for idx, lim in ((vel, ph.vmax[d]), (acc, ph.amax[d]), (jerk, ph.jmax[d])):
                    for i in range(idx.shape[0]):
                        add(zip(idx[i], coef), -lim, lim)
            for b, (w, _, _) in enumerate(ph.balls):
                facets = polygon_rows(w, [-ph.g_in, ph.g_out], SIDES)
                first = count
                for i in range(1, pos.shape[0] - 1):
                    for f in facets:
                        add(zip(pos[i], f), -np.inf, 0.0)
                self._ball_rows.append((first, count - first, p, b))
        self.n_static = count
        self._srows = np.array(rows, dtype=int)
        self._scols = np.array(cols, dtype=int)
        self._svals = np.array(vals)
        self._slo = np.array(lo, dtype=float)
        self._shi = np.array(hi, dtype=float)

    def _dynamics_pattern(self):
        """Index arrays over every (phase, step, coordinate) for the h-dependent rows."""
        parts = {k: [] for k in ('p0', 'p1', 'v0', 'v1', 'a0', 'a1', 'u', 'g')}
        mid = {k: [] for k in ('row', 'v', 'a', 'u', 'coef', 'frac')}
        mid_lo, mid_hi, mid_g = [], [], []
        for p, ph in enumerate(self.phases):
            pos, vel, acc, jerk = self.index[p]
            grp = np.repeat(ph.groups[:, None], ph.dim, axis=1)
            for key, arr in (('p0', pos[:-1]), ('p1', pos[1:]), ('v0', vel[:-1]),
                             ('v1', vel[1:]), ('a0', acc[:-1]), ('a1', acc[1:]), ('u', jerk),
                             ('g', grp)):
                parts[key].append(arr.ravel())
            # The velocity at each step's midpoint: the knots alone miss a peak between them.
            if ph.kind == 'segment':
                axes = [(np.ones(1), 0.0, ph.vt)]
            else:
                axes = [(ph.basis[d], -ph.vmax[d], ph.vmax[d]) for d in range(ph.basis.shape[0])
                        if np.any(ph.basis[d])]
            n = len(ph.groups)
            for frac in CHECK_FRACTIONS:
                for coef, low, high in axes:
                    rows = len(mid_lo) + np.arange(n)
                    for c in range(ph.dim):
                        mid['row'].append(rows)
                        mid['v'].append(vel[:-1, c])
                        mid['a'].append(acc[:-1, c])
                        mid['u'].append(jerk[:, c])
                        mid['coef'].append(np.full(n, coef[c]))
                        mid['frac'].append(np.full(n, frac))
                    mid_lo += [low] * n
                    mid_hi += [high] * n
                    mid_g.append(ph.groups)
        self._dyn = {k: np.concatenate(v).astype(int) if v else np.zeros(0, dtype=int)
                     for k, v in parts.items()}
        self._mid = {k: np.concatenate(v) for k, v in mid.items()}
        for k in ('row', 'v', 'a', 'u'):
            self._mid[k] = self._mid[k].astype(int)
        self._mid_lo = np.array(mid_lo, dtype=float)
        self._mid_hi = np.array(mid_hi, dtype=float)
        self._mid_g = np.concatenate(mid_g).astype(int)
        self.n_cs = len(self._dyn['u'])

    # ---------------------------------------------------------------- solving

    def _polygon_rhs(self, h_max):
        """Upper bounds of the polygon rows: each ball's radius less its bulge margin."""
        hi = self._shi.copy()
        for first, n, p, b in self._ball_rows:
            _, radius, anorm = self.phases[p].balls[b]
            groups = self.phases[p].groups
            hm = float(np.max(h_max[groups])) if len(groups) else 0.0
            hi[first:first + n] = max(0.5 * radius, radius - anorm * hm * hm / 8.0)
        return hi

    def _matrix(self, h, x_bar=None):
        """
        Return (A, lo, hi) of all rows at durations h; with x_bar, linearised in h.

        The dynamics and midpoint rows depend on h; with x_bar their h
        columns and shifted bounds are those of the first-order expansion.
        """
        d = self._dyn
        n = self.n_cs
        hs = h[d['g']]
        h2, h3 = hs * hs / 2.0, hs ** 3 / 6.0
        one = np.ones(n)
        base = self.n_static
        r_p = base + 3 * np.arange(n)
        r_v, r_a = r_p + 1, r_p + 2
        rows = [r_p] * 5 + [r_v] * 4 + [r_a] * 3
        cols = [d['p1'], d['p0'], d['v0'], d['a0'], d['u'],
                d['v1'], d['v0'], d['a0'], d['u'],
                d['a1'], d['a0'], d['u']]
        vals = [one, -one, -hs, -h2, -h3, one, -one, -hs, -h2, one, -one, -hs]
        rhs = np.zeros(3 * n)
        m = self._mid
        n_mid = len(self._mid_lo)
        hm = h[self._mid_g][m['row']] * m['frac']      # the check point's time in its step
        r_m = base + 3 * n + m['row']
        rows += [r_m] * 3
        cols += [m['v'], m['a'], m['u']]
        vals += [m['coef'], m['coef'] * hm, m['coef'] * hm * hm / 2.0]
        shift = np.zeros(n_mid)
        if x_bar is not None:
            v, a, u = x_bar[d['v0']], x_bar[d['a0']], x_bar[d['u']]
            phi = (-(v + hs * a + h2 * u), -(a + hs * u), -u)
            hcol = self.n_state + d['g']
            for r, f in zip((r_p, r_v, r_a), phi):
                rows.append(r)
                cols.append(hcol)
                vals.append(f)
            rhs = np.stack([f * hs for f in phi], axis=1).ravel()
            phi_m = m['coef'] * m['frac'] * (x_bar[m['a']] + hm * x_bar[m['u']])
            rows.append(r_m)
            cols.append(self.n_state + self._mid_g[m['row']])
            vals.append(phi_m)
            np.add.at(shift, m['row'], phi_m * h[self._mid_g][m['row']])
            # Entries of one row share its group: the h column sums them (csr does).
        A = sparse.csr_array((np.concatenate([self._svals] + vals),
                              (np.concatenate([self._srows] + rows),
                               np.concatenate([self._scols] + cols))),
                             shape=(base + 3 * n + n_mid, self.n_var))
        return A, np.concatenate([rhs, self._mid_lo + shift]), np.concatenate(
            [rhs, self._mid_hi + shift])

    def _solve(self, cost, A, lo, hi, lb, ub):
        eq = lo == hi
        up = ~eq & np.isfinite(hi)
        down = ~eq & np.isfinite(lo)
        # Proving infeasibility can take HiGHS a hundred times a feasible solve's
        # iterations or time; past a generous cap the durations count as infeasible, which
        # only shrinks the trust region (the time limit is a guard for those rare solves).
        options = dict(_OPTIONS, maxiter=ITERATIONS_PER_ROW * A.shape[0] + 1000,
                       time_limit=LP_TIME_LIMIT)
        res = linprog(cost, A_ub=sparse.vstack([A[up], -A[down]], format='csr'),
                      b_ub=np.concatenate([hi[up], -lo[down]]), A_eq=A[eq], b_eq=lo[eq],
                      bounds=np.stack([lb, ub], axis=1), method='highs', options=options)
        if res.status != _OPTIMAL or res.x is None:
            return None
        return res.x

    def solve_fixed(self, h, smooth=False):
        """
        Return a feasible x (n_var,) for the group durations h (n_groups,) s, or None.

        The h entries of x are h itself.  smooth: among the feasible
        solutions take one of least sum(h |u|) (L1 jerk), which leaves no
        jerk where none is needed (a velocity peak between knots needs jerk).
        """
        h = np.asarray(h, dtype=float)
        A, dlo, dhi = self._matrix(h)
        lo = np.concatenate([self._slo, dlo])
        hi = np.concatenate([self._polygon_rhs(h), dhi])
        lb = np.append(self.lb, h)
        ub = np.append(self.ub, h)
        cost = np.zeros(self.n_var)
        if smooth:
            # t >= |u| per coordinate-step: u - t <= 0 and -u - t <= 0.
            n, u = self.n_cs, self._dyn['u']
            extra = sparse.csr_array((np.concatenate([np.ones(n), -np.ones(n), -np.ones(n),
                                                      -np.ones(n)]),
                                      (np.concatenate([np.arange(n), np.arange(n, 2 * n),
                                                       np.arange(n), np.arange(n, 2 * n)]),
                                       np.concatenate([u, u, self.n_var + np.arange(n),
                                                       self.n_var + np.arange(n)]))),
                                     shape=(2 * n, self.n_var + n))
            A = sparse.vstack([sparse.hstack([A, sparse.csr_array((A.shape[0], n))]), extra],
                              format='csr')
            lo = np.concatenate([lo, np.full(2 * n, -np.inf)])
            hi = np.concatenate([hi, np.zeros(2 * n)])
            lb = np.concatenate([lb, np.zeros(n)])
            ub = np.concatenate([ub, np.full(n, np.inf)])
            cost = np.concatenate([cost, h[self._dyn['g']]])
        x = self._solve(cost, A, lo, hi, lb, ub)
        return None if x is None else x[:self.n_var]

    def solve_step(self, h, x, rho):
        """
        Return durations (n_groups,) minimising the linearised total time, or None.

        h: the current durations, x: a feasible solution for them, rho: the
        trust region (relative change of every h at most rho).
        """
        h = np.asarray(h, dtype=float)
        # Relative, with a floor: a group shrunk to nothing may grow back.
        room = rho * np.maximum(h, GROW_FLOOR * float(np.mean(h)))
        h_lo, h_hi = np.maximum(0.0, h - room), h + room
        A, dlo, dhi = self._matrix(h, x_bar=x)
        lo = np.concatenate([self._slo, dlo])
        hi = np.concatenate([self._polygon_rhs(h_hi), dhi])
        lb = np.append(self.lb, h_lo)
        ub = np.append(self.ub, h_hi)
        cost = np.zeros(self.n_var)
        cost[self.n_state:] = self.group_steps
        sol = self._solve(cost, A, lo, hi, lb, ub)
        return None if sol is None else sol[self.n_state:]

    def states(self, x):
        """Return per phase (pos, vel, acc (n + 1, c), jerk (n, c)) from a solution x."""
        return [tuple(x[i] for i in idx) for idx in self.index]


#: Where inside each step the velocity limits are imposed too (fractions of the step):
#: between check points a gap g leaves a peak of at most j (g h / 2)^2 / 2.
CHECK_FRACTIONS = (0.25, 0.5, 0.75)
#: Simplex iterations allowed per constraint row (a feasible solve takes about 0.3), and
#: seconds per LP (a feasible solve of a window takes 0.02-0.5 s on one core).
ITERATIONS_PER_ROW = 2
LP_TIME_LIMIT = 2.0
#: A group's trust region is at least this fraction of the mean group duration.
GROW_FLOOR = 0.05
#: Relative margin that keeps a junction inside its sphere despite the LP's tolerance.
JUNCTION_MARGIN = 1e-5
#: Sides of the regular polygon inscribed in each blend ball (radius kept: cos(pi / 32)).
SIDES = 32
