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
The node's end of the setpoint publisher process (pickplace_ros.setpoint_process).

PublisherLink starts the process, hands it streams and stops, reads how
many samples of a stream are out (shared memory, no round trip) and
passes its events to the node from a thread of its own.  The process
lives as long as the link: close() ends it, and it also ends by itself
when the node's process goes (its commands socket reaches end of file).
"""

import mmap
from multiprocessing.connection import Connection
import os
import socket
import subprocess
import sys
import threading

import numpy as np

#: Longest wait for the publisher process to be ready to publish, s.
READY_TIMEOUT = 60.0
#: Longest wait for the publisher's answer to a command, s (a dead process, not a slow one).
ANSWER_TIMEOUT = 10.0
#: Longest wait for the publisher process to end at close(), s (then it is killed): well
#: inside the node's shutdown deadline (spinning.SHUTDOWN_DEADLINE, 4 s), so that a publisher
#: stuck in its exit is killed before the node ends (the node's whole shutdown took 0.5-1.2 s
#: with four nodes ending at once on the loaded 2-core machine).
EXIT_TIMEOUT = 2.0
#: Mask of the published count in the shared counter (the stream id above it).
COUNT_MASK = (1 << 32) - 1


def plain(sample):
    """
    Return a PoseSample as (field names, arrays): no planner class in the pickle.

    Unpickling a planner class would import the planner in the publisher
    process (seconds) on its first stream.
    """
    return tuple(sample._fields), tuple(sample)


class PublisherGone(RuntimeError):
    """The publisher process did not answer (it ended)."""


class PublisherLink:
    """
    The setpoint publisher process of a node: commands to it, its counter and events.

    topic: the resolved ~/setpoints name; node_name, namespace: of the
    process's own node.  on_event(event) is called from the link's thread
    with each event tuple ('phase', sid, index) or ('end',
    sid, published, (median, p99, max) lateness s, (count, max lateness
    s) of the samples held for a stop, the longest publish() s);
    on_gone(status) once
    if the process ends before close().  Commands must not be sent
    concurrently (the node sends them with its motion lock held).
    """

    def __init__(self, topic, node_name, namespace, on_event, on_gone):
        commands, their_commands = socket.socketpair()
        events, their_events = socket.socketpair()
        counter_fd = os.memfd_create('pickplace_setpoint_counter')
        os.ftruncate(counter_fd, 8)
        self._shared = mmap.mmap(counter_fd, 8)
        self._counter = np.frombuffer(self._shared, dtype=np.int64)
        fds = (their_commands.fileno(), their_events.fileno(), counter_fd)
        self.process = subprocess.Popen(
            [sys.executable, '-m', 'pickplace_ros.setpoint_process',
             '--commands', str(fds[0]), '--events', str(fds[1]), '--counter', str(fds[2]),
             '--topic', topic, '--node', node_name, '--namespace', namespace],
            pass_fds=fds, stdin=subprocess.DEVNULL,
            # Its own session: a terminal's Ctrl-C goes to the node, which ends it.
            start_new_session=True)
        for handle in (their_commands, their_events):
            handle.close()
        os.close(counter_fd)
        self._commands = Connection(commands.detach())
        self._events = Connection(events.detach())
        self._on_event = on_event
        self._on_gone = on_gone
        self._closing = False
        self._ready = threading.Event()
        #: The process's scheduling, as it reports it when ready (see setpoint_process).
        self.scheduling = ''

        self._thread = threading.Thread(target=self._read_events, name='setpoint events',
                                        daemon=True)
        self._thread.start()

    def wait_ready(self, timeout=READY_TIMEOUT):
        """Wait until the process has its publisher; raise PublisherGone if it does not come."""
        if not self._ready.wait(timeout):
            raise PublisherGone(f'the setpoint publisher did not start within {timeout:g} s '
                                f'(exit status {self.process.poll()})')

    def published(self, sid):
        """Return how many samples of stream sid are out (0 before the publisher took it)."""
        value = int(self._counter[0])
        return value & COUNT_MASK if value >> 32 == sid else 0

    def start(self, sid, t0_ns, frame_id, joint_name, times, sample, starts):
        """Hand stream sid over: due from t0_ns; starts (K,) bool or None (see the process)."""
        self._commands.send(('start', sid, t0_ns, frame_id, joint_name, times,
                             plain(sample), starts))

    def freeze(self, sid, lead_ns=0):
        """
        Begin a stop of stream sid lead_ns ahead: return its instant's index, or None.

        The samples up to that index go out on time, from the plan; the
        later ones wait for replace_tail (or release) if it comes after
        they are due (see the process).
        """
        return self._ask(('freeze', sid, int(lead_ns)))

    def replace_tail(self, sid, first, times, sample, starts):
        """
        Hand a frozen stop's samples from index first on over.

        Returns (first, held, late, took) or None (see
        setpoint_process.PacedStream.take_tail): held, how many of them
        were due before they came (0: in time), late, how late the first
        of those was then (s), took, the time from the freeze to the tail
        (s, the publisher's clock).
        """
        return self._ask(('tail', sid, first, times, plain(sample), starts))

    def release(self, sid):
        """Give up the frozen stop of stream sid: its samples go out again (late)."""
        self._commands.send(('release', sid))

    def halt(self):
        """Stop publishing; return how many samples of the stream it had were out (or None)."""
        return self._ask(('halt',))

    def _ask(self, command):
        self._commands.send(command)
        if not self._commands.poll(ANSWER_TIMEOUT):
            raise PublisherGone(f'the setpoint publisher did not answer {command[0]!r}')
        return self._commands.recv()[1]

    def _read_events(self):
        while True:
            try:
                event = self._events.recv()
            except (EOFError, OSError):
                break
            if event[0] == 'ready':
                self.scheduling = event[1]
                self._ready.set()
            else:
                self._on_event(event)
        if not self._closing:
            self._on_gone(self.process.wait())

    def close(self):
        """End the process (waiting up to EXIT_TIMEOUT s, then killing it) and the thread."""
        if self._closing:
            return
        self._closing = True
        try:
            self._commands.send(('exit',))
        except OSError:
            pass  # it has ended already
        try:
            self.process.wait(EXIT_TIMEOUT)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self._thread.join(EXIT_TIMEOUT)
        self._commands.close()
        self._events.close()
