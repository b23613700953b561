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
A shutdown that gets stuck still ends the process, in time for ``ros2 launch``, saying where.

Each case runs a small rclpy program in its own process (real rclpy and
signals, this session's ROS domain) whose shutdown or main loop never ends
on its own, sends it SIGINT and waits: without ``spinning.ShutdownDeadline``
it would run for a minute (``ros2 launch`` kills such a node after 15 s,
`process has died`).
"""

import signal
import subprocess
import sys
import textwrap
import time

import pytest

#: The deadline the programs use, s (the node's is spinning.SHUTDOWN_DEADLINE).
DEADLINE = 1.0
#: Longest wait for the program's end after the signal, s: the deadline and a loaded machine.
WAIT = 20.0

PROGRAM = textwrap.dedent("""
    import time
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from pickplace_ros.spinning import ShutdownRequest, spin_until_shutdown
    request = ShutdownRequest(deadline={deadline}).install()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('stuck_shutdown')
    print('ready', flush=True)
    {body}
    print('returned', flush=True)
""")

#: What never ends in each case, and the step the deadline must name.
CASES = {
    # The motion's halt hangs (a publisher process that never answers, say).
    'halt': ('spin_until_shutdown(node, request, 2, lambda: time.sleep(60))',
             'stuck halting the motion'),
    # The main loop never looks at the flag again (held in a call that does not return).
    'main loop': ('time.sleep(60)', 'stuck in the main loop, before the shutdown'),
}


@pytest.mark.parametrize('case', sorted(CASES))
def test_stuck_shutdown_ends_at_its_deadline(ros_env, case):
    """SIGINT: exit status 0 within the deadline (and the load), the stuck step on stderr."""
    body, step = CASES[case]
    program = PROGRAM.format(deadline=DEADLINE, body=body)
    proc = subprocess.Popen([sys.executable, '-c', program], env=ros_env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert proc.stdout.readline().strip() == 'ready', proc.stderr.read()
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=WAIT)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, (proc.returncode, err)
    assert took >= DEADLINE, took
    assert f'shutdown not done after {DEADLINE:g} s ({step}): ending the process now' in err, err
    assert '(most recent call first)' in err, err     # where the threads were
    assert 'returned' not in out and 'Traceback' not in err, (out, err)
