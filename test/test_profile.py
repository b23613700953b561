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
Tests of the 1-D jerk-limited segment profile against Ruckig and brute force.

Ruckig (1 DOF, position interface, zero start/target acceleration) is the
time-optimal reference; durations must agree to 1e-9 relative. Ruckig 0.19
has numerical quirks that this suite found; each fall-back below is
asserted to apply only to its own situation, counted, and kept below 1 %:

* end-position slack: Ruckig accepts a profile whose end position misses the
  target by up to 1e-8 m (its absolute ``p_precision``); the duration is then
  compared with our profile for the position Ruckig actually reached.
* short phases: with a phase of <~ 1e-5 s (jerk limits >~ 1e5) Ruckig can
  raise "error in step 1" or return a valid but slower profile (it misses
  the optimum). The same problem with time rescaled (v/k, a/k^2, j/k^3,
  durations k times longer, k = 1/duration) is solved correctly, so that is
  the reference there, and ours must be the faster of the raw two.
* a boundary speed exactly at vmax with a cruise of ~1e-6 of the duration:
  Ruckig raises "error in step 1"; the closed-form cruise duration is exact.
* length exactly at the direct-ramp distance: rounding puts the target just
  outside the profile Ruckig finds first and in ~15 % of cases it returns a
  slower profile that undershoots and reverses; that family is tested
  against the closed form only.

Also seen, within the 1e-9 budget: pure cruises (v0 = v1 = vmax) of a few
nanometres differ from Ruckig by up to ~1e-11 relative; ours is L/vmax to
rounding, Ruckig's is not. Every other family agrees to ~1e-14.
"""

import math

from hypothesis import assume, given, settings
from hypothesis import strategies as st
import numpy as np
from pickplace_ros.planner.profile import (
    max_reachable_speed, min_start_speed, peak_speed, ramp_distance, ramp_time,
    segment_profile, SegmentProfile, track_limits)
import pytest
import ruckig

RTOL = 1e-9


# --- reference formulas, written independently of the module under test -----------------------

def ref_ramp_time(dv, a, j):
    """Time-optimal ramp time (s) for |dv| (m/s), vectorised."""
    dv = np.abs(np.asarray(dv, dtype=float))
    return np.where(dv >= a * a / j, dv / a + a / j, 2.0 * np.sqrt(dv / j))


def ref_ramp_distance(u, w, a, j):
    """Distance (m) of the ramp u -> w (m/s), vectorised."""
    return 0.5 * (np.asarray(u) + np.asarray(w)) * ref_ramp_time(np.asarray(w) - u, a, j)


def ref_cruise_duration(length, v0, v1, vm, a, j):
    """Duration (s) when a cruise at vm fits, else None."""
    ramps = float(ref_ramp_distance(v0, vm, a, j) + ref_ramp_distance(v1, vm, a, j))
    if ramps > length:
        return None
    return float(ref_ramp_time(vm - v0, a, j) + ref_ramp_time(vm - v1, a, j)) + (
        length - ramps) / vm


# --- Ruckig -------------------------------------------------------------------------------------

_OTG = ruckig.Ruckig(1)


def ruckig_solve(length, v0, v1, vm, a, j):
    """Return (duration s, end position m, end velocity m/s) of Ruckig's 1-DOF solution."""
    inp = ruckig.InputParameter(1)
    inp.current_position = [0.0]
    inp.current_velocity = [v0]
    inp.current_acceleration = [0.0]
    inp.target_position = [length]
    inp.target_velocity = [v1]
    inp.target_acceleration = [0.0]
    inp.max_velocity = [vm]
    inp.max_acceleration = [a]
    inp.max_jerk = [j]
    traj = ruckig.Trajectory(1)
    result = _OTG.calculate(inp, traj)
    assert result == ruckig.Result.Working
    p, v, _ = traj.at_time(traj.duration)
    return traj.duration, p[0], v[0]


def ruckig_rescaled_duration(length, v0, v1, vm, a, j, t_scale):
    """Return Ruckig's duration (s) of the same problem solved with time in units of t_scale."""
    k = 1.0 / t_scale
    duration, _, _ = ruckig_solve(length, v0 / k, v1 / k, vm / k, a / k ** 2, j / k ** 3)
    return duration / k


# --- case generation ----------------------------------------------------------------------------

RAMP_KINDS = ('jerk', 'accel')


def constructed_case(rng):
    """
    Return (family, (length, v0, v1, vmax, a, j)) built to lie in a chosen family, or None.

    family = (cruise?, kind of ramp v0 -> vp, kind of ramp vp -> v1) with kinds
    'none' (zero-size ramp), 'jerk' (a-limit not reached), 'accel'.
    """
    cruise = bool(rng.integers(2))
    kinds = [RAMP_KINDS[rng.integers(2)], RAMP_KINDS[rng.integers(2)]]
    vm = 10.0 ** rng.uniform(-2, 1)
    a = 10.0 ** rng.uniform(-1, 2)
    vp = vm if cruise else vm * rng.uniform(0.05, 0.999)
    ends = [0.0 if rng.random() < 0.15 else vp * rng.uniform(0.0, 0.95) for _ in range(2)]
    if cruise and rng.random() < 0.1:
        ends[rng.integers(2)] = vm
    dvs = [vp - e for e in ends]
    # c = a^2/j decides the ramp kinds: jerk-limited iff dv < c.
    lo = max(1e-3 * min(d for d in dvs if d > 0), a * a / 1e6)
    hi = min(1e3 * max(dvs), a * a / 1e-1)
    for d, kind in zip(dvs, kinds):
        if d > 0 and kind == 'jerk':
            lo = max(lo, d * 1.001)
        elif d > 0:
            hi = min(hi, d * 0.999)
    if lo >= hi:
        return None
    j = a * a / 10.0 ** rng.uniform(math.log10(lo), math.log10(hi))
    v0, v1 = ends
    length = float(ref_ramp_distance(v0, vp, a, j) + ref_ramp_distance(v1, vp, a, j))
    if cruise:
        ramps_time = float(ref_ramp_time(vp - v0, a, j) + ref_ramp_time(vp - v1, a, j))
        length += vp * ramps_time * 10.0 ** rng.uniform(-3, 1)
    else:
        # Keep the peak strictly between the two kinds' thresholds: nothing more to do, vp < vm.
        pass
    family = ('cruise' if cruise else 'no-cruise',
              'up-' + ('none' if dvs[0] <= 0 else kinds[0]),
              'down-' + ('none' if dvs[1] <= 0 else kinds[1]))
    return family, (length, v0, v1, vm, a, j)


def random_case(rng):
    """Return (length, v0, v1, vmax, a, j) with uniform speeds (exact 0 and vmax included)."""
    vm = 10.0 ** rng.uniform(-2, 1)
    a = 10.0 ** rng.uniform(-1, 2)
    j = 10.0 ** rng.uniform(-1, 6)
    v0, v1 = (float(rng.choice([0.0, vm, rng.uniform(0.0, vm), rng.uniform(0.0, vm)]))
              for _ in range(2))
    direct = float(ref_ramp_distance(min(v0, v1), max(v0, v1), a, j))
    full = float(ref_ramp_distance(v0, vm, a, j) + ref_ramp_distance(v1, vm, a, j))
    span = max(1.5 * full - direct, 1e-3 * vm * a / j)
    length = direct + span * rng.uniform(1e-6, 1.0) ** 2
    return length, v0, v1, vm, a, j


@pytest.fixture(scope='module')
def cases():
    """Return a list of (family or None, args) with >= 2,000 constructed and 1,000 random cases."""
    rng = np.random.default_rng(20260512)
    out = []
    while len(out) < 2400:
        made = constructed_case(rng)
        if made is not None:
            out.append(made)
    for _ in range(1000):
        out.append((None, random_case(rng)))
    return out


def profile_family(prof, a, j):
    """Classify a computed profile (for counting only) as (cruise, up-kind, down-kind)."""
    d = prof.durations
    total = prof.duration

    def kind(t_jerk, t_acc):
        if t_jerk <= 1e-9 * total:
            return 'none'
        return 'accel' if t_acc > 1e-9 * total else 'jerk'

    return ('cruise' if d[3] > 1e-9 * total else 'no-cruise',
            'up-' + kind(d[0], d[1]), 'down-' + kind(d[4], d[5]))


# --- independent check of the sampled output ----------------------------------------------------

def integrate_table(durations, jerks, v0, t):
    """Integrate the jerk of the phase table exactly; return s, v, a at times t (ndarrays)."""
    t = np.asarray(t, dtype=float)
    s_out = np.zeros_like(t)
    v_out = np.full_like(t, v0)
    a_out = np.zeros_like(t)
    t0, s, v, acc = 0.0, 0.0, float(v0), 0.0
    for dur, jk in zip(durations, jerks):
        t1 = t0 + dur
        inside = (t >= t0) & (t <= t1)
        dt = t[inside] - t0
        s_out[inside] = s + v * dt + acc * dt ** 2 / 2 + jk * dt ** 3 / 6
        v_out[inside] = v + acc * dt + jk * dt ** 2 / 2
        a_out[inside] = acc + jk * dt
        s, v, acc = (s + v * dur + acc * dur ** 2 / 2 + jk * dur ** 3 / 6,
                     v + acc * dur + jk * dur ** 2 / 2, acc + jk * dur)
        t0 = t1
    return s_out, v_out, a_out


def check_profile(prof, length, v0, v1, vm, a, j, s_rtol=1e-12):
    """Assert the invariants of a profile from its sampled output."""
    assert isinstance(prof, SegmentProfile)
    assert prof.durations.shape == (7,) and prof.jerks.shape == (7,)
    assert np.all(prof.durations >= 0.0)
    total = prof.duration
    assert math.isclose(total, float(prof.durations.sum()))
    bounds = np.concatenate([[0.0], np.cumsum(prof.durations)])
    t = np.unique(np.concatenate([np.linspace(0.0, total, 2001), bounds]))
    s, v, acc, jerk = prof.sample(t)
    assert s.shape == t.shape and jerk.shape == t.shape
    s_ref, v_ref, a_ref = integrate_table(prof.durations, prof.jerks, v0, t)
    scale_s = max(length, vm * total, 1e-300)
    # Rounding of t - t_phase_start in the reference grows with the duration.
    eps = np.finfo(float).eps
    assert np.max(np.abs(s - s_ref)) <= 1e-12 * scale_s
    assert np.max(np.abs(v - v_ref)) <= 1e-12 * vm + 16 * eps * a * total
    assert np.max(np.abs(acc - a_ref)) <= 1e-12 * a + 16 * eps * j * total
    # limits
    assert np.all(v <= vm * (1 + RTOL)) and np.all(v >= -RTOL * vm)
    assert np.all(np.abs(acc) <= a * (1 + RTOL))
    assert np.all(np.abs(jerk) <= j * (1 + RTOL))
    bs, bv, ba = prof.boundary_states()
    assert bs.shape == bv.shape == ba.shape == (8,)
    assert np.all(bv <= vm * (1 + RTOL)) and np.all(np.abs(ba) <= a * (1 + RTOL))
    # boundary conditions
    s_end, v_end, a_end, _ = prof.sample(np.array([0.0, total, 2.0 * total + 1.0]))
    assert s_end[0] == 0.0 and v_end[0] == pytest.approx(v0, abs=1e-14 * vm)
    assert abs(s_end[1] - length) <= s_rtol * max(length, 1e-300) + 1e-300
    assert abs(v_end[1] - v1) <= 1e-12 * vm
    assert abs(a_end[0]) <= 1e-12 * a and abs(a_end[1]) <= 1e-12 * a
    assert s_end[2] == s_end[1]  # clipped
    assert abs(bs[-1] - s_end[1]) <= 1e-15 * scale_s
    # s non-decreasing
    assert np.all(np.diff(s) >= -1e-13 * scale_s)
    if total == 0.0:
        return
    # continuity of s, v and a by finite differences across the whole profile
    h = 1e-6 * total
    tc = np.clip(t, h, total - h)
    sp, vp, ap, _ = prof.sample(tc + h)
    sm, vm_, am, _ = prof.sample(tc - h)
    s0, v_0, a_0, _ = prof.sample(tc)
    tol_v = j * h * h + 4 * eps * scale_s / h
    assert np.max(np.abs((sp - sm) / (2 * h) - v_0)) <= tol_v
    tol_a = j * h + 4 * eps * vm / h
    assert np.max(np.abs((vp - vm_) / (2 * h) - a_0)) <= tol_a
    assert np.max(np.abs(ap - am)) <= 2 * j * h * (1 + 1e-6) + 4 * eps * a


# --- Ruckig comparison --------------------------------------------------------------------------

def shortest_phase(prof):
    """Return the shortest phase (s) that is not a rounding residual (> 1e-12 s)."""
    d = prof.durations
    return float(d[d > 1e-12].min()) if np.any(d > 1e-12) else 0.0


def compare_with_ruckig(args, prof):
    """Return the outcome label of one Ruckig comparison, asserting the duration agrees."""
    length, v0, v1, vm, a, j = args
    ours = prof.duration
    try:
        t_rk, p_rk, _ = ruckig_solve(*args)
    except ruckig.RuckigError:
        t_rk = p_rk = None
    if t_rk is not None and abs(ours - t_rk) <= RTOL * t_rk:
        return 'exact'
    if t_rk is not None and abs(p_rk - length) > 1e-12 * length:
        # Quirk: Ruckig stopped short (or past) by up to its 1e-8 m position tolerance.
        assert abs(p_rk - length) <= 1e-8 + 1e-12 * length, args
        ours_there = segment_profile(p_rk, v0, v1, vm, a, j).duration
        assert ours_there == pytest.approx(t_rk, rel=RTOL), args
        return 'ruckig-position-slack'
    if t_rk is None and (v0 == vm or v1 == vm) and ref_cruise_duration(*args) is not None:
        # Quirk: a boundary speed at vmax plus a tiny cruise; the closed form is exact there.
        assert ours == pytest.approx(ref_cruise_duration(*args), rel=1e-12)
        return 'ruckig-error-cruise-at-vmax'
    # Quirk: a phase of <~ 1e-5 s. Ruckig fails or returns a slower profile; with the time unit
    # rescaled to the duration it solves the same problem, and ours must be the faster one.
    assert shortest_phase(prof) < 1e-4, (args, ours, t_rk)
    assert t_rk is None or ours < t_rk, (args, ours, t_rk)
    t_scaled = ruckig_rescaled_duration(*args, ours)
    assert ours == pytest.approx(t_scaled, rel=RTOL), (args, ours, t_rk, t_scaled)
    return 'ruckig-short-phase-rescaled'


def test_duration_matches_ruckig(cases):
    outcomes = {}
    families = {}
    worst = 0.0
    boundary_hits = {'v0=0': 0, 'v1=0': 0, 'v0=vmax': 0, 'v1=vmax': 0}
    for family, args in cases:
        length, v0, v1, vm, a, j = args
        assert length >= ref_ramp_distance(min(v0, v1), max(v0, v1), a, j)  # feasible only
        prof = segment_profile(*args)
        label = compare_with_ruckig(args, prof)
        outcomes[label] = outcomes.get(label, 0) + 1
        if label == 'exact':
            t_rk = ruckig_solve(*args)[0]
            worst = max(worst, abs(prof.duration - t_rk) / t_rk)
        fam = profile_family(prof, a, j)
        if family is not None:
            # The construction and the solved profile must agree on the family.
            assert fam == family, (args, fam, family)
        families[fam] = families.get(fam, 0) + 1
        boundary_hits['v0=0'] += v0 == 0.0
        boundary_hits['v1=0'] += v1 == 0.0
        boundary_hits['v0=vmax'] += v0 == vm
        boundary_hits['v1=vmax'] += v1 == vm
    print('Ruckig outcomes:', outcomes, 'max rel. error (exact):', worst)
    print('families:', families, 'boundaries:', boundary_hits)
    assert worst <= RTOL
    # Quirk fall-backs must stay rare, or they would hide a real disagreement.
    assert outcomes['exact'] >= 0.99 * len(cases)
    for cruise in ('cruise', 'no-cruise'):
        for up in RAMP_KINDS:
            for down in RAMP_KINDS:
                assert families.get((cruise, 'up-' + up, 'down-' + down), 0) > 100
    for up in RAMP_KINDS:
        assert families.get(('cruise', 'up-' + up, 'down-none'), 0) > 100
        assert families.get(('cruise', 'up-none', 'down-' + up), 0) > 100
    assert min(boundary_hits.values()) > 100


def test_direct_ramp_boundary_against_closed_form():
    # length exactly the direct-ramp distance (Ruckig is unreliable exactly there, see above).
    rng = np.random.default_rng(5)
    for _ in range(500):
        vm = 10.0 ** rng.uniform(-2, 1)
        a = 10.0 ** rng.uniform(-1, 2)
        j = 10.0 ** rng.uniform(-1, 5)
        v0, v1 = (float(rng.choice([0.0, vm, rng.uniform(0.0, vm)])) for _ in range(2))
        length = float(ref_ramp_distance(min(v0, v1), max(v0, v1), a, j))
        prof = segment_profile(length, v0, v1, vm, a, j)
        assert prof.duration == pytest.approx(float(ref_ramp_time(v1 - v0, a, j)), rel=1e-12)
        assert prof.vpeak == max(v0, v1)
        check_profile(prof, length, v0, v1, vm, a, j)
        if 0.0 < v0 < vm and 0.0 < v1 < vm and v0 != v1:
            # Slightly longer: the tiny ramp above max(v0, v1) is solved, not cut off.
            longer = length * (1.0 + 1e-6)
            t_rk, p_rk, _ = ruckig_solve(longer, v0, v1, vm, a, j)
            if abs(p_rk - longer) <= 1e-12 * longer:
                t_ours = segment_profile(longer, v0, v1, vm, a, j).duration
                assert t_ours <= t_rk * (1 + RTOL)


def test_sampled_output_invariants(cases):
    for _, args in cases[::3]:
        check_profile(segment_profile(*args), *args)


# --- degenerate inputs and errors ---------------------------------------------------------------

def test_degenerate_profiles():
    a, j = 2.0, 30.0
    prof = segment_profile(0.0, 0.0, 0.0, 1.0, a, j)
    assert prof.duration == 0.0 and prof.vpeak == 0.0
    check_profile(prof, 0.0, 0.0, 0.0, 1.0, a, j)
    prof = segment_profile(0.0, 0.4, 0.4, 1.0, a, j)
    assert prof.duration == 0.0
    check_profile(prof, 0.0, 0.4, 0.4, 1.0, a, j)
    prof = segment_profile(7.0, 1.0, 1.0, 1.0, a, j)  # pure cruise
    assert prof.duration == pytest.approx(7.0, rel=1e-15)
    assert np.all(prof.durations[[0, 1, 2, 4, 5, 6]] == 0.0)
    check_profile(prof, 7.0, 1.0, 1.0, 1.0, a, j)
    prof = segment_profile(3.0, 0.0, 0.0, 1.0, a, j)  # rest to rest
    assert prof.duration == pytest.approx(ruckig_solve(3.0, 0.0, 0.0, 1.0, a, j)[0], rel=RTOL)
    check_profile(prof, 3.0, 0.0, 0.0, 1.0, a, j)
    tiny = segment_profile(1e-12, 0.0, 0.0, 1.0, a, j)  # cube-root regime
    assert tiny.duration == pytest.approx(4.0 * (1e-12 / (2 * j)) ** (1 / 3), rel=1e-12)
    check_profile(tiny, 1e-12, 0.0, 0.0, 1.0, a, j)


def test_infeasible_raises():
    a, j, vm = 2.0, 30.0, 1.5
    direct = float(ref_ramp_distance(0.0, 1.2, a, j))
    for v0, v1 in ((1.2, 0.0), (0.0, 1.2)):
        with pytest.raises(ValueError):
            segment_profile(direct * (1 - 1e-6), v0, v1, vm, a, j)
        with pytest.raises(ValueError):
            peak_speed(direct * (1 - 1e-6), v0, v1, vm, a, j)
        # Within the 1e-9 rounding band: the direct ramp.
        prof = segment_profile(direct * (1 - 1e-10), v0, v1, vm, a, j)
        assert prof.vpeak == 1.2 and prof.durations[3] == 0.0
        check_profile(prof, direct, v0, v1, vm, a, j, s_rtol=2e-10)
    for bad in ((1.0, 1.6, 0.0, vm, a, j), (1.0, 0.0, 1.6, vm, a, j), (-1.0, 0.0, 0.0, vm, a, j),
                (1.0, 0.0, 0.0, vm, 0.0, j), (1.0, 0.0, 0.0, vm, a, -1.0),
                (1.0, -0.1, 0.0, vm, a, j), (math.nan, 0.0, 0.0, vm, a, j)):
        with pytest.raises(ValueError):
            segment_profile(*bad)
    with pytest.raises(ValueError):
        max_reachable_speed(1.6, 1.0, vm, a, j)
    assert max_reachable_speed(vm * (1 + 1e-15), 1.0, vm, a, j) == vm  # rounding is accepted
    with pytest.raises(ValueError):
        min_start_speed(1.6, 1.0, vm, a, j)


# --- ramp formulas and solvers ------------------------------------------------------------------

def test_ramp_time_and_distance():
    a, j = 2.0, 8.0  # a^2/j = 0.5
    assert ramp_time(0.5, a, j) == pytest.approx(0.5 / a + a / j)
    assert ramp_time(0.5, a, j) == pytest.approx(2 * math.sqrt(0.5 / j))
    assert ramp_time(0.2, a, j) == pytest.approx(2 * math.sqrt(0.2 / j))
    assert ramp_time(-0.2, a, j) == ramp_time(0.2, a, j)
    assert ramp_time(3.0, a, j) == pytest.approx(3.0 / a + a / j)
    assert ramp_distance(0.3, 1.1, a, j) == pytest.approx(0.7 * ramp_time(0.8, a, j))
    assert ramp_distance(1.1, 0.3, a, j) == ramp_distance(0.3, 1.1, a, j)


def _limits(rng):
    return 10.0 ** rng.uniform(-2, 1), 10.0 ** rng.uniform(-1, 2), 10.0 ** rng.uniform(-1, 5)


def test_max_reachable_speed_against_dense_scan():
    rng = np.random.default_rng(11)
    for _ in range(300):
        vm, a, j = _limits(rng)
        v_from = float(rng.choice([0.0, vm, rng.uniform(0, vm)]))
        length = float(ref_ramp_distance(v_from, vm, a, j)) * rng.uniform(0.0, 1.3)
        got = max_reachable_speed(v_from, length, vm, a, j)
        grid = np.linspace(v_from, vm, 100001)
        fits = ref_ramp_distance(v_from, grid, a, j) <= length
        brute = grid[fits].max()
        step = grid[1] - grid[0] if vm > v_from else 0.0
        assert brute - 1e-12 * vm <= got <= brute + step + 1e-12 * vm
        if got < vm:
            assert float(ref_ramp_distance(v_from, got, a, j)) == pytest.approx(length, rel=1e-11)
        # time reversal: decelerating from `got` to v_from fits too
        assert ramp_distance(got, v_from, a, j) <= length * (1 + 1e-12) + 1e-300


def test_min_start_speed_against_dense_scan():
    rng = np.random.default_rng(12)
    non_monotone = 0
    for _ in range(400):
        vm, a, j = _limits(rng)
        v_end = float(rng.choice([vm, rng.uniform(0, vm)]))
        grid = np.linspace(0.0, v_end, 100001)
        dist = ref_ramp_distance(grid, v_end, a, j)
        peak = float(dist.max())
        if rng.random() < 0.3:
            length = rng.uniform(float(dist[0]), peak)  # the non-monotone band
        else:
            length = peak * rng.uniform(0.0, 1.1)
        got = min_start_speed(v_end, length, vm, a, j)
        too_far = dist > length
        brute = grid[too_far].max() if too_far.any() else 0.0
        step = grid[1] - grid[0]
        assert brute - 1e-12 * vm <= got <= brute + step + 1e-12 * vm
        # every start speed in [got, v_end] reaches v_end
        assert np.all(dist[grid >= got] <= length * (1 + 1e-12))
        if got > 0.0:
            assert float(ref_ramp_distance(got, v_end, a, j)) == pytest.approx(length, rel=1e-10)
            if dist[0] <= length:
                non_monotone += 1  # v0 = 0 would fit, but the start speeds between do not
    assert non_monotone > 50


def test_min_start_speed_peak_locations():
    # Jerk-limited: the ramp distance to v_end peaks at v0 = v_end/3 (dv = 2 v_end/3).
    a, j, v_end = 100.0, 1.0, 1.0
    length = float(ref_ramp_distance(v_end / 3, v_end, a, j))
    assert min_start_speed(v_end, length * (1 + 1e-12), 2.0, a, j) == 0.0
    assert min_start_speed(v_end, length * (1 - 1e-6), 2.0, a, j) > v_end / 3
    assert min_start_speed(v_end, 0.0, 2.0, a, j) == v_end
    # Acceleration-limited: the peak is at v0 = a^2/(2j).
    a, j, v_end = 1.0, 10.0, 3.0
    length = float(ref_ramp_distance(a * a / (2 * j), v_end, a, j))
    assert min_start_speed(v_end, length * (1 + 1e-12), 4.0, a, j) == 0.0
    assert min_start_speed(v_end, length * (1 - 1e-6), 4.0, a, j) > a * a / (2 * j)


def test_peak_speed():
    rng = np.random.default_rng(13)
    for _ in range(300):
        vm, a, j = _limits(rng)
        v0, v1 = (float(rng.choice([0.0, vm, rng.uniform(0, vm)])) for _ in range(2))
        direct = float(ref_ramp_distance(min(v0, v1), max(v0, v1), a, j))
        full = float(ref_ramp_distance(v0, vm, a, j) + ref_ramp_distance(v1, vm, a, j))
        length = direct + (1.2 * full - direct) * rng.uniform()
        vp = peak_speed(length, v0, v1, vm, a, j)
        assert max(v0, v1) <= vp <= vm
        assert vp == segment_profile(length, v0, v1, vm, a, j).vpeak
        ramps = float(ref_ramp_distance(v0, vp, a, j) + ref_ramp_distance(v1, vp, a, j))
        if vp < vm:
            assert ramps == pytest.approx(length, rel=1e-12)
        else:
            assert ramps <= length * (1 + 1e-12)


def test_track_limits():
    vmax, amax, jmax = np.array([1.0, 2.0, 4.0]), np.array([10.0, 20.0, 5.0]), 100.0
    assert track_limits([0.0, 3.0, 0.0], vmax, amax, jmax) == (2.0, 20.0, 100.0)
    v, a, j = track_limits([1.0, 1.0, 0.0], vmax, amax, jmax)
    r2 = math.sqrt(2.0)
    assert (v, a, j) == pytest.approx((r2, 10 * r2, 100 * r2))
    v, a, j = track_limits([0.0, 1e-14, -2.0], vmax, amax, jmax)  # tiny component ignored
    assert (v, a, j) == pytest.approx((4.0, 5.0, 100.0))
    with pytest.raises(ValueError):
        track_limits([0.0, 0.0, 0.0], vmax, amax, jmax)
    # The projected limits hold per axis: |v e_i| <= vmax_i with equality on one axis.
    e = np.array([0.3, -0.5, 0.8])
    v, a, j = track_limits(e, vmax, amax, jmax)
    unit = np.abs(e) / np.linalg.norm(e)
    for lim, axis in ((v, vmax), (a, amax), (j, np.full(3, jmax))):
        assert np.all(lim * unit <= axis * (1 + 1e-15))
        assert np.isclose(np.max(lim * unit / axis), 1.0)


# --- property test ------------------------------------------------------------------------------

fractions = st.one_of(st.just(0.0), st.just(1.0), st.floats(0.0, 1.0))


@settings(max_examples=300, deadline=None)
@given(vm=st.floats(1e-2, 10.0), a=st.floats(1e-1, 100.0), j=st.floats(1e-1, 1e5),
       f0=fractions, f1=fractions, fl=st.floats(0.0, 2.0))
def test_profile_properties(vm, a, j, f0, f1, fl):
    v0, v1 = f0 * vm, f1 * vm
    direct = float(ref_ramp_distance(min(v0, v1), max(v0, v1), a, j))
    full = float(ref_ramp_distance(v0, vm, a, j) + ref_ramp_distance(v1, vm, a, j))
    length = direct + fl * max(full - direct, 0.0) + (fl > 1.5) * fl * vm
    assume(math.isfinite(length))
    prof = segment_profile(length, v0, v1, vm, a, j)
    check_profile(prof, length, v0, v1, vm, a, j)
    ref = ref_cruise_duration(length, v0, v1, vm, a, j)
    if ref is not None:
        assert prof.duration == pytest.approx(ref, rel=1e-12)
    vp = prof.vpeak
    assert max(v0, v1) <= vp <= vm
    # Optimality within the family: any lower peak cannot cover the length without a cruise
    # that costs more time than the peak it saved.
    if vp > max(v0, v1) and length > 0.0:
        lower = max(v0, v1) + 0.5 * (vp - max(v0, v1))
        ramps = float(ref_ramp_distance(v0, lower, a, j) + ref_ramp_distance(v1, lower, a, j))
        t_lower = float(ref_ramp_time(lower - v0, a, j) + ref_ramp_time(lower - v1, a, j)) + (
            length - ramps) / lower
        assert prof.duration <= t_lower * (1 + 1e-12)


def test_reached_speed_fits_its_length_exactly():
    # CI seed (normal mode, 28 waypoints in 5-D): the speed reached over the segment left
    # between two blends was 3.3e-12 m/s from its start speed, and its ramp, recomputed by
    # segment_profile from the two speeds, needed 1.6e-15 m more than the segment had.
    rng = np.random.default_rng(5)
    cases = [(0.08472298459865696, 4.3e-8, 1.0, 5.0, 50.0)]
    for _ in range(2000):
        vm, a, j = _limits(rng)
        cases.append((float(rng.uniform(0.0, vm)), vm * 10.0 ** rng.uniform(-9, 1), vm, a, j))
    for v_from, length, vm, a, j in cases:
        got = max_reachable_speed(v_from, length, vm, a, j)
        assert ramp_distance(v_from, got, a, j) <= length, (v_from, length, vm, a, j)
        # Both ways round, as the sweeps hand it over: no slack needed.
        segment_profile(length, got, v_from, vm, a, j)
        segment_profile(length, v_from, got, vm, a, j)
    direct = ramp_distance(0.08472298459865696, 0.08472298460191659, 5.0, 50.0)
    with pytest.raises(ValueError, match='segment too short'):
        segment_profile(direct - 1e-11, 0.08472298460191659, 0.08472298459865696, 1.0, 5.0, 50.0)
