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
Shared pytest setup: an isolated ROS graph per test session, markers, hypothesis profile.

The ROS variables are set when this module is imported, which pytest does before it imports
any test module, so they are in os.environ before rclpy is first imported and are inherited
by every process a test starts (nodes, clients).
"""


import os
import time

import hypothesis
import numpy as np
import pytest


def _session_domain_id():
    """
    Return the ROS_DOMAIN_ID for this test session: 1..100, derived from the pid.

    PICKPLACE_TEST_DOMAIN_ID overrides it. Domain 0, the default of every other ROS process
    on a machine, is never used.
    """
    forced = os.environ.get('PICKPLACE_TEST_DOMAIN_ID')
    if forced:
        return int(forced)
    return 1 + os.getpid() % 100


ROS_DOMAIN_ID = _session_domain_id()
os.environ['ROS_DOMAIN_ID'] = str(ROS_DOMAIN_ID)
# Discovery stays on this host: parallel runs and other machines' graphs never meet ours.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)

# "ci": reproducible runs without wall-clock deadlines (CI machines are slow and shared);
# each test keeps its own max_examples. HYPOTHESIS_PROFILE=dev gives random exploration.
hypothesis.settings.register_profile('ci', deadline=None, derandomize=True)
hypothesis.settings.register_profile('dev', deadline=None)
hypothesis.settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'ci'))


def pytest_configure(config):
    """Register the markers used by this suite (soak is deselected by default in setup.cfg)."""
    for line in (
        'soak: long-running endurance test, deselected by default (run: pytest -m soak)',
        'linter: static check of the sources',
        'flake8: flake8 code style check',
        'pep257: docstring style check',
        'copyright: license header check',
    ):
        config.addinivalue_line('markers', line)


def pytest_collection_modifyitems(session, config, items):
    """Run the tests of the background linters last: their processes then have the most time."""
    import background_lint
    last = {f'test_{name}' for name in background_lint.COMMANDS}
    items.sort(key=lambda item: item.path.stem in last)


def pytest_collection_finish(session):
    """Start the linters whose tests were collected, to run beside the other tests."""
    import background_lint
    modules = {item.path.stem for item in session.items}
    for name in background_lint.COMMANDS:
        if f'test_{name}' in modules:
            background_lint.start(name)


def pytest_sessionfinish(session, exitstatus):
    """End any linter process still running (its test was not reached)."""
    import background_lint
    background_lint.stop_all()


def pytest_report_header(config):
    """Show the ROS isolation settings in pytest's header."""
    return 'ROS_DOMAIN_ID=%s ROS_AUTOMATIC_DISCOVERY_RANGE=%s' % (
        os.environ['ROS_DOMAIN_ID'], os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])


@pytest.fixture(scope='session')
def ros_domain_id():
    """Return this session's ROS_DOMAIN_ID (int, 1..100), already set in os.environ."""
    assert os.environ['ROS_DOMAIN_ID'] == str(ROS_DOMAIN_ID)
    return ROS_DOMAIN_ID


@pytest.fixture
def ros_env(ros_domain_id):
    """Return a copy of os.environ for subprocesses: same ROS domain, localhost discovery."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(ros_domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


@pytest.fixture(scope='session')
def planner_client(ros_domain_id):
    """
    Return one PlannerClient for the whole test run, spun in its own thread.

    Every module's node is found by this one client: its DDS participant
    and discovery outlive the nodes, which saves seconds per node started.
    """
    from pickplace_ros.client import PlannerClient  # rclpy only once os.environ is set
    with PlannerClient(ros_domain_id, name='pickplace_tests') as planner:
        yield planner


@pytest.fixture(scope='module')
def session(ros_domain_id, planner_client):
    """
    Start one planner node for the test module; stop it (SIGINT, then kill) at the end.

    A module that needs other arguments defines its own.
    """
    from pickplace_ros.client import PlannerSession
    with PlannerSession(ros_domain_id, client=planner_client) as planner:
        yield planner


@pytest.fixture(scope='module')
def client(session, planner_client):
    """Return the client talking to the module's node (planner_client)."""
    return planner_client


@pytest.fixture(scope='module')
def limits(client):
    """Return the node's translational limits: vmax, amax, jmax, each (3,), m/s, m/s^2, m/s^3."""
    values = client.get_parameters(['max_velocity', 'max_acceleration', 'max_jerk'])
    return tuple(np.asarray(values[name], dtype=float)[:3]
                 for name in ('max_velocity', 'max_acceleration', 'max_jerk'))


@pytest.fixture
def recorder(client):
    """
    Subscribe to ~/setpoints (matched to the node's publisher) for one test.

    Matching is seen from this side; the node's writer matches the new
    reader on its own discovery: give it a moment, so that a stream started
    next is received from its first setpoint.
    """
    rec = client.record_setpoints()
    time.sleep(0.3)
    yield rec
    rec.close()
