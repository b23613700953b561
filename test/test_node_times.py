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
Strictly increasing time_from_start in every message, for durations that are whole periods.

A motion whose duration is an exact multiple of the period (1.2 s at
100 Hz: the README's example) once gave the last grid sample and the end the
same time_from_start; a controller interpolating between points divides by
zero there.  Straight lines of length L at the node's default limits last
L + 0.3 s (v/a + a/j = 0.3 s of ramps at 1 m/s, 5 m/s^2, 50 m/s^3), so the
sweep below covers durations 0.6 to 2.0 s at every rate from 1 to 1000 Hz
that divides them: in the response, on the latched ~/trajectory and, for a
few, on the ~/setpoints stream.
"""

import threading
import time

import numpy as np
from pickplace_ros import messages
from pickplace_ros.client import make_request
from pickplace_ros.qos import LATCHED_QOS
import pytest
from streamcheck import check_increasing
from streamcheck import receive_all
from trajectory_msgs.msg import MultiDOFJointTrajectory

#: Line lengths (m) and the durations (s) they take: L + 0.3 s.
LENGTHS = {0.3: 0.6, 0.45: 0.75, 0.7: 1.0, 0.9: 1.2, 1.7: 2.0}
RATES = (1, 2, 4, 5, 8, 10, 20, 25, 40, 50, 100, 125, 200, 250, 400, 500, 1000)
SWEEP = [(length, rate) for length, duration in LENGTHS.items() for rate in RATES
         if abs(duration * rate - round(duration * rate)) < 1e-9]
#: Streamed in full (the README's example first): (length m, rate Hz).
STREAMED = [(0.9, 100), (1.7, 1), (0.7, 1000), (0.45, 4)]


def line(length):
    """Return a straight line along x of length m."""
    return np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0]])


@pytest.fixture
def at_rate(client):
    """Return a function setting update_rate; put it back to 100 Hz afterwards."""
    def set_rate(rate):
        assert client.set_parameters({'update_rate': float(rate)})['update_rate'].successful
    yield set_rate
    set_rate(100)


def test_the_sweep_is_whole_periods():
    """Every duration has rates that divide it, 1 Hz and 1000 Hz among them."""
    assert len(SWEEP) >= 40
    assert {rate for _, rate in SWEEP} >= {1, 1000}


@pytest.fixture
def latched(client):
    """Subscribe to ~/trajectory once; return a function waiting for a plan's message."""
    got = []
    arrived = threading.Condition()

    def on_message(msg):
        with arrived:
            got.append(msg)
            arrived.notify_all()

    sub = client.node.create_subscription(MultiDOFJointTrajectory,
                                          client.planner + '/trajectory', on_message,
                                          LATCHED_QOS)

    def ending_at(x, count, timeout=10.0):
        """Return the message of count points ending at x m (each is returned once)."""
        deadline = time.monotonic() + timeout
        with arrived:
            while True:
                for msg in got:
                    last = msg.points[-1].transforms[0].translation.x if msg.points else None
                    if len(msg.points) == count and last == x:
                        got.remove(msg)
                        return msg
                assert arrived.wait(max(0.0, deadline - time.monotonic())), \
                    f'no trajectory ending at x = {x} m on ~/trajectory'

    yield ending_at
    client.node.destroy_subscription(sub)


def test_response_and_latched_trajectory(client, at_rate, latched):
    for rate in RATES:
        at_rate(rate)
        for length in [length for length, r in SWEEP if r == rate]:
            response = client.plan(make_request(line(length), [0.0, 0.0], blend_mode='stop'))
            assert response.success, response.message
            where = f'{length} m at {rate} Hz'
            t = messages.trajectory_to_arrays(response.trajectory)['t']
            assert response.motion_time == pytest.approx(LENGTHS[length], abs=1e-9), where
            check_increasing(t, f'response, {where}')
            assert len(t) == round(LENGTHS[length] * rate) + 1, where
            assert t[-1] == pytest.approx(response.motion_time, abs=1e-9)
            check_increasing(messages.trajectory_to_arrays(latched(length, len(t)))['t'],
                             f'~/trajectory, {where}')


@pytest.mark.parametrize('length, rate', STREAMED)
def test_stream(client, recorder, at_rate, length, rate):
    at_rate(rate)
    response = client.plan(make_request(line(length), [0.0, 0.0], blend_mode='stop',
                                        execute=True))
    assert response.success, response.message
    streamed = receive_all(recorder, response)
    check_increasing(streamed['t'], f'~/setpoints, {length} m at {rate} Hz')
    check_increasing(streamed['stamp'] + streamed['t'], 'setpoint times on the node clock')
    assert streamed['t'][-1] == pytest.approx(response.motion_time, abs=1e-9)
