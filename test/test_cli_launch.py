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
`ros2 launch pickplace_ros pickplace_planner.launch.py`: its arguments, and Ctrl-C.

Ctrl-C in a terminal sends SIGINT to the launch's whole process group, and launch then sends
SIGINT to the node itself: the node gets two (issue 10, defect 2). The test does the same,
20 times, and wants every end clean. A double Ctrl-C of `ros2 run` (two SIGINTs to its group)
must end as cleanly.
"""

import concurrent.futures
import signal
import time

from cli_tools import Background
from cli_tools import needs_launch
from cli_tools import needs_ros2
from cli_tools import READY
from cli_tools import run_many
from cli_tools import start_node
from pickplace_ros.client import isolated_env
import yaml

LAUNCH = ['ros2', 'launch', 'pickplace_ros', 'pickplace_planner.launch.py']
CTRL_C_RUNS = 20
#: Launches at once: the runs are independent (each node has its own name).
PARALLEL = 4


def ctrl_c(env, index):
    """Launch a node named ctrl_c_<index>, Ctrl-C it once it is up; return (status, output)."""
    launch = Background(LAUNCH + [f'node_name:=ctrl_c_{index}'], env)
    try:
        if not launch.wait_for(READY, 60.0):
            return None, 'never came up:\n' + launch.output()
        # Vary the moment a little (0-0.3 s after start-up), as a person would.
        time.sleep(0.1 * (index % 4))
    finally:
        status = launch.interrupt()
    return status, launch.output()


def unclean(status, out):
    """Return why an interrupted launch did not end cleanly, or '' if it did."""
    reasons = []
    if status != 0:
        reasons.append(f'launch exit status {status}')
    if 'process has finished cleanly' not in out:
        reasons.append('no "process has finished cleanly"')
    for text in ('Traceback', 'exit code -2', 'process has died'):
        if text in out:
            reasons.append(f'"{text}"')
    return ', '.join(reasons)


@needs_launch
def test_ctrl_c_20_times_every_end_clean(ros_domain_id):
    """SIGINT to the launch's process group 20 times: exit 0, the node finished cleanly."""
    env = isolated_env(ros_domain_id)
    with concurrent.futures.ThreadPoolExecutor(max_workers=PARALLEL) as pool:
        results = list(pool.map(lambda i: ctrl_c(env, i), range(CTRL_C_RUNS)))
    failed = [(i, unclean(status, out), out) for i, (status, out) in enumerate(results)
              if unclean(status, out)]
    report = '\n\n'.join(f'run {i}: {why}\n{out}' for i, why, out in failed[:2])
    assert not failed, (f'{len(failed)} of {CTRL_C_RUNS} Ctrl-C not clean '
                        f'(runs {[i for i, _, _ in failed]}):\n{report}')


@needs_launch
def test_launch_arguments(ros_domain_id, tmp_path):
    """params_file, node_name, namespace and log_level reach the node."""
    env = isolated_env(ros_domain_id)
    params = tmp_path / 'left.yaml'
    # '/**' applies to whatever the node is named.
    params.write_text(yaml.safe_dump(
        {'/**': {'ros__parameters': {'update_rate': 250.0, 'joint_name': 'left_tool'}}}))
    launch = Background(LAUNCH + [f'params_file:={params}', 'node_name:=planner_left',
                                  'namespace:=cell1', 'log_level:=debug'], env)
    try:
        assert launch.wait_for(READY, 60.0), launch.output()
        get = ['ros2', 'param', 'get', '--no-daemon', '--timeout', '10', '/cell1/planner_left']
        (rate_status, rate), (name_status, name) = run_many(
            [get + ['update_rate'], get + ['joint_name']], env)
    finally:
        status = launch.interrupt()
    out = launch.output()
    assert rate_status == 0 and rate.strip() == 'Double value is: 250.0', rate
    assert name_status == 0 and name.strip() == 'String value is: left_tool', name
    assert '/cell1/planner_left/plan_path' in out, out
    assert '[DEBUG]' in out, 'log_level:=debug shows debug messages'
    assert not unclean(status, out), unclean(status, out) + '\n' + out


def double_ctrl_c_of_run(env, index):
    """`ros2 run` a node, Ctrl-C twice 0.05 s apart; return (status, output)."""
    node = start_node(['ros2', 'run', 'pickplace_ros', 'pickplace_planner', '--ros-args',
                       '-r', f'__node:=double_ctrl_c_{index}'], env)
    try:
        node.signal_group(signal.SIGINT)
        time.sleep(0.05)
        node.signal_group(signal.SIGINT)
        node.process.wait(15.0)
    finally:
        status = node.interrupt()
    return status, node.output()


@needs_ros2
def test_ros2_run_double_ctrl_c(ros_domain_id):
    """Two SIGINTs 0.05 s apart to `ros2 run` and its node: exit 0, no traceback (3 runs)."""
    env = isolated_env(ros_domain_id)
    with concurrent.futures.ThreadPoolExecutor(max_workers=3) as pool:
        results = list(pool.map(lambda i: double_ctrl_c_of_run(env, i), range(3)))
    for status, out in results:
        assert status == 0 and 'Traceback' not in out, f'exit status {status}:\n{out}'
