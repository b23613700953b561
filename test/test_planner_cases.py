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

"""Worked cases in the spirit of seed 000's simulations, input errors, API shapes."""

import math
import os

import numpy as np
from pickplace_ros.cli import load_problem
from pickplace_ros.planner import blend_laws, BlendLaw, Limits, MODES, plan, PlanningError
from pickplace_ros.planner.sampling import END_GAP_S, uniform_times
import pytest
import ruckig
import trajcheck

EXAMPLES = os.path.join(os.path.dirname(__file__), '..', 'config', 'examples')


def _example(name):
    return load_problem(os.path.join(EXAMPLES, name))


def test_five_points_2d_duplicate_and_overlapping_radii():
    pts, radii, limits = _example('five_points_2d.yaml')
    trajs = trajcheck.plan_every_mode(pts, radii, limits)
    fast = trajs['fast']
    # The duplicate (input 2 repeats input 1) is dropped, keeping the larger radius 0.35;
    # segment 1 (length 0.5) holds radii 0.35 + 0.3: both shrink by 0.5 / 0.65, then
    # 0.2692 is clamped to half of the adjacent segments (0.25).
    assert len(fast.waypoints) == 4
    expected = [0.0, 0.25, 0.25, 0.3 * 0.5 / 0.65, 0.0]
    np.testing.assert_allclose(fast.effective_blend_radii, expected, rtol=1e-12)
    assert fast.duration < trajs['stop'].duration < trajs['normal'].duration


def test_seven_points_3d_short_segment():
    pts, radii, limits = _example('seven_points_3d.yaml')
    trajs = trajcheck.plan_every_mode(pts, radii, limits)
    fast = trajs['fast']
    # The 2.2 cm segment (waypoints 3 -> 4) cannot be crossed at full speed: the
    # speed there stays far below the track limit, and the blends before it are
    # slowed down accordingly (back-propagation), yet the motion stays continuous.
    (t0, t1), = [(a, b) for kind, i, a, b in fast.intervals if kind == 'segment' and i == 3]
    _, v, _, _ = fast.sample(np.linspace(t0, t1, 50))
    assert np.linalg.norm(v, axis=1).max() < 0.5
    assert fast.duration < trajs['stop'].duration
    assert fast.duration < trajs['normal'].duration


def test_zigzag_fast_beats_normal():
    pts, radii, limits = _example('zigzag.yaml')
    trajs = trajcheck.plan_every_mode(pts, radii, limits)
    ratio = trajs['fast'].duration / trajs['normal'].duration
    # Measured 1.748 s against 3.162 s (ratio 0.553): short segments, large blends.
    assert ratio < 0.6, ratio
    assert trajs['fast'].duration < trajs['stop'].duration


def _ruckig_rest_to_rest(length, v, a, j):
    otg = ruckig.Ruckig(1)
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [length]
    inp.current_velocity = inp.current_acceleration = [0.0]
    inp.target_velocity = inp.target_acceleration = [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
    traj = ruckig.Trajectory(1)
    assert otg.calculate(inp, traj) == ruckig.Result.Working
    return traj.duration


@pytest.mark.parametrize('seed', range(25))
def test_stop_mode_is_sum_of_ruckig_segments(seed):
    rng = np.random.default_rng(seed)
    dim = int(rng.integers(1, 7))
    n = int(rng.integers(2, 12))
    pts = rng.uniform(-1, 1, size=(n, dim))
    limits = Limits(rng.uniform(0.1, 2, dim), rng.uniform(0.5, 20, dim), rng.uniform(5, 200, dim))
    radii = rng.uniform(0, 0.3, n)
    traj = plan(pts, radii, limits, mode='stop')
    total = 0.0
    for q0, q1 in zip(pts[:-1], pts[1:]):
        d = q1 - q0
        length = float(np.linalg.norm(d))
        e = np.abs(d) / length
        nz = e > 1e-12
        total += _ruckig_rest_to_rest(length, *(float(np.min(lim[nz] / e[nz])) for lim in (
            limits.velocity, limits.acceleration, limits.jerk)))
    assert traj.duration == pytest.approx(total, rel=1e-9)
    trajcheck.check_all(traj, pts, radii, limits)


def test_colinear_waypoints_pass_straight():
    limits = Limits([1.0, 1.0], [5.0, 5.0], [50.0, 50.0])
    direct = plan([[0, 0], [1, 1]], [0, 0], limits)
    for mode in ('fast', 'normal', 'special'):
        via = plan([[0, 0], [0.25, 0.25], [0.5, 0.5], [1, 1]], [0, 0.1, 0.0, 0], limits,
                   mode=mode)
        assert via.duration == pytest.approx(direct.duration, rel=1e-12)
        np.testing.assert_array_equal(via.effective_blend_radii, 0.0)
    # ... except in stop mode, which stops at every waypoint.
    stop = plan([[0, 0], [0.5, 0.5], [1, 1]], [0, 0, 0], limits, mode='stop')
    halves = plan([[0, 0], [0.5, 0.5]], [0, 0], limits, mode='stop')
    assert stop.duration == pytest.approx(2 * halves.duration, rel=1e-12)


def test_reversal_and_one_axis():
    limits = Limits([1.0], [5.0], [50.0])
    pts = np.array([[0.0], [1.0], [0.2], [0.9]])
    for mode, traj in trajcheck.plan_every_mode(pts, [0, 0.3, 0.3, 0], limits).items():
        assert traj.duration > 0, mode


@pytest.mark.parametrize('waypoints, radii, needle', [
    ([], [], 'at least 2 waypoints'),
    ([[0, 0, 0]], [0], 'at least 2 waypoints'),
    ([[0, 0, 0], [1, 0, 0], [1, math.nan, 0]], [0, 0, 0], 'waypoint 2: coordinate 1 is nan'),
    ([[0, 0, 0], [math.inf, 0, 0], [1, 1, 0]], [0, 0, 0], 'waypoint 1: coordinate 0 is inf'),
    ([[0, 0, 0], [1e12, 0, 0], [1, 1, 0]], [0, 0, 0], 'waypoint 1: coordinate 0 = 1e+12'),
    ([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [0, -0.1, 0], 'waypoint 1: blend radius -0.1'),
    ([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [0, math.nan, 0], 'waypoint 1: blend radius nan'),
    ([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [0, 0, 0, 0], '4 blend radii for 3 waypoints'),
    ([[0, 0, 0], [0, 0, 0], [0, 0, 0]], [0, 0, 0], 'all 3 waypoints are the same point'),
    ([[0] * 7, [1] * 7], [0, 0], '7 axes'),
])
def test_invalid_input_names_the_problem(waypoints, radii, needle):
    dim = len(waypoints[0]) if waypoints else 3
    limits = Limits([1.0] * min(dim, 6), [1.0] * min(dim, 6), [1.0] * min(dim, 6))
    with pytest.raises(PlanningError, match=None) as info:
        plan(waypoints, radii, limits)
    assert needle in str(info.value), str(info.value)
    assert isinstance(info.value, ValueError)


def test_invalid_limits_and_mode():
    with pytest.raises(PlanningError, match=r'max_jerk\[1\] = -1'):
        Limits([1, 1], [1, 1], [1, -1])
    with pytest.raises(PlanningError, match='max_velocity\\[0\\] = nan'):
        Limits([math.nan], [1], [1])
    with pytest.raises(PlanningError, match='differ in length'):
        Limits([1, 1], [1], [1, 1])
    lim = Limits([1, 1], [1, 1], [1, 1])
    with pytest.raises(PlanningError, match="unknown blend mode 'fastest'"):
        plan([[0, 0], [1, 1]], [0, 0], lim, mode='fastest')
    with pytest.raises(PlanningError, match='limits have 2 axes but the waypoints 3'):
        plan([[0, 0, 0], [1, 1, 1]], [0, 0], lim)


def test_modes_are_the_registered_blend_laws():
    """MODES comes from the law registry; a law is found by its name, an unknown one named."""
    assert MODES == ('fast', 'normal', 'special', 'stop', 'optimal')
    for mode in MODES:
        law = blend_laws.law_for(mode)
        assert isinstance(law, BlendLaw) and law.name == mode
    assert [blend_laws.law_for(m).merge_colinear for m in MODES] == [True, True, True, False,
                                                                     True]
    with pytest.raises(PlanningError, match="unknown blend mode 'x'; expected one of fast, "
                                            'normal, special, stop, optimal'):
        blend_laws.law_for('x')


def test_sampling_api_shapes_and_times():
    limits = Limits([1.0, 2.0, 0.5], [5.0, 4.0, 3.0], [50.0, 40.0, 30.0])
    traj = plan([[0, 0, 0], [0.3, 0.1, 0], [0.3, 0.4, 0.2]], [0, 0.1, 0], limits)
    p, v, a, j = traj.sample(0.1)
    assert p.shape == v.shape == a.shape == j.shape == (3,)
    p, v, a, j = traj.sample(np.linspace(0, traj.duration, 17))
    assert p.shape == (17, 3) and j.shape == (17, 3)
    t, p, v, a, j = traj.sample_uniform(250.0)
    k = np.arange(len(t) - 1)
    np.testing.assert_array_equal(t[:-1], k / 250.0)
    assert t[-1] == traj.duration and t[-2] < traj.duration
    np.testing.assert_array_equal(p[-1], [0.3, 0.4, 0.2])
    # Intervals tile [0, duration] in order, alternating segments and blends.
    ends = [iv[2:] for iv in traj.intervals]
    assert ends[0][0] == 0.0 and ends[-1][1] == pytest.approx(traj.duration)
    for (_, e0), (s1, _) in zip(ends[:-1], ends[1:]):
        assert s1 == pytest.approx(e0)
    rep = traj.limit_report()
    assert set(rep) == {'velocity', 'acceleration', 'jerk'}
    assert all(r.shape == (3,) and (r <= 1 + 1e-9).all() for r in rep.values())
    assert max(r.max() for r in rep.values()) > 0.99  # time-optimal: some limit is active


@pytest.mark.parametrize('rate', [1.0, 7.0, 100.0, 250.0, 1000.0])
def test_uniform_times_strictly_increasing_at_multiples_of_the_period(rate):
    # Durations a rounding away from whole periods (1.2000000000000002 at 100 Hz gave the
    # last two times 1.2 and 1.2000000000000002, the same nanosecond in a message).
    for k in range(1, 400):
        for duration in np.nextafter(k / rate, [-np.inf, np.inf]).tolist() + [k / rate]:
            t = uniform_times(duration, rate)
            ns = np.round(t * 1e9).astype(np.int64)
            assert t[0] == 0.0 and t[-1] == duration
            assert (np.diff(ns) > 0).all(), (rate, k, duration)
            assert np.diff(t).min() >= END_GAP_S


def test_readme_example_last_times_distinct():
    limits = Limits([1.0] * 3, [5.0] * 3, [50.0] * 3)
    traj = plan([[0.4, -0.3, 0.05], [0.4, 0.0, 0.30], [0.4, 0.3, 0.05]], [0, 0.05, 0], limits)
    t = traj.sample_uniform(100.0)[0]
    assert t[-1] == traj.duration and (np.diff(np.round(t * 1e9)) > 0).all()
