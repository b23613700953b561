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
A stream's setpoint messages as serialised bytes, built many at once from a template.

Why: building one setpoint message (pickplace_ros.messages, one point)
and serialising it took ~0.5 ms of CPU here at every period: half a core
at 1 kHz, under SCHED_FIFO, where every real-time thread of the machine
shares the kernel's real-time budget (95 % of each CPU), and the first
setpoint of a stream was built at its deadline, ~1 ms late.
Every setpoint of a stream is a one-point
MultiDOFJointTrajectory with the same header and joint name, so,
serialised, every one has the same layout: the messages differ only in the
bytes of their 19 doubles and of time_from_start.  The template is one
such message serialised by the middleware (serialize_message) with a
marker value in each of those fields; a block of messages is the template
repeated with every sample's values written where the markers were
(numpy: ~3 us a message in blocks of 64).  The bytes are serialize_message's for the
same message but for the padding between fields, which the serializer
leaves as it finds it (it differs between two calls too): the template is
checked once, on sample values of its own, by deserialising its message,
and refused (ValueError) if it differs from the one built.
"""

import numpy as np
from pickplace_ros import messages
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory

#: The fields of a PoseSample in a setpoint, with their number of columns.
FIELDS = (('position', 3), ('orientation', 4), ('linear_velocity', 3),
          ('linear_acceleration', 3), ('angular_velocity', 3), ('angular_acceleration', 3))
#: Marker values of time_from_start (sec, nanosec), unlikely elsewhere in the bytes.
MARK_SEC, MARK_NANOSEC = 1234567, 765432109


def _marker_sample(fields, base):
    """Return {field: (1, n) array} of distinct doubles from base on, for the FIELDS."""
    values, start = {}, 0
    for name, width in fields:
        values[name] = base + 0.123456789012345 * (1 + np.arange(start, start + width))[None]
        start += width
    return values


class _Sample:
    """The attributes messages.pose_trajectory_points reads, from a dict of arrays."""

    def __init__(self, values):
        self.__dict__.update(values)


def _message(header, joint_names, seconds, values):
    """Return the setpoint message of one sample at seconds (values: (1, n) each)."""
    point = messages.pose_trajectory_points(np.array([seconds]), _Sample(values))[0]
    return messages.setpoint_message(header, joint_names, point)


def _find(buffer, pattern):
    """Return the one offset of pattern (bytes) in buffer; ValueError if not exactly one."""
    first = buffer.find(pattern)
    if first < 0 or buffer.find(pattern, first + 1) >= 0:
        raise ValueError('setpoint template: a marker is not found exactly once')
    return first


class SetpointWire:
    """
    The serialised setpoints of one stream: header and joint_names (one name) fixed.

    block(times, sample) returns their bytes, one row a message.
    """

    def __init__(self, header, joint_names):
        markers = _marker_sample(FIELDS, 1.0)
        marked = serialize_message(
            _message(header, joint_names, MARK_SEC + MARK_NANOSEC * 1e-9, markers))
        self._template = np.frombuffer(marked, dtype=np.uint8)
        #: (field, column, byte offset) of every double.
        self._slots = []
        for name, values in markers.items():
            for column, value in enumerate(values[0]):
                self._slots.append((name, column, _find(marked, value.tobytes())))
        self._sec = _find(marked, np.int32(MARK_SEC).tobytes())
        self._nanosec = _find(marked, np.uint32(MARK_NANOSEC).tobytes())
        probe = _marker_sample(FIELDS, -3.5)
        got = deserialize_message(self.block(np.array([2.75]), _Sample(probe))[0],
                                  MultiDOFJointTrajectory)
        if got != _message(header, joint_names, 2.75, probe):
            raise ValueError('setpoint template: its messages differ from the ones built')

    def block(self, times, sample):
        """
        Return [bytes] of K messages: the serialised setpoint of each sample.

        times: (K,) s (time_from_start); sample: the PoseSample fields of
        FIELDS as attributes, (K, n) each.
        """
        return list(map(bytes, self.rows(times, sample)))

    def rows(self, times, sample):
        """Return (K, L) uint8: block's messages, one per row."""
        count = len(times)
        out = np.tile(self._template, (count, 1))
        for name, column, at in self._slots:
            # The host's byte order, as the markers were found in: another one finds none.
            column_values = np.ascontiguousarray(getattr(sample, name)[:, column], dtype=float)
            out[:, at:at + 8] = column_values.view(np.uint8).reshape(count, 8)
        sec, nanosec = messages.duration_parts(times)
        out[:, self._sec:self._sec + 4] = sec.astype(np.int32).view(np.uint8).reshape(count, 4)
        out[:, self._nanosec:self._nanosec + 4] = nanosec.astype(np.uint32).view(
            np.uint8).reshape(count, 4)
        return out


class OneByOne:
    """The setpoints of a stream built and serialised one message at a time (no template)."""

    def __init__(self, header, joint_names):
        self._header, self._joint_names = header, joint_names

    def block(self, times, sample):
        """Return [bytes] of the first sample's message only (see SetpointWire.block)."""
        first = {name: getattr(sample, name)[:1] for name, _ in FIELDS}
        return [serialize_message(_message(self._header, self._joint_names, times[0], first))]


def stream_wire(header, joint_names):
    """Return the SetpointWire of a stream's messages, or OneByOne where it is refused."""
    try:
        return SetpointWire(header, joint_names)
    except ValueError:
        return OneByOne(header, joint_names)
