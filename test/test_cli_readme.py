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
Every `ros2` line of README.md, taken from the file at test time, run as written.

The lines run through bash from the repository root (those of "Build in a ROS 2 workspace"
from a workspace root whose src/pickplace_ros is this repository), against the node the
README's own `ros2 run` line starts: lines that start a node (`ros2 run`, `ros2 launch`) come
up and end cleanly on Ctrl-C; streaming lines (`topic echo`, `topic hz`) start first and must
have shown a message by the end; every other line runs in README order and must succeed.
"""

import re

from cli_tools import Background
from cli_tools import needs_launch
from cli_tools import needs_ros2
from cli_tools import PLANNER
from cli_tools import readme_commands
from cli_tools import ROOT
from cli_tools import run_asked_again
from cli_tools import run_ros2
from cli_tools import start_node
from cli_tools import stop_daemon
from cli_tools import wait_for_listed
from cli_tools import words
from pickplace_ros.client import isolated_env
import pytest

WORKSPACE_SECTION = 'Build in a ROS 2 workspace'
COMMANDS = readme_commands()


def _kind(command):
    """Return 'node' (starts a node), 'stream' (runs until ended) or 'call' for a ros2 line."""
    verb = tuple(words(command)[1:3])
    if verb[0] in ('run', 'launch'):
        return 'node'
    if verb in (('topic', 'echo'), ('topic', 'hz')) and '--once' not in words(command):
        return 'stream'
    return 'call'


def _lines(kind, workspace=False):
    """Return the README commands of one kind, in README order, in or out of the workspace."""
    return [c for section, c in COMMANDS
            if _kind(c) == kind and (section == WORKSPACE_SECTION) == workspace]


def _readme_default_motion_time():
    """Return the README table's `motion_time` (s) of the default blend_mode, or None."""
    match = re.search(r'^\| `\w+` \(default\) \| ([0-9.]+) \|', (ROOT / 'README.md').read_text(
        encoding='utf-8'), re.MULTILINE)
    return float(match.group(1)) if match else None


def check_call(command, status, out):
    """Assert that a README line that runs to its end did what it says."""
    where = f'README line {command!r} (exit status {status}):\n{out}'
    assert status == 0, where
    assert 'Traceback' not in out, where
    w = words(command)
    verb = tuple(w[1:3])
    if verb == ('service', 'call'):
        assert 'response:' in out, where
        if w[4] == 'pickplace_interfaces/srv/PlanPath':
            assert 'success=True' in out, where
            readme_time = _readme_default_motion_time()
            if readme_time is not None and 'blend_mode' not in command:
                motion = float(re.search(r'motion_time=([0-9.e+-]+)', out).group(1))
                assert motion == pytest.approx(readme_time, abs=1e-3), where
    elif verb == ('param', 'set'):
        # `param set` exits 0 also when the node refuses: the output says which.
        assert 'Set parameter successful' in out, where
    elif verb == ('param', 'get'):
        assert re.search(r'(value is|values are):', out), where
    elif verb == ('param', 'describe'):
        assert f'Parameter name: {w[4]}' in out and 'Type: ' in out, where
    elif verb == ('action', 'send_goal'):
        assert 'Goal accepted' in out and 'SUCCEEDED' in out, where


def _wait_for_subscriptions(env, topic, count, tries=10):
    """Ask `ros2 topic info` until topic has count subscriptions; return True if it has."""
    for _ in range(tries):
        status, out = run_ros2(['ros2', 'topic', 'info', topic], env)
        match = re.search(r'Subscription count: (\d+)', out)
        if status == 0 and match and int(match.group(1)) >= count:
            return True
    return False


def test_extraction_takes_commands_as_bash_reads_them():
    """Quoted arguments over several lines and continued lines are one command; text is not."""
    text = '\n'.join([
        '## One', 'ros2 outside a block', '```bash', '# ros2 in a comment',
        'ros2 service call /a b/srv/C \\', '  "{x: [', '    1]}"',
        'scripts/ros-env python', 'ros2 param get /n p', '```', '## Two', '```python',
        'ros2 = 1', '```', '```bash', 'ros2 topic echo /t', '```'])
    commands = readme_commands(text)
    assert commands == [('One', 'ros2 service call /a b/srv/C \\\n  "{x: [\n    1]}"'),
                        ('One', 'ros2 param get /n p'), ('Two', 'ros2 topic echo /t')]
    assert words(commands[0][1]) == ['ros2', 'service', 'call', '/a', 'b/srv/C',
                                     '{x: [\n    1]}']


def test_readme_names_the_cli_lines():
    """The extraction finds the README's command lines (a reformat cannot empty the test)."""
    verbs = {tuple(words(c)[1:3]) for section, c in COMMANDS if section == 'Command line'}
    for verb in (('run', 'pickplace_ros'), ('launch', 'pickplace_ros'), ('service', 'call'),
                 ('topic', 'echo'), ('param', 'set'), ('param', 'describe')):
        assert verb in verbs, f'no `ros2 {" ".join(verb)}` line in README "Command line"'
    assert _lines('node', workspace=True), f'no ros2 run line in README "{WORKSPACE_SECTION}"'
    assert _readme_default_motion_time() is not None, 'no default row in the README blend table'


@needs_ros2
def test_readme_lines_against_the_node(ros_domain_id):
    """The README's `ros2 run` line starts the node; its other lines work against it."""
    env = isolated_env(ros_domain_id)
    runs = [c for c in _lines('node') if words(c)[1] == 'run']
    streams = _lines('stream')
    node = start_node(runs[0], env)
    started = []
    try:
        # The README lines use the daemon: it must know the node first (see cli_tools).
        assert wait_for_listed(env), f'{PLANNER} never listed:\n{node.output()}'
        for topic in {words(c)[3] for c in streams}:
            assert wait_for_listed(env, topic, 'topic'), f'{topic} never listed'
        started = [Background(c, env) for c in streams]
        echoes = [c for c in streams if words(c)[1:3] == ['topic', 'echo']]
        if echoes:
            assert _wait_for_subscriptions(env, words(echoes[0])[3], len(echoes)), (
                'the README echo lines never subscribed:\n'
                + '\n'.join(b.output() for b in started))
        for command in _lines('call'):
            status, out = run_asked_again(command, env)
            check_call(command, status, out)
        for stream in started:
            # echo ends each message it prints with '---'; hz prints an average rate.
            shown = stream.wait_for(r'(?m)^---$|average rate:', 20.0)
            assert shown, f'README line {stream.command!r} showed nothing:\n{stream.output()}'
    finally:
        for stream in started:
            stream.interrupt()
        status = node.interrupt()
        stop_daemon(env)
    out = node.output()
    assert status == 0, f'{runs[0]!r} ended with {status}:\n{out}'
    assert 'Traceback' not in out, out


def _start_and_interrupt(command, env, cwd=ROOT):
    """Start a README node line, Ctrl-C it; assert it came up and ended cleanly."""
    node = start_node(command, env, cwd=cwd)
    status = node.interrupt()
    out = node.output()
    assert status == 0, f'README line {command!r} ended with {status}:\n{out}'
    assert 'Traceback' not in out and 'exit code' not in out, (
        f'README line {command!r} did not end cleanly:\n{out}')
    if words(command)[1] == 'launch':
        assert 'process has finished cleanly' in out, out


@needs_launch
def test_readme_launch_lines(ros_domain_id):
    """Every README `ros2 launch` line brings the node up; Ctrl-C ends it cleanly."""
    lines = [c for c in _lines('node') if words(c)[1] == 'launch']
    assert lines
    for command in lines:
        _start_and_interrupt(command, isolated_env(ros_domain_id))


@needs_ros2
def test_readme_other_run_lines(ros_domain_id, tmp_path):
    """The other `ros2 run` lines (the workspace section's from a workspace root) start nodes."""
    # A workspace root as the section has it: src/pickplace_ros is this repository.
    (tmp_path / 'src').mkdir()
    (tmp_path / 'src' / 'pickplace_ros').symlink_to(ROOT)
    lines = [(c, tmp_path) for c in _lines('node', workspace=True)]
    lines += [(c, ROOT) for c in _lines('node') if words(c)[1] == 'run'][1:]
    assert lines
    for command, cwd in lines:
        _start_and_interrupt(command, isolated_env(ros_domain_id), cwd=cwd)
