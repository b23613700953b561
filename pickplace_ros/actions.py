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
The action server ~/execute_path (pickplace_interfaces/action/ExecutePath) over Motion.

A goal is planned when it is accepted (in the action's callback group,
never in the setpoint timer's), so that a queued goal starts the moment the
motion before it ends.  Its execute callback runs only from then on: it
publishes feedback at FEEDBACK_RATE (the timer adds one on every phase
change) and returns the result when the goal ends.
"""

import threading
import time

from pickplace_interfaces.action import ExecutePath
from pickplace_ros import messages
from pickplace_ros.callbacks import guarded
from pickplace_ros.motion import ABORTED, CANCELED, Goal, SUCCEEDED
from pickplace_ros.requests import make_plan
from pickplace_ros.requests import parse_request
from pickplace_ros.requests import RequestError
from rclpy.action import ActionServer
from rclpy.action import CancelResponse
from rclpy.action import GoalResponse

#: Periodic feedback while a goal moves, Hz (besides one per phase change).
FEEDBACK_RATE = 20.0
#: Longest wait (s) for rclpy to mark a cancelled queued goal CANCELING before it ends.
CANCEL_STATE_WAIT = 2.0


def feedback_message(stream, index):
    """Return the ExecutePath feedback of sample index of a Stream."""
    t = float(stream.times[index])
    sample = stream.sample
    fb = ExecutePath.Feedback()
    fb.time_from_start = t
    fb.time_remaining = float(stream.times[-1]) - t
    motion_time = stream.motion_time
    fb.fraction_done = min(1.0, t / motion_time) if motion_time > 0.0 else 1.0
    fb.phase = str(stream.phase[index])
    fb.waypoint_index = int(stream.waypoint[index])
    fb.pose = messages.pose_message(sample.position[index], sample.orientation[index])
    fb.twist = messages.twist_message(sample.linear_velocity[index],
                                      sample.angular_velocity[index])
    return fb


def result_message(goal):
    """Return the ExecutePath result of an ended Goal."""
    result = ExecutePath.Result()
    result.success = goal.outcome == SUCCEEDED
    result.message = goal.message
    if goal.plan is not None:
        result.motion_time = float(goal.plan.trajectory.duration)
    stream = goal.stream
    if stream is not None and stream.next_index > 0:
        last = stream.next_index - 1
        result.executed_time = float(stream.times[last] - stream.times[0])
        result.stopped_early = bool(stream.stopped_early)
        result.final_pose = messages.pose_message(stream.sample.position[last],
                                                  stream.sample.orientation[last])
    return result


class GoalServer:
    """~/execute_path of a node: accepts, plans, queues and reports goals (see the module)."""

    def __init__(self, node, motion, config, callback_group, on_error):
        """config() returns the parameter snapshot; on_error(where) logs an exception."""
        self._node = node
        self._motion = motion
        self._config = config
        self._on_error = on_error
        self._goals = {}
        self._lock = threading.Lock()
        motion.on_feedback = self._on_feedback
        motion.on_start = self._on_start
        motion.queue.on_end = self._on_end
        self._server = ActionServer(
            node, ExecutePath, '~/execute_path', self._execute, callback_group=callback_group,
            goal_callback=self._on_goal, handle_accepted_callback=self._on_accepted,
            cancel_callback=self._on_cancel)

    def _goal(self, handle):
        with self._lock:
            return self._goals.get(bytes(handle.goal_id.uuid))

    def _on_goal(self, request):
        with guarded(self._on_error, 'execute_path goal'):
            limit = self._config().max_queued_goals
            if self._motion.has_room(limit):
                return GoalResponse.ACCEPT
            self._node.get_logger().warning(
                f'execute_path goal rejected: the queue is full (max_queued_goals = {limit})')
        return GoalResponse.REJECT

    def _on_accepted(self, handle):
        plan, error = None, ''
        behind = self._motion.running()  # before planning: it may end meanwhile
        try:
            config = self._config()
            plan = make_plan(parse_request(handle.request, config), config)
        except (RequestError, ValueError, TypeError) as exc:
            error = str(exc)
        except Exception as exc:  # noqa: B902 (nothing may escape a callback)
            self._on_error('execute_path plan')
            error = f'internal error: {type(exc).__name__}: {exc}'
        goal = Goal(handle, plan, error, behind=behind)
        with self._lock:
            self._goals[bytes(handle.goal_id.uuid)] = goal
        try:
            self._motion.submit(goal)
        except Exception as exc:  # noqa: B902 (nothing may escape a callback)
            self._on_error('execute_path start')
            self._on_end(goal, f'internal error: {type(exc).__name__}: {exc}')

    def _on_cancel(self, handle):
        with guarded(self._on_error, 'execute_path cancel'):
            goal = self._goal(handle)
            if goal is None or goal.finished.is_set():
                return CancelResponse.REJECT
            self._motion.cancel(goal)
            return CancelResponse.ACCEPT
        return CancelResponse.REJECT

    # Called by Motion with its lock held: quick, and never back into Motion.  Guarded
    # because the motion goes on whatever happens here: the goal cannot be told, or a
    # feedback message is lost, which is no reason to stop.

    def _on_start(self, goal):
        with guarded(self._on_error, 'execute_path execute'):
            goal.executing = True
            goal.handle.execute()

    def _on_end(self, goal, error=''):
        with guarded(self._on_error, 'execute_path end'):
            if error and goal.outcome is None:
                goal.outcome, goal.message = ABORTED, error
            goal.finished.set()
            if not goal.executing:
                goal.executing = True
                goal.handle.execute()  # its execute callback reports the outcome at once

    def _on_feedback(self, goal, stream, index):
        with guarded(self._on_error, 'execute_path feedback'):
            self._feedback(goal, stream, index)

    def _feedback(self, goal, stream, index):
        """
        Publish the feedback of sample index unless a later sample's went out already.

        Two sources race: the phase events (from the publisher, after the
        sample is out) and the periodic feedback (the publisher's count,
        which may be ahead of the event): feedback goes forward in time only.
        """
        with self._lock:
            if index < goal.feedback_index:
                return
            goal.feedback_index = index
        goal.handle.publish_feedback(feedback_message(stream, index))

    def _execute(self, handle):
        goal = self._goal(handle)
        if goal is None:  # not ours (cannot happen): end it
            handle.abort()
            return ExecutePath.Result(message='unknown goal')
        try:
            while not goal.finished.wait(1.0 / FEEDBACK_RATE):
                current = self._motion.current(goal)
                if current is not None:
                    self._feedback(goal, *current)
            self._terminate(goal)
            return result_message(goal)
        except Exception:  # noqa: B902 (nothing may escape a callback)
            self._on_error('execute_path')
            if handle.is_active:
                handle.abort()
            return ExecutePath.Result(message='internal error')
        finally:
            with self._lock:
                self._goals.pop(bytes(handle.goal_id.uuid), None)

    def _terminate(self, goal):
        handle = goal.handle
        if goal.outcome == CANCELED:
            # A goal cancelled while queued ends before rclpy marks it CANCELING.
            for _ in range(int(CANCEL_STATE_WAIT * 100)):
                if handle.is_cancel_requested:
                    break
                time.sleep(0.01)
            if handle.is_cancel_requested:
                handle.canceled()
                return
        if goal.outcome == SUCCEEDED:
            handle.succeed()
        else:
            handle.abort()

    def destroy(self):
        """Destroy the action server."""
        self._server.destroy()
        self._motion.on_feedback = self._motion.on_start = self._motion.queue.on_end = None
