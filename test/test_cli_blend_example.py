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
The README's example move blends in the default mode and beats stopping (issue 10, defect 4).

The move is read from README.md at test time: the `ros2 service call ... PlanPath` line of
"Command line" (its YAML request) and the Python snippet's make_request(...) call, which must
be the same move. It is planned with the core and the node's parameters (config/planner.yaml)
as the node plans a request without blend_mode / blend_angles. The CLI itself is not needed
(test_cli_readme.py runs the same line against the node).
"""

import ast
import re

from cli_tools import README
from cli_tools import readme_commands
from cli_tools import ROOT
from cli_tools import words
import numpy as np
from pickplace_ros.planner import Limits
from pickplace_ros.planner import plan_poses
import yaml

#: Quaternion fields (x, y, z, w) and their ROS message defaults.
QUATERNION_DEFAULT = {'x': 0.0, 'y': 0.0, 'z': 0.0, 'w': 1.0}


def node_parameters():
    """Return the node's parameters from config/planner.yaml (a dict name -> value)."""
    with open(ROOT / 'config' / 'planner.yaml', encoding='utf-8') as f:
        return yaml.safe_load(f)['/**']['ros__parameters']


def readme_service_request():
    """Return (positions (N, 3) m, quaternions (N, 4), radii (N,) m) of the README's call."""
    calls = [c for section, c in readme_commands() if section == 'Command line'
             and words(c)[1:3] == ['service', 'call']
             and words(c)[4] == 'pickplace_interfaces/srv/PlanPath']
    assert len(calls) == 1, calls
    request = yaml.safe_load(words(calls[0])[5])
    assert 'blend_mode' not in request, 'the example shows the default mode'
    poses = [p['pose'] for p in request['path']['poses']]
    positions = np.array([[p['position'].get(k, 0.0) for k in 'xyz'] for p in poses])
    quaternions = np.array([[{**QUATERNION_DEFAULT, **p.get('orientation', {})}[k]
                             for k in 'xyzw'] for p in poses])
    return positions, quaternions, np.array(request['blend_radii'], float)


def readme_python_request():
    """Return (positions (N, 3), radii (N,)) of the README's make_request(...) snippet."""
    blocks = re.findall(r'^```python\n(.*?)^```', README.read_text(encoding='utf-8'),
                        re.MULTILINE | re.DOTALL)
    calls = [node for block in blocks for node in ast.walk(ast.parse(block))
             if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'make_request']
    assert len(calls) == 1, 'one make_request(...) example in README.md'
    keywords = {k.arg: ast.literal_eval(k.value) for k in calls[0].keywords}
    return np.array(ast.literal_eval(calls[0].args[0]), float), np.array(
        keywords['blend_radii'], float)


def readme_table():
    """Return the README blend table: a dict mode -> (motion_time s, effective radii (N,))."""
    rows = re.findall(r'^\| `(\w+)`(?: \(default\))? \| ([0-9.]+) \| \[([0-9., ]+)\] \|$',
                      README.read_text(encoding='utf-8'), re.MULTILINE)
    return {mode: (float(time), np.array([float(r) for r in radii.split(',')]))
            for mode, time, radii in rows}


def plan_readme_example(mode):
    """Plan the README's request in a mode with the node's parameters; return the trajectory."""
    params = node_parameters()
    positions, quaternions, radii = readme_service_request()
    limits = Limits(params['max_velocity'], params['max_acceleration'], params['max_jerk'])
    angles = np.full(len(radii), params['default_blend_angle'])
    return plan_poses(positions, quaternions, radii, angles, limits, mode=mode)


def test_python_snippet_is_the_service_call_move():
    """The README's Python example and its service call send the same move."""
    positions, quaternions, radii = readme_service_request()
    snippet_positions, snippet_radii = readme_python_request()
    np.testing.assert_array_equal(snippet_positions, positions)
    np.testing.assert_array_equal(snippet_radii, radii)
    np.testing.assert_array_equal(quaternions, np.tile([0.0, 0.0, 0.0, 1.0], (len(radii), 1)))


def test_default_mode_blends_and_beats_stop():
    """In the node's default blend_mode the example blends every corner and is faster than stop."""
    default = plan_readme_example(node_parameters()['blend_mode'])
    stop = plan_readme_example('stop')
    _, _, radii = readme_service_request()
    inner = default.effective_blend_radii[1:-1]
    assert np.all(inner > 0), f'effective_blend_radii {default.effective_blend_radii}'
    np.testing.assert_allclose(inner, radii[1:-1])
    # A clear gain, not rounding: the example is there to show what blending buys.
    assert default.duration < 0.9 * stop.duration, (default.duration, stop.duration)


def test_readme_table_is_what_the_planner_gives():
    """Each row of the README's blend table is the planned motion time and radii of its mode."""
    table = readme_table()
    assert node_parameters()['blend_mode'] in table and 'stop' in table, table
    for mode, (motion_time, radii) in table.items():
        trajectory = plan_readme_example(mode)
        # The README rounds to 1 ms and 1 mm.
        assert abs(trajectory.duration - motion_time) <= 5e-4 + 1e-9, (mode, trajectory.duration)
        np.testing.assert_allclose(trajectory.effective_blend_radii, radii, atol=5e-4 + 1e-9,
                                   err_msg=mode)
