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
Parameters of a real node process, set through its parameter services.

The module's node is started with ``-p update_rate:=100`` (an integer for a
double, as a command line or params file may give it).  Every test puts back
what it changed.
"""

import math
import signal

import numpy as np
from pickplace_ros import messages
from pickplace_ros.client import make_request
from pickplace_ros.client import NodeProcess
from pickplace_ros.client import PlannerSession
import pytest
from rcl_interfaces.msg import ParameterType

PATH = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, 0.2, 0.1]])
RADII = [0.0, 0.05, 0.0]
DEFAULTS = {
    'max_velocity': [1.0, 1.0, 1.0, 1.5, 1.5, 1.5],
    'max_acceleration': [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
    'max_jerk': [50.0, 50.0, 50.0, 80.0, 80.0, 80.0],
    'update_rate': 100.0,
    'default_blend_radius': 0.05,
    'default_blend_angle': 0.2,
    'blend_mode': 'fast',
    'frame_id': 'world',
    'joint_name': 'end_effector',
    'max_waypoints': 10000,
    'max_queued_goals': 8,
}
#: The type each parameter is declared with (rcl_interfaces/ParameterType).
TYPES = {name: (ParameterType.PARAMETER_DOUBLE_ARRAY if isinstance(value, list) else
                ParameterType.PARAMETER_DOUBLE if isinstance(value, float) else
                ParameterType.PARAMETER_INTEGER if isinstance(value, int) else
                ParameterType.PARAMETER_STRING) for name, value in DEFAULTS.items()}
#: Stands for a `ros2 param delete` in REJECTED_SETS.
DELETE = object()
#: Sets every parameter must refuse, of every kind: wrong type, out of range, deletion.
REJECTED_SETS = [
    ('update_rate', 'abc'), ('update_rate', True), ('update_rate', [1.0] * 6),
    ('update_rate', ['a', 'b']), ('update_rate', 0), ('update_rate', 5000.0),
    ('update_rate', DELETE), ('frame_id', 5), ('frame_id', 2.5), ('frame_id', False),
    ('frame_id', [1, 2]), ('frame_id', DELETE), ('max_velocity', 'fast'),
    ('max_velocity', [1, 2, 3]), ('max_velocity', [True] * 6), ('max_velocity', 1.0),
    ('max_velocity', DELETE), ('max_waypoints', 2.5), ('max_waypoints', 'many'),
    ('max_waypoints', [b'a']), ('max_waypoints', DELETE), ('blend_mode', 3),
    ('blend_mode', ['fast']), ('joint_name', ''), ('frame_id', ''), ('frame_id', '/map'),
    ('max_acceleration', [1e300] * 6), ('max_queued_goals', -1),
    ('max_queued_goals', 'eight'), ('default_blend_angle', [0.1]),
]


@pytest.fixture(scope='module')
def session(ros_domain_id, planner_client):
    """Start one planner node for the module; stop it (SIGINT, then kill) at the end."""
    with PlannerSession(ros_domain_id, ros_args=['-p', 'update_rate:=100'],
                        client=planner_client) as planner:
        yield planner


@pytest.fixture
def client(session, planner_client):
    """Return the module's client; put every parameter back to its default afterwards."""
    yield planner_client
    results = planner_client.set_parameters(DEFAULTS)
    assert all(r.successful for r in results.values())


def plan(client, **kwargs):
    """Plan PATH (plan only); return (response, trajectory arrays)."""
    response = client.plan(make_request(PATH, RADII, **kwargs))
    assert response.success, response.message
    return response, messages.trajectory_to_arrays(response.trajectory)


def as_lists(values):
    """Turn array('d') parameter values into lists, for comparison."""
    return {k: list(v) if hasattr(v, '__len__') and not isinstance(v, str) else v
            for k, v in values.items()}


def test_loaded_values_and_descriptors(client):
    """Values come from config/planner.yaml, integers as doubles; descriptors say what they are."""
    values = as_lists(client.get_parameters(list(DEFAULTS)))
    assert values == DEFAULTS
    assert isinstance(values['update_rate'], float), 'update_rate:=100 is stored as a double'
    descriptors = client.describe_parameters(list(DEFAULTS))
    for name, desc in descriptors.items():
        assert desc.description, name
    (rate_range,) = descriptors['update_rate'].floating_point_range
    assert (rate_range.from_value, rate_range.to_value) == (1.0, 1000.0)
    assert 'Hz' in descriptors['update_rate'].description
    (wp_range,) = descriptors['max_waypoints'].integer_range
    assert wp_range.from_value >= 2
    assert 'm/s' in descriptors['max_velocity'].description


def test_halved_velocity_slows_the_next_plan(client):
    """Halving max_velocity makes the next plan slower and keeps it under the new limit."""
    before, _ = plan(client)
    half = [x / 2 for x in DEFAULTS['max_velocity']]
    assert client.set_parameters({'max_velocity': half})['max_velocity'].successful
    after, arr = plan(client)
    assert after.motion_time > before.motion_time
    assert np.all(np.abs(arr['velocity']) <= np.array(half[:3]) * (1 + 1e-9))
    # The fast profile does reach the new limit on this path's 0.2 m segments.
    assert np.abs(arr['velocity']).max() > 0.9 * half[0]


def test_update_rate_doubles_the_samples(client):
    """update_rate 200 gives twice as many samples at 5 ms spacing."""
    before, arr100 = plan(client)
    assert client.set_parameters({'update_rate': 200.0})['update_rate'].successful
    after, arr200 = plan(client)
    assert after.motion_time == pytest.approx(before.motion_time, abs=1e-12)
    n = len(arr100['t']) - 1
    assert len(arr200['t']) - 1 in (2 * n - 1, 2 * n)
    np.testing.assert_allclose(np.diff(arr200['t'][:-1]), 0.005, atol=1e-9)


@pytest.mark.parametrize('name, value, expected', [
    ('update_rate', 200, 200.0),
    ('max_velocity', [1, 1, 1, 2, 2, 2], [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]),
    ('max_jerk', [40, 40, 40, 80, 80, 80], [40.0, 40.0, 40.0, 80.0, 80.0, 80.0]),
    ('default_blend_radius', 0, 0.0),
])
def test_integers_accepted_for_doubles(client, name, value, expected):
    """`ros2 param set ... 2` sends an integer: it is accepted and stored as a double."""
    result = client.set_parameters({name: value})[name]
    assert result.successful, result.reason
    got = as_lists(client.get_parameters([name]))[name]
    assert got == expected
    assert all(isinstance(x, float) for x in np.atleast_1d(got).tolist())
    plan(client)


@pytest.mark.parametrize('name, value, words', [
    ('max_velocity', [1.0, 1.0, -1.0, 1.0, 1.0, 1.0], ['max_velocity[2]', '> 0']),
    ('max_acceleration', [5.0, math.nan, 5.0, 8.0, 8.0, 8.0], ['max_acceleration[1]', 'nan']),
    ('max_jerk', [50.0, 50.0, 50.0, math.inf, 80.0, 80.0], ['max_jerk[3]', 'inf']),
    ('max_velocity', [1.0, 1.0, 1.0], ['6 entries', 'got 3']),
    ('max_velocity', [0.0, 1.0, 1.0, 1.0, 1.0, 1.0], ['max_velocity[0]']),
    ('max_velocity', 1.0, ['array']),
    ('update_rate', 0.0, ['update_rate', 'range']),
    ('update_rate', 0, ['update_rate', 'range']),
    ('update_rate', 1001.0, ['update_rate', 'range']),
    ('update_rate', math.nan, ['update_rate', 'nan']),
    ('update_rate', 'fast', ['update_rate', 'number']),
    ('default_blend_radius', -0.01, ['default_blend_radius', 'range']),
    ('default_blend_angle', -0.1, ['default_blend_angle', 'range']),
    ('blend_mode', 'fastest', ['blend_mode', 'fastest', 'fast, normal, special, stop']),
    ('blend_mode', 3, ['blend_mode', 'string']),
    ('joint_name', '', ['joint_name']),
    ('frame_id', '', ['frame_id', 'empty']),
    ('frame_id', '/world', ['frame_id', "'/world'", "start with '/'"]),
    ('frame_id', 'my world', ['frame_id', 'whitespace', "' '"]),
    ('frame_id', 'world\n', ['frame_id', 'control', "'\\n'"]),
    ('max_velocity', [1e300] * 6, ['max_velocity[0]', '1e+300', 'at most 1e+09']),
    ('max_jerk', [50.0, 50.0, 50.0, 80.0, 80.0, 1e10], ['max_jerk[5]', 'at most 1e+09']),
    ('max_waypoints', 1, ['max_waypoints', 'range']),
    ('max_waypoints', 2.5, ['max_waypoints', 'integer']),
    ('max_queued_goals', 1001, ['max_queued_goals', 'range']),
])
def test_invalid_values_rejected(client, name, value, words):
    """An invalid value is rejected with its reason and changes nothing, not even the plan."""
    before = as_lists(client.get_parameters(list(DEFAULTS)))
    reference, _ = plan(client)
    result = client.set_parameters({name: value})[name]
    assert not result.successful
    for word in words:
        assert word in result.reason, (word, result.reason)
    assert as_lists(client.get_parameters(list(DEFAULTS))) == before
    again, _ = plan(client)
    assert again.motion_time == reference.motion_time
    assert len(again.trajectory.points) == len(reference.trajectory.points)


def test_types_survive_rejected_sets(client):
    """
    After each of 30 kinds of rejected set or delete, every parameter keeps its declared type.

    Checked through both parameter services that report types
    (describe_parameters, as `ros2 param describe` and `ros2 param list
    --param-type` use it, and get_parameter_types), and the values too.
    """
    names = list(DEFAULTS)
    assert {n: d.type for n, d in client.describe_parameters(names).items()} == TYPES
    for name, value in REJECTED_SETS:
        if value is DELETE:
            result = client.delete_parameters([name])[name]
        else:
            result = client.set_parameters({name: value})[name]
        assert not result.successful, (name, value)
        described = {n: d.type for n, d in client.describe_parameters(names).items()}
        assert described == TYPES, (name, value, described)
        assert client.get_parameter_types(names) == TYPES, (name, value)
        assert as_lists(client.get_parameters(names)) == DEFAULTS, (name, value)
    # And accepted sets still go through, integers for doubles included.
    assert client.set_parameters({'update_rate': 50})['update_rate'].successful
    assert client.describe_parameters(['update_rate'])['update_rate'].type == TYPES['update_rate']


def test_rclpy_parameters_left_alone(client):
    """use_sim_time belongs to rclpy: setting it (to its current value) is not blocked."""
    result = client.set_parameters({'use_sim_time': False})['use_sim_time']
    assert result.successful, result.reason


def test_blend_mode_frame_and_joint_parameters(client):
    """blend_mode, frame_id and joint_name apply to requests that leave them empty."""
    stop, _ = plan(client, blend_mode='stop')
    fast, _ = plan(client, blend_mode='fast')
    results = client.set_parameters({'blend_mode': 'stop', 'frame_id': 'table',
                                     'joint_name': 'tool0'})
    assert all(r.successful for r in results.values())
    response, _ = plan(client, frame_id='')
    assert response.motion_time == stop.motion_time != fast.motion_time
    assert response.trajectory.header.frame_id == 'table'
    assert list(response.trajectory.joint_names) == ['tool0']
    # An explicit mode and frame in the request win over the parameters.
    response, _ = plan(client, blend_mode='fast', frame_id='world')
    assert response.motion_time == fast.motion_time
    assert response.trajectory.header.frame_id == 'world'


def test_max_waypoints(client):
    """More poses than max_waypoints are refused with a message naming the limit."""
    assert client.set_parameters({'max_waypoints': 5})['max_waypoints'].successful
    line = np.column_stack([np.linspace(0.0, 0.5, 6), np.zeros(6), np.zeros(6)])
    line[:, 1] = [0.0, 0.05, 0.0, 0.05, 0.0, 0.05]
    response = client.plan(make_request(line))
    assert not response.success
    assert '6 poses' in response.message and 'max_waypoints = 5' in response.message
    assert client.plan(make_request(line[:5])).success


def test_invalid_startup_value_fails_cleanly(ros_domain_id):
    """A bad value on the command line stops the node at start, saying why, no traceback."""
    process = NodeProcess(ros_domain_id, ros_args=['-p', 'update_rate:=0.0']).start()
    try:
        process.process.wait(20.0)
    finally:
        status = process.stop(signal.SIGINT)
    _, err = process.output()
    assert status != 0
    assert 'update_rate' in err and 'range' in err
    assert 'Traceback' not in err
