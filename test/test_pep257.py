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

"""Docstring style (ament_pep257, ament convention) over the project's code."""

import background_lint
import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    """Check pickplace_ros/, test/, scripts/, bench/ and setup.py with ament_pep257."""
    # In a process of its own, started after collection (background_lint).
    rc, output = background_lint.result('pep257')
    assert rc == 0, 'ament_pep257 found docstring style errors:\n' + output
