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

"""The set of files the linter tests check: the repository's own sources, never build output."""

import pathlib

ROOT = pathlib.Path(__file__).resolve().parent.parent

# Folders holding the project's Python code; missing ones are skipped.
PYTHON_DIRS = ('pickplace_ros', 'test', 'scripts', 'bench', 'launch')
PYTHON_FILES = ('setup.py',)


def python_paths():
    """Return the existing top-level files and folders to lint, as strings relative to ROOT."""
    names = [d for d in PYTHON_DIRS if (ROOT / d).is_dir()]
    names += [f for f in PYTHON_FILES if (ROOT / f).is_file()]
    return names


def python_files():
    """Return every .py file below python_paths(), as absolute pathlib.Path objects, sorted."""
    files = []
    for name in python_paths():
        path = ROOT / name
        if path.is_file():
            files.append(path)
        else:
            files.extend(p for p in path.rglob('*.py')
                         if not any(part.startswith(('.', '__')) for part in
                                    p.relative_to(ROOT).parts))
    return sorted(files)
