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

from typing import Dict, List, Optional, Sequence, Tuple

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import Transform
from geometry_msgs.msg import Twist
from nav_msgs.msg import Path
import numpy as np
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory
from trajectory_msgs.msg import MultiDOFJointTrajectoryPoint

_NS_PER_S = 1_000_000_000
Arrays = Dict[str, np.ndarray]


# --------------------------------------------------------------------------- time


def time_from_ns(nanoseconds: int) -> Time:
    """Return a builtin_interfaces/Time for a time in whole ns (>= 0)."""
    sec, nanosec = divmod(int(nanoseconds), _NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def duration_from_msg(msg) -> float:
    """Return the time in s of a builtin_interfaces Duration or Time message."""
    return msg.sec + msg.nanosec * 1e-9


def durations_from_msgs(msgs: Sequence) -> np.ndarray:
    """Return the times in s of a sequence of Duration/Time messages, shape (K,)."""
    return np.array([m.sec for m in msgs], dtype=float) + \
        np.array([m.nanosec for m in msgs], dtype=float) * 1e-9


# --------------------------------------------------------------------------- paths


def path_to_arrays(path: Path) -> Tuple[np.ndarray, np.ndarray, List[str]]:
    """
    Split a nav_msgs/Path into arrays.

    Returns (positions (N, 3) in m, quaternions (N, 4) as x, y, z, w -- not
    normalised, frame_ids: list of the N per-pose header.frame_id strings).
    """
    poses = path.poses
    positions = np.empty((len(poses), 3))
    quaternions = np.empty((len(poses), 4))
    frame_ids = []
    for i, stamped in enumerate(poses):
        p = stamped.pose.position
        q = stamped.pose.orientation
        positions[i] = (p.x, p.y, p.z)
        quaternions[i] = (q.x, q.y, q.z, q.w)
        frame_ids.append(stamped.header.frame_id)
    return positions, quaternions, frame_ids


def arrays_to_path(positions, quaternions=None, frame_id: str = '', stamp: Optional[Time] = None,
                   pose_frame_ids: Optional[Sequence[str]] = None) -> Path:
    """
    Build a nav_msgs/Path.

    positions: (N, 3) in m; quaternions: (4,) one orientation for every pose or
    (N, 4) one per pose, x, y, z, w (default identity); frame_id: the path's
    header.frame_id; stamp: builtin_interfaces/Time or None (zero);
    pose_frame_ids: None (per-pose frame ids left empty) or N strings.
    """
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    quats = _orientations(quaternions, len(positions))
    msg = Path()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    poses = []
    for i, (p, q) in enumerate(zip(positions.tolist(), quats.tolist())):
        stamped = PoseStamped()
        if pose_frame_ids is not None:
            stamped.header.frame_id = pose_frame_ids[i]
        pos = stamped.pose.position
        pos.x, pos.y, pos.z = p
        ori = stamped.pose.orientation
        ori.x, ori.y, ori.z, ori.w = q
        poses.append(stamped)
    msg.poses = poses
    return msg


def pose_message(position, quaternion) -> Pose:
    """Build a geometry_msgs/Pose from a position (3,) m and a quaternion (4,) x, y, z, w."""
    pose = Pose()
    pos, ori = pose.position, pose.orientation
    pos.x, pos.y, pos.z = (float(x) for x in position)
    ori.x, ori.y, ori.z, ori.w = (float(x) for x in quaternion)
    return pose


def twist_message(linear, angular) -> Twist:
    """Build a geometry_msgs/Twist from linear (3,) m/s and angular (3,) rad/s velocities."""
    twist = Twist()
    twist.linear.x, twist.linear.y, twist.linear.z = (float(x) for x in linear)
    twist.angular.x, twist.angular.y, twist.angular.z = (float(x) for x in angular)
    return twist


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


def _twist(linear, angular):
    """Return a Twist of two 3-sequences of Python floats (linear, angular)."""
    twist = Twist()
    lin, ang = twist.linear, twist.angular
    lin.x, lin.y, lin.z = linear
    ang.x, ang.y, ang.z = angular
    return twist


def trajectory_points(times, position, velocity, acceleration, orientation=None,
                      angular_velocity=None,
                      angular_acceleration=None) -> List[MultiDOFJointTrajectoryPoint]:
    """
    Build one MultiDOFJointTrajectoryPoint per sample (one joint each).

    times: (K,) time_from_start in s; position, velocity, acceleration:
    (K, 3) in m, m/s, m/s^2; orientation: None (identity), (4,) for every
    sample or (K, 4), x, y, z, w; angular_velocity, angular_acceleration:
    None (zero) or (K, 3) in rad/s, rad/s^2.  Returns a list of K points.
    """
    times = np.asarray(times, dtype=float).reshape(-1)
    count = times.size
    # Plain Python floats and ints: the message setters check types, and
    # tolist() converts the whole array at C speed instead of per element.
    pos = _vectors(position, count).tolist()
    vel = _vectors(velocity, count).tolist()
    acc = _vectors(acceleration, count).tolist()
    quat = _orientations(orientation, count).tolist()
    omega = _vectors(angular_velocity, count).tolist()
    alpha = _vectors(angular_acceleration, count).tolist()
    nanoseconds = np.round(times * _NS_PER_S).astype(np.int64).tolist()
    points = []
    for i in range(count):
        transform = Transform()
        tr = transform.translation
        tr.x, tr.y, tr.z = pos[i]
        rot = transform.rotation
        rot.x, rot.y, rot.z, rot.w = quat[i]
        point = MultiDOFJointTrajectoryPoint()
        point.transforms = [transform]
        point.velocities = [_twist(vel[i], omega[i])]
        point.accelerations = [_twist(acc[i], alpha[i])]
        dur = point.time_from_start
        dur.sec, dur.nanosec = divmod(nanoseconds[i], _NS_PER_S)
        points.append(point)
    return points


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
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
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


def points_to_arrays(points: Sequence[MultiDOFJointTrajectoryPoint]) -> Arrays:
    """
    Convert MultiDOFJointTrajectoryPoints (first joint of each) into arrays.

    Same keys and shapes as trajectory_to_arrays.
    """
    count = len(points)
    out = {
        't': durations_from_msgs([p.time_from_start for p in points]),
        'position': np.full((count, 3), np.nan),
        'orientation': np.full((count, 4), np.nan),
        'velocity': np.full((count, 3), np.nan),
        'angular_velocity': np.full((count, 3), np.nan),
        'acceleration': np.full((count, 3), np.nan),
        'angular_acceleration': np.full((count, 3), np.nan),
    }
    for i, point in enumerate(points):
        if point.transforms:
            tr = point.transforms[0]
            out['position'][i] = (tr.translation.x, tr.translation.y, tr.translation.z)
            out['orientation'][i] = (tr.rotation.x, tr.rotation.y, tr.rotation.z,
                                     tr.rotation.w)
        if point.velocities:
            tw = point.velocities[0]
            out['velocity'][i] = (tw.linear.x, tw.linear.y, tw.linear.z)
            out['angular_velocity'][i] = (tw.angular.x, tw.angular.y, tw.angular.z)
        if point.accelerations:
            tw = point.accelerations[0]
            out['acceleration'][i] = (tw.linear.x, tw.linear.y, tw.linear.z)
            out['angular_acceleration'][i] = (tw.angular.x, tw.angular.y, tw.angular.z)
    return out


def setpoints_to_arrays(msgs: Sequence[MultiDOFJointTrajectory]) -> Arrays:
    """
    Convert received one-point setpoint messages into arrays.

    Returns the dict of points_to_arrays plus 'stamp' (K,) header.stamp in s
    and 'frame_id' (list of K strings).  Messages without points are skipped.
    """
    msgs = [m for m in msgs if m.points]
    out = points_to_arrays([m.points[0] for m in msgs])
    out['stamp'] = durations_from_msgs([m.header.stamp for m in msgs])
    out['frame_id'] = [m.header.frame_id for m in msgs]
    return out
