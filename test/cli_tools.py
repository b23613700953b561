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
Helpers of the tests that drive the node with the real `ros2` command line (test_cli_*.py).

- README commands: the `ros2 ...` lines of README.md's bash blocks, as written (a quoted
  argument over several lines is one command), with the section they stand in.
- ros2(): run one command to its end; Background: a long-running one (a node, a launch,
  `topic echo`) in its own process group, ended the way a terminal's Ctrl-C ends it.
- The skip markers for machines without the CLI (`make cli` installs it here) or launch.

Times are in s.
"""

import concurrent.futures
import importlib.util
import os
from pathlib import Path
import re
import shlex
import shutil
import signal
import subprocess
import tempfile
import time

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / 'README.md'
ROS2 = shutil.which('ros2')
PLANNER = '/pickplace_planner'
#: The line the node logs once its services are up (node.py).
READY = re.compile(r'\]: ready: ')

NO_ROS2 = ('no ros2 executable on PATH: a full ROS install has one; here `make cli` installs '
           'it from ../shared/upstream')
HAVE_LAUNCH = (ROS2 is not None and importlib.util.find_spec('launch_ros') is not None
               and importlib.util.find_spec('composition_interfaces') is not None)
NO_LAUNCH = ('no ros2 launch (launch_ros and composition_interfaces): `make cli` installs them, '
             'scripts/ros-env sources the workspace of composition_interfaces')
needs_ros2 = pytest.mark.skipif(ROS2 is None, reason=NO_ROS2)
needs_launch = pytest.mark.skipif(not HAVE_LAUNCH, reason=NO_ROS2 if ROS2 is None else NO_LAUNCH)


def readme_commands(text=None):
    """
    Return the `ros2 ...` commands of README.md's bash blocks as (section, command) pairs.

    section is the title of the latest '## ' heading; command the text as written, a
    multi-line command (open quote, or a trailing backslash) joined with its newlines.
    """
    text = README.read_text(encoding='utf-8') if text is None else text
    commands = []
    section = ''
    in_bash = False
    pending = None
    for line in text.splitlines():
        if not in_bash:
            if line.startswith('## '):
                section = line[3:].strip()
            in_bash = line.strip() == '```bash'
            continue
        if line.strip() == '```':
            assert pending is None, f'unterminated command in README.md: {pending!r}'
            in_bash = False
            continue
        if pending is None:
            if not line.startswith('ros2 '):
                continue
            pending = line
        else:
            pending += '\n' + line
        if _complete(pending):
            commands.append((section, pending))
            pending = None
    return commands


def _complete(command):
    """Return True if a shell command has no open quote and no trailing backslash."""
    if command.endswith('\\'):
        return False
    try:
        shlex.split(command)
    except ValueError:  # 'No closing quotation'
        return False
    return True


def words(command):
    """Return the shell words of a command (as bash would pass them)."""
    # bash drops a backslash-newline (a continued line); shlex would keep the newline.
    return shlex.split(command.replace('\\\n', ''))


def run_ros2(command, env, cwd=ROOT, timeout=60.0):
    """
    Run a shell command line (a str, through bash as typed) or argument list to its end.

    Returns (exit status, stdout and stderr together as text).
    """
    args = ['bash', '-c', command] if isinstance(command, str) else list(command)
    result = subprocess.run(args, env=env, cwd=str(cwd), stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            timeout=timeout)
    return result.returncode, result.stdout


#: Times a `ros2` command that found no node (or hung) is asked again (1 s apart).
NOT_FOUND_RETRIES = 5


def run_asked_again(command, env, cwd=ROOT, timeout=60.0, hung_again=False):
    """
    Run a command line as run_ros2 does; ask again while it says `Node not found`.

    The daemon's graph cache can miss a node that is up, also after it listed it (the
    upstream README's "ask again"; seen in a clean-clone CI run: `ros2 param set` against the
    node `ros2 node list` had shown, several calls earlier).  hung_again: a command not
    ended after timeout s counts as hung (status None) and is asked again too, as a user
    would (`ros2 param set` waits for its answer without a timeout of its own).  Returns the
    last (status, output).
    """
    for attempt in range(NOT_FOUND_RETRIES + 1):
        if attempt:
            time.sleep(1.0)
        try:
            status, out = run_ros2(command, env, cwd, timeout)
        except subprocess.TimeoutExpired as exc:
            if not hung_again:
                raise
            status, out = None, f'no end after {timeout} s: {exc.output or ""}'
        if status == 0 or (status is not None and 'Node not found' not in out):
            break
    return status, out


def run_many(commands, env, cwd=ROOT, workers=5, timeout=60.0):
    """Run independent commands concurrently (a few at a time); return their results in order."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_ros2, c, env, cwd, timeout) for c in commands]
        return [f.result() for f in futures]


class Background:
    """
    A long-running command (a str for bash, or a list) in a new process group; a context manager.

    interrupt() does what Ctrl-C in a terminal does: SIGINT to the whole group (`ros2 run`
    does not forward signals; its node gets the terminal's SIGINT itself). Output goes to a
    temporary file (a full pipe would block the command). stderr_apart: stderr goes to a
    file of its own (errors()), not into output(): a command whose stdout is parsed (`topic
    echo`'s YAML) writes stdout in blocks when it is a file, and a warning on stderr could
    land inside a document.
    """

    def __init__(self, command, env, cwd=ROOT, stderr_apart=False):
        self.command = command
        args = ['bash', '-c', command] if isinstance(command, str) else list(command)
        self._out = tempfile.TemporaryFile()
        self._err = tempfile.TemporaryFile() if stderr_apart else None
        self.process = subprocess.Popen(args, env=env, cwd=str(cwd), stdin=subprocess.DEVNULL,
                                        stdout=self._out,
                                        stderr=self._err or subprocess.STDOUT,
                                        start_new_session=True)
        self.returncode = None

    def output(self):
        """Return everything the command wrote so far (stdout, and stderr unless apart)."""
        return _written(self._out)

    def errors(self):
        """Return what the command wrote on stderr so far if it is kept apart, else ''."""
        return '' if self._err is None else _written(self._err)

    def wait_for(self, pattern, timeout=30.0):
        """Wait until the output matches a regex (str or compiled); return the match or None."""
        pattern = re.compile(pattern) if isinstance(pattern, str) else pattern
        deadline = time.monotonic() + timeout
        while True:
            match = pattern.search(self.output())
            if match or time.monotonic() > deadline:
                return match
            if self.process.poll() is not None:
                return pattern.search(self.output())
            time.sleep(0.05)

    def interrupt(self, timeout=15.0):
        """SIGINT the process group, wait up to timeout s (then SIGKILL it); return the status."""
        if self.process.poll() is None:
            self.signal_group(signal.SIGINT)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.signal_group(signal.SIGKILL)
                self.process.wait(5.0)
        # Whatever of the group outlived the leader (a node orphaned by ros2 run) goes too.
        self.signal_group(signal.SIGKILL)
        self.returncode = self.process.returncode
        return self.returncode

    def signal_group(self, sig):
        """Send sig to the command's process group (as a terminal sends Ctrl-C to its job)."""
        try:
            os.killpg(self.process.pid, sig)
        except ProcessLookupError:
            pass

    def __enter__(self):
        """Return self."""
        return self

    def __exit__(self, *exc):
        """End the command (SIGINT to its group, then SIGKILL)."""
        self.interrupt()
        return False


def _written(file):
    """Return the text written to a temporary file so far (its position left at the end)."""
    file.flush()
    file.seek(0)
    text = file.read().decode(errors='replace')
    file.seek(0, os.SEEK_END)
    return text


def start_node(command, env, cwd=ROOT, timeout=60.0):
    """Start a node command in the background; return it once the node logged READY."""
    node = Background(command, env, cwd)
    if not node.wait_for(READY, timeout):
        node.interrupt()
        raise AssertionError(f'{command!r} did not come up within {timeout:g} s:\n'
                             + node.output())
    return node


def wait_for_listed(env, name=PLANNER, kind='node', tries=10):
    """
    Ask `ros2 <kind> list` (through the daemon) until it lists name; return True if it does.

    The daemon's first answers on a fresh domain can miss a node or topic that is up (known
    upstream behaviour), and `ros2 topic echo` without a type fails on a topic the daemon has
    not seen, so the README's daemon-backed lines only run once the daemon has seen them.
    """
    for _ in range(tries):
        status, out = run_ros2(['ros2', kind, 'list'], env)
        if status == 0 and name in out.split():
            return True
        time.sleep(0.2)
    return False


def wait_for_subscribers(client, topic, count, timeout=30.0):
    """Wait until topic has count subscribers (seen by a PlannerClient); return True if so."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if client.node.count_subscribers(topic) >= count:
            return True
        time.sleep(0.05)
    return False


def stop_daemon(env):
    """Stop this domain's ros2 daemon (started by the daemon-backed commands)."""
    run_ros2(['ros2', 'daemon', 'stop'], env)


def assert_clean_end(status, output, what):
    """Assert that a node ended by SIGINT exited 0 without a traceback."""
    assert status == 0, f'{what}: exit status {status}\n{output}'
    assert 'Traceback' not in output, f'{what}: traceback\n{output}'
