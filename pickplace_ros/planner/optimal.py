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
The ``optimal`` blend mode: the minimum-time motion inside the blend spheres.

The problem: from the pick at rest to the place at rest, on the straight
segments outside the blend spheres and anywhere inside each intermediate
waypoint's sphere (its effective radius), every axis within its velocity,
acceleration and jerk limits, in the least time.  The ``fast`` plan is one
feasible answer with three restrictions the optimum does not have: zero
acceleration at every segment/blend junction, one shape for all axes in a
blend, and its own blend geometry.

Why this method: with the step durations fixed the problem (limits per axis,
the sphere as an inscribed polygon, junctions on the lines) is linear and
exactly solvable by a sparse LP, and the result is exactly piecewise cubic,
so it is an ordinary Trajectory (sampling, limit reports and the stop work
unchanged); only the durations are nonlinear, and sequential LP on them
converges in a few tens of LPs from the fast plan's durations.  A path-
parameter (TOPP) formulation would fix the geometry, and a general NLP
solver is too heavy for the core.

Method (a time-domain LP over phase windows, :mod:`.phase_lp`):

1. The chain segment 0, blend 1, segment 1, ... is cut into steps of
   constant jerk.  The steps are seeded from the fast plan: each of its
   constant-jerk pieces becomes a group of STEPS_SEGMENT (segment) or
   STEPS_BLEND (blend) equal steps sharing one duration; a corner where fast
   stops gets a blend group of its own.  Where two spheres touch (their
   radii cover the segment between them: it has no straight part) there is
   no segment phase: the two blends meet at the touching point, the
   velocity there free in their plane (a point junction, see
   :mod:`.phase_lp`), where a segment phase would pin it to the segment's
   direction (on the bench's zig-zags of touching spheres that took up to
   2.2 times the optimum).  With the durations fixed,
   feasibility is a sparse LP (HiGHS), solved over a working set of its
   inequality rows (those near binding at the previous solution, seeded
   from the fast plan's states; violated rows are added and the LP solved
   again, so the answer is exact: see :class:`.phase_lp.ChainLP`).
2. The seed durations, scaled by the least factor of SEED_SCALES found
   feasible, are shortened by sequential linear programming: the dynamics
   are linearised in the durations (exact in the states), the total time
   minimised inside a trust region.  The steps go unchecked, each
   linearised around the last: the trust region widens for the first
   CONVERGE_FREE (the large gains), then narrows by CONVERGE_DECAY per step
   until the iterate's second-order error is small, and only the end point
   is checked, by the final smooth solve itself, slowed down by 0.02, 0.1
   or 0.5 % (:func:`_converge`).  Where that check fails, checked steps
   follow from the last feasible point (:func:`_leap`, :func:`_polish`).
   Every accepted iterate is a feasible trajectory, so stopping early is
   safe.  Paths of more than WHOLE_BLENDS blends are optimised in
   windows of WINDOW_BLENDS, cut inside segments with the state there fixed,
   in PASSES passes (PASSES_TOUCHING with point junctions) whose cuts
   alternate (see :func:`_optimise_windows`); a later pass keeps a window
   whose first step gains little.  A section with point junctions is one
   LP up to WHOLE_TOUCHING blends, else in windows of WINDOW_TOUCHING,
   which may be cut at a touching point; its first pass starts from the
   fast plan's states instead of a feasible seed (:func:`_optimise`).
3. The solution is exactly piecewise cubic.  Junction states are then made
   exact (a least-norm jerk correction per phase, of the order of the LP
   tolerance, :mod:`.phase_motion`), the peaks of velocity between knots are found analytically and
   time is scaled uniformly (v / lam, a / lam^2, j / lam^3, the same path) by
   the least lam that brings every axis within its limits; a dense check of
   the geometry follows.

``optimal`` is never slower than ``fast``: if the LP finds no feasible seed,
the solver fails, the geometry check fails or the result is not shorter, the
fast plan is returned with ``traj.fallback`` set to the reason (None when the
optimiser's result is returned).

Limits of the method: a blend moves in the plane of its two segments (the
optimum might leave it where per-axis limits favour a tilted motion; two
touching spheres whose blends lie in different planes, in 3-D and more, can
only meet on their common line, so they keep the segment phase); the
polygon keeps cos(pi / SIDES) of the radius in its worst direction (0.5 %)
and the junctions a relative 1e-5; the step structure follows the fast
plan's pieces, so the optimum found is the best of that structure (the
durations are free, the number of steps is not); sequential LP finds a
local optimum.  Planning takes about ten LPs per window, each started
from the previous one's optimal basis (:mod:`.lp_solver`; the LP budget is
a count of LPs and of simplex iterations, never a time, so a plan does not
depend on the machine's load): far slower than the closed-form modes
(``bench/optimal_speed.py`` measures it).  Where the time goes, on its 100
waypoints (41 sections split where fast cruises, each one window, no later
pass; 537 LPs of 440 rows on average, 17,812 simplex iterations; CPU of one
plan, measured by wrapping the calls): 44 % in HiGHS's run, of which about
0.7 ms per LP is fixed (the same LP from its optimal basis, 0 iterations:
scaling, INVERT, the solution's checks) and the rest its simplex
iterations (about 50 us each); 5 % passModel and setBasis (the LU of an
alien basis, kept only where columns are new or rows dropped); 10 % the
rest of :func:`.lp_solver.solve` (the basis's statuses both ways, the
solution's copies); 9 % assembling the rows; 8 % building the windows'
LPs; 8 % the working-set checks; 15 % the fast plan's states, the final
motion and checks and the SLP's own Python.  Per
window about 13 LPs: the seed's feasibility LP (2.8 with its working-set
rounds), 7 unchecked steps (9.2), the smooth check (1.1).  Fewer LPs mostly
move the simplex iterations to the next LP (measured on the same paths
against this method, each alone): one working-set round per unchecked step
(violated rows only joining the next step's set) 8 % fewer LPs and 22 %
more iterations; stopping the steps at a gain under 1e-4 (3e-4) 7 % fewer
LPs and 12 % (36 %) more iterations (the smooth check starts further off);
the first LP over all rows 12 % fewer LPs and 13 % more iterations; one
block-diagonal LP over the 41 windows of a step about as many iterations
in 1.5-2.4 times the time; starting every first pass from the fast plan's
states (kept at point junctions, :func:`_optimise`) 11 % fewer LPs and 18 %
fewer iterations, but another local optimum on some paths (up to 0.5 %
slower).  What remains is HiGHS's work per iteration and per LP.
"""

import copy
import itertools

import numpy as np

from .phase_chain import PhaseChain as _Chain
from .phase_lp import ChainLP
from .phase_motion import exact_motion, exact_peaks, scale_factor
from .profile import ramp_distance
from .trajectory import PieceBuilder, Trajectory

#: Factors tried on the seed durations until the LP is feasible.
SEED_SCALES = (1.0, 1.02, 1.05, 1.1, 1.2, 1.4, 1.7, 2.0)
#: Sequential LP: initial and least trust region, LP budget, relative convergence.
TRUST_START = 0.3
TRUST_MIN = 2e-3
TRUST_MAX = 0.5
MAX_LPS = 24
CONVERGED = 1e-3
#: Blends of the longest chain solved as one LP; blends per LP window on longer paths;
#: both for sections with point junctions (windows of 8 blends cost as much as one LP of
#: about 35, measured); passes over the windows (cuts alternating), both.  (On
#: bench/motion.py's suite a second pass gains 0.3-1.2 % on the 7 cases that have one, a
#: third 0.07 % on one of them and nothing on the others, for 3-10 LPs per case; on a run of
#: touching spheres in windows a third pass gains 1.1 %: test_optimal_geometry.py.)
#: (An LP's cost grows faster than its size: small windows are cheaper per blend, but
#: a chain that fits in one LP is better solved whole than in passes; measured on the 100
#: waypoints of bench/optimal_speed.py, one LP over the 41 windows of an SLP step, block by
#: block, takes about as many simplex iterations as the 41 but 1.5-2.4 times their time.)
WHOLE_BLENDS = 8
WINDOW_BLENDS = 4
WHOLE_TOUCHING = 24
WINDOW_TOUCHING = 8
PASSES = 2
PASSES_TOUCHING = 3
SMOOTH = True
#: Relative tolerance of "cruising" (at the track speed, zero acceleration) in the fast plan,
#: and the least distance of a cruise cut from a segment's ends, in rest-to-cruise ramps.
CRUISE_TOL = 1e-9
CRUISE_RAMPS = 1.0
#: Uniform slow-downs tried on a step, as fractions of its predicted gain.
BACK_OFF = (0.3, 0.7)
#: The leap: unchecked SLP steps at most, the relative slow-downs tried on its result,
#: and the trust region of the checked steps after it.
LEAP_STEPS = 4
LEAP_BACK_OFF = (0.01, 0.03, 0.1)
POLISH_TRUST = 0.05
#: The converging SLP (:func:`_converge`): unchecked steps at most, of which the first
#: CONVERGE_FREE widen the trust region and the rest narrow it by CONVERGE_DECAY; the relative
#: slow-downs tried on its result; the least gain of a later pass's first step worth going on.
CONVERGE_STEPS = 7
CONVERGE_FREE = 3
CONVERGE_DECAY = 0.5
CONVERGE_BACK_OFF = (2e-4, 1e-3, 5e-3)
CONVERGE_FIRST = 2e-3
#: Relative tolerance of the final geometry check (the polygon margins make it pass exactly).
GEOMETRY_TOL = 1e-9


def _optimise(lp, seed, guess, gain_floor=None, warm=False):
    """
    Return (h, x) of the shortest feasible durations found, or None.

    At most MAX_LPS linear programs are solved.  :func:`_converge` takes
    unchecked SLP steps to convergence and checks only their result (its
    smooth solve is the check).  guess (n_var,): the states to start from
    at the durations seed: a later pass's (gain_floor not None: seed is
    the last pass's durations, feasible, and guess its solution; see
    :func:`_converge`) or the fast plan's.  A first pass starts from the
    first feasible seed durations (SEED_SCALES, a feasibility LP each);
    with warm, first from guess itself (its states satisfy the dynamics at
    seed where fast has the phases; unchecked steps need no feasible
    start), and from the feasible seed, with a budget of its own, only if
    that check fails.  (Measured on bench/motion.py's suite: on the
    touching zig-zags the warm start takes 39 LPs for 58 and 10,036
    simplex iterations for 13,138, the motion within -0.10..+0.001 %; on
    the other cases it saves about 10 % of the LPs and 18 % of the
    iterations but lands in another local optimum, up to 0.5 % slower on
    seven_points_3d, so it is kept to point junctions.)  If the check
    fails, the checked route follows from the feasible point:
    :func:`_leap` takes the large first steps without checking each (not
    from a later pass's guess: it is near its optimum already), then
    :func:`_polish` the small last ones, each checked.  Every returned
    iterate is feasible.
    """
    budget = [MAX_LPS]

    def fixed(h):
        budget[0] -= 1
        return lp.solve_fixed(h)

    if gain_floor is not None:
        found = _converge(lp, seed, guess, budget, gain_floor)
        if found is not None:
            return found
        # The converged point failed its check: polish from the feasible guess instead.
        h, x = _polish(lp, seed, guess, budget, fixed)
        return (h, x) if x is guess else _smooth(lp, h, x)
    if warm:
        found = _converge(lp, seed, guess, budget)
        if found is not None:
            return found
        budget[0] = MAX_LPS
    x = None
    for scale in SEED_SCALES:
        h = seed * scale
        x = fixed(h)
        if x is not None or budget[0] <= 1:
            break
    if x is None:
        return None
    found = _converge(lp, h, x, budget)
    if found is not None:
        return found
    h, x = _leap(lp, h, x, budget, fixed)
    h, x = _polish(lp, h, x, budget, fixed)
    # The durations are final: take the smoothest feasible motion for them.
    return _smooth(lp, h, x)


def _converge(lp, h, x, budget, gain_floor=None):
    """
    Return the smooth feasible (h, x) after unchecked SLP steps to convergence, or None.

    Each step is linearised around the last (unchecked) one: the step is
    exact in the state variables and linear in the durations, so the
    iterate's residual is of the order of the last step squared.  The first
    CONVERGE_FREE steps widen the trust region (the large gains), the next
    ones narrow it by CONVERGE_DECAY each, so the iterate settles on a
    point whose linearisation is nearly exact; only that point is checked,
    by the smooth solve itself, at the slow-downs CONVERGE_BACK_OFF.
    (Measured on the bench suite and bench/optimal_speed.py's paths of
    10-100 waypoints: 203 of 205 windows pass at 2e-4, one at 1e-3, where
    checking every step took 2-3 LPs per step.)  gain_floor: None, or
    return (h, x) itself at once if the first step gains less than that
    fraction (a later pass's window near its optimum, kept as it is).
    """
    total = float(lp.group_steps @ h)
    cur_h, cur_x = h, x
    steps = _unchecked(lp, h, x, budget, 1 + len(CONVERGE_BACK_OFF), CONVERGE_FREE)
    for number, (new_h, new_x, gain) in enumerate(itertools.islice(steps, CONVERGE_STEPS)):
        if number == 0 and gain < (1e-9 if gain_floor is None else gain_floor):
            # Nothing to gain here (a later pass's window near its optimum: keep it).
            if gain_floor is not None:
                return h, x
            smooth = lp.solve_fixed(h, smooth=SMOOTH)
            return None if smooth is None else (h, smooth)
        cur_h, cur_x = new_h, new_x
    if cur_x is x:
        return None
    for back in CONVERGE_BACK_OFF:
        scaled = cur_h * (1.0 + back)
        if float(lp.group_steps @ scaled) >= total or budget[0] <= 0:
            break
        budget[0] -= 1
        smooth = lp.solve_fixed(scaled, smooth=SMOOTH)
        if smooth is not None:
            return scaled, smooth
    return None


def _unchecked(lp, h, x, budget, reserve, widen):
    """
    Yield (h, x, relative gain) of unchecked SLP steps from (h, x), each around the last.

    The trust region starts at TRUST_START, widens by half (to TRUST_MAX)
    for the first `widen` steps and then narrows by CONVERGE_DECAY per
    step.  Each step takes an LP of the budget; it ends when `reserve` are
    left or a step has no solution (the linearisation around an unchecked
    iterate need not have one inside the trust region, and a narrower one
    would not help).
    """
    rho = TRUST_START
    for number in itertools.count():
        if budget[0] <= reserve:
            return
        budget[0] -= 1
        step = lp.solve_step(h, x, rho)
        if step is None:
            return
        new_h = np.maximum(step[lp.n_state:], 0.0)
        gain = 1.0 - float(lp.group_steps @ new_h) / float(lp.group_steps @ h)
        h, x = new_h, np.concatenate([step[:lp.n_state], new_h])
        yield h, x, gain
        rho = min(TRUST_MAX, rho * 1.5) if number + 1 < widen else rho * CONVERGE_DECAY


def _smooth(lp, h, x):
    """Return (h, the smoothest feasible x for h), or (h, x) if that solve fails."""
    smooth = lp.solve_fixed(h, smooth=SMOOTH)
    return h, x if smooth is None else smooth


def _leap(lp, h, x, budget, fixed):
    """
    Return a feasible (h, x) after up to LEAP_STEPS unchecked SLP steps, else (h, x) itself.

    Each step is linearised around the previous (unchecked) one, so the
    iterate drifts from feasibility only by the last step's second-order
    error; it is then checked at LEAP_BACK_OFF slow-downs in turn.
    (Measured on the random paths of 10 and 30 waypoints: the first two or
    three steps of a window gain 20-30 % and land within 1-5 % of a
    feasible point, where checking every step spent three LPs per step.)
    """
    total = float(lp.group_steps @ h)
    cur_h, cur_x = h, x
    steps = _unchecked(lp, h, x, budget, 2 + len(LEAP_BACK_OFF), LEAP_STEPS)
    for cur_h, cur_x, gain in itertools.islice(steps, LEAP_STEPS):
        if gain < CONVERGED:
            break
    for back in LEAP_BACK_OFF:
        scaled = cur_h * (1.0 + back)
        if float(lp.group_steps @ scaled) >= total or budget[0] <= 1:
            break
        found = fixed(scaled)
        if found is not None:
            return scaled, found
    return h, x


def _polish(lp, h, x, budget, fixed):
    """Return the (h, x) of checked SLP steps from a feasible (h, x) (trust POLISH_TRUST)."""
    total = float(lp.group_steps @ h)
    rho = POLISH_TRUST
    while budget[0] > 2 and rho >= TRUST_MIN:
        budget[0] -= 1
        step = lp.solve_step(h, x, rho)
        if step is None:
            rho *= 0.3
            continue
        h_new = np.maximum(step[lp.n_state:], 0.0)
        gain = 1.0 - float(lp.group_steps @ h_new) / total
        if gain < CONVERGED:
            break
        # The linearised step lands on the boundary of the linearised feasible set; its
        # second-order error is made up by a uniform slow-down, a fraction of the gain.
        x_new = None
        for back in BACK_OFF:
            if budget[0] <= 1:
                break
            scaled = h_new * (1.0 + back * gain)
            x_new = fixed(scaled)
            if x_new is not None:
                break
        if x_new is None:
            rho *= 0.3
            continue
        gained = 1.0 - float(lp.group_steps @ scaled) / total
        h, x, total = scaled, x_new, float(lp.group_steps @ scaled)
        rho = min(TRUST_MAX, rho * 1.5)
        if gained < CONVERGED:
            break
    return h, x


def _cut_knot(groups):
    """Return the knot between two groups nearest the middle of a phase's steps, or None."""
    bounds = np.flatnonzero(groups[1:] != groups[:-1]) + 1
    if len(bounds) == 0:
        return None
    return int(bounds[np.argmin(np.abs(bounds - 0.5 * len(groups)))])


def _cut_at(ph):
    """
    Return the knot a window may be cut at in phase ph, or None.

    In a segment, between two step groups (:func:`_cut_knot`); in a blend
    that starts at a point junction, its first knot (the touching point: a
    run of touching spheres has no segment to cut in).
    """
    if ph.kind == 'segment':
        return _cut_knot(ph.groups)
    return 0 if ph.start_point is not None else None


def _cut_state(ph, state):
    """
    Return the fixed state of a window's end in phase ph: (s, v, a), or (3, q) in a blend.

    A blend is cut at its touching point, which its junction rows also fix:
    the position is taken exact, not the LP's (equal to its tolerance).
    """
    state = np.asarray(state, dtype=float)
    if ph.kind == 'segment':
        return state[:, 0]
    state = state.copy()
    state[0] = ph.start_point
    return state


def _window_phases(chain, window):
    """
    Return (phases, ranges) of a window (p0, start, p1, end): copies cut to it.

    start, end: None or (knot, state (3, c)): the window starts (ends) at
    that knot of phase p0 (p1) in that state (a segment's (s, v, a), c = 1,
    or a blend's at its touching point, :func:`_cut_state`).  ranges: per phase (p,
    first step, last step) of the chain's phase p it holds.
    """
    p0, cut_start, p1, cut_end = window
    phases, ranges = [], []
    for p in range(p0, p1 + 1):
        ph = copy.copy(chain.phases[p])
        first = cut_start[0] if p == p0 and cut_start is not None else 0
        last = cut_end[0] if p == p1 and cut_end is not None else len(ph.groups)
        ph.groups = ph.groups[first:last]
        if p == p0 and cut_start is not None:
            ph.start_state, ph.start_rest = _cut_state(ph, cut_start[1]), False
        if p == p1 and cut_end is not None:
            ph.end_state, ph.end_rest = _cut_state(ph, cut_end[1]), False
        phases.append(ph)
        ranges.append((p, first, last))
    return phases, ranges


def _solve_window(chain, window, h, states, gain_floor=None):
    """
    Optimise a window (p0, start, p1, end) of the chain, in place.

    h (n_groups,) and states (per phase [pos, vel, acc, jerk]) are
    updated.  gain_floor: None (the first pass: from the first feasible
    seed durations, with every rescue of :func:`_optimise`) or a later
    pass's (from the states, feasible: see :func:`_converge`).  Returns
    False, with h and states unchanged, if nothing was found.
    """
    phases, ranges = _window_phases(chain, window)
    glob = np.unique(np.concatenate([ph.groups for ph in phases]))
    for ph in phases:
        ph.groups = np.searchsorted(glob, ph.groups)
    lp = ChainLP(phases, len(glob))
    guess = np.zeros(lp.n_var)
    for (p, first, last), idx in zip(ranges, lp.index):
        for k in range(3):
            guess[idx[k]] = states[p][k][first:last + 1]
        guess[idx[3]] = states[p][3][first:last]
    guess[lp.n_state:] = h[glob]
    lp.guess_working_set(h[glob], guess)
    # A first pass over point junctions starts from fast's states (see _optimise).
    warm = gain_floor is None and any(ph.kind == 'blend' and ph.start_point is not None
                                      for ph in phases)
    found = _optimise(lp, h[glob], guess, gain_floor, warm)
    if found is None:
        return False
    h[glob] = found[0]
    for (p, first, last), part in zip(ranges, lp.states(found[1])):
        for k in range(3):
            states[p][k][first:last + 1] = part[k]
        states[p][3][first:last] = part[3]
    return True


def _optimise_windows(chain, fast):
    """
    Return (jerks per phase, h) of the optimised chain, or None.

    The chain is first cut where the fast plan cruises (:func:`_cruise_cuts`)
    into sections that are optimised independently.  A section of up to
    WHOLE_BLENDS blends is one window.  A longer one is optimised in
    windows of WINDOW_BLENDS blends, cut inside segments (at a boundary
    between two step groups) with the state there fixed: first at the fast
    plan's state, then, with the cuts moved by half a window, at the
    previous pass's; PASSES passes in all (PASSES_TOUCHING over point
    junctions, :func:`_section_windows`).  The cost grows linearly with the
    path.  Every window's result is feasible and joins its neighbours at
    the shared cut states, so the chain stays feasible throughout.
    """
    h = chain.seed.copy()
    states = _fast_states(chain, fast, h)
    h, cruise = _cruise_cuts(chain, states, h)
    bounds = [(0, None)] + [(p, (knot, _knot_state(states, p, knot))) for p, knot in cruise] + [
        (len(chain.phases) - 1, None)]
    for number in range(max(PASSES, PASSES_TOUCHING)):
        for first, last in zip(bounds[:-1], bounds[1:]):
            for window in _section_windows(chain, first, last, number, states):
                found = _solve_window(chain, window, h, states,
                                      None if number == 0 else CONVERGE_FIRST)
                if not found and number == 0:
                    return None
    return [st[3] for st in states], h


def _section_windows(chain, first, last, number, states):
    """
    Return the windows (p0, start, p1, end) of pass `number` of a section between two cuts.

    first, last: (phase, None or (knot, state)) the section's ends.  A
    section of up to WHOLE_BLENDS blends (WHOLE_TOUCHING if it has a point
    junction) is one window in the first pass and none after it; a longer
    one is cut every WINDOW_BLENDS (WINDOW_TOUCHING) blends, in a segment or
    at a touching point (:func:`_cut_at`), in PASSES (PASSES_TOUCHING) passes.
    """
    phases = chain.phases
    blends_before = np.cumsum([0] + [ph.kind == 'blend' for ph in phases])
    n_blends = int(blends_before[last[0]] - blends_before[first[0]])
    # Touching spheres (cuts at point junctions) need longer windows (measured: windows of
    # 4 blends end 1.8 times slower on the bench's zig-zags, of 8 as fast as one LP).
    touching = any(ph.kind == 'blend' and ph.start_point is not None
                   for ph in phases[first[0]:last[0]])
    whole, size = ((WHOLE_TOUCHING, WINDOW_TOUCHING) if touching
                   else (WHOLE_BLENDS, WINDOW_BLENDS))
    if n_blends <= whole:
        return [(first[0], first[1], last[0], last[1])] if number == 0 else []
    if number >= (PASSES_TOUCHING if touching else PASSES):
        return []
    offset = (size // 2) * (number % 2)
    cuts = []
    # A cut every `size` blends, in the first segment there with two groups (or the first
    # point junction).
    target = blends_before[first[0]] + (offset if offset > 0 else size)
    for p in range(first[0] + 1, last[0]):
        knot = _cut_at(phases[p])
        if knot is None or blends_before[p] < target:
            continue
        if number == 0 and (phases[p].kind, phases[p].index) not in chain.fast_start:
            continue        # no fast state to cut at: fast crosses it in its blends
        cuts.append((p, (knot, _knot_state(states, p, knot))))
        target = blends_before[p] + size
    ends = [first] + cuts + [last]
    return [(p0, start, p1, end) for (p0, start), (p1, end) in zip(ends[:-1], ends[1:])]


def _cruise_cuts(chain, states, h):
    """
    Return (h, [(phase, knot)]): where the fast plan cruises, the chain separates.

    A segment on which fast holds the track speed with zero acceleration
    over a whole step group, the group's middle knot at least CRUISE_RAMPS
    rest-to-cruise ramps from either end of the segment, is cut at that
    knot, and the group's steps after it get a group (and a duration in h)
    of their own: the optimum leaves the previous blend and enters the next
    one at least as fast, so it cruises there too, in the same state, and
    the problem on either side is independent.  (Measured: on the 100
    waypoints of bench/optimal_speed.py the cut plan is 0.6 % slower than
    the uncut one and takes 0.6 times its planning time; the sections' LP
    budgets account for half the difference.)
    """
    cuts = []
    for p, ph in enumerate(chain.phases[1:-1], start=1):
        if ph.kind != 'segment' or ('segment', ph.index) not in chain.fast_start:
            continue
        s, v, a = states[p][0][:, 0], states[p][1][:, 0], states[p][2][:, 0]
        cruise = (v >= ph.vt * (1.0 - CRUISE_TOL)) & (np.abs(a) <= CRUISE_TOL * ph.at)
        ramp = CRUISE_RAMPS * ramp_distance(0.0, ph.vt, ph.at, ph.jt)
        for g in np.unique(ph.groups):
            steps = np.flatnonzero(ph.groups == g)
            mid = int(steps[len(steps) // 2])
            if (len(steps) > 1 and cruise[steps[0]:steps[-1] + 2].all()
                    and ramp <= s[mid] <= ph.length - ramp):
                ph.groups = ph.groups.copy()
                ph.groups[mid:steps[-1] + 1] = len(h)
                h = np.append(h, h[g])
                cuts.append((p, mid))
                break
    return h, cuts


def _knot_state(states, p, knot):
    """Return the state (3, c) of phase p at a knot: (s, v, a) in a segment, c = 1."""
    return np.array([states[p][k][knot] for k in range(3)])


def _fast_states(chain, fast, h):
    """
    Return per phase [pos, vel, acc (n + 1, c), jerk (n, c)]: the fast plan at the knots.

    The seed durations h split fast's own pieces, so on the phases fast
    has these are its exact states (in the phase's coordinates).  A blend
    fast does not have (it stops there) is at rest at the corner, a segment
    it crosses inside its blends at its start: only a guess.
    """
    out = []
    for ph in chain.phases:
        n = len(ph.groups)
        steps = h[ph.groups]
        t0 = chain.fast_start.get((ph.kind, ph.index))
        if t0 is None:
            st = [np.zeros((n + 1, ph.dim)) for _ in range(3)]
        else:
            times = np.minimum(t0 + np.concatenate([[0.0], np.cumsum(steps)]), fast.duration)
            x, v, a, _ = fast.sample(times)
            if ph.kind == 'segment':
                e = chain.dirs[ph.index]
                st = [((x - chain.points[ph.index]) @ e)[:, None], (v @ e)[:, None],
                      (a @ e)[:, None]]
            else:
                st = [(x - chain.points[ph.index]) @ ph.basis, v @ ph.basis, a @ ph.basis]
        with np.errstate(divide='ignore', invalid='ignore'):
            jerk = np.where(steps[:, None] > 0.0, np.diff(st[2], axis=0) / steps[:, None], 0.0)
        out.append(st + [jerk])
    return out


def _build(chain, motion, lam, limits, input_radii):
    """Return the Trajectory of the motion with time scaled by lam >= 1."""
    dim = chain.points.shape[1]
    builder = PieceBuilder(dim)
    for ph, (steps, knots, jerk) in zip(chain.phases, motion):
        keep = steps > 0.0
        dur = (steps * lam)[keep].tolist()
        rows = [np.stack([knots[:-1, 0, c], knots[:-1, 1, c] / lam,
                          0.5 * knots[:-1, 2, c] / lam ** 2,
                          jerk[:, c] / (6.0 * lam ** 3)], axis=1)[keep]
                for c in range(ph.dim)]
        if ph.kind == 'segment':
            builder.add_track('segment', ph.index, chain.points[ph.index], dur,
                              chain.dirs[ph.index], [tuple(r) for r in rows[0]])
        else:
            second = ((ph.basis[:, 1], [tuple(r) for r in rows[1]]) if ph.dim > 1
                      else (None, None))
            builder.add_track('blend', ph.index, chain.points[ph.index], dur, ph.basis[:, 0],
                              [tuple(r) for r in rows[0]], *second)
    durations, coeffs, kinds, indices = builder.build()
    return Trajectory(durations, coeffs, kinds, indices, chain.points, input_radii, limits,
                      'optimal')


def motion_peaks(chain, motion, limits):
    """
    Return exact peak |v|, |a|, |j| per axis over the limits of a phase motion.

    motion: as from :func:`.phase_motion.exact_motion`; a dict as
    Trajectory.limit_report gives.
    """
    vmax, amax, jmax = limits_of(limits)
    axes = [(chain.dirs[ph.index][:, None] if ph.kind == 'segment' else ph.basis,
             vmax, amax, jmax) for ph in chain.phases]
    v, a, j = exact_peaks(axes, motion)
    return {'velocity': v, 'acceleration': a, 'jerk': j}


def limits_of(lim):
    """Return the (vmax, amax, jmax) arrays (D,) of a Limits."""
    return (np.asarray(lim.velocity, dtype=float), np.asarray(lim.acceleration, dtype=float),
            np.asarray(lim.jerk, dtype=float))


def time_scale(report):
    """Return the least lam >= 1 that brings a limit report within the limits."""
    return scale_factor(report['velocity'], report['acceleration'], report['jerk'])


def _geometry_ok(chain, traj, balls, per_piece=16):
    """Check densely that blends stay in their balls and segments on their lines."""
    t = traj.dense_times(per_piece)
    x = traj.sample(t)[0]
    for kind, index, t0, t1 in traj.intervals:
        sel = (t >= t0) & (t <= t1)
        pts = x[sel]
        if kind == 'blend':
            for axes, radius in balls[index]:
                dist = np.linalg.norm(pts[:, axes] - chain.points[index, axes], axis=1)
                if np.any(dist > radius * (1.0 + GEOMETRY_TOL) + 1e-12):
                    return False
        else:
            rel = pts - chain.points[index]
            s = rel @ chain.dirs[index]
            off = np.linalg.norm(rel - s[:, None] * chain.dirs[index], axis=1)
            scale = 1e-9 * (1.0 + np.abs(chain.points).max())
            if (np.any(off > scale) or np.any(s < -scale)
                    or np.any(s > chain.lengths[index] + scale)):
                return False
    return True


def plan_optimal(geometry, limits, fast, balls=None, peaks=None):
    """
    Return the optimal-mode Trajectory through a cleaned Geometry, never slower than fast.

    geometry: the planner's Geometry (points (M, D), eps_in, eps_out (M,),
    input_radii, corner_limits); limits: Limits (D axes); fast: the fast
    plan of the same geometry (the seed and the fallback).  balls: None (one
    ball of radius min(eps_in, eps_out) over all axes at each corner) or a
    list (M) of lists of (axes index array, radius): the regions a blend
    must stay in.  peaks: None or a function Trajectory -> limit report
    (the pose planner's true angular rates); the exact cubic peaks are
    always taken too.  The result has ``fallback``: None, or why the fast
    plan was returned instead (then its mode is 'optimal' too).
    """
    points = geometry.points
    m_count = len(points)
    dim = points.shape[1]
    if balls is None:
        radius = np.minimum(geometry.eps_in, geometry.eps_out)
        balls = [[(np.arange(dim), float(radius[m]))] if 0 < m < m_count - 1 and radius[m] > 0
                 else [] for m in range(m_count)]

    def corner_limits(m):
        special = geometry.corner_limits
        if special is not None and special[m] is not None:
            return tuple(np.asarray(x, dtype=float) for x in special[m])
        return limits_of(limits)

    def fallback(reason):
        fast.mode = 'optimal'
        fast.fallback = reason
        return fast

    chain = _Chain(points, geometry.eps_in, geometry.eps_out, balls, corner_limits, limits, fast)
    if not any(ph.kind == 'blend' for ph in chain.phases):
        # Rest to rest on every segment: fast's jerk-limited profiles are the optimum.
        return fallback(None)
    found = _attempt(chain, fast, limits, geometry.input_radii, balls, peaks)
    if isinstance(found, str) and chain.points_at:
        # The point junctions' chain has other seed steps: where they fail, the chain with
        # a segment phase at every touching point (a restriction of the problem) may not.
        chain = _Chain(points, geometry.eps_in, geometry.eps_out, balls, corner_limits, limits,
                       fast, touching=False)
        found = _attempt(chain, fast, limits, geometry.input_radii, balls, peaks)
    if isinstance(found, str):
        return fallback(found)
    found.fallback = None
    return found


def _attempt(chain, fast, limits, input_radii, balls, peaks):
    """Return the optimised Trajectory of a chain, or why it failed (str; see plan_optimal)."""
    try:
        found = _optimise_windows(chain, fast)
        if found is None:
            return "no feasible LP from the fast plan's durations"
        motion = exact_motion(chain.phases, found[1], found[0])
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        # The solver or the repair failed numerically: never worse than fast.
        return f'the optimiser failed: {exc}'
    lam = time_scale(motion_peaks(chain, motion, limits))
    traj = _build(chain, motion, 1.0, limits, input_radii)
    if peaks is not None:
        lam = max(lam, time_scale(peaks(traj)))
    if lam > 1.0:
        traj = _build(chain, motion, lam, limits, input_radii)
    if not _geometry_ok(chain, traj, balls):
        return 'the optimised blend left its sphere in the dense check'
    if traj.duration >= fast.duration:
        return 'the optimiser found nothing faster than fast'
    return traj
