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
The ~/execute_path action and the motion queue, through a real rclpy ActionClient.

The client (PlannerClient, in this test process) and the node (its own
process) meet over DDS.  Checked on what arrives: results, feedback and
the ~/setpoints stream (finite differences for the limits, nanosecond
times across goals).  Queued goals start one period after the previous
goal's last setpoint, at the pose where it came to rest.
"""

import subprocess
import sys
import time

from action_msgs.msg import GoalStatus
import numpy as np
from pickplace_ros import messages
from pickplace_ros.client import make_goal
from pickplace_ros.client import make_request
from pickplace_ros.planner import Limits, plan_poses
from pickplace_ros.streaming import phases
import pytest
from streamcheck import check_increasing
from streamcheck import check_publication_gaps
from streamcheck import check_sequence
from streamcheck import check_taylor
from streamcheck import parse_stop_answer

#: About 1.6 s: out along x, blend, along y.
LONG = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0], [0.6, 0.6, 0.0]])
RADII = [0.0, 0.1, 0.0]
#: LONG backwards: starts where LONG ends.
BACK = LONG[::-1].copy()
#: About 4 s, at cruise from 0.3 s to about 2.8 s: a cancel brakes a lead later (the node's
#: stop computation time, at most stop_lead.LEAD_MAX), still at cruise.
CRUISE = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 0.6, 0.0]])
RATE = 100.0
PERIOD_NS = 10_000_000


def run_goal(client, positions=LONG, radii=RADII, **kwargs):
    """Send a goal; assert it is accepted; return its GoalRun."""
    run = client.send_goal(make_goal(positions, radii, **kwargs))
    assert run.accepted
    return run


def wait_for_feedback(run, t_min, timeout=10.0):
    """Wait until feedback with time_from_start >= t_min s arrived."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        feedback, _ = run.feedback_snapshot()
        if feedback and feedback[-1].time_from_start >= t_min:
            return
        time.sleep(0.01)
    raise TimeoutError(f'no feedback past {t_min} s')


def streams(recorder):
    """Return the recorded setpoints split by stream: a list of (stamp ns, t ns (K,), arrays)."""
    recorder.wait_until_quiet(0.3)
    msgs, _ = recorder.snapshot()
    out = []
    for stamp in sorted({m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs}):
        mine = [m for m in msgs
                if m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == stamp]
        t_ns = np.array([m.points[0].time_from_start.sec * 10**9
                         + m.points[0].time_from_start.nanosec for m in mine])
        out.append((stamp, t_ns, messages.setpoints_to_arrays(mine)))
    return out


def pose_xyz(pose):
    return [pose.position.x, pose.position.y, pose.position.z]


@pytest.fixture(scope='module')
def node_limits(client):
    """Return the node's 6-axis Limits."""
    values = client.get_parameters(['max_velocity', 'max_acceleration', 'max_jerk'])
    return Limits(values['max_velocity'], values['max_acceleration'], values['max_jerk'])


def test_result_and_feedback(client, recorder, node_limits):
    """A goal moves as planned; its result and feedback describe the motion it made."""
    reference = client.plan(make_request(LONG, RADII))
    run = run_goal(client)
    status, result = run.result(reference.motion_time + 10.0)
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    assert result.success and result.message and not result.stopped_early
    assert result.motion_time == reference.motion_time
    assert result.executed_time == pytest.approx(reference.motion_time, abs=1e-9)
    np.testing.assert_array_equal(pose_xyz(result.final_pose), LONG[-1])
    assert result.final_pose.orientation.w == 1.0

    ((_, _, streamed),) = streams(recorder)
    want = messages.trajectory_to_arrays(reference.trajectory)
    for key in ('t', 'position', 'velocity'):
        np.testing.assert_array_equal(streamed[key], want[key])

    feedback, _ = run.feedback_snapshot()
    t = np.array([f.time_from_start for f in feedback])
    assert np.all(np.diff(t) >= 0.0)
    # At least 10 Hz on average (the node sends 20 Hz and one per phase change).
    assert len(feedback) >= 10 * result.executed_time
    gaps = np.diff(t)
    print(f'action: {len(feedback)} feedback messages over {result.executed_time:.3f} s, '
          f'largest gap {gaps.max():.3f} s of motion')
    for f in feedback:
        # Each describes one streamed setpoint exactly.
        (i,) = np.flatnonzero(np.abs(streamed['t'] - f.time_from_start) <= 1e-9)
        np.testing.assert_array_equal(pose_xyz(f.pose), streamed['position'][i])
        np.testing.assert_array_equal([f.twist.linear.x, f.twist.linear.y, f.twist.linear.z],
                                      streamed['velocity'][i])
        assert f.time_remaining == pytest.approx(result.motion_time - f.time_from_start,
                                                 abs=1e-12)
        assert f.fraction_done == pytest.approx(f.time_from_start / result.motion_time)
    # One on every phase change: where the plan enters a segment or a blend.
    plan = plan_poses(LONG, np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)), RADII, [0.2] * 3,
                      node_limits, mode='fast')
    phase, pose = phases(plan, want['t'])
    starts = [0] + [k for k in range(1, len(phase))
                    if (phase[k], pose[k]) != (phase[k - 1], pose[k - 1])]
    sent = {(round(f.time_from_start * 1e9), f.phase, f.waypoint_index) for f in feedback}
    for k in starts:
        assert (round(want['t'][k] * 1e9), phase[k], pose[k]) in sent, (k, phase[k], pose[k])
    expected = [('segment', 0), ('blend', 1), ('segment', 1)]
    assert [(phase[k], pose[k]) for k in starts] == expected


def test_cancel_mid_motion(client, recorder, limits):
    """Cancel brings the goal to rest along its path within the limits; result canceled."""
    run = run_goal(client, CRUISE)
    wait_for_feedback(run, 0.4)
    response = run.cancel()
    assert response.return_code == 0 and len(response.goals_canceling) == 1
    status, result = run.result()
    assert status == GoalStatus.STATUS_CANCELED, result.message
    assert not result.success and result.stopped_early
    ((_, _, streamed),) = streams(recorder)
    k = check_sequence(streamed, RATE, streamed['stamp'][0])
    assert k[0] == 0
    t, p, v, a = (streamed[key] for key in ('t', 'position', 'velocity', 'acceleration'))
    assert result.executed_time == pytest.approx(t[-1], abs=1e-9)
    assert t[-1] < result.motion_time - 0.05
    np.testing.assert_array_equal(pose_xyz(result.final_pose), p[-1])
    check_taylor(t, p, v, a, *limits)
    feedback, _ = run.feedback_snapshot()
    assert 'stopping' in {f.phase for f in feedback}
    assert all(f.time_from_start <= t[-1] for f in feedback)
    # The result says where and when it rests, and the plan streams on to the stop's instant
    # (a lead after the cancel) without a gap, on the publication stamps.
    answer = parse_stop_answer(result.message)
    assert result.message.startswith('canceled: brought to rest along the path; stopping')
    assert abs(answer.rest_time - t[-1]) <= 0.5e-3 + 1e-9 and answer.count == len(t)
    np.testing.assert_allclose(p[-1], answer.rest, rtol=0, atol=0.5e-4 + 1e-12)
    assert answer.t_stop >= answer.asked + answer.lead - 1.5e-3, result.message
    before = int(np.searchsorted(t, answer.asked))  # setpoints out when it was asked
    _, misses = check_publication_gaps(recorder.arrays(), [answer], before, RATE)
    assert not misses, misses


def test_three_goals_back_to_back(client, recorder):
    """Three goals sent at once run one after the other, one period apart, without a gap."""
    runs = [run_goal(client, path) for path in (LONG, BACK, LONG)]
    busy = client.plan(make_request(LONG, RADII, execute=True))
    assert not busy.success and 'busy until' in busy.message
    results = [run.result(20.0) for run in runs]
    for status, result in results:
        assert status == GoalStatus.STATUS_SUCCEEDED, result.message
        assert result.executed_time == pytest.approx(result.motion_time, abs=1e-9)
    parts = streams(recorder)
    assert len(parts) == 3
    absolute = np.concatenate([stamp + t_ns for stamp, t_ns, _ in parts])
    check_increasing(absolute, 'setpoint times across goals')
    for (stamp_a, t_a, arr_a), (stamp_b, t_b, arr_b) in zip(parts[:-1], parts[1:]):
        # Exactly one period (in whole ns) from one goal's last setpoint to the next's first.
        assert stamp_b + t_b[0] - (stamp_a + t_a[-1]) == PERIOD_NS
        np.testing.assert_array_equal(arr_b['position'][0], arr_a['position'][-1])
        assert not np.any(arr_b['velocity'][0]) and not np.any(arr_a['velocity'][-1])
    for (_, _, arr), (_, result) in zip(parts, results):
        assert arr['t'][-1] == pytest.approx(result.motion_time, abs=1e-9)


def test_mismatched_queued_goal_is_aborted(client, recorder):
    """A queued goal that does not start where the motion came to rest is aborted, naming both."""
    first = run_goal(client)
    elsewhere = run_goal(client, LONG + [0.0, 0.0, 0.1])
    after = run_goal(client, BACK)
    assert first.result(20.0)[0] == GoalStatus.STATUS_SUCCEEDED
    status, result = elsewhere.result(20.0)
    assert status == GoalStatus.STATUS_ABORTED and not result.success
    for text in ('position (0, 0, 0.1) m', 'position (0.6, 0.6, 0) m', '0.854 m'):
        assert text in result.message, (text, result.message)
    assert result.executed_time == 0.0
    assert after.result(20.0)[0] == GoalStatus.STATUS_SUCCEEDED
    (stamp_a, t_a, _), (stamp_b, t_b, _) = streams(recorder)
    assert stamp_b + t_b[0] - (stamp_a + t_a[-1]) == PERIOD_NS


def test_goal_accepted_behind_a_motion_that_ends_while_it_plans_is_checked(client, recorder):
    """
    A goal accepted while a motion runs, planned after that motion ended, is checked too.

    The first motion (LONG, 1.6 s) ends while the second goal (5,000 waypoints, elsewhere:
    seconds to plan and sample) is planned: before, it started at once, wherever the first
    came to rest.
    """
    first = run_goal(client)
    angle = np.arange(5000) * 0.002 / 0.3
    far = np.column_stack([0.3 * np.cos(angle), 0.3 * np.sin(angle), np.zeros(5000)])
    late = run_goal(client, far + [0.0, 0.0, 0.2], ())
    assert first.result(20.0)[0] == GoalStatus.STATUS_SUCCEEDED
    status, result = late.result(120.0)
    assert status == GoalStatus.STATUS_ABORTED and not result.success, result.message
    assert 'is not where the previous motion came to rest' in result.message, result.message
    assert 'position (0.6, 0.6, 0) m' in result.message and result.executed_time == 0.0
    assert len(streams(recorder)) == 1


def test_full_queue_rejects_and_queued_goal_cancels(client, recorder):
    """Over max_queued_goals a goal is rejected; a cancelled queued goal never moves."""
    assert client.set_parameters({'max_queued_goals': 1})['max_queued_goals'].successful
    try:
        first = run_goal(client)
        queued = run_goal(client, BACK)
        rejected = client.send_goal(make_goal(BACK, RADII))
        assert not rejected.accepted
        response = queued.cancel()
        assert response.return_code == 0
        status, result = queued.result()
        assert status == GoalStatus.STATUS_CANCELED and 'queue' in result.message
        assert first.result(20.0)[0] == GoalStatus.STATUS_SUCCEEDED
        assert len(streams(recorder)) == 1, 'the cancelled goal streamed nothing'
    finally:
        assert client.set_parameters({'max_queued_goals': 8})['max_queued_goals'].successful


def test_cancelled_goal_then_next_aborted(client, recorder):
    """After a cancel the next goal runs only from the rest pose: here it is aborted, why said."""
    first = run_goal(client, CRUISE)
    following = run_goal(client, CRUISE[::-1].copy())
    wait_for_feedback(first, 0.4)
    assert first.cancel().return_code == 0
    status, result = first.result()
    assert status == GoalStatus.STATUS_CANCELED and result.stopped_early
    status, result = following.result()
    assert status == GoalStatus.STATUS_ABORTED
    assert 'not where the previous motion came to rest' in result.message
    rest = ', '.join(f'{x:.6g}' for x in pose_xyz(first.result()[1].final_pose))
    assert f'position ({rest}) m' in result.message
    assert len(streams(recorder)) == 1


def test_stop_service_stops_goals(client, recorder):
    """~/stop brings the running goal to rest (aborted, stopped early) and drops the queue."""
    first = run_goal(client, CRUISE)
    queued = run_goal(client, CRUISE[::-1].copy())
    wait_for_feedback(first, 0.4)
    stopped = client.stop()
    assert stopped.success and '1 queued goal(s) aborted' in stopped.message
    status, result = first.result()
    assert status == GoalStatus.STATUS_ABORTED and result.stopped_early
    assert '~/stop' in result.message
    status, result = queued.result()
    assert status == GoalStatus.STATUS_ABORTED and 'dropped' in result.message
    assert len(streams(recorder)) == 1


def test_invalid_goal_is_aborted_with_the_reason(client):
    run = run_goal(client, LONG * [1.0, np.nan, 1.0])
    status, result = run.result()
    assert status == GoalStatus.STATUS_ABORTED and not result.success
    assert 'pose 0: position.y' in result.message or 'pose 1: position.y' in result.message


CLIENT = """
import os, sys, time
import numpy as np
from pickplace_ros.client import PlannerClient, make_goal
client = PlannerClient(int(sys.argv[1]), name='leaving_client')
client.wait_for_planner(30.0)
run = client.send_goal(make_goal(np.array({path}), {radii}))
while not run.feedback_snapshot()[0]:
    time.sleep(0.01)
print('accepted', run.accepted, flush=True)
os._exit(0)  # gone mid-goal, without a word
"""


def test_client_disconnects_mid_goal(ros_domain_id, client, recorder, session):
    """A goal whose client vanishes runs to its end; the node serves the next goal."""
    reference = client.plan(make_request(LONG, RADII))
    script = CLIENT.format(path=LONG.tolist(), radii=RADII)
    done = subprocess.run([sys.executable, '-c', script, str(ros_domain_id)],
                          capture_output=True, text=True, timeout=60)
    assert 'accepted True' in done.stdout, done.stderr
    count = len(reference.trajectory.points)
    assert recorder.wait_for_count(count, reference.motion_time + 10.0)
    ((_, _, streamed),) = streams(recorder)
    np.testing.assert_array_equal(streamed['position'],
                                  messages.trajectory_to_arrays(reference.trajectory)['position'])
    assert session.process.alive()
    status, _ = run_goal(client, BACK).result(20.0)
    assert status == GoalStatus.STATUS_SUCCEEDED
