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
The setpoint publisher: a process of its own that publishes ~/setpoints on absolute deadlines.

Why a process: in the node, rclpy converts a large response or latched
trajectory to C holding the interpreter lock (a 10,000-waypoint plan: a
second and more), and no thread of that interpreter runs meanwhile.  This
process has one thread and nothing else to do: sample k of a stream goes
out at t0 + times[k] on the system clock (the node clock, unless it is
simulated), never at a sleep's drift; samples that fell due while it was
held up go out at once, in order, each once.

The node (pickplace_ros.publisher_link) starts it with three file
descriptors: commands (a duplex socket: 'start', 'hold' (a stop is
being computed: samples past its start wait, for a bounded time),
'tail' (answered), 'halt' (answered), 'exit'), events (to the node:
'ready' with the scheduling it got, 'phase' at the samples the node
asked for, 'end' with the publication lateness), and counter (8 shared
bytes: stream id << 32 | samples published), so the node knows at any
moment what is out without waiting for an event.
Messages on the sockets are pickled tuples (multiprocessing.connection).
"""

import argparse
from collections import namedtuple
import ctypes
import dataclasses
import gc
import mmap
from multiprocessing.connection import Connection
import os
import select
import signal
import sys
import time

import numpy as np
from pickplace_ros import messages
from pickplace_ros import streaming
from rclpy.serialization import serialize_message

#: prctl option: the timer slack of this thread (Linux; default 50 us, the wake-up's lateness).
PR_SET_TIMERSLACK = 29
#: Timer slack asked for, ns.
TIMER_SLACK_NS = 1000
#: Real-time priority (SCHED_FIFO) asked for, where allowed: low among real-time tasks (kernel
#: threads and drivers sit at 50 and above).  With the default policy a woken process waits
#: its turn behind every runnable one: on 2 busy cores the wake-up came 3.5 ms late at p99,
#: against 0.03 ms under SCHED_FIFO (a 1 kHz select() loop, load average 10).
REALTIME_PRIORITY = 10
#: Percentiles of the publication lateness reported at the end of a stream.
LATENESS_PERCENTILES = (50.0, 99.0, 100.0)


def arrays(fields, values):
    """Return a namedtuple of the arrays values named fields (publisher_link.plain's)."""
    return namedtuple('Sample', fields)(*values)


def lateness_summary(lateness_ns):
    """Return (median, p99, max) of lateness (ns, (K,)) in s, or (nan,) * 3 if empty."""
    if not len(lateness_ns):
        return (float('nan'),) * 3
    return tuple(float(x) * 1e-9 for x in np.percentile(lateness_ns, LATENESS_PERCENTILES))


class PacedStream:
    """
    One stream as the publisher holds it: arrays, due times, what is out, its lateness.

    sid: the node's number for it; times (K,) s; sample: (field names,
    arrays) of a PoseSample, (K, ...) each; starts: (K,) bool or None, the
    samples whose publication the node wants to hear of (a goal's phases).
    """

    def __init__(self, sid, t0_ns, frame_id, joint_name, times, sample, starts):
        self.sid = sid
        self.t0_ns = t0_ns
        self.header = messages.setpoint_header(frame_id, messages.time_from_ns(t0_ns))
        self.joint_names = [joint_name]
        self.next = 0
        self._set(np.asarray(times, dtype=float), arrays(*sample), starts,
                  np.zeros(0, dtype=np.int64))

    def _set(self, times, sample, starts, lateness):
        self.times = times
        self.sample = sample
        self.starts = starts
        self.due_ns = streaming.due_times_ns(self.t0_ns, times)
        #: (t_stop s, until ns): a stop from t_stop is being computed; samples past it wait
        #: for its tail until then at most.
        self.hold = None
        self.lateness = np.concatenate([lateness, np.zeros(len(times) - len(lateness),
                                                           dtype=np.int64)])
        self._message = None

    def next_due_ns(self):
        """Return when the next sample goes out, ns: its due time, or later while held."""
        due = int(self.due_ns[self.next])
        if self.hold is not None and self.times[self.next] > self.hold[0]:
            return max(due, self.hold[1])
        return due

    @property
    def pending(self):
        """Return True while samples remain to publish."""
        return self.next < len(self.times)

    def message(self, index):
        """
        Return the setpoint message of sample index, serialised (built once, ahead of its time).

        Serialised: at the deadline publish() only hands bytes to the
        middleware (16 us here, against 60 us converting a message).
        """
        if self._message is None or self._message[0] != index:
            point = messages.pose_trajectory_points(
                self.times[index:index + 1], type(self.sample)(
                    *(a[index:index + 1] for a in self.sample)))[0]
            self._message = index, serialize_message(
                messages.setpoint_message(self.header, self.joint_names, point))
        return self._message[1]

    def replace_tail(self, first, t_stop, times, sample, starts):
        """
        Take a stop's samples from index first on (first <= next); return next, or None if late.

        Late: a sample past t_stop is out already.  The samples out keep
        their values; every later one is the stop's.
        """
        done = self.next
        if done < first or (done and self.times[done - 1] > t_stop):
            return None
        cut = done - first
        sample = arrays(*sample)
        keep = (None if starts is None or self.starts is None
                else np.concatenate([self.starts[:done], starts[cut:]]))
        self._set(np.concatenate([self.times[:done], times[cut:]]),
                  type(sample)(*(np.concatenate([old[:done], new[cut:]])
                                 for old, new in zip(self.sample, sample))),
                  keep, self.lateness[:done])
        return done


@dataclasses.dataclass
class Pacer:
    """
    The publishing loop: commands between deadlines, samples at them (see the module).

    publisher: the ~/setpoints publisher; commands, events: the node's two
    Connections; counter: the shared (1,) int64 (sid << 32 | samples out);
    stream: the running Stream or None.
    """

    publisher: object
    commands: Connection
    events: Connection
    counter: object
    stream: object = None

    def run(self):
        """Publish until told to exit (or the node goes away: end of file on commands)."""
        while True:
            stream = self.stream
            wait = None
            if stream is not None and stream.pending:
                wait = max(0.0, (stream.next_due_ns() - time.time_ns()) * 1e-9)
            if wait is None or wait > 0.0:
                ready, _, _ = select.select([self.commands], [], [], wait)
                if ready:
                    if not self._command():
                        return
                    continue
            if stream is not None:
                self._publish_due(stream)

    def _publish_due(self, stream):
        while stream.pending and stream.next_due_ns() <= time.time_ns():
            index = stream.next
            self.publisher.publish(stream.message(index))
            stream.lateness[index] = time.time_ns() - stream.due_ns[index]
            stream.next = index + 1
            self.counter[0] = (stream.sid << 32) | stream.next
            if stream.starts is not None and stream.starts[index]:
                self.events.send(('phase', stream.sid, index))
            if not stream.pending:
                self.events.send(('end', stream.sid, stream.next,
                                  lateness_summary(stream.lateness)))
            elif stream.next_due_ns() > time.time_ns():
                stream.message(stream.next)  # the next one, built while there is time

    def _command(self):
        """Carry out one command; return False on 'exit' or end of file."""
        try:
            command = self.commands.recv()
        except EOFError:
            return False
        kind = command[0]
        if kind == 'start':
            self.stream = PacedStream(*command[1:])
            self.counter[0] = self.stream.sid << 32
        elif kind == 'tail':
            sid, rest = command[1], command[2:]
            stream = self.stream
            done = (stream.replace_tail(*rest) if stream is not None and stream.sid == sid
                    and stream.pending else None)
            self.commands.send(('tail', done))
        elif kind == 'hold':
            if self.stream is not None and self.stream.sid == command[1]:
                self.stream.hold = command[2:]
        elif kind == 'halt':
            stream, self.stream = self.stream, None
            self.commands.send(('halt', None if stream is None else stream.next))
        return kind != 'exit'


def request_realtime(priority=REALTIME_PRIORITY):
    """
    Put this process's thread (and the threads it starts later) under SCHED_FIFO at priority.

    Returns what it got, as text: 'SCHED_FIFO priority <n>', or the default
    policy and why (no permission: neither root nor CAP_SYS_NICE nor an
    rtprio limit; another system).
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError) as exc:
        return f'default scheduling (SCHED_FIFO refused: {exc})'
    return f'SCHED_FIFO priority {priority}'


def _quiet_timer_slack():
    """Ask the kernel to wake this thread within TIMER_SLACK_NS of a timeout (Linux)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_TIMERSLACK, TIMER_SLACK_NS, 0, 0, 0)
    except (OSError, AttributeError):
        pass  # another kernel: the default slack, some 50 us later


def main(argv=None):
    """Run the publisher (started by the node; see the module docstring); return 0."""
    # The node ends this process by closing the commands socket; a Ctrl-C is the node's.
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    for name in ('commands', 'events', 'counter'):
        parser.add_argument(f'--{name}', type=int, required=True)
    parser.add_argument('--topic', required=True)
    parser.add_argument('--node', required=True)
    parser.add_argument('--namespace', default='/')
    args = parser.parse_args(argv)
    # Before rclpy: the middleware's threads inherit the policy.
    scheduling = request_realtime()

    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from pickplace_ros.qos import SETPOINT_QOS
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    commands, events = Connection(args.commands), Connection(args.events)
    shared = mmap.mmap(args.counter, 8)
    counter = np.frombuffer(shared, dtype=np.int64)
    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(args.node, namespace=args.namespace, context=context,
                             start_parameter_services=False)
    try:
        publisher = node.create_publisher(MultiDOFJointTrajectory, args.topic, SETPOINT_QOS)
        _quiet_timer_slack()
        gc.freeze()
        events.send(('ready', scheduling))
        Pacer(publisher, commands, events, counter).run()
    except (BrokenPipeError, ConnectionResetError):
        pass  # the node is gone
    finally:
        del counter
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


if __name__ == '__main__':
    sys.exit(main())
