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

"""The guard of every rclpy callback body: nothing escapes a callback."""

import contextlib


@contextlib.contextmanager
def guarded(on_error, where):
    """
    Run the with-body so that no exception leaves it: on_error(where) logs it instead.

    An exception escaping an rclpy callback ends the executor's spin and
    with it the node.  on_error(where) is called inside the handler, so it
    can format the traceback.  A body may return from inside the with
    statement; the code after it runs when the body fell through or raised,
    which is where a callback's fallback answer goes.
    """
    try:
        yield
    except Exception:  # noqa: B902 (the point of the guard)
        on_error(where)
