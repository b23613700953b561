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
Checks of trajectories as the node's messages carry them (shared by the test_node_* modules).

They take the arrays of messages.points_to_arrays / setpoints_to_arrays
(times in s, positions in m, ...) and the node's limits, never the
planner's bookkeeping.
"""

import numpy as np


def check_increasing(t, where):
    """Assert times (K,) s strictly increase: no duplicate, no step back."""
    steps = np.diff(np.asarray(t, dtype=float))
    bad = np.flatnonzero(steps <= 0.0)
    assert not bad.size, (f'{where}: time_from_start not strictly increasing at samples '
                          f'{bad[:5].tolist()}: {np.asarray(t)[bad[0]:bad[0] + 2].tolist()}')


def receive_all(recorder, response, timeout=None):
    """
    Wait for the whole stream of an executed PlanPath response; return its recorded arrays.

    Asserts that exactly as many setpoints as the response's points arrived.
    """
    count = len(response.trajectory.points)
    assert recorder.wait_for_count(count, timeout or response.motion_time + 10.0), \
        f'{len(recorder.messages)} of {count} setpoints arrived'
    recorder.wait_until_quiet(0.2, timeout=5.0)
    recorded = recorder.arrays()
    assert len(recorded['t']) == count
    return recorded


def check_sequence(recorded, rate, stamp):
    """
    Check a recorded stream: k = 0.. (or a contiguous run) at k / rate, one stamp, rest at the end.

    recorded: setpoints_to_arrays of the stream; stamp: its header.stamp, s.
    Returns the sample numbers k of all but the last setpoint.
    """
    t = recorded['t']
    k = np.round(t[:-1] * rate).astype(int)
    assert np.all(np.diff(k) == 1), 'every k once, in order'
    np.testing.assert_allclose(t[:-1], k / rate, rtol=0, atol=1e-9)
    assert 0.0 < t[-1] - t[-2] <= 1.0 / rate + 1e-9
    np.testing.assert_array_equal(recorded['stamp'], np.full(len(t), stamp))
    assert not np.any(recorded['velocity'][-1]) and not np.any(recorded['acceleration'][-1])
    return k


def check_taylor(t, p, v, a, vmax, amax, jmax):
    """
    Assert samples (K,) s, (K, 3) m, m/s, m/s^2 keep the limits (3,), by finite differences.

    Bounds from Taylor's theorem with |jerk| <= jmax over a step dt:
    |dp/dt - v - a dt/2| <= jmax dt^2 / 6 and |dv/dt - a| <= jmax dt / 2;
    time_from_start has 1 ns resolution, allowed for as relative error in dt.
    p None: the rates only (angular velocity and acceleration have no position).
    """
    assert np.all(np.abs(v) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(a) <= amax * (1 + 1e-9))
    dt = np.diff(t)[:, None]
    slack = 2e-9 / dt
    assert p is None or np.all(np.abs(np.diff(p, axis=0) / dt - v[:-1] - a[:-1] * dt / 2)
                               <= jmax * dt ** 2 / 6 + vmax * slack + 1e-12)
    assert np.all(np.abs(np.diff(v, axis=0) / dt - a[:-1]) <= jmax * dt / 2 + amax * slack)
    assert np.all(np.abs(np.diff(a, axis=0)) / dt <= jmax * (1 + slack + 1e-9))
