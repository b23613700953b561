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
The bulk message builders and readers of pickplace_ros.messages against the generated API.

The builders store fields straight into the messages' slots; these tests build
the same messages through the generated constructors and property setters (the
reference) and require equal messages, equal bytes on the wire after rclpy's
own conversion, and arrays read back exactly.
"""

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import Quaternion
from geometry_msgs.msg import Transform
from geometry_msgs.msg import Twist
from geometry_msgs.msg import Vector3
import numpy as np
from pickplace_interfaces.srv import PlanPath
from pickplace_ros import messages
import pytest
from rclpy.serialization import deserialize_message
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectoryPoint

COUNT = 57


@pytest.fixture(scope='module')
def samples():
    """Return random samples: times (K,) s, and (K, 3) / (K, 4) arrays by name."""
    rng = np.random.default_rng(7)
    out = {name: rng.normal(size=(COUNT, 3)) for name in (
        'position', 'velocity', 'acceleration', 'angular_velocity', 'angular_acceleration')}
    out['orientation'] = rng.normal(size=(COUNT, 4))
    # Whole and fractional seconds, one time that rounds up to the next second.
    out['t'] = np.concatenate([[0.0, 0.9999999996, 1.5], np.sort(rng.uniform(2, 90, COUNT - 3))])
    return out


def _vector(cls, values):
    return cls(**dict(zip('xyzw', (float(x) for x in values))))


def reference_point(t, p, q, v, w, a, alpha):
    """Build one point with the generated constructors (the reference)."""
    ns = int(round(t * 1e9))
    return MultiDOFJointTrajectoryPoint(
        transforms=[Transform(translation=_vector(Vector3, p), rotation=_vector(Quaternion, q))],
        velocities=[Twist(linear=_vector(Vector3, v), angular=_vector(Vector3, w))],
        accelerations=[Twist(linear=_vector(Vector3, a), angular=_vector(Vector3, alpha))],
        time_from_start=Duration(sec=ns // 10**9, nanosec=ns % 10**9))


def _built(samples):
    s = samples
    return messages.trajectory_points(s['t'], s['position'], s['velocity'], s['acceleration'],
                                      s['orientation'], s['angular_velocity'],
                                      s['angular_acceleration'])


def test_points_equal_the_constructors(samples):
    """Every built point equals the one the generated constructors build, field for field."""
    s = samples
    built = _built(samples)
    assert len(built) == COUNT
    for i, point in enumerate(built):
        want = reference_point(s['t'][i], s['position'][i], s['orientation'][i],
                               s['velocity'][i], s['angular_velocity'][i],
                               s['acceleration'][i], s['angular_acceleration'][i])
        assert point == want, i
        assert point._check_fields == want._check_fields
        assert repr(point) == repr(want)
    assert built[1].time_from_start.sec == 1 and built[1].time_from_start.nanosec == 0


def test_defaults_and_broadcast_orientation(samples):
    """No orientation: identity; one (4,) orientation: every point; no angular: zeros."""
    s = samples
    plain = messages.trajectory_points(s['t'], s['position'], s['velocity'], s['acceleration'])
    turned = messages.trajectory_points(s['t'], s['position'], s['velocity'],
                                        s['acceleration'], s['orientation'][3])
    for i in (0, COUNT - 1):
        zero = (0.0, 0.0, 0.0)
        assert plain[i] == reference_point(s['t'][i], s['position'][i], (0, 0, 0, 1),
                                           s['velocity'][i], zero, s['acceleration'][i], zero)
        assert turned[i].transforms[0].rotation == _vector(Quaternion, s['orientation'][3])


def test_points_share_nothing(samples):
    """Each point has sub-messages of its own: editing one leaves the others as built."""
    built = _built(samples)
    copy = deserialize_message(serialize_message(built[1]), MultiDOFJointTrajectoryPoint)
    built[0].transforms[0].translation.x = 123.0
    built[0].velocities[0].angular.y = 4.0
    built[0].time_from_start.sec = 99
    assert built[1] == copy


def test_wire_round_trip(samples):
    """The built response goes through rclpy's serialisation and comes back the same."""
    built = _built(samples)
    response = PlanPath.Response(success=True, motion_time=float(samples['t'][-1]))
    response.trajectory = messages.trajectory_message(built, 'world', 'tool')
    back = deserialize_message(serialize_message(response), PlanPath.Response)
    assert back == response
    assert back.trajectory.header.frame_id == 'world'
    assert list(back.trajectory.joint_names) == ['tool']


def test_arrays_read_back_exactly(samples):
    """trajectory_to_arrays of the received response gives the arrays it was built from."""
    built = _built(samples)
    msg = messages.trajectory_message(built, 'world', 'tool')
    received = deserialize_message(serialize_message(msg), type(msg))
    arr = messages.trajectory_to_arrays(received)
    for key in ('position', 'orientation', 'velocity', 'angular_velocity', 'acceleration',
                'angular_acceleration'):
        np.testing.assert_array_equal(arr[key], samples[key], err_msg=key)
    np.testing.assert_allclose(arr['t'], samples['t'], rtol=0, atol=1e-9)


def test_missing_entries_read_as_nan(samples):
    """A point without transforms, velocities or accelerations reads as NaN there only."""
    built = _built(samples)[:4]
    built[1] = MultiDOFJointTrajectoryPoint()
    built[2].velocities = []
    arr = messages.points_to_arrays(built)
    assert np.isnan(arr['position'][1]).all() and np.isnan(arr['orientation'][1]).all()
    assert np.isnan(arr['velocity'][2]).all() and np.isnan(arr['angular_velocity'][2]).all()
    np.testing.assert_array_equal(arr['acceleration'][2], samples['acceleration'][2])
    np.testing.assert_array_equal(arr['position'][[0, 2, 3]], samples['position'][[0, 2, 3]])
    assert arr['t'][1] == 0.0
    empty = messages.points_to_arrays([])
    assert empty['t'].shape == (0,) and empty['orientation'].shape == (0, 4)


def test_path_equals_the_constructors(samples):
    """arrays_to_path builds the path the constructors build; path_to_arrays inverts it."""
    positions, quats = samples['position'], samples['orientation']
    frames = [f'f{i}' for i in range(COUNT)]
    path = messages.arrays_to_path(positions, quats, 'world', pose_frame_ids=frames)
    assert path.header.frame_id == 'world'
    for i, stamped in enumerate(path.poses):
        want = PoseStamped()
        want.header.frame_id = frames[i]
        want.pose.position = _vector(Point, positions[i])
        want.pose.orientation = _vector(Quaternion, quats[i])
        assert stamped == want, i
    got_p, got_q, got_frames = messages.path_to_arrays(path)
    np.testing.assert_array_equal(got_p, positions)
    np.testing.assert_array_equal(got_q, quats)
    assert got_frames == frames
    # Every pose has its own header: a caller may change one pose's frame.
    plain = messages.arrays_to_path(positions[:3])
    plain.poses[0].header.frame_id = 'other'
    plain.poses[0].header.stamp.sec = 5
    assert [p.header.frame_id for p in plain.poses] == ['other', '', '']
    assert plain.poses[1].header.stamp.sec == 0
    assert plain.poses[2].pose.orientation == Quaternion()


def test_point_messages_and_single_builders():
    """point_messages, pose_message and twist_message equal their constructor-built twins."""
    rows = np.array([[1.0, 2.0, 3.0], [-4.0, 0.5, 6.0]])
    assert messages.point_messages(rows) == [Point(x=1.0, y=2.0, z=3.0),
                                             Point(x=-4.0, y=0.5, z=6.0)]
    pose = messages.pose_message(rows[0], (0.0, 0.0, 1.0, 0.0))
    assert pose.position == Point(x=1.0, y=2.0, z=3.0)
    assert pose.orientation == Quaternion(x=0.0, y=0.0, z=1.0, w=0.0)
    twist = messages.twist_message(rows[0], rows[1])
    assert twist == Twist(linear=Vector3(x=1.0, y=2.0, z=3.0),
                          angular=Vector3(x=-4.0, y=0.5, z=6.0))


def test_bulk_refuses_a_missing_field():
    """A builder that forgot a field fails loudly, naming the class, not with unset slots."""
    with pytest.raises(ValueError, match='Vector3'):
        messages._bulk(Vector3, 2, x=[1.0, 2.0], y=[0.0, 0.0])


def test_setpoints_read_back(samples):
    """setpoints_to_arrays reads one-point messages, their stamps and frames; skips empty ones."""
    built = _built(samples)[:3]
    header = messages.setpoint_header('world', messages.time_from_ns(2_500_000_000))
    msgs = [messages.setpoint_message(header, ['tool'], point) for point in built]
    msgs.insert(1, messages.trajectory_message([], 'elsewhere', 'tool'))
    received = [deserialize_message(serialize_message(m), type(m)) for m in msgs]
    arr = messages.setpoints_to_arrays(received)
    np.testing.assert_array_equal(arr['stamp'], [2.5] * 3)
    assert arr['frame_id'] == ['world'] * 3
    np.testing.assert_array_equal(arr['position'], samples['position'][:3])
    np.testing.assert_allclose(arr['t'], samples['t'][:3], rtol=0, atol=1e-9)
