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
A PlanPath request (or ExecutePath goal) to a plan: ROS checks, the planner call, errors.

parse_request() makes the ROS-specific checks only (pose count, frames,
field lengths, the mode) and fills in the parameters' defaults; the numeric
checks are the planner's, whose PlanningError names the waypoint: make_plan()
turns it into a message naming the pose and the request field.
"""

from dataclasses import dataclass
import math
import time

import numpy as np
from pickplace_ros import messages
from pickplace_ros.parameters import short
from pickplace_ros.planner import Limits
from pickplace_ros.planner import MODES
from pickplace_ros.planner import plan_poses
from pickplace_ros.planner import PlanningError

#: Most setpoints one plan may have (motion time x update_rate): about 2 KB of Python objects
#: and 20 us each, so a request for a 1000 km move is refused instead of exhausting memory.
MAX_SETPOINTS = 200_000


class RequestError(ValueError):
    """A malformed request; the message says what is wrong, for the caller."""


@dataclass
class PlanInput:
    """A request after the ROS checks: what plan_poses() needs plus what the messages need."""

    positions: np.ndarray      # (N, 3) m
    quaternions: np.ndarray    # (N, 4) x, y, z, w as given (the planner normalises them)
    blend_radii: np.ndarray    # (N,) m
    blend_angles: np.ndarray   # (N,) rad, the orientation zones
    frame_id: str
    mode: str


@dataclass
class Plan:
    """
    A planned request, sampled at the update rate.

    times (K,) s from the start; sample: the planner's PoseSample at times;
    points: the K MultiDOFJointTrajectoryPoints of those samples;
    planning_time: s (wall clock, planning and sampling).
    """

    job: PlanInput
    config: object
    trajectory: object
    times: np.ndarray
    sample: object
    points: list
    planning_time: float

    @property
    def rate(self):
        """Setpoint rate in Hz."""
        return self.config.update_rate


def _per_pose(values, default, count, name):
    """Return a per-pose field (blend_radii, blend_angles) as (count,) floats, or the default."""
    values = np.asarray(values, dtype=float).reshape(-1)
    if values.size == 0:
        return np.full(count, float(default))
    if values.size != count:
        raise RequestError(f'{name} has {values.size} entries for {count} poses: give one per '
                           'pose, or none for the default')
    return values


def parse_request(request, config):
    """
    Check a PlanPath request or ExecutePath goal against config; return a PlanInput.

    request needs path, blend_radii, blend_angles and blend_mode.  Raises
    RequestError naming the pose and field.
    """
    count = len(request.path.poses)
    if count < 2:
        raise RequestError(f'the path has {"no poses" if count == 0 else "1 pose"}: need at '
                           'least 2 (pick and place)')
    if count > config.max_waypoints:
        raise RequestError(f'the path has {count} poses, more than max_waypoints = '
                           f'{config.max_waypoints}')
    mode = request.blend_mode or config.blend_mode
    if mode not in MODES:
        raise RequestError(f'unknown blend_mode {short(mode)}: use one of '
                           f'{", ".join(MODES)} (or empty for the parameter)')
    frame_id = request.path.header.frame_id or config.frame_id
    positions, quaternions, frame_ids = messages.path_to_arrays(request.path)
    for i, pose_frame in enumerate(frame_ids):
        if pose_frame and pose_frame != frame_id:
            raise RequestError(f'pose {i} is in frame {short(pose_frame)} but the path is in '
                               f'{short(frame_id)}: every pose must be in the path frame')
    radii = _per_pose(request.blend_radii, config.default_blend_radius, count, 'blend_radii')
    angles = _per_pose(request.blend_angles, config.default_blend_angle, count, 'blend_angles')
    return PlanInput(positions, quaternions, radii, angles, frame_id, mode)


def _same(a, b):
    return a == b or (a != a and b != b)  # NaN is the same NaN


def field_of(job, index, value):
    """
    Return the request field of pose index that holds value ('position.y', ...), or ''.

    Only a field that alone holds the value is named (a valid coordinate may
    equal a bad radius).
    """
    if isinstance(value, (list, tuple)):
        return 'orientation (x, y, z, w)'
    if not isinstance(value, (int, float)):
        return ''
    fields = [(f'position.{axis}', x) for axis, x in zip('xyz', job.positions[index])]
    fields += [(f'blend_radii[{index}]', job.blend_radii[index]),
               (f'blend_angles[{index}]', job.blend_angles[index])]
    names = [name for name, x in fields if _same(float(x), float(value))]
    return names[0] if len(names) == 1 else ''


def describe_error(exc, job):
    """Return a PlanningError's message in request terms: the pose, the field, the reason."""
    text = str(exc)
    index = getattr(exc, 'index', None)
    if index is None or not 0 <= index < len(job.positions):
        return text
    prefix = f'waypoint {index}: '
    if text.startswith(prefix):
        text = text[len(prefix):]
    name = field_of(job, index, getattr(exc, 'value', None))
    return f'pose {index}: {name + ": " if name else ""}{text}'


def make_plan(job, config):
    """
    Plan a checked request with the config's limits and sample it at its rate; return a Plan.

    Raises RequestError (naming the pose and field) when the planner refuses
    the input or the motion would need more than MAX_SETPOINTS setpoints.
    """
    rate = config.update_rate
    start = time.perf_counter()
    try:
        limits = Limits(config.max_velocity, config.max_acceleration, config.max_jerk)
        trajectory = plan_poses(job.positions, job.quaternions, job.blend_radii,
                                job.blend_angles, limits, mode=job.mode)
    except PlanningError as exc:
        raise RequestError(describe_error(exc, job)) from None
    count = math.floor(trajectory.duration * rate) + 2
    if count > MAX_SETPOINTS:
        raise RequestError(
            f'the motion takes {trajectory.duration:.6g} s: about {count} setpoints at '
            f'{rate:g} Hz, more than the {MAX_SETPOINTS} one plan may have; split the path '
            'or lower update_rate')
    times, sample = trajectory.sample_uniform(rate)
    planning_time = time.perf_counter() - start
    points = messages.pose_trajectory_points(times, sample)
    return Plan(job, config, trajectory, times, sample, points, planning_time)


def summary(plan):
    """Return the one-line summary of a plan (the response message's start)."""
    return (f'planned {len(plan.job.positions)} poses in {short(plan.job.frame_id)} '
            f'({plan.job.mode}): motion {plan.trajectory.duration:.3f} s, {len(plan.points)} '
            f'setpoints at {plan.rate:g} Hz, planning {plan.planning_time * 1e3:.1f} ms')
