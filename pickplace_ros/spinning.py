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
Running a node until SIGINT or SIGTERM, and ending it cleanly however many arrive.

rclpy's own signal handling shuts the context down from the handler and
re-raises KeyboardInterrupt wherever the main thread is, destroy_node()
included: a second Ctrl-C during shutdown (``ros2 launch`` forwards one
itself) ended the node with a traceback.  Here rclpy is initialised without
its handlers; ShutdownRequest's handler only sets a flag, and the main loop
checks it between spins.  The shutdown that follows is plain code that no
signal interrupts.
"""

from concurrent.futures import ThreadPoolExecutor
import signal
import threading

import rclpy
from rclpy.executors import Executor
from rclpy.executors import ExternalShutdownException
from rclpy.executors import ShutdownException
from rclpy.executors import TimeoutException

#: How often the main loop looks at the shutdown flag, s (the longest a signal waits).
POLL_PERIOD = 0.1


class ShutdownRequest:
    """SIGINT and SIGTERM set a flag (any number of times, at any moment); nothing else."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self._event = threading.Event()

    def install(self):
        """Handle SIGINT and SIGTERM from now on (main thread only); return self."""
        for sig in self.SIGNALS:
            signal.signal(sig, self._on_signal)
        return self

    def _on_signal(self, signum, frame):
        self._event.set()

    def request(self):
        """Ask for the shutdown, as a signal does."""
        self._event.set()

    def ignore(self):
        """
        Ignore SIGINT and SIGTERM from now on (the shutdown is done; the process exits).

        Python resets its own handlers to the default (terminate) when the
        interpreter finalizes; a signal then would end the process with
        -2 or -15.  Ignored signals stay ignored.
        """
        for sig in self.SIGNALS:
            signal.signal(sig, signal.SIG_IGN)

    @property
    def requested(self):
        """Return True once a signal arrived (or request() was called)."""
        return self._event.is_set()


class DrainingExecutor(Executor):
    """
    Callbacks in a pool of threads, like rclpy's MultiThreadedExecutor, with a draining shutdown.

    rclpy 7.1's MultiThreadedExecutor.shutdown() does not wait for callbacks
    already handed to its pool and destroys the guard condition they trigger
    when done ("cannot use Destroyable" on stderr); this one owns its pool
    and drains it first.
    """

    def __init__(self, num_threads, on_error, context=None):
        """on_error(where) logs an exception being handled."""
        super().__init__(context=context)
        self._pool = ThreadPoolExecutor(num_threads)
        self._on_error = on_error
        self._running = []

    def spin_once(self, timeout_sec=None):
        """Hand the next ready callback to the pool (wait up to timeout_sec s for one)."""
        try:
            handler, _, _ = self.wait_for_ready_callbacks(timeout_sec)
        except (ExternalShutdownException, ShutdownException, TimeoutException):
            return
        self._pool.submit(handler)
        self._running.append(handler)
        self._collect()

    def _collect(self):
        """Forget finished callbacks, reporting what escaped one (the node's catch their own)."""
        for task in [t for t in self._running if t.done()]:
            self._running.remove(task)
            exc = task.exception()
            # A timer cancelled between being ready and being called (the stream ended)
            # fails in rclpy with 'timer is canceled': nothing was lost.
            if exc is not None and 'timer is canceled' not in str(exc):
                self._on_error(f'executor task ({type(exc).__name__}: {exc})')

    def shutdown(self, timeout_sec=None):
        """Wait for every callback handed out, then shut the executor down."""
        self._pool.shutdown(wait=True)
        self._collect()
        return super().shutdown(timeout_sec)


def spin_until_shutdown(node, request, num_threads, before_drain):
    """
    Spin node until request is set; then end it: before_drain(), drain, destroy, shut down.

    Signals are ignored from then on: the process only has to exit.

    before_drain() must make every running callback return (a goal's execute
    callback waits for its motion).
    """
    log = node.get_logger()
    executor = DrainingExecutor(num_threads, lambda where: log.error(f'{where} failed'))
    executor.add_node(node)
    try:
        while not request.requested and rclpy.ok(context=node.context):
            try:
                executor.spin_once(timeout_sec=POLL_PERIOD)
            except Exception as exc:  # noqa: B902 (keep serving; the loop ends on a signal)
                log.error(f'executor error, still serving: {type(exc).__name__}: {exc}')
    finally:
        before_drain()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        request.ignore()
