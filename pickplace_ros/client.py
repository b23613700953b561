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
Client-side helpers shared by the demo, the tests and the benchmarks.

- NodeProcess: the planner node as a child process on an isolated ROS domain.
- PlannerClient: an rclpy node in its own context (spun in a background
  thread) that calls ~/plan_path and ~/stop, sets and gets parameters
  (ParameterCalls), and records streamed setpoints and latched topics
  (TopicCalls).
- make_request, make_goal: a PlanPath request, an ExecutePath goal from arrays.
- GoalRun: one ExecutePath goal sent by PlannerClient.send_goal (feedback,
  result, cancel).

Times are in s, positions in m.
"""

import array
import os
from pathlib import Path as FilePath
import signal
import subprocess
import sys
import tempfile
import threading
import time

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
from pickplace_interfaces.action import ExecutePath
from pickplace_interfaces.srv import PlanPath
from pickplace_ros import messages
from pickplace_ros.qos import LATCHED_QOS
from pickplace_ros.qos import RECORDER_QOS
from rcl_interfaces.msg import Parameter as ParameterMsg
import rclpy
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

#: The repository (or installed package) root: config/planner.yaml lives there.
ROOT = FilePath(__file__).resolve().parent.parent
DEFAULT_PARAMS_FILE = ROOT / 'config' / 'planner.yaml'
DEFAULT_PLANNER = '/pickplace_planner'


def pick_domain_id() -> int:
    """Return a ROS_DOMAIN_ID in 1..100 for this process (PICKPLACE_DOMAIN_ID overrides)."""
    if os.environ.get('PICKPLACE_DOMAIN_ID'):
        return int(os.environ['PICKPLACE_DOMAIN_ID'])
    # Domains above 101 collide with Linux ephemeral ports under Fast DDS's port mapping.
    return 1 + (os.getpid() * 7 + int(time.time())) % 100


def isolated_env(domain_id: int, base: Optional[Dict[str, str]] = None) -> Dict[str, str]:
    """Return a copy of the environment (base or os.environ) isolated to domain_id on localhost."""
    env = dict(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.pop('ROS_STATIC_PEERS', None)
    env['PYTHONUNBUFFERED'] = '1'
    return env


class NodeProcess:
    """
    The pickplace_planner node in a child process; a context manager.

    ros_args: extra arguments after --ros-args (e.g. ['-p', 'update_rate:=200.0']).
    Output goes to temporary files (a full pipe would block the node); read it
    with output().  stop() ends it with a signal and kills it on timeout.
    """

    def __init__(self, domain_id: int, ros_args: Sequence[str] = (),
                 params_file=DEFAULT_PARAMS_FILE, cwd=ROOT):
        self.domain_id = domain_id
        self.command = [sys.executable, '-m', 'pickplace_ros.node', '--ros-args']
        if params_file is not None:
            self.command += ['--params-file', str(params_file)]
        self.command += list(ros_args)
        self._cwd = str(cwd)
        self._out = tempfile.TemporaryFile()
        self._err = tempfile.TemporaryFile()
        self.process = None
        self.returncode = None

    def start(self) -> 'NodeProcess':
        """Start the process; return self."""
        self.process = subprocess.Popen(
            self.command, cwd=self._cwd, env=isolated_env(self.domain_id),
            stdout=self._out, stderr=self._err, stdin=subprocess.DEVNULL)
        return self

    def alive(self) -> bool:
        """Return True while the process runs."""
        return self.process is not None and self.process.poll() is None

    @property
    def pid(self):
        """Process id."""
        return self.process.pid

    def stop(self, sig: int = signal.SIGINT, timeout: float = 5.0) -> Optional[int]:
        """Send sig, wait up to timeout s, kill if still running; return the exit status."""
        if self.process is None:
            return None
        if self.process.poll() is None:
            try:
                self.process.send_signal(sig)
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(5.0)
        self.returncode = self.process.returncode
        return self.returncode

    def output(self) -> Tuple[str, str]:
        """Return (stdout, stderr) of the process so far, as text."""
        texts = []
        for handle in (self._out, self._err):
            handle.flush()
            handle.seek(0)
            texts.append(handle.read().decode(errors='replace'))
            handle.seek(0, os.SEEK_END)
        return tuple(texts)

    def __enter__(self):
        """Start the process."""
        return self.start()

    def __exit__(self, *exc):
        """Stop the process (SIGINT, then kill)."""
        self.stop()
        return False


def _doubles(values) -> array.array:
    """Return values as array('d'): a float64[] field stores it as is, rclpy copies it whole."""
    return array.array('d', np.asarray(values, dtype=float).reshape(-1).tobytes())


def _fill(msg, positions, blend_radii, frame_id, orientation, blend_mode, blend_angles,
          pose_frame_ids):
    msg.path = messages.arrays_to_path(positions, orientation, frame_id,
                                       pose_frame_ids=pose_frame_ids)
    msg.blend_radii = _doubles(blend_radii)
    msg.blend_angles = _doubles(blend_angles)
    msg.blend_mode = blend_mode
    return msg


def make_request(positions, blend_radii: Sequence[float] = (), frame_id: str = 'world',
                 orientation=(0.0, 0.0, 0.0, 1.0), execute: bool = False, blend_mode: str = '',
                 blend_angles: Sequence[float] = (),
                 pose_frame_ids: Optional[Sequence[str]] = None) -> PlanPath.Request:
    """
    Build a PlanPath request.

    positions: (N, 3) waypoints in m; blend_radii: (N,) in m or empty;
    orientation: (4,) x, y, z, w for every pose, or (N, 4); blend_angles:
    (N,) rad or empty; pose_frame_ids: None or N per-pose frame ids.
    """
    request = _fill(PlanPath.Request(), positions, blend_radii, frame_id, orientation,
                    blend_mode, blend_angles, pose_frame_ids)
    request.execute = bool(execute)
    return request


def make_goal(positions, blend_radii: Sequence[float] = (), frame_id: str = 'world',
              orientation=(0.0, 0.0, 0.0, 1.0), blend_mode: str = '',
              blend_angles: Sequence[float] = (),
              pose_frame_ids: Optional[Sequence[str]] = None) -> ExecutePath.Goal:
    """Build an ExecutePath goal (the arguments as make_request's)."""
    return _fill(ExecutePath.Goal(), positions, blend_radii, frame_id, orientation, blend_mode,
                 blend_angles, pose_frame_ids)


def _wait(future, timeout, what):
    """Block until an rclpy Future is done (spun elsewhere); return its result."""
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    if not done.wait(timeout):
        raise TimeoutError(f'{what}: no answer within {timeout:g} s')
    return future.result()


class SetpointRecorder:
    """Records every message on a setpoint topic with its arrival and publication times."""

    def __init__(self, node, topic):
        self._lock = threading.Lock()
        self._received = threading.Condition(self._lock)
        self.messages = []
        self.arrival = []
        self.sent = []
        self._node = node
        self.subscription = node.create_subscription(
            MultiDOFJointTrajectory, topic, self._on_message, RECORDER_QOS)

    def _on_message(self, msg, info):
        now = time.monotonic()
        with self._lock:
            self.messages.append(msg)
            self.arrival.append(now)
            # Publication time at the node (system clock, ns), from the middleware.
            self.sent.append(info.get('source_timestamp', 0) * 1e-9)
            self._received.notify_all()

    def wait_for_publisher(self, timeout=10.0):
        """Wait until the node's publisher is matched; return True if it is."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.subscription.get_publisher_count() > 0:
                return True
            time.sleep(0.02)
        return False

    def wait_for_count(self, count, timeout):
        """Wait until at least count messages arrived; return True if they did."""
        deadline = time.monotonic() + timeout
        with self._lock:
            while len(self.messages) < count:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._received.wait(left)
        return True

    def wait_until_quiet(self, quiet=0.3, timeout=30.0):
        """Wait until no message arrived for quiet s (or timeout s passed); return the count."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                last = self.arrival[-1] if self.arrival else None
                count = len(self.messages)
            if last is not None and time.monotonic() - last >= quiet:
                return count
            time.sleep(min(quiet / 3, 0.05))
        return len(self.messages)

    def clear(self):
        """Forget what was recorded."""
        with self._lock:
            self.messages = []
            self.arrival = []
            self.sent = []

    def snapshot(self):
        """Return (messages, arrival times) recorded so far, as lists."""
        with self._lock:
            return list(self.messages), list(self.arrival)

    def arrays(self):
        """
        Return messages.setpoints_to_arrays of the recording, plus arrival times.

        Extra keys: 'arrival' (K,) s on time.monotonic at the subscriber;
        'sent' (K,) s, the publication time at the node (system clock).
        """
        with self._lock:
            msgs = list(self.messages)
            arrival = np.array(self.arrival)
            sent = np.array(self.sent)
        out = messages.setpoints_to_arrays(msgs)
        out['arrival'] = arrival
        out['sent'] = sent
        return out

    def close(self):
        """Destroy the subscription."""
        self._node.destroy_subscription(self.subscription)


class GoalRun:
    """
    One ExecutePath goal sent to the planner: its handle, feedback and result.

    feedback: the Feedback messages received, arrival: their arrival times
    (s, time.monotonic).  accepted tells whether the node took the goal.
    """

    def __init__(self, client, goal, timeout):
        self._lock = threading.Lock()
        self._client = client
        self.feedback: List = []
        self.arrival: List[float] = []
        future = client.in_spin_thread(lambda: client.action_client.send_goal_async(
            goal, feedback_callback=self._on_feedback))
        self.handle = _wait(future, timeout, 'execute_path goal')
        self.accepted = bool(self.handle.accepted)

    def _on_feedback(self, msg):
        with self._lock:
            self.feedback.append(msg.feedback)
            self.arrival.append(time.monotonic())

    def feedback_snapshot(self) -> Tuple[list, list]:
        """Return (feedback messages, arrival times) received so far."""
        with self._lock:
            return list(self.feedback), list(self.arrival)

    def result(self, timeout: float = 30.0):
        """Wait for the goal to end; return (GoalStatus status, ExecutePath.Result)."""
        future = self._client.in_spin_thread(self.handle.get_result_async)
        response = _wait(future, timeout, 'execute_path result')
        return response.status, response.result

    def cancel(self, timeout: float = 10.0):
        """Ask to cancel the goal; return the CancelGoal response."""
        future = self._client.in_spin_thread(self.handle.cancel_goal_async)
        return _wait(future, timeout, 'execute_path cancel')


class ParameterCalls:
    """
    The planner's parameter services, for PlannerClient: set, get, describe, types, delete.

    Needs self.parameters, an rclpy AsyncParameterClient spun elsewhere.
    """

    def set_parameters(self, values: Dict[str, object], timeout: float = 10.0) -> Dict:
        """
        Set parameters from a dict name -> value (each set on its own).

        Python ints stay INTEGER, floats DOUBLE, lists *_ARRAY (as ros2 param
        set sends them).  Returns a dict name -> SetParametersResult.
        """
        params = [Parameter(name, value=value) for name, value in values.items()]
        response = _wait(self.parameters.set_parameters(params), timeout, 'set_parameters')
        return dict(zip(values, response.results))

    def get_parameters(self, names: Sequence[str], timeout: float = 10.0) -> Dict[str, object]:
        """Return a dict name -> Python value of the planner's parameters."""
        response = _wait(self.parameters.get_parameters(list(names)), timeout, 'get_parameters')
        return {name: Parameter.from_parameter_msg(_named(name, value)).value
                for name, value in zip(names, response.values)}

    def _per_name(self, service, names, timeout, field):
        """Call the parameter service named service on names; return name -> response.field."""
        names = list(names)
        response = _wait(getattr(self.parameters, service)(names), timeout, service)
        return dict(zip(names, getattr(response, field)))

    def get_parameter_types(self, names: Sequence[str], timeout: float = 10.0) -> Dict[str, int]:
        """Return a dict name -> rcl_interfaces ParameterType value of the planner's parameters."""
        return self._per_name('get_parameter_types', names, timeout, 'types')

    def delete_parameters(self, names: Sequence[str], timeout: float = 10.0) -> Dict:
        """Ask the planner to delete (undeclare) parameters; return name -> SetParametersResult."""
        return self._per_name('delete_parameters', names, timeout, 'results')

    def describe_parameters(self, names: Sequence[str], timeout: float = 10.0) -> Dict:
        """Return a dict name -> rcl_interfaces ParameterDescriptor of the planner's parameters."""
        return self._per_name('describe_parameters', names, timeout, 'descriptors')


class ClosedOnExit:
    """A context manager that returns itself and calls self.close() on exit."""

    def __enter__(self):
        """Return self."""
        return self

    def __exit__(self, *exc):
        """Close."""
        self.close()
        return False


class TopicCalls:
    """
    The planner's topics, for PlannerClient: the setpoint stream and the latched views.

    Needs self.node (an rclpy node spun elsewhere) and self.planner (its name).
    """

    def record_setpoints(self, wait: bool = True, timeout: float = 10.0) -> 'SetpointRecorder':
        """Subscribe to ~/setpoints; return a SetpointRecorder (matched to the node if wait)."""
        recorder = SetpointRecorder(self.node, self.planner + '/setpoints')
        if wait and not recorder.wait_for_publisher(timeout):
            raise TimeoutError(f'no publisher on {self.planner}/setpoints within {timeout:g} s')
        return recorder

    def latest(self, topic, msg_type, timeout=10.0, accept=None):
        """
        Return the latched message on one of the planner's transient-local topics.

        topic is relative to the planner ('trajectory', 'planned_path',
        'markers').  accept: None, or a function msg -> bool; then wait for a
        message it accepts (the node publishes these views just after it
        answers, so the one of a plan just made may still be on its way).
        """
        got = []
        event = threading.Event()

        def on_message(msg):
            if accept is None or accept(msg):
                got.append(msg)
                event.set()

        sub = self.node.create_subscription(msg_type, f'{self.planner}/{topic}', on_message,
                                            LATCHED_QOS)
        try:
            if not event.wait(timeout):
                raise TimeoutError(f'nothing (accepted) on {self.planner}/{topic} within '
                                   f'{timeout:g} s')
            return got[-1]
        finally:
            self.node.destroy_subscription(sub)


class PlannerClient(ParameterCalls, TopicCalls, ClosedOnExit):
    """
    Talk to a running pickplace_planner from an rclpy node spun in a background thread.

    It owns its own rclpy Context, so several clients (and a test process's
    other ROS users) stay independent.  Use as a context manager or close().
    """

    def __init__(self, domain_id: Optional[int] = None, planner: str = DEFAULT_PLANNER,
                 name: str = 'pickplace_client'):
        self.planner = planner
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.plan_client = self.node.create_client(PlanPath, planner + '/plan_path')
        self.stop_client = self.node.create_client(Trigger, planner + '/stop')
        self.action_client = ActionClient(self.node, ExecutePath, planner + '/execute_path')
        self.parameters = AsyncParameterClient(self.node, planner)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:  # noqa: B902 (a context shut down under spin ends the thread)
            pass

    def wait_for_planner(self, timeout: float = 30.0) -> None:
        """Wait for the plan, stop and parameter services; raise TimeoutError if absent."""
        deadline = time.monotonic() + timeout
        for client in (self.plan_client, self.stop_client):
            if not client.wait_for_service(timeout_sec=max(0.0, deadline - time.monotonic())):
                raise TimeoutError(f'{client.srv_name} not available within {timeout:g} s')
        if not self.action_client.wait_for_server(
                timeout_sec=max(0.1, deadline - time.monotonic())):
            raise TimeoutError(f'{self.planner}/execute_path not available within {timeout:g} s')
        if not self.parameters.wait_for_services(
                timeout_sec=max(0.1, deadline - time.monotonic())):
            raise TimeoutError(f'parameter services of {self.planner} not available')

    def wait_until_gone(self, timeout: float = 5.0) -> bool:
        """Wait until no planner serves ~/plan_path and ~/execute_path; return True if so."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if not (self.plan_client.service_is_ready() or self.action_client.server_is_ready()):
                return True
            time.sleep(0.02)
        return False

    def call(self, client, request, timeout=10.0):
        """Call a service client with request; return the response or raise TimeoutError."""
        future = client.call_async(request)
        try:
            return _wait(future, timeout, client.srv_name)
        except TimeoutError:
            client.remove_pending_request(future)
            raise

    def plan(self, request: PlanPath.Request, timeout: float = 10.0) -> PlanPath.Response:
        """Call ~/plan_path; return the PlanPath response."""
        return self.call(self.plan_client, request, timeout)

    def timed_plan(self, request: PlanPath.Request,
                   timeout: float = 10.0) -> Tuple[PlanPath.Response, float]:
        """Call ~/plan_path; return (response, round-trip time in s)."""
        start = time.perf_counter()
        response = self.plan(request, timeout)
        return response, time.perf_counter() - start

    def stop(self, timeout: float = 10.0) -> Trigger.Response:
        """Call ~/stop; return the Trigger response."""
        return self.call(self.stop_client, Trigger.Request(), timeout)

    def send_goal(self, goal: ExecutePath.Goal, timeout: float = 10.0) -> GoalRun:
        """Send an ExecutePath goal; return its GoalRun once the node accepted or rejected it."""
        return GoalRun(self, goal, timeout)

    def in_spin_thread(self, request, timeout: float = 10.0):
        """
        Call request() in the spinning thread; return what it returns (an rclpy Future).

        rclpy 7.1's ActionClient records a request's sequence number only after
        sending it, unlocked: a response handled by the spinning thread in
        between is dropped ("Ignoring unexpected goal response") and the
        caller waits forever.  Sending from the spinning thread itself leaves
        no in between.
        """
        done = threading.Event()
        out = {}

        def task():
            try:
                out['value'] = request()
            except Exception as exc:  # noqa: B902 (raised again in the caller's thread)
                out['error'] = exc
            finally:
                done.set()

        self.executor.create_task(task)
        if not done.wait(timeout):
            raise TimeoutError(f'the client did not spin within {timeout:g} s')
        if 'error' in out:
            raise out['error']
        return out['value']

    def close(self) -> None:
        """Stop spinning and release the node and the context."""
        self.executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=2.0)
        self.node.destroy_node()
        self.context.try_shutdown()


def _named(name, value):
    """Wrap a ParameterValue in a rcl_interfaces Parameter message."""
    return ParameterMsg(name=name, value=value)


class PlannerSession(ClosedOnExit):
    """
    A planner node process and a client talking to it; a context manager.

    Starts NodeProcess(domain_id, ros_args), connects a PlannerClient (or
    uses client, a running one: its discovery is done already, which saves
    seconds per node) and waits for the services (TimeoutError if they do
    not come up; the process is stopped then).  close() stops the node with
    SIGINT and closes the client it made.
    """

    def __init__(self, domain_id: int, ros_args: Sequence[str] = (), timeout: float = 30.0,
                 name: str = 'pickplace_client', client: Optional['PlannerClient'] = None):
        self.process = NodeProcess(domain_id, ros_args).start()
        self._own_client = client is None
        self.client = client
        try:
            if self.client is None:
                self.client = PlannerClient(domain_id, name=name)
            self.client.wait_for_planner(timeout)
        except BaseException:
            self.close()
            raise

    def close(self, sig: int = signal.SIGINT, timeout: float = 5.0) -> Optional[int]:
        """Stop the node, close the client if it made it; return the node's exit status."""
        client, self.client = self.client, None
        if client is not None and self._own_client:
            client.close()
        status = self.process.stop(sig, timeout)
        if client is not None and not self._own_client:
            # A borrowed client outlives the node: let it see the node's services go, so
            # that the next node's are not mistaken for them.
            client.wait_until_gone(timeout)
        return status
