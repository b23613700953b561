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
The ament linters (flake8, pep257) in processes of their own, started before the tests run.

conftest.py starts each linter whose test was collected once collection is done, at nice 19:
it then runs in the time the other tests leave the CPU (they wait on ROS discovery, nodes,
subprocesses), and its test only collects the verdict.  Each is the same command over the
same files as the ROS tools run it, so it finds what it found run in the test itself.
"""

import shutil
import subprocess
import sys
import tempfile

from lint_paths import python_paths
from lint_paths import ROOT

#: Each linter's ament entry point, run as `python -c` over python_paths() in ROOT.
COMMANDS = {
    'flake8': 'import sys; from ament_flake8.main import main; sys.exit(main())',
    'pep257': 'import sys; from ament_pep257.main import main; sys.exit(main())',
}

#: name -> (Popen, its output file), for the linters started in this process.
_RUNNING = {}


def start(name):
    """Start linter name (a key of COMMANDS) once, at the lowest priority; return its Popen."""
    if name not in _RUNNING:
        nice = shutil.which('nice')
        output = tempfile.TemporaryFile(mode='w+')
        # A file, not a pipe: nobody reads the output until the test asks for it.
        process = subprocess.Popen(
            ([nice, '-n', '19'] if nice else []) + [sys.executable, '-c', COMMANDS[name],
                                                    *python_paths()],
            cwd=ROOT, stdin=subprocess.DEVNULL, stdout=output, stderr=subprocess.STDOUT,
            text=True)
        _RUNNING[name] = process, output
    return _RUNNING[name][0]


def result(name, timeout=600.0):
    """Return (exit code, output) of linter name, started now if it was not yet."""
    process = start(name)
    output = _RUNNING[name][1]
    process.wait(timeout=timeout)
    output.seek(0)
    return process.returncode, output.read()


def stop_all():
    """End the linters still running (a session that ended before their tests) and wait."""
    for process, output in _RUNNING.values():
        if process.poll() is None:
            process.kill()
        process.wait()
        output.close()
    _RUNNING.clear()
