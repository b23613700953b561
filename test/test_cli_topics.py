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
The node's topics through the real `ros2 topic echo` and `ros2 topic hz`.

The node is started by `ros2 run`; an rclpy client in this process starts the streams and
records them, so what the CLI shows is compared with what the node sent.
"""

import time

from cli_tools import Background
from cli_tools import needs_ros2
from cli_tools import PLANNER
from cli_tools import run_ros2
from cli_tools import start_node
from cli_tools import stop_daemon
from cli_tools import wait_for_subscribers
from pickplace_ros.client import isolated_env
from pickplace_ros.client import make_request
from pickplace_ros.client import PlannerClient
import pytest
import yaml

pytestmark = needs_ros2

START = 'ros2 run pickplace_ros pickplace_planner --ros-args --params-file config/planner.yaml'
#: A move of about 2.5 s, so that `topic hz` (one report a second) reports while it streams.
LONG_MOVE = [[0.0, 0.0, 0.1], [1.0, 0.0, 0.1], [1.0, 1.0, 0.1]]   # m
SETPOINTS = PLANNER + '/setpoints'
SETPOINT_TYPE = 'trajectory_msgs/msg/MultiDOFJointTrajectory'


@pytest.fixture(scope='module')
def planner(ros_domain_id):
    """Start the node with `ros2 run`; return (environment, PlannerClient) for the module."""
    env = isolated_env(ros_domain_id)
    node = start_node(START, env)
    try:
        with PlannerClient(ros_domain_id, name='test_cli_topics') as client:
            client.wait_for_planner()
            yield env, client
    finally:
        node.interrupt()
        stop_daemon(env)


def _nanoseconds(duration):
    """Return a builtin_interfaces Duration, as echoed (a dict sec, nanosec), in ns."""
    return duration['sec'] * 10**9 + duration['nanosec']


def test_echo_and_hz_show_the_stream(planner):
    """`topic echo` prints the setpoints the node sent, in order; `topic hz` reports a rate."""
    env, client = planner
    # The type named: echo would otherwise need the publisher discovered before it starts.
    echo = Background(['ros2', 'topic', 'echo', SETPOINTS, SETPOINT_TYPE], env,
                      stderr_apart=True)
    hz = Background(['ros2', 'topic', 'hz', SETPOINTS], env)
    try:
        assert wait_for_subscribers(client, SETPOINTS, 2), (echo.output() + echo.errors()
                                                            + hz.output())
        response = client.plan(make_request(LONG_MOVE, [0.0, 0.1, 0.0], execute=True))
        assert response.success, response.message
        # echo prints slower than the node streams under load: wait for the last point.  (The
        # reference is the answer, not a recorder of our own: a subscriber the graph shows may
        # not be matched by the node's writer yet, and would miss the first setpoints.)
        last = response.trajectory.points[-1].time_from_start
        assert echo.wait_for(rf'sec: {last.sec}\n\s+nanosec: {last.nanosec}\n---',
                             response.motion_time + 60.0), (echo.output()[-2000:]
                                                            + echo.errors()[-2000:])
        echoed = echo.output()
        rate = r'average rate: [0-9.]+\n.*window: [0-9]+'
        # `topic hz` may have found the topic only after that stream (its warning "does not
        # appear to be published yet", once in a clean-clone CI run): it gets more streams.
        for _ in range(3):
            if hz.wait_for(rate, 5.0):
                break
            again = client.plan(make_request(LONG_MOVE, [0.0, 0.1, 0.0], execute=True))
            if again.success:
                time.sleep(again.motion_time + 1.0)
            else:
                time.sleep(1.0)     # busy: the last stream's final setpoints still to go
        assert hz.wait_for(rate, 30.0), hz.output()
    finally:
        echo.interrupt()
        hz.interrupt()
    sent = {(p.time_from_start.sec, p.time_from_start.nanosec): p
            for p in response.trajectory.points}
    # The first stream's messages, up to the last complete one.
    text = echoed.rpartition('\n---\n')[0]
    shown = [d for d in yaml.safe_load_all(text) if isinstance(d, dict) and 'points' in d]
    assert shown, echo.output()[-2000:]
    times = [_nanoseconds(d['points'][0]['time_from_start']) for d in shown]
    assert all(a < b for a, b in zip(times, times[1:])), 'echoed in order, each once'
    for doc in shown:
        assert {'header', 'joint_names', 'points'} <= set(doc), (sorted(doc), echo.errors())
        point = doc['points'][0]
        planned = sent[(point['time_from_start']['sec'], point['time_from_start']['nanosec'])]
        assert doc['joint_names'] == list(response.trajectory.joint_names)
        assert doc['header']['frame_id'] == response.trajectory.header.frame_id
        translation = planned.transforms[0].translation
        assert point['transforms'][0]['translation'] == {
            'x': translation.x, 'y': translation.y, 'z': translation.z}
    rates = [float(line.split(':')[1]) for line in hz.output().splitlines()
             if line.startswith('average rate:')]
    assert rates and min(rates) > 0, hz.output()


def test_echo_latched_trajectory(planner):
    """`topic echo --once` of the latched ~/trajectory, without QoS flags, shows the last plan."""
    env, client = planner
    response = client.plan(make_request(LONG_MOVE, [0.0, 0.1, 0.0]))
    assert response.success, response.message
    # Without a daemon that knows the graph already, echo needs time to see the publisher
    # (whose QoS it adopts) before it subscribes.
    # --full-length: echo shortens arrays to 128 entries otherwise.
    status, out = run_ros2(['ros2', 'topic', 'echo', '--no-daemon', '--spin-time', '3', '--once',
                            '--full-length', PLANNER + '/trajectory'], env)
    assert status == 0, out
    doc = next(d for d in yaml.safe_load_all(out) if isinstance(d, dict))
    assert len(doc['points']) == len(response.trajectory.points)
    assert doc['joint_names'] == list(response.trajectory.joint_names)
    end = response.trajectory.points[-1].time_from_start
    assert doc['points'][-1]['time_from_start'] == {'sec': end.sec, 'nanosec': end.nanosec}
