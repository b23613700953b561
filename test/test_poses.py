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

"""6-DOF planning: random paths in every mode, worked cases, input errors, stops."""

import math

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pickplace_ros.planner import Limits, MIN_QUATERNION_NORM, MODES, plan_poses, PlanningError
from pickplace_ros.planner import rotation
from pickplace_ros.planner.poses import MAX_BLEND_ANGLE
import pytest
import trajcheck

LIMITS = Limits([1.0, 1.0, 1.0, 1.5, 1.5, 1.5], [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
                [50.0, 50.0, 50.0, 80.0, 80.0, 80.0])
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def about(axis, angle):
    """Return the quaternion (4,) of a rotation by angle (rad) about axis (3,)."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.append(math.sin(0.5 * angle) * axis, math.cos(0.5 * angle))


def _random_quaternion(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


@st.composite
def pose_problems(draw):
    """Random 6-DOF paths: 2-8 poses, pure rotations and translations, q/-q, half turns."""
    n = draw(st.integers(2, 8))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-0.6, 0.6, size=(n, 3))
    quats = np.empty((n, 4))
    quats[0] = _random_quaternion(rng)
    for i in range(1, n):
        u = rng.uniform()
        if u < 0.15:                      # pure rotation in place
            pos[i] = pos[i - 1]
        elif u < 0.2:                     # short translation
            pos[i] = pos[i - 1] + rng.uniform(-0.02, 0.02, size=3)
        v = rng.uniform()
        if v < 0.15:                      # pure translation
            quats[i] = quats[i - 1]
        elif v < 0.2:                     # exact half turn about a random axis
            quats[i] = rotation.multiply(about(rng.normal(size=3), math.pi), quats[i - 1])
        elif v < 0.5:                     # small turn
            quats[i] = rotation.multiply(about(rng.normal(size=3), rng.uniform(0.0, 0.3)),
                                         quats[i - 1])
        else:
            quats[i] = _random_quaternion(rng)
    if np.linalg.norm(pos - pos[0], axis=1).max() <= 1e-6 and np.allclose(
            np.abs(quats @ quats[0]), 1.0):
        pos[-1] += 0.5                    # pick = place everywhere is an error, tested below
    # Either sign, and any non-zero norm.
    quats *= rng.choice([-1.0, 1.0], size=(n, 1)) * rng.uniform(0.5, 2.0, size=(n, 1))
    radii = rng.uniform(0.0, 1.0, size=n) * draw(st.sampled_from([0.0, 0.05, 0.3]))
    angles = rng.uniform(0.0, 1.0, size=n) * draw(st.sampled_from([0.0, 0.1, 0.5, 3.0]))
    base = draw(st.floats(0.3, 2.0))
    spread = draw(st.sampled_from([1.0, 3.0]))
    limits = trajcheck.random_limits(rng, 6, base, spread)
    return pos, quats, radii, angles, limits


def _check_modes(pos, quats, radii, angles, limits, rate=500.0, modes=MODES):
    out = {}
    for mode in ('fast', 'stop') + tuple(m for m in modes if m not in ('fast', 'stop')):
        traj = plan_poses(pos, quats, radii, angles, limits, mode=mode)
        sampled = trajcheck.pose_samples(traj, rate)
        trajcheck.check_pose_all(traj, pos, quats, limits, rate=rate, sampled=sampled)
        if mode == 'fast':
            # The same uniform samples serve the check of the rotation through the zones.
            times, parts, x = sampled
            fast_uniform = times[parts['uniform']], type(x)(*(a[parts['uniform']] for a in x))
        assert (traj.effective_blend_radii <= _run_max(radii, pos, quats) * (1 + 1e-12)).all()
        assert (traj.effective_blend_angles <= np.minimum(_run_max(angles, pos, quats),
                                                          MAX_BLEND_ANGLE) * (1 + 1e-12)).all()
        out[mode] = traj
    assert out['fast'].duration <= out['stop'].duration * (1 + 1e-9) + 1e-12
    if 'optimal' in out:
        assert out['optimal'].duration <= out['fast'].duration * (1 + 1e-9)
    _check_rotation_moving(out['fast'], pos, quats, fast_uniform)
    return out


def _run_max(values, pos, quats):
    """Return per pose the largest of values over its run of repeated poses (one waypoint)."""
    quats = trajcheck.unit_quaternions(quats)
    same = trajcheck.repeats(pos) & (rotation.angle_between(quats[1:], quats[:-1]) <= 1e-9)
    return trajcheck.run_max(values, same)


def _check_rotation_moving(traj, pos, quats, uniform):
    """
    In fast mode, assert the rotation keeps moving through every blended waypoint.

    uniform: (t, PoseSample) the fast plan's samples at uniform times.  At a
    waypoint with an orientation zone whose rotation continues in a similar
    direction (both steps turn, at under 90 degrees to each other), the
    sampled angular speed stays above zero while the pose is in its zone;
    the stop mode comes to rest there instead.
    """
    t, s = uniform
    quats = trajcheck.unit_quaternions(quats)
    speed = np.linalg.norm(s.angular_velocity, axis=1)
    for m in range(1, len(pos) - 1):
        zone = traj.effective_blend_angles[m]
        w_in = rotation.log(rotation.multiply(quats[m], rotation.conjugate(quats[m - 1])))
        w_out = rotation.log(rotation.multiply(quats[m + 1], rotation.conjugate(quats[m])))
        if zone <= 0.0 or min(np.linalg.norm(w_in), np.linalg.norm(w_out)) < 1e-6 or \
                w_in @ w_out <= 0.0:
            continue
        inside = ((rotation.angle_between(s.orientation, quats[m]) <= zone)
                  & (np.linalg.norm(s.position - pos[m], axis=1)
                     <= traj.effective_blend_radii[m] + 1e-12))
        if inside.any():
            assert speed[inside].min() > 1e-9, f'rotation at rest at waypoint {m}'


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pose_problems())
def test_pose_properties_every_mode(problem):
    _check_modes(*problem, modes=tuple(m for m in MODES if m != 'optimal'))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pose_problems())
def test_pose_properties_optimal(problem):
    # An LP per plan: fewer examples than the closed-form modes.
    _check_modes(*problem, modes=('optimal',))


# --------------------------------------------------------------------------- worked cases


def test_wrist_turn_over_three_waypoints():
    """A pick-and-place lifting, carrying and lowering while the wrist turns 90 degrees."""
    pos = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.2], [0.4, 0.0, 0.2], [0.8, 0.0, 0.2],
                    [0.8, 0.0, 0.0]])
    # 20 degrees while lifting, 40 more on the way, the last 30 before lowering.
    quats = np.array([about([0, 0, 1], math.radians(a)) for a in (0, 20, 60, 90, 90)])
    radii = np.full(5, 0.05)
    angles = np.full(5, 0.2)
    trajs = _check_modes(pos, quats, radii, angles, LIMITS, rate=1000.0)
    fast, stop = trajs['fast'], trajs['stop']
    # The three intermediate waypoints are blended (a zone is in force at each).
    assert (fast.effective_blend_radii[1:4] > 0).all()
    assert (fast.effective_blend_angles[1:4] > 0).all()
    # Through waypoint 2 (60 degrees) the wrist keeps turning about z at speed.
    t, s = fast.sample_uniform(1000.0)
    near = np.argmin(rotation.angle_between(s.orientation, quats[2])
                     + np.linalg.norm(s.position - pos[2], axis=1))
    assert abs(s.angular_velocity[near, 2]) > 0.1
    assert np.abs(s.angular_velocity[:, :2]).max() < 1e-9   # a turn about z only
    ts, ss = stop.sample_uniform(1000.0)
    near = np.argmin(rotation.angle_between(ss.orientation, quats[2])
                     + np.linalg.norm(ss.position - pos[2], axis=1))
    assert np.abs(ss.angular_velocity[near]).max() < 1e-3
    assert fast.duration < stop.duration


def test_pure_rotation_in_place():
    pos = np.zeros((3, 3))
    quats = np.array([IDENTITY, about([1, 0, 0], 0.8), about([1, 1, 0], 1.2)])
    trajs = _check_modes(pos, quats, np.zeros(3), np.full(3, 0.3), LIMITS, rate=1000.0)
    for traj in trajs.values():
        t, s = traj.sample_uniform(1000.0)
        assert np.abs(s.position).max() == 0.0
        assert np.abs(s.linear_velocity).max() == 0.0
    assert trajs['fast'].effective_blend_angles[1] > 0
    assert trajs['fast'].duration < trajs['stop'].duration


def test_half_turn_tie_break():
    """180 degrees about z: +pi about +z (the first clear component of the axis positive)."""
    pos = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]])
    for place in ((0.0, 0.0, 1.0, 0.0), (0.0, 0.0, -1.0, 0.0)):
        quats = np.array([IDENTITY, place])
        trajs = _check_modes(pos, quats, np.zeros(2), np.zeros(2), LIMITS, rate=1000.0)
        t, s = trajs['fast'].sample_uniform(1000.0)
        assert s.angular_velocity[1:-1, 2].min() > 0.0
        assert np.abs(s.angular_velocity[:, :2]).max() == 0.0
        # pi / 1.5 rad/s at most: the rotation, not the 0.3 m, sets the time.
        assert trajs['fast'].duration > math.pi / 1.5
    # A half turn about a tilted axis, composed with rounding: the same tie-break.
    q0 = about([0.3, -0.5, 0.2], 0.7)
    q1 = rotation.multiply(about([-1.0, 2.0, 0.5], math.pi), q0)
    traj = plan_poses(pos, [q0, q1], [0, 0], [0, 0], LIMITS)
    _, s = traj.sample_uniform(200.0)
    omega = s.angular_velocity[len(s.angular_velocity) // 2]
    axis = omega / np.linalg.norm(omega)
    np.testing.assert_allclose(axis, -np.array([-1.0, 2.0, 0.5]) / math.sqrt(5.25), atol=1e-9)


def test_sign_flips_give_the_same_samples():
    rng = np.random.default_rng(7)
    pos = rng.uniform(-0.5, 0.5, size=(6, 3))
    quats = np.array([_random_quaternion(rng) for _ in range(6)])
    quats[3] = rotation.multiply(about([0, 1, 0], math.pi), quats[2])  # a half turn too
    flips = np.array([1.0, -1.0, 1.0, -1.0, -1.0, 1.0])[:, None]
    radii, angles = np.full(6, 0.1), np.full(6, 0.4)
    for mode in MODES:
        a = plan_poses(pos, quats, radii, angles, LIMITS, mode)
        b = plan_poses(pos, quats * flips, radii, angles, LIMITS, mode)
        c = plan_poses(pos, -quats, radii, angles, LIMITS, mode)
        trajcheck.check_pose_all(b, pos, quats * flips, LIMITS)
        ta, sa = a.sample_uniform(500.0)
        tb, sb = b.sample_uniform(500.0)
        tc, sc = c.sample_uniform(500.0)
        np.testing.assert_array_equal(ta, tb)
        for x, y, z in zip(sa, sb, sc):
            np.testing.assert_array_equal(x, y)
        # Flipping the pick flips every sampled quaternion, nothing else.
        np.testing.assert_array_equal(sc.orientation, -sa.orientation)
        np.testing.assert_array_equal(sc.angular_velocity, sa.angular_velocity)


def test_translation_only_matches_plan():
    """With one orientation throughout, the positions are those of the 3-D planner."""
    from pickplace_ros.planner import plan
    rng = np.random.default_rng(3)
    pos = rng.uniform(-0.5, 0.5, size=(5, 3))
    q = about([1, 2, 3], 0.4)
    for mode in MODES:
        traj = plan_poses(pos, [q] * 5, np.full(5, 0.1), np.full(5, 0.2), LIMITS, mode)
        ref = plan(pos, np.full(5, 0.1), Limits(LIMITS.velocity[:3], LIMITS.acceleration[:3],
                                                LIMITS.jerk[:3]), mode)
        _, s = traj.sample_uniform(100.0)
        assert np.abs(s.angular_velocity).max() == 0.0
        if mode == 'optimal':
            # An iterative optimiser: rounding-level differences of the 6-D problem (its
            # radius is eps |e_pos|) may steer it to a slightly different optimum.
            assert traj.duration == pytest.approx(ref.duration, rel=5e-3)
            continue
        assert traj.duration == pytest.approx(ref.duration, rel=1e-12)
        np.testing.assert_allclose(s.position, ref.sample_uniform(100.0)[1], atol=1e-12)


# --------------------------------------------------------------------------- stopping


@pytest.mark.parametrize('fraction', [0.1, 0.35, 0.6, 0.9])
def test_stop_keeps_path_and_limits(fraction):
    rng = np.random.default_rng(11)
    pos = rng.uniform(-0.5, 0.5, size=(5, 3))
    quats = np.array([_random_quaternion(rng) for _ in range(5)])
    radii, angles = np.full(5, 0.1), np.full(5, 0.4)
    traj = plan_poses(pos, quats, radii, angles, LIMITS, 'fast')
    t_stop = fraction * traj.duration
    stop = traj.stop_trajectory(t_stop)
    assert t_stop <= stop.brake_start and stop.duration <= traj.duration
    t, s = stop.sample_uniform(1000.0)
    t0, s0 = traj.sample_uniform(1000.0)
    early = t < t_stop
    for x, y in zip(s, s0):
        np.testing.assert_array_equal(x[early], y[:early.sum()])
    vmax, amax, jmax = LIMITS.velocity, LIMITS.acceleration, LIMITS.jerk
    trajcheck.check_limits(np.hstack([s.linear_velocity, s.angular_velocity]),
                           np.hstack([s.linear_acceleration, s.angular_acceleration]),
                           np.hstack([s.linear_jerk, s.angular_jerk]), vmax, amax, jmax)
    trajcheck.check_unit_quaternions(s.orientation)
    u = slice(0, -1)
    trajcheck.check_angular_rates(t[u], s.orientation[u], s.angular_velocity[u],
                                  s.angular_acceleration[u], vmax[3:], amax[3:], jmax[3:])
    trajcheck.check_derivatives(t[u], s.position[u], s.linear_velocity[u],
                                s.linear_acceleration[u], jmax[:3], amax[:3])
    trajcheck.check_pose_geometry(s.position, s.orientation, pos, quats,
                                  traj.effective_blend_radii, traj.effective_blend_angles)
    assert np.abs(s.linear_velocity[-1]).max() == 0.0
    assert np.abs(s.angular_velocity[-1]).max() == 0.0
    assert stop.stop_trajectory(stop.brake_start + 0.01) is stop


# --------------------------------------------------------------------------- input errors


@pytest.mark.parametrize('bad, match', [
    ((0.0, 0.0, 0.0, 0.0), 'waypoint 2: quaternion .* has norm 0'),
    ((float('nan'), 0.0, 0.0, 1.0), 'waypoint 2: quaternion .* is not finite'),
    ((0.0, float('inf'), 0.0, 1.0), 'waypoint 2: quaternion .* is not finite'),
    # One threshold, the node's too: just below MIN_QUATERNION_NORM (1e-6) is no rotation.
    ((0.0, 0.0, 0.0, 0.9 * MIN_QUATERNION_NORM), 'waypoint 2: quaternion .* has norm 9e-07'),
])
def test_bad_quaternion_names_the_waypoint(bad, match):
    quats = [IDENTITY] * 4
    quats[2] = bad
    with pytest.raises(PlanningError, match=match) as info:
        plan_poses(np.eye(4, 3), quats, np.zeros(4), np.zeros(4), LIMITS)
    assert info.value.index == 2


@pytest.mark.parametrize('kwargs, match', [
    ({'blend_angles': [0, 0.1, -0.2, 0]}, 'waypoint 2: blend angle -0.2 is negative'),
    ({'blend_angles': [0, 0.1, float('nan'), 0]}, 'waypoint 2: blend angle nan is not finite'),
    ({'blend_angles': [0, 0.1]}, '2 blend angles for 4 waypoints'),
    ({'quaternions': [IDENTITY] * 3}, '3 quaternions for 4 positions'),
    ({'quaternions': [[1, 0, 0]] * 4}, 'shape'),
    ({'limits': Limits([1] * 3, [1] * 3, [1] * 3)}, '6 axes'),
    ({'mode': 'slow'}, 'unknown blend mode'),
    ({'positions': np.zeros((4, 2))}, r'shape \(N, 3\)'),
])
def test_bad_input(kwargs, match):
    args = {'positions': np.eye(4, 3), 'quaternions': [IDENTITY] * 4,
            'blend_radii': np.zeros(4), 'blend_angles': np.zeros(4), 'limits': LIMITS}
    args.update(kwargs)
    with pytest.raises(PlanningError, match=match):
        plan_poses(**args)


def test_quaternion_at_the_threshold_is_accepted():
    quats = [IDENTITY] * 4
    quats[2] = (0.0, 0.0, 0.0, MIN_QUATERNION_NORM)
    plan_poses(np.eye(4, 3), quats, np.zeros(4), np.zeros(4), LIMITS)


def test_same_pose_everywhere_is_an_error():
    with pytest.raises(PlanningError, match='same point'):
        plan_poses(np.zeros((3, 3)), [IDENTITY, (0, 0, 0, -1), (0, 0, 0, 2)], np.zeros(3),
                   np.zeros(3), LIMITS)
