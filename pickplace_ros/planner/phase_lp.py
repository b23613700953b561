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
  ``|a_max| h^2 / 8``, h the longer of the knot's two steps: between two
  knots the cubic leaves their chord by at most that, and the chord lies in
  the polygon, which lies in the ball.
- junction segment k -> blend m: y_0 = g_in (s_N - L_k), y'_0 = g_in s'_N,
  y''_0 = g_in s''_N with g_in = B^T e_k (position on the line inside the
  sphere, velocity and acceleration along the segment, the acceleration
  free); blend -> segment likewise with g_out and the segment's start.
- point junction blend m -> blend m + 1 (touching spheres, the segment
  between them has no straight part): both at the touching point, velocity
  and acceleration equal in the axes (z' = B_{m+1}^T B_m y', the two blends
  move in one plane), free in direction except that the velocity must
  point out of the sphere left and into the one entered (the polygon
  facets at the point, ``F v >= 0``), so the path crosses there.
"""

import numpy as np
from scipy import sparse

from . import lp_solver
from .phase_rows import (ChainLayout, CsrPattern, DynamicRows, stack_rows, StaticRows,
                         take_rows)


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
    start_point / end_point: None (the blend starts / ends on its segment),
    or the point (q,) in its coordinates where it meets the previous / next
    blend directly (touching spheres: no segment between them).
    start_state / end_state: None, or a fixed state (3, q) there (a window
    of a longer chain cut at a point junction).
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
        self.start_point = self.end_point = None
        self.start_state = self.end_state = None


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
    The LP of a phase chain, built once and solved for many durations.

    phases: list of SegmentPhase / BlendPhase in path order; n_groups: the
    number of duration groups.  Attributes: n_state, n_var, group_steps
    (n_groups,) (steps per group).

    The inequality rows (limits, polygons, checks inside steps) are mostly
    slack: each LP is solved over a working set of them (the rows near
    binding at the previous solution), its solution checked against all of
    them and the LP solved again with the violated ones added until none is
    (at most LAZY_ROUNDS times, then with every row).  Leaving out rows only
    relaxes the LP, so an infeasible answer is exact and a returned
    solution satisfies every row.  The working set only grows, and every
    LP starts from the previous optimal basis (:mod:`.lp_solver`): the
    iterates move little, so a warm LP takes a few tens of simplex
    iterations where a cold one takes hundreds.
    """

    def __init__(self, phases, n_groups):
        self.phases = phases
        self.n_groups = n_groups
        layout = ChainLayout(phases, n_groups)
        self.index, self.lb, self.ub = layout.index, layout.lb, layout.ub
        self.n_state, self.n_var = layout.n_state, layout.n_var
        self.group_steps = layout.group_steps
        self._static = StaticRows(phases, layout, lambda w, d: polygon_rows(w, d, SIDES))
        self._dynamic = DynamicRows(phases, layout, self._static.count)
        self._lazy = np.concatenate([self._static.lazy, self._dynamic.lazy])
        self._working = None        # the working set (lazy rows kept), None: all of them
        self._basis = None          # the last optimal basis (lp_solver.Basis), a warm start
        self._x = None              # the last solution (n_var,), the smooth solve's start
        self._primal = True         # whether the smooth solve starts primal (until one fails)
        self._patterns = {}         # the CsrPattern of the rows, plain (False), linearised
        self._smooth_rows = None    # the smooth solve's rows t >= |u| (csr), built once

    def _rows(self, h, x_bar=None, h_poly=None):
        """Return (A csr, lo, hi) of all rows at durations h (linearised with x_bar)."""
        coo, dlo, dhi = self._dynamic.at(h, x_bar)
        static = self._static.coo
        h_poly = h if h_poly is None else h_poly
        steps = [h_poly[ph.groups] for ph in self.phases]
        linear = x_bar is not None
        if linear not in self._patterns:
            # The entries' positions depend only on whether the rows are linearised.
            self._patterns[linear] = CsrPattern(
                np.concatenate([static[0], coo[0]]), np.concatenate([static[1], coo[1]]),
                (self._static.count + self._dynamic.count, self.n_var))
        A = self._patterns[linear].matrix(np.concatenate([static[2], coo[2]]))
        return (A, np.concatenate([self._static.lo, dlo]),
                np.concatenate([self._static.hi_for(steps), dhi]))

    def guess_working_set(self, h, x):
        """
        Start the working set at the rows near binding for x (n_var,) at durations h.

        x: a motion close to the coming solutions (e.g. the fast plan's
        states at the knots); it need not be feasible.
        """
        A, lo, hi = self._rows(np.asarray(h, dtype=float))
        self._working = _near(A @ x, lo, hi)[:len(self._lazy)] & self._lazy

    def _solve(self, cost, A, lo, hi, lb, ub, start=None):
        """
        Return x solving the LP over the working set, feasible for all rows, or None.

        start: None or a primal feasible start of the appended columns and
        rows, for the first LP (:func:`.lp_solver.solve`).
        """
        lazy = np.zeros(A.shape[0], dtype=bool)
        lazy[:len(self._lazy)] = self._lazy
        active = ~lazy
        if self._working is not None:
            active[:len(self._lazy)] |= self._working
        else:
            active[:] = True
        scale = 1.0 + np.abs(np.where(np.isfinite(hi), hi, np.where(np.isfinite(lo), lo, 0.0)))
        for attempt in range(LAZY_ROUNDS):
            rows = np.flatnonzero(active)
            x, basis = _highs(cost, take_rows(A, rows), lo[rows], hi[rows], lb, ub, rows,
                              self._basis, start if attempt == 0 else None)
            if x is None:
                return None
            # The next LP (nearby durations, the same or more rows) starts from here.
            self._basis = basis
            r = A @ x
            violated = ((r > hi + VIOLATION * scale) | (r < lo - VIOLATION * scale)) & ~active
            if not violated.any():
                break
            # With the violated rows come those near binding (the next solution moves
            # towards them too); the last round takes every row, so its answer holds them all.
            active = (active | violated | _near(r, lo, hi) if attempt < LAZY_ROUNDS - 2
                      else np.ones_like(active))
        # Keep the rows near binding for the next LP (they move little between iterates),
        # and every row kept so far: a growing working set lets the next LP start from
        # this one's basis.
        kept = np.zeros_like(self._lazy) if self._working is None else self._working
        self._working = kept | ((_near(r, lo, hi) | violated)[:len(self._lazy)] & self._lazy)
        self._x = x
        return x

    def solve_fixed(self, h, smooth=False):
        """
        Return a feasible x (n_var,) for the group durations h (n_groups,) s, or None.

        The h entries of x are h itself.  smooth: among the feasible
        solutions take one of least sum(h |u|) (L1 jerk), which leaves no
        jerk where none is needed (a velocity peak between knots needs jerk).
        """
        h = np.asarray(h, dtype=float)
        A, lo, hi = self._rows(h)
        lb = np.append(self.lb, h)
        ub = np.append(self.ub, h)
        cost = np.zeros(self.n_var)
        start = None
        if smooth:
            # t >= |u| per coordinate-step: u - t <= 0 and -u - t <= 0.
            n, u = self._dynamic.n_cs, self._dynamic.jerk
            t = self.n_var + np.arange(n)
            if self._smooth_rows is None:
                self._smooth_rows = sparse.csr_array(
                    (np.concatenate([np.ones(n), -np.ones(n), -np.ones(n), -np.ones(n)]),
                     (np.concatenate([np.arange(n), np.arange(n, 2 * n)] * 2),
                      np.concatenate([u, u, t, t]))), shape=(2 * n, self.n_var + n))
            A = stack_rows([A, self._smooth_rows])
            lo = np.concatenate([lo, np.full(2 * n, -np.inf)])
            hi = np.concatenate([hi, np.zeros(2 * n)])
            lb = np.concatenate([lb, np.zeros(n)])
            ub = np.concatenate([ub, np.full(n, np.inf)])
            cost = np.concatenate([cost, h[self._dynamic.group]])
            if self._primal and self._x is not None:
                # From the last solution: t = |u| basic, the row of u's sign at its bound
                # (measured: 3-5 times fewer simplex iterations than t nonbasic at zero).
                # Where one such start failed (the durations were infeasible: the primal
                # simplex is slow to prove it), the window's next ones start dual.
                first = A.shape[0] - 2 * n
                start = (t, first + np.arange(n) + n * (self._x[u] < 0.0))
        x = self._solve(cost, A, lo, hi, lb, ub, start)
        if start is not None and x is None:
            self._primal = False
        return None if x is None else x[:self.n_var]

    def solve_step(self, h, x, rho):
        """
        Return the solution (n_var,) minimising the linearised total time, or None.

        h: the current durations, x: a feasible solution for them, rho: the
        trust region (relative change of every h at most rho).  The new
        durations are the solution's last n_groups entries; its states hold
        the dynamics only to first order (see :func:`.phase_motion.exact_motion`).
        """
        h = np.asarray(h, dtype=float)
        # Relative, with a floor: a group shrunk to nothing may grow back.
        room = rho * np.maximum(h, GROW_FLOOR * float(np.mean(h)))
        h_lo, h_hi = np.maximum(0.0, h - room), h + room
        A, lo, hi = self._rows(h, x_bar=x, h_poly=h_hi)
        cost = np.zeros(self.n_var)
        cost[self.n_state:] = self.group_steps
        return self._solve(cost, A, lo, hi, np.append(self.lb, h_lo), np.append(self.ub, h_hi))

    def holds(self, h, x, tol=1e-7):
        """
        Return whether x (n_var,) satisfies every row and bound at durations h, s.

        tol: relative to 1 + |bound|.  HiGHS holds its tolerance (1e-9) on
        its scaled rows; unscaled, the dynamics rows (coefficients down to
        h^3 / 6) keep a residual of about 1e-8, which the exact integration
        of the result removes.
        """
        A, lo, hi = self._rows(np.asarray(h, dtype=float))
        r = A @ x
        scale = 1.0 + np.abs(np.where(np.isfinite(hi), hi, np.where(np.isfinite(lo), lo, 0.0)))
        state = x[:self.n_state]
        return bool(np.all(r <= hi + tol * scale) and np.all(r >= lo - tol * scale)
                    and np.all(state <= self.ub + tol * (1.0 + np.abs(self.ub)))
                    and np.all(state >= self.lb - tol * (1.0 + np.abs(self.lb))))

    def states(self, x):
        """Return per phase (pos, vel, acc (n + 1, c), jerk (n, c)) from a solution x."""
        return [tuple(x[i] for i in idx) for idx in self.index]


def _near(r, lo, hi):
    """Return which row values r are within NEAR_BINDING of a bound (of lo <= r <= hi)."""
    both = np.isfinite(lo) & np.isfinite(hi)
    band = NEAR_BINDING * np.where(both, 0.5 * (hi - lo),
                                   np.abs(np.where(np.isfinite(hi), hi, lo)))
    return (r > hi - band) | (r < lo + band)


def _highs(cost, A, lo, hi, lb, ub, rows=None, basis=None, start=None):
    """Return (x or None, basis) of min cost x, lo <= A x <= hi, lb <= x <= ub by HiGHS."""
    # Proving infeasibility can take HiGHS a hundred times a feasible solve's iterations;
    # past a generous cap the durations count as infeasible, which only shrinks the trust
    # region.  A count, not a time: the plan must not depend on the machine's load.  An LP
    # optimal only when scaled counts as infeasible too, for the same reason (clean_up).
    return lp_solver.solve(cost, A, lo, hi, lb, ub, ITERATIONS_PER_ROW * A.shape[0] + 1000,
                           rows, basis, clean_up=False, start=start)


#: Simplex iterations allowed per constraint row (a feasible solve takes about 0.3).
ITERATIONS_PER_ROW = 2
#: A group's trust region is at least this fraction of the mean group duration.
GROW_FLOOR = 0.05
#: Sides of the regular polygon inscribed in each blend ball (radius kept: cos(pi / 32)).
SIDES = 32
#: Working set: a lazy row is kept for the next LP if it is within this fraction of its
#: half-range (of |bound| for one-sided rows) of a bound; re-solves when rows are violated
#: (by more than VIOLATION, relative to 1 + |bound|).
NEAR_BINDING = 0.4
VIOLATION = 1e-9
LAZY_ROUNDS = 4
