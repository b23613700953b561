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


"""A very short run of the soak campaign (bench/soak.py): checks, summary, resume."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'bench'))
from pickplace_ros.planner import MODES  # noqa: E402
import soak  # noqa: E402, I100

#: A path seed and a pose seed (draw_case(3) is a pose request).
SEEDS = [11, 3]


def test_short_soak_passes_and_resumes(tmp_path):
    """Two seeds in every mode pass every check; a rerun from the state file redoes none."""
    assert soak.draw_case(3)[0] == 'poses' and soak.draw_case(11)[0] == 'path'
    state = str(tmp_path / 'state.jsonl')
    summary = soak.campaign(SEEDS, state, processes=1, progress=False, optimal_every=1)
    assert summary['failed_seeds'] == [], soak.load_state(state)
    assert summary['seeds'] == 2 and summary['trajectories'] == 2 * len(MODES)
    assert summary['optimal_seeds'] == 2
    assert 0.99 <= summary['worst']['limit'] <= 1.0 + 1e-6
    assert 0.0 < summary['worst']['fast_over_stop'] <= 1.0
    with open(state) as handle:
        assert len(handle.readlines()) == 2
    again = soak.campaign(SEEDS, state, processes=1, progress=False, optimal_every=1)
    assert again == summary
    with open(state) as handle:
        assert len(handle.readlines()) == 2


def test_a_failing_check_is_reported_with_its_seed(monkeypatch):
    """A check that raises marks the seed as failed, with the mode and the message."""
    def broken(*args, **kwargs):
        raise AssertionError('velocity limit exceeded')
    monkeypatch.setattr(soak.trajcheck, 'check_all', broken)
    result = soak.run_seed(11)
    assert result['failures'] and all('velocity limit exceeded' in f
                                      for f in result['failures'][:len(MODES)])
    assert soak.summarise([result])['failed_seeds'] == [11]


def test_optimal_runs_on_every_kth_seed():
    """By default seed 11 skips 'optimal' and says so (seed 20 would plan it)."""
    assert soak.OPTIMAL_EVERY == 20
    skipped = soak.run_seed(11)
    assert not skipped['optimal'] and skipped['trajectories'] == len(MODES) - 1
    assert skipped['optimal_over_fast'] == 0.0 and not skipped['failures']
