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
True jerk-limited time optima by nonlinear programming (CasADi + IPOPT; benchmark only).

Two references, both multiple shooting with piecewise-constant jerk as the
control, exact (cubic) integration over every interval, free final time,
per-axis |v|, |a|, |j| limits imposed at both ends and the midpoint of every
interval, all in constraint rows normalised by the limits (so IPOPT's
constraint tolerance is a relative one), solved by IPOPT with bound
relaxation off:

- **fixed path** (:func:`fixed_path`): re-time the geometric path of a plan.
  The path parameter is the plan's own time tau, so q(tau) and its
  derivatives are exact (the plan is piecewise polynomial: each piece is
  refitted here as a degree-6 polynomial in its normalised local time, the
  fit checked against ``Trajectory.sample``). The state is (tau', tau'')
  at the nodes of a fixed grid in tau that contains every piece boundary;
  the control is tau''' per interval, the interval durations are free. With
  q' = dq/dtau: v = q' tau', a = q'' tau'^2 + q' tau'', j = q''' tau'^3 +
  3 q'' tau' tau'' + q' tau'''. The plan is at rest at pick and place (and
  at any corner where it stops), so q' = 0 there and any re-timing is at
  rest at the same points: the kinks need no special case.
- **free geometry** (:func:`free_geometry`): the problem itself. A chain of
  phases segment 0, sphere 1, segment 1, ...: on a segment phase the point
  moves on the straight segment (1-D along e_k, the per-axis limits
  projected on e_k, which is exact for a 1-D motion along e_k); in the
  phase of waypoint m it is free but inside the sphere ||p - W_m|| <= r_m
  (r: the plan's effective blend radii, after clamping), entered and left
  on the segments at distance r_m from W_m. Each phase has its own free
  duration and a uniform grid. At rest with zero acceleration at pick and
  place. A corner of radius 0 is passed at rest with zero acceleration;
  a segment left with no straight part (tangent spheres) joins the two
  sphere phases directly.

Each solve is checked (IPOPT success), then the solution is resampled
densely (``VERIFY_PER_INTERVAL`` points per interval, the derivatives from
the exact polynomials) and by finite differences of positions on a uniform
time grid: peak |v|/vmax, |a|/amax, |j|/jmax per axis, geometry (on the
path; inside the spheres, on the segments), exact pick and place.
:func:`refine` doubles the grid (``GRIDS``) until T moves by less than
``CONVERGED`` (relative) and returns T per grid.

Command line: ``python bench/nlp.py --case zigzag-7`` (a case of the bench
suite, ``--list`` names them) or ``python bench/nlp.py config/examples/zigzag.yaml``;
``--mode`` picks the plan whose path is re-timed (default fast).
"""

import argparse
import os
import sys
import time

# One thread for MUMPS and BLAS (set before they load): on a shared 2-core machine their
# threads only contend, and made the solves many times slower.
for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from pickplace_ros.planner import plan  # noqa: E402
from pickplace_ros.planner.path import clean_path  # noqa: E402

#: Total number of intervals of the successive grids.
GRIDS = (400, 800, 1600, 3200)
#: Stop refining when T moved by less than this (relative) from the previous grid.
CONVERGED = 1e-3
#: Dense resampling for the checks: points per interval.
VERIFY_PER_INTERVAL = 16
#: A verified solution holds every limit to this (relative) and the geometry to GEOMETRY_TOL.
LIMIT_TOL = 1e-6
#: Geometry tolerance, relative to the path's size (largest segment length).
GEOMETRY_TOL = 1e-7
#: Finite differences: uniform time step (s) of the position samples.
FD_STEP = 1e-4
#: Polynomial degree of the pieces of a plan (degree 6 holds every mode's pieces).
DEGREE = 6

IPOPT = {
    # NLP_PRINT=5 in the environment shows IPOPT's iterations and timings.
    'ipopt.print_level': int(os.environ.get('NLP_PRINT', '0')),
    'print_time': bool(int(os.environ.get('NLP_PRINT', '0'))), 'ipopt.sb': 'yes',
    'ipopt.tol': 1e-10, 'ipopt.constr_viol_tol': 1e-10, 'ipopt.acceptable_iter': 0,
    'ipopt.bound_relax_factor': 0.0, 'ipopt.max_iter': 3000, 'ipopt.mu_strategy': 'adaptive',
    # The start is a feasible (fixed path) or nearly feasible (free geometry) plan with
    # bang-bang jerk: keep it where it is rather than pushing it into the interior.
    'ipopt.mu_init': 1e-4, 'ipopt.bound_push': 1e-6, 'ipopt.bound_frac': 1e-6,
}


class NLPError(RuntimeError):
    """An NLP that did not converge or a solution that failed its checks."""


def _solve(x, f, g, x0, lbx, ubx, lbg, ubg, what):
    """Solve min f(x) s.t. lbg <= g <= ubg, lbx <= x <= ubx with IPOPT; return (x*, stats)."""
    solver = ca.nlpsol('solver', 'ipopt', {'x': x, 'f': f, 'g': g}, IPOPT)
    t0 = time.perf_counter()
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    stats = {'status': stats['return_status'], 'success': bool(stats['success']),
             'iterations': int(stats['iter_count']), 'seconds': time.perf_counter() - t0}
    if not stats['success']:
        raise NLPError(f'{what}: IPOPT did not converge ({stats["status"]}, '
                       f'{stats["iterations"]} iterations)')
    return np.asarray(sol['x']).ravel(), stats


def _peaks(v, a, j, limits):
    """Return the largest |v|/vmax, |a|/amax, |j|/jmax over samples (K, D) and axes."""
    return (float(np.max(np.abs(v) / limits.velocity)),
            float(np.max(np.abs(a) / limits.acceleration)),
            float(np.max(np.abs(j) / limits.jerk)))


def _fd_check(times, pos, vel, acc, limits, jump=0.0):
    """
    Check analytic v, a against finite differences of positions on a uniform grid.

    times: (K,) uniform, s; pos, vel, acc: (K, D); jump: the largest position
    jump (m) at a junction of the solution's pieces, 0 where it has none.
    Returns a dict: fd_peaks (v, a over the limits, from central differences)
    and fd_dev (largest |FD - analytic| / limit, velocity and acceleration,
    less what the differences themselves may err by: with |jerk| <= J and
    step h, J h^2 / 6 in v and J h / 3 in a, and a jump d at a junction
    d / h in v and 2 d / h^2 in a; that is, 0 for an exact motion).
    """
    dt = times[1] - times[0]
    v_fd = (pos[2:] - pos[:-2]) / (2 * dt)
    a_fd = (pos[2:] - 2 * pos[1:-1] + pos[:-2]) / dt ** 2
    jerk = np.asarray(limits.jerk, float)
    v_err = jerk * dt ** 2 / 6.0 + jump / dt
    a_err = jerk * dt / 3.0 + 2.0 * jump / dt ** 2
    return {
        'fd_peaks': (float(np.max(np.abs(v_fd) / limits.velocity)),
                     float(np.max(np.abs(a_fd) / limits.acceleration))),
        'fd_dev': (float(np.max((np.abs(v_fd - vel[1:-1]) - v_err) / limits.velocity)),
                   float(np.max((np.abs(a_fd - acc[1:-1]) - a_err) / limits.acceleration))),
    }


def _cubic(t, p, v, a, j):
    """
    Return (p, v, a) after time t (s) at the constant jerk j from (p, v, a).

    numpy arrays or CasADi expressions of broadcasting shapes: every
    interval of the shooting grids, the fixed path's path parameter as well.
    """
    return (p + v * t + a * t ** 2 / 2 + j * t ** 3 / 6, v + a * t + j * t ** 2 / 2, a + j * t)


def _position_defect(duration, p, v, a, j):
    """
    Return the largest shooting defect of one phase's positions, m.

    duration: the phase's T (s); p, v, a: its nodes (n+1, D); j: (n, D).
    The defect of interval k: |p[k+1] - the cubic of node k at its end|.
    """
    ends = _cubic(duration / len(j), p[:-1], v[:-1], a[:-1], j)[0]
    return float(np.max(np.abs(p[1:] - ends)))


def _require(cond, what):
    if not cond:
        raise NLPError(what)


# --------------------------------------------------------------------------- fixed path


class _Pieces:
    """
    A plan's pieces as polynomials in normalised local time.

    t0, dur: (P,) start (s) and duration (s) of each piece of nonzero length;
    coeffs: (P, DEGREE + 1, D), q = sum_k coeffs[k] u^k with u = (tau - t0) / dur.
    """

    def __init__(self, traj):
        bounds = np.asarray(traj.piece_boundaries, float)
        # Pieces of rounding dust (1e-17 s) are dropped: sampling cannot even land in them.
        keep = np.diff(bounds) > 1e-9 * max(traj.duration, 1e-9)
        self.t0 = bounds[:-1][keep]
        self.dur = np.diff(bounds)[keep]
        # The plan's own coefficients (local time tau - t0, degree <= 6), normalised to u.
        raw = np.asarray(traj.coefficients(), float)[keep]
        _require(raw.shape[1] == DEGREE + 1, f'pieces of {raw.shape[1]} coefficients')
        powers = self.dur[:, None] ** np.arange(DEGREE + 1)[None, :]
        self.coeffs = raw * powers[:, :, None]
        check = np.linspace(0.05, 0.95, 7)
        fit = self.evaluate(np.repeat(np.arange(len(self.t0)), check.size),
                            np.tile(check, len(self.t0)))
        true = traj.sample((self.t0[:, None] + self.dur[:, None] * check).ravel())
        for order in range(4):
            scale = max(1.0, float(np.max(np.abs(true[order]))))
            _require(np.max(np.abs(fit[order] - true[order])) <= 1e-9 * scale,
                     'the pieces disagree with Trajectory.sample '
                     f'(derivative {order} off by {np.max(np.abs(fit[order] - true[order])):.2e})')

    def evaluate(self, piece, u):
        """Return (q, q', q'', q''') (K, D) at normalised local times u (K,) of pieces (K,)."""
        c = self.coeffs[piece]
        out = []
        for order in range(4):
            acc = np.zeros((len(u), c.shape[2]))
            for k in range(DEGREE, order - 1, -1):
                factor = np.prod(np.arange(k - order + 1, k + 1)) if order else 1.0
                acc = acc * u[:, None] + factor * c[:, k]
            out.append(acc / self.dur[piece][:, None] ** order)
        return out


def _poly_sym(coeffs, dur, u, order):
    """Symbolic derivative `order` (wrt tau) of polynomials coeffs (N, DEGREE+1) at u (N SX)."""
    acc = ca.DM.zeros(u.shape)
    for k in range(DEGREE, order - 1, -1):
        factor = float(np.prod(np.arange(k - order + 1, k + 1))) if order else 1.0
        acc = acc * u + ca.DM(factor * coeffs[:, k])
    return acc / ca.DM(dur ** order)


def _fixed_grid(pieces, total):
    """Return (s (N+1,), piece index of each interval (N,)) with about `total` intervals."""
    span = pieces.t0[-1] + pieces.dur[-1] - pieces.t0[0]
    counts = np.maximum(1, np.round(total * pieces.dur / span)).astype(int)
    s = [pieces.t0[0]]
    which = []
    for i, (t0, d, n) in enumerate(zip(pieces.t0, pieces.dur, counts)):
        s.extend((t0 + d * np.arange(1, n + 1) / n).tolist())
        which.extend([i] * n)
    return np.array(s), np.array(which)


class FixedPathSolution:
    """
    A re-timing tau(t) of a plan's path, on a grid of N intervals.

    duration (s); s: (N+1,) grid in tau; h, u: (N,) interval durations (s)
    and tau''' (1/s^2); sd, sdd: (N+1,) tau' and tau'' (1/s); stats: IPOPT's.
    """

    def __init__(self, traj, pieces, s, which, h, u, sd, sdd, stats):
        self.traj, self.pieces, self.s, self.which = traj, pieces, s, which
        self.h, self.u, self.sd, self.sdd, self.stats = h, u, sd, sdd, stats
        self.duration = float(np.sum(h))
        self.intervals = len(h)

    def sample_intervals(self, per_interval):
        """Return (t, position, v, a, j) (K,), (K, D) sampled inside every interval."""
        theta = (np.arange(per_interval) + 0.5) / per_interval
        k = np.repeat(np.arange(len(self.h)), per_interval)
        tl = np.tile(theta, len(self.h)) * self.h[k]
        return (np.concatenate(([0.0], np.cumsum(self.h)))[k] + tl,) + self._at(k, tl)

    def _at(self, k, tl):
        """Return (q, v, a, j) (K, D) at local times tl (K,) of intervals k (K,)."""
        sd0, sdd0, u = self.sd[k], self.sdd[k], self.u[k]
        tau, tau_d, tau_dd = _cubic(tl, self.s[k], sd0, sdd0, u)
        piece = self.which[k]
        uu = (tau - self.pieces.t0[piece]) / self.pieces.dur[piece]
        q, q1, q2, q3 = self.pieces.evaluate(piece, uu)
        v = q1 * tau_d[:, None]
        a = q2 * tau_d[:, None] ** 2 + q1 * tau_dd[:, None]
        j = q3 * tau_d[:, None] ** 3 + 3 * q2 * (tau_d * tau_dd)[:, None] + q1 * u[:, None]
        self._last_tau = tau
        return q, v, a, j

    def sample(self, t):
        """Return (q, v, a, j) (K, D) at times t (K,) in [0, duration]."""
        starts = np.concatenate(([0.0], np.cumsum(self.h)))
        k = np.clip(np.searchsorted(starts, t, side='right') - 1, 0, len(self.h) - 1)
        return self._at(k, np.clip(t - starts[k], 0.0, self.h[k]))

    def peaks(self):
        """Return the peak |v|/vmax, |a|/amax, |j|/jmax over the dense samples."""
        return _peaks(*self.sample_intervals(VERIFY_PER_INTERVAL)[2:], self.traj.limits)

    def stretched(self, lam):
        """Return this re-timing slowed down uniformly by the factor lam >= 1."""
        return FixedPathSolution(self.traj, self.pieces, self.s, self.which, self.h * lam,
                                 self.u / lam ** 3, self.sd / lam, self.sdd / lam ** 2,
                                 self.stats)

    def verify(self):
        """Check limits, path, monotonicity, rest, finite differences; return a dict of figures."""
        limits = self.traj.limits
        _, q, v, a, j = self.sample_intervals(VERIFY_PER_INTERVAL)
        tau = self._last_tau
        k = np.repeat(np.arange(len(self.h)), VERIFY_PER_INTERVAL)
        peaks = _peaks(v, a, j, limits)
        size = float(np.max(np.linalg.norm(np.diff(self.traj.waypoints, axis=0), axis=1)))
        # On the path: the position from the fitted pieces at tau equals the plan's own.
        path_dev = float(np.max(np.linalg.norm(q - self.traj.sample(tau)[0], axis=1)))
        inside = float(np.max(np.maximum(self.s[k] - tau, tau - self.s[k + 1])))
        q_end = self.sample(np.array([0.0, self.duration]))
        rest = float(np.max(np.abs(np.concatenate(q_end[1:3]))))
        ends = float(np.max(np.abs(q_end[0] - self.traj.waypoints[[0, -1]])))
        times = np.arange(0.0, self.duration, FD_STEP)
        fd = _fd_check(times, *self.sample(times)[:3], limits)
        out = {'peaks': peaks, 'path_dev': path_dev, 'monotone_dev': inside, 'rest': rest,
               'ends': ends, **fd}
        _require(max(peaks) <= 1.0 + LIMIT_TOL, f'fixed path: limits exceeded {peaks}')
        _require(path_dev <= GEOMETRY_TOL * size, f'fixed path: off the path by {path_dev:.2e}')
        _require(inside <= 1e-9 * self.traj.duration, f'fixed path: tau leaves its interval '
                 f'by {inside:.2e} s')
        _require(rest <= 1e-9 and ends <= GEOMETRY_TOL * size,
                 f'fixed path: not at rest at pick and place ({rest:.2e}, {ends:.2e})')
        _require(max(fd['fd_dev']) <= 1e-3, f'fixed path: finite differences disagree {fd}')
        return out


def fixed_path(traj, total=GRIDS[0], warm=None):
    """
    Return the time-optimal re-timing of traj's path (FixedPathSolution), grid of ~total intervals.

    traj: a Trajectory of any mode (piecewise polynomial, at rest at both
    ends). warm: a FixedPathSolution whose grid this one halves (every
    interval split in two in tau) and which it starts from; else the plan's
    own timing, tau = t, a feasible start.
    """
    pieces = _Pieces(traj)
    if warm is None:
        s, which = _fixed_grid(pieces, total)
    else:
        s, which, x0 = _split(warm, np.ones(len(warm.h), dtype=bool))
    n = len(which)
    ds = np.diff(s)
    limits = traj.limits
    dim = traj.dimension
    # Variables: w (h = ds * w), u = tau''', sd = tau', sdd = tau''.
    w = ca.SX.sym('w', n)
    u = ca.SX.sym('u', n)
    sd = ca.SX.sym('sd', n + 1)
    sdd = ca.SX.sym('sdd', n + 1)
    h = ca.DM(ds) * w
    sd0, sd1, sdd0, sdd1 = sd[:-1], sd[1:], sdd[:-1], sdd[1:]
    g = [w * (sd0 + sdd0 * h / 2 + u * h ** 2 / 6) - 1.0,
         sd0 + sdd0 * h + u * h ** 2 / 2 - sd1,
         sdd0 + u * h - sdd1]
    lb = [np.zeros(n)] * 3
    ub = [np.zeros(n)] * 3
    u_start = (s[:-1] - pieces.t0[which]) / pieces.dur[which]
    u_end = (s[1:] - pieces.t0[which]) / pieces.dur[which]
    d_start = pieces.evaluate(which, u_start)
    d_end = pieces.evaluate(which, u_end)
    # Midpoint in time of each interval.
    hm = h / 2
    taum, sdm, sddm = _cubic(hm, ca.DM(s[:-1]), sd0, sdd0, u)
    um = (taum - ca.DM(pieces.t0[which])) / ca.DM(pieces.dur[which])
    g.append(sdm)
    lb.append(np.zeros(n))
    ub.append(np.full(n, np.inf))
    for i in range(dim):
        vi, ai, ji = (float(x[i]) for x in (limits.velocity, limits.acceleration, limits.jerk))
        c = pieces.coeffs[which, :, i]
        dur = pieces.dur[which]
        m1, m2, m3 = (_poly_sym(c, dur, um, order) for order in (1, 2, 3))
        rows = []
        for q1, q2, q3, x, xx, jerk in (
                (ca.DM(d_start[1][:, i]), ca.DM(d_start[2][:, i]), ca.DM(d_start[3][:, i]),
                 sd0, sdd0, True),
                (m1, m2, m3, sdm, sddm, True),
                (ca.DM(d_end[1][:, i]), ca.DM(d_end[2][:, i]), ca.DM(d_end[3][:, i]),
                 sd1, sdd1, False)):
            if jerk:
                rows += [q1 * x / vi, (q2 * x ** 2 + q1 * xx) / ai]
            rows.append((q3 * x ** 3 + 3 * q2 * x * xx + q1 * u) / ji)
        for row in rows:
            g.append(row)
            lb.append(-np.ones(n))
            ub.append(np.ones(n))
    x = ca.vertcat(w, u, sd, sdd)
    if warm is None:
        x0 = np.concatenate((np.ones(n), np.zeros(n), np.ones(n + 1), np.zeros(n + 1)))
    lbx = np.concatenate((np.zeros(n), np.full(n, -np.inf), np.zeros(n + 1),
                          np.full(n + 1, -np.inf)))
    ubx = np.full(4 * n + 2, np.inf)
    xs, stats = _solve(x, ca.sum1(h), ca.vertcat(*g), x0, lbx, ubx, np.concatenate(lb),
                       np.concatenate(ub), f'fixed path ({n} intervals)')
    wv, uv, sdv, sddv = np.split(xs, [n, 2 * n, 3 * n + 1])
    return FixedPathSolution(traj, pieces, s, which, ds * wv, uv, sdv, sddv, stats)


def _split(sol, mask):
    """Return (s, which, x0): sol's grid with the masked intervals halved in tau, warm start."""
    reps = np.where(mask, 2, 1)
    which = np.repeat(sol.which, reps)
    # New node list: every old node, plus the midpoint (in tau) of each split interval.
    first = np.concatenate(([0], np.cumsum(reps)))  # index of old node k in the new list
    m = first[-1]
    s = np.empty(m + 1)
    sd = np.empty(m + 1)
    sdd = np.empty(m + 1)
    s[first] = sol.s
    sd[first] = sol.sd
    sdd[first] = sol.sdd
    mid = first[:-1][mask] + 1
    s[mid] = 0.5 * (sol.s[:-1] + sol.s[1:])[mask]
    sd[mid] = 0.5 * (sol.sd[:-1] + sol.sd[1:])[mask]
    sdd[mid] = 0.5 * (sol.sdd[:-1] + sol.sdd[1:])[mask]
    w = np.repeat(sol.h / np.diff(sol.s), reps)
    u = np.repeat(sol.u, reps)
    return s, which, np.concatenate((w, u, sd, sdd))


# --------------------------------------------------------------------------- free geometry


class _Phase:
    """
    One phase of the free-geometry chain.

    kind: 'segment' (index k: segment k, 1-D coordinate sigma from W_k along
    e_k, scaled by the track limits) or 'sphere' (index m: waypoint m, D-D,
    position W_m + r_m xi). n: intervals; t_guess: (t_start, t_end) in the
    plan used as the warm start.
    """

    def __init__(self, kind, index, t_guess):
        self.kind, self.index, self.t_guess = kind, index, t_guess
        self.n = 0


class FreeGeometrySolution:
    """
    The time-optimal motion of the free-geometry problem.

    duration (s); phases: list of (_Phase, T (s), p, v, a (n+1, D), jerk (n, D)).
    """

    def __init__(self, problem, phases, stats):
        self.problem, self.phases, self.stats = problem, phases, stats
        self.duration = float(sum(item[1] for item in phases))
        self.intervals = int(sum(len(item[5]) for item in phases))

    def sample_intervals(self, per_interval):
        """Return (t, p, v, a, j, phase number) inside every interval of every phase."""
        out = [[] for _ in range(6)]
        start = 0.0
        theta = (np.arange(per_interval) + 0.5) / per_interval
        for number, (_, T, p, v, a, j) in enumerate(self.phases):
            n = len(j)
            h = T / n
            k = np.repeat(np.arange(n), per_interval)
            tl = np.tile(theta, n)[:, None] * h
            out[0].append(start + k * h + tl[:, 0])
            for into, x in zip(out[1:4], _cubic(tl, p[k], v[k], a[k], j[k])):
                into.append(x)
            out[4].append(j[k])
            out[5].append(np.full(len(k), number))
            start += T
        return tuple(np.concatenate(x) for x in out)

    def sample(self, t):
        """Return (p, v, a) (K, D) at times t (K,) in [0, duration]."""
        starts = np.cumsum([0.0] + [item[1] for item in self.phases])
        number = np.clip(np.searchsorted(starts, t, side='right') - 1, 0, len(self.phases) - 1)
        out = [np.zeros((len(t), self.problem.dim)) for _ in range(3)]
        for i, (_, T, p, v, a, j) in enumerate(self.phases):
            sel = number == i
            n = len(j)
            h = T / n
            tt = np.clip(t[sel] - starts[i], 0.0, T)
            k = np.clip((tt / h).astype(int), 0, n - 1)
            tl = (tt - k * h)[:, None]
            for into, x in zip(out, _cubic(tl, p[k], v[k], a[k], j[k])):
                into[sel] = x
        return out

    def peaks(self):
        """Return the peak |v|/vmax, |a|/amax, |j|/jmax over the dense samples."""
        return _peaks(*self.sample_intervals(VERIFY_PER_INTERVAL)[2:5], self.problem.limits)

    def stretched(self, lam):
        """Return this motion slowed down uniformly by the factor lam >= 1 (same geometry)."""
        phases = [(ph, T * lam, p, v / lam, a / lam ** 2, j / lam ** 3)
                  for ph, T, p, v, a, j in self.phases]
        return FreeGeometrySolution(self.problem, phases, self.stats)

    def verify(self):
        """Check limits, geometry, rest, junctions, finite differences; return a dict."""
        pb = self.problem
        _, p, v, a, j, number = self.sample_intervals(VERIFY_PER_INTERVAL)
        peaks = _peaks(v, a, j, pb.limits)
        geo = 0.0
        for i, (phase, *_rest) in enumerate(self.phases):
            sel = number == i
            if phase.kind == 'sphere':
                m = phase.index
                dist = np.linalg.norm(p[sel] - pb.points[m], axis=1) - pb.radii[m]
                geo = max(geo, float(np.max(dist)))
            else:
                k = phase.index
                rel = p[sel] - pb.points[k]
                along = rel @ pb.dirs[k]
                off = np.linalg.norm(rel - along[:, None] * pb.dirs[k], axis=1)
                geo = max(geo, float(np.max(off)), float(np.max(-along)),
                          float(np.max(along - pb.lengths[k])))
        # Junctions: the state is continuous from phase to phase (nodes, exact cubic ends).
        jump = 0.0
        # Position defects of the shooting inside phases (what the finite differences see).
        p_jump = max(_position_defect(*phase[1:]) for phase in self.phases)
        pairs = zip(self.phases[:-1], self.phases[1:])
        for (_, T0, p0, v0, a0, j0), (_, _, p1, v1, a1, _) in pairs:
            pe, ve, ae = _cubic(T0 / len(j0), p0[-2], v0[-2], a0[-2], j0[-1])
            p_jump = max(p_jump, float(np.max(np.abs(pe - p1[0]))))
            jump = max(jump, p_jump,
                       float(np.max(np.abs(ve - v1[0]) / pb.limits.velocity)),
                       float(np.max(np.abs(ae - a1[0]) / pb.limits.acceleration)))
        ends = self.sample(np.array([0.0, self.duration]))
        rest = float(np.max(np.abs(np.concatenate(ends[1:]))))
        place = float(np.max(np.abs(ends[0] - pb.points[[0, -1]])))
        times = np.arange(0.0, self.duration, FD_STEP)
        fd = _fd_check(times, *self.sample(times), pb.limits, p_jump)
        out = {'peaks': peaks, 'geometry': geo, 'junction': jump, 'rest': rest, 'ends': place,
               **fd}
        size = float(np.max(pb.lengths))
        _require(max(peaks) <= 1.0 + LIMIT_TOL, f'free geometry: limits exceeded {peaks}')
        _require(geo <= GEOMETRY_TOL * size, f'free geometry: outside by {geo:.2e}')
        _require(jump <= 1e-7, f'free geometry: junction jump {jump:.2e}')
        _require(rest <= 1e-9 and place <= GEOMETRY_TOL * size,
                 f'free geometry: not at rest at pick and place ({rest:.2e}, {place:.2e})')
        _require(max(fd['fd_dev']) <= 1e-3, f'free geometry: finite differences disagree {fd}')
        return out


class FreeGeometryProblem:
    """
    The free-geometry problem of a plan: its cleaned waypoints, effective radii and limits.

    traj: the Trajectory whose waypoints (cleaned) and limits define the
    problem and whose motion is the warm start; radii: (M,) the effective
    radius per cleaned waypoint.
    """

    def __init__(self, traj, radii):
        self.traj = traj
        self.points = traj.waypoints
        self.dim = traj.dimension
        self.radii = np.asarray(radii, float)
        delta = np.diff(self.points, axis=0)
        self.lengths = np.linalg.norm(delta, axis=1)
        self.dirs = delta / self.lengths[:, None]
        self.limits = traj.limits
        lim = self.limits
        with np.errstate(divide='ignore'):
            self.track = [tuple(float(np.min(x / np.abs(e))) for x in
                                (lim.velocity, lim.acceleration, lim.jerk)) for e in self.dirs]
        self.phases = self._phases()

    def _phases(self):
        """Return the chain of _Phase, with warm-start time windows from the plan."""
        traj = self.traj
        times = np.unique(traj.dense_times(64))
        pos = traj.sample(times)[0]
        m_last = len(self.points) - 1
        phases = []
        t_prev = 0.0
        for k in range(m_last):
            m = k + 1
            # Time the plan enters the sphere of W_m (after the previous window).
            if m < m_last and self.radii[m] > 0.0:
                dist = np.linalg.norm(pos - self.points[m], axis=1)
                after = times >= t_prev
                idx_in = np.flatnonzero(after & (dist <= self.radii[m]))
                t_in = times[idx_in[0]] if idx_in.size else t_prev
                later = np.flatnonzero((times > t_in) & (dist >= self.radii[m]))
                t_out = times[later[0]] if later.size else t_in
            elif m < m_last:
                idx = np.flatnonzero((times >= t_prev))
                dist = np.linalg.norm(pos[idx] - self.points[m], axis=1)
                t_in = t_out = times[idx[np.argmin(dist)]]
            else:
                t_in = t_out = traj.duration
            free = self.lengths[k] - self.radii[k] - (self.radii[m] if m < m_last else 0.0)
            if free > 1e-9 * self.lengths[k]:
                phases.append(_Phase('segment', k, (t_prev, t_in)))
            if m < m_last and self.radii[m] > 0.0:
                phases.append(_Phase('sphere', m, (t_in, t_out)))
            t_prev = t_out
        return phases


def _phase_counts(problem, total):
    """Return the intervals per phase, in proportion to the plan's time in it."""
    spans = np.array([max(ph.t_guess[1] - ph.t_guess[0], 0.0) for ph in problem.phases])
    spans = np.maximum(spans, 1e-3 * problem.traj.duration)
    return np.maximum(4, np.round(total * spans / spans.sum())).astype(int)


def free_geometry(problem, total=GRIDS[0], warm=None):
    """
    Return the free-geometry optimum (FreeGeometrySolution) on ~total intervals.

    problem: FreeGeometryProblem. warm: a FreeGeometrySolution on the grid
    this one halves (every interval split in two), else the plan's motion.
    """
    lim = problem.limits
    dim = problem.dim
    if warm is not None:
        counts = [2 * len(item[5]) for item in warm.phases]
    else:
        counts = _phase_counts(problem, total)
    xs, x0, lbx, ubx = [], [], [], []
    g, lbg, ubg = [], [], []
    syms = []

    def var(name, shape, lo, hi, guess):
        sym = ca.SX.sym(name, *shape)
        xs.append(ca.vec(sym))
        lbx.append(np.broadcast_to(lo, shape).ravel(order='F'))
        ubx.append(np.broadcast_to(hi, shape).ravel(order='F'))
        x0.append(np.asarray(guess, float).reshape(shape).ravel(order='F'))
        return sym

    def rows(expr, lo, hi):
        g.append(ca.vec(expr))
        size = expr.numel()
        lbg.append(np.broadcast_to(lo, (size,)).astype(float))
        ubg.append(np.broadcast_to(hi, (size,)).astype(float))

    kinds = [phase.kind for phase in problem.phases]
    for number, (phase, n) in enumerate(zip(problem.phases, counts)):
        phase.n = int(n)
        guess = _phase_guess(problem, phase, n, warm, number)
        # One duration variable per interval, all equal (rows below): a single T per phase
        # would couple every row of the phase and fill the KKT factorisation in.
        H = var(f'H{number}', (1, n), 0.0, np.inf, np.full((1, n), guess['T'] / n))
        rows((H[:, 1:] - H[:, :-1]) * (n / guess['T']), 0.0, 0.0)
        T = ca.sum2(H)
        dd = 1 if phase.kind == 'segment' else dim
        h = ca.repmat(H, dd, 1)
        if phase.kind == 'segment':
            k = phase.index
            vt, at, jt = problem.track[k]
            L = problem.lengths[k]
            scale = np.array([L, vt, at, jt])
            lo_pos = np.zeros(n + 1)
            hi_pos = np.ones(n + 1)
            start = problem.radii[k] / L
            end = 1.0 - (problem.radii[k + 1] / L if k + 1 < len(problem.points) - 1 else 0.0)
            lo_pos[0] = hi_pos[0] = start
            lo_pos[-1] = hi_pos[-1] = end
            ones = np.ones((1, n + 1))
            P = var(f'P{number}', (1, n + 1), lo_pos[None], hi_pos[None], guess['p'] / L)
            V = var(f'V{number}', (1, n + 1), -ones, ones, guess['v'] / vt)
            A = var(f'A{number}', (1, n + 1), -ones, ones, guess['a'] / at)
            U = var(f'U{number}', (1, n), -1.0, 1.0, guess['j'] / jt)
        else:
            m = phase.index
            r = problem.radii[m]
            scale = None
            vlim = np.tile(lim.velocity[:, None], (1, n + 1))
            alim = np.tile(lim.acceleration[:, None], (1, n + 1))
            P = var(f'P{number}', (dim, n + 1), -1.0, 1.0,
                    (guess['p'] - problem.points[m][:, None]) / r)
            V = var(f'V{number}', (dim, n + 1), -1.0, 1.0, guess['v'] / vlim)
            A = var(f'A{number}', (dim, n + 1), -1.0, 1.0, guess['a'] / alim)
            U = var(f'U{number}', (dim, n), -1.0, 1.0,
                    guess['j'] / np.tile(lim.jerk[:, None], (1, n)))
        # Physical quantities (columns are nodes / intervals).
        if phase.kind == 'segment':
            ps, vs, as_, js = P * scale[0], V * scale[1], A * scale[2], U * scale[3]
        else:
            ps = P * r
            vs = V * ca.repmat(ca.DM(lim.velocity), 1, n + 1)
            as_ = A * ca.repmat(ca.DM(lim.acceleration), 1, n + 1)
            js = U * ca.repmat(ca.DM(lim.jerk), 1, n)
        p0, v0, a0 = ps[:, :-1], vs[:, :-1], as_[:, :-1]
        pe, ve, ae = _cubic(h, p0, v0, a0, js)
        # Rows normalised by the scales: position by the segment's length or the radius.
        if phase.kind == 'segment':
            pscale, vscale, ascale = scale[0], scale[1], scale[2]
        else:
            pscale = r
            vscale = ca.repmat(ca.DM(lim.velocity), 1, n)
            ascale = ca.repmat(ca.DM(lim.acceleration), 1, n)
        rows((pe - ps[:, 1:]) / pscale, 0.0, 0.0)
        rows((ve - vs[:, 1:]) / vscale, 0.0, 0.0)
        rows((ae - as_[:, 1:]) / ascale, 0.0, 0.0)
        hm = h / 2
        pm, vm, _ = _cubic(hm, p0, v0, a0, js)
        rows(vm / vscale, -1.0, 1.0)
        if phase.kind == 'segment':
            rows(pm / pscale, 0.0, 1.0)
        else:
            # An end node joined to a segment is pinned by the junction rows to a point at
            # distance r: its sphere row would be active and a combination of those rows,
            # a degenerate constraint whose multipliers IPOPT drove to 1e19 (long-s1).
            first = 1 if number > 0 and kinds[number - 1] == 'segment' else 0
            last = n if number + 1 < len(kinds) and kinds[number + 1] == 'segment' else n + 1
            rows(ca.sum1(P[:, first:last] ** 2), -np.inf, 1.0)
            rows(ca.sum1((pm / r) ** 2), -np.inf, 1.0)
        syms.append((phase, T, P, V, A, U, ps, vs, as_, js))
    _link_phases(problem, syms, rows)
    x = ca.vertcat(*xs)
    f = ca.sum1(ca.vertcat(*[item[1] for item in syms]))
    sol, stats = _solve(x, f, ca.vertcat(*g), np.concatenate(x0), np.concatenate(lbx),
                        np.concatenate(ubx), np.concatenate(lbg), np.concatenate(ubg),
                        f'free geometry ({int(np.sum(counts))} intervals)')
    return FreeGeometrySolution(problem, _unpack(problem, syms, x, sol), stats)


def _physical(problem, phase, ps, vs, as_, js):
    """Return (p, v, a) (n+1, D) and j (n, D) in the axes' units from a phase's values."""
    if phase.kind == 'segment':
        k = phase.index
        e = problem.dirs[k]
        p = problem.points[k] + ps.T * e
        return p, vs.T * e, as_.T * e, js.T * e
    m = phase.index
    return problem.points[m] + ps.T, vs.T, as_.T, js.T


def _unpack(problem, syms, x, sol):
    """Evaluate every phase's physical values at the solution sol; return the phase list."""
    out = []
    for phase, T, P, V, A, U, ps, vs, as_, js in syms:
        fn = ca.Function('f', [x], [T, ps, vs, as_, js])
        Tv, pv, vv, av, jv = (np.asarray(y) for y in fn(sol))
        out.append((phase, float(Tv.ravel()[0])) + _physical(problem, phase, pv, vv, av, jv))
    return out


def _link_phases(problem, syms, rows):
    """Add the rows joining each phase's end state to the next phase's start state."""
    for i in range(len(syms) + 1):
        prev = syms[i - 1] if i > 0 else None
        nxt = syms[i] if i < len(syms) else None
        if prev is None:
            # Pick: at rest with zero acceleration.
            rows(nxt[3][:, 0], 0.0, 0.0)
            rows(nxt[4][:, 0], 0.0, 0.0)
            continue
        phase, T, P, V, A, U, ps, vs, as_, js = prev
        pe = ps[:, -1]
        ve = vs[:, -1]
        ae = as_[:, -1]
        end = _world(problem, phase, pe, ve, ae)
        if nxt is None:
            rows(V[:, -1], 0.0, 0.0)
            rows(A[:, -1], 0.0, 0.0)
            continue
        start = _world(problem, nxt[0], nxt[6][:, 0], nxt[7][:, 0], nxt[8][:, 0])
        size = max(float(np.max(problem.lengths)), 1e-9)
        rows((end[0] - start[0]) / size, 0.0, 0.0)
        rows((end[1] - start[1]) / ca.DM(problem.limits.velocity), 0.0, 0.0)
        rows((end[2] - start[2]) / ca.DM(problem.limits.acceleration), 0.0, 0.0)


def _world(problem, phase, p, v, a):
    """Return (p, v, a) as D-vectors in the axes' units from a phase's node values."""
    if phase.kind == 'segment':
        k = phase.index
        e = ca.DM(problem.dirs[k])
        return ca.DM(problem.points[k]) + p * e, v * e, a * e
    return ca.DM(problem.points[phase.index]) + p, v, a


def _phase_guess(problem, phase, n, warm, number):
    """Return the warm start of a phase: dict T, p, v, a (nodes) and j (intervals), scaled."""
    if warm is not None:
        _, T, p, v, a, j = warm.phases[number]
        h = T / len(j)
        pm = p[:-1] + v[:-1] * h / 2 + a[:-1] * h ** 2 / 8 + j * h ** 3 / 48
        vm = v[:-1] + a[:-1] * h / 2 + j * h ** 2 / 8
        am = a[:-1] + j * h / 2

        def mix(nodes, mids):
            out = np.empty((2 * len(mids) + 1, nodes.shape[1]))
            out[0::2] = nodes
            out[1::2] = mids
            return out

        pp, vv, aa, jj = mix(p, pm), mix(v, vm), mix(a, am), np.repeat(j, 2, axis=0)
    else:
        t0, t1 = phase.t_guess
        T = max(t1 - t0, 1e-6)
        t = np.linspace(t0, t1, n + 1)
        pp, vv, aa, _ = problem.traj.sample(t)
        jj = np.diff(aa, axis=0) / (T / n)
    if phase.kind == 'segment':
        e = problem.dirs[phase.index]
        return {'T': T, 'p': ((pp - problem.points[phase.index]) @ e)[None],
                'v': (vv @ e)[None], 'a': (aa @ e)[None], 'j': (jj @ e)[None]}
    return {'T': T, 'p': pp.T, 'v': vv.T, 'a': aa.T, 'j': jj.T}


# --------------------------------------------------------------------------- refinement


def effective_radii(waypoints, blend_radii, traj):
    """Return (M,) the effective blend radius at each of traj's (cleaned) waypoints."""
    clean = clean_path(waypoints, blend_radii, traj.limits)
    _require(np.allclose(clean.points, traj.waypoints),
             "the plan's waypoints differ from the cleaned input")
    return np.asarray(clean.eps_in, float)


def refine(solve, grids=GRIDS, progress=None):
    """
    Solve on successive grids until T moves by less than CONVERGED; return the result dict.

    solve(total, warm) -> solution with .duration, .verify(), .stats. Keys:
    duration (s, finest grid), grids [(intervals, T s, IPOPT iterations,
    solve s)], converged (bool), checks (verify() of the finest), solution.
    """
    out = {'grids': [], 'converged': False}
    warm = None
    for total in grids:
        sol = solve(total, warm)
        n = sol.intervals
        out['grids'].append((n, sol.duration, sol.stats['iterations'], sol.stats['seconds']))
        if progress:
            progress(f'    {n:5d} intervals: T = {sol.duration:.5f} s '
                     f'({sol.stats["iterations"]} it, {sol.stats["seconds"]:.1f} s)')
        warm = sol
        if len(out['grids']) >= 2:
            prev = out['grids'][-2][1]
            if abs(sol.duration - prev) <= CONVERGED * sol.duration:
                out['converged'] = True
                break
    # The limits hold at the ends and midpoints of the intervals; between them a peak can
    # pass a limit by ~1e-6. Slowing the solution down uniformly by the smallest factor that
    # brings every dense-sample peak within its limit gives a motion that is verified
    # everywhere it is sampled; its T is the reference (an upper bound of the optimum).
    out['raw_duration'] = warm.duration
    pv, pa, pj = warm.peaks()
    lam = max(1.0, pv, np.sqrt(pa), np.cbrt(pj))
    _require(lam <= 1.0 + 1e-2, f'the limits are exceeded by {lam - 1:.1e} between the nodes')
    if lam > 1.0:
        warm = warm.stretched(lam * (1.0 + 1e-12))
    out['stretch'] = lam
    out['checks'] = warm.verify()
    out['duration'] = warm.duration
    out['solution'] = warm
    return out


def references(waypoints, blend_radii, limits, mode='fast', grids=GRIDS, which=('fixed', 'free'),
               progress=None):
    """
    Return {'plan': Trajectory, 'fixed': refine result, 'free': refine result}.

    The fixed-path optimum re-times the path of plan(..., mode); the
    free-geometry optimum uses the same plan's cleaned waypoints and
    effective radii (and the plan only as a warm start).
    """
    traj = plan(waypoints, blend_radii, limits, mode)
    out = {'plan': traj}
    if 'fixed' in which:
        if progress:
            progress(f'  fixed path of {mode} ({traj.duration:.4f} s)')
        out['fixed'] = refine(lambda total, warm: fixed_path(traj, total, warm), grids, progress)
    if 'free' in which:
        base = traj if mode == 'fast' else plan(waypoints, blend_radii, limits, 'fast')
        problem = FreeGeometryProblem(base, effective_radii(waypoints, blend_radii, base))
        if progress:
            progress(f'  free geometry ({len(problem.phases)} phases)')
        out['free'] = refine(lambda total, warm: free_geometry(problem, total, warm), grids,
                             progress)
    return out


def _cases():
    """Return the bench suite as {name: (waypoints, radii, Limits)}."""
    import motion

    return {name: (pts, radii, limits) for _, name, pts, radii, limits in motion.suite()}


def main(argv=None):
    """Print T of the fixed-path and free-geometry optima for a case or a YAML file."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('problem', nargs='?', help='a YAML problem file (as pickplace_plan)')
    parser.add_argument('--case', help='a case of the bench suite (see --list)')
    parser.add_argument('--list', action='store_true', help='list the suite cases')
    parser.add_argument('--mode', default='fast', help='plan whose path is re-timed')
    parser.add_argument('--which', default='fixed,free', help='fixed, free or both')
    parser.add_argument('--grids', default=','.join(map(str, GRIDS)),
                        help='intervals of the successive grids')
    args = parser.parse_args(argv)
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    if args.list:
        print('\n'.join(_cases()))
        return 0
    if args.case:
        pts, radii, limits = _cases()[args.case]
    elif args.problem:
        from pickplace_ros.cli import load_problem
        pts, radii, limits = load_problem(args.problem)
    else:
        parser.error('give a YAML file or --case')
    grids = tuple(int(x) for x in args.grids.split(','))
    t0 = time.perf_counter()
    out = references(pts, radii, limits, args.mode, grids, tuple(args.which.split(',')),
                     progress=print)
    traj = out['plan']
    print(f'{args.mode}: T = {traj.duration:.5f} s')
    for key, label in (('fixed', f'fixed-path optimum ({args.mode} path)'),
                       ('free', 'free-geometry optimum')):
        if key in out:
            res = out[key]
            chk = res['checks']
            print(f'{label}: T = {res["duration"]:.5f} s, {args.mode}/NLP = '
                  f'{traj.duration / res["duration"]:.4f}; grids '
                  + ', '.join(f'{n}: {T:.5f}' for n, T, _, _ in res['grids'])
                  + f'; converged {res["converged"]}; slowed by {res["stretch"] - 1:.1e} to '
                  'hold the limits between the nodes; verified peaks v/a/j '
                  + '/'.join(f'{x:.7f}' for x in chk['peaks']))
    print(f'({time.perf_counter() - t0:.1f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
