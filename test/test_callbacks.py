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

"""callbacks.guarded: a callback body's exception is logged, never raised; returns pass."""

import sys

from pickplace_ros.callbacks import guarded


def _answer(fail, log):
    with guarded(lambda where: log.append((where, sys.exc_info()[0])), 'the body'):
        if fail:
            raise KeyError('x')
        return 'from the body'
    return 'fallback'


def test_a_raising_body_is_logged_with_its_exception_and_falls_through():
    log = []
    assert _answer(True, log) == 'fallback'
    assert log == [('the body', KeyError)]


def test_a_body_that_returns_returns_and_logs_nothing():
    log = []
    assert _answer(False, log) == 'from the body'
    assert log == []
