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
The action ~/execute_path through the real `ros2 action send_goal --feedback`.

The goal is the README's PlanPath request (its `ros2 service call` line, without `execute`):
the move that blends. The feedback and result fields are those of
pickplace_interfaces/action/ExecutePath.
"""

import importlib.util
import re

from cli_tools import needs_ros2
from cli_tools import PLANNER
from cli_tools import readme_commands
from cli_tools import ROOT
from cli_tools import run_ros2
from cli_tools import start_node
from cli_tools import stop_daemon
from cli_tools import words
from pickplace_ros.client import isolated_env
import pytest
import yaml

START = 'ros2 run pickplace_ros pickplace_planner --ros-args --params-file config/planner.yaml'
ACTION = PLANNER + '/execute_path'
ACTION_TYPE = 'pickplace_interfaces/action/ExecutePath'
#: The node's parameters (config/planner.yaml): the goal leaves them in force.
PARAMS = yaml.safe_load((ROOT / 'config' / 'planner.yaml').read_text(encoding='utf-8'))[
    '/**']['ros__parameters']
PHASES = {'segment', 'blend', 'stopping'}

pytestmark = [
    needs_ros2,
    pytest.mark.skipif(importlib.util.find_spec('pickplace_interfaces.action') is None,
                       reason='no pickplace_interfaces/action/ExecutePath in this build (the '
                       'action server ~/execute_path is not merged yet)'),
]


def readme_goal():
    """Return the README's PlanPath request as a dict of ExecutePath goal fields."""
    call = next(c for section, c in readme_commands() if section == 'Command line'
                and words(c)[1:3] == ['service', 'call']
                and words(c)[4] == 'pickplace_interfaces/srv/PlanPath')
    request = yaml.safe_load(words(call)[5])
    request.pop('execute', None)
    return request


def parse_send_goal(out):
    """Return (feedback dicts, result dict, final status) from `ros2 action send_goal` output."""
    feedback, result, status = [], None, None
    pieces = re.split(r'^(Feedback|Result):\n', out, flags=re.MULTILINE)
    for label, text in zip(pieces[1::2], pieces[2::2]):
        text, _, rest = text.partition('Goal finished with status: ')
        if rest:
            status = rest.split()[0]
        doc = yaml.safe_load(text.strip())
        if label == 'Feedback':
            feedback.append(doc)
        else:
            result = doc
    return feedback, result, status


@pytest.fixture(scope='module')
def env(ros_domain_id):
    """Start the node with `ros2 run` for the module; return the CLI's environment."""
    env = isolated_env(ros_domain_id)
    node = start_node(START, env)
    try:
        yield env
    finally:
        node.interrupt()
        stop_daemon(env)


def test_send_goal_with_feedback(env):
    """The README move as a goal: feedback through the motion, then the result at rest."""
    goal = readme_goal()
    status, out = run_ros2(['ros2', 'action', 'send_goal', '--feedback', ACTION, ACTION_TYPE,
                            yaml.safe_dump(goal, default_flow_style=True, width=10**6)], env)
    assert status == 0 and 'Traceback' not in out, out
    assert 'Goal accepted' in out, out
    feedback, result, final = parse_send_goal(out)
    assert final == 'SUCCEEDED', out
    assert result['success'] is True and not result['stopped_early'], result
    motion = result['motion_time']
    period = 1.0 / PARAMS['update_rate']
    # executed_time spans the first to the last streamed setpoint: the whole motion.
    assert abs(result['executed_time'] - motion) <= period + 1e-9, result
    place = goal['path']['poses'][-1]['pose']['position']
    for axis, value in place.items():
        assert result['final_pose']['position'][axis] == pytest.approx(value, abs=1e-9)
    # At least 10 Hz over the motion; the CLI may miss the first ones while it subscribes.
    assert len(feedback) >= 0.5 * 10 * motion, (len(feedback), motion)
    times = [f['time_from_start'] for f in feedback]
    assert times == sorted(times) and 0 <= times[0] and times[-1] <= motion + 1e-9
    for f in feedback:
        assert f['phase'] in PHASES, f
        assert f['time_remaining'] == pytest.approx(motion - f['time_from_start'], abs=1e-6)
        assert f['fraction_done'] == pytest.approx(f['time_from_start'] / motion, abs=1e-6)
        assert 0 <= f['waypoint_index'] < len(goal['path']['poses'])
    # The README move blends (see test_cli_blend_example.py): the feedback shows it.
    assert 'blend' in {f['phase'] for f in feedback}, [f['phase'] for f in feedback]


def test_bad_goal_is_answered(env):
    """A goal with one pose is refused or aborted with a reason, never a traceback."""
    goal = readme_goal()
    goal['path']['poses'] = goal['path']['poses'][:1]
    goal['blend_radii'] = []
    status, out = run_ros2(['ros2', 'action', 'send_goal', ACTION, ACTION_TYPE,
                            yaml.safe_dump(goal, default_flow_style=True, width=10**6)], env)
    assert status == 0 and 'Traceback' not in out, out
    feedback, result, final = parse_send_goal(out)
    assert 'Goal was rejected.' in out or (final == 'ABORTED' and result['success'] is False
                                           and 'pose' in result['message']), out
