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
The optimal mode: worked cases against the issue's figures, what the optimum must capture.

Bounds are issue 11's: the free-geometry optimum of a CasADi/IPOPT NLP
(zig-zag of 7 waypoints 1.731 s, zigzag.yaml 1.627 s, five_points_2d 1.588 s,
seven_points_3d 3.038 s, the README's three-pose arch 1.057 s) times the
target 1.03, and the measured gains (<= 1.80 s on the zig-zag, <= 1.09 s on
the arch).
"""

import os

import numpy as np
from pickplace_ros.cli import load_problem
from pickplace_ros.planner import (Limits, lp_solver, optimal, phase_lp, phase_motion,
                                   phase_rows, plan, plan_poses)
import pytest
from scipy import sparse
import trajcheck

EXAMPLES = os.path.join(os.path.dirname(__file__), '..', 'config', 'examples')
LIMITS_2D = Limits([1.0, 1.0], [5.0, 5.0], [50.0, 50.0])
POSE_LIMITS = Limits([1.0, 1.0, 1.0, 1.5, 1.5, 1.5], [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
                     [50.0, 50.0, 50.0, 80.0, 80.0, 80.0])
# The README's service-call example: up 0.25 m and over, down again (a pick-and-place arch).
ARCH = np.array([[0.4, -0.3, 0.05], [0.4, 0.0, 0.30], [0.4, 0.3, 0.05]])


def _zigzag(n=7, step=0.1):
    """Return the issue's zig-zag: n waypoints step apart in x, alternating 0 and step in y."""
    pts = np.zeros((n, 2))
    pts[:, 0] = step * np.arange(n)
    pts[1::2, 1] = step
    return pts


def _both(pts, radii, limits):
    fast = plan(pts, radii, limits, mode='fast')
    best = plan(pts, radii, limits, mode='optimal')
    trajcheck.check_all(best, pts, radii, limits)
    assert best.fallback is None, best.fallback
    assert best.mode == 'optimal'
    return fast, best


def test_zigzag_of_seven_waypoints():
    fast, best = _both(_zigzag(), np.full(7, 0.05), LIMITS_2D)
    # fast 2.007 s; the free-geometry NLP optimum 1.731 s (measured here 1.7315).
    assert fast.duration == pytest.approx(2.007, abs=1e-3)
    assert best.duration <= 1.80
    assert best.duration <= 1.03 * 1.731


@pytest.mark.parametrize('name, optimum', [('zigzag.yaml', 1.627),
                                           ('five_points_2d.yaml', 1.588),
                                           ('seven_points_3d.yaml', 3.038)])
def test_examples_within_three_percent_of_the_nlp(name, optimum):
    pts, radii, limits = load_problem(os.path.join(EXAMPLES, name))
    fast, best = _both(pts, radii, limits)
    assert best.duration <= 1.03 * optimum
    assert best.duration < 0.95 * fast.duration


def test_arch_blends_where_fast_stops():
    """The README's three-pose example: fast stops at the top (1.2 s), the optimum blends."""
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    radii, angles = [0.0, 0.05, 0.0], [0.0, 0.2, 0.0]
    fast = plan_poses(ARCH, quats, radii, angles, POSE_LIMITS, mode='fast')
    best = plan_poses(ARCH, quats, radii, angles, POSE_LIMITS, mode='optimal')
    trajcheck.check_pose_all(best, ARCH, quats, POSE_LIMITS)
    assert [iv[0] for iv in fast.intervals] == ['segment', 'segment']
    assert [iv[0] for iv in best.intervals] == ['segment', 'blend', 'segment']
    assert best.path.fallback is None
    assert best.effective_blend_radii[1] == pytest.approx(0.05)
    # Through the top at speed, not at rest.
    (t0, t1), = [(a, b) for kind, _, a, b in best.intervals if kind == 'blend']
    speed = np.linalg.norm(best.sample(np.linspace(t0, t1, 50)).linear_velocity, axis=1)
    assert speed.min() > 0.3
    assert best.duration <= 1.09
    assert best.duration <= 1.03 * 1.057


def test_arch_of_the_bench_suite():
    """Up 0.2 m, across 0.4 m, down; radii 0.1 m: within 3 % of the NLP's 1.2269 s."""
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.2], [0.4, 0.0, 0.2], [0.4, 0.0, 0.0]])
    limits = Limits([1.0] * 3, [5.0] * 3, [50.0] * 3)
    fast, best = _both(pts, [0.0, 0.1, 0.1, 0.0], limits)
    # fast 1.2560 s, measured 1.2271 s; the free-geometry NLP (bench/nlp.py) 1.22685 s.
    assert best.duration <= 1.03 * 1.22685
    assert best.duration < 0.99 * fast.duration


def test_acceleration_carried_through_junctions():
    """Unlike fast (zero acceleration at every junction), the optimum keeps accelerating."""
    fast, best = _both(_zigzag(), np.full(7, 0.05), LIMITS_2D)
    peaks = {}
    for traj in (fast, best):
        junctions = [iv[2] for iv in traj.intervals[1:]]
        _, _, acc, _ = traj.sample(np.array(junctions))
        peaks[traj.mode] = np.abs(acc).max()
    # Measured 2.33 m/s^2 (of 5) at the optimum's junctions.
    assert peaks['fast'] <= 1e-9 and peaks['optimal'] >= 0.3 * LIMITS_2D.acceleration[0], peaks


def test_every_axis_at_its_limit_inside_the_blends():
    """
    In the zig-zag's blends both axes reach their jerk limit.

    fast turns with jerk along the velocity change only (y on this symmetric
    zig-zag), leaving x idle; the optimum also brakes and speeds up along x.
    """
    fast, best = _both(_zigzag(), np.full(7, 0.05), LIMITS_2D)
    peaks = {}
    for traj in (fast, best):
        t = traj.dense_times(32)
        blend = np.zeros(len(t), dtype=bool)
        for kind, _, t0, t1 in traj.intervals:
            if kind == 'blend':
                blend |= (t > t0) & (t < t1)
        _, _, acc, jerk = traj.sample(t[blend])
        peaks[traj.mode] = np.abs(jerk).max(axis=0) / LIMITS_2D.jerk
    assert (peaks['optimal'] >= 0.98).all() and peaks['fast'].min() < 0.5, peaks


def test_blends_use_their_sphere():
    """
    The zig-zag's blends stay in their spheres (0.05 m) but turn wider than fast's.

    fast comes within 0.0119 m of each corner; the optimum keeps 0.0139 m or
    more (a larger radius of curvature), measured.
    """
    pts = _zigzag()
    fast, best = _both(pts, np.full(7, 0.05), LIMITS_2D)
    closest = {}
    for traj in (fast, best):
        t = traj.dense_times(64)
        x = traj.sample(t)[0]
        for kind, m, t0, t1 in traj.intervals:
            if kind == 'blend':
                dist = np.linalg.norm(x[(t >= t0) & (t <= t1)] - pts[m], axis=1)
                assert dist.max() <= 0.05 * (1 + 1e-9)
                closest[traj.mode, m] = dist.min()
    for m in range(1, 6):
        assert closest['optimal', m] >= 1.1 * closest['fast', m], closest


def test_fallback_returns_fast_and_says_why(monkeypatch):
    """If no durations are feasible (no seed, no converged step) the fast plan comes back."""
    pts, radii = _zigzag(), np.full(7, 0.05)
    fast = plan(pts, radii, LIMITS_2D, mode='fast')
    monkeypatch.setattr(optimal, 'SEED_SCALES', ())
    monkeypatch.setattr(optimal, 'CONVERGE_BACK_OFF', ())
    best = plan(pts, radii, LIMITS_2D, mode='optimal')
    assert best.duration == fast.duration
    assert best.mode == 'optimal'
    assert 'no feasible LP' in best.fallback


def test_straight_rest_to_rest_is_fast():
    """No blend anywhere: fast's rest-to-rest profiles are optimal already, not a fallback."""
    pts = np.array([[0.0, 0.0], [0.3, 0.1], [0.6, -0.2]])
    fast = plan(pts, [0.0, 0.0, 0.0], LIMITS_2D, mode='fast')
    best = plan(pts, [0.0, 0.0, 0.0], LIMITS_2D, mode='optimal')
    assert best.duration == fast.duration and best.fallback is None


@pytest.mark.parametrize('seed', range(6))
def test_polygon_inside_its_disc(seed):
    """The polygon rows bound a region inside the disc |w y| <= R that reaches the lines."""
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(3, 2))
    lines = [rng.normal(size=2), rng.normal(size=2)]
    rows = phase_lp.polygon_rows(w, lines, phase_lp.SIDES)
    radius = 0.3
    # Vertices: intersections of consecutive facets (sorted by angle in the plane).
    for k in range(len(rows)):
        a = np.array([rows[k], rows[(k + 1) % len(rows)]])
        y = np.linalg.solve(a, [radius, radius])
        assert np.linalg.norm(w @ y) <= radius * (1 + 1e-9)
    # Along each line, the point on the circle is inside the polygon (a vertex).
    for d in lines:
        y = radius * d / np.linalg.norm(w @ d)
        assert (rows @ y <= radius * (1 + 1e-9)).all()
    # And the polygon keeps most of the disc: every direction reaches cos(pi / SIDES).
    basis = np.linalg.svd(w, full_matrices=False)[0]      # (3, 2): the image of w
    for ang in np.linspace(0.0, 2 * np.pi, 17):
        y = np.linalg.pinv(w) @ (basis @ [np.cos(ang), np.sin(ang)])
        y *= radius * np.cos(np.pi / phase_lp.SIDES) / np.linalg.norm(w @ y)
        assert (rows @ y <= radius * (1 + 1e-9)).all()


def _zigzag_lps(monkeypatch):
    """Plan the zig-zag in optimal mode; return (the ChainLP it built, its final durations)."""
    built = []

    class Recording(phase_lp.ChainLP):
        def solve_fixed(self, h, smooth=False):
            x = super().solve_fixed(h, smooth)
            if x is not None:
                built.append((self, np.array(h)))
            return x

    monkeypatch.setattr(optimal, 'ChainLP', Recording)
    _both(_zigzag(), np.full(7, 0.05), LIMITS_2D)
    return built[-1]


def test_working_set_answer_holds_every_row(monkeypatch):
    """
    An LP solved over a working set of its rows still satisfies all of them.

    Started from an empty working set (no limit, polygon or check row), the
    first answer breaks rows it left out; the violated rows are added until
    none is, so the answer holds every row and bound.
    """
    lp, h = _zigzag_lps(monkeypatch)
    lp._working = np.zeros_like(lp._lazy)
    x = lp.solve_fixed(h)
    assert x is not None
    assert lp.holds(h, x)
    A, lo, hi = lp._rows(h)
    # The rows that bound the answer include lazy ones the empty working set left out.
    r = A @ x
    assert np.any(lp._lazy & ((r > hi - 1e-9) | (r < lo + 1e-9)))


def test_working_set_proves_infeasibility(monkeypatch):
    """
    Durations 3 % shorter than the optimum's are infeasible with any working set (exact).

    Without the rows left out (the blends' limits) they are feasible, so an
    answer taken from the working set alone would be wrong.
    """
    lp, h = _zigzag_lps(monkeypatch)
    assert lp.solve_fixed(0.97 * h) is None
    lp._working = np.zeros_like(lp._lazy)
    assert lp.solve_fixed(0.97 * h) is None


def test_cruise_separates_the_path_at_no_cost(monkeypatch):
    """
    Where fast cruises the path is cut into independent sections, losing nothing.

    Three long segments between small blends: fast holds the track speed on
    the two middle ones, so the optimiser cuts there; the plan is checked
    like every other and is no slower than the one optimised uncut
    (measured 3.8449 s cut, 3.8464 s uncut, fast 4.1120 s).
    """
    pts = np.array([[0, 0, 0], [0.8, 0, 0], [0.8, 0.8, 0.2], [1.6, 0.8, 0.2], [1.6, 0, 0.4]],
                   dtype=float)
    radii = [0.0, 0.05, 0.05, 0.05, 0.0]
    limits = Limits([1.0] * 3, [5.0] * 3, [50.0] * 3)
    found = []
    cruise_cuts = optimal._cruise_cuts

    def recording(chain, states, h):
        h, cuts = cruise_cuts(chain, states, h)
        found.append([chain.phases[p].index for p, _ in cuts])
        return h, cuts

    monkeypatch.setattr(optimal, '_cruise_cuts', recording)
    fast, cut = _both(pts, radii, limits)
    assert found == [[1, 2]]
    monkeypatch.setattr(optimal, 'CRUISE_TOL', -1.0)       # nothing counts as cruising
    uncut = plan(pts, radii, limits, mode='optimal')
    assert found[-1] == [] and uncut.fallback is None
    assert cut.duration <= uncut.duration * (1 + 1e-3)
    assert cut.duration < 0.95 * fast.duration


def test_warm_start_gives_the_cold_answer(monkeypatch):
    """
    An LP started from the last optimal basis finds what a cold start finds, in fewer iterations.

    The zig-zag's last LP at 2 % longer durations is solved three ways: from
    the basis of its solve at the optimum's (as the planner's iterates do),
    from scratch by the direct binding, and by scipy's milp.  All three hold
    every row; the warm start needs a fraction of the cold start's simplex
    iterations (a count, not a time).
    """
    lp, h_opt = _zigzag_lps(monkeypatch)
    h = 1.02 * h_opt
    counts = {}
    answers = {}
    for how in ('warm', 'cold', 'milp'):
        lp._basis = None
        if how == 'warm':
            assert lp.solve_fixed(h_opt) is not None
        monkeypatch.setattr(lp_solver, 'DIRECT', how != 'milp')
        before = lp_solver.COUNTS['iterations']
        answers[how] = lp.solve_fixed(h)
        counts[how] = lp_solver.COUNTS['iterations'] - before
        assert answers[how] is not None and lp.holds(h, answers[how]), how
    assert counts['milp'] == 0 and counts['cold'] > 0
    assert counts['warm'] <= 0.5 * counts['cold'], counts


def test_smooth_solve_from_the_primal_start_finds_the_dual_answer(monkeypatch):
    """
    The smooth solve started at t = |u| by the primal simplex finds the dual one's answer.

    The zig-zag's last durations are solved plain (the start: its jerks and
    basis), then smooth twice from that same state: from the primal start
    (t = |u| basic, the row of u's sign at its bound) and, as before it, by
    the dual simplex with t nonbasic at zero.  Both hold every row and reach
    the same least L1 jerk; the primal start takes fewer simplex iterations
    (a count, not a time).
    """
    lp, h = _zigzag_lps(monkeypatch)
    assert lp.solve_fixed(h) is not None
    state = (lp._basis, lp._x, lp._working.copy())
    counts, answers = {}, {}
    for how in ('primal', 'dual'):
        lp._basis, lp._x, lp._working = state[0], state[1], state[2].copy()
        lp._primal = how == 'primal'
        before = dict(lp_solver.COUNTS)
        answers[how] = lp.solve_fixed(h, smooth=True)
        counts[how] = lp_solver.COUNTS['iterations'] - before['iterations']
        assert answers[how] is not None and lp.holds(h, answers[how]), how
        assert lp_solver.COUNTS['lps'] - before['lps'] == 1, how     # no dual fallback run
    jerk = lp._dynamic.jerk
    weights = h[lp._dynamic.group]
    l1 = {how: float(weights @ np.abs(x[jerk])) for how, x in answers.items()}
    assert l1['primal'] == pytest.approx(l1['dual'], rel=1e-7)
    assert counts['primal'] < counts['dual'], counts


def test_basis_carries_over_to_more_rows():
    """A basis on rows {0, 2} starts an LP on rows {0, 1, 2} (the new row basic), not on {0}."""
    cost = np.array([1.0, 1.0])
    A = sparse.csr_array([[1.0, 1.0], [1.0, -1.0], [1.0, 0.0]])
    lo, hi = np.array([1.0, -5.0, 0.2]), np.array([np.inf, 5.0, np.inf])
    lb, ub = np.zeros(2), np.full(2, 10.0)
    x, basis = lp_solver.solve(cost, A[[0, 2]], lo[[0, 2]], hi[[0, 2]], lb, ub, 100, [0, 2])
    assert x is not None and x.sum() == pytest.approx(1.0)
    start = basis.on(np.array([0, 1, 2]), 2)
    assert start is not None
    assert start.row_status[1] == lp_solver._core.HighsBasisStatus.kBasic
    x2, _ = lp_solver.solve(cost, A, lo, hi, lb, ub, 100, [0, 1, 2], basis)
    assert x2 is not None and x2.sum() == pytest.approx(1.0) and x2[0] >= 0.2 - 1e-9
    # Row 0 is binding (nonbasic): without it the basis has one basic variable too many.
    assert basis.on(np.array([2]), 2) is None
    assert basis.on(np.array([0, 2]), 1) is None


def test_basis_carries_over_to_appended_columns():
    """
    A basis starts an LP with a column and two rows more (the smooth solve's |u| bound).

    min x0 + x1 + 0.1 t with x0 + x1 >= 1, x0 >= 0.2 and t >= |x0 - x1|: the
    new column starts nonbasic at its bound, the new rows basic, and the
    warm start finds the cold answer (x0 = x1 = 0.5, t = 0).
    """
    A = sparse.csr_array([[1.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, -1.0, -1.0],
                          [-1.0, 1.0, -1.0]])
    lo, hi = np.array([1.0, 0.2, -np.inf, -np.inf]), np.array([np.inf, np.inf, 0.0, 0.0])
    lb, ub = np.zeros(3), np.full(3, 10.0)
    x, basis = lp_solver.solve(np.array([1.0, 1.0]), A[[0, 1]][:, [0, 1]], lo[:2], hi[:2],
                               lb[:2], ub[:2], 100, [0, 1])
    start = basis.on(np.arange(4), 3, lb)
    assert start.col_status[2] == lp_solver._core.HighsBasisStatus.kLower
    assert start.row_status[2] == start.row_status[3] == lp_solver._core.HighsBasisStatus.kBasic
    cost = np.array([1.0, 1.0, 0.1])
    warm, _ = lp_solver.solve(cost, A, lo, hi, lb, ub, 100, np.arange(4), basis)
    cold, _ = lp_solver.solve(cost, A, lo, hi, lb, ub, 100)
    assert np.allclose(warm, [0.5, 0.5, 0.0]) and np.allclose(cold, warm)


def test_statuses_are_highs_own():
    """
    The statuses kept from numpy arrays are those of HiGHS's own basis (getBasis).

    An LP with a free column, a fixed one, a ranged row at its upper bound,
    an equality and a free row: every entry's code is HiGHS's, except a
    fixed one that HiGHS reports at kUpper (its dual negative), kept at
    kLower (both bounds).
    """
    cost = np.array([-1.0, -1.0, 0.5, 2.0, -1.0])
    A = sparse.csr_array([[1.0, 1.0, 0.0, 0.0, 1.0], [1.0, -1.0, 1.0, 0.0, 0.0],
                          [0.0, 1.0, 1.0, 1.0, 0.0], [1.0, 0.0, 0.0, -1.0, 1.0],
                          [0.0, 0.0, 1.0, 1.0, 1.0]])
    lo = np.array([1.0, -2.0, 0.5, 0.3, -np.inf])
    hi = np.array([4.0, 2.0, 0.5, np.inf, np.inf])
    lb = np.array([0.0, 0.0, -np.inf, 0.7, -1.0])
    ub = np.array([3.0, 1.5, np.inf, 0.7, 5.0])
    x, basis = lp_solver.solve(cost, A, lo, hi, lb, ub, 100)
    assert x is not None
    code = {status: i for i, status in enumerate(lp_solver._STATUS)}
    for mine, theirs, low, high in ((basis.status[0], basis.highs_basis.col_status, lb, ub),
                                    (basis.status[1], basis.highs_basis.row_status, lo, hi)):
        theirs = np.array([code[s] for s in theirs])
        fixed_upper = (low == high) & (theirs == lp_solver._UPPER)
        assert np.array_equal(mine[~fixed_upper], theirs[~fixed_upper]), (mine, theirs)
        assert np.all(mine[fixed_upper] == lp_solver._LOWER)
    # Row 0 (x0 + x1 + x4 <= 4) binds at its upper bound; the equality row 2 (kUpper in
    # HiGHS's basis) is kept at kLower.
    assert basis.status[1][0] == lp_solver._UPPER and basis.status[1][2] == lp_solver._LOWER
    assert lp_solver._BASIC in basis.status[0] and lp_solver._BASIC in basis.status[1]


def test_csr_pattern_has_scipys_bits():
    """CsrPattern, take_rows and stack_rows give scipy's CSR arrays bit for bit."""
    rng = np.random.default_rng(3)
    rows, cols = rng.integers(0, 40, 300), rng.integers(0, 25, 300)
    # Entries repeated once (the linearised rows' duration columns), then twice.
    for repeats in ((np.arange(30), ), (np.arange(30), np.arange(10))):
        r = np.concatenate([rows] + [rows[i] for i in repeats])
        c = np.concatenate([cols] + [cols[i] for i in repeats])
        pattern = phase_rows.CsrPattern(r, c, (40, 25))
        for _ in range(2):
            vals = rng.normal(size=len(r)) * 10.0 ** rng.integers(-8, 8, len(r))
            ours = pattern.matrix(vals)
            theirs = sparse.csr_array((vals, (r, c)), shape=(40, 25))
            theirs.sum_duplicates()
            for a, b in ((ours.indptr, theirs.indptr), (ours.indices, theirs.indices),
                         (ours.data, theirs.data)):
                assert np.array_equal(a, b)
            take = np.sort(rng.choice(40, 17, replace=False))
            part, want = phase_rows.take_rows(ours, take), theirs[take]
            assert part.shape == want.shape
            for a, b in ((part.indptr, want.indptr), (part.indices, want.indices),
                         (part.data, want.data)):
                assert np.array_equal(a, b)
    # The smooth solve's rows under the LP's, the LP's columns padded.
    extra = sparse.csr_array(sparse.random(9, 31, density=0.2, random_state=4))
    ours = phase_rows.stack_rows([theirs, extra])
    want = sparse.vstack([sparse.hstack([theirs, sparse.csr_array((40, 6))]), extra],
                         format='csr')
    assert ours.shape == want.shape == (49, 31)
    for a, b in ((ours.indptr, want.indptr), (ours.indices, want.indices),
                 (ours.data, want.data)):
        assert np.array_equal(a, b)
    # A stop's rows: three blocks of the same columns, one of them empty.
    blocks = [theirs, sparse.csr_array((3, 25)), theirs[7:19]]
    ours, want = phase_rows.stack_rows(blocks), sparse.vstack(blocks, format='csr')
    assert ours.shape == want.shape == (55, 25)
    for a, b in ((ours.indptr, want.indptr), (ours.indices, want.indices),
                 (ours.data, want.data)):
        assert np.array_equal(a, b)


def test_zigzag_plan_takes_few_lps():
    """
    The zig-zag's plan takes 12 LPs and about 800 simplex iterations (counts, not times).

    Checked one by one from the fast plan's durations it took 33 LPs; the
    leap (unchecked first steps, checked at 1/3/10 % slow-downs) and warm
    starts 14 LPs and 1,900 iterations; unchecked steps to convergence from
    the fast plan's states, only their result checked by a warm smooth
    solve, cut both.  Bounds with room.
    """
    before = dict(lp_solver.COUNTS)
    _both(_zigzag(), np.full(7, 0.05), LIMITS_2D)
    lps = lp_solver.COUNTS['lps'] - before['lps']
    iterations = lp_solver.COUNTS['iterations'] - before['iterations']
    assert 0 < lps <= 14 and iterations <= 1300, (lps, iterations)


#: optimal on the 7-waypoint zig-zag of touching spheres from the seed's feasibility LP, s
#: (measured on main at 38f975d).
COLD_TOUCHING_7 = 0.70684


def test_point_junctions_start_from_the_fast_plan(monkeypatch):
    """
    A first pass over touching spheres starts its SLP steps from fast's states, no seed LP.

    Elsewhere the first LP of a window is the feasibility LP of the seed
    durations; over point junctions the first is an SLP step linearised
    around the fast plan's states (on bench/motion.py's zigzag-21x0.05: 12
    LPs for 30, the motion 0.1 % shorter).  The plan is checked as always
    and within 0.1 % of the cold start's (COLD_TOUCHING_7: measured 0.70701 s
    against it).
    """
    kinds = {}

    class Kinds(phase_lp.ChainLP):
        def solve_fixed(self, h, smooth=False):
            kinds.setdefault(id(self), 'smooth' if smooth else 'fixed')
            return super().solve_fixed(h, smooth)

        def solve_step(self, h, x, rho):
            kinds.setdefault(id(self), 'step')
            return super().solve_step(h, x, rho)

    monkeypatch.setattr(optimal, 'ChainLP', Kinds)
    pts = _zigzag(7, 0.05)
    radii = np.full(7, 0.5 * 0.05 * np.sqrt(2.0))
    limits = Limits([1.0, 1.0], [10.0, 10.0], [100.0, 100.0])
    _, warm = _both(pts, radii, limits)
    assert list(kinds.values()) == ['step'], kinds
    assert warm.duration <= COLD_TOUCHING_7 * (1.0 + 1e-3)


def test_milp_fallback_plans_the_same(monkeypatch):
    """Without scipy's HiGHS binding (milp, cold starts) the zig-zag plans alike, checked."""
    fast, direct = _both(_zigzag(), np.full(7, 0.05), LIMITS_2D)
    monkeypatch.setattr(lp_solver, 'DIRECT', False)
    _, cold = _both(_zigzag(), np.full(7, 0.05), LIMITS_2D)
    assert cold.duration == pytest.approx(direct.duration, rel=2e-3)


def test_repair_with_two_live_steps_is_exact():
    """
    A phase left with two non-zero steps (the LP shrank the rest) still meets its end exactly.

    Found by the soak (seed 3940, 4 axes): a segment of 8 groups, 6 at zero
    length, was repaired by a 3 x 2 least-squares fit and jumped 6.4 um into
    its blend.  Split steps give the repair its three unknowns; the repair
    itself now refuses a fit that misses.
    """
    rng = np.random.default_rng(3940)
    steps = np.array([0.0, 0.0, 0.0, 9.47e-3, 0.0, 9.47e-3])
    jerk = rng.normal(0.0, 50.0, (6, 1))
    start = np.array([[0.0], [0.3], [1.0]])
    target = phase_motion.integrate(start, steps, jerk)[-1] + np.array([[8e-6], [8e-8], [2e-10]])
    with pytest.raises(ArithmeticError):
        phase_motion.repair(start, target, steps, jerk)
    fine_steps, fine_jerk = phase_motion.refine(steps, jerk)
    assert fine_steps.sum() == pytest.approx(steps.sum(), rel=1e-15)
    assert np.allclose(phase_motion.integrate(start, fine_steps, fine_jerk)[-1],
                       phase_motion.integrate(start, steps, jerk)[-1], rtol=0.0, atol=1e-15)
    fixed = phase_motion.repair(start, target, fine_steps, fine_jerk)
    end = phase_motion.integrate(start, fine_steps, fixed)[-1]
    assert np.allclose(end, target, rtol=0.0, atol=1e-14)


def test_integrate_is_the_step_recursion_bit_for_bit():
    """The running sums of integrate are the step-by-step recursion's arithmetic, exactly."""
    rng = np.random.default_rng(11)
    for n, c in ((0, 1), (1, 2), (17, 1), (40, 2)):
        steps = rng.uniform(0.0, 0.1, n) * (rng.random(n) > 0.2)
        jerk = rng.normal(0.0, 50.0, (n, c))
        start = rng.normal(size=(3, c))
        state, knots = start, [start]
        for h, u in zip(steps, jerk):
            p, v, a = state
            state = np.stack([p + h * (v + h * (0.5 * a + h * u / 6.0)),
                              v + h * (a + 0.5 * h * u), a + h * u])
            knots.append(state)
        assert np.array_equal(phase_motion.integrate(start, steps, jerk), np.stack(knots))
