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

"""The node's modules import one way (README, Architecture): no cycle, leaves stay leaves."""

import ast
import os

PACKAGE = os.path.join(os.path.dirname(__file__), '..', 'pickplace_ros')
#: Each module may import only modules to its right (and the core, pickplace_ros.planner).
LAYERS = ['demo', 'cli', 'client', 'node', 'actions', 'motion', 'stop_lead', 'setpoints',
          'publisher_link', 'setpoint_process', 'setpoint_wire', 'views', 'streaming', 'requests',
          'parameters', 'spinning', 'messages', 'qos', 'callbacks']


def package_imports(name):
    """Return the pickplace_ros modules (top level, planner excluded) that name imports."""
    path = os.path.join(PACKAGE, name + '.py')
    tree = ast.parse(open(path, encoding='utf-8').read(), path)
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            module = node.module or ''
            if node.level == 1:  # from .x import y / from . import x
                parts = [module.split('.')[0]] if module else [a.name for a in node.names]
            elif module == 'pickplace_ros':
                parts = [a.name for a in node.names]
            elif module.startswith('pickplace_ros.'):
                parts = [module.split('.')[1]]
            else:
                parts = []
            found.update(parts)
        elif isinstance(node, ast.Import):
            found.update(a.name.split('.')[1] for a in node.names
                         if a.name.startswith('pickplace_ros.'))
    return found - {'planner'}


def test_every_module_is_layered():
    modules = sorted(f[:-3] for f in os.listdir(PACKAGE)
                     if f.endswith('.py') and f != '__init__.py')
    assert sorted(LAYERS) == modules, 'a new module needs its place in LAYERS'


def test_imports_go_one_way():
    """No module imports one to its left in LAYERS: hence no cycle."""
    for i, name in enumerate(LAYERS):
        for imported in package_imports(name):
            assert imported in LAYERS[i + 1:], f'{name} imports {imported}'


def test_the_check_sees_imports():
    assert package_imports('node') >= {'actions', 'motion', 'parameters', 'requests'}
    assert package_imports('messages') == set() and package_imports('qos') == set()
