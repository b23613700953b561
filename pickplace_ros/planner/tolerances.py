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
Every numeric tolerance of the core, named in one place.

Two families, as Ruckig keeps them apart:

- ``*_SLACK``: how far a computed value may pass a *limit* (a kinematic
  limit, a length budget) and still count as within it: rounding of the
  closed forms, never a real excess.  Relative to the quantity compared.
- ``*_PRECISION``: how close an iteration or a comparison gets to its
  *target* (a root, a rest, a straight line) before it stops or treats
  two values as equal.

``*_MAX_STEPS`` cap iterations whose precision normally ends them earlier.
Units are stated per entry; "relative" ones multiply the quantity compared.
"""

# --- limit slack --------------------------------------------------------------------------

#: Relative slack on a segment length below the ramp distance before the segment counts as
#: too short (profile.segment_profile then raises): the rounding of the ramp distance itself.
#: No absolute slack: the speeds the sweeps hand over fit exactly (max_reachable_speed steps
#: its root down until the ramp fits, fits() is stricter than this).
LENGTH_SLACK = 1e-9
#: Relative slack on boundary speeds outside [0, v_max] treated as rounding (profile).
SPEED_SLACK = 1e-12
#: Boundary speeds of a segment this close (relative) are one speed when the segment is too
#: short to ramp between them: the ramp of a rounding-level difference needs the square
#: root of it (speeds 3e-17 m/s apart, 2e-10 m; test_found_seeds.py), no length slack does.
SPEED_ROUNDING = 1e-14
#: Relative slack on a ramp that fits a length "exactly" (speed sweeps); below LENGTH_SLACK.
FIT_SLACK = 1e-12
#: Margin taken off the closed-form joint blend scale, then the factor (1 - this) by which
#: it backs off until the blend fits (fast blend).
BLEND_SCALE_SLACK = 1e-12
BLEND_BACKOFF_SLACK = 1e-9
#: Relative excess over a limit the stop's dense check accepts (the plan's own values at
#: its limits carry rounding of this order).
LIMIT_SLACK = 1e-9

# --- target precision ---------------------------------------------------------------------

#: Waypoints closer than this (axes' units) are duplicates.
DUPLICATE_PRECISION = 1e-9
#: Corners whose direction changes by less than this angle (rad) are straight.
COLINEAR_PRECISION = 1e-9
#: Direction components (of a unit vector) at most this count as zero: no axis limit binds.
AXIS_COMPONENT_PRECISION = 1e-12
#: The peak-speed Newton iteration stops when its step is below this times the root (the
#: double-precision resolution, 2 ulp).
PEAK_NEWTON_PRECISION = 4e-16
PEAK_NEWTON_MAX_STEPS = 60
#: Relative bracket width at which the blend speed search stops (of the speed cap).
BLEND_SPEED_PRECISION = 1e-4
BLEND_SPEED_MAX_STEPS = 200
#: Unit direction vectors may differ from norm 1 by this (Lloyd-Hayward inputs).
UNIT_PRECISION = 1e-9
#: Polynomial roots whose imaginary part is below this (relative) count as real.
ROOT_IMAG_PRECISION = 1e-6
#: Rotation directions whose unit vectors differ by less than this sine are parallel.
PARALLEL_PRECISION = 1e-9
#: Quaternions with a norm below this are rejected: they encode no rotation.  The node
#: checks requests against the same value.
MIN_QUATERNION_NORM = 1e-6
#: Unit quaternions with |w| up to this count as half turns for the sign tie-break.
HALF_TURN_PRECISION = 1e-12
#: Speed (relative to its limit) and acceleration (relative to its limit) below which a
#: plan counts as at rest (stop).
REST_PRECISION = 1e-12
#: Relative offset of "just before" a piece boundary, to read the left-hand piece (stop).
LEFT_SIDE_PRECISION = 1e-12
#: Floor of |x'| relative to v_max when scaling a stop, so a resting axis sets no bound.
STOP_SPEED_PRECISION = 1e-9
#: The stop's scale search ends when the largest feasible scale is known to this ratio.
STOP_SCALE_PRECISION = 1.002
#: Smallest divisor in the stop's Newton step on sigma(tau) (1/s; s > 0 before the end).
DIVISOR_FLOOR = 1e-300
