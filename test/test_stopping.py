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
The jerk-limited stop along the planned path (pickplace_ros.planner.stopping).

Every check works on sampled arrays (trajcheck) or finite differences, not
on the stop's own bookkeeping: the limits on 5 kHz samples plus every piece
boundary, the geometry against the input waypoints and effective radii,
derivatives against differences of the positions, continuity by one-sided
samples, and a closed-form stop on a straight line.
"""

import functools

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pickplace_ros.planner import braking, path_brake, stopping
from pickplace_ros.planner import Limits, MODES, plan, plan_poses
from pickplace_ros.planner.stopping import stop_trajectory, StopTrajectory
import pytest
import trajcheck

RATE = 5000.0
LIMITS = Limits([1.0, 1.0, 1.0], [5.0, 5.0, 5.0], [50.0, 50.0, 50.0])
#: An L: 0.6 m along x, a blend of 0.1 m, 0.6 m along y.
ELL = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0], [0.6, 0.6, 0.0]])
ELL_RADII = [0.0, 0.1, 0.0]


@st.composite
def stops(draw, modes=tuple(m for m in MODES if m != 'optimal')):
    """Random plans (2-12 waypoints, 1-6 axes, every mode) and a stop time in [0, duration]."""
    dim = draw(st.sampled_from([3, 3, 3, 1, 2, 6]))
    n = draw(st.integers(2, 12))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1.0, 1.0, size=(n, dim))
    for i in range(1, n):
        if rng.uniform() < 0.15:  # short segments: blends and jerk phases back to back
            pts[i] = pts[i - 1] + rng.uniform(-0.03, 0.03, size=dim)
    if np.linalg.norm(pts - pts[0], axis=1).max() <= 1e-6:
        pts[-1] += 0.5
    radii = rng.uniform(0.0, 1.0, size=n) * draw(st.sampled_from([0.0, 0.05, 0.3]))
    spread = draw(st.sampled_from([1.0, 3.0, 10.0]))
    base = draw(st.floats(0.2, 2.0))
    limits = trajcheck.random_limits(rng, dim, base, spread)
    mode = draw(st.sampled_from(modes))
    traj = plan(pts, radii, limits, mode=mode)
    where = draw(st.one_of(st.floats(0.0, 1.0), st.sampled_from([0.0, 1.0])))
    return traj, pts, limits, where * traj.duration


def dense(stop, rate=RATE):
    """Return times every 1 / rate s over [0, duration] plus the stop's piece boundaries."""
    count = int(np.ceil(stop.duration * rate)) + 2
    return np.union1d(np.linspace(0.0, stop.duration, count), stop.piece_boundaries)


def deviation_from_plan(traj, t_stop, t, p, count=20001):
    """
    Return the largest distance of positions p (K, L) at t >= t_stop from the plan's path.

    The plan's positions from t_stop to its end at count times form the
    reference polyline (positions only: a pose plan's sample.position).
    """
    braking = t >= t_stop
    ref = traj.sample(np.linspace(t_stop, traj.duration, count))
    ref = ref.position if hasattr(ref, 'position') else ref[0]
    if not braking.any():
        return 0.0
    return float(trajcheck.distance_to_polyline(p[braking], ref).max())


#: How far (m) a stop along the path may be from the polyline of 20001 plan samples.
ON_PATH = 1e-6


def check_stop_geometry(stop, traj, t, p, pts):
    """Assert a stop on the path (time-scaling, path brake) or within its reported deviation."""
    assert stop.method in ('time-scaling', 'path-brake', 'brake')
    assert stop.found and stop.rest_time == stop.duration
    if stop.method != 'brake':
        assert stop.path_deviation == 0.0
        trajcheck.check_geometry(p, pts, traj.effective_blend_radii)
        if stop.method == 'path-brake':
            assert stop.brake_start == stop.t_stop
            measured = deviation_from_plan(traj, stop.t_stop, t, p)
            assert measured <= ON_PATH, f'the path brake is {measured} m off the path'
        return
    assert stop.brake_start == stop.t_stop and stop.path_deviation >= 0.0
    measured = deviation_from_plan(traj, stop.t_stop, t, p)
    assert measured <= stop.path_deviation * (1.0 + 1e-9) + 1e-12, \
        f'deviation {measured} above the reported {stop.path_deviation}'


def check_stop(traj, pts, limits, t_stop):
    """Run every check of a stop of traj at t_stop; return the stop."""
    stop = traj.stop_trajectory(t_stop)
    assert isinstance(stop, StopTrajectory)
    vmax, amax, jmax = limits.velocity, limits.acceleration, limits.jerk
    # Not longer than the plan, and never earlier than asked.
    assert t_stop <= stop.duration <= traj.duration
    assert stop.brake_start >= t_stop
    # Until the stop is asked for (and until braking starts) it is the plan itself.
    t_before = np.linspace(0.0, stop.brake_start, 50)
    t_before = t_before[(t_before < stop.brake_start) & (t_before < stop.duration)]
    for got, want in zip(stop.sample(t_before), traj.sample(t_before)):
        np.testing.assert_array_equal(got, want)
    # Continuous at the stop time and wherever its pieces meet (p, v, a; jerk may jump).
    bounds = stop.piece_boundaries
    inner = bounds[(bounds > 1e-6) & (bounds < stop.duration - 1e-6)]
    trajcheck.check_continuity(stop.sample, np.append(inner, t_stop)[None].ravel(),
                               vmax, amax, jmax)
    t = dense(stop)
    p, v, a, j = stop.sample(t)
    trajcheck.check_limits(v, a, j, vmax, amax, jmax)
    check_stop_geometry(stop, traj, t, p, pts)
    # At rest at the end, and the sampled end is a point of the plan's path.
    assert not np.any(v[-1]) and not np.any(a[-1]) and not np.any(j[-1])
    np.testing.assert_array_equal(p[-1], stop.end_position)
    after = stop.sample(stop.duration + np.array([0.0, 0.1, 10.0]))
    assert np.all(after[0] == stop.end_position) and not any(np.any(x) for x in after[1:])
    # v, a, j are the derivatives of what is sampled: mean-value bounds on differences.
    h = np.diff(t)[:, None]
    ok = h[:, 0] > 1e-9
    for lower, upper, lim in ((p, v, vmax), (v, a, amax), (a, j, jmax)):
        slope = np.abs(np.diff(lower, axis=0))[ok] / h[ok]
        assert np.all(slope <= lim * (1 + 1e-6) + 1e-9), 'a difference exceeds the limit'
    tu, pu, vu, au, _ = stop.sample_uniform(RATE)
    if len(tu) > 4:
        trajcheck.check_derivatives(tu[:-1], pu[:-1], vu[:-1], au[:-1], jmax, amax)
    return stop


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stops())
def test_stop_properties(case):
    """Any plan, any mode, any stop time: continuous, on the path, within limits, at rest."""
    check_stop(*case)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stops(modes=('optimal',)))
def test_stop_properties_optimal(case):
    """The same for optimal plans (an LP per plan: fewer examples)."""
    check_stop(*case)


@functools.lru_cache(maxsize=None)
def ell_plan(mode):
    """Return the plan of the L in mode, planned once (an optimal plan solves LPs)."""
    return plan(ELL, ELL_RADII, LIMITS, mode=mode)


@pytest.mark.parametrize('mode', MODES)
@pytest.mark.parametrize('fraction', np.linspace(0.0, 1.0, 21).tolist())
def test_stop_along_the_ell(mode, fraction):
    """Stops at 21 instants along an L in every mode hold every check."""
    traj = ell_plan(mode)
    stop = check_stop(traj, ELL, LIMITS, fraction * traj.duration)
    assert stop.duration <= traj.duration


def test_straight_line_cruise_matches_the_closed_form():
    """At cruise on a line the stop is the 1-D jerk-limited stop: T = v/A + A/J, d = v T / 2."""
    line = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    traj = plan(line, [0.0, 0.0], LIMITS)
    t_stop = 1.0
    _, v0, a0, _ = traj.sample(t_stop)
    assert v0[0] == pytest.approx(1.0) and a0[0] == pytest.approx(0.0, abs=1e-12)
    stop = check_stop(traj, line, LIMITS, t_stop)
    assert stop.brake_start == t_stop
    braking = stop.duration - t_stop
    assert braking == pytest.approx(1.0 / 5.0 + 5.0 / 50.0, rel=3e-3)
    travelled = stop.end_position[0] - traj.sample(t_stop)[0][0]
    assert travelled == pytest.approx(0.5 * braking, rel=1e-9)
    # The deceleration reaches its limit: as fast as the limits allow on this line.
    _, _, a, _ = stop.sample(dense(stop))
    assert -a[:, 0].min() == pytest.approx(5.0, rel=3e-3)


def test_diagonal_cruise_is_limited_by_each_axis():
    """On a diagonal with different limits per axis, the binding axis reaches its limit."""
    limits = Limits([1.0, 2.0, 1.0], [5.0, 2.0, 5.0], [50.0, 50.0, 50.0])
    line = np.array([[0.0, 0.0, 0.0], [3.0, 3.0, 0.0]])
    traj = plan(line, [0.0, 0.0], limits)
    stop = check_stop(traj, line, limits, 0.5 * traj.duration)
    _, _, a, _ = stop.sample(dense(stop))
    peak = np.abs(a).max(axis=0) / limits.acceleration
    assert peak.max() == pytest.approx(1.0, rel=3e-3)


def test_stop_at_the_start_and_the_end():
    """At t = 0 the stop is the pick at rest; at the end it is the plan's place."""
    traj = plan(ELL, ELL_RADII, LIMITS)
    first = traj.stop_trajectory(0.0)
    assert first.duration == 0.0
    np.testing.assert_array_equal(first.end_position, ELL[0])
    last = traj.stop_trajectory(traj.duration)
    assert last.duration == traj.duration
    np.testing.assert_array_equal(last.end_position, ELL[-1])
    # Times outside the plan are clipped.
    assert traj.stop_trajectory(-1.0).duration == 0.0
    assert traj.stop_trajectory(traj.duration + 5.0).duration == traj.duration


def test_stop_mode_rests_at_a_waypoint():
    """In stop mode, a stop asked for just before a waypoint's rest ends there, at rest."""
    traj = plan(ELL, ELL_RADII, LIMITS, mode='stop')
    t_corner = traj.intervals[0][3]
    np.testing.assert_allclose(traj.sample(t_corner)[0], ELL[1], atol=1e-12)
    stop = check_stop(traj, ELL, LIMITS, t_corner - 0.01)
    assert stop.duration == pytest.approx(t_corner, abs=1e-9)
    np.testing.assert_allclose(stop.end_position, ELL[1], atol=1e-12)


def test_braking_waits_while_the_plan_brakes_at_its_limit():
    """Where the plan decelerates at its limit no harder braking exists: it waits, in limits."""
    line = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    traj = plan(line, [0.0, 0.0], LIMITS)
    t = np.linspace(0.0, traj.duration, 20001)
    _, _, a, _ = traj.sample(t)
    braking = t[a[:, 0] <= -5.0 * (1 - 1e-9)]
    assert braking.size, 'the plan has a constant-deceleration phase'
    t_stop = 0.5 * (braking[0] + braking[-1])
    stop = check_stop(traj, line, LIMITS, t_stop)
    assert stop.brake_start > t_stop
    assert stop.duration <= traj.duration


def test_uniform_samples_share_the_plan_time_base():
    """sample_uniform of a stop gives the plan's samples k / rate up to the stop: same k."""
    traj = plan(ELL, ELL_RADII, LIMITS)
    rate = 250.0
    t_plan, p_plan = traj.sample_uniform(rate)[:2]
    t_stop = t_plan[120]
    stop = traj.stop_trajectory(t_stop)
    t, p, v, a, _ = stop.sample_uniform(rate)
    np.testing.assert_array_equal(t[:121], t_plan[:121])
    np.testing.assert_array_equal(p[:121], p_plan[:121])
    k = np.round(t[:-1] * rate)
    np.testing.assert_array_equal(np.diff(k), 1.0)
    assert t[-1] == stop.duration and not np.any(v[-1]) and not np.any(a[-1])


def test_restop_keeps_a_stop_that_is_braking():
    """Stopping a stop: once braking, the same stop; before braking, a stop of the plan."""
    traj = plan(ELL, ELL_RADII, LIMITS)
    stop = traj.stop_trajectory(0.5)
    assert stop.stop_trajectory(stop.brake_start + 0.01) is stop
    again = stop.stop_trajectory(0.2)
    assert again.t_stop == 0.2 and again.original is traj


def test_stop_function_with_own_limits():
    """stop_trajectory accepts limits tighter than the plan's: the stop keeps those."""
    line = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    traj = plan(line, [0.0, 0.0], LIMITS)
    tight = Limits([1.0, 1.0, 1.0], [2.0, 5.0, 5.0], [20.0, 50.0, 50.0])
    stop = stop_trajectory(traj, 1.0, tight)
    _, v, a, j = stop.sample(dense(stop)[dense(stop) > 1.0])
    trajcheck.check_limits(v, a, j, tight.velocity, tight.acceleration, tight.jerk)
    assert stop.duration - 1.0 == pytest.approx(1.0 / 2.0 + 2.0 / 20.0, rel=3e-3)


def check_rates_within_pieces(stop, limits, h=1e-5):
    """
    Assert v, a, j are the derivatives of p, v, a: trapezoid rule inside every piece.

    Within a piece each sampled quantity is smooth, so its increment over h
    equals h times the mean of the next derivative at both ends, up to
    h^3 / 12 times that derivative's second derivative: far below the
    1e-4-of-the-limit tolerance at h = 10 us.
    """
    bounds = stop.piece_boundaries
    lims = (limits.velocity, limits.acceleration, limits.jerk)
    for t0, t1 in zip(bounds[:-1], bounds[1:]):
        if t1 - t0 < 4 * h:
            continue
        t = np.arange(t0 + h, t1 - h, h)
        if t.size < 2:
            continue
        x = stop.sample(t)
        for k, lim in enumerate(lims):
            increment = np.diff(x[k], axis=0)
            mean_rate = 0.5 * (x[k + 1][1:] + x[k + 1][:-1]) * h
            err = np.abs(increment - mean_rate).max(axis=0) / h
            assert (err <= 1e-4 * np.asarray(lim)).all(), \
                f'derivative {k + 1} disagrees with its integral on [{t0}, {t1}]: {err}'


@pytest.mark.parametrize('mode', MODES)
def test_two_waypoint_stop_rates_are_derivatives(mode):
    """
    The stop from the first half of a diagonal line: v, a, j integrate to p, v, a.

    Regression: the composed acceleration y'' = x'' s^2 + x' s' once carried
    a wrong factor on x' s', which a limit check cannot see (it brakes
    more gently) but a difference of the sampled velocity does.
    """
    pts = np.array([[0.27392337, -0.46042657, -0.91805295],
                    [-0.96694473, 0.62654048, 0.82551115]])
    traj = plan(pts, [0.0, 0.0], LIMITS, mode=mode)
    stop = check_stop(traj, pts, LIMITS, 1.021782053341527)
    assert stop.brake_start < stop.duration
    check_rates_within_pieces(stop, LIMITS)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stops())
def test_stop_rates_are_derivatives(case):
    """Any plan and stop time: the sampled v, a, j of the stop integrate to its p, v, a."""
    traj, _, limits, t_stop = case
    check_rates_within_pieces(traj.stop_trajectory(t_stop), limits, h=2e-5)


# ------------------------------------------------------------------ pose plans

#: x, y, z then rx, ry, rz (true world-frame angular rates).
LIMITS6 = Limits([1.0, 1.0, 1.0, 2.0, 2.0, 2.0], [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
                 [50.0, 50.0, 50.0, 80.0, 80.0, 80.0])


def quat_product(q1, q2):
    """Return q1 q2 for (K, 4) x, y, z, w arrays (written out here, not the planner's)."""
    x1, y1, z1, w1 = q1.T
    x2, y2, z2, w2 = q2.T
    return np.stack([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                     w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2], axis=1)


@st.composite
def pose_stops(draw):
    """Random pose plans (2-6 poses, every mode, turns up to ~2 rad) and a stop time."""
    n = draw(st.integers(2, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    pos = rng.uniform(-0.5, 0.5, size=(n, 3))
    axes = rng.normal(size=(n, 3))
    angles = rng.uniform(-2.0, 2.0, size=n) * draw(st.sampled_from([0.0, 0.3, 1.0]))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    quats = np.hstack([axes * np.sin(0.5 * angles)[:, None], np.cos(0.5 * angles)[:, None]])
    radii = rng.uniform(0.0, 0.2, size=n)
    zones = rng.uniform(0.0, 0.5, size=n)
    mode = draw(st.sampled_from(MODES))
    traj = plan_poses(pos, quats, radii, zones, LIMITS6, mode=mode)
    return traj, pos, draw(st.floats(0.0, 1.0)) * traj.duration


def check_pose_stop(traj, positions, t_stop, h=2e-5):
    """Run the independent checks on a pose plan's stop at t_stop; return the stop."""
    stop = traj.stop_trajectory(t_stop)
    assert isinstance(stop, StopTrajectory)
    assert t_stop <= stop.brake_start <= stop.duration <= traj.duration
    vmax, amax, jmax = LIMITS6.velocity, LIMITS6.acceleration, LIMITS6.jerk
    t = dense(stop)
    got = stop.sample(t)
    # The plan itself until braking starts (to rounding: the pose maths is vectorised).
    early = t < stop.brake_start
    for a, b in zip(got, traj.sample(np.append(t[early], 0.0))):
        np.testing.assert_allclose(a[early], b[:-1], rtol=0.0,
                                   atol=1e-12 * (1.0 + np.abs(b).max()))
    # Limits on the linear and the true angular rates.
    trajcheck.check_limits(np.hstack([got.linear_velocity, got.angular_velocity]),
                           np.hstack([got.linear_acceleration, got.angular_acceleration]),
                           np.hstack([got.linear_jerk, got.angular_jerk]), vmax, amax, jmax)
    check_stop_geometry(stop, traj, t, got.position, positions)
    np.testing.assert_allclose(np.linalg.norm(got.orientation, axis=1), 1.0, atol=1e-12)
    # At rest at the end.
    for name in ('linear_velocity', 'linear_acceleration', 'angular_velocity',
                 'angular_acceleration', 'linear_jerk', 'angular_jerk'):
        assert not np.any(getattr(got, name)[-1]), name
    np.testing.assert_array_equal(got.position[-1], stop.end_position)
    np.testing.assert_array_equal(got.orientation[-1], stop.end_orientation)
    if stop.method != 'brake':
        check_poses_along_the_plan(stop, traj, t, got)
    check_pose_rates(stop, h)
    return stop


def check_poses_along_the_plan(stop, traj, t, got):
    """Assert the braking poses are ones the plan passes through, in the plan's order."""
    vmax = LIMITS6.velocity
    # Along the plan's path: braking poses (position and orientation; 200 of them) are
    # ones the plan passes through, in the plan's order.
    braking = t >= stop.brake_start
    braking[np.flatnonzero(braking)[::max(1, int(braking.sum()) // 200)]] = False
    braking = (t >= stop.brake_start) & ~braking
    u = np.linspace(stop.brake_start, traj.duration, 20001)
    ref = traj.sample(u)
    step = (u[1] - u[0]) * (np.linalg.norm(vmax[:3]) + 0.5 * np.linalg.norm(vmax[3:]))
    sign = np.sign(got.orientation[braking] @ ref.orientation.T)
    near = np.empty(int(braking.sum()), dtype=int)
    for k, (p, q) in enumerate(zip(got.position[braking], got.orientation[braking])):
        dist = np.linalg.norm(ref.position - p, axis=1) + np.linalg.norm(
            ref.orientation * sign[k][:, None] - q, axis=1)
        near[k] = np.argmin(dist)
        assert dist[near[k]] <= step, f'pose at t = {t[braking][k]} is off the planned path'
    assert np.all(np.diff(near) >= -1), 'the stop goes back along the path'


def check_pose_rates(stop, h):
    """Assert the braking rates are derivatives of the sampled poses (inside every piece)."""
    vmax, amax, jmax = LIMITS6.velocity, LIMITS6.acceleration, LIMITS6.jerk
    # While braking, rates are derivatives of what is sampled (trapezoid rule inside every
    # piece); the angular velocity from quaternion differences.
    bounds = stop.piece_boundaries
    bounds = bounds[bounds >= stop.brake_start]
    for t0, t1 in zip(bounds[:-1], bounds[1:]):
        if t1 - t0 < 6 * h:
            continue
        tt = np.arange(t0 + h, t1 - h, h)
        x = stop.sample(tt)
        chains = ((x.position, x.linear_velocity, x.linear_acceleration, x.linear_jerk),
                  (None, x.angular_velocity, x.angular_acceleration, x.angular_jerk))
        for axes, chain in zip((slice(0, 3), slice(3, 6)), chains):
            for k in range(3):
                if chain[k] is None:
                    continue
                err = np.abs(np.diff(chain[k], axis=0)
                             - 0.5 * h * (chain[k + 1][1:] + chain[k + 1][:-1])).max(axis=0)
                lim = (vmax, amax, jmax)[k][axes]
                assert (err / h <= 1e-4 * lim).all(), f'rate {k + 1} on [{t0}, {t1}]: {err / h}'
        q = x.orientation
        dq = quat_product(q[2:], q[:-2] * np.array([-1.0, -1.0, -1.0, 1.0]))
        omega = dq[:, :3] * np.sign(dq[:, 3:]) / h
        assert np.abs(omega - x.angular_velocity[1:-1]).max() <= 1e-4 * vmax[3], \
            'angular velocity disagrees with the quaternions'


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pose_stops())
def test_pose_stop_properties(case):
    """Any pose plan and stop time: on the path (both), within the 6 limits, at rest."""
    traj, positions, t_stop = case
    check_pose_stop(traj, positions, t_stop)


@pytest.mark.parametrize('mode', MODES)
def test_pose_stop_through_a_turning_corner(mode):
    """A stop in each fifth of a plan that turns 0.8 rad about z, then 1 rad about x."""
    pos = np.array([[0.0, 0.0, 0.0], [0.4, 0.0, 0.0], [0.4, 0.4, 0.1]])
    quats = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, np.sin(0.4), np.cos(0.4)],
                      [np.sin(0.5), 0.0, 0.0, np.cos(0.5)]])
    traj = plan_poses(pos, quats, [0.0, 0.1, 0.0], [0.0, 0.3, 0.0], LIMITS6, mode=mode)
    for fraction in (0.2, 0.5, 0.8):
        stop = check_pose_stop(traj, pos, fraction * traj.duration)
        assert stop.duration <= traj.duration
        t, sampled = stop.sample_uniform(250.0)
        assert t[-1] == stop.duration and sampled.orientation.shape == (len(t), 4)
        np.testing.assert_array_equal(sampled.orientation[-1], stop.end_orientation)


def dense_helix(n):
    """Return n waypoints 5 mm apart on a 0.3 m helix: blends at the jerk limit back to back."""
    angle = np.arange(n) * 0.005 / 0.3
    return np.column_stack([0.3 * np.cos(angle), 0.3 * np.sin(angle), 1e-4 * np.arange(n)])


def zigzag(rng, n, dim=3):
    """Return n waypoints 2-10 mm apart, turning by up to 180 degrees at each (dim axes)."""
    steps = rng.normal(size=(n - 1, dim))
    steps *= (rng.uniform(0.002, 0.010, n - 1) / np.linalg.norm(steps, axis=1))[:, None]
    return np.vstack([np.zeros(dim), np.cumsum(steps, axis=0)])


def dense_plans(seed):
    """Yield (plan, waypoints, limits) of dense paths: a helix and zig-zags (3 and 6 axes)."""
    rng = np.random.default_rng(seed)
    mode = MODES[seed % len(MODES)]
    pts = dense_helix(80)
    yield plan(pts, np.full(len(pts), 0.05), LIMITS, mode=mode), pts, LIMITS
    for dim in (3, 6):
        pts = zigzag(rng, 40, dim)
        limits = trajcheck.random_limits(rng, dim, 0.5, 10.0)
        radii = rng.uniform(0.0, 0.01, len(pts))
        yield plan(pts, radii, limits, mode=mode), pts, limits


@pytest.mark.parametrize('seed', range(4))
def test_dense_paths_always_stop(seed):
    """
    On dense paths (every piece at a jerk limit) a stop from any instant rests soon.

    Before the per-axis brake, the time-scaling found no braking start here
    (found False, the robot running on to the plan's end, which stayed the
    'stop'); now every stop keeps every check, rests within the per-axis
    brake's time of the fastest axis bound, and reports its deviation.
    """
    rng = np.random.default_rng(100 + seed)
    methods = set()
    for traj, pts, limits in dense_plans(seed):
        for t_stop in rng.uniform(0.0, traj.duration, 3):
            stop = check_stop(traj, pts, limits, t_stop)
            assert stop.found
            # Bound: the slowest axis from the plan's state (|v| <= V, |a| <= A) needs at most
            # V / A + 2 A / J (remove a, ramp to -A, hold, ramp back): PATH_PREFERENCE times it.
            worst = np.max(limits.velocity / limits.acceleration
                           + 2.0 * limits.acceleration / limits.jerk)
            assert stop.rest_time - t_stop <= stopping.PATH_PREFERENCE * worst
            methods.add(stop.method)
    # The fast mode's dense blends admit no time-scaling (the Lloyd-Hayward ones often do):
    # there the stop brakes along the path (or, failing that, per axis).
    assert methods & {'path-brake', 'brake'} or MODES[seed % len(MODES)] != 'fast'


def test_dense_helix_stop_was_refused_before():
    """
    The stop of the dense helix at 0.3 s now stays on the path.

    a19dff8 said found = False and ran to the end; 00e9154 braked every
    axis on its own (method 'brake', off the path by up to a few mm); the
    brake along the path rests on it (within ON_PATH of the plan's polyline)
    within twice the per-axis brake's time, which no stop can beat.
    """
    pts = dense_helix(400)
    traj = plan(pts, np.full(len(pts), 0.05), LIMITS)
    stop = check_stop(traj, pts, LIMITS, 0.3)
    assert stop.found and stop.method == 'path-brake' and stop.path_deviation == 0.0
    _, v, a, _ = traj.sample(0.3)
    fastest = braking.Brake(np.zeros(3), None, v, a, LIMITS).duration
    assert fastest <= stop.rest_time - 0.3 < 2.0 * fastest


def dense_pose_plan(rng, n, mode):
    """Return (plan, positions (n, 3)): a 6-D pose zig-zag, 2-10 mm and ~0.02 rad steps."""
    pos = zigzag(rng, n)
    rotvec = np.cumsum(rng.normal(scale=0.02, size=(n, 3)), axis=0)
    quats = np.vstack([np.append(np.sin(0.5 * np.linalg.norm(r)) * r / np.linalg.norm(r),
                                 np.cos(0.5 * np.linalg.norm(r))) for r in rotvec])
    return plan_poses(pos, quats, np.full(n, 0.004), np.full(n, 0.01), LIMITS6,
                      mode=mode), pos


@pytest.mark.parametrize('seed', range(2))
def test_dense_pose_paths_always_stop(seed):
    """Dense 6-D pose paths (5 mm, 0.02 rad steps): stops within the 6 true-rate limits."""
    rng = np.random.default_rng(200 + seed)
    traj, pos = dense_pose_plan(rng, 60, MODES[seed % len(MODES)])
    for t_stop in rng.uniform(0.0, traj.duration, 3):
        stop = check_pose_stop(traj, pos, t_stop)
        assert stop.found and stop.rest_time - t_stop <= 5.0


def check_not_faster_than_possible(traj, stop, limits):
    """Assert the stop rests no sooner than every axis's own time-optimal brake allows."""
    now = traj.sample(np.array([stop.t_stop]))
    v, a, _ = (r[0] for r in traj.split_rates(now))
    durations, _ = braking.axis_brakes(v, a, limits.velocity, limits.acceleration,
                                       limits.jerk)
    fastest = float(durations.sum(axis=1).max())
    # 1e-6: the plan's own phases (and so its own rest) keep the limits to rounding only.
    assert stop.rest_time - stop.t_stop >= fastest * (1.0 - 1e-6) - 1e-12


@st.composite
def dense_stops(draw):
    """Draw a dense plan (helix 5 mm, 3-D or 6-D zig-zag 2-10 mm, any mode) and an instant."""
    seed = draw(st.integers(0, 2**32 - 1))
    mode = draw(st.sampled_from([m for m in MODES if m != 'optimal']))
    rng = np.random.default_rng(seed)
    kind = draw(st.sampled_from(['helix', 'zigzag', 'zigzag6']))
    if kind == 'helix':
        pts = dense_helix(int(rng.integers(20, 80)))
        limits, radii = LIMITS, np.full(len(pts), rng.uniform(0.0, 0.05))
    else:
        dim = 6 if kind == 'zigzag6' else 3
        pts = zigzag(rng, int(rng.integers(10, 40)), dim)
        limits = trajcheck.random_limits(rng, dim, 0.5, 10.0)
        radii = rng.uniform(0.0, 0.01, len(pts))
    traj = plan(pts, radii, limits, mode=mode)
    return traj, pts, limits, draw(st.floats(0.0, 1.0)) * traj.duration


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(dense_stops())
def test_dense_stops_hold_every_check(case):
    """
    Random instants of random dense paths: every check, and the path brake on the path.

    check_stop: limits on 5 kHz samples and every boundary, differences,
    continuity to the acceleration at t_stop, at rest at the end, the
    geometry; a path brake within ON_PATH of the plan's polyline.  No stop
    rests sooner than the slowest axis's own time-optimal brake.
    """
    stop = check_stop(*case)
    check_not_faster_than_possible(case[0], stop, case[2])


@pytest.mark.parametrize('seed', range(3))
def test_dense_pose_stops_keep_to_the_path(seed):
    """6-D pose zig-zags (5 mm, 0.02 rad steps): a path brake keeps the poses on the plan's."""
    rng = np.random.default_rng(300 + seed)
    traj, pos = dense_pose_plan(rng, 40, 'fast')
    methods = []
    for t_stop in rng.uniform(0.1, 0.9, 3) * traj.duration:
        stop = check_pose_stop(traj, pos, t_stop)
        check_not_faster_than_possible(traj, stop, LIMITS6)
        methods.append(stop.method)
    assert 'brake' not in methods, methods


@pytest.mark.parametrize('mode', ['fast', 'normal'])
def test_pose_brake_keeps_the_true_rates(mode, monkeypatch):
    """
    The per-axis brake of a pose plan (forced: PATH_PREFERENCE = 0) on a dense helix.

    The pose blends run at reduced rotational limits, so a time-scaling
    usually exists there; forcing the brake checks its orientation (Magnus
    integration of omega) against quaternion differences and its 6 limits.
    """
    monkeypatch.setattr(stopping, 'PATH_PREFERENCE', 0.0)
    rng = np.random.default_rng(7)
    n = 40
    pos = dense_helix(n)
    rotvec = np.cumsum(rng.normal(scale=0.05, size=(n, 3)), axis=0)
    angle = np.linalg.norm(rotvec, axis=1)[:, None]
    quats = np.hstack([np.sin(0.5 * angle) * rotvec / angle, np.cos(0.5 * angle)])
    traj = plan_poses(pos, quats, np.full(n, 0.05), np.full(n, 0.1), LIMITS6, mode=mode)
    for t_stop in (0.37 * traj.duration,):
        stop = check_pose_stop(traj, pos, t_stop)
        assert stop.method == 'brake' and stop.path_deviation > 0.0


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stops())
def test_forced_brake_properties(case):
    """Any plan, any mode, any instant, braked per axis (forced): every check holds."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(stopping, 'PATH_PREFERENCE', 0.0)
        stop = check_stop(*case)
    assert stop.method == 'brake' or stop.duration == case[3]


@pytest.mark.parametrize('period', [0.0, 0.5, 1.0])
def test_stop_in_the_first_and_last_period(period):
    """Stops within the first and the last 1 ms period of a dense plan and of the L."""
    pts = dense_helix(80)
    for traj, path in ((plan(pts, np.full(len(pts), 0.05), LIMITS), pts),
                       (plan(ELL, ELL_RADII, LIMITS), ELL)):
        for t_stop in (period * 1e-3, traj.duration - period * 1e-3):
            check_stop(traj, path, LIMITS, t_stop)


def test_stop_of_a_braking_stop():
    """Stopping a stop: once braking (time-scaling or brake) the same stop, else a new one."""
    pts = dense_helix(200)
    traj = plan(pts, np.full(len(pts), 0.05), LIMITS)
    stop = check_stop(traj, pts, LIMITS, 0.4)
    assert stop.method in ('path-brake', 'brake')
    assert stop.stop_trajectory(0.4 + 0.5 * (stop.duration - 0.4)) is stop
    again = stop.stop_trajectory(0.2)
    assert again.t_stop == 0.2 and again.original is traj
    check_stop(traj, pts, LIMITS, 0.2)


def test_brake_on_a_line_matches_the_closed_form():
    """From cruise (v, a = 0) the per-axis brake takes exactly v / A + A / J."""
    durations, jerks = braking.axis_brakes([1.0, -0.5, 0.0], [0.0, 0.0, 0.0], [1.0] * 3,
                                           [5.0, 5.0, 5.0], [50.0, 50.0, 50.0])
    np.testing.assert_allclose(durations.sum(axis=1), [1.0 / 5.0 + 5.0 / 50.0,
                                                       0.5 / 5.0 + 5.0 / 50.0, 0.0])
    # From v = 0.2 (below A^2 / J = 0.5): no constant phase, T = 2 sqrt(v / J).
    durations, _ = braking.axis_brakes([0.2], [0.0], [1.0], [5.0], [50.0])
    assert durations.sum() == pytest.approx(2.0 * np.sqrt(0.2 / 50.0), rel=1e-12)


def test_brake_removes_an_outward_acceleration_first():
    """Accelerating away from rest (v = 0.5, a = +4): jerk -J first, then as on a line."""
    durations, jerks = braking.axis_brakes([0.5], [4.0], [1.0], [5.0], [50.0])
    brake = braking.Brake([0.0], None, [0.5], [4.0], Limits([1.0], [5.0], [50.0]))
    tau = np.linspace(0.0, brake.duration, 20001)
    _, _, v, a, j = brake.state(tau)
    assert jerks[0, 0] == -50.0 and v.max() == pytest.approx(0.5 + 16.0 / 100.0, rel=1e-6)
    assert a.min() == pytest.approx(-5.0) and np.abs(j).max() == 50.0
    assert v[-1, 0] == 0.0 and a[-1, 0] == 0.0
    assert abs(brake.axis_states([brake.duration * (1 - 1e-12)])[1][0, 0]) < 1e-9


def bench_stopping():
    """Return bench/stopping.py as a module (its node_plan: the node stops' draws, offline)."""
    import importlib.util
    import os
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'bench',
                        'stopping.py')
    spec = importlib.util.spec_from_file_location('bench_stopping', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: Draws of test_node_stops.dense_path (zig-zags, 2-10 mm) whose stop braked every axis on
#: its own on 1d0584d: the path brake's LP, on uniform knots only, was infeasible at both
#: horizons (its one b_ss per interval spans the plan's jerk switches).  With the plan's
#: boundaries as knots, these three still failed the dense check until the plan was read on
#: the curve's side of a shared knot (jerk and s'' jump there together).  3 of the 10 such
#: draws; the stop alone (its own dense check at 5 kHz): check_pose_stop takes ~10 s a draw.
FORMER_FALLBACKS = (36, 70, 158)
#: The last three that braked per axis (b80b438, 0.20-0.38 mm off the path): 106 and 189 need
#: the plan's jerk switches 0.2-0.5 ms apart as knots (FINE_KNOT_GAP), 187 (x at its jerk
#: limit all the time) the tangent jerk rows as well; both in path_brake's retry.
LAST_FALLBACKS = (106, 187, 189)


@pytest.mark.parametrize('seed', FORMER_FALLBACKS + LAST_FALLBACKS)
def test_former_fallbacks_stop_along_the_path(seed):
    """The node-stop draws that left the path (up to 3.1 mm) now stop on it, every check."""
    _, traj, t_stop = bench_stopping().node_plan(seed)
    if seed in FORMER_FALLBACKS:
        stop = traj.stop_trajectory(t_stop)
    else:
        positions = bench_stopping().node_stops.dense_path(np.random.default_rng(seed))[1]
        stop = check_pose_stop(traj, positions, t_stop)
    assert stop.method == 'path-brake' and stop.path_deviation == 0.0


def check_pose_braking(stop, traj):
    """Run the independent checks on the braking part of a pose stop (5 kHz, the plan's limits)."""
    count = int(np.ceil((stop.duration - stop.brake_start) * RATE)) + 2
    bounds = stop.piece_boundaries
    t = np.union1d(np.linspace(stop.brake_start, stop.duration, count),
                   bounds[bounds >= stop.brake_start])
    got = stop.sample(t)
    limits = traj.limits
    trajcheck.check_limits(np.hstack([got.linear_velocity, got.angular_velocity]),
                           np.hstack([got.linear_acceleration, got.angular_acceleration]),
                           np.hstack([got.linear_jerk, got.angular_jerk]), limits.velocity,
                           limits.acceleration, limits.jerk)
    for name in ('linear_velocity', 'linear_acceleration', 'angular_velocity',
                 'angular_acceleration', 'linear_jerk', 'angular_jerk'):
        assert not np.any(getattr(got, name)[-1]), name
    check_poses_along_the_plan(stop, traj, t, got)
    check_pose_rates(stop, 2e-5)


#: Node-stop draws (poses; 80 turns, 107 a helix) whose path brake the dense check rejected
#: at every margin on 38f975d: the tail, its limits from the terms in s' and s'' alone,
#: started at s ~ 0.8 (the LP's s' at the knots before rest too steep for a tail from there)
#: and took 1.5-1.75 times a jerk limit (angular z, linear y), so a time-scaling stopped them.
#: The tail bounding every term (brake_tail._bounded_tail) brakes them on the path, earlier.
STEEP_TAILS = (80, 107)


@pytest.mark.parametrize('seed', STEEP_TAILS)
def test_steep_tails_brake_on_the_path(seed):
    """Those draws brake along the path within the plan's limits (true angular rates)."""
    _, traj, t_stop = bench_stopping().node_plan(seed)
    stop = traj.stop_trajectory(t_stop)
    assert stop.method == 'path-brake' and stop.path_deviation == 0.0
    check_pose_braking(stop, traj)


def test_bounded_tail_keeps_every_term():
    """On draw 107 the usual tail exceeds the jerk limit, the bounded one keeps it."""
    _, traj, t_stop = bench_stopping().node_plan(107)
    problem = stopping._Problem(traj, traj.limits, stopping.CHECK_RATE)
    brake = braking.Brake(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]),
                          *(r[0] for r in traj.rates([t_stop])[:2]), traj.limits)
    end = min(traj.duration, t_stop + path_brake.HORIZONS[0] * brake.duration)
    lp = path_brake.PathBrakeLP(traj, t_stop, end, traj.limits, problem.bounds)
    solved = lp.solve(path_brake.MARGINS[0])
    usual, bounded = (lp.curve(*solved, factor=path_brake.MARGINS[0], bounded=b)
                      for b in (False, True))
    assert not problem.feasible(t_stop, usual, problem.rate)
    assert problem.feasible(t_stop, bounded, problem.rate)
    assert bounded.duration < usual.duration


#: Instants of node-stop draw 189 (s after its drawn one) that braked per axis on 38f975d
#: (0.14-0.79 mm off the path; 8 of 150 instants 0-0.3 s after it, z at its jerk limit
#: throughout): at 0.114 presolve called the retry's tangent LP infeasible though the plan
#: itself is feasible (the plain rows on the same knots find a rest), at 0.264 its LP at
#: margin 0.9 (with either rows: a longer horizon finds it).
LATER_FALLBACKS = (0.114, 0.264)


@pytest.mark.parametrize('later', LATER_FALLBACKS)
def test_later_instants_of_draw_189_stop_on_the_path(later):
    """Those instants brake along the path within the plan's limits."""
    _, traj, t_stop = bench_stopping().node_plan(189)
    stop = traj.stop_trajectory(t_stop + later)
    assert stop.method == 'path-brake' and stop.path_deviation == 0.0
    check_pose_braking(stop, traj)
