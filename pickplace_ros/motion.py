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
cancelling the running goal) replaces the stream's tail: one call.  All
state is guarded by one lock; the stop is computed outside it.
"""

from collections import deque
import threading
import time

from pickplace_ros import messages
from pickplace_ros import streaming
from pickplace_ros.qos import SETPOINT_QOS
from trajectory_msgs.msg import MultiDOFJointTrajectory

#: Tries at computing a stop before the stream overtakes its start (margin doubling each time).
STOP_ATTEMPTS = 4
#: First guess of a stop computation's duration, s (then the last one measured).
STOP_COST_GUESS = 0.05
#: Outcomes of a goal.
SUCCEEDED, ABORTED, CANCELED = 'succeeded', 'aborted', 'canceled'


class Goal:
    """
    One accepted ExecutePath goal: its plan (or why there is none) and its outcome.

    handle: the rclpy ServerGoalHandle; plan: a requests.Plan or None with
    error the reason.  stream: its Stream once started; outcome, message:
    set when it ends (finished is then set); cancel_requested: a cancel was
    accepted.
    """

    def __init__(self, handle, plan, error=''):
        self.handle = handle
        self.plan = plan
        self.error = error
        self.stream = None
        self.outcome = None
        self.message = ''
        self.cancel_requested = False
        self.executing = False
        self.finished = threading.Event()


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


class Motion:
    """The setpoint stream of a node and the queue of goals behind it (see the module)."""

    def __init__(self, node, timer_group, views, on_error):
        """on_error(where) logs an exception being handled; views: the node's Views."""
        self._node = node
        self._group = timer_group
        self._views = views
        self._on_error = on_error
        self._lock = threading.Lock()
        self._stream = None
        self._timer = None
        self._queue = deque()
        self._reserved = 0
        self._stop_cost = STOP_COST_GUESS
        self._publisher = node.create_publisher(MultiDOFJointTrajectory, '~/setpoints',
                                                SETPOINT_QOS)
        #: on_feedback(goal, stream, index): called (lock held) on every phase change.
        self.on_feedback = None
        #: on_start(goal) and on_end(goal): a goal began streaming / ended (lock held).
        self.on_start = None
        self.on_end = None

    def _now_ns(self):
        return self._node.get_clock().now().nanoseconds

    def _running(self):
        stream = self._stream
        return None if stream is None or stream.done else stream

    # ----------------------------------------------------------------- PlanPath

    def busy(self):
        """Return why a PlanPath execute must wait ('' if nothing streams)."""
        with self._lock:
            return self._busy()

    def _busy(self):
        stream = self._running()
        if stream is None:
            return ''
        end_ns = stream.end_ns
        queued = f', then {len(self._queue)} queued goal(s)' if self._queue else ''
        return (f'busy until t = {end_ns * 1e-9:.3f} s on the node clock '
                f'({max(0.0, (end_ns - self._now_ns()) * 1e-9):.3f} s from now{queued}): a '
                'trajectory is streaming; plan-only requests (execute: false) are served '
                'meanwhile')

    def execute(self, plan):
        """Stream plan a short lead from now; return (start stamp, '') or (None, busy reason)."""
        with self._lock:
            busy = self._busy()  # checked again here: a stream may have started meanwhile
            if busy:
                return None, busy
            stream = self._start(plan, streaming.lead_start_ns(
                self._now_ns(), plan.rate, len(plan.points)))
            return stream.stamp, ''

    # ----------------------------------------------------------------- goals

    def reserve(self, max_queued):
        """Count in one more goal if it finds room (the running one + max_queued); say if so."""
        with self._lock:
            active = (self._running() is not None) + len(self._queue) + self._reserved
            if active >= 1 + max_queued:
                return False
            self._reserved += 1
            return True

    def submit(self, goal):
        """Start a reserved goal now if nothing streams, else queue it (FIFO)."""
        with self._lock:
            self._reserved -= 1
            if goal.plan is None:
                self._finish(goal, ABORTED, goal.error)
            elif goal.cancel_requested:
                self._finish(goal, CANCELED, 'canceled before it started')
            elif self._running() is None and not self._queue:
                self._start(goal.plan, streaming.lead_start_ns(
                    self._now_ns(), goal.plan.rate, len(goal.plan.points)), goal)
            else:
                self._queue.append(goal)

    def cancel(self, goal):
        """Cancel a goal: drop it from the queue, or stop it along its path if it runs."""
        with self._lock:
            goal.cancel_requested = True
            if goal in self._queue:
                self._queue.remove(goal)
                self._finish(goal, CANCELED, 'canceled while queued: removed from the queue')
                return
            running = self._running()
            if running is None or running.owner is not goal:
                return  # still being planned (submit() ends it) or already ending
        success, message = self.stop(cancel=goal)
        if not success:
            goal.message = f'cancel: {message}'

    def current(self, goal):
        """Return (stream, index of the last published sample) of a running goal, or None."""
        with self._lock:
            stream = goal.stream
            if stream is None or stream.next_index == 0 or goal.finished.is_set():
                return None
            return stream, stream.next_index - 1

    def _finish(self, goal, outcome, message):
        if goal.outcome is None:
            goal.outcome = outcome
            goal.message = message if not goal.message else f'{message}; {goal.message}'
        if self.on_end is not None:
            self.on_end(goal)

    # ----------------------------------------------------------------- streaming

    def _start(self, plan, t0_ns, goal=None):
        """Make plan the running stream from t0_ns (lock held); return the Stream."""
        stream = streaming.Stream(plan, t0_ns, goal)
        previous = self._stream
        self._stream = stream
        if goal is not None:
            goal.stream = stream
            if self.on_start is not None:
                self.on_start(goal)
        if (self._timer is None or self._timer.is_canceled() or previous is None
                or previous.rate != stream.rate):
            if self._timer is not None:
                self._node.destroy_timer(self._timer)
            self._timer = self._node.create_timer(1.0 / stream.rate, self._on_timer,
                                                  callback_group=self._group)
        self._views.publish(plan, self._trajectory_msg(stream), stream.sample, stream.stamp)
        return stream

    @staticmethod
    def _trajectory_msg(stream):
        return messages.trajectory_message(stream.points, stream.header.frame_id,
                                           stream.joint_names[0], stream.stamp)

    def _on_timer(self):
        try:
            with self._lock:
                stream = self._running()
                if stream is not None:
                    # Due samples follow from the clock, not from counting ticks: rcl timers
                    # skip missed periods, and every sample must still go out once.
                    self._publish_due(stream, self._now_ns())
        except Exception:  # noqa: B902 (nothing may escape a callback)
            self._on_error('setpoint timer')

    def _publish_due(self, stream, now_ns):
        goal = stream.owner
        for i in range(stream.next_index, stream.due(now_ns)):
            self._publisher.publish(stream.setpoint(i))
            # Advance per message: if a publish raises, nothing is sent twice.
            stream.next_index = i + 1
            if goal is not None and self.on_feedback is not None and (
                    i == 0 or stream.phase[i] != stream.phase[i - 1]
                    or stream.waypoint[i] != stream.waypoint[i - 1]):
                self.on_feedback(goal, stream, i)
        if stream.done:
            self._ended(stream)

    def _ended(self, stream):
        """The last sample of stream is out: end its goal, start the next goal (lock held)."""
        self._node.get_logger().info(f'stream finished: {len(stream.times)} setpoints, '
                                     f'{stream.times[-1]:.3f} s')
        goal = stream.owner
        if goal is not None:
            early = stream.stopped_at is not None
            if goal.cancel_requested:
                self._finish(goal, CANCELED, 'canceled: brought to rest along the path'
                             if early else 'canceled, but it ran to its end')
            elif early:
                self._finish(goal, ABORTED, 'stopped by ~/stop: brought to rest along the path')
            else:
                self._finish(goal, SUCCEEDED, 'reached the last pose')
        while self._queue:
            following = self._queue.popleft()
            reason = mismatch(stream, following.plan)
            if reason:
                self._finish(following, ABORTED, reason)
                continue
            self._start(following.plan, streaming.next_start_ns(
                stream.end_ns, following.plan.rate), following)
            return
        self._timer.cancel()

    # ----------------------------------------------------------------- stop

    def stop(self, cancel=None):
        """
        Bring the running stream to rest along its path; return (success, message).

        Uses Trajectory.stop_trajectory(t_stop): equal to the running one up
        to t_stop (s), then braking to rest along the same path within the
        limits.  It is computed outside the lock, from a t_stop a margin
        ahead (the expected computation time), so the stream keeps its rate
        meanwhile; if the computation outlasts the margin it is redone with a
        larger one.  cancel: the goal being cancelled (it must be the
        running one), or None for ~/stop, which also aborts every queued goal.
        """
        for attempt in range(STOP_ATTEMPTS):
            with self._lock:
                stream = self._running()
                if stream is None or (cancel is not None and stream.owner is not cancel):
                    return False, 'nothing is streaming'
                margin = (2.0 * self._stop_cost + 1.0 / stream.rate) * 2 ** attempt
                t_stop = stream.stop_time(self._now_ns(), margin)
                running = stream.trajectory
            start = time.perf_counter()
            stopped = running.stop_trajectory(t_stop)
            if not stopped.found:
                return False, (
                    f'no stop along the planned path within the limits near t = {t_stop:.3f} s '
                    'of the trajectory (the plan is at a jerk limit nearly all the time there, '
                    'as on densely blended paths); the stream continues to its next rest at '
                    f't = {stopped.duration:.3f} s of the trajectory')
            times, sample = stopped.sample_uniform(stream.rate)
            self._stop_cost = max(time.perf_counter() - start, 0.5 * self._stop_cost)
            with self._lock:
                if self._stream is not stream or stream.done:
                    return False, 'nothing is streaming (the stream ended meanwhile)'
                if stream.trajectory is not running:
                    continue  # another stop came first: brake from its plan
                reason = stream.replace_tail(stopped, times, sample, t_stop)
                if reason == 'late':
                    continue  # slower than the margin: samples past t_stop are out
                if reason:
                    return False, f'stop failed: {reason}; the stream continues'
                dropped = self._drop_queue() if cancel is None else ''
                self._views.publish(stream.plan, self._trajectory_msg(stream), stream.sample,
                                    stream.stamp)
                end_ns = stream.end_ns
                now_ns = self._now_ns()
            return True, (f'stopping from t = {t_stop:.3f} s of the trajectory: at rest at '
                          f't = {end_ns * 1e-9:.3f} s on the node clock '
                          f'({max(0.0, (end_ns - now_ns) * 1e-9):.3f} s from now), '
                          f'{len(times)} setpoints in all{dropped}')
        return False, (f'stop could not be computed in time ({STOP_ATTEMPTS} attempts); '
                       'the stream continues')

    def _drop_queue(self):
        """Abort every queued goal (~/stop means stop); return a note for the message."""
        count = len(self._queue)
        while self._queue:
            self._finish(self._queue.popleft(), ABORTED, 'dropped from the queue by ~/stop')
        return f'; {count} queued goal(s) aborted' if count else ''

    def halt(self):
        """Shutdown: no more setpoints; end every goal (aborted) so that none waits."""
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            stream = self._running()
            goals = list(self._queue) + ([stream.owner] if stream and stream.owner else [])
            self._queue.clear()
            for goal in goals:
                self._finish(goal, ABORTED, 'the node is shutting down')
