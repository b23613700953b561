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
Requests that the campaigns (bench/soak.py, test_node_stops.py) found failing, kept as tests.

Each is rebuilt exactly (same float operations) from the draw that found it.
"""

import numpy as np
from pickplace_ros.planner import Limits, plan_poses
import trajcheck

#: The node's default limits (config/planner.yaml).
NODE_LIMITS = Limits([1.0, 1.0, 1.0, 1.5, 1.5, 1.5], [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
                     [50.0, 50.0, 50.0, 80.0, 80.0, 80.0])


def zigzag(n, step, ahead, side, offset):
    """Return n waypoints (n, 3) m: step along ahead, every other one step along side too."""
    ahead, side, offset = (np.array(x) for x in (ahead, side, offset))
    pts = np.arange(n)[:, None] * step * ahead + (np.arange(n) % 2)[:, None] * step * side
    return pts + offset


def test_node_stops_seed_141_plans():
    """
    A 34-waypoint zig-zag (10 mm steps, default radii 0.05 m) planned through the node.

    Two blends left a segment of 1.85e-10 m whose boundary speeds differed by
    one ulp (3e-17 m/s); ramping that difference needs 1.94e-10 m (the
    square root of it), so the profile raised 'segment too short' and the
    node refused the request.  Speeds that differ by rounding are now one
    speed (tolerances.SPEED_ROUNDING).
    """
    pts = zigzag(34, 0.00997890603124637,
                 [-0.02912454676575904, -0.6956284879186934, -0.7178110946284135],
                 [-0.6529240725957343, 0.5569854181635064, -0.5132810140441826],
                 [0.013775726967348412, 0.11084886581651193, 0.09422682213641165])
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (len(pts), 1))
    traj = plan_poses(pts, quats, np.full(len(pts), 0.05), np.full(len(pts), 0.2), NODE_LIMITS)
    trajcheck.check_pose_all(traj, pts, quats, NODE_LIMITS)
