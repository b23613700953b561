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

"""The 3-D entry point: validate, clean the path, hand it to the named blend law."""

from .blend_laws import law_for
from .limits import Limits
from .path import clean_path
from .trajectory import Trajectory


def plan(waypoints, blend_radii, limits: Limits, mode: str = 'fast') -> Trajectory:
    """
    Plan a jerk-limited motion through waypoints.

    waypoints: (N, D) array, 2 <= N, 1 <= D <= 6, in the axes' units (m or
    rad).  blend_radii: (N,) sphere radius per waypoint (the first and last
    are ignored: pick and place are reached exactly, at rest).  limits:
    :class:`Limits` with D entries.  mode: one of :data:`MODES`.
    Returns a :class:`Trajectory`; raises :class:`PlanningError` on bad input,
    naming the waypoint.
    """
    law = law_for(mode)
    return law.plan(clean_path(waypoints, blend_radii, limits, law.merge_colinear))
