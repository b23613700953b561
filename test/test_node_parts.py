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
The node's pure logic, in-process and fast: parameter checks, request parsing, the stream.

No node and no DDS here (the real node is tested through its process in the
other test_node_* modules); the messages and plans are real ones.
"""

import math

import numpy as np
from pickplace_interfaces.action import ExecutePath
from pickplace_ros.client import make_goal
from pickplace_ros.client import make_request
from pickplace_ros.motion import ABORTED, busy_message, CANCELED, Goal, GoalQueue, mismatch
from pickplace_ros.motion import outcome, stopping_message, SUCCEEDED
from pickplace_ros.parameters import check_parameter, check_set, Config, DECLARED_TYPES
from pickplace_ros.parameters import PARAMETERS, reported_descriptor
from pickplace_ros.planner import MODES
from pickplace_ros.requests import field_of, make_plan, MAX_SETPOINTS, parse_request
from pickplace_ros.requests import RequestError
from pickplace_ros.streaming import brake, lead_start_ns, next_start_ns, phases, pose_gap
from pickplace_ros.streaming import same_pose, seconds_to_ns
from pickplace_ros.streaming import Stream
import pytest
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.parameter import Parameter

PATH = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.3, 0.3, 0.1]])
RADII = [0.0, 0.05, 0.0]
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def defaults(**changes):
    """Return the Config of the declared defaults, with changes."""
    values = {name: check_parameter(name, spec.default, spec)[0]
              for name, spec in PARAMETERS.items()}
    values.update(changes)
    return Config(**values)


def planned(positions=PATH, radii=RADII, config=None, **kwargs):
    """Return the Plan of a request (through parse_request and make_plan)."""
    config = config or defaults()
    return make_plan(parse_request(make_request(positions, radii, **kwargs), config), config)


def reason(name, value):
    return check_parameter(name, value, PARAMETERS[name])[1]


# ------------------------------------------------------------------ parameters

@pytest.mark.parametrize('name, value, expected', [
    ('update_rate', 200, 200.0),
    ('update_rate', 1, 1.0),
    ('max_velocity', [1, 2, 3, 4, 5, 6], (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)),
    ('default_blend_angle', math.pi, math.pi),
    ('max_waypoints', 2, 2),
    ('max_queued_goals', 0, 0),
    ('max_queued_goals', 1000, 1000),
    ('joint_name', 'tool0', 'tool0'),
    ('frame_id', 'base_link', 'base_link'),
])
def test_accepted_values(name, value, expected):
    got, why = check_parameter(name, value, PARAMETERS[name])
    assert why is None and got == expected
    if PARAMETERS[name].kind.startswith('double'):
        assert all(isinstance(x, float) for x in np.atleast_1d(got).tolist())


@pytest.mark.parametrize('name, value, words', [
    ('update_rate', 'abc', ['update_rate', 'number']),
    ('update_rate', True, ['number']),
    ('update_rate', 0.5, ['range', 'Hz']),
    ('update_rate', math.inf, ['not finite']),
    ('max_velocity', [1.0] * 5, ['6 entries', 'got 5']),
    ('max_velocity', [1.0, 1.0, 0.0, 1.0, 1.0, 1.0], ['max_velocity[2]', '> 0']),
    ('max_velocity', [1.0, 'a', 1.0, 1.0, 1.0, 1.0], ['max_velocity[1]', 'not a number']),
    ('max_velocity', 'fast', ['array']),
    ('max_waypoints', 2.0, ['integer']),
    ('max_queued_goals', -1, ['max_queued_goals', 'range']),
    ('max_queued_goals', 1001, ['range']),
    ('blend_mode', 'FAST', ["'FAST'", ', '.join(MODES)]),
    ('frame_id', 5, ['string']),
    ('frame_id', '', ['frame_id', 'empty']),
    ('joint_name', '', ['empty']),
    ('blend_mode', 'x' * 1000, ['1000 characters']),
])
def test_rejected_values(name, value, words):
    why = reason(name, value)
    for word in words:
        assert word in why, (word, why)


def test_modes_are_the_planners():
    """The node offers exactly planner.MODES, whatever it holds."""
    assert PARAMETERS['blend_mode'].choices == MODES
    for mode in MODES:
        assert reason('blend_mode', mode) is None
        assert mode in PARAMETERS['blend_mode'].description


def test_check_set_is_all_or_none():
    good = Parameter('update_rate', Parameter.Type.DOUBLE, 50.0)
    bad = Parameter('frame_id', Parameter.Type.INTEGER, 5)
    assert check_set([good]) == ({'update_rate': 50.0}, None)
    changes, why = check_set([good, bad])
    assert changes is None and 'frame_id' in why
    changes, why = check_set([Parameter('max_jerk', Parameter.Type.NOT_SET)])
    assert changes is None and 'cannot be undeclared' in why
    assert check_set([Parameter('use_sim_time', Parameter.Type.BOOL, True)]) == ({}, None)


def test_reported_descriptor_keeps_the_declared_type():
    """Whatever rclpy writes into a reported descriptor, the next one has the declared type."""
    for name, spec in PARAMETERS.items():
        first = reported_descriptor(name, None)
        assert first.type == DECLARED_TYPES[spec.kind] and first.description
        first.type = ParameterType.PARAMETER_STRING if spec.kind != 'string' else 2
        assert reported_descriptor(name, None).type == DECLARED_TYPES[spec.kind]
    stored = ParameterDescriptor(name='use_sim_time', type=ParameterType.PARAMETER_BOOL)
    assert reported_descriptor('use_sim_time', stored) is stored


# ------------------------------------------------------------------ requests

@pytest.mark.parametrize('kwargs, words', [
    ({'positions': np.zeros((0, 3))}, ['no poses']),
    ({'positions': PATH[:1]}, ['1 pose', 'at least 2']),
    ({'blend_mode': 'fastest'}, ["'fastest'", ', '.join(MODES)]),
    ({'radii': [0.0, 0.1]}, ['blend_radii has 2 entries for 3 poses']),
    ({'blend_angles': [0.1] * 4}, ['blend_angles has 4 entries for 3 poses']),
    ({'pose_frame_ids': ['', 'map', '']}, ['pose 1', "'map'", "'world'"]),
])
def test_request_errors(kwargs, words):
    kwargs = {'positions': PATH, 'radii': RADII, **kwargs}
    request = make_request(kwargs.pop('positions'), kwargs.pop('radii'), **kwargs)
    with pytest.raises(RequestError) as err:
        parse_request(request, defaults())
    for word in words:
        assert word in str(err.value), (word, str(err.value))


def test_request_defaults_and_limits():
    config = defaults(blend_mode='stop', frame_id='table', max_waypoints=3)
    job = parse_request(make_request(PATH, (), frame_id=''), config)
    assert job.mode == 'stop' and job.frame_id == 'table'
    np.testing.assert_array_equal(job.blend_radii, [0.05] * 3)
    np.testing.assert_array_equal(job.blend_angles, [0.2] * 3)
    with pytest.raises(RequestError, match='4 poses, more than max_waypoints = 3'):
        parse_request(make_request(np.vstack([PATH, PATH[-1] + 1])), config)
    # A goal carries the same fields as a request.
    assert isinstance(make_goal(PATH), ExecutePath.Goal)
    goal_job = parse_request(make_goal(PATH, RADII), defaults())
    np.testing.assert_array_equal(goal_job.positions, PATH)


@pytest.mark.parametrize('change, words', [
    (('positions', (2, 1), math.nan), ['pose 2: position.y', 'nan']),
    (('positions', (0, 2), -math.inf), ['pose 0: position.z', '-inf']),
    (('positions', (1, 0), 1e12), ['pose 1: position.x', '1e+12']),
    (('radii', 1, -0.5), ['pose 1: blend_radii[1]', '-0.5', 'negative']),
    (('angles', 2, math.inf), ['pose 2: blend_angles[2]', 'inf']),
    (('orientation', 1, (0.0, 0.0, 0.0, 0.0)), ['pose 1: orientation', 'not a rotation']),
    (('orientation', 2, (math.nan, 0.0, 0.0, 1.0)), ['pose 2: orientation', 'not finite']),
])
def test_planner_errors_name_pose_and_field(change, words):
    """The core's PlanningError comes back naming the pose and the request field."""
    field, index, value = change
    fields = {'positions': PATH.copy(), 'radii': np.array(RADII),
              'angles': np.full(3, 0.1), 'orientation': np.tile(IDENTITY, (3, 1))}
    fields[field][index] = value
    config = defaults()
    job = parse_request(make_request(fields['positions'], fields['radii'],
                                     orientation=fields['orientation'],
                                     blend_angles=fields['angles']), config)
    with pytest.raises(RequestError) as err:
        make_plan(job, config)
    for word in words:
        assert word in str(err.value), (word, str(err.value))


def test_field_of_names_only_an_unambiguous_field():
    job = parse_request(make_request(PATH, [0.0, 0.3, 0.0]), defaults())
    assert field_of(job, 1, 0.3) == ''  # position.x and blend_radii[1] are both 0.3
    assert field_of(job, 2, 0.1) == 'position.z'
    assert field_of(job, 2, [0.0] * 4) == 'orientation (x, y, z, w)'


def test_too_many_setpoints():
    with pytest.raises(RequestError, match=f'more than the {MAX_SETPOINTS}'):
        planned(PATH * 3e3, config=defaults(update_rate=1000.0))


# ------------------------------------------------------------------ streaming

def test_due_arithmetic():
    """Sample k is due at t0 + k / rate (absolute deadlines), each exactly once."""
    plan = planned(config=defaults(update_rate=100.0))
    t0 = 5_000_000_000
    stream = Stream(plan, t0)
    assert stream.due(t0 - 1) == 0
    assert stream.due(t0) == 1
    for k in (1, 7, 50):
        at = t0 + seconds_to_ns(k / 100.0)
        assert stream.due(at - 1) == k and stream.due(at) == k + 1
    assert stream.due(stream.end_ns - 1) == len(plan.times) - 1
    assert stream.due(stream.end_ns) == len(plan.times)
    assert stream.due(stream.end_ns + 10**12) == len(plan.times)
    assert stream.stamp.sec == 5 and stream.stamp.nanosec == 0


@pytest.mark.parametrize('rate', [1.0, 3.0, 100.0, 1000.0])
def test_start_times(rate):
    """The lead is a whole number of periods; a following stream starts one period later."""
    start = lead_start_ns(10**9, rate, 500)
    periods = (start - 10**9) * 1e-9 * rate
    assert periods == pytest.approx(round(periods), abs=1e-6) and round(periods) >= 1
    assert next_start_ns(7 * 10**9, rate) == 7 * 10**9 + round(1e9 / rate)


def test_phases_name_input_poses():
    """Segments report their start pose, blends their pose, in request numbering."""
    # Pose 1 is straight through: the planner drops it, so planned and input indices differ.
    path = np.array([[0.0, 0.0, 0.0], [0.15, 0.0, 0.0], [0.3, 0.0, 0.0], [0.3, 0.3, 0.0]])
    plan = planned(path, [0.0, 0.0, 0.1, 0.0])
    phase, pose = phases(plan.trajectory, plan.times)
    changes = [(phase[0], pose[0])] + [(phase[i], pose[i]) for i in range(1, len(phase))
                                       if (phase[i], pose[i]) != (phase[i - 1], pose[i - 1])]
    assert changes == [('segment', 0), ('blend', 2), ('segment', 2)]
    stream = Stream(plan, 0)
    starts = [0] + [i for i in range(1, len(phase))
                    if (phase[i], pose[i]) != (phase[i - 1], pose[i - 1])]
    assert [i for i in range(len(phase)) if stream.phase_changed(i)] == starts


def test_replace_tail_keeps_what_is_out():
    plan = planned(config=defaults(update_rate=100.0))
    stream = Stream(plan, 0)
    stream.next_index = 30
    t_stop = stream.freeze()  # without a publisher: at the next sample
    assert t_stop == pytest.approx(0.30)
    stopped, times, sample = brake(stream.trajectory, t_stop, stream.rate)
    assert stopped.method == 'time-scaling' and stopped.path_deviation == 0.0
    message = stopping_message(stopped, t_stop, seconds_to_ns(1.0), 0, len(times), 0)
    assert 'along the planned path' in message and f'{stopped.rest_time:.3f} s' in message
    before = list(stream.points[:30])
    assert stream.replace_tail(stopped, times, sample, t_stop) == ''
    assert stream.points[:30] == before and len(stream.points) == len(times)
    assert stream.times[-1] < plan.times[-1] and stream.stopped_at == t_stop
    np.testing.assert_array_equal(stream.sample.position[:30], plan.sample.position[:30])
    np.testing.assert_array_equal(stream.sample.position[31:], sample.position[31:])
    assert set(stream.phase[times > t_stop]) == {'stopping'}
    assert 'stopping' not in set(stream.phase[times <= t_stop])
    assert stream.motion_time == plan.trajectory.duration
    # Samples past t_stop already out (no publisher held them): too late for this stop.
    stream.next_index = int(np.searchsorted(stream.times, t_stop)) + 2
    assert stream.replace_tail(stopped, times, sample, t_stop) == 'late'


def test_same_pose():
    q = np.array([0.0, 0.0, math.sin(0.25), math.cos(0.25)])
    assert same_pose([1.0, 2.0, 3.0], q, [1.0, 2.0, 3.0 + 9e-7], -q)
    assert not same_pose([1.0, 2.0, 3.0], q, [1.0, 2.0, 3.0 + 2e-6], q)
    turned = np.array([0.0, 0.0, math.sin(0.25 + 1e-6), math.cos(0.25 + 1e-6)])
    assert not same_pose([0.0] * 3, q, [0.0] * 3, turned)  # 2e-6 rad apart
    distance, angle = pose_gap([0.0] * 3, q, [0.0] * 3, turned)
    assert angle == pytest.approx(2e-6, rel=1e-3) and distance == 0.0


# ------------------------------------------------------------------ the goal queue

def test_queue_hands_over_only_at_the_rest_pose():
    first = Stream(planned(), 0)
    follows = Goal(None, planned(PATH[::-1].copy(), RADII[::-1]))
    elsewhere = Goal(None, planned(PATH + 1.0))
    assert mismatch(first, follows.plan) == ''
    why = mismatch(first, elsewhere.plan)
    assert 'position (1, 1, 1) m' in why and 'position (0.3, 0.3, 0.1) m' in why
    queue = GoalQueue()
    assert queue.has_room(True, 2) and queue.has_room(False, 0) and not queue.has_room(True, 0)
    queue.append(elsewhere)
    queue.append(follows)
    assert not queue.has_room(True, 2) and queue.has_room(True, 3)
    ended = []
    queue.on_end = ended.append
    assert queue.next_after(first) is follows
    assert ended == [elsewhere] and len(queue) == 0
    assert (elsewhere.outcome, elsewhere.message) == (ABORTED, why)
    queue.append(follows)
    assert queue.abort_all('stop') == 1 and follows.outcome == ABORTED


def test_outcomes_and_busy_message():
    stream = Stream(planned(), 10**9, owner=Goal(None, None))
    assert outcome(stream)[0] == SUCCEEDED
    stream.stopped_at = 0.2
    assert outcome(stream)[0] == SUCCEEDED, 'a stop that runs to the end is no early stop'
    stream.times = stream.times[:10]
    assert outcome(stream) == (ABORTED, 'stopped by ~/stop: brought to rest along the path')
    stream.owner.cancel_requested = True
    assert outcome(stream)[0] == CANCELED
    text = busy_message(stream, 3, 10**9)
    assert 'busy until' in text and '3 queued goal(s)' in text and 'execute: false' in text
