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
6-DOF plans through a real node process: streamed poses pass the orientation checks.

The checks are trajcheck's pose checks, fed the received setpoints only
(quaternions, angular velocity and acceleration of transforms[0],
velocities[0], accelerations[0]): unit quaternions, pick and place
orientations, angular rates against the quaternions' differences, the limits
and the zones.  The node's response carries no effective blend angles, so
the zones checked are the requested ones (the node may only use less).
"""

import math
import time
from types import SimpleNamespace

from nav_msgs.msg import Path
import numpy as np
from pickplace_ros import messages
from pickplace_ros.client import make_request
from pickplace_ros.planner import Limits, rotation
from pickplace_ros.planner.poses import MAX_BLEND_ANGLE
import pytest
from streamcheck import receive_all
import trajcheck

#: Lift, carry, lower (m), turning the wrist by 90 degrees about z over the three waypoints.
POSITIONS = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.15], [0.3, 0.0, 0.15], [0.6, 0.0, 0.15],
                      [0.6, 0.0, 0.0]])
RADII = np.array([0.0, 0.05, 0.05, 0.05, 0.0])
ANGLES = np.array([0.0, 0.2, 0.2, 0.2, 0.0])


def about(axis, angle):
    """Return the quaternion (4,) of a rotation by angle (rad) about axis (3,)."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.append(math.sin(0.5 * angle) * axis, math.cos(0.5 * angle))


QUATS = np.array([rotation.multiply(about([0, 0, 1], math.radians(a)), about([1, 0, 0], math.pi))
                  for a in (0, 20, 60, 90, 90)])


@pytest.fixture(scope='module')
def config(client):
    """Return (Limits with 6 axes, update_rate, default_blend_angle) of the node."""
    values = client.get_parameters(['max_velocity', 'max_acceleration', 'max_jerk',
                                    'update_rate', 'default_blend_angle'])
    limits = Limits(values['max_velocity'], values['max_acceleration'], values['max_jerk'])
    return limits, values['update_rate'], values['default_blend_angle']


def as_sample(arr):
    """Return the PoseSample-like view of message arrays (messages.points_to_arrays)."""
    return SimpleNamespace(position=arr['position'], orientation=arr['orientation'],
                           linear_velocity=arr['velocity'],
                           linear_acceleration=arr['acceleration'],
                           angular_velocity=arr['angular_velocity'],
                           angular_acceleration=arr['angular_acceleration'])


def check_poses(arr, positions, quats, radii, angles, limits):
    trajcheck.check_pose_samples(arr['t'], as_sample(arr), positions, quats, radii,
                                 np.minimum(angles, MAX_BLEND_ANGLE), limits)


def test_streamed_poses_pass_the_orientation_checks(client, recorder, config):
    limits, rate, _ = config
    response = client.plan(make_request(POSITIONS, RADII, orientation=QUATS,
                                        blend_angles=ANGLES, execute=True))
    assert response.success, response.message
    arr = receive_all(recorder, response)
    count = len(arr['t'])
    check_poses(arr, POSITIONS, QUATS, response.effective_blend_radii, ANGLES, limits)
    # The stream is the response's trajectory, orientation and angular rates included.
    want = messages.trajectory_to_arrays(response.trajectory)
    for key in ('orientation', 'angular_velocity', 'angular_acceleration'):
        np.testing.assert_array_equal(arr[key], want[key])
    # The wrist turns through the middle waypoint (blended, not stopped).
    near = np.argmin(np.linalg.norm(arr['position'] - POSITIONS[2], axis=1))
    assert abs(arr['angular_velocity'][near, 2]) > 0.1
    # ~/planned_path carries the sampled orientations.
    path = client.latest('planned_path', Path, accept=lambda m: len(m.poses) == count)
    _, quats, _ = messages.path_to_arrays(path)
    np.testing.assert_array_equal(quats, want['orientation'])


def test_sign_flips_and_default_angles(client, config):
    """Mixed signs (q and -q) plan the same motion; empty blend_angles use the default."""
    limits, _, default = config
    flipped = QUATS * np.array([1, -1, 1, -1, -1])[:, None]
    plain = client.plan(make_request(POSITIONS, RADII, orientation=QUATS))
    mixed = client.plan(make_request(POSITIONS, RADII, orientation=flipped))
    assert plain.success and mixed.success, (plain.message, mixed.message)
    a = messages.trajectory_to_arrays(plain.trajectory)
    b = messages.trajectory_to_arrays(mixed.trajectory)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    check_poses(b, POSITIONS, flipped, mixed.effective_blend_radii,
                np.full(len(POSITIONS), default), limits)


def test_pure_rotation_and_half_turn(client, config):
    limits, _, _ = config
    positions = np.zeros((3, 3))
    positions[2, 0] = 0.1
    quats = np.array([(0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 1.0, 0.0)])
    response = client.plan(make_request(positions, [0.0, 0.02, 0.0], orientation=quats,
                                        blend_angles=[0.0, 0.3, 0.0]))
    assert response.success, response.message
    arr = messages.trajectory_to_arrays(response.trajectory)
    check_poses(arr, positions, quats, response.effective_blend_radii, [0.0, 0.3, 0.0], limits)
    # Half turn about +z: positive angular velocity about z during the rotation.
    assert arr['angular_velocity'][:, 2].max() > 0.5
    assert arr['angular_velocity'][:, 2].min() >= 0.0


def test_stop_mid_stream_keeps_the_pose_checks(client, recorder, config):
    limits, rate, _ = config
    response = client.plan(make_request(POSITIONS * 2.0, RADII, orientation=QUATS,
                                        blend_angles=ANGLES, execute=True))
    assert response.success, response.message
    time.sleep(0.5 * response.motion_time)
    stopped = client.stop()
    assert stopped.success, stopped.message
    recorder.wait_until_quiet(0.5, timeout=response.motion_time + 10.0)
    arr = recorder.arrays()
    t = arr['t']
    assert t[-1] < response.motion_time - 0.05
    np.testing.assert_allclose(t[:-1], np.arange(len(t) - 1) / rate, rtol=0, atol=1e-9)
    s = as_sample(arr)
    vmax, amax, jmax = limits.velocity, limits.acceleration, limits.jerk
    trajcheck.check_limits(np.hstack([s.linear_velocity, s.angular_velocity]),
                           np.hstack([s.linear_acceleration, s.angular_acceleration]), None,
                           vmax, amax, jmax)
    trajcheck.check_unit_quaternions(s.orientation)
    u = slice(0, -1)
    trajcheck.check_angular_rates(t[u], s.orientation[u], s.angular_velocity[u],
                                  s.angular_acceleration[u], vmax[3:], amax[3:], jmax[3:])
    trajcheck.check_pose_geometry(s.position, s.orientation, POSITIONS * 2.0, QUATS,
                                  response.effective_blend_radii, ANGLES)
    assert not np.any(s.angular_velocity[-1]) and not np.any(s.linear_velocity[-1])
