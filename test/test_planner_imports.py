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

"""The core planner imports numpy, scipy (the optimal mode's LP) and the standard library only."""

import ast
import os
import subprocess
import sys

PLANNER = os.path.join(os.path.dirname(__file__), '..', 'pickplace_ros', 'planner')


def _imported_modules(path):
    tree = ast.parse(open(path, encoding='utf-8').read(), path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name.split('.')[0]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            yield node.module.split('.')[0]


def test_planner_sources_import_numpy_scipy_and_stdlib_only():
    files = [f for f in os.listdir(PLANNER) if f.endswith('.py')]
    assert 'planner.py' in files
    for name in files:
        for module in _imported_modules(os.path.join(PLANNER, name)):
            allowed = module in ('numpy', 'scipy') or module in sys.stdlib_module_names
            assert allowed, (name, module)


def test_planner_import_pulls_in_no_ros():
    # A fresh interpreter: importing the core must not drag in ROS or plotting.
    code = ('import sys; import pickplace_ros.planner as p; '
            'bad = [m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "rosidl_runtime_py", "nav_msgs", "yaml", "matplotlib")]; '
            'assert not bad, bad; assert p.plan and p.Limits')
    root = os.path.abspath(os.path.join(PLANNER, '..', '..'))
    out = subprocess.run([sys.executable, '-c', code], cwd=root, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
