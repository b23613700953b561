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

"""~/setpoints: the running Stream handed to the setpoint publisher process, and its events."""

from pickplace_ros import streaming
from pickplace_ros.callbacks import guarded
from pickplace_ros.publisher_link import PublisherGone
from pickplace_ros.publisher_link import PublisherLink


class SetpointStreamer:
    """
    The node's setpoint publisher (a process: see setpoint_process) and the one running Stream.

    Every method but the event handler is called with lock held (the lock
    is shared with Motion); the event handler takes it.  on_phase(stream,
    index) is called on the first sample of a goal's stream and of each of
    its phases; on_end(stream) when its last sample is out.  callback_group
    is not used: the publisher keeps its own time, outside the executor.
    """

    def __init__(self, node, lock, callback_group, on_error):
        """on_error(where) logs an exception being handled."""
        self._node = node
        self._lock = lock
        self._on_error = on_error
        self._sid = 0  # the number of the last stream started
        #: The running (or last) Stream; the callbacks (see the class docstring).
        self.stream = self.on_phase = self.on_end = None
        self._link = PublisherLink(node.resolve_topic_name('~/setpoints'),
                                   f'{node.get_name()}_setpoints', node.get_namespace(),
                                   self._on_event, self._on_gone)
        # The process ends with the node's context (rclpy.shutdown), after the drain.
        node.context.on_shutdown(self._link.close)
        # Before the node's services exist: the first stream's lead is counted from its call.
        try:
            self._link.wait_ready()
        except PublisherGone:
            self._link.close()
            raise
        node.get_logger().info(f'setpoint publisher: process {self._link.process.pid}, '
                               f'{self._link.scheduling}')

    def now_ns(self):
        """Return the node clock's time, ns."""
        return self._node.get_clock().now().nanoseconds

    def running(self):
        """Return the stream still publishing, or None."""
        stream = self.stream
        return None if stream is None or stream.done else stream

    def start(self, plan, t0_ns, owner=None):
        """Make plan the running stream from t0_ns (ns on the node clock); return the Stream."""
        previous = self.stream
        if previous is not None and previous.progress is not None:
            previous.settle(previous.next_index)
        stream = streaming.Stream(plan, t0_ns, owner)
        self._sid += 1
        sid = stream.sid = self._sid
        stream.progress = lambda: self._link.published(sid)
        stream.freeze_sink = self._freeze
        stream.tail_sink = self._replace_tail
        stream.release_sink = lambda frozen: self._link.release(frozen.sid)
        self.stream = stream
        self._link.start(sid, t0_ns, stream.header.frame_id, stream.joint_names[0],
                         stream.times, stream.sample,
                         stream.phase_starts() if owner is not None else None)
        return stream

    def _freeze(self, stream, lead_ns):
        """Stream.freeze_sink: the publisher picks the stop instant lead_ns ahead."""
        return None if stream.progress is None else self._link.freeze(stream.sid, lead_ns)

    def _replace_tail(self, stream, first, times, sample, starts):
        """Stream.tail_sink: the publisher takes the stop; return (first, held, late, took)."""
        if stream.progress is None:
            return None
        return self._link.replace_tail(stream.sid, first, times, sample,
                                       starts if stream.owner is not None else None)

    def idle(self):
        """Stop publishing (nothing left to stream, or the node shuts down)."""
        stream = self.stream
        if stream is None or stream.progress is None:
            return
        try:
            published = self._link.halt()
        except (PublisherGone, OSError):
            published = None
        stream.settle(stream.next_index if published is None else published)

    def _on_event(self, event):
        with guarded(self._on_error, 'setpoint publisher event'), self._lock:
            stream = self.stream
            if stream is None or stream.sid != event[1]:
                return
            if event[0] == 'phase':
                if stream.owner is not None and self.on_phase is not None:
                    self.on_phase(stream, event[2])
            elif event[0] == 'end':
                self._ended(stream, *event[2:])

    def _ended(self, stream, published, lateness, held, in_publish):
        stream.settle(published)
        median, p99, worst = (x * 1e3 for x in lateness)
        waited = (f'; {held[0]} held for the stop, up to {held[1] * 1e3:.1f} ms late'
                  if held[0] else '')
        self._node.get_logger().info(
            f'stream finished: {len(stream.times)} setpoints, {stream.times[-1]:.3f} s; '
            f'publication lateness median {median:.3f}, p99 {p99:.3f}, max {worst:.3f} ms '
            f'(longest publish() {in_publish * 1e3:.3f} ms)' + waited)
        if self.on_end is not None:
            self.on_end(stream)

    def _on_gone(self, status):
        self._node.get_logger().error(
            f'the setpoint publisher process ended (exit status {status}): no more setpoints')
