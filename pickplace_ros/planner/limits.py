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

"""Per-axis kinematic limits."""

import math

import numpy as np
from numpy.typing import ArrayLike

from .errors import PlanningError

#: The most axes the planner handles (three translations, three rotations).
MAX_AXES = 6


class Limits:
    """
    Velocity, acceleration and jerk limits, one entry per axis.

    Units follow the axes: m/s, m/s^2, m/s^3 for translations, rad/s,
    rad/s^2, rad/s^3 for rotations.  Each entry must be finite and > 0.
    The three arrays have shape (D,), 1 <= D <= 6.
    """

    def __init__(self, max_velocity: ArrayLike, max_acceleration: ArrayLike,
                 max_jerk: ArrayLike) -> None:
        arrays = []
        for name, values in (('max_velocity', max_velocity),
                             ('max_acceleration', max_acceleration),
                             ('max_jerk', max_jerk)):
            arr = np.array(values, dtype=float).reshape(-1)
            if not 1 <= arr.size <= MAX_AXES:
                raise PlanningError(
                    f'{name} has {arr.size} entries; 1 to {MAX_AXES} are supported',
                    value=arr.size)
            for axis, x in enumerate(arr):
                if not (math.isfinite(x) and x > 0.0):
                    raise PlanningError(
                        f'{name}[{axis}] = {float(x)!r}: limits must be finite and > 0', value=x)
            arrays.append(arr)
        if len({arr.size for arr in arrays}) != 1:
            raise PlanningError('max_velocity, max_acceleration and max_jerk differ in length '
                                f'({arrays[0].size}, {arrays[1].size}, {arrays[2].size})')
        self.velocity, self.acceleration, self.jerk = arrays
        for arr in arrays:
            arr.setflags(write=False)

    @property
    def dimension(self) -> int:
        """Return the number of axes D."""
        return self.velocity.size

    def __repr__(self):
        """Show the three limit vectors."""
        return (f'Limits(max_velocity={self.velocity.tolist()}, '
                f'max_acceleration={self.acceleration.tolist()}, '
                f'max_jerk={self.jerk.tolist()})')
