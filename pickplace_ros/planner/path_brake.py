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
quintic Hermite of (s, s', s'') at its knots (s = sqrt(b), s' = b_s / 2,
s'' = s b_ss / 2) whose integral is the interval's sigma length, so every
knot of sigma (and every plan boundary) is met, and the plan is read on
the curve's side of a knot (:meth:`PathCurve.along`).  Near rest b vanishes like
d^(4/3) (d the distance to go) and no chain of quadratics has a finite time
to rest with zero acceleration, so the last part is a time-domain tail: from
the last knot where s is still above TAIL_SPEED, s brakes to 0 by the 1-D
time-optimal jerk-limited profile of :func:`.braking.axis_brakes` (s as the
velocity, s' the acceleration) under a share TAIL_SHARE of the path
direction's acceleration and jerk limits.  That share ignores the terms
x''' s^3 and 3 x'' s s', sound where the tail starts slow; where the LP's
s falls to 0 within a knot or two the tail starts at s ~ 0.8, so where the
dense check rejects it, a tail whose limits bound every term
(:func:`_bounded_tail`) is tried from the knot that rests first.  The result (a
:class:`PathCurve`) is then checked densely (the caller's check, the same
as for a time-scaling) and, where a peak between the LP's rows exceeds a
limit, re-planned with limits reduced by MARGINS.
"""

import math

import numpy as np
from scipy import sparse

from . import lp_solver
from .braking import axis_brakes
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
#: The tail starts at the last knot before s falls to this (s' small enough for its limits).
TAIL_SPEED = 0.05
#: Share of the path direction's acceleration and jerk limits the tail's s' and s'' take.
TAIL_SHARE = 0.5
#: Fractions of the largest a_s that _bounded_tail tries (a larger a_s leaves less of the
#: jerk limit to j_s).
TAIL_CUTS = np.array([1.0, 0.5, 0.25])
#: Limit factors tried in turn when the dense check finds a peak between the LP's rows.
MARGINS = (0.999, 0.9, 0.75)
#: Newton steps on a Hermite piece's duration (from length / mean speed).
HERMITE_NEWTON = 8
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


def hermite_piece(length, ends):
    """
    Return (T s, coeffs (6,)) of the quintic s(u) through ends covering length, or None.

    ends: ((s0, d0, e0), (s1, d1, e1)): path speed (1), its rate (1/s) and
    second rate (1/s^2) at the ends; length: its integral (s of plan
    time).  The integral of the quintic Hermite over T is T (s0 + s1) / 2 +
    T^2 (d0 - d1) / 10 + T^3 (e0 + e1) / 120; T is its root next to length /
    the mean speed, by Newton steps.
    """
    (s0, d0, e0), (s1, d1, e1) = ends
    p, q, r = 0.5 * (s0 + s1), 0.1 * (d0 - d1), (e0 + e1) / 120.0
    if p <= 0.0:
        return None
    t = length / p
    for _ in range(HERMITE_NEWTON):
        t -= (t * (p + t * (q + t * r)) - length) / (p + t * (2.0 * q + 3.0 * t * r))
    if not t > 0.0 or abs(t * (p + t * (q + t * r)) - length) > 1e-12 * (1.0 + length):
        return None
    dp, m0, m1, n0, n1 = s1 - s0, t * d0, t * d1, t * t * e0, t * t * e1
    a = np.array([s0, m0, 0.5 * n0,
                  10.0 * dp - 6.0 * m0 - 4.0 * m1 - 1.5 * n0 + 0.5 * n1,
                  -15.0 * dp + 8.0 * m0 + 7.0 * m1 + 1.5 * n0 - n1,
                  6.0 * dp - 3.0 * m0 - 3.0 * m1 - 0.5 * n0 + 0.5 * n1])
    return t, a / t ** np.arange(6)


def tail_pieces(s0, d0, a_s, j_s):
    """Return [(T, coeffs (6,))] of the 1-D jerk-limited brake of s from (s0, d0) to rest."""
    durations, jerks = axis_brakes([s0], [d0], [math.inf], [a_s], [j_s])
    out = []
    s, d = s0, d0
    for t, j in zip(durations[0], jerks[0]):
        if t > 0.0:
            out.append((t, np.array([s, d, 0.5 * j, 0.0, 0.0, 0.0])))
            s, d = s + t * (d + 0.5 * t * j), d + t * j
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


def _stack(blocks):
    """Return the csr rows of blocks (csr arrays of the same columns) one below the other."""
    offsets = np.cumsum([0] + [block.nnz for block in blocks[:-1]])
    indptr = np.concatenate([blocks[0].indptr[:1]]
                            + [block.indptr[1:] + off for block, off in zip(blocks, offsets)])
    return sparse.csr_array((np.concatenate([block.data for block in blocks]),
                             np.concatenate([block.indices for block in blocks]), indptr),
                            shape=(sum(block.shape[0] for block in blocks),
                                   blocks[0].shape[1]))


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
        rows = _stack([static.block.rows(static.jerk_w + slope),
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
            A = _stack(parts.head + [blk[0] for blk in blocks])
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

        b, d: (N + 1,) at the knots; c: (N,) per interval.

        The tail (see the module docstring) starts at the last knot before s
        first falls to TAIL_SPEED (or an earlier one, from which s can brake
        monotonically to 0).  bounded: instead the tail of _bounded_tail,
        whose limits bound every term of y'' and y''' (for where that one
        starts at a speed s far above TAIL_SPEED, its terms in s then large).
        """
        # Until braking starts the plan itself, exactly (the LP's b = 1 holds to its tolerance).
        follow = int(np.argmax(np.append(b < 1.0 - FOLLOW_PRECISION, True)))
        b, d, c = b.copy(), d.copy(), c.copy()
        b[:follow], d[:follow], c[:max(follow - 1, 0)] = 1.0, 0.0, 0.0
        s, ds = np.sqrt(b), 0.5 * d
        # s'' = s b_ss / 2 on either side of every knot (b_ss jumps there).
        dds_right, dds_left = 0.5 * s[:-1] * c, 0.5 * s[1:] * c
        below = np.flatnonzero(s <= TAIL_SPEED)
        if below.size == 0 or below[0] == 0:
            return None
        if bounded:
            # Every Hermite piece before the first knot below TAIL_SPEED: the tail may start
            # at any of those knots, the one resting first is taken.
            pieces = _hermite_pieces(self.h, s, ds, dds_right, dds_left, int(below[0]) - 1)
            elapsed = np.concatenate(([0.0], np.cumsum([p[0] for p in pieces])))
            tail = _bounded_tail(self, s, ds, elapsed, factor)
            if tail is None:
                return None
            m, a_s, j_s = tail
            pieces = pieces[:m]
        else:
            # The tail's limits for s', s'': every axis's |y''| ~ |x'| |s'|, |y'''| ~ |x'|
            # |s''| (the other terms carry a factor s <= TAIL_SPEED), |x'| its largest over
            # the horizon.
            top = np.maximum(np.abs(self.rates[0]).max(axis=0), 1e-12)
            a_s = TAIL_SHARE * factor * float(np.min(self.amax / top))
            j_s = TAIL_SHARE * factor * float(np.min(self.jmax / top))
            m = int(below[0]) - 1
            while m > 0 and not (ds[m] <= 0.0 and s[m] - ds[m] * ds[m] / (2.0 * j_s) >= 0.0):
                m -= 1
            pieces = _hermite_pieces(self.h, s, ds, dds_right, dds_left, m)
            if len(pieces) < m:
                return None
        pieces.extend(tail_pieces(s[m], ds[m], a_s, j_s))
        return PathCurve([p[0] for p in pieces], [p[1] for p in pieces], self.knots[:m + 1])


def _hermite_pieces(h, s, ds, dds_right, dds_left, count):
    """
    Return [(T s, coeffs (6,))] of the first count intervals' quintics, to the first that fails.

    h: (N,) the intervals (s of plan time); s, ds: (N + 1,) at the knots;
    dds_right, dds_left: (N,) s'' at each interval's start and end.
    """
    pieces = []
    for i in range(count):
        piece = hermite_piece(h[i], ((s[i], ds[i], dds_right[i]),
                                     (s[i + 1], ds[i + 1], dds_left[i])))
        if piece is None:
            break
        pieces.append(piece)
    return pieces


def _suffix_peaks(lp):
    """Return (V1, V2, V3) (N, D): per knot k the largest |x'|, |x''|, |x'''| at points >= k."""
    out = []
    for rate in lp.rates:
        peak = np.zeros((lp.n, rate.shape[1]))
        np.maximum.at(peak, lp.k, np.abs(rate))
        out.append(np.maximum.accumulate(peak[::-1], axis=0)[::-1])
    return out


def _window_peaks(lp, start, length):
    """Return (V1, V2, V3) (M, D): the largest |x'|, |x''|, |x'''| at points in each window."""
    sigma = lp.sigma[None, :]
    inside = (sigma >= start[:, None]) & (sigma <= (start + length)[:, None])
    return [np.max(np.where(inside[:, :, None], np.abs(rate)[None], 0.0), axis=1)
            for rate in lp.rates]


def _tail_limits(lp, s0, d0, peaks, factor):
    """
    Return (ok, a_s, j_s) (M, C): the bounded tails from (s0, d0) (M,) per TAIL_CUTS.

    peaks: (V1, V2, V3) (M, D) over the part of the path each tail covers
    (see _bounded_tail).
    """
    v1, v2, v3 = peaks
    s0, d0 = s0[:, None], np.abs(d0)[:, None]
    with np.errstate(divide='ignore', invalid='ignore'):
        inv = np.where(v1 > 0.0, 1.0 / v1, np.inf)
        a_s = np.min((factor * lp.amax - v2 * s0 * s0) * inv, axis=1)[:, None] * TAIL_CUTS
        top = np.maximum(a_s, d0)[:, :, None]
        s3 = s0[:, :, None]
        j_s = np.min((factor * lp.jmax - v3[:, None, :] * s3 ** 3
                      - 3.0 * v2[:, None, :] * s3 * top) * inv[:, None, :], axis=2)
    ok = ((a_s > 0.0) & (j_s > 0.0) & np.isfinite(a_s) & np.isfinite(j_s)
          & (2.0 * s0 * j_s >= d0 * d0))
    return ok, np.where(ok, a_s, 1.0), np.where(ok, j_s, 1.0)


def _bounded_tail(lp, s, ds, elapsed, factor):
    """
    Return (m, a_s, j_s) of the tail resting first whose limits bound every term, or None.

    s, ds: (N + 1,) s and s' at the knots; elapsed: (M + 1,) s, the time of
    the curve at knots 0..M (the tail may start at any of them where s
    falls, s' <= 0).  From knot m on (s <= s0 = s[m], |s'| <= D, |s''| <=
    j_s), with V1, V2, V3 each axis's largest |x'|, |x''|, |x'''| over the
    sigma the tail covers: |y''| <= V2 s0^2 + V1 D and |y'''| <= V3 s0^3 +
    3 V2 s0 D + V1 j_s, so a_s (D = max(a_s, |s'(m)|), the brake holding
    an s' beyond a_s) and j_s are the largest keeping factor times the
    limits (TAIL_CUTS of that a_s tried); s must reach rest without turning
    back, s0 >= s'(m)^2 / (2 j_s).  The peaks are first those from knot m
    to the horizon, then those over sigma(m) + s0 T (T that tail's
    duration: the tail covers less, s <= s0), whose tail is faster still.
    """
    m = np.flatnonzero((ds[:elapsed.size] <= 0.0) & (s[:elapsed.size] < 1.0)
                       & (s[:elapsed.size] > 0.0))
    if m.size == 0:
        return None
    cuts = TAIL_CUTS.size
    best = None
    peaks = [peak[np.minimum(m, lp.n - 1)] for peak in _suffix_peaks(lp)]
    for _ in range(2):
        ok, a_s, j_s = _tail_limits(lp, s[m], ds[m], peaks, factor)
        durations = axis_brakes(np.repeat(s[m], cuts), np.repeat(ds[m], cuts),
                                np.full(m.size * cuts, math.inf), a_s.ravel(),
                                j_s.ravel())[0].sum(axis=1).reshape(m.size, cuts)
        durations = np.where(ok, durations, np.inf)
        rest = elapsed[m][:, None] + durations
        pick = np.unravel_index(int(np.argmin(rest)), rest.shape)
        if not np.isfinite(rest[pick]):
            break
        if best is None or rest[pick] < best[0]:
            best = (rest[pick], int(m[pick[0]]), float(a_s[pick]), float(j_s[pick]))
        # The second pass: each tail's peaks over the sigma it covers at most (its fastest).
        length = s[m] * np.min(durations, axis=1)
        keep = np.isfinite(length)
        m, length = m[keep], length[keep]
        if m.size == 0:
            break
        peaks = _window_peaks(lp, lp.knots[m], length)
    return None if best is None else best[1:]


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
