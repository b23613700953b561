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
The node's motion: the one running stream, the goals queued behind it, the timer, the stop.

Motion publishes ~/setpoints for a PlanPath call with execute: true or for
the ExecutePath goal at the head of the queue; a goal queued behind starts
when the previous motion has come to rest, its first setpoint exactly one
period after the previous one's last, if its first pose is where that one
came to rest (else it is aborted, naming both poses).  The stop (~/stop, or
cancelling the running goal) freezes the stream at the publisher's next
sample due a lead ahead (the node's measured stop cost: stop_lead) and
replaces its tail, computed from that instant.  All state is
guarded by one lock; the stop is computed outside it (Stopper).
Motion starts streams and hands over from one to the next; GoalQueue keeps
the goals waiting; Stopper computes and splices the stop.
"""

from collections import deque
from dataclasses import dataclass
from dataclasses import field
import threading

import numpy as np

from pickplace_ros import messages
from pickplace_ros import streaming
from pickplace_ros.setpoints import SetpointStreamer
from pickplace_ros.stop_lead import StopLead
from pickplace_ros.stop_lead import urgent

#: Outcomes of a goal.
SUCCEEDED, ABORTED, CANCELED = 'succeeded', 'aborted', 'canceled'


@dataclass(eq=False)  # goals are compared (queued, removed) by identity
class Goal:
    """
    One accepted ExecutePath goal: its plan (or why there is none) and its outcome.

    handle: the rclpy ServerGoalHandle; plan: a requests.Plan or None with
    error the reason.  stream: its Stream once started; outcome, message:
    set when it ends (finished is then set); cancel_requested: a cancel was
    accepted; executing: its execute callback has been started.  behind: the
    Stream running when it was accepted (None: nothing ran), which it
    follows even if that ended while it was planned.  feedback_index: the
    sample of its latest feedback.
    """

    handle: object
    plan: object
    error: str = ''
    behind: object = None
    feedback_index: int = -1
    stream: object = None
    outcome: str | None = None
    message: str = ''
    cancel_requested: bool = False
    executing: bool = False
    finished: threading.Event = field(default_factory=threading.Event)


def _pose_text(position, quaternion):
    p = ', '.join(f'{x:.6g}' for x in position)
    q = ', '.join(f'{x:.6g}' for x in quaternion)
    return f'position ({p}) m, orientation ({q})'


def mismatch(previous, plan):
    """Return '' if plan starts where stream previous came to rest, else why not (both poses)."""
    rest_p, rest_q = previous.last_pose()
    first_p, first_q = plan.job.positions[0], plan.job.quaternions[0]
    if streaming.same_pose(rest_p, rest_q, first_p, first_q):
        return ''
    distance, angle = streaming.pose_gap(rest_p, rest_q, first_p, first_q)
    return (f'the first pose, {_pose_text(first_p, first_q)}, is not where the previous motion '
            f'came to rest, {_pose_text(rest_p, rest_q)}: {distance:.3g} m and {angle:.3g} rad '
            f'apart (tolerance {streaming.POSE_TOLERANCE_M:g} m, '
            f'{streaming.POSE_TOLERANCE_RAD:g} rad)')


def outcome(stream):
    """Return (outcome, message) of the goal whose stream has just ended."""
    early = stream.stopped_early
    if stream.owner.cancel_requested:
        return CANCELED, ('canceled: brought to rest along the path' if early
                          else 'canceled, but it ran to its end')
    if early:
        return ABORTED, 'stopped by ~/stop: brought to rest along the path'
    return SUCCEEDED, 'reached the last pose'


def busy_message(stream, queued, now_ns):
    """Return why a PlanPath execute is refused while stream runs with queued goals behind."""
    end_ns = stream.end_ns
    behind = f', then {queued} queued goal(s)' if queued else ''
    return (f'busy until t = {end_ns * 1e-9:.3f} s on the node clock '
            f'({max(0.0, (end_ns - now_ns) * 1e-9):.3f} s from now{behind}): a trajectory is '
            'streaming; plan-only requests (execute: false) are served meanwhile')


def stopping_message(stopped, t_stop, end_ns, now_ns, count, dropped):
    """
    Return the answer of a stop from t_stop s, at rest at end_ns, dropped goals aborted.

    stopped: the StopTrajectory streamed; its method, rest pose and path_deviation (m) are
    reported, so the caller knows whether and how far the brake left the planned path.
    """
    how = (f'along the planned path ({stopped.method})' if stopped.path_deviation == 0.0 else
           f'by the per-axis brake, at most {stopped.path_deviation:.2e} m off the planned '
           'path (no time-scaling of the path stops soon enough there)')
    rest = ', '.join(f'{x:.4f}' for x in np.ravel(stopped.end_position)[:3])
    return (f'stopping from t = {t_stop:.3f} s of the trajectory {how}: at rest at '
            f'({rest}) m, t = {end_ns * 1e-9:.3f} s on the node clock '
            f'({max(0.0, (end_ns - now_ns) * 1e-9):.3f} s from now, {stopped.rest_time:.3f} s '
            f'of the trajectory), {count} setpoints in all'
            + (f'; {dropped} queued goal(s) aborted' if dropped else ''))


def lead_message(asked, t_stop, lead, hold):
    """
    Return what the answer of a stop adds about its lead: asked at asked s, from t_stop s.

    lead: s; hold: Stream.hold, (setpoints held, how late the first, s;
    freeze to tail s or None).
    """
    text = f'; asked at t = {asked:.3f} s, led by {lead:.3f} s'
    if hold[2] is not None:
        text += f' (computed in {hold[2]:.3f} s)'
    if hold[0]:
        text += (f'; not ready when the stream reached t = {t_stop:.3f} s: {hold[0]} '
                 f'setpoint(s) held, the first {hold[1] * 1e3:.1f} ms late, then sent at once')
    return text


class GoalQueue:
    """
    The goals waiting behind the running motion, FIFO.

    No lock of its own: Motion's guards it.  Goals are accepted one at a
    time (the action server's callback group is mutually exclusive), so
    the queue's order is the order they were sent in.
    """

    def __init__(self):
        self._goals = deque()
        #: on_end(goal): a goal ended (lock held).
        self.on_end = None

    def __len__(self):
        """Return how many goals wait."""
        return len(self._goals)

    def has_room(self, running, max_queued):
        """Return True if one more goal fits beside running (bool) and max_queued waiting."""
        return running + len(self._goals) < 1 + max_queued

    def append(self, goal):
        """Queue goal at the end."""
        self._goals.append(goal)

    def remove(self, goal):
        """Remove goal if it waits; return True if it did."""
        if goal in self._goals:
            self._goals.remove(goal)
            return True
        return False

    def finish(self, goal, result, message):
        """End goal with result (SUCCEEDED, ABORTED, CANCELED) and message, unless ended."""
        if goal.outcome is None:
            goal.outcome = result
            goal.message = message if not goal.message else f'{message}; {goal.message}'
        if self.on_end is not None:
            self.on_end(goal)

    def next_after(self, stream):
        """
        Pop and return the next goal that starts where stream came to rest, or None.

        Goals that start elsewhere are popped and aborted, naming both poses.
        """
        while self._goals:
            goal = self._goals.popleft()
            reason = mismatch(stream, goal.plan)
            if not reason:
                return goal
            self.finish(goal, ABORTED, reason)
        return None

    def abort_all(self, reason):
        """Abort every waiting goal with reason; return how many there were."""
        goals = list(self._goals)
        self._goals.clear()
        for goal in goals:
            self.finish(goal, ABORTED, reason)
        return len(goals)


@dataclass(eq=False)
class Stopper:
    """
    The stop of the running stream: frozen and spliced under the lock, computed outside it.

    lock and streamer: Motion's; on_stopped(stream), called with the lock
    held once the stream's tail is replaced; drop_queue() aborts every
    queued goal (a ~/stop) and returns how many; warn(text) logs a stop
    that held the stream.  One stop is computed at a time (computing): a
    second one waits, then stops the stopped stream.  lead: the StopLead
    its measured costs go to.
    """

    lock: threading.Lock
    streamer: SetpointStreamer
    on_stopped: object
    drop_queue: object
    warn: object = None
    lead: StopLead = field(default_factory=StopLead)
    computing: threading.Lock = field(default_factory=threading.Lock)

    def stop(self, cancel=None):
        """
        Bring the running stream to rest along its path; return (success, message).

        The stop starts at an instant a lead ahead (StopLead: the node's
        own stop costs), which the publisher picks: it publishes the plan
        up to there, on time, while the stop (streaming.brake) is computed
        from that exact instant outside the lock; the tail is then spliced
        in after it.  Only a stop not ready when the stream reaches its
        instant holds the stream (the answer says so, the log warns).
        cancel: the goal being cancelled (it must be the running one), or
        None for ~/stop, which also aborts every queued goal.
        """
        with self.computing:
            lead = self.lead.seconds()
            with self.lock:
                stream = self.streamer.running()
                if stream is None or (cancel is not None and stream.owner is not cancel):
                    return False, 'nothing is streaming'
                asked = (self.streamer.now_ns() - stream.t0_ns) * 1e-9
                t_stop = stream.freeze(streaming.seconds_to_ns(lead))
                if t_stop is None:  # the instant is its end: it comes to rest there by itself
                    return True, self._ended_first(stream, self._dropped(cancel)) + (
                        lead_message(asked, float(stream.times[-1]), lead, (0, 0.0, None)))
                running = stream.trajectory
            try:
                with urgent():
                    stopped, times, sample = streaming.brake(running, t_stop, stream.rate)
            except Exception:  # noqa: B902 (the publisher must not hold the stream for ever)
                with self.lock:
                    stream.release()
                raise
            with self.lock:
                if stream.progress is None:
                    return False, 'the motion was halted while the stop was computed'
                reason = stream.replace_tail(stopped, times, sample, t_stop)
                if reason:
                    return False, f'stop failed: {reason}; the stream continues'
                dropped = self._dropped(cancel)
                self.on_stopped(stream)
                end_ns, now_ns, hold = stream.end_ns, self.streamer.now_ns(), stream.hold
            if hold[2] is not None:
                self.lead.record(hold[2])
        message = stopping_message(stopped, t_stop, end_ns, now_ns, len(times), dropped)
        message += lead_message(asked, t_stop, lead, hold)
        if hold[0] and self.warn is not None:
            self.warn(f'stop held the stream: {message}')
        return True, message

    def _dropped(self, cancel):
        """Abort the queued goals for a ~/stop (stop means stop); return how many (lock held)."""
        return 0 if cancel is not None else self.drop_queue()

    def _ended_first(self, stream, dropped):
        """
        Answer a stop that comes too late: its instant would be the stream's last (lock held).

        The motion comes to rest where that setpoint puts it (its place, or
        an earlier stop's rest).
        """
        end = float(stream.times[-1])
        rested = stream.trajectory.stop_trajectory(end)
        return stopping_message(rested, end, stream.end_ns, self.streamer.now_ns(),
                                len(stream.times), dropped)


class Motion:
    """The setpoint stream of a node and the queue of goals behind it (see the module)."""

    def __init__(self, node, timer_group, views, on_error):
        """on_error(where) logs an exception being handled; views: the node's Views."""
        self._views = views
        self._lock = threading.Lock()
        self._streamer = SetpointStreamer(node, self._lock, timer_group, on_error)
        self._streamer.on_phase = self._on_phase
        self._streamer.on_end = self._ended
        self.queue = GoalQueue()
        self._stopper = Stopper(self._lock, self._streamer, self._publish_views,
                                lambda: self.queue.abort_all('dropped from the queue by ~/stop'),
                                node.get_logger().warning)
        #: on_feedback(goal, stream, index): a goal's stream entered a phase (lock held).
        self.on_feedback = None
        #: on_start(goal): a goal began streaming (lock held); queue.on_end: one ended.
        self.on_start = None

    def _running(self):
        return self._streamer.running()

    def busy(self):
        """Return why a PlanPath execute must wait ('' if nothing streams)."""
        with self._lock:
            return self._busy()

    def _busy(self):
        stream = self._running()
        return '' if stream is None else busy_message(stream, len(self.queue),
                                                      self._streamer.now_ns())

    def execute(self, plan):
        """Stream plan a short lead from now; return (start stamp, '') or (None, busy reason)."""
        with self._lock:
            busy = self._busy()  # checked again here: a stream may have started meanwhile
            if busy:
                return None, busy
            return self._start(plan).stamp, ''

    def has_room(self, max_queued):
        """Return True if a goal may be accepted: the running one + max_queued waiting."""
        with self._lock:
            return self.queue.has_room(self._running() is not None, max_queued)

    def running(self):
        """Return the running Stream or None (what a goal accepted now queues behind)."""
        with self._lock:
            return self._running()

    def submit(self, goal):
        """
        Start an accepted goal now if nothing streams, else queue it (FIFO).

        A goal accepted behind a motion that has ended while it was planned
        is checked as a queued one would be: it starts only where the last
        motion came to rest, else it is aborted naming both poses.
        """
        with self._lock:
            if goal.plan is None:
                self.queue.finish(goal, ABORTED, goal.error)
            elif self._running() is None and not len(self.queue):
                reason = '' if goal.behind is None else mismatch(self._streamer.stream, goal.plan)
                if reason:
                    self.queue.finish(goal, ABORTED, reason)
                else:
                    self._start(goal.plan, goal=goal)
            else:
                self.queue.append(goal)

    def cancel(self, goal):
        """Cancel a goal: drop it from the queue, or stop it along its path if it runs."""
        with self._lock:
            goal.cancel_requested = True
            if self.queue.remove(goal):
                self.queue.finish(goal, CANCELED, 'canceled while queued: removed from the queue')
                return
            running = self._running()
            if running is None or running.owner is not goal:
                return  # it has just ended: nothing to cancel
        success, message = self.stop(cancel=goal)
        # Its result says where and when it came to rest, as ~/stop's answer does (after the
        # outcome's words, also if a braking shorter than this answer has ended the goal).
        text = message if success else f'cancel: {message}'
        with self._lock:
            goal.message = text if goal.outcome is None else f'{goal.message}; {text}'

    def current(self, goal):
        """Return (stream, index of the last published sample) of a running goal, or None."""
        with self._lock:
            stream = goal.stream
            if stream is None or stream.next_index == 0 or goal.finished.is_set():
                return None
            return stream, stream.next_index - 1

    def _start(self, plan, t0_ns=None, goal=None):
        """Stream plan from t0_ns (None: a lead from now); return the Stream (lock held)."""
        if t0_ns is None:
            t0_ns = streaming.lead_start_ns(self._streamer.now_ns(), plan.rate,
                                            len(plan.points))
        stream = self._streamer.start(plan, t0_ns, goal)
        if goal is not None:
            goal.stream = stream
            if self.on_start is not None:
                self.on_start(goal)
        self._publish_views(stream)
        return stream

    def _publish_views(self, stream):
        self._views.publish(stream.plan, messages.trajectory_message(
            stream.points, stream.header.frame_id, stream.joint_names[0], stream.stamp),
            stream.sample, stream.stamp)

    def _on_phase(self, stream, index):
        if self.on_feedback is not None:
            self.on_feedback(stream.owner, stream, index)

    def _ended(self, stream):
        """End the goal of a stream whose last sample is out; start the next goal (lock held)."""
        if stream.owner is not None:
            self.queue.finish(stream.owner, *outcome(stream))
        following = self.queue.next_after(stream)
        if following is None:
            self._streamer.idle()
        else:
            self._start(following.plan, streaming.next_start_ns(
                stream.end_ns, following.plan.rate), following)

    def stop(self, cancel=None):
        """Bring the running stream to rest along its path; return (success, message)."""
        return self._stopper.stop(cancel)

    def halt(self):
        """Shutdown: no more setpoints; end every goal (aborted) so that none waits."""
        with self._lock:
            self._streamer.idle()
            self.queue.abort_all('the node is shutting down')
            stream = self._running()
            if stream is not None and stream.owner is not None:
                self.queue.finish(stream.owner, ABORTED, 'the node is shutting down')
