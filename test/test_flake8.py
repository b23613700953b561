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

"""flake8 (ament_flake8 configuration: 99 columns, Jazzy's plugins) over the project's code."""

import background_lint
import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    """Check pickplace_ros/, test/, scripts/, bench/, launch/ and setup.py with ament_flake8."""
    # In a process of its own (background_lint, started after collection): flake8 forks worker
    # processes, and a fork of this pytest process after an in-process rclpy client has started
    # its DDS threads crashed in the children (segmentation fault during garbage collection,
    # the pool then hung).
    rc, output = background_lint.result('flake8')
    assert rc == 0, 'ament_flake8 found code style errors:\n' + output
