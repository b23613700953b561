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
The core imports numpy, scipy (the optimal mode's LP) and the stdlib only; no import circles.

All read the sources (ast), so an import hidden inside a function counts as
much as one at the top of a module.  The core's modules import one way, in
the order of the README's Architecture table.
"""

import ast
import os
import re
import subprocess
import sys

PACKAGE = os.path.join(os.path.dirname(__file__), '..', 'pickplace_ros')
PLANNER = os.path.join(PACKAGE, 'planner')
README = os.path.join(PACKAGE, '..', 'README.md')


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
    assert 'sequencing.py' in files and 'kernel.py' in files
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


def _package_modules():
    """Return {dotted module name: source path} of every module in pickplace_ros/."""
    root = os.path.dirname(os.path.abspath(PACKAGE))
    out = {}
    for folder, _, names in os.walk(os.path.abspath(PACKAGE)):
        for name in names:
            if name.endswith('.py'):
                rel = os.path.relpath(os.path.join(folder, name), root)[:-3].split(os.sep)
                if rel[-1] == '__init__':
                    rel = rel[:-1]
                out['.'.join(rel)] = os.path.join(folder, name)
    return out


def _internal_imports(module, path, modules):
    """Yield the modules of pickplace_ros that module (source at path) imports, anywhere."""
    package = module if path.endswith('__init__.py') else module.rpartition('.')[0]
    for node in ast.walk(ast.parse(open(path, encoding='utf-8').read(), path)):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                parts = package.split('.')
                parts = parts[:len(parts) - node.level + 1]
                base = '.'.join(parts + ([base] if base else []))
            # "from pkg import name" imports the submodule pkg.name when there is one.
            targets = [f'{base}.{alias.name}' if f'{base}.{alias.name}' in modules else base
                       for alias in node.names]
        else:
            continue
        for target in targets:
            if target in modules and target != module:
                yield target


def find_cycle(graph):
    """Return one import cycle of graph {module: set of modules} as a list, or None."""
    # A root '' that imports every module, so one depth-first search covers all.
    edges = dict(graph, **{'': set(graph)})
    state = {}
    stack = []

    def visit(node):
        state[node] = 'open'
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 'open':
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 'done'
        return None

    return visit('')


def test_cycle_finder_finds_a_cycle():
    assert find_cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}}) == ['a', 'b', 'c', 'a']
    assert find_cycle({'a': {'b', 'c'}, 'b': {'c'}, 'c': set()}) is None


def test_no_module_of_the_package_imports_in_a_circle():
    modules = _package_modules()
    assert 'pickplace_ros.planner.stopping' in modules and 'pickplace_ros.node' in modules
    graph = {name: set(_internal_imports(name, path, modules))
             for name, path in modules.items()}
    # The parse sees the imports (else the test could not fail): stopping reads the kernel.
    assert 'pickplace_ros.planner.kernel' in graph['pickplace_ros.planner.stopping']
    cycle = find_cycle(graph)
    assert cycle is None, 'import cycle: ' + ' -> '.join(cycle)


def readme_core_order():
    """Return the core modules in the order of README's Architecture, Core table (leaves first)."""
    text = open(README, encoding='utf-8').read()
    section = text[text.index('### Core'):text.index('### Node')]
    return [name for line in section.splitlines() if line.startswith('| `')
            for name in re.findall(r'`(\w+)\.py`', line.split('|')[1])]


def test_core_imports_follow_the_readme_order():
    order = readme_core_order()
    modules = _package_modules()
    prefix = 'pickplace_ros.planner.'
    assert sorted(order) == sorted(m[len(prefix):] for m in modules if m.startswith(prefix)), (
        'every core module needs its row in README, Architecture, Core')
    rank = {prefix + name: i for i, name in enumerate(order)}
    upward = sorted({(name, imported) for name in rank
                     for imported in _internal_imports(name, modules[name], modules)
                     if rank.get(imported, len(order)) >= rank[name]})
    assert not upward, f'imports against the README order: {upward}'
    assert prefix + 'kernel' in set(_internal_imports(prefix + 'profile',
                                                      modules[prefix + 'profile'], modules))
