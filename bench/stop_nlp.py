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
The fixed-path jerk-limited fastest stop to rest, by NLP (CasADi + IPOPT; benchmark only).

From the plan's state at t_stop (path speed s = 1, s' = 0: the plan's
velocity and acceleration) to rest (s = s' = 0) somewhere along the rest of
the planned path, within every per-axis limit, in least time.  The path
parameter is the plan's time sigma (its pieces as polynomials,
:class:`nlp._Pieces`, by import); for a given rest point sigma_0 + L the
problem is a multiple-shooting NLP on a grid of sigma (uniform plus every
plan boundary): per interval a free duration h and a constant s'' (exact
integration of sigma and s, s'), the limits on v = x' s, a = x'' s^2 +
x' s', j = x''' s^3 + 3 x'' s s' + x' s'' at both ends and the midpoint in
time of every interval, each row normalised by its limit.  The rest point is
free: T(L) is minimised over L by a scan around the stop's own rest point
and a golden-section search (at the coarse grid), then the grid is refined
at that L (grid-convergence evidence: T per grid).

Command line: ``python bench/stop_nlp.py`` prints per case our rest time,
the NLP's per grid, and the ratio.
"""

import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import casadi as ca  # noqa: E402
import nlp  # noqa: E402  (sets the solver threads before numpy loads BLAS)
import numpy as np  # noqa: E402
from pickplace_ros.planner import Limits, plan  # noqa: E402

#: Intervals of the coarse grid (the rest-point search) and of the refinements.
GRIDS = (100, 200)
#: The scan of rest points, in multiples of the stop's own rest point (plan time from t_stop).
SCAN = (0.6, 0.8, 1.0)
#: Golden-section steps on the rest point around the scan's best.
GOLDEN_STEPS = 4
LIMITS = Limits([1.0] * 3, [5.0] * 3, [50.0] * 3)


def sigma_grid(pieces, start, end, total):
    """Return (knots (N + 1,) s, piece of every interval (N,)): uniform plus plan boundaries."""
    inner = pieces.t0[(pieces.t0 > start) & (pieces.t0 < end)]
    knots = np.union1d(np.linspace(start, end, total + 1), inner)
    knots = knots[np.append(np.diff(knots) > 1e-9 * (end - start), True)]
    knots[-1] = end
    middle = 0.5 * (knots[:-1] + knots[1:])
    which = np.clip(np.searchsorted(pieces.t0, middle, side='right') - 1, 0, len(pieces.t0) - 1)
    return knots, which


def _rates(pieces, which, local):
    """Return x', x'', x''' of the pieces which at normalised local times local (SX or DM)."""
    coeffs, dur = pieces.coeffs[which], pieces.dur[which]
    return [[nlp._poly_sym(coeffs[:, :, i], dur, local, order) for i in range(coeffs.shape[2])]
            for order in (1, 2, 3)]


class StopNLP:
    """The NLP of a stop from t_stop to rest at t_stop + length (plan time), ~total intervals."""

    def __init__(self, traj, t_stop, length, total):
        self.pieces = nlp._Pieces(traj)
        self.knots, self.which = sigma_grid(self.pieces, t_stop, t_stop + length, total)
        self.limits = traj.limits
        self.n = len(self.which)

    def solve(self, guess=None):
        """Return (T s, x*) or raise nlp.NLPError; guess: a previous x* (same grid size)."""
        n, p = self.n, self.pieces
        ds = np.diff(self.knots)
        w = ca.SX.sym('w', n)            # h / ds: inverse mean path speed per interval
        e = ca.SX.sym('e', n)            # s'' per interval (1/s^2): the jerk may jump
        s = ca.SX.sym('s', n + 1)
        d = ca.SX.sym('d', n + 1)        # s' at the knots (1/s)
        h = ca.DM(ds) * w
        s0, d0 = s[:-1], d[:-1]
        rows = [w * (s0 + h * (d0 / 2 + h * e / 6)) - 1.0,
                s0 + h * (d0 + h * e / 2) - s[1:],
                d0 + h * e - d[1:]]
        lo = [np.zeros(n)] * 3
        hi = [np.zeros(n)] * 3
        half = h / 2
        points = [(ca.DM(self.knots[:-1]), s0, d0),
                  (ca.DM(self.knots[:-1]) + half * (s0 + half * (d0 / 2 + half * e / 6)),
                   s0 + half * (d0 + half * e / 2), d0 + half * e),
                  (ca.DM(self.knots[1:]), s[1:], d[1:])]
        lim = self.limits
        for sigma, sv, dv in points:
            local = (sigma - ca.DM(p.t0[self.which])) / ca.DM(p.dur[self.which])
            x1, x2, x3 = _rates(p, self.which, local)
            for i in range(len(x1)):
                rows += [x1[i] * sv / lim.velocity[i],
                         (x2[i] * sv ** 2 + x1[i] * dv) / lim.acceleration[i],
                         (x3[i] * sv ** 3 + 3 * x2[i] * sv * dv + x1[i] * e) / lim.jerk[i]]
                lo += [-np.ones(n)] * 3
                hi += [np.ones(n)] * 3
        x = ca.vertcat(w, e, s, d)
        lbx = np.concatenate([np.zeros(n), np.full(n, -np.inf), np.zeros(n + 1),
                              np.full(n + 1, -np.inf)])
        ubx = np.full(4 * n + 2, np.inf)
        # From the plan's state (s = 1, s' = 0: its velocity and acceleration) to rest.
        for index, value in ((2 * n, 1.0), (3 * n + 1, 0.0), (3 * n, 0.0), (4 * n + 1, 0.0)):
            lbx[index] = ubx[index] = value
        if guess is None:
            guess = self._guess()
        xs, stats = nlp._solve(x, ca.sum1(h), ca.vertcat(*rows), guess, lbx, ubx,
                               np.concatenate(lo), np.concatenate(hi), f'stop ({n} intervals)')
        return float(np.sum(ds * xs[:n])), xs

    def _guess(self):
        """Return a start: s = (1 - xi)^(2/3) along the grid, durations from its mean."""
        xi = (self.knots - self.knots[0]) / (self.knots[-1] - self.knots[0])
        s = np.maximum(1.0 - xi, 0.0) ** (2.0 / 3.0)
        mean = np.maximum(0.5 * (s[:-1] + s[1:]), 1e-3)
        return np.concatenate([1.0 / mean, np.zeros(self.n), s, np.zeros(self.n + 1)])


def nlp_time(traj, t_stop, length, total):
    """Return T (s) of the stop to rest at t_stop + length, or inf if IPOPT finds none."""
    try:
        return StopNLP(traj, t_stop, length, total).solve()[0]
    except nlp.NLPError:
        return math.inf


def best_rest_point(traj, t_stop, ours):
    """Return (L s, T s) minimising T over the rest point, on the coarse grid."""
    cache = {}

    def cost(length):
        if length not in cache:
            cache[length] = nlp_time(traj, t_stop, min(length, traj.duration - t_stop),
                                     GRIDS[0])
        return cache[length]
    scan = [f * ours for f in SCAN]
    values = [cost(x) for x in scan]
    k = int(np.argmin(values))
    lo, hi = scan[max(k - 1, 0)], scan[min(k + 1, len(scan) - 1)]
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    for _ in range(GOLDEN_STEPS):
        if cost(a) <= cost(b):
            hi, b = b, a
            a = hi - ratio * (hi - lo)
        else:
            lo, a = a, b
            b = lo + ratio * (hi - lo)
    length = min(cache, key=cache.get)
    return length, cache[length]


def compare(name, traj, t_stop):
    """Print our stop's rest time against the NLP's per grid for one stop."""
    start = time.perf_counter()
    stop = traj.stop_trajectory(t_stop)
    ours = stop.rest_time - t_stop
    distance = (stop.sigma_end if stop.sigma_end is not None else stop.rest_time) - t_stop
    length, _ = best_rest_point(traj, t_stop, max(distance, 1e-4))
    grids = [(n, nlp_time(traj, t_stop, length, n)) for n in GRIDS]
    best = grids[-1][1]
    print(f'{name}: t_stop {t_stop:.4f} s, ours {stop.method} {ours:.5f} s; NLP rest point '
          f'{length:.5f} s of plan time (ours {distance:.5f}); T per grid '
          + ', '.join(f'{n}: {t:.5f}' for n, t in grids)
          + f'; ours / NLP {ours / best:.4f} ({time.perf_counter() - start:.0f} s)', flush=True)
    return ours / best


def helix(n):
    """Return n waypoints 5 mm apart on a 0.3 m helix."""
    angle = np.arange(n) * 0.005 / 0.3
    return np.column_stack([0.3 * np.cos(angle), 0.3 * np.sin(angle), 1e-4 * np.arange(n)])


def cases(seed=0, count=3):
    """Yield (name, plan, t_stop): a blended L, count dense helix and zig-zag (2-10 mm) stops."""
    rng = np.random.default_rng(seed)
    ell = plan(np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0], [0.6, 0.6, 0.0]]), [0.0, 0.1, 0.0],
               LIMITS)
    yield 'L, mid-blend', ell, 0.5 * ell.duration
    pts = helix(120)
    traj = plan(pts, np.full(len(pts), 0.05), LIMITS)
    for t_stop in rng.uniform(0.2, 0.8, count) * traj.duration:
        yield 'helix 5 mm', traj, t_stop
    for _ in range(count):
        steps = rng.normal(size=(59, 3))
        steps *= (rng.uniform(0.002, 0.010, 59) / np.linalg.norm(steps, axis=1))[:, None]
        pts = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
        traj = plan(pts, np.full(len(pts), 0.01), LIMITS)
        yield 'zig-zag 2-10 mm', traj, rng.uniform(0.2, 0.8) * traj.duration


if __name__ == '__main__':
    # python bench/stop_nlp.py [seed [count]]: count helix and zig-zag stops besides the L.
    args = [int(a) for a in sys.argv[1:3]]
    ratios = [compare(*case) for case in cases(*args)]
    print(f'ours / NLP over {len(ratios)} stops: median {np.median(ratios):.4f}, '
          f'worst {np.max(ratios):.4f}, best {np.min(ratios):.4f}')
