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
The node's parameters through the real `ros2 param` verbs: set, get, describe, dump, load, list.

One node for the module, started by `ros2 run` with config/planner.yaml. Each test leaves
the parameters as it found them. `ros2 param set` exits 0 even when the node refuses a value,
so every check reads its output.
"""

import concurrent.futures

from cli_tools import needs_ros2
from cli_tools import PLANNER
from cli_tools import ROOT
from cli_tools import run_asked_again
from cli_tools import start_node
from cli_tools import stop_daemon
from cli_tools import wait_for_listed
from pickplace_ros.client import isolated_env
import pytest
import yaml

pytestmark = needs_ros2

START = 'ros2 run pickplace_ros pickplace_planner --ros-args --params-file config/planner.yaml'
#: The node's parameters as config/planner.yaml sets them (name -> value).
CONFIG = yaml.safe_load((ROOT / 'config' / 'planner.yaml').read_text(encoding='utf-8'))[
    '/**']['ros__parameters']
#: `ros2 param` type names of the YAML value types the parameters are declared with.
TYPE_NAMES = {bool: 'boolean', int: 'integer', float: 'double', str: 'string'}

#: 20 kinds of refused changes: (ros2 param verb and arguments, what the answer must say).
REJECTED = [
    (['set', 'update_rate', 'abc'], 'Setting parameter failed'),            # string for double
    (['set', 'update_rate', '0'], 'Setting parameter failed'),              # below range (int)
    (['set', 'update_rate', '5000.0'], 'Setting parameter failed'),         # above range
    (['set', 'update_rate', 'true'], 'Setting parameter failed'),           # bool for double
    (['set', 'update_rate', '[1.0, 2.0]'], 'Setting parameter failed'),     # array for double
    (['set', 'frame_id', '5'], 'Setting parameter failed'),                 # int for string
    (['set', 'frame_id', '1.5'], 'Setting parameter failed'),               # double for string
    (['set', 'joint_name', ''], 'Setting parameter failed'),                # empty string
    (['set', 'blend_mode', 'bogus'], 'Setting parameter failed'),           # unknown mode
    (['set', 'blend_mode', '3'], 'Setting parameter failed'),               # int for string
    (['set', 'max_velocity', '[1.0, 1.0]'], 'Setting parameter failed'),    # wrong length
    (['set', 'max_velocity', '[1.0, 1.0, 1.0, 1.5, 1.5, -1.5]'],
     'Setting parameter failed'),                                           # negative entry
    (['set', 'max_velocity', 'abc'], 'Setting parameter failed'),           # string for array
    (['set', 'max_acceleration', '2.0'], 'Setting parameter failed'),       # scalar for array
    (['set', 'max_jerk', '[true, false, true, true, true, true]'],
     'Setting parameter failed'),                                           # bool array
    (['set', 'max_waypoints', '1.5'], 'Setting parameter failed'),          # double for int
    (['set', 'max_waypoints', '1'], 'Setting parameter failed'),            # below range
    (['set', 'default_blend_radius', '-0.1'], 'Setting parameter failed'),  # below range
    (['set', 'default_blend_angle', '4.0'], 'Setting parameter failed'),    # above pi
    (['delete', 'update_rate'], 'Deleting parameter failed'),               # undeclare
]


@pytest.fixture(scope='module')
def env(ros_domain_id):
    """Start the node (README's way) for the module; return the environment of the CLI."""
    env = isolated_env(ros_domain_id)
    node = start_node(START, env)
    try:
        assert wait_for_listed(env), node.output()
        yield env
    finally:
        node.interrupt()
        stop_daemon(env)


def _param_command(args):
    """Return the `ros2 param <verb> [--timeout 10] <node> <args...>` argument list."""
    verb, rest = args[0], list(args[1:])
    options = ['--timeout', '10'] if verb not in ('list', 'dump') else []
    return ['ros2', 'param', verb, *options, PLANNER, *rest]


#: Seconds a `ros2 param` command may take before it is counted as hung and asked again.
HUNG_AFTER = 30.0


def params(env, *commands):
    """Run `ros2 param` commands (tuples of verb and arguments) at once; return their outputs."""
    # `list` and `dump` ask the daemon's graph cache, which on a fresh domain can miss a node
    # that is up; they take no --timeout.  `set`/`get`/`delete` wait for the service's
    # response without a timeout of their own: in clean-clone CI runs one of 20 concurrent
    # calls now and then never got its answer (the node kept serving the others and the
    # next call).  Both are asked again (cli_tools.run_asked_again).
    with concurrent.futures.ThreadPoolExecutor(max_workers=10) as pool:
        results = list(pool.map(lambda c: run_asked_again(_param_command(c), env,
                                                          timeout=HUNG_AFTER,
                                                          hung_again=True), commands))
    for args, (status, out) in zip(commands, results):
        assert status == 0 and 'Traceback' not in out, f'ros2 param {" ".join(args)}: {out}'
    return [out for _, out in results]


def param(env, *args):
    """Run `ros2 param <verb> <node> <args...>`; assert exit 0; return its output."""
    return params(env, args)[0]


def declared_type(value):
    """Return the ros2 param type name of a config/planner.yaml value."""
    if isinstance(value, list):
        return TYPE_NAMES[type(value[0])] + ' array'
    return TYPE_NAMES[type(value)]


def _values(dump_out):
    """Return the config/planner.yaml parameters from `ros2 param dump` output (name -> value)."""
    values = yaml.safe_load(dump_out)[PLANNER]['ros__parameters']
    return {name: value for name, value in values.items() if name in CONFIG}


@pytest.fixture
def restore(env, tmp_path):
    """Return a params file of config/planner.yaml's values, loaded again after the test."""
    path = tmp_path / 'restore.yaml'
    path.write_text(yaml.safe_dump({PLANNER: {'ros__parameters': CONFIG}}))
    yield path
    param(env, 'load', str(path))


def _listed_types(out):
    """Return name -> type from the output of `ros2 param list --param-type`."""
    pairs = (line.strip().rstrip(')').split(' (type: ') for line in out.splitlines()
             if '(type: ' in line)
    return dict(pairs)


def _described_types(out):
    """Return name -> 'Type:' from the output of `ros2 param describe <names...>`."""
    types = {}
    for block in out.split('Parameter name: ')[1:]:
        lines = block.splitlines()
        types[lines[0].strip()] = next(
            line.split('Type: ', 1)[1].strip() for line in lines if 'Type: ' in line)
    return types


def test_dump_and_list_param_type(env):
    """`ros2 param dump` gives config/planner.yaml's values, `list --param-type` their types."""
    dump, listing = params(env, ('dump',), ('list', '--param-type'))
    assert _values(dump) == CONFIG
    types = _listed_types(listing)
    for name, value in CONFIG.items():
        assert types[name] == declared_type(value), name


def test_set_get_describe(env, restore):
    """An integer for a double is accepted and stored as a double; describe keeps its type."""
    for out in params(env, ('set', 'update_rate', '200'),
                      ('set', 'max_velocity', '[0.5, 0.5, 0.5, 1.0, 1.0, 1.0]')):
        assert 'Set parameter successful' in out, out
    rate, velocity, described = params(env, ('get', 'update_rate'), ('get', 'max_velocity'),
                                       ('describe', 'update_rate'))
    assert rate.strip() == 'Double value is: 200.0'
    assert velocity.strip() == 'Double values are: [0.5, 0.5, 0.5, 1.0, 1.0, 1.0]'
    assert 'Type: double\n' in described and 'Min value: 1.0' in described, described


def test_load(env, restore, tmp_path):
    """`ros2 param load` applies a file's good values and names the refused one."""
    changed = dict(CONFIG, update_rate=250.0, blend_mode='normal', max_waypoints=1)
    path = tmp_path / 'planner.yaml'
    path.write_text(yaml.safe_dump({PLANNER: {'ros__parameters': changed}}))
    out = param(env, 'load', str(path))
    assert 'Set parameter update_rate successful' in out, out
    assert 'Set parameter max_waypoints failed' in out, out
    assert _values(param(env, 'dump')) == dict(CONFIG, update_rate=250.0, blend_mode='normal')


def test_rejected_changes_keep_types_and_values(env):
    """
    After 20 kinds of refused set/delete, every type and value is as declared (defect 3).

    rclpy 7.1.6 with dynamic typing writes the descriptor's type before the node's callback
    refuses: `describe` / `list --param-type` then showed the refused value's type. (The
    other tests leave config/planner.yaml's values in force.)
    """
    results = params(env, *(args for args, _ in REJECTED))
    for (args, answer), out in zip(REJECTED, results):
        assert answer in out and args[1] in out, f'ros2 param {args} not refused: {out}'
    dump, listing, description = params(
        env, ('dump',), ('list', '--param-type'), ('describe', *CONFIG))
    assert _values(dump) == CONFIG
    listed = _listed_types(listing)
    described = _described_types(description)
    wrong = {name: (listed[name], described[name]) for name, value in CONFIG.items()
             if {listed[name], described[name]} != {declared_type(value)}}
    assert not wrong, f'types after refused changes (list, describe): {wrong}'
