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
The setpoint publisher's messages, serialised from a stream's template (setpoint_wire).

Every message must read back as the one built and serialised by itself
(pickplace_ros.messages): the same fields, every double to the bit,
whatever the values (nan, infinities, -0.0, subnormals), the frame id and
the joint name as given, also after a stop's tail replaced the samples.
"""

import numpy as np
from pickplace_ros import messages
from pickplace_ros import setpoint_wire
from pickplace_ros.setpoint_process import arrays
from pickplace_ros.setpoint_process import PacedStream
from rclpy.serialization import deserialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory

#: The fields of a PoseSample as publisher_link.plain hands them over (jerks included).
FIELDS = ('position', 'orientation', 'linear_velocity', 'linear_acceleration',
          'angular_velocity', 'angular_acceleration', 'linear_jerk', 'angular_jerk')


def random_sample(count, seed):
    """Return (FIELDS, arrays) of count samples of random values, special ones among them."""
    rng = np.random.default_rng(seed)
    values = [rng.normal(size=(count, 4 if name == 'orientation' else 3)) * 10.0 ** rng.integers(
        -300, 300, size=(count, 1)) for name in FIELDS]
    values[0][1] = [np.nan, -0.0, np.inf]
    values[1][2] = [5e-324, -np.inf, 1.7976931348623157e308, -2.2e-308]
    values[5][3] = [0.0, -np.nan, 1e-310]
    return FIELDS, tuple(values)


def read_back(data):
    """Return (header frame id, joint names, {field: bytes}) of one serialised setpoint."""
    msg = deserialize_message(data, MultiDOFJointTrajectory)
    got = messages.trajectory_to_arrays(msg)
    return msg.header, list(msg.joint_names), {k: np.asarray(v).tobytes() for k, v in got.items()}


def one_by_one(header, joint_name, times, sample):
    """Return the serialised setpoints of every sample, each built and serialised by itself."""
    return [setpoint_wire.OneByOne(header, [joint_name]).block(times[k:k + 1], type(sample)(
        *(a[k:k + 1] for a in sample)))[0] for k in range(len(times))]


def test_template_messages_read_back_as_the_ones_built():
    header = messages.setpoint_header('wörld/frame_1', messages.time_from_ns(1797483080096183339))
    times = np.arange(600) / 500.0 + np.array([0.0, 1e-10, 1234.56789])[np.arange(600) % 3]
    sample = arrays(*random_sample(600, 7))
    wire = setpoint_wire.SetpointWire(header, ['end_effector'])
    built = wire.block(times, sample)
    wanted = one_by_one(header, 'end_effector', times, sample)
    assert [len(b) for b in built] == [len(w) for w in wanted]
    for got, want in zip(built, wanted):
        assert read_back(got) == read_back(want)


def test_a_stop_tail_replaces_the_built_messages():
    """After take_tail, the messages from the tail's first index on are the tail's."""
    times = np.arange(600) / 500.0
    stream = PacedStream(1, 10**9, 'world', 'tool', times, random_sample(600, 1), None)
    stream.next = 5
    planned = [stream.message(k) for k in range(5, 12)]
    assert stream.freeze(0, 10**9 + 9_000_000) == 5
    tail = random_sample(20, 2)
    stream.take_tail(6, times[6:26], tail, None, 10**9)
    assert stream.message(5) == planned[0]
    got = [read_back(stream.message(k))[2] for k in range(6, 26)]
    tail_messages = one_by_one(stream.header, 'tool', times[6:26], arrays(*tail))
    want = [read_back(m)[2] for m in tail_messages]
    assert got == want


def test_a_refused_template_falls_back_to_one_message_at_a_time(monkeypatch):
    header = messages.setpoint_header('world', messages.time_from_ns(10**9))
    times = np.arange(6) / 100.0
    sample = arrays(*random_sample(6, 3))
    templated = setpoint_wire.stream_wire(header, ['tool']).block(times, sample)

    def refuse(*args):
        raise ValueError('no template')

    monkeypatch.setattr(setpoint_wire, 'SetpointWire', refuse)
    wire = setpoint_wire.stream_wire(header, ['tool'])
    assert isinstance(wire, setpoint_wire.OneByOne)
    got = wire.block(times[4:], type(sample)(*(a[4:] for a in sample)))
    assert len(got) == 1 and read_back(got[0]) == read_back(templated[4])
