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

"""The planner's own exception type, and the numeric conversion that raises it."""

import numpy as np


class PlanningError(ValueError):
    """
    Invalid planner input, with the offending waypoint and value.

    index is the waypoint index in the caller's input (None when the
    problem is not tied to one waypoint) and value the offending value.
    The message always names both, so it can be passed on to a user as is.
    """

    def __init__(self, message, index=None, value=None):
        super().__init__(message)
        self.index = index
        self.value = value


def as_float_array(values, what, shape):
    """
    Return values as a float ndarray; raise PlanningError if they are not numbers.

    what: how to call the values in the message ('waypoints'); shape: the
    expected shape as text ('(N, D)').
    """
    try:
        return np.array(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PlanningError(f'{what} are not a numeric {shape} array: {exc}') from None
