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
SIGINT and SIGTERM, any number at any moment, end the node with status 0 and no traceback.

``ros2 launch`` forwards a terminal's Ctrl-C to its processes itself, so a
node gets SIGINT twice; users press Ctrl-C again when shutdown seems slow.
Each run starts the node, brings it into one state (idle, streaming, in the
middle of planning a large path, executing a goal), then sends 2 to 5
signals, SIGINT or SIGTERM at random, the second 0.05 s after the first
(a double Ctrl-C), the rest at random gaps for as long as the process
lives: into its shutdown.  Seeds fix the randomness; ``pytest -m soak``
runs many more.  Nothing here depends on how fast the node ends.
"""

import random
import signal
import time

import numpy as np
from pickplace_ros.client import make_goal
from pickplace_ros.client import make_request
from pickplace_ros.client import PlannerSession
import pytest

LONG = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0], [0.6, 0.6, 0.0]])
STATES = ('idle', 'streaming', 'planning', 'goal')
#: Longest the node may take to end after the last signal, s (a hang, not a speed check).
EXIT_TIMEOUT = 30.0


def helix(n):
    """Return a helix of n waypoints, 5 mm apart (m): a plan that takes a while."""
    angle = np.arange(n) * 0.005 / 0.3
    return np.column_stack([0.3 * np.cos(angle), 0.3 * np.sin(angle), 1e-4 * np.arange(n)])


def enter(client, state, rng):
    """Bring the node into state; return once it is there (give or take rng's delay)."""
    if state == 'streaming':
        response = client.plan(make_request(LONG, [0.0, 0.1, 0.0], execute=True))
        assert response.success, response.message
    elif state == 'planning':
        # Not waited for: the signals arrive while the node plans.
        client.plan_client.call_async(make_request(helix(1000)))
    elif state == 'goal':
        assert client.send_goal(make_goal(LONG, [0.0, 0.1, 0.0])).accepted
    time.sleep(rng.uniform(0.0, 0.4))


def signal_run(ros_domain_id, client, state, seed):
    """Run the node into state, signal it 2-5 times; return (status, output, signals sent)."""
    rng = random.Random(seed)
    session = PlannerSession(ros_domain_id, client=client)
    sent = []
    try:
        enter(session.client, state, rng)
        process = session.process.process
        count = rng.randint(2, 5)
        gaps = [0.05] + [rng.uniform(0.0, 0.3) for _ in range(count - 2)]
        for gap in [0.0] + gaps:
            time.sleep(gap)
            if process.poll() is not None:
                break
            sig = rng.choice([signal.SIGINT, signal.SIGTERM])
            process.send_signal(sig)
            sent.append(sig.name)
        status = process.wait(EXIT_TIMEOUT)
    finally:
        session.close(signal.SIGKILL)
    out, err = session.process.output()
    return status, out + err, sent


def check_run(ros_domain_id, client, state, seed):
    status, output, sent = signal_run(ros_domain_id, client, state, seed)
    assert status == 0, f'{state}, signals {sent}: exit status {status}\n{output[-3000:]}'
    assert 'Traceback' not in output, f'{state}, signals {sent}:\n{output[-3000:]}'
    assert 'cannot use Destroyable' not in output


@pytest.mark.parametrize('seed', range(2))
@pytest.mark.parametrize('state', STATES)
def test_signals_end_the_node_cleanly(ros_domain_id, planner_client, state, seed):
    """2-5 SIGINT/SIGTERM in one state of the node: exit 0, no traceback."""
    check_run(ros_domain_id, planner_client, state, seed)


@pytest.mark.soak
@pytest.mark.parametrize('seed', range(100, 125))
@pytest.mark.parametrize('state', STATES)
def test_soak_signals_end_the_node_cleanly(ros_domain_id, planner_client, state, seed):
    """As above, 100 runs more."""
    check_run(ros_domain_id, planner_client, state, seed)
