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

"""~/setpoints: the running Stream's samples published as they fall due, from a timer."""

from pickplace_ros import streaming
from pickplace_ros.callbacks import guarded
from pickplace_ros.qos import SETPOINT_QOS
from trajectory_msgs.msg import MultiDOFJointTrajectory


class SetpointStreamer:
    """
    The setpoint publisher of a node, its timer and the one running Stream.

    Every method but the timer callback is called with lock held (the
    lock is shared with Motion).  on_phase(stream, index) is called on the
    first sample of a goal's stream and of each of its phases;
    on_end(stream) when its last sample is out.
    """

    def __init__(self, node, lock, callback_group, on_error):
        """on_error(where) logs an exception being handled."""
        self._node = node
        self._lock = lock
        self._group = callback_group
        self._on_error = on_error
        self._timer = None
        self._publisher = node.create_publisher(MultiDOFJointTrajectory, '~/setpoints',
                                                SETPOINT_QOS)
        self.stream = None
        self.on_phase = None
        self.on_end = None

    def now_ns(self):
        """Return the node clock's time, ns."""
        return self._node.get_clock().now().nanoseconds

    def running(self):
        """Return the stream still publishing, or None."""
        stream = self.stream
        return None if stream is None or stream.done else stream

    def start(self, plan, t0_ns, owner=None):
        """Make plan the running stream from t0_ns (ns on the node clock); return the Stream."""
        stream = streaming.Stream(plan, t0_ns, owner)
        previous, self.stream = self.stream, stream
        # A stream that follows another at the same rate keeps its timer; else a new one,
        # whose ticks fall half a period after the sample times become due (lead_start_ns).
        if (self._timer is None or self._timer.is_canceled() or previous is None
                or previous.rate != stream.rate):
            if self._timer is not None:
                self._node.destroy_timer(self._timer)
            self._timer = self._node.create_timer(1.0 / stream.rate, self._on_timer,
                                                  callback_group=self._group)
        return stream

    def idle(self):
        """Stop the timer (nothing left to stream)."""
        if self._timer is not None:
            self._timer.cancel()

    def _on_timer(self):
        with guarded(self._on_error, 'setpoint timer'), self._lock:
            stream = self.running()
            if stream is not None:
                # Due samples follow from the clock, not from counting ticks: rcl timers
                # skip missed periods, and every sample must still go out once.
                self._publish_due(stream, self.now_ns())

    def _publish_due(self, stream, now_ns):
        for i in range(stream.next_index, stream.due(now_ns)):
            self._publisher.publish(stream.setpoint(i))
            # Advance per message: if a publish raises, nothing is sent twice.
            stream.next_index = i + 1
            if stream.owner is not None and stream.phase_changed(i) and self.on_phase:
                self.on_phase(stream, i)
        if stream.done:
            self._node.get_logger().info(f'stream finished: {len(stream.times)} setpoints, '
                                         f'{stream.times[-1]:.3f} s')
            if self.on_end is not None:
                self.on_end(stream)
