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
The rclpy node ``pickplace_planner``: wiring of the parts around the planner core.

Service ``~/plan_path`` (pickplace_interfaces/srv/PlanPath) plans and
optionally executes; action ``~/execute_path``
(pickplace_interfaces/action/ExecutePath) executes goals one after the
other; ``~/stop`` (std_srvs/srv/Trigger) brings a running stream to rest.
Topics: ``~/setpoints`` (reliable, volatile, one point per message),
``~/trajectory``, ``~/planned_path``, ``~/markers`` (reliable,
transient-local, depth 1: the latest plan).  See the README for the full
interface and the parts:

- parameters: the parameters, their checks and the Config snapshot;
- requests: request to plan (ROS checks, the planner call, its errors);
- streaming: a stream's samples, when each is due, replacing its tail;
- setpoints: the running stream handed to the setpoint publisher, a
  process of its own (setpoint_process, over publisher_link) that
  publishes each setpoint at its due time whatever this process does;
- motion: the running stream, the goal queue and the stop (stop_lead:
  how far ahead of the stream it starts, from its measured cost);
- actions: the ~/execute_path action server over motion;
- views: the latched topics; spinning: executor and signal handling.

Threading: the plan service, the stop service, the action server, the
views and the parameter services sit in separate callback groups of a
thread-pool executor, so plan-only calls, goals and parameter changes are
served while a trajectory streams; the setpoint publisher's events (a
goal's phases, a stream's end) come from a thread of their own.
"""

import gc
import sys
import threading
import traceback

from pickplace_interfaces.srv import PlanPath
from pickplace_ros import messages
from pickplace_ros import streaming
from pickplace_ros.actions import GoalServer
from pickplace_ros.motion import Motion
from pickplace_ros.parameters import NodeParameters
from pickplace_ros.parameters import reported_descriptor
from pickplace_ros.requests import make_plan
from pickplace_ros.requests import parse_request
from pickplace_ros.requests import RequestError
from pickplace_ros.requests import summary
from pickplace_ros.spinning import exit_now
from pickplace_ros.spinning import ShutdownRequest
from pickplace_ros.spinning import spin_until_shutdown
from pickplace_ros.views import Views
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import Trigger

NODE_NAME = 'pickplace_planner'
#: Threads of the executor: plan service, stop, views, parameters, a goal's execute callback,
#: goal and cancel requests.
THREADS = 6
#: Full (generation 2) garbage collections only after this many generation-1 ones (Python's
#: default is 10).  A large plan builds ~10 objects per setpoint; with the default every few
#: 100,000 of them start a full collection, a pause of up to ~0.2 s that grows with the heap
#: and holds the interpreter lock, so every other callback waits.  The node's objects are
#: acyclic (reference counting frees them); generations 0 and 1 still run as usual.
GC_FULL_AFTER = 1000


class PlannerNode(Node):
    """The pickplace_planner node (see the module docstring)."""

    def __init__(self, node_name=NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.settings = NodeParameters(self, self._log_exception)
        # Meanwhile the setpoint publisher process starts (Motion waits for it).
        warm_up = threading.Thread(target=streaming.warm_up_stop, name='warm up the stop')
        warm_up.start()
        self.views = Views(self, MutuallyExclusiveCallbackGroup(), self._log_exception)
        self.motion = Motion(self, MutuallyExclusiveCallbackGroup(), self.views,
                             self._log_exception)
        self.create_service(PlanPath, '~/plan_path', self._on_plan_path,
                            callback_group=MutuallyExclusiveCallbackGroup())
        self.create_service(Trigger, '~/stop', self._on_stop,
                            callback_group=MutuallyExclusiveCallbackGroup())
        # Mutually exclusive: goals are accepted (and planned) one at a time, in the order
        # they came; execute callbacks are tasks outside any group, so the running goal's
        # (which waits for its motion) holds nothing up.
        self.goals = GoalServer(self, self.motion, self.settings.config,
                                MutuallyExclusiveCallbackGroup(), self._log_exception)
        warm_up.join()
        config = self.settings.config()
        self.get_logger().info(
            f'ready: {self.resolve_service_name("~/plan_path")}, update_rate '
            f'{config.update_rate:g} Hz, blend_mode {config.blend_mode}')

    def describe_parameter(self, name):
        """Return the descriptor of name; ours always carry their declared type."""
        return reported_descriptor(name, super().describe_parameter(name))

    def _log_exception(self, where):
        if rclpy.ok(context=self.context):
            self.get_logger().error(f'{where} failed:\n{traceback.format_exc()}')

    def _on_plan_path(self, request, response):
        try:
            return self._plan_path(request, response)
        except Exception as exc:  # noqa: B902 (an escaping exception would kill the node)
            self._log_exception('plan_path')
            response = PlanPath.Response()
            response.success = False
            response.message = f'internal error: {type(exc).__name__}: {exc}'
            return response

    def _plan_path(self, request, response):
        config = self.settings.config()
        try:
            job = parse_request(request, config)
            busy = self.motion.busy() if request.execute else ''
            if busy:
                return self._refuse(response, busy)
            plan = make_plan(job, config)
        except (RequestError, ValueError, TypeError) as exc:
            return self._refuse(response, str(exc))
        stamp = None
        if request.execute:
            stamp, busy = self.motion.execute(plan)
            if busy:
                return self._refuse(response, busy)
        response.success = True
        response.motion_time = float(plan.trajectory.duration)
        response.planning_time = plan.planning_time
        response.effective_blend_radii = [
            float(r) for r in plan.trajectory.effective_blend_radii]
        response.message = summary(plan) + ('; executing' if request.execute else '; plan only')
        response.trajectory = messages.trajectory_message(
            plan.points, job.frame_id, config.joint_name, stamp)
        if not request.execute:
            # An executed plan's views went out when its stream started.
            self.views.publish(plan, response.trajectory, plan.sample, None)
        self.get_logger().info(response.message)
        return response

    def _refuse(self, response, message):
        response.success = False
        response.message = message
        self.get_logger().warning(f'plan_path refused: {message}')
        return response

    def _on_stop(self, request, response):
        try:
            response.success, response.message = self.motion.stop()
        except Exception as exc:  # noqa: B902 (nothing may escape a callback)
            self._log_exception('stop')
            response.success, response.message = False, (
                f'internal error: {type(exc).__name__}: {exc}')
        if response.success:
            self.get_logger().info(f'stop: {response.message}')
        else:
            self.get_logger().warning(f'stop refused: {response.message}')
        return response

    def destroy_node(self):
        """End the motion (no more setpoints, goals aborted), then destroy the node."""
        self.motion.halt()
        self.goals.destroy()
        return super().destroy_node()


def main(args=None):
    """Run the node until SIGINT or SIGTERM (any number, at any moment); exit with the status."""
    shutdown = ShutdownRequest().install()
    # Callbacks share one interpreter lock: switch threads every 1 ms (default 5 ms) so that
    # planning in a service thread delays the others (stop, feedback, plan-only calls) less.
    sys.setswitchinterval(0.001)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = PlannerNode()
    except InvalidParameterValueException as exc:
        print(f'{NODE_NAME}: invalid parameter: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        shutdown.ignore()
        return 1
    # Start-up objects (modules, the node) are never garbage: keep them out of the scans.
    gc.freeze()
    gc.set_threshold(*gc.get_threshold()[:2], GC_FULL_AFTER)
    spin_until_shutdown(node, shutdown, THREADS, node.motion.halt)
    exit_now(0)  # the console script's sys.exit(main()) would tear the interpreter down


if __name__ == '__main__':
    sys.exit(main())
