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
The ~/plan_path service of a real node process: responses, latched topics, bad requests.

One node process serves the whole module (plan-only calls do not change its
state).  Every check is made on the returned samples themselves: times,
finite differences against the limits, geometry against the waypoints.
"""

from nav_msgs.msg import Path
import numpy as np
from pickplace_ros import messages
from pickplace_ros import views
from pickplace_ros.client import make_request
from pickplace_ros.planner import MODES
import pytest
from streamcheck import check_taylor
from trajcheck import distance_to_polyline
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

#: A short 3-D path (m): segments of 0.1 m, 0.1 m and 0.112 m.
PATH = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.1, 0.0], [0.2, 0.1, 0.05]])
RADII = np.array([0.0, 0.02, 0.03, 0.0])
IDENTITY = (0.0, 0.0, 0.0, 1.0)


@pytest.fixture(scope='module')
def params(client):
    """Return the node's parameters as loaded from config/planner.yaml."""
    names = ['max_velocity', 'max_acceleration', 'max_jerk', 'update_rate', 'frame_id',
             'joint_name', 'default_blend_radius']
    values = client.get_parameters(names)
    for key in ('max_velocity', 'max_acceleration', 'max_jerk'):
        values[key] = np.asarray(values[key], dtype=float)[:3]
    return values


def check_trajectory(msg, motion_time, rate, limits, pick, place):
    """
    Check a sampled trajectory message on its own samples; return its arrays.

    limits: (vmax, amax, jmax), each (3,), checked by streamcheck.check_taylor.
    """
    vmax, amax, jmax = limits
    arr = messages.trajectory_to_arrays(msg)
    t, p, v, a = arr['t'], arr['position'], arr['velocity'], arr['acceleration']
    count = len(t)
    assert count >= 2
    k = np.arange(count - 1)
    np.testing.assert_allclose(t[:-1], k / rate, rtol=0, atol=1e-9)
    assert t[-1] == pytest.approx(motion_time, abs=1e-9)
    assert 0.0 < t[-1] - t[-2] <= 1.0 / rate + 1e-9
    np.testing.assert_allclose(p[0], pick, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p[-1], place, rtol=0, atol=1e-12)
    for end in (0, -1):
        assert not np.any(v[end]) and not np.any(a[end]), 'ends must be at rest'
    check_taylor(t, p, v, a, vmax, amax, jmax)
    np.testing.assert_allclose(arr['orientation'], np.broadcast_to(IDENTITY, (count, 4)))
    assert not np.any(arr['angular_velocity']) and not np.any(arr['angular_acceleration'])
    return arr


def test_plan_only_response(client, params):
    """A plan-only call answers with a trajectory that holds up on its own samples."""
    response = client.plan(make_request(PATH, RADII))
    assert response.success, response.message
    assert response.message
    assert response.motion_time > 0.0
    assert 0.0 < response.planning_time < response.motion_time
    rate = params['update_rate']
    traj = response.trajectory
    assert traj.header.frame_id == 'world'
    assert list(traj.joint_names) == [params['joint_name']]
    assert traj.header.stamp.sec == 0 and traj.header.stamp.nanosec == 0, 'plan only: no start'
    for point in traj.points:
        assert len(point.transforms) == len(point.velocities) == len(point.accelerations) == 1
    limits = (params['max_velocity'], params['max_acceleration'], params['max_jerk'])
    arr = check_trajectory(traj, response.motion_time, rate, limits, PATH[0], PATH[-1])
    # Sampled at rate from 0: as many samples as k/rate < motion_time, plus the end.
    assert len(arr['t']) == int(np.ceil(response.motion_time * rate - 1e-9)) + 1
    # Not faster than the fastest axis could cover the longest segment.
    assert response.motion_time > 0.1 / params['max_velocity'].max()

    # No clamping needed on this path: radii come back as given, ends 0.
    np.testing.assert_allclose(response.effective_blend_radii, RADII, rtol=0, atol=1e-12)
    # Every sample lies on the waypoint polygon or inside a blend sphere.
    off = distance_to_polyline(arr['position'], PATH) > 1e-9
    inside = np.zeros(len(off), dtype=bool)
    for centre, radius in zip(PATH, RADII):
        inside |= np.linalg.norm(arr['position'] - centre, axis=1) <= radius + 1e-9
    assert np.all(inside[off])
    # And the blends do cut corners: some samples leave the polygon.
    assert off.any()


def test_radii_clamped_and_ends_ignored(client):
    """Radii are reported after clamping; the pick and place entries are ignored (0)."""
    radii = [0.5, 0.08, 0.08, 0.5]
    response = client.plan(make_request(PATH, radii))
    assert response.success, response.message
    eff = np.asarray(response.effective_blend_radii)
    assert eff.shape == (4,)
    assert eff[0] == 0.0 and eff[-1] == 0.0
    lengths = np.linalg.norm(np.diff(PATH, axis=0), axis=1)
    assert np.all(eff <= np.asarray(radii) + 1e-12)
    assert np.all(eff[1:] + eff[:-1] <= lengths + 1e-12), 'blend spheres must not overlap'
    assert np.all(eff[1:-1] <= lengths[:-1] / 2 + 1e-12)
    assert np.all(eff[1:-1] <= lengths[1:] / 2 + 1e-12)
    assert np.all(eff[1:-1] > 0.0)


def test_default_radius_and_frame(client, params):
    """Empty blend_radii use default_blend_radius; an empty frame uses the frame_id parameter."""
    request = make_request(PATH, (), frame_id='')
    response = client.plan(request)
    assert response.success, response.message
    expected = [0.0, params['default_blend_radius'], params['default_blend_radius'], 0.0]
    np.testing.assert_allclose(response.effective_blend_radii, expected, atol=1e-12)
    assert response.trajectory.header.frame_id == params['frame_id']


def test_modes_differ(client):
    """The stop mode halts at every waypoint: slower than blending, all within the limits."""
    times = {}
    for mode in MODES:
        response = client.plan(make_request(PATH, RADII, blend_mode=mode))
        assert response.success, (mode, response.message)
        assert mode in response.message
        times[mode] = response.motion_time
        arr = messages.trajectory_to_arrays(response.trajectory)
        if mode == 'stop':
            # At rest at every waypoint: some sample has speed ~0 near each corner.
            for corner in PATH[1:-1]:
                near = np.linalg.norm(arr['position'] - corner, axis=1) < 1e-3
                assert near.any()
    assert times['stop'] > times['fast']
    assert times['optimal'] <= times['fast'] * (1 + 1e-9)


def _ends_at(point, place):
    return point is not None and np.allclose([point.x, point.y, point.z], place, atol=1e-12)


def test_latched_topics(client):
    """~/trajectory, ~/planned_path and ~/markers carry the latest plan, for late joiners."""
    # A path of its own, so that the views of earlier tests' plans cannot pass for this one's.
    path_in = PATH * 1.25
    place = path_in[-1]
    response = client.plan(make_request(path_in, RADII))
    assert response.success, response.message
    want = messages.trajectory_to_arrays(response.trajectory)

    traj = client.latest('trajectory', MultiDOFJointTrajectory, accept=lambda m: _ends_at(
        m.points[-1].transforms[0].translation if m.points else None, place))
    got = messages.trajectory_to_arrays(traj)
    for key in ('t', 'position', 'velocity', 'acceleration'):
        np.testing.assert_array_equal(got[key], want[key])

    path = client.latest('planned_path', Path, accept=lambda m: _ends_at(
        m.poses[-1].pose.position if m.poses else None, place))
    assert path.header.frame_id == 'world'
    positions, quats, _ = messages.path_to_arrays(path)
    np.testing.assert_array_equal(positions, want['position'])

    def has_our_waypoints(msg):
        lists = [m for m in msg.markers if m.ns == 'waypoints']
        return bool(lists) and bool(lists[0].points) and _ends_at(lists[0].points[-1], place)

    markers = client.latest('markers', MarkerArray, accept=has_our_waypoints).markers
    assert markers[0].action == Marker.DELETEALL
    by_ns = {}
    for marker in markers[1:]:
        assert marker.header.frame_id == 'world'
        by_ns.setdefault(marker.ns, []).append(marker)
    assert set(by_ns) == set(views.MARKER_NAMESPACES)
    (spheres,) = by_ns['waypoints']
    assert spheres.type == Marker.SPHERE_LIST
    np.testing.assert_array_equal([[q.x, q.y, q.z] for q in spheres.points], path_in)
    zones = {m.id: m for m in by_ns['blend_zones']}
    assert sorted(zones) == [1, 2]
    for i, zone in zones.items():
        assert zone.type == Marker.SPHERE
        assert zone.scale.x == pytest.approx(2 * RADII[i])
        assert zone.color.a < 1.0
        centre = zone.pose.position
        np.testing.assert_array_equal([centre.x, centre.y, centre.z], path_in[i])
    (line,) = by_ns['path']
    assert line.type == Marker.LINE_STRIP
    np.testing.assert_array_equal([[q.x, q.y, q.z] for q in line.points], want['position'])


def _bad(name, **kwargs):
    return pytest.param(kwargs, id=name)


def _with(values, index, value):
    out = np.array(values, dtype=float)
    out[index] = value
    return out


BAD_REQUESTS = [
    _bad('no poses', positions=np.zeros((0, 3)), radii=(), expect=['no poses']),
    _bad('one pose', positions=PATH[:1], radii=(), expect=['1 pose', 'at least 2']),
    _bad('nan coordinate', positions=_with(PATH, (2, 1), np.nan), expect=['pose 2', 'nan']),
    _bad('inf coordinate', positions=_with(PATH, (1, 2), np.inf), expect=['pose 1', 'inf']),
    _bad('huge coordinate', positions=_with(PATH, (3, 0), 1e12), expect=['3', '1e+12']),
    _bad('radii length', radii=[0.0, 0.01], expect=['blend_radii', '2', '4 poses']),
    _bad('negative radius', radii=[0.0, 0.01, -0.1, 0.0], expect=['pose 2', '-0.1']),
    _bad('nan radius', radii=[0.0, np.nan, 0.01, 0.0], expect=['pose 1', 'nan']),
    _bad('inf radius', radii=[0.0, 0.01, np.inf, 0.0], expect=['pose 2', 'inf']),
    _bad('angles length', blend_angles=[0.1], expect=['blend_angles', '1', '4 poses']),
    _bad('negative angle', blend_angles=[0.0, -0.2, 0.1, 0.0], expect=['pose 1', '-0.2']),
    _bad('unknown mode', blend_mode='fastest', expect=['fastest', 'fast, normal']),
    _bad('zero quaternion mid-path',
         orientation=np.array([IDENTITY, IDENTITY, (0.0, 0.0, 0.0, 0.0), IDENTITY]),
         expect=['pose 2', 'rotation']),
    _bad('zero quaternion', orientation=(0.0, 0.0, 0.0, 0.0), expect=['pose 0', 'rotation']),
    _bad('nan quaternion',
         orientation=np.array([IDENTITY, (np.nan, 0.0, 0.0, 1.0), IDENTITY, IDENTITY]),
         expect=['pose 1', 'not finite']),
    _bad('pose frame differs', pose_frame_ids=['', 'map', '', ''],
         expect=['pose 1', "'map'", "'world'"]),
    _bad('pose frame differs from default frame', frame_id='', pose_frame_ids=['', '', 'map', ''],
         expect=['pose 2', "'map'", "'world'"]),
    _bad('all poses identical', positions=np.zeros((3, 3)), radii=(), expect=['same point']),
    _bad('pick and place identical', positions=PATH[[1, 1]], radii=(), expect=['same point']),
    _bad('minus inf coordinate', positions=_with(PATH, (0, 2), -np.inf),
         expect=['pose 0', 'position.z', '-inf']),
    _bad('1e300 coordinate', positions=_with(PATH, (1, 1), 1e300), expect=['1', '1e+300']),
    _bad('motion too long', positions=_with(PATH, (3, 0), 1e5),
         expect=['setpoints', '200000']),
    _bad('more poses than max_waypoints',
         positions=np.column_stack([np.arange(10001) * 1e-3, np.arange(10001) % 2 * 1e-3,
                                    np.zeros(10001)]),
         radii=(), expect=['10001 poses', 'max_waypoints = 10000']),
    _bad('radii too many', radii=[0.0] * 5, expect=['blend_radii', '5', '4 poses']),
    _bad('negative radius at the pick', radii=[-1.0, 0.0, 0.0, 0.0], expect=['pose 0', '-1']),
    _bad('nan angle', blend_angles=[0.0, np.nan, 0.1, 0.0], expect=['pose 1', 'nan']),
    _bad('inf angle', blend_angles=[0.0, 0.1, np.inf, 0.0], expect=['pose 2', 'inf']),
    _bad('mode in capitals', blend_mode='FAST', expect=["'FAST'", 'fast, normal']),
    _bad('huge mode string', blend_mode='x' * 100000, expect=['100000 characters']),
    _bad('inf quaternion',
         orientation=np.array([IDENTITY, IDENTITY, (0.0, np.inf, 0.0, 1.0), IDENTITY]),
         expect=['pose 2', 'not finite']),
    _bad('nan quaternion at the place',
         orientation=np.array([IDENTITY, IDENTITY, IDENTITY, (0.0, 0.0, 0.0, np.nan)]),
         expect=['pose 3', 'not finite']),
    _bad('tiny quaternion',
         orientation=np.array([IDENTITY, (1e-12, 0.0, 0.0, 0.0), IDENTITY, IDENTITY]),
         expect=['pose 1', 'rotation']),
]


@pytest.mark.parametrize('bad', BAD_REQUESTS)
def test_malformed_request(client, session, bad):
    """A malformed request fails with a message naming the problem; the node keeps serving."""
    bad = dict(bad)
    expect = bad.pop('expect')
    kwargs = {'positions': PATH, 'radii': RADII, 'frame_id': 'world'}
    kwargs.update(bad)
    request = make_request(kwargs.pop('positions'), kwargs.pop('radii'), **kwargs)
    response = client.plan(request)
    assert not response.success
    for text in expect:
        assert text in response.message, (text, response.message)
    assert len(response.trajectory.points) == 0
    good = client.plan(make_request(PATH, RADII))
    assert good.success, good.message
    assert session.process.alive()
