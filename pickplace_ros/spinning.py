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
signal interrupts.  It has a deadline (:class:`ShutdownDeadline`): a
shutdown stuck past it (once in a clean-clone CI run: a node Ctrl-C'd under
load was still there 15 s later, when ``ros2 launch`` killed it) says at
which step and ends the process, the motion having been halted first.
"""

from concurrent.futures import ThreadPoolExecutor
import faulthandler
import os
import signal
import sys
import threading

import rclpy
from rclpy.executors import Executor
from rclpy.executors import ExternalShutdownException
from rclpy.executors import ShutdownException
from rclpy.executors import TimeoutException

#: How often the main loop looks at the shutdown flag, s (the longest a signal waits).
POLL_PERIOD = 0.1
#: Longest shutdown, s, from the request to the exit; then the process ends at once.  Under
#: ``ros2 launch``'s 5 s between its SIGINT and its SIGTERM (a shutdown takes 0.5-1.2 s on
#: the 2-core machine with four nodes ending at once and the machine loaded).
SHUTDOWN_DEADLINE = 4.0


class ShutdownRequest:
    """
    SIGINT and SIGTERM set a flag (any number of times, at any moment) and start the deadline.

    deadline: s from the first signal (or request()) to the process's end
    (see ShutdownDeadline).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, deadline=SHUTDOWN_DEADLINE):
        self._event = threading.Event()
        self._deadline = deadline
        self._lock = threading.Lock()
        self._watchdog = None

    def install(self):
        """Handle SIGINT and SIGTERM from now on (main thread only); return self."""
        for sig in self.SIGNALS:
            signal.signal(sig, self._on_signal)
        # Python runs a handler only between the main thread's bytecodes; its C handler also
        # writes the signal's number to this pipe, so a thread reading it starts the deadline
        # even while the main thread is stuck in C code.
        read, write = os.pipe()
        os.set_blocking(write, False)
        signal.set_wakeup_fd(write, warn_on_full_buffer=False)
        threading.Thread(target=self._watch, args=(read,), name='shutdown signals',
                         daemon=True).start()
        return self

    def _on_signal(self, signum, frame):
        # Only the flag: the handler may run inside arm(), in the main thread (its lock).
        self._event.set()

    def _watch(self, fd):
        while os.read(fd, 64):
            self.request()

    def request(self):
        """Ask for the shutdown, as a signal does."""
        self._event.set()
        self.arm()

    def arm(self):
        """Start the deadline if it has not started; return the watchdog."""
        with self._lock:
            if self._watchdog is None:
                self._watchdog = ShutdownDeadline(self._deadline)
            return self._watchdog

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


def exit_now(status):
    """
    End the process with status at once, the node being shut down: no interpreter teardown.

    The teardown frees every object one by one: after a 10,000-waypoint
    plan (the latched views and the last answer hold some two million) that
    took 1.9 s of the exit.  Nothing is left to do by then (the setpoint
    publisher ended with the context, the log is written through); only
    Python's own buffers are flushed.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


class ShutdownDeadline:
    """
    A watchdog over the shutdown's steps: past deadline s, report the step and exit with 0.

    step(name) names the step under way; done() disarms it.  The exit is
    exit_now, from the watchdog's thread.  The motion is halted first, and
    where that step is the one stuck the setpoint publisher process stops
    anyway: it ends at the end of file on its commands, once the node is
    gone.  Status 0: the node was asked to end, and it did.
    """

    def __init__(self, deadline=SHUTDOWN_DEADLINE):
        self._step = 'in the main loop, before the shutdown'
        self._deadline = deadline
        self._timer = threading.Timer(deadline, self._overdue)
        self._timer.daemon = True
        self._timer.start()

    def step(self, name):
        """Name the step under way (reported if the deadline passes during it)."""
        self._step = name

    def done(self):
        """Disarm the watchdog: the shutdown is complete."""
        self._timer.cancel()

    def _overdue(self):
        sys.stderr.write(f'shutdown not done after {self._deadline:g} s (stuck {self._step}): '
                         'ending the process now; its threads:\n')
        sys.stderr.flush()
        # Where each thread is: what held the shutdown up, for the report.
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        exit_now(0)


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

    Signals are ignored from then on: the process only has to exit.  A
    shutdown not done by request's deadline ends the process with status 0
    (see ShutdownDeadline).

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
        watchdog = request.arm()
        watchdog.step('halting the motion')
        before_drain()
        watchdog.step('draining the callbacks')
        executor.shutdown()
        watchdog.step('destroying the node')
        node.destroy_node()
        watchdog.step('shutting rclpy down')
        rclpy.try_shutdown()
        request.ignore()
        watchdog.done()
