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

"""Property-based and seeded random checks of the planner in every mode."""

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pickplace_ros.planner import Limits, MODES
import pytest
import trajcheck


#: The modes planned in closed form; the optimal mode (an LP per plan) runs on fewer examples.
CLOSED_FORM = tuple(m for m in MODES if m != 'optimal')


@st.composite
def problems(draw, max_waypoints=30):
    """Random paths: 2-30 waypoints, 1-6 axes, limits differing up to 10x per axis."""
    dim = draw(st.integers(1, 6))
    n = draw(st.integers(2, max_waypoints))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1.0, 1.0, size=(n, dim))
    # Some duplicates and short segments on purpose.
    for i in range(1, n):
        u = rng.uniform()
        if u < 0.08:
            pts[i] = pts[i - 1]
        elif u < 0.2:
            pts[i] = pts[i - 1] + rng.uniform(-0.02, 0.02, size=dim)
    if np.linalg.norm(pts - pts[0], axis=1).max() <= 1e-6:
        pts[-1] += 0.5  # all-identical input is an error, tested elsewhere
    radii = rng.uniform(0.0, 1.0, size=n) * draw(st.sampled_from([0.0, 0.05, 0.3, 2.0]))
    base = draw(st.floats(0.2, 2.0))
    spread = draw(st.sampled_from([1.0, 3.0, 10.0]))
    limits = trajcheck.random_limits(rng, dim, base, spread)
    return pts, radii, limits


def _check_modes(pts, radii, limits, modes=MODES):
    durations = {mode: traj.duration
                 for mode, traj in trajcheck.plan_every_mode(pts, radii, limits, modes).items()}
    if 'stop' in durations:
        assert durations['fast'] <= durations['stop'] * (1 + 1e-9) + 1e-12, durations


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems())
def test_properties_every_mode(problem):
    _check_modes(*problem, modes=CLOSED_FORM)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems(max_waypoints=8))
def test_properties_optimal(problem):
    _check_modes(*problem, modes=('optimal',))


def _seeded(seed, max_waypoints):
    rng = np.random.default_rng(1000 + seed)
    dim = int(rng.integers(1, 7))
    n = int(rng.integers(2, max_waypoints + 1))
    pts = rng.uniform(-1, 1, size=(n, dim))
    radii = rng.uniform(0, 0.5, size=n)
    limits = Limits(rng.uniform(0.2, 2, dim), rng.uniform(1, 10, dim), rng.uniform(10, 100, dim))
    return pts, radii, limits


@pytest.mark.parametrize('seed', range(20))
def test_seeded_random_paths(seed):
    _check_modes(*_seeded(seed, 30), modes=CLOSED_FORM)


@pytest.mark.parametrize('seed', range(8))
def test_seeded_random_paths_optimal(seed):
    _check_modes(*_seeded(seed, 8), modes=('optimal',))
