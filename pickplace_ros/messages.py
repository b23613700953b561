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
Conversions between ROS messages and numpy arrays.

Every function here is pure: it builds new messages or arrays and mutates
none of its arguments.  Units are SI throughout: positions in m, times in s,
velocities in m/s (rad/s), accelerations in m/s^2 (rad/s^2).  Quaternions
are arrays ordered (x, y, z, w), as in geometry_msgs/Quaternion.

Messages built here may share sub-messages with their arguments (a setpoint
shares its point with the trajectory it comes from): treat built messages as
read-only.
"""

from collections import deque
from itertools import compress
from itertools import repeat
from operator import attrgetter
from operator import itemgetter
from typing import Dict, List, Optional, Sequence, Tuple

from builtin_interfaces.msg import Duration
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from geometry_msgs.msg import Pose
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import Quaternion
from geometry_msgs.msg import Transform
from geometry_msgs.msg import Twist
from geometry_msgs.msg import Vector3
from nav_msgs.msg import Path
import numpy as np
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory
from trajectory_msgs.msg import MultiDOFJointTrajectoryPoint

_NS_PER_S = 1_000_000_000
Arrays = Dict[str, np.ndarray]


# --------------------------------------------------------------------------- bulk building

# A large trajectory is ~11 messages a point.  Built through the generated constructors
# (keyword handling, an import and a default sub-message per nested field, then the
# property setters) that costs ~12 us a point; here every message of one class is created
# empty at once and each field column is stored straight into its slot by map(), so the
# per-field loop runs in C (measured by bench/node.py, stage "build").  The messages are the
# same to rclpy's conversion and to ==; _check_fields keeps the constructor's value.
_NEW = object.__new__
_CHECK_FIELDS: Dict[type, bool] = {}


def _bulk(cls, count: int, **columns) -> list:
    """
    Return count new messages of class cls, each field set from its column.

    columns: every field of cls by name, each an iterable of count values
    (a list, or itertools.repeat for one shared value).  A field left out
    raises ValueError (its slot would be unset).
    """
    fields = {slot[1:] for slot in cls.__slots__} - {'check_fields'}
    if fields != set(columns):
        raise ValueError(f'{cls.__name__}: columns {sorted(columns)} are not its fields '
                         f'{sorted(fields)}')
    if cls not in _CHECK_FIELDS:
        _CHECK_FIELDS[cls] = cls()._check_fields
    msgs = list(map(_NEW, repeat(cls, count)))
    slots = cls.__dict__
    for name, values in columns.items():
        deque(map(slots['_' + name].__set__, msgs, values), maxlen=0)
    deque(map(slots['_check_fields'].__set__, msgs, repeat(_CHECK_FIELDS[cls])), maxlen=0)
    return msgs


def _xyz(cls, values) -> list:
    """Return one cls (Vector3, Point: x, y, z; Quaternion: x, y, z, w) per row of values."""
    values = np.asarray(values, dtype=float)
    names = 'xyzw'[:values.shape[1]]
    return _bulk(cls, len(values), **{name: values[:, j].tolist()
                                      for j, name in enumerate(names)})


def _listed(items) -> list:
    """Return [[item] for item in items] (a sequence field of one message each), at C speed."""
    return list(map(list, zip(items)))


def _with_header(msg, frame_id: str, stamp: Optional[Time]):
    """Set msg.header's frame_id and stamp (None: left zero); return msg."""
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def point_messages(positions) -> List[Point]:
    """Return one geometry_msgs/Point per row of positions (K, 3) in m."""
    return _xyz(Point, np.asarray(positions, dtype=float).reshape(-1, 3))


# --------------------------------------------------------------------------- time


def time_from_ns(nanoseconds: int) -> Time:
    """Return a builtin_interfaces/Time for a time in whole ns (>= 0)."""
    sec, nanosec = divmod(int(nanoseconds), _NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def duration_from_msg(msg) -> float:
    """Return the time in s of a builtin_interfaces Duration or Time message."""
    return msg.sec + msg.nanosec * 1e-9


# The readers below take the slots behind the generated properties (one C lookup each
# instead of a Python getter call): the same values, read ~2x faster.
_SEC_NANOSEC = attrgetter('_sec', '_nanosec')


def durations_from_msgs(msgs: Sequence) -> np.ndarray:
    """Return the times in s of a sequence of Duration/Time messages, shape (K,)."""
    both = np.array(list(map(_SEC_NANOSEC, msgs)), dtype=float).reshape(-1, 2)
    return both[:, 0] + both[:, 1] * 1e-9


def duration_parts(times) -> Tuple[np.ndarray, np.ndarray]:
    """Return (sec, nanosec) (K,) int64 of the Durations of times (K,) s, rounded to whole ns."""
    nanoseconds = np.round(np.asarray(times, dtype=float) * _NS_PER_S).astype(np.int64)
    return np.divmod(nanoseconds, _NS_PER_S)


def _durations(times) -> List[Duration]:
    """Return one builtin_interfaces/Duration per time (K,) in s, rounded to whole ns."""
    sec, nanosec = duration_parts(times)
    return _bulk(Duration, sec.size, sec=sec.tolist(), nanosec=nanosec.tolist())


# --------------------------------------------------------------------------- paths

_POSE_FIELDS = attrgetter(*(f'_pose._{part}._{axis}' for part, axes in (
    ('position', 'xyz'), ('orientation', 'xyzw')) for axis in axes))


def path_to_arrays(path: Path) -> Tuple[np.ndarray, np.ndarray, List[str]]:
    """
    Split a nav_msgs/Path into arrays.

    Returns (positions (N, 3) in m, quaternions (N, 4) as x, y, z, w -- not
    normalised, frame_ids: list of the N per-pose header.frame_id strings).
    """
    poses = path.poses
    values = np.array(list(map(_POSE_FIELDS, poses)), dtype=float).reshape(-1, 7)
    frame_ids = list(map(attrgetter('_header._frame_id'), poses))
    return values[:, :3].copy(), values[:, 3:].copy(), frame_ids


def arrays_to_path(positions, quaternions=None, frame_id: str = '', stamp: Optional[Time] = None,
                   pose_frame_ids: Optional[Sequence[str]] = None) -> Path:
    """
    Build a nav_msgs/Path.

    positions: (N, 3) in m; quaternions: (4,) one orientation for every pose or
    (N, 4) one per pose, x, y, z, w (default identity); frame_id: the path's
    header.frame_id; stamp: builtin_interfaces/Time or None (zero);
    pose_frame_ids: None (per-pose frame ids left empty) or N strings.
    Every pose has sub-messages of its own (a caller may edit one pose).
    """
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    count = len(positions)
    poses = _bulk(Pose, count, position=point_messages(positions),
                  orientation=_xyz(Quaternion, _orientations(quaternions, count)))
    stamps = _bulk(Time, count, sec=repeat(0), nanosec=repeat(0))
    frames = repeat('') if pose_frame_ids is None else list(pose_frame_ids)
    headers = _bulk(Header, count, stamp=stamps, frame_id=frames)
    msg = _with_header(Path(), frame_id, stamp)
    msg.poses = _bulk(PoseStamped, count, header=headers, pose=poses)
    return msg


def pose_message(position, quaternion) -> Pose:
    """Build a geometry_msgs/Pose from a position (3,) m and a quaternion (4,) x, y, z, w."""
    return _bulk(Pose, 1, position=point_messages(position),
                 orientation=_xyz(Quaternion, np.reshape(quaternion, (1, 4))))[0]


def twist_message(linear, angular) -> Twist:
    """Build a geometry_msgs/Twist from linear (3,) m/s and angular (3,) rad/s velocities."""
    return _twists(np.reshape(linear, (1, 3)), np.reshape(angular, (1, 3)))[0]


def _twists(linear, angular) -> List[Twist]:
    """Return one geometry_msgs/Twist per row of linear and angular (K, 3)."""
    return _bulk(Twist, len(linear), linear=_xyz(Vector3, linear),
                 angular=_xyz(Vector3, angular))


def _orientations(quaternions, count):
    """Broadcast None, (4,) or (count, 4) quaternions to a (count, 4) float array."""
    if quaternions is None:
        quaternions = (0.0, 0.0, 0.0, 1.0)
    quats = np.asarray(quaternions, dtype=float)
    if quats.ndim == 1:
        quats = np.broadcast_to(quats, (count, 4))
    return quats


def _vectors(values, count):
    """Broadcast None (zeros) or (count, 3) values to a (count, 3) float array."""
    if values is None:
        return np.zeros((count, 3))
    return np.asarray(values, dtype=float).reshape(count, 3)


# --------------------------------------------------------------------------- trajectories


def trajectory_points(times, position, velocity, acceleration, orientation=None,
                      angular_velocity=None,
                      angular_acceleration=None) -> List[MultiDOFJointTrajectoryPoint]:
    """
    Build one MultiDOFJointTrajectoryPoint per sample (one joint each).

    times: (K,) time_from_start in s; position, velocity, acceleration:
    (K, 3) in m, m/s, m/s^2; orientation: None (identity), (4,) for every
    sample or (K, 4), x, y, z, w; angular_velocity, angular_acceleration:
    None (zero) or (K, 3) in rad/s, rad/s^2.  Returns a list of K points,
    each with sub-messages of its own.
    """
    times = np.asarray(times, dtype=float).reshape(-1)
    count = times.size
    transforms = _bulk(Transform, count, translation=_xyz(Vector3, _vectors(position, count)),
                       rotation=_xyz(Quaternion, _orientations(orientation, count)))
    velocities = _twists(_vectors(velocity, count), _vectors(angular_velocity, count))
    accelerations = _twists(_vectors(acceleration, count),
                            _vectors(angular_acceleration, count))
    return _bulk(MultiDOFJointTrajectoryPoint, count, transforms=_listed(transforms),
                 velocities=_listed(velocities), accelerations=_listed(accelerations),
                 time_from_start=_durations(times))


def pose_trajectory_points(times, sample,
                           start: int = 0) -> List[MultiDOFJointTrajectoryPoint]:
    """
    Build trajectory points from sampled poses (see trajectory_points).

    times: (K,) s; sample: a PoseSample-like object with position,
    orientation, linear_velocity, linear_acceleration, angular_velocity and
    angular_acceleration arrays (K, ...); start: the first sample to convert.
    Returns a list of K - start points.
    """
    return trajectory_points(
        np.asarray(times)[start:], sample.position[start:], sample.linear_velocity[start:],
        sample.linear_acceleration[start:], sample.orientation[start:],
        sample.angular_velocity[start:], sample.angular_acceleration[start:])


def trajectory_message(points: Sequence[MultiDOFJointTrajectoryPoint], frame_id: str,
                       joint_name: str, stamp: Optional[Time] = None) -> MultiDOFJointTrajectory:
    """
    Build the whole MultiDOFJointTrajectory from points (see trajectory_points).

    stamp: builtin_interfaces/Time of the trajectory start (None: zero,
    meaning "start when received" in trajectory_msgs).
    """
    msg = _with_header(MultiDOFJointTrajectory(), frame_id, stamp)
    msg.joint_names = [joint_name]
    msg.points = list(points)
    return msg


def setpoint_header(frame_id: str, stamp: Time) -> Header:
    """Build the std_msgs/Header shared by every setpoint of one stream (stamp: start time)."""
    return Header(frame_id=frame_id, stamp=stamp)


def setpoint_message(header: Header, joint_names: List[str],
                     point: MultiDOFJointTrajectoryPoint) -> MultiDOFJointTrajectory:
    """
    Build a one-point MultiDOFJointTrajectory for the setpoint stream.

    header: from setpoint_header (shared, not copied); joint_names: list of
    one joint name; point: a MultiDOFJointTrajectoryPoint (shared).  This is
    the timer's hot path: no per-field work beyond three assignments.
    """
    msg = MultiDOFJointTrajectory()
    msg.header = header
    msg.joint_names = joint_names
    msg.points = [point]
    return msg


def trajectory_to_arrays(msg: MultiDOFJointTrajectory) -> Arrays:
    """
    Convert the first joint of a MultiDOFJointTrajectory's points into arrays.

    Returns a dict: 't' (K,) time_from_start in s; 'position', 'velocity',
    'acceleration', 'angular_velocity', 'angular_acceleration' (K, 3);
    'orientation' (K, 4) x, y, z, w.  Missing velocities/accelerations
    come back as NaN.
    """
    return points_to_arrays(msg.points)


def _fields(*names):
    """Return an attrgetter of x, y, z of each named Vector3 (w too for 'rotation')."""
    return attrgetter(*(f'_{name}._{axis}' for name in names
                        for axis in ('xyzw' if name == 'rotation' else 'xyz')))


#: Per sequence field of a point: the getter of its first entry's numbers, and the array
#: keys those numbers fill, in order (with their widths).
_POINT_FIELDS = (
    ('transforms', _fields('translation', 'rotation'), (('position', 3), ('orientation', 4))),
    ('velocities', _fields('linear', 'angular'), (('velocity', 3), ('angular_velocity', 3))),
    ('accelerations', _fields('linear', 'angular'),
     (('acceleration', 3), ('angular_acceleration', 3))),
)


def points_to_arrays(points: Sequence[MultiDOFJointTrajectoryPoint]) -> Arrays:
    """
    Convert MultiDOFJointTrajectoryPoints (first joint of each) into arrays.

    Same keys and shapes as trajectory_to_arrays.  One pass per field, the
    attribute reads in C (operator.attrgetter), no per-point Python code.
    """
    count = len(points)
    out = {'t': durations_from_msgs(list(map(attrgetter('_time_from_start'), points)))}
    for field, getter, keys in _POINT_FIELDS:
        seqs = list(map(attrgetter('_' + field), points))
        have = np.fromiter(map(bool, seqs), dtype=bool, count=count)
        firsts = map(itemgetter(0), compress(seqs, have.tolist()))
        width = sum(size for _, size in keys)
        values = np.array(list(map(getter, firsts)), dtype=float).reshape(-1, width)
        column = 0
        for key, size in keys:
            out[key] = np.full((count, size), np.nan)
            out[key][have] = values[:, column:column + size]
            column += size
    return out


def setpoints_to_arrays(msgs: Sequence[MultiDOFJointTrajectory]) -> Arrays:
    """
    Convert received one-point setpoint messages into arrays.

    Returns the dict of points_to_arrays plus 'stamp' (K,) header.stamp in s
    and 'frame_id' (list of K strings).  Messages without points are skipped.
    """
    msgs = [m for m in msgs if m.points]
    out = points_to_arrays(list(map(itemgetter(0), map(attrgetter('_points'), msgs))))
    out['stamp'] = durations_from_msgs(list(map(attrgetter('_header._stamp'), msgs)))
    out['frame_id'] = list(map(attrgetter('_header._frame_id'), msgs))
    return out
