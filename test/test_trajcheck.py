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

"""trajcheck's screened angles decide as the exact ones; the pose geometry fails at 1e-8 rad."""

import numpy as np
from pickplace_ros.planner import Limits, plan, plan_poses, rotation
import pytest
import trajcheck


def _turned(q, angles, rng):
    """Return q (4,) turned by each of angles (M,) rad about random axes: (M, 4)."""
    axes = rng.normal(size=(len(angles), 3))
    axes *= (np.asarray(angles) / np.linalg.norm(axes, axis=1))[:, None]
    return rotation.multiply(rotation.exp(axes), q)


def _pairs():
    """Return (q (K, 4) of norms 0.5 to 2, unit w (N, 4)) at angles from 0 to pi, both ends."""
    rng = np.random.default_rng(5)
    w = trajcheck.unit_quaternions(rng.normal(size=(6, 4)))
    angles = np.concatenate([[0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3], rng.uniform(0, np.pi, 20),
                             np.pi - np.array([1e-3, 1e-7, 1e-12, 0.0])])
    q = np.vstack([_turned(x, angles, rng) for x in w])
    return q * rng.uniform(0.5, 2.0, size=(len(q), 1)), w


def test_screened_angles_are_within_their_bound():
    q, w = _pairs()
    exact = rotation.angle_between(q[:, None, :], w[None])
    off = np.abs(trajcheck.screened_angles(q, w) - exact)
    assert off.max() <= trajcheck.ANGLE_SCREEN / 3, off.max()


@pytest.mark.parametrize('offset', [-1e-3, -1e-7, -1e-12, 0.0, 1e-12, 1e-7, 1e-3])
def test_angles_within_decides_as_the_exact_angles(offset):
    q, w = _pairs()
    exact = rotation.angle_between(q[:, None, :], w[None])
    for k in range(len(w)):
        reach = np.maximum(exact[k * 30:(k + 1) * 30, k] + offset, 0.0)
        # Each row's reach is its own angle to w[k] shifted: the decision at the boundary.
        for row, r in zip(range(k * 30, (k + 1) * 30), reach):
            got = trajcheck.angles_within(q[row:row + 1], w, np.full(len(w), r))
            assert np.array_equal(got[0], exact[row] <= r), (row, r, offset)


LIMITS = Limits([1.0] * 3 + [1.5] * 3, [5.0] * 3 + [8.0] * 3, [50.0] * 3 + [80.0] * 3)


def _turning_line():
    """Return (traj, positions, quats): 3 poses on a line turning about z then x, no zones."""
    pos = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.6, 0.1, 0.0]])
    quats = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, np.sin(0.3), np.cos(0.3)],
                      rotation.multiply([np.sin(0.2), 0.0, 0.0, np.cos(0.2)],
                                        [0.0, 0.0, np.sin(0.3), np.cos(0.3)])])
    return plan_poses(pos, quats, np.zeros(3), np.zeros(3), LIMITS), pos, quats


@pytest.mark.parametrize('angle, fails', [(1e-8, True), (1e-10, False)])
def test_a_sample_turned_off_the_path_fails(angle, fails):
    """One sample of a segment turned by angle about y (off both arcs): 1e-8 rad fails."""
    traj, pos, quats = _turning_line()
    _, s = traj.sample_uniform(200.0)
    q = s.orientation.copy()
    mid = len(q) // 4
    q[mid] = rotation.multiply(rotation.exp([0.0, angle, 0.0]), q[mid])
    zero = np.zeros(3)
    if fails:
        with pytest.raises(AssertionError, match='pose samples off the path'):
            trajcheck.check_pose_geometry(s.position, q, pos, quats, zero, zero)
    else:
        trajcheck.check_pose_geometry(s.position, q, pos, quats, zero, zero)


@pytest.mark.parametrize('beyond, fails', [(1e-7, True), (-1e-7, False)])
def test_a_sample_just_outside_an_orientation_zone_fails(beyond, fails):
    """At the middle waypoint's position, turned about y zone + beyond rad: outside fails."""
    traj, pos, quats = _turning_line()
    zone = 0.2
    q = rotation.multiply(rotation.exp([0.0, zone + beyond, 0.0]), quats[1])
    radii, angles = np.array([0.0, 0.05, 0.0]), np.array([0.0, zone, 0.0])
    # Outside the zone by 1e-7 rad (its reach is zone (1 + 1e-9) + 1e-9): on no segment.
    args = (pos[1:2], q[None], pos, quats, radii, angles)
    if fails:
        with pytest.raises(AssertionError, match='pose samples off the path'):
            trajcheck.check_pose_geometry(*args)
    else:
        trajcheck.check_pose_geometry(*args)


def _dense_polylines():
    """Yield (samples (K, D), polyline (N, D)): plans' dense samples, a line walked to and fro."""
    rng = np.random.default_rng(7)
    for dim in (1, 3, 6):
        pts = rng.uniform(-1.0, 1.0, size=(6, dim))
        limits = Limits(np.ones(dim), np.full(dim, 5.0), np.full(dim, 50.0))
        traj = plan(pts, np.full(6, 0.2), limits, 'fast')
        # As the stop tests' reference (20,001 samples of the plan's path), fewer.
        ref = traj.sample(np.linspace(0.0, traj.duration, 1201))[0]
        p = traj.sample(np.sort(rng.uniform(0.0, traj.duration, 600)))[0]
        p[::3] += rng.normal(size=p[::3].shape) * 10.0 ** rng.uniform(-12.0, -1.0, (200, 1))
        yield np.vstack([p, rng.normal(size=(20, dim))]), ref
    # Every chunk's box overlaps every other's: ties everywhere.
    ref = np.zeros((300, 2))
    ref[:, 0] = np.arange(300) % 2
    yield rng.uniform(-0.5, 1.5, size=(400, 2)), ref


def test_chunked_distances_are_the_screened_ones(monkeypatch):
    """Long polylines are pruned by chunks of segments: the same distances, bit for bit."""
    for p, ref in _dense_polylines():
        assert len(ref) > trajcheck.CHUNKED_FROM
        chunked = trajcheck.distance_to_polyline(p, ref)
        with monkeypatch.context() as patch:
            patch.setattr(trajcheck, 'CHUNKED_FROM', len(ref))
            screened = trajcheck.distance_to_polyline(p, ref)
        assert chunked.tobytes() == screened.tobytes()
        # And both are the least distance to any segment.
        brute = np.concatenate([trajcheck.segment_distances(p[i:i + 100], ref).min(axis=1)
                                for i in range(0, len(p), 100)])
        np.testing.assert_allclose(chunked, brute, rtol=1e-12, atol=1e-15)
