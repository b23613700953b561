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

import functools
import json
import os
import sys
from types import SimpleNamespace

import numpy as np
from pickplace_ros.planner import MODES, plan, plan_poses, rotation
from pickplace_ros.planner.sampling import uniform_times
import pytest
import trajcheck

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'bench'))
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
    assert again.pop('this_run')['seeds'] == 0 and summary.pop('this_run')['seeds'] == 2
    assert again == summary
    with open(state) as handle:
        assert len(handle.readlines()) == 2


def test_a_line_cut_short_is_redone_and_rates_are_summarised(tmp_path):
    """A run killed mid-write leaves a partial last line: the next run redoes that seed."""
    state = tmp_path / 'state.jsonl'
    state.write_text(json.dumps(soak.run_seed(11)) + '\n' + '{"seed": 3, "trajec')
    summary = soak.campaign([11, 3], str(state), processes=1, progress=False)
    assert summary['this_run']['seeds'] == 1 and summary['failed_seeds'] == []
    assert sorted(r['seed'] for r in soak.load_state(str(state))) == [3, 11]
    worst = summary['worst']
    assert worst['limit'] == max(worst['velocity'], worst['acceleration'], worst['jerk']) > 0.9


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


# --------------------------------------------------------------------------- planted violations
#
# Each check of the campaign must still fail when its property is broken: a real plan is
# wrapped so that its samples (or the request it is checked against) carry one violation.


class Planted:
    """A plan whose samples are changed by change(t, sample) -> sample; the rest its own."""

    def __init__(self, traj, change):
        self._traj, self._change = traj, change

    def __getattr__(self, name):
        return getattr(self._traj, name)

    def sample(self, t):
        """Return the plan's sample at times t (K,), changed."""
        t = np.asarray(t, dtype=float)
        return self._change(t, self._traj.sample(t))

    def sample_uniform(self, rate):
        """Return sample_uniform's (t, ...) of the changed samples (however a check samples)."""
        t = uniform_times(self._traj.duration, rate)
        x = self.sample(t)
        return (t,) + tuple(x) if self._traj.flat_uniform else (t, x)


def path_case():
    """Return (fast plan, waypoints, radii, limits) of the path seed 21 (5 axes)."""
    _, pts, _, radii, _, limits = soak.draw_case(21)
    return plan(pts, radii, limits, mode='fast'), pts, radii, limits


def pose_case():
    """Return (fast plan, positions, quaternions, limits) of the pose seed 79 (it turns)."""
    _, pts, quats, radii, angles, limits = soak.draw_case(79)
    return plan_poses(pts, quats, radii, angles, limits, mode='fast'), pts, quats, limits


def at_inner_boundaries(traj, t):
    """Return (K,) bool: t is one of the plan's inner piece boundaries (not on the 1 kHz grid)."""
    return np.isin(t, traj.piece_boundaries[1:-1])


def scaled(index, factor, where=None):
    """Return a change scaling sample field index by factor (at where(t) only, if given)."""
    def change(t, x):
        x = list(x)
        mask = np.ones(len(t), bool) if where is None else where(t)
        x[index] = x[index].copy()
        x[index][mask] *= factor
        return tuple(x)
    return change


@pytest.mark.parametrize('index, name', [(1, 'velocity'), (2, 'acceleration'), (3, 'jerk')])
def test_a_limit_exceeded_only_at_piece_boundaries_fails(index, name):
    """v, a or j 2 % over the peak at the inner piece boundaries only: the limit check fails."""
    traj, pts, radii, limits = path_case()
    peak = np.abs(traj.sample(traj.piece_boundaries)[index]).max(axis=0)
    lim = np.asarray((limits.velocity, limits.acceleration, limits.jerk)[index - 1])
    factor = 1.02 * float(np.max(lim / np.maximum(peak, 1e-300)))
    bad = Planted(traj, scaled(index, factor, functools.partial(at_inner_boundaries, traj)))
    with pytest.raises(AssertionError, match=f'{name} limit exceeded'):
        trajcheck.check_all(bad, pts, radii, limits, soak.CHECK_RATE, soak.GEOMETRY_EVERY)


def test_a_position_step_fails_the_continuity_check():
    """A position step after an inner piece boundary (10 times the bound): continuity fails."""
    traj, pts, radii, limits = path_case()
    cut = traj.piece_boundaries[len(traj.piece_boundaries) // 2]
    # Across 2 x 1e-7 s (check_continuity's delta) a C2 motion moves 2e-7 vmax at most.
    size = 10 * 2e-7 * float(np.max(limits.velocity))

    def step(t, x):
        return (x[0] + size * ((t > cut) & (t < traj.duration))[:, None],) + tuple(x[1:])
    with pytest.raises(AssertionError, match='derivative 0 jumps'):
        trajcheck.check_all(Planted(traj, step), pts, radii, limits, soak.CHECK_RATE,
                            soak.GEOMETRY_EVERY)


def test_velocities_not_the_derivative_of_the_positions_fail():
    """Velocities 1 % low everywhere (within the limits, continuous): the derivatives fail."""
    traj, pts, radii, limits = path_case()
    with pytest.raises(AssertionError, match='velocity differs from differences'):
        trajcheck.check_all(Planted(traj, scaled(1, 0.99)), pts, radii, limits,
                            soak.CHECK_RATE, soak.GEOMETRY_EVERY)


def test_a_wrong_place_fails_the_endpoint_check():
    """The last sample 1 nm off the place: the endpoint check fails."""
    traj, pts, radii, limits = path_case()

    def moved(t, x):
        return (x[0] + 1e-9 * (t >= traj.duration)[:, None],) + tuple(x[1:])
    with pytest.raises(AssertionError, match='place'):
        trajcheck.check_all(Planted(traj, moved), pts, radii, limits, soak.CHECK_RATE,
                            soak.GEOMETRY_EVERY)


def test_a_moved_waypoint_or_smaller_radii_fail_the_geometry():
    """Checked against an inner waypoint moved 1 mm the plan leaves the path; half radii too."""
    traj, pts, radii, limits = path_case()
    moved = pts.copy()
    moved[len(pts) // 2] += 1e-3
    with pytest.raises(AssertionError, match='samples off the path'):
        trajcheck.check_all(traj, moved, radii, limits, soak.CHECK_RATE,
                            soak.GEOMETRY_EVERY)
    assert traj.effective_blend_radii.max() > 0.0
    with pytest.raises(AssertionError, match='effective blend radius'):
        trajcheck.check_all(traj, pts, 0.5 * radii, limits, soak.CHECK_RATE,
                            soak.GEOMETRY_EVERY)


def pose_change(field, change):
    """Return a change applying change(t, array) to PoseSample field."""
    def apply(t, s):
        return s._replace(**{field: change(t, getattr(s, field))})
    return apply


@pytest.mark.parametrize('field, change, message', [
    ('angular_velocity', lambda t, x: 0.99 * x, 'angular velocity differs'),
    ('orientation', lambda t, x: 1.001 * x, 'quaternion norm'),
    ('orientation', lambda t, x: np.where((t >= 1.0)[:, None], -x, x), 'quaternion sign jumps'),
    ('angular_velocity', lambda t, x: x + 1e3 * (t == 0.5)[:, None], 'velocity limit exceeded'),
    # 10 %: the bound of the differences of v is J h (0.6 m/s^2 of a peak 34 m/s^2 here).
    ('linear_acceleration', lambda t, x: 0.9 * x, 'acceleration differs'),
])
def test_planted_pose_violations_fail(field, change, message):
    """Each pose check (rates, quaternions, limits, derivatives) fails on its violation."""
    traj, pts, quats, limits = pose_case()
    assert traj.duration > 1.0 and np.abs(traj.sample(0.5).angular_velocity).max() > 0.1
    with pytest.raises(AssertionError, match=message):
        trajcheck.check_pose_all(Planted(traj, pose_change(field, change)), pts, quats, limits,
                                 soak.CHECK_RATE, soak.GEOMETRY_EVERY)


def test_a_turned_pose_waypoint_fails_the_pose_geometry():
    """Checked against an inner orientation turned 0.1 rad, the samples leave the 6-D path."""
    traj, pts, quats, limits = pose_case()
    turned = quats.copy()
    m = len(quats) // 2
    turned[m] = rotation.multiply(rotation.exp([0.1, 0.0, 0.0]), quats[m])
    with pytest.raises(AssertionError, match='pose samples off the path'):
        trajcheck.check_pose_all(traj, pts, turned, limits, soak.CHECK_RATE,
                                 soak.GEOMETRY_EVERY)


@pytest.mark.parametrize('slow, fast, message', [
    ('fast', 'stop', 'fast slower than stop'), ('optimal', 'fast', 'optimal slower than fast')])
def test_a_slower_mode_fails_the_time_comparison(monkeypatch, slow, fast, message):
    """A plan of mode slow 1e-6 longer than mode fast's: the seed fails with the ratio."""
    def planned(*args, mode):
        traj = plan(*args, mode=mode)
        if mode == slow:
            return SimpleNamespace(duration=plan(*args, mode=fast).duration * (1 + 1e-6),
                                   piece_boundaries=traj.piece_boundaries)
        return traj
    monkeypatch.setattr(soak, 'plan', planned)
    monkeypatch.setattr(soak.trajcheck, 'check_all', lambda *args, **kwargs: 1.0)
    result = soak.run_seed(11, optimal_every=1)
    assert any(message in f for f in result['failures']), result['failures']


def test_the_pruned_pose_distance_equals_scoring_every_segment():
    """pose_path_distance's pruning (lower bounds) gives what scoring all segments gives."""
    traj, pts, quats, limits = pose_case()
    _, s = traj.sample_uniform(100.0)
    rng = np.random.default_rng(0)
    p = np.vstack([s.position, s.position + rng.normal(scale=0.05, size=s.position.shape)])
    q = np.vstack([s.orientation, s.orientation + rng.normal(scale=0.2, size=s.orientation.shape)])
    q /= np.linalg.norm(q, axis=1)[:, None]
    path = trajcheck.PosePath(pts, quats)
    angles = rotation.angle_between(q[:, None, :], path.quats[None])
    every = [path.scores(p, q, np.full(len(p), k), angles[:, k:k + 2])
             for k in np.flatnonzero(path.live)]
    score = np.array([np.maximum(*x) for x in every])
    win = np.argmin(score, axis=0)
    want = [np.array([x[i][r] for r, x in zip(range(len(p)), (every[w] for w in win))])
            for i in (0, 1)]
    dist, ang = trajcheck.pose_path_distance(p, q, pts, quats)
    assert np.array_equal(dist, want[0]) and np.array_equal(ang, want[1])
    assert (path.lower_bounds(p, angles)[:, path.live] <= score.T + 1e-12).all()


# --------------------------------------------------------------------------- found seeds


def test_record_seed_3940_passes():
    """
    Seed 3940 of the record: every mode ('optimal' included) passes every check.

    The record found its optimal plan (39 waypoints, 4 axes) jumping 6.37e-6 m in
    position at t = 0.78342 s, where a segment meets a blend (the continuity check);
    fixed on main by df03da1 (phase_motion: a repair with fewer than three live steps).
    """
    result = soak.run_seed(3940)
    assert result['failures'] == [], result['failures']
