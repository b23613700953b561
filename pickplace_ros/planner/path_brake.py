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
A brake re-planned along the remaining path: a phase-plane LP on the plan's own time.

The stop follows the planned path, y(tau) = x(sigma(tau)), with sigma the
plan's time (s) as the path parameter, so x and its derivatives are the
plan's own.  With s = sigma' (the path speed, 1 on the plan) and b = s^2 as
a function of sigma (b_s, b_ss its sigma-derivatives)::

    y'   = x' s
    y''  = x'' b + x' b_s / 2
    y''' = s (x''' b + 3 x'' b_s / 2 + x' b_ss / 2)

so the velocity (b <= V^2 / x'^2) and the acceleration limits are linear in
b, and the jerk limit is linear but for the factor s.  b is a chain of
quadratics on a grid of sigma (a uniform one plus every piece boundary of
the plan as a knot, thinned to KNOT_GAP: b_ss may change where the plan's
jerk does, and braking often can start only between two of them), with
(b, b_s) at the knots and b_ss per interval, linked by the exact
double-integrator rows; the limits are rows at both ends of every interval
and on both sides of every plan boundary thinned out.  The LPs are solved
by :func:`.lp_solver.solve`, each linearisation from the last one's basis
(only bounds change).  The jerk rows use the previous iterate b_bar:
|x''' b + ...| <= J / sqrt(b_bar) together with b <= b_bar is a
sufficient condition for the true one (s <= sqrt(b_bar)), so the plan
itself (b = 1) is feasible for the first LP and every iterate is
feasible for the next: the iterates are feasible and decrease.  The
objective, the integral of b, pushes the path speed down pointwise: rest
as early along the path as the limits allow.  Start: b = 1, b_s = 0 at
t_stop (the plan's velocity and acceleration, continuous), end b = b_s =
0 at the horizon (at rest by then at the latest).

Why braking along the path can be impossible at once: at the start (s = 1,
s' = 0) y''' = x''' + x' s''.  An axis at its jerk limit whose velocity has
the sign opposite to its jerk (x'_i x'''_i < 0) forbids any s'' < 0, and one
at a jerk limit with the acceleration against it (x''_i x'''_i < 0) lets
the term 3 x'' s s' grow faster than x''' s^3 falls; on dense blends both
recur every few milliseconds.  The LP therefore follows the plan (b = 1)
through such phases and brakes between them; only where it finds no rest
within the horizon does the stop leave the path (the per-axis brake).

The LP's b is realised in time as a C^1 path speed s(tau): per interval the
quintic Hermite of (s, s', s'') at its knots whose integral is the interval's
sigma length, so every knot of sigma (and every plan boundary) is met, and
the plan is read on the curve's side of a knot (:meth:`PathCurve.along`);
near rest a time-domain tail brakes s to 0 (both in :mod:`.brake_tail`).
The result (a :class:`PathCurve`) is then checked densely (the caller's
check, the same as for a time-scaling) and, where a peak between the LP's
rows exceeds a limit, re-planned with limits reduced by MARGINS.
"""

import numpy as np
from scipy import sparse

from . import brake_tail, lp_solver
from .phase_rows import stack_rows
from .tolerances import LEFT_SIDE_PRECISION

#: Uniform grid intervals over the horizon (the plan's piece boundaries are added as knots).
GRID_INTERVALS = 50
#: Knots are at least this fraction of the uniform grid's step apart: over a shorter
#: interval the quintic of the LP's (s, s', s'') at its ends swings wildly (a 10 us piece of
#: the plan gave s'' +-3000 / s^2 and 6 times the jerk limit).
KNOT_GAP = 0.1
#: The knot gap of a retry at the longest horizon where the first found no stop: zig-zags
#: whose jerk switches 0.2-0.5 ms apart need those switches as knots (node-stop draws 106
#: and 189; a gap of 0 lets the quintics swing again).
FINE_KNOT_GAP = 0.01
#: Horizons of that retry (its jerk rows the tangent ones, see _JerkRows).
RETRY_HORIZONS = (4.0, 8.0)
#: Horizons of the LP in the per-axis brake's durations (plan time from t_stop), tried in
#: turn while it finds no rest within (waiting out phases where braking cannot start).
HORIZONS = (1.5, 4.0)
#: Where in each interval the limits are rows (fractions; 1.0 on the left of the next knot).
FRACTIONS = (0.0, 1.0)
#: Linearisations of the jerk rows (each LP's b the next one's b_bar).
ITERATIONS = 4
#: The jerk rows' b_bar is floored here (J / sqrt(b_bar) at most 1000 J).
B_FLOOR = 1e-6
#: Limit factors tried in turn when the dense check finds a peak between the LP's rows.
MARGINS = (0.999, 0.9, 0.75)
#: Simplex iterations an LP may take (a count, not a time: the result does not depend on
#: the machine's load); a cold LP here takes a few hundred, a warm one tens.
SIMPLEX_LIMIT = 20000
#: Iterations a warm linearisation may take (median 4, 99 % at most 36 over the 200 node-stop
#: draws, at their instant and 0.15 s later); past it the LP is solved again from scratch.
#: From its warm basis a linearisation of node-stop draw 51 (at t_stop + 0.15 s) crawls:
#: HiGHS's dual simplex, far from primal feasible once the jerk rows' caps move (up to
#: 1000 J at b_bar = B_FLOOR), rebuilds again and again ('possibly dual unbounded'),
#: 2.5-4 ms an iteration, 20,000 in over a minute; cold the same LP takes 120 iterations,
#: 7 ms.  At 150 (69933de) two such warm LPs made that stop 0.77 s of CPU, at 30 0.12-0.17 s.
#: (Solving the rest of a margin cold after a failed warm LP cut it to 0.1 s, but made 187
#: and 135, whose warm LPs fail quickly, slower; a higher B_FLOOR moved the crawl elsewhere.)
WARM_SIMPLEX_LIMIT = 30
#: The cap of a margin's warm linearisations once one of them failed: the one after it, from
#: the cold basis, crawled through its 30 iterations in 129 ms on draw 156 (4 ms each); of
#: the 15 such LPs over the 200 draws the others took 0-10 iterations but 2 (28, 29: draw 19).
WARM_AFTER_FAIL_LIMIT = 10
#: Knots from t_stop on whose b is within this of 1 follow the plan exactly (s = 1, s' = 0).
FOLLOW_PRECISION = 1e-5


class PathCurve:
    """
    The path speed s = sigma' of a path brake: C^1, piecewise polynomial in tau.

    durations: (P,) s, coeffs: (P, 6) per piece s(u) = sum c_n u^n (u in s
    from the piece start).  Same interface as the S-curve of
    :mod:`.stopping`: starts (P,) s, duration s, distance (sigma(T) -
    sigma(0), s), state(tau, side) and along(t_b, tau, side).

    knots: (H + 1,) the plan times (s, absolute) where the first H pieces
    start and end (the LP's knots, among them plan boundaries), or None.
    Those pieces start at sigma = knots[i] exactly, and along() reads the
    plan inside [knots[i], knots[i + 1]) for piece i: the plan's piece on
    the same side of a boundary as the curve's, whatever the rounding
    (the plan's jerk and s'' may both jump there).  plan_knots: knots[1:-1].
    """

    def __init__(self, durations, coeffs, knots=None):
        self.durations = np.asarray(durations, dtype=float)
        self._c = np.asarray(coeffs, dtype=float)
        self.starts = np.concatenate(([0.0], np.cumsum(self.durations)[:-1]))
        self.duration = float(self.durations.sum())
        self._ic = self._c / np.arange(1, self._c.shape[1] + 1)    # of the integral / u
        lengths = self.durations * _horner(self._ic, self.durations)
        self._sigma0 = np.concatenate(([0.0], np.cumsum(lengths)[:-1]))
        count = self.durations.size
        self._lo = np.full(count, -np.inf)
        self._hi = np.full(count, np.inf)
        self.plan_knots = np.zeros(0)
        #: Where the pieces tied to knots end (the last knot, plan time s), or None.
        self.knot_end = None
        if knots is not None and len(knots) > 1:
            self.knot_end = float(knots[-1])
            knots = np.asarray(knots, dtype=float)
            held = len(knots) - 1
            self._lo[:held] = knots[:-1]
            self._hi[:held] = np.nextafter(knots[1:], -np.inf)
            self.plan_knots = knots[1:-1]
            # Sigma at those piece starts from the knots (not the sum of the Hermite lengths,
            # each exact to 1e-12 only), the pieces after continuing from the last knot.
            self._sigma0[:held] = knots[:-1] - knots[0]
            self._sigma0[held:] = (knots[-1] - knots[0]
                                   + np.concatenate(([0.0], np.cumsum(lengths[held:])[:-1])))
        self.distance = float(self._sigma0[-1] + lengths[-1]) if count else 0.0

    def state(self, tau, side='right'):
        """Return (sigma - sigma(0), s, s', s'') at times tau (K,) s; shapes (K,)."""
        idx, u = self._locate(tau, side)
        c = self._c[idx]
        n = np.arange(c.shape[1])
        sigma = self._sigma0[idx] + u * _horner(self._ic[idx], u)
        s = _horner(c, u)
        ds = _horner(c[:, 1:] * n[1:], u)
        dds = _horner(c[:, 2:] * (n[2:] * n[1:-1]), u)
        return sigma, s, ds, dds

    def along(self, t_b, tau, side='right'):
        """Return (sigma (K,) plan time s, s, s', s'') at tau (K,) s of braking from t_b."""
        sigma, s, ds, dds = self.state(tau, side)
        idx = self._locate(tau, side)[0]
        return np.clip(t_b + sigma, self._lo[idx], self._hi[idx]), s, ds, dds

    def _locate(self, tau, side):
        """Return (piece (K,), local time (K,) s) of times tau (K,) s, clipped to [0, T]."""
        tau = np.clip(np.asarray(tau, dtype=float), 0.0, self.duration)
        idx = np.clip(np.searchsorted(self.starts, tau, side=side) - 1, 0, self.starts.size - 1)
        return idx, np.clip(tau - self.starts[idx], 0.0, self.durations[idx])


def _horner(coeffs, u):
    """Return sum_n coeffs[:, n] u^n, coeffs (K, N), u (K,)."""
    out = np.zeros_like(u, dtype=float)
    for k in range(coeffs.shape[1] - 1, -1, -1):
        out = out * u + coeffs[:, k]
    return out


def _knots(t_stop, end, inner, knot_gap=KNOT_GAP):
    """
    Return the LP's knots (N + 1,) s: t_stop, end, the plan boundaries inner, a uniform grid.

    Knots closer than knot_gap uniform steps are thinned: of two plan
    boundaries the later is dropped, a uniform knot near one is dropped.
    """
    step = (end - t_stop) / GRID_INTERVALS
    gap = knot_gap * step
    kept = [t_stop]
    for t in inner.tolist():
        if t - kept[-1] >= gap and end - t >= gap:
            kept.append(t)
    kept.append(end)
    kept = np.array(kept)
    uniform = t_stop + step * np.arange(1, GRID_INTERVALS)
    after = np.searchsorted(kept, uniform)
    near = np.minimum(kept[after] - uniform, uniform - kept[after - 1])
    return np.union1d(kept, uniform[near >= gap])


def _left(t):
    """Return times just before t (s): the left-hand piece at a piece boundary."""
    return t - LEFT_SIDE_PRECISION * np.maximum(1.0, np.abs(t))


def _dynamics(h, col_b, col_d, col_c, n_var):
    """
    Return the (2 N, n_var) rows of the exact double integrator between the knots.

    b_{k+1} - b_k - h d_k - h^2/2 c_k = 0 and d_{k+1} - d_k - h c_k = 0,
    h (N,) the intervals (s); col_b, col_d (N + 1,), col_c (N,) the columns.
    """
    n = h.size
    k = np.arange(n)
    rows = np.concatenate([np.repeat(k, 4), n + np.repeat(k, 3)])
    cols = np.concatenate([np.stack([col_b[k + 1], col_b[k], col_d[k], col_c[k]],
                                    axis=1).ravel(),
                           np.stack([col_d[k + 1], col_d[k], col_c[k]], axis=1).ravel()])
    one = np.ones(n)
    vals = np.concatenate([np.stack([one, -one, -h, -0.5 * h * h], axis=1).ravel(),
                           np.stack([one, -one, -h], axis=1).ravel()])
    return sparse.csr_array((vals, (rows, cols)), shape=(2 * n, n_var))


class _RowBlock:
    """
    Sparse LP rows of check-point quantities linear in their interval's (b_k, d_k, c_k).

    cols: (Q, 3) the columns of each point's (b, d, c); kept: (Q D,) the
    (point, axis) rows kept (the axes that move); n_var: columns.
    """

    def __init__(self, cols, kept, n_var):
        self.cols = cols
        self.kept = kept
        self.n_var = n_var
        # The rows' sparsity, the same for every weights: 3 ascending columns per row.
        dim = kept.size // max(cols.shape[0], 1)
        self._indices = np.repeat(cols[:, None, :], dim, axis=1).reshape(-1, 3)[kept].ravel()

    def rows(self, weights, per_axis=True):
        """Return the rows of weights (Q, D, 3) (the kept axes) or (Q, 1, 3) (per point)."""
        if per_axis:
            data, indices = weights.reshape(-1, 3)[self.kept].ravel(), self._indices
        else:
            data, indices = weights.ravel(), self.cols.ravel()
        count = data.size // 3
        return sparse.csr_array((data, indices, 3 * np.arange(count + 1)),
                                shape=(count, self.n_var))


class _JerkRows:
    """
    The jerk rows of one linearisation at b_bar (Q,): s |row| <= J as linear rows.

    row = x''' b + 3 x'' b_s / 2 + x' b_ss / 2, static's jerk_w (Q, D, 3)
    on the point's (b_k, d_k, c_k) (static: the LP's _StaticParts); jmax
    (D,) the jerk limits (times the factor); keep (Q, D) the plan's own
    share of the margin.  Plain: |row| <= J / sqrt(b_bar), a sufficient
    condition with b <= b_bar (s <= sqrt(b_bar)).  Tangent: 1 / sqrt(b) is
    convex, so its tangent at b_bar, (3 - b / b_bar) / (2 sqrt(b_bar)),
    lies below it for every b > 0, and |row| + J b / (2 b_bar^1.5) <= 3 J
    / (2 sqrt(b_bar)) (two one-sided rows) implies s |row| <= J.  It
    equals the plain rows at b = b_bar and is wider below: the room a
    braking start needs where an axis runs at its jerk limit all the time
    (node-stop draw 187).
    """

    def __init__(self, static, jmax, keep, tangent):
        self.static = static
        self.jmax = np.asarray(jmax, dtype=float)
        self.keep = keep.ravel()[static.block.kept]
        self.tangent = tangent

    def at(self, b_bar):
        """Return (rows (R, n_var), lo (R,), hi (R,)) of the linearisation at b_bar (Q,)."""
        static = self.static
        kept = static.block.kept
        root = np.sqrt(np.maximum(b_bar, B_FLOOR))[:, None]
        if not self.tangent:
            cap = (self.jmax[None, :] / root).ravel()[kept] + self.keep
            return static.plain_jerk_rows(), -cap, cap
        cap = (1.5 * self.jmax[None, :] / root).ravel()[kept] + self.keep
        slope = (self.jmax[None, :] / (2.0 * root ** 3))[:, :, None] * static.wb[:, None, :]
        rows = stack_rows([static.block.rows(static.jerk_w + slope),
                           static.block.rows(slope - static.jerk_w)])
        return rows, np.full(2 * cap.size, -np.inf), np.concatenate([cap, cap])


def _point_weights(fh):
    """Return (wb, wd, wc) (Q, 3): b, b_s, b_ss from (b_k, d_k, c_k) at fh (Q,) s into k."""
    zero, one = np.zeros_like(fh), np.ones_like(fh)
    return (np.stack([one, fh, 0.5 * fh * fh], axis=1), np.stack([zero, one, fh], axis=1),
            np.stack([zero, zero, one], axis=1))


class _StaticParts:
    """
    The parts of a PathBrakeLP's LPs that no margin or linearisation changes (built once).

    cols: the columns of b, d ((N + 1,) each) and c ((N,)); block: the
    _RowBlock of the check points; head: the dynamics and acceleration
    rows; speed: the rows of b at the check points; jerk_w (Q, D, 3) and
    wb (Q, 3): the jerk rows' and b's weights; vcap (Q,): b's bound by the
    velocity limits; lb, ub, cost (n_var,); basis: per jerk-row kind
    (tangent or not) the first LP's last basis, a warm start for the next
    margin (only bounds differ).
    """

    def __init__(self, lp):
        n = lp.n
        col_b = np.arange(n + 1)
        col_d = n + 1 + np.arange(n + 1)
        col_c = 2 * n + 2 + np.arange(n)
        n_var = 3 * n + 2
        self.cols = (col_b, col_d, col_c)
        point_cols = np.stack([col_b[lp.k], col_d[lp.k], col_c[lp.k]], axis=1)   # (Q, 3)
        wb, wd, wc = _point_weights(lp.f * lp.h[lp.k])
        xv, xa, xj = lp.rates
        with np.errstate(divide='ignore'):
            self.vcap = np.min(np.where(xv != 0.0, (lp.vmax / np.abs(xv)) ** 2, np.inf), axis=1)
        # Rows of an axis the motion does not move (a pose plan's fixed orientation) are 0.
        used = np.abs(xv).max(axis=0) + np.abs(xa).max(axis=0) + np.abs(xj).max(axis=0) > 0.0
        self.block = _RowBlock(point_cols, np.tile(used, xv.shape[0]), n_var)
        # Per (point, axis) rows: acceleration, then jerk; per point the speed b.
        acc_w = xa[:, :, None] * wb[:, None, :] + 0.5 * xv[:, :, None] * wd[:, None, :]
        self.jerk_w = (xj[:, :, None] * wb[:, None, :] + 1.5 * xa[:, :, None] * wd[:, None, :]
                       + 0.5 * xv[:, :, None] * wc[:, None, :])
        self.wb = wb
        self.head = [_dynamics(lp.h, col_b, col_d, col_c, n_var), self.block.rows(acc_w)]
        self.speed = self.block.rows(wb[:, None, :], per_axis=False)
        self.lb = np.full(n_var, -np.inf)
        self.ub = np.full(n_var, np.inf)
        self.lb[col_b], self.ub[col_b] = 0.0, 1.0
        # At rest by the horizon; at t_stop the plan's own state (b = 1, b_s = 0).
        for col, value in ((col_b[0], 1.0), (col_d[0], 0.0), (col_b[-1], 0.0), (col_d[-1], 0.0)):
            self.lb[col] = self.ub[col] = value
        self.cost = np.zeros(n_var)
        self.cost[col_b] = np.concatenate(([0.0], lp.h)) + np.concatenate((lp.h, [0.0]))
        self.basis = {}
        self._plain = None

    def plain_jerk_rows(self):
        """Return the plain jerk rows: they depend on the weights only (built once, kept)."""
        if self._plain is None:
            self._plain = self.block.rows(self.jerk_w)
        return self._plain


class PathBrakeLP:
    """
    The phase-plane LP of a stop along the path from t_stop (see the module docstring).

    traj: the plan (rates(sigma) -> (v, a, j) (K, D)); t_stop, end: the
    horizon in plan time (s); limits: the Limits kept; bounds: the plan's
    piece boundaries (s); knot_gap: see _knots.
    """

    def __init__(self, traj, t_stop, end, limits, bounds, knot_gap=KNOT_GAP):
        self.vmax = np.asarray(limits.velocity, dtype=float)
        self.amax = np.asarray(limits.acceleration, dtype=float)
        self.jmax = np.asarray(limits.jerk, dtype=float)
        # Every plan boundary inside the horizon is a knot: on either side of it b_ss may
        # differ, as the limits' terms switch there (a jerk jumps); a uniform grid alone,
        # whose one b_ss spans a boundary, finds no rest on zig-zags that change every few ms.
        inner = bounds[(bounds > t_stop) & (bounds < end)]
        knots = _knots(t_stop, end, inner, knot_gap)
        self.knots = knots
        self.h = np.diff(knots)
        n = self.h.size
        self.n = n
        # Check points (interval k, fraction f): FRACTIONS of every interval, the right end
        # read on the left of its knot (the plan's piece before a boundary), and both sides
        # of every plan boundary thinned out of the knots.
        k = np.repeat(np.arange(n), len(FRACTIONS))
        f = np.tile(np.array(FRACTIONS), n)
        sigma = knots[k] + f * self.h[k]
        sigma[f == 1.0] = _left(sigma[f == 1.0])
        inner = inner[~np.isin(inner, knots)]
        kb = np.clip(np.searchsorted(knots, inner, side='right') - 1, 0, n - 1)
        fb = (inner - knots[kb]) / self.h[kb]
        self.k = np.concatenate([k, kb, kb])
        self.f = np.concatenate([f, fb, fb])
        sigma = np.concatenate([sigma, inner, _left(inner)])
        self.sigma = sigma
        self.rates = [np.asarray(r, dtype=float) for r in traj.rates(sigma)]
        self._static = None
        self.speed_max = float(np.max(np.abs(self.rates[0]) / self.vmax)) if n else 0.0

    def solve(self, factor=1.0, tangent=False):
        """
        Return (b, d) at the knots (N + 1,), c (N,) after ITERATIONS LPs, or None.

        None: infeasible (no rest within the horizon).

        factor: the acceleration and jerk limits are multiplied by it;
        tangent: the jerk rows by the tangent of 1 / sqrt(b) (see _JerkRows).
        Every margin after the first starts from the first LP's basis of the
        one before (the same rows, other bounds: a warm start).
        """
        if self._static is None:
            self._static = _StaticParts(self)
        parts = self._static
        col_b, col_d, col_c = parts.cols
        xa, xj = self.rates[1:]
        q = xa.shape[0]
        ub = parts.ub.copy()
        # A margin (factor < 1) that the plan itself keeps: factor L + (1 - factor) |x^(k)|.
        keep = 1.0 - factor
        acc_lim = (factor * self.amax[None, :] + keep * np.abs(xa)).ravel()[parts.block.kept]
        jerk = _JerkRows(parts, factor * self.jmax, keep * np.abs(xj), tangent)
        b_bar = np.ones(q)
        x = None
        basis = parts.basis.get(tangent)
        warm_limit = WARM_SIMPLEX_LIMIT
        for step in range(ITERATIONS):
            rows, jerk_lo, jerk_hi = jerk.at(b_bar)
            blocks = [(rows, jerk_lo, jerk_hi),
                      (parts.speed, np.zeros(q), np.minimum(parts.vcap, b_bar))]
            # HiGHS's path depends on the row order: the plain rows keep the order they had
            # (with the speed rows first a warm LP of node-stop draw 156 crawled through
            # 20,000 iterations, 38 s), the tangent ones go last (first, presolve called
            # draw 187's LP infeasible: without presolve it is optimal, and the solution
            # found in this order violates that order's rows by 3e-14).
            if tangent:
                blocks.reverse()
            A = stack_rows(parts.head + [blk[0] for blk in blocks])
            lo = np.concatenate([np.zeros(2 * self.n), -acc_lim] + [blk[1] for blk in blocks])
            hi = np.concatenate([np.zeros(2 * self.n), acc_lim] + [blk[2] for blk in blocks])
            # Each linearisation starts from the last one's basis (the same rows).
            args = (parts.cost, A, lo, hi, parts.lb, ub)
            solved, warm = None, basis is not None
            if warm:
                solved, basis = lp_solver.solve(*args, warm_limit, basis=basis)
            if solved is None:
                if warm:
                    warm_limit = WARM_AFTER_FAIL_LIMIT
                solved, basis = lp_solver.solve(*args, SIMPLEX_LIMIT)
            if solved is None:
                break
            if step == 0:
                parts.basis[tangent] = basis
            x = solved
            b_bar = np.maximum(parts.speed @ x, 0.0)
            ub[col_b] = np.maximum(x[col_b], 0.0)
            ub[col_b[0]] = 1.0
        if x is None:
            return None
        return np.maximum(x[col_b], 0.0), x[col_d], x[col_c]

    def curve(self, b, d, c, factor=1.0, bounded=False):
        """
        Return the PathCurve of the LP's solution with its time-domain tail, or None.

        b, d: (N + 1,) at the knots; c: (N,) per interval; factor, bounded:
        the margin and the tail (:func:`.brake_tail.pieces_to_rest`).
        """
        # Until braking starts the plan itself, exactly (the LP's b = 1 holds to its tolerance).
        follow = int(np.argmax(np.append(b < 1.0 - FOLLOW_PRECISION, True)))
        b, d, c = b.copy(), d.copy(), c.copy()
        b[:follow], d[:follow], c[:max(follow - 1, 0)] = 1.0, 0.0, 0.0
        s, ds = np.sqrt(b), 0.5 * d
        # s'' = s b_ss / 2 on either side of every knot (b_ss jumps there).
        dds = 0.5 * s[:-1] * c, 0.5 * s[1:] * c
        found = brake_tail.pieces_to_rest(self, s, ds, dds, factor, bounded)
        if found is None:
            return None
        pieces, m = found
        return PathCurve([p[0] for p in pieces], [p[1] for p in pieces], self.knots[:m + 1])


def path_brake(problem, t_stop, budget, brake_duration):
    """
    Return the PathCurve of the fastest stop along the path from t_stop found, or None.

    problem: the stop's _Problem (traj, limits, bounds, dense check);
    budget: a rest later than t_stop + budget s is of no use;
    brake_duration: the per-axis brake's time (s), the horizon's scale.
    Where the LPs on the thinned knots find no rest at all, once more at
    RETRY_HORIZONS with FINE_KNOT_GAP, the tangent jerk rows, else the
    plain ones (not where they found one too late or rejected by the dense
    check: the stops a time-scaling wins, where a retry was a slow stop's
    largest cost).
    """
    curve, found = _path_brake(problem, t_stop, budget, brake_duration, HORIZONS, KNOT_GAP,
                               (False,))
    if not found:
        # HiGHS's presolve may call a tangent LP infeasible whose plan itself (b = 1 to the
        # horizon) is feasible (node-stop draw 189 0.114 s after its instant, where the plain
        # rows on the same knots find a rest): those first, then these.
        curve = _path_brake(problem, t_stop, budget, brake_duration, RETRY_HORIZONS,
                            FINE_KNOT_GAP, (True, False))[0]
    return curve


def _path_brake(problem, t_stop, budget, brake_duration, horizons, knot_gap, kinds):
    """
    Return (curve or None, found): path_brake over horizons with knot_gap.

    kinds: the jerk rows tried in turn at each horizon (tangent or not);
    found: whether an LP found a rest within a horizon (the curve may
    still be None: too long for the budget, or rejected by the dense check).
    The first horizon whose LP finds a rest is kept, unless a margin's LP
    finds none there (then the next horizon, where a longer one may).
    """
    traj = problem.traj
    found = False
    for horizon in horizons:
        end = min(float(traj.duration), t_stop + max(horizon * brake_duration, 1e-3))
        if not end > t_stop:
            break
        lp = PathBrakeLP(traj, t_stop, end, problem.limits, problem.bounds, knot_gap)
        for tangent in kinds:
            solved = lp.solve(MARGINS[0], tangent)
            if solved is not None:
                found = True
                curve, infeasible = _margins(problem, lp, t_stop, budget, solved,
                                             (tangent,) + tuple(k for k in kinds if k != tangent))
                if curve is not None or not infeasible:
                    return curve, True
                break
        if end >= traj.duration:
            break
    return None, found


def _margins(problem, lp, t_stop, budget, solved, kinds):
    """
    Return (curve or None, infeasible): the first of MARGINS whose curve the dense check keeps.

    solved: the LP's solution at MARGINS[0]; kinds: the jerk rows of each
    later margin's LP, tried in turn (draw 189 0.264 s after its instant:
    its tangent LP at 0.9 called infeasible); infeasible: a margin's LP
    found no rest (with any of kinds).
    """
    for factor in MARGINS:
        if factor != MARGINS[0]:
            for tangent in kinds:
                solved = lp.solve(factor, tangent)
                if solved is not None:
                    break
        if solved is None:
            return None, True
        # The usual tail first, then the bounded one: the usual tail, its limits from the
        # terms in s' and s'' alone, exceeds the jerk limit where it starts fast (s ~ 0.8,
        # the LP's s' at the knot before rest too large for a tail from a slower knot; pose
        # and helix draws 173, 80, 107 of bench/stopping.py, up to 1.75 J at every margin).
        # Where a check fails before both tails start (between the LP's rows: their curves
        # are the same there) the other is not checked.
        curves = [lp.curve(*solved, factor=factor, bounded=bounded) for bounded in (False, True)]
        curves = [curve for curve in curves if curve is not None and curve.duration < budget]
        if not curves:
            return None, False
        shared = min(t_stop if curve.knot_end is None else curve.knot_end for curve in curves)
        for curve in curves:
            failed = problem.violation(t_stop, curve, problem.rate)
            if failed is None:
                return curve, False
            if failed < shared:
                break
    return None, False
