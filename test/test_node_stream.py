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
Executed plans: the ~/setpoints stream of a real node process, seen by a real subscriber.

Each test waits for its own stream to end, so the module's one node process
is idle between tests.
"""

import os
import re
import signal
import time

import numpy as np
from pickplace_ros import messages
from pickplace_ros.client import make_request
from pickplace_ros.client import NodeProcess
from pickplace_ros.setpoint_process import lateness_summary
from pickplace_ros.setpoint_process import PacedStream
from pickplace_ros.stop_lead import LEAD_MAX, MARGIN, PRIOR_COST, StopLead, urgent
import pytest
from streamcheck import check_sequence
from streamcheck import receive_all

#: About 0.6 s of motion.
SHORT = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.1, 0.05]])
SHORT_RADII = [0.0, 0.03, 0.0]
#: About 1.6 s of motion: long enough to act on mid-stream.
LONG = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0], [0.6, 0.6, 0.0]])
LONG_RADII = [0.0, 0.1, 0.0]
#: About 3.4 s of motion: a stop asked at 0.6 s comes to rest well before the end (it
#: brakes a lead later: the node's stop computation time, at most stop_lead.LEAD_MAX).
STOPPABLE = np.array([[0.0, 0.0, 0.0], [1.5, 0.0, 0.0], [1.5, 1.5, 0.0]])


def execute(client, recorder, positions, radii, timeout=None):
    """Execute a plan and record its whole stream; return (response, recorded arrays, msgs)."""
    response = client.plan(make_request(positions, radii, execute=True))
    assert response.success, response.message
    recorded = receive_all(recorder, response, timeout)
    msgs, _ = recorder.snapshot()
    return response, recorded, msgs


def check_stream(recorded, msgs, response, rate, place):
    """Check a whole recorded stream against the response that started it."""
    traj = response.trajectory
    want = messages.trajectory_to_arrays(traj)
    assert len(recorded['t']) == len(traj.points)
    stamp = messages.duration_from_msg(traj.header.stamp)
    assert stamp > 0.0, 'an executed plan carries its start time'
    k = check_sequence(recorded, rate, stamp)
    assert k[0] == 0
    assert recorded['t'][-1] == pytest.approx(response.motion_time, abs=1e-9)
    assert set(recorded['frame_id']) == {traj.header.frame_id}
    assert all(list(m.joint_names) == list(traj.joint_names) for m in msgs)
    assert all(len(m.points) == 1 for m in msgs)
    for key in ('t', 'position', 'velocity', 'acceleration', 'orientation'):
        np.testing.assert_array_equal(recorded[key], want[key])
    np.testing.assert_allclose(recorded['position'][-1], place, rtol=0, atol=1e-12)


def test_execute_streams_every_setpoint(client, recorder):
    """An executed plan arrives whole, in order, on time, equal to the response's samples."""
    wall = time.time()
    response, recorded, msgs = execute(client, recorder, SHORT, SHORT_RADII)
    check_stream(recorded, msgs, response, 100.0, SHORT[-1])
    assert abs(messages.duration_from_msg(response.trajectory.header.stamp) - wall) < 1.0
    # Streamed in real time, not in a burst.
    span = recorded['arrival'][-1] - recorded['arrival'][0]
    assert response.motion_time - 0.05 <= span <= response.motion_time + 0.5


def test_stream_at_500_hz(client, recorder):
    """At update_rate 500 the stream still carries every k once, in order."""
    assert client.set_parameters({'update_rate': 500.0})['update_rate'].successful
    try:
        response, recorded, msgs = execute(client, recorder, SHORT, SHORT_RADII)
    finally:
        client.set_parameters({'update_rate': 100.0})
    check_stream(recorded, msgs, response, 500.0, SHORT[-1])


def test_busy_while_streaming(client, recorder):
    """A second execute is refused until the stream ends; plan-only calls are served."""
    first = client.plan(make_request(LONG, LONG_RADII, execute=True))
    assert first.success, first.message
    second = client.plan(make_request(SHORT, SHORT_RADII, execute=True))
    assert not second.success
    assert 'busy until' in second.message
    plan_only = client.plan(make_request(SHORT, SHORT_RADII))
    assert plan_only.success, plan_only.message
    assert len(plan_only.trajectory.points) > 0
    count = len(first.trajectory.points)
    assert recorder.wait_for_count(count, first.motion_time + 10.0)
    recorder.wait_until_quiet(0.2)
    msgs, _ = recorder.snapshot()
    check_stream(recorder.arrays(), msgs, first, 100.0, LONG[-1])
    # Once the stream is over, execute is accepted again.
    recorder.clear()
    response, recorded, msgs = execute(client, recorder, SHORT, SHORT_RADII)
    check_stream(recorded, msgs, response, 100.0, SHORT[-1])


def test_parameter_change_does_not_touch_the_stream(client, recorder):
    """Changing limits and rate mid-stream leaves the running stream as planned."""
    first = client.plan(make_request(LONG, LONG_RADII, execute=True))
    assert first.success, first.message
    try:
        time.sleep(0.3)
        results = client.set_parameters({'update_rate': 250.0,
                                         'max_velocity': [0.3, 0.3, 0.3, 1.0, 1.0, 1.0]})
        assert all(r.successful for r in results.values())
        assert recorder.wait_for_count(len(first.trajectory.points), first.motion_time + 10.0)
        recorder.wait_until_quiet(0.2)
        msgs, _ = recorder.snapshot()
        check_stream(recorder.arrays(), msgs, first, 100.0, LONG[-1])
        # The next plan does use the new values.
        after = client.plan(make_request(LONG, LONG_RADII))
        assert after.success
        assert after.motion_time > first.motion_time
        t = messages.trajectory_to_arrays(after.trajectory)['t']
        np.testing.assert_allclose(t[1], 1 / 250.0, atol=1e-9)
    finally:
        client.set_parameters({'update_rate': 100.0,
                               'max_velocity': [1.0, 1.0, 1.0, 1.5, 1.5, 1.5]})


def test_late_subscriber_gets_only_the_rest(client, recorder):
    """A subscriber that joins mid-stream receives the remaining setpoints, none earlier."""
    first = client.plan(make_request(LONG, LONG_RADII, execute=True))
    assert first.success, first.message
    time.sleep(0.5)
    late = client.record_setpoints()
    try:
        count = len(first.trajectory.points)
        assert recorder.wait_for_count(count, first.motion_time + 10.0)
        recorder.wait_until_quiet(0.2)
        late.wait_until_quiet(0.2)
        everything = recorder.arrays()
        rest = late.arrays()
        stamp = messages.duration_from_msg(first.trajectory.header.stamp)
        k = check_sequence(rest, 100.0, stamp)
        assert k[0] >= 20, 'a volatile stream gives a late joiner nothing from before'
        tail = len(everything['t']) - len(rest['t'])
        np.testing.assert_array_equal(rest['position'], everything['position'][tail:])
    finally:
        late.close()


def test_stop_when_idle(client):
    """Stop with nothing streaming is refused."""
    response = client.stop()
    assert not response.success
    assert 'nothing is streaming' in response.message


def test_stop_mid_stream(client, recorder, limits):
    """Stop brings the stream to rest early, along the planned path, within the limits."""
    first = client.plan(make_request(STOPPABLE, LONG_RADII, execute=True))
    assert first.success, first.message
    time.sleep(0.6)
    stopped = client.stop()
    assert stopped.success, stopped.message
    recorder.wait_until_quiet(0.5, timeout=first.motion_time + 10.0)
    recorded = recorder.arrays()
    stamp = messages.duration_from_msg(first.trajectory.header.stamp)
    k = check_sequence(recorded, 100.0, stamp)
    assert k[0] == 0
    assert recorded['t'][-1] < first.motion_time - 0.05
    want = messages.trajectory_to_arrays(first.trajectory)
    # Nothing already published is changed, and the rest stays on the planned path.
    before = recorded['t'] < 0.5
    np.testing.assert_array_equal(recorded['position'][before], want['position'][:before.sum()])
    vmax, amax, jmax = limits
    t = recorded['t']
    assert np.all(np.abs(recorded['velocity']) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(recorded['acceleration']) <= amax * (1 + 1e-9))
    jerk = np.diff(recorded['acceleration'], axis=0) / np.diff(t)[:, None]
    assert np.all(np.abs(jerk) <= jmax * (1 + 1e-6))
    dense = want['position']
    gaps = [np.min(np.linalg.norm(dense - p, axis=1)) for p in recorded['position']]
    step = np.max(np.linalg.norm(np.diff(dense, axis=0), axis=1))
    assert max(gaps) <= step, 'the stop follows the planned path'
    assert not client.stop().success


def test_stream_whole_while_a_large_answer_is_built(client, recorder):
    """
    A plan-only call of 1,000 waypoints mid-stream leaves the stream whole and unchanged.

    The node converts that answer holding its interpreter lock; the setpoints come from the
    publisher process all the same: every k once, in order, equal to the executed response.
    """
    first = client.plan(make_request(LONG, LONG_RADII, execute=True))
    assert first.success, first.message
    steps = np.random.default_rng(5).normal(size=(999, 3))
    steps *= (0.003 / np.linalg.norm(steps, axis=1))[:, None]
    large = client.plan(make_request(np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])),
                        timeout=120.0)
    assert large.success, large.message
    recorded = receive_all(recorder, first, timeout=first.motion_time + 120.0)
    msgs, _ = recorder.snapshot()
    check_stream(recorded, msgs, first, 100.0, LONG[-1])


# ------------------------------------------------------------------ the publisher process

def _publisher_pid(node, timeout=60.0):
    """Return the pid of a NodeProcess's setpoint publisher process, from the node's log."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = re.findall(r'setpoint publisher: process (\d+)', node.output()[1])
        if found:
            return int(found[0])
        time.sleep(0.1)
    raise AssertionError(f'no publisher process in the log: {node.output()[1][-2000:]}')


def _ends(pid, timeout=30.0):
    """Return True if process pid ends (or is a zombie) within timeout s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with open(f'/proc/{pid}/stat') as stat:
                if stat.read().rsplit(')', 1)[1].split()[0] == 'Z':
                    return True
        except FileNotFoundError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGKILL])
def test_publisher_process_ends_with_the_node(ros_domain_id, sig):
    """The publisher ends when the node does: by SIGINT (cleanly) or killed (end of file)."""
    # A name of its own: the module's node keeps serving the other tests meanwhile.
    with NodeProcess(ros_domain_id, ['-r', '__node:=pickplace_planner_ends']) as other:
        pid = _publisher_pid(other)
        assert not _ends(pid, timeout=0.5), 'the publisher runs with the node'
        status = other.stop(sig, timeout=30.0)
        assert _ends(pid), f'publisher process {pid} outlived the node'
    assert status == (0 if sig == signal.SIGINT else -signal.SIGKILL)
    if sig == signal.SIGINT:
        assert 'Traceback' not in ''.join(other.output())


#: The fields of a PoseSample, as publisher_link.plain hands them over.
FIELDS = ('position', 'linear_velocity', 'linear_acceleration', 'orientation',
          'angular_velocity', 'angular_acceleration')


def plain_sample(count, position=0.0):
    """Return (FIELDS, arrays) of count samples at rest at position (m, each axis; or (count,))."""
    values = [np.zeros((count, 3)) for _ in FIELDS]
    values[0] += np.reshape(position, (-1, 1))
    values[3] = np.tile([0.0, 0.0, 0.0, 1.0], (count, 1))
    return FIELDS, tuple(values)


def test_paced_stream_leads_the_stop_and_splices_it_in_time():
    """A stop led by 250 ms: the plan goes out to its instant, the tail follows without a hold."""
    times = np.arange(10) / 10.0
    stream = PacedStream(1, 10**9, 'world', 'end_effector', times,
                         plain_sample(10, np.arange(10.0)), np.ones(10, dtype=bool))
    assert stream.due_of(3) == 10**9 + 300_000_000
    stream.next = 5
    planned = {k: stream.message(k) for k in (5, 6, 7)}
    # Asked at 0.43 s: the first sample due 0.25 s or more later is 7 (at 0.7 s).
    assert stream.freeze(250_000_000, 10**9 + 430_000_000) == 7
    assert stream.freeze(0, 10**9 + 430_000_000) is None  # one stop held at a time
    assert stream.next_due_ns() == 10**9 + 500_000_000
    stream.next = 6
    tail = plain_sample(2, position=-1.0)
    assert stream.take_tail(7, times[7:9], tail, None) is None  # not this freeze's
    taken = stream.take_tail(8, np.array([0.8, 0.85]), tail, None, 10**9 + 650_000_000)
    assert taken == (8, 0, 0.0, pytest.approx(0.22))  # in time: nothing held
    assert stream.count == 10 and stream.held is None and not stream.waited.any()
    # Samples 6 and 7 are still the plan's, on time; the tail follows.
    for k in (6, 7):
        assert stream.message(k) == planned[k] and stream.due_of(k) == 10**9 + k * 100_000_000
        assert stream.phase_starts(k)
    assert not stream.phase_starts(8)
    assert stream.due_of(9) == 10**9 + 850_000_000
    np.testing.assert_array_equal(stream.sample.position[:, 0], [6, 7, -1, -1])
    stream.next = 8
    assert stream.next_due_ns() == 10**9 + 800_000_000


def test_paced_stream_holds_when_the_stop_is_late():
    """A tail that comes after the next sample was due: that sample waited, reported apart."""
    times = np.arange(10) / 10.0
    stream = PacedStream(1, 10**9, 'world', 'end_effector', times, plain_sample(10), None)
    stream.next = 5
    assert stream.freeze(0, 10**9 + 450_000_000) == 5  # no lead: the next sample
    assert stream.next_due_ns() == 10**9 + 500_000_000  # the stop instant: on time
    stream.next = 6
    assert stream.next_due_ns() is None  # past it: held, however long the stop takes
    tail = plain_sample(2, position=-1.0)
    taken = stream.take_tail(6, np.array([0.6, 0.65]), tail, None, 10**9 + 620_000_000)
    assert taken == (6, 1, pytest.approx(0.02), pytest.approx(0.17))
    assert stream.count == 8 and stream.pending and stream.held is None
    # Sample 6 waited for the tail (due before it came): its lateness is reported apart.
    np.testing.assert_array_equal(stream.waited, [False] * 6 + [True, False])
    stream.lateness[:] = [1, 1, 1, 1, 1, 1, 90_000_000, 2]
    paced, held = lateness_summary(stream.lateness, stream.waited)
    assert paced[2] == 2e-9 and held == (1, pytest.approx(0.09))
    assert stream.due_of(7) == 10**9 + 650_000_000
    assert stream.next_due_ns() == 10**9 + 600_000_000
    np.testing.assert_array_equal(stream.sample.position, np.full((2, 3), -1.0))
    assert len(stream.lateness) == 8


def test_paced_stream_freezes_only_before_its_end():
    """An empty tail ends the stream at the instant; an instant at the last sample is none."""
    times = np.arange(10) / 10.0
    stream = PacedStream(1, 10**9, 'world', 'end_effector', times, plain_sample(10, 2.0),
                         np.ones(10, dtype=bool))
    stream.next = 3
    assert stream.freeze(0, 0) == 3
    before = stream.message(3)
    assert stream.take_tail(4, np.zeros(0), plain_sample(0), None)[:2] == (4, 0)
    assert stream.pending and stream.count == 4
    assert stream.next_due_ns() == 10**9 + 300_000_000 and stream.phase_starts(3)
    assert stream.message(3) == before
    stream.next = 4
    assert not stream.pending
    # The instant would be the last sample, or past the end: the stream rests there itself.
    other = PacedStream(2, 0, 'world', 'end_effector', times, plain_sample(10), None)
    other.next = 9
    assert other.freeze() is None
    other.next = 2
    assert other.freeze(850_000_000, 0) is None and other.held is None
    assert other.freeze(750_000_000, 0) == 8


def test_stop_lead_follows_the_measured_costs():
    """The lead: the prior until five stops are measured, then their p99 by rank, bounded."""
    lead = StopLead(window=100)
    assert lead.seconds() == pytest.approx(1.25 * PRIOR_COST + MARGIN)
    for _ in range(4):
        lead.record(0.01)
    assert lead.cost() == PRIOR_COST  # four measured: the prior still counts
    lead.record(0.01)
    assert lead.cost() == pytest.approx(0.01)
    assert lead.seconds() == pytest.approx(1.25 * 0.01 + MARGIN)
    # One slow stop does not set the lead of the next ones (on 69933de, an interpolated p99,
    # 0.77 s among 95 stops of 0.05-0.2 s led the next 100 by ~1 s); a second one does.
    lead.record(0.77)
    assert lead.cost() == pytest.approx(0.01)
    for cost in np.linspace(0.05, 0.2, 94):
        lead.record(cost)
    assert lead.cost() == pytest.approx(0.2)
    lead.record(0.4)
    assert lead.cost() == pytest.approx(0.4)
    lead.record(5.0)
    lead.record(5.0)
    assert lead.seconds() == LEAD_MAX
    for _ in range(100):  # the window forgets them
        lead.record(0.05)
    assert lead.seconds() == pytest.approx(1.25 * 0.05 + MARGIN)


def test_urgent_restores_the_thread_policy():
    """The stop's computation runs under SCHED_RR where allowed; the thread is as before after."""
    before = os.sched_getscheduler(0), os.sched_getparam(0).sched_priority
    with urgent():
        during = os.sched_getscheduler(0)
    assert during in (os.SCHED_RR, before[0])
    assert (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority) == before
