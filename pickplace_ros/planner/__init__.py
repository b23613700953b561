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
The pickplace_ros core planner: numpy (and scipy for the optimal mode's LP), no ROS.

Jerk-limited, time-optimal trajectories through pick-and-place waypoints,
with the time-optimal blend of Schuurbiers (2007), the conventional
Lloyd-Hayward blend as a baseline, and ``mode='optimal'``, the minimum-time
motion inside the blend spheres (:mod:`.optimal`)::

    from pickplace_ros.planner import Limits, plan, PlanningError
    limits = Limits(max_velocity=[1, 1, 1], max_acceleration=[5, 5, 5], max_jerk=[50, 50, 50])
    traj = plan(waypoints, blend_radii, limits, mode='fast')   # (N, D), (N,)
    traj.duration; traj.sample(t); traj.sample_uniform(rate); traj.limit_report()

Full poses (positions and x, y, z, w quaternions, orientation blended too)::

    from pickplace_ros.planner import plan_poses
    limits6 = Limits(max_velocity=[1, 1, 1, 2, 2, 2], ...)    # m/s and rad/s per axis
    traj = plan_poses(positions, quaternions, blend_radii, blend_angles, limits6, mode='fast')
    s = traj.sample(t)   # s.position, s.orientation, s.angular_velocity, ...
"""

from . import rotation
from .api import plan
from .blend_laws import BlendLaw, MODES
from .errors import PlanningError
from .interface import MotionTrajectory
from .limits import Limits
from .poses import plan_poses, PoseSample, PoseTrajectory
from .stopping import StopTrajectory
from .tolerances import MIN_QUATERNION_NORM
from .trajectory import Trajectory

__all__ = ['BlendLaw', 'Limits', 'MIN_QUATERNION_NORM', 'MODES', 'MotionTrajectory',
           'PlanningError', 'PoseSample', 'PoseTrajectory', 'StopTrajectory', 'Trajectory',
           'plan', 'plan_poses', 'rotation']
