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
descriptors: commands (a duplex socket: 'start', 'freeze' (answered:
a stop begins; see below), 'tail' (answered), 'release', 'halt'
(answered), 'exit'), events (to the node: 'ready' with the scheduling it
got, 'phase' at the samples the node asked for, 'end' with the
publication lateness, the samples held for a stop apart), and counter
(8 shared bytes: stream id << 32 | samples published), so the node knows
at any moment what is out without waiting for an event.

A stop is led here, not guessed in the node: 'freeze' (with a lead L, ns)
picks the stop instant, the first sample due L or more from now, and
answers its index; the plan goes on out, on time, up to that instant (the
stop is equal to the plan up to its start), while the node computes the
stop from that exact instant, L being its own measure of how long that
takes.  When 'tail' brings the stop's samples before the next one is due,
the stream goes on without a gap.  If it is later, the samples past the
instant are held (nothing, rather than the last setpoint again: a
controller interpolating on time_from_start takes a gap as latency, while
a repeated setpoint, at an older time, still moving, would break "every
setpoint once, in order") and go out at once, in order, each once, when it
comes; the 'tail' answer says how many and how late ('release' gives the
stop up).
Messages on the sockets are pickled tuples (multiprocessing.connection).
"""

import argparse
from collections import namedtuple
import ctypes
import dataclasses
import functools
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
from pickplace_ros import setpoint_wire
from pickplace_ros import streaming

#: prctl option: the timer slack of this thread (Linux; default 50 us, the wake-up's lateness).
PR_SET_TIMERSLACK = 29
#: Timer slack asked for, ns.
TIMER_SLACK_NS = 1000
#: Real-time priority (SCHED_FIFO) asked for, where allowed: low among real-time tasks (kernel
#: threads and drivers sit at 50 and above).  With the default policy a woken process waits
#: its turn behind every runnable one: on 2 busy cores the wake-up came 3.5 ms late at p99,
#: against 0.03 ms under SCHED_FIFO (a 1 kHz select() loop, load average 10).
REALTIME_PRIORITY = 10
#: mlockall() flags (Linux): the pages mapped now and those mapped later stay in memory, so
#: that no deadline waits for a page fault (the node allocating a large answer meanwhile
#: makes the kernel reclaim pages).
MCL_CURRENT, MCL_FUTURE = 1, 2
#: Setpoint messages serialised at a time (one template copy each, ~230 bytes): ~0.2 ms a
#: block, a fifth of a period at 1 kHz, 3.4 us a message (256: 0.44 ms, 1.7 us).
BLOCK = 64
#: Percentiles of the publication lateness reported at the end of a stream.
LATENESS_PERCENTILES = (50.0, 99.0, 100.0)


@functools.lru_cache(maxsize=None)
def _sample_type(fields):
    # One class per field list: a class is cyclic garbage, and collections are off here.
    return namedtuple('Sample', fields)


def arrays(fields, values):
    """Return a namedtuple of the arrays values named fields (publisher_link.plain's)."""
    return _sample_type(tuple(fields))(*values)


def lateness_summary(lateness_ns, waited=None):
    """
    Return ((median, p99, max) s, (count, max s)): lateness (ns, (K,)) on time and waited.

    waited: (K,) bool, the samples held for a stop's tail (late by design:
    by the stop's computation), reported apart; nan where there is none.
    """
    waited = np.zeros(len(lateness_ns), dtype=bool) if waited is None else waited
    paced = lateness_ns[~waited]
    summary = (tuple(float(x) * 1e-9 for x in np.percentile(paced, LATENESS_PERCENTILES))
               if len(paced) else (float('nan'),) * 3)
    held = lateness_ns[waited]
    return summary, (int(len(held)), float(held.max()) * 1e-9 if len(held) else float('nan'))


class PacedStream:
    """
    One stream as the publisher holds it: the samples not yet out, due times, lateness.

    sid: the node's number for it; times (K,) s; sample: (field names,
    arrays) of a PoseSample, (K, ...) each; starts: (K,) bool or None, the
    samples whose publication the node wants to hear of (a goal's phases).
    The node's Stream owns the samples (streaming.splice); here the arrays
    hold the samples from index origin on, and a stop's tail replaces them
    from its first index on, keeping those before it not yet out.
    """

    def __init__(self, sid, t0_ns, frame_id, joint_name, times, sample, starts):
        self.sid = sid
        self.t0_ns = t0_ns
        self.header = messages.setpoint_header(frame_id, messages.time_from_ns(t0_ns))
        self.joint_names = [joint_name]
        self.next = 0
        #: The longest publish() call, ns.
        self.publish_max = 0
        #: Index of the stop instant while a stop is held (samples past it wait), or None.
        self.held = None
        #: When the held stop was frozen, ns.
        self._frozen_ns = 0
        self._wire = setpoint_wire.stream_wire(self.header, self.joint_names)
        #: (index of its first sample, [bytes]): the serialised messages built.
        self._block = (0, [])
        self.origin = 0
        self.times = np.asarray(times, dtype=float)
        self.sample = arrays(*sample)
        self.starts = starts
        self.due_ns = streaming.due_times_ns(t0_ns, self.times)
        self.lateness = np.zeros(len(self.times), dtype=np.int64)
        #: (K,) bool: the samples that waited for a stop's tail (due before it came).
        self.waited = np.zeros(len(self.times), dtype=bool)

    @property
    def count(self):
        """Return the number of samples of the stream (published ones included)."""
        return self.origin + len(self.times)

    @property
    def pending(self):
        """Return True while samples remain to publish."""
        return self.next < self.count

    def due_of(self, index):
        """Return when sample index (not yet out, or the last one out) is due, ns."""
        return int(self.due_ns[index - self.origin])

    def next_due_ns(self):
        """Return when the next sample goes out, ns (node clock), or None while it is held."""
        if self.held is not None and self.next > self.held:
            return None
        return self.due_of(self.next)

    def phase_starts(self, index):
        """Return True if the node wants to hear of the publication of sample index."""
        return self.starts is not None and bool(self.starts[index - self.origin])

    def message(self, index):
        """
        Return the setpoint message of sample index, serialised (built ahead of its time).

        Serialised: at the deadline publish() only hands bytes to the
        middleware (16 us here, against 60 us converting a message).  The
        messages are built BLOCK at a time from the stream's template
        (pickplace_ros.setpoint_wire: ~3 us a message, against ~0.5 ms
        building and serialising one message object).
        """
        first, rows = self._block
        if not first <= index < first + len(rows):
            at = index - self.origin
            first, rows = index, self._wire.block(
                self.times[at:at + BLOCK], type(self.sample)(*(a[at:at + BLOCK]
                                                               for a in self.sample)))
            self._block = first, rows
        return rows[index - first]

    def freeze(self, lead_ns=0, now_ns=None):
        """
        Begin a stop lead_ns ahead: return the index of its instant, or None if too late.

        The instant is the first sample due lead_ns or more after now_ns
        (default: now), and not out yet.  It and the samples before it go
        out on time, from the plan; the ones after it wait for take_tail
        if it has not come by then (the hold).  None: the instant would be
        the last sample or past it (the stream ends there anyway), or a
        stop is held already.
        """
        if self.held is not None:
            return None
        now_ns = time.time_ns() if now_ns is None else now_ns
        self._frozen_ns = now_ns
        ahead = int(np.searchsorted(self.due_ns, now_ns + lead_ns, side='left')) + self.origin
        index = max(self.next, ahead)
        if index >= self.count - 1:
            return None
        self.held = index
        return index

    def take_tail(self, first, times, sample, starts, now_ns=None):
        """
        Take a held stop's samples from index first (the instant + 1) on.

        Returns (first, held, late, took): held, how many of them were due
        before now_ns (default: now), the samples the hold delayed (0 when
        the tail came in time); late, how late the first of them is then,
        s (0.0); took, the time from the freeze to now_ns, s: what the lead
        had to cover.  None: no stop held at first - 1 (the node's stop is
        not this one's).
        """
        if self.held is None or first != self.held + 1:
            return None
        self.held = None
        now_ns = time.time_ns() if now_ns is None else now_ns
        keep = slice(self.next - self.origin, first - self.origin)  # not yet out, before first
        self.times = np.concatenate([self.times[keep], np.asarray(times, dtype=float)])
        self.sample = type(self.sample)(*(np.concatenate([a[keep], b]) for a, b in zip(
            self.sample, arrays(*sample))))
        self.starts = _joined_flags(self.starts, keep, starts, len(times))
        self.origin = self.next
        self.due_ns = streaming.due_times_ns(self.t0_ns, self.times)
        start, rows = self._block
        self._block = start, rows[:max(0, first - start)]  # those from first on are the plan's
        new_due = self.due_ns[first - self.origin:]
        waited = new_due < now_ns
        self.lateness = np.concatenate([self.lateness[:first],
                                        np.zeros(len(new_due), dtype=np.int64)])
        self.waited = np.concatenate([self.waited[:first], waited])
        late = (now_ns - int(new_due[0])) * 1e-9 if waited.any() else 0.0
        return first, int(waited.sum()), late, (now_ns - self._frozen_ns) * 1e-9


def _joined_flags(old, keep, new, count):
    """Return old[keep] then new ((count,) bool, or None for none), or None if both are None."""
    if old is None and new is None:
        return None
    head = np.zeros(keep.stop - keep.start, dtype=bool) if old is None else old[keep]
    tail = np.zeros(count, dtype=bool) if new is None else np.asarray(new, dtype=bool)
    return np.concatenate([head, tail])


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
            due = stream.next_due_ns() if stream is not None and stream.pending else None
            if due is not None:
                wait = max(0.0, (due - time.time_ns()) * 1e-9)
            if wait is None or wait > 0.0:
                ready, _, _ = select.select([self.commands], [], [], wait)
                if ready:
                    if not self._command():
                        return
                    continue
            if stream is not None:
                self._publish_due(stream)

    def _publish_due(self, stream):
        while stream.pending and _due(stream.next_due_ns()):
            index = stream.next
            message = stream.message(index)
            before = time.time_ns()
            self.publisher.publish(message)
            after = time.time_ns()
            stream.lateness[index] = after - stream.due_of(index)
            # The longest publish() apart: late in it is the middleware, before it the wake-up.
            stream.publish_max = max(stream.publish_max, after - before)
            stream.next = index + 1
            self.counter[0] = (stream.sid << 32) | stream.next
            if stream.phase_starts(index):
                self.events.send(('phase', stream.sid, index))
            if not self._ended(stream) and stream.next_due_ns() is not None and not _due(
                    stream.next_due_ns()):
                stream.message(stream.next)  # the next one, built while there is time

    def _ended(self, stream):
        """Tell the node if stream has no sample left; return True then."""
        if stream.pending:
            return False
        self.events.send(('end', stream.sid, stream.next,
                          *lateness_summary(stream.lateness, stream.waited),
                          stream.publish_max * 1e-9))
        return True

    def _command(self):
        """Carry out one command; return False on 'exit' or end of file."""
        try:
            command = self.commands.recv()
        except EOFError:
            return False
        kind = command[0]
        if kind == 'start':
            if self.stream is None or not self.stream.pending:
                gc.collect()  # idle, a lead before the first sample: the one collection
            self.stream = PacedStream(*command[1:])
            if self.stream.pending:
                self.stream.message(0)  # the first block, in the lead, not at the deadline
            self.counter[0] = self.stream.sid << 32
        elif kind in ('freeze', 'tail', 'release'):
            stream = self.stream if self.stream is not None and (
                self.stream.sid == command[1]) else None
            if kind == 'freeze':
                self.commands.send(('freeze', None if stream is None else stream.freeze(
                    *command[2:])))
            elif kind == 'tail':
                taken = None if stream is None else stream.take_tail(*command[2:])
                self.commands.send(('tail', taken))
                if taken is not None:
                    self._ended(stream)  # an empty tail: the stop instant was the last
            elif stream is not None:
                stream.held = None
        elif kind == 'halt':
            stream, self.stream = self.stream, None
            self.commands.send(('halt', None if stream is None else stream.next))
        return kind != 'exit'


def _due(due_ns):
    """Return True if a sample due at due_ns (None: held) is due now."""
    return due_ns is not None and due_ns <= time.time_ns()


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


def scheduling_report(asked):
    """Return what this process runs with: asked (request_realtime's), CPUs, memory lock."""
    try:
        policy = os.sched_getscheduler(0)
        granted = {os.SCHED_FIFO: 'SCHED_FIFO', os.SCHED_OTHER: 'SCHED_OTHER'}.get(policy, policy)
        cpus = ','.join(str(c) for c in sorted(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return asked
    locked = 'memory locked' if _lock_memory() else 'memory not locked'
    return f'{asked} (policy in force {granted}, CPUs {cpus}, {locked})'


def _lock_memory():
    """Lock this process's pages in memory (mlockall); return True if it did."""
    try:
        return ctypes.CDLL(None, use_errno=True).mlockall(MCL_CURRENT | MCL_FUTURE) == 0
    except (OSError, AttributeError):
        return False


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
        scheduling = scheduling_report(scheduling)
        # No collection while streaming (a full one over rclpy's objects took milliseconds):
        # what this process makes is acyclic but for the sample classes, made once; it
        # collects when a stream starts while it is idle.
        # The first template pays for imports (0.4 s in a fresh process): not in a stream's lead.
        setpoint_wire.stream_wire(messages.setpoint_header('', messages.time_from_ns(0)), [''])
        gc.freeze()
        gc.disable()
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
