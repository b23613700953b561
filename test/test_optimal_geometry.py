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
The optimal mode's geometry where blend spheres touch: the point junction.

When the effective radii of two neighbouring waypoints add up to the
segment between them, the segment has no straight part: the path must pass
the touching point and is free in direction there.  The bench's
zigzag-21x0.05 (21 waypoints, radii half a segment) is the measured case:
the free-geometry NLP optimum (bench/nlp.py --case zigzag-21x0.05) is
1.40644 s; with a segment phase at every touching point (velocity pinned to
the segment, 45 degrees off the zig-zag's centre line) optimal took
3.0774 s.
"""

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from pickplace_ros.planner import Limits, optimal, phase_chain, plan
import trajcheck

#: The bench's zig-zag limits (bench/motion.py).
ZIG_LIMITS = Limits([1.0, 1.0], [10.0, 10.0], [100.0, 100.0])
#: The free-geometry optimum of zigzag-21x0.05 (bench/nlp.py, 786 intervals, converged).
ZIGZAG_FREE_NLP = 1.40644
#: optimal on zigzag-21x0.05 with a segment phase at every touching point (measured on main).
ZIGZAG_PINNED = 3.0774


def _zigzag(n, step):
    """Return (n, 2) waypoints: x step apart, y alternating 0 and step (bench/motion.py's)."""
    pts = np.zeros((n, 2))
    pts[:, 0] = step * np.arange(n)
    pts[1::2, 1] = step
    return pts


def _touching_points(traj):
    """Return [(time s, waypoint m)] where blend m is followed directly by blend m + 1."""
    out = []
    for prev, nxt in zip(traj.intervals[:-1], traj.intervals[1:]):
        if prev[0] == 'blend' and nxt[0] == 'blend':
            assert nxt[1] == prev[1] + 1
            out.append((prev[3], prev[1]))
    return out


def _check_point_junctions(traj, pts, radii, expected):
    """
    Assert traj passes each touching point (on the segment, in both spheres), the velocity free.

    expected: the segments (index k: waypoints k, k + 1) whose spheres touch.
    Returns the velocities (J, D) at the touching points.
    """
    found = _touching_points(traj)
    assert [m for _, m in found] == list(expected), (found, expected)
    if not found:
        return np.zeros((0, pts.shape[1]))
    times = np.array([t for t, _ in found])
    x, v = traj.sample(times)[:2]
    for (_, k), xk in zip(found, x):
        e = pts[k + 1] - pts[k]
        s = (xk - pts[k]) @ e / (e @ e)
        # On the segment between the two corners, within both requested spheres.
        assert np.linalg.norm(xk - pts[k] - s * e) <= 1e-9
        for m in (k, k + 1):
            assert np.linalg.norm(xk - pts[m]) <= radii[m] * (1 + 1e-9)
    return v


def test_touching_zigzag_runs_along_its_centre_line():
    """
    zigzag-21x0.05: within 3 % of the free-geometry NLP, less than half its pinned time.

    Measured 1.4087 s (1.0016 x the NLP's 1.40644 s), planning 3.3 s (one
    core, unloaded).  The velocity at the touching points is
    within 6 degrees of the centre line (x) where the pinned chain's was
    along the segments (45 degrees) at 0.39 m/s.
    """
    pts = _zigzag(21, 0.05)
    radii = np.full(21, 0.5 * 0.05 * np.sqrt(2.0))
    fast = plan(pts, radii, ZIG_LIMITS, mode='fast')
    best = plan(pts, radii, ZIG_LIMITS, mode='optimal')
    trajcheck.check_all(best, pts, radii, ZIG_LIMITS)
    assert best.fallback is None
    assert best.duration <= 1.03 * ZIGZAG_FREE_NLP
    assert best.duration <= 0.5 * ZIGZAG_PINNED < fast.duration
    v = _check_point_junctions(best, pts, radii, range(1, 19))
    angle = np.degrees(np.arctan2(np.abs(v[:, 1]), v[:, 0]))
    assert angle.max() < 20.0 and np.linalg.norm(v, axis=1).min() > 0.6, (angle, v)


def test_long_touching_run_is_cut_at_its_point_junctions(monkeypatch):
    """
    A run of touching spheres too long for one LP is optimised in windows cut at touching points.

    It has no segment to cut in.  The 11-waypoint zig-zag (9 blends) is
    forced into windows: the plan is checked, passes every touching point,
    and is within 2 % of the plan of one LP (measured 0.91776 s windowed,
    0.90732 s whole: a later pass keeps a window whose first step gains
    little; windows of 4 blends gave 1.3563 s).
    """
    pts = _zigzag(11, 0.05)
    radii = np.full(11, 0.5 * 0.05 * np.sqrt(2.0))
    whole = plan(pts, radii, ZIG_LIMITS, mode='optimal')
    windows = []
    solve_window = optimal._solve_window

    def recording(chain, window, *args, **kwargs):
        windows.append((chain.phases[window[0]].kind, window[1] is None))
        return solve_window(chain, window, *args, **kwargs)

    monkeypatch.setattr(optimal, '_solve_window', recording)
    monkeypatch.setattr(optimal, 'WHOLE_TOUCHING', 2)
    cut = plan(pts, radii, ZIG_LIMITS, mode='optimal')
    assert ('blend', False) in windows, windows
    trajcheck.check_all(cut, pts, radii, ZIG_LIMITS)
    assert cut.fallback is None
    _check_point_junctions(cut, pts, radii, range(1, 9))
    assert cut.duration <= 1.02 * whole.duration


def test_short_straight_part_keeps_its_segment():
    """
    Radii just short of touching leave a straight part: the path is on it, along it.

    A gap of 1e-6 of the segment is below any time the optimum would give
    it, but the problem says the path is on the line there: the segment
    stays a phase of the chain, with a velocity along the segment.
    """
    pts = _zigzag(6, 0.1)
    length = 0.1 * np.sqrt(2.0)
    radii = np.full(6, 0.5 * length * (1 - 1e-6))
    best = plan(pts, radii, ZIG_LIMITS, mode='optimal')
    trajcheck.check_all(best, pts, radii, ZIG_LIMITS)
    _check_point_junctions(best, pts, radii, [])
    kinds = [iv[0] for iv in best.intervals]
    assert kinds == ['segment', 'blend'] * 4 + ['segment']
    for kind, k, t0, t1 in best.intervals[2:-2:2]:
        v = best.sample(np.array([0.5 * (t0 + t1)]))[1][0]
        e = (pts[k + 1] - pts[k]) / length
        assert np.linalg.norm(v - (v @ e) * e) <= 1e-9 * np.linalg.norm(v)


def test_touching_spheres_in_different_planes_keep_the_segment():
    """
    Two blends in different planes meet only on their common line: the segment phase stays.

    (Each blend moves in the plane of its corner; a velocity off the line
    at the touching point would leave one of the planes.)  The plan is
    checked like any other.
    """
    pts = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, 0.2, 0.0], [0.2, 0.2, 0.2],
                    [0.4, 0.2, 0.2]])
    radii = np.array([0.0, 0.1, 0.1, 0.1, 0.0])
    limits = Limits([1.0] * 3, [5.0] * 3, [50.0] * 3)
    best = plan(pts, radii, limits, mode='optimal')
    trajcheck.check_all(best, pts, radii, limits)
    _check_point_junctions(best, pts, radii, [])
    assert best.duration <= plan(pts, radii, limits, mode='fast').duration


@st.composite
def touching_chains(draw):
    """
    Draw (waypoints, radii, Limits, touching segments) of a chain whose spheres touch.

    Equal steps (0.05-0.3 m) turning by 30-150 degrees either way in a
    plane (2-D, or 3-D in a random plane); the radii are half a step at the
    waypoints of a random run of corners (at least two, neighbours), 0.3 of
    a step elsewhere: the spheres touch exactly along the run.
    """
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    n = draw(st.integers(4, 7))
    dim = draw(st.sampled_from([2, 3]))
    step = rng.uniform(0.05, 0.3)
    turns = rng.uniform(np.radians(30), np.radians(150), n - 2) * rng.choice([-1, 1], n - 2)
    heading = rng.uniform(0, 2 * np.pi) + np.concatenate([[0.0], np.cumsum(turns)])
    flat = np.vstack([np.zeros(2), step * np.cumsum(
        np.stack([np.cos(heading), np.sin(heading)], axis=1), axis=0)])
    frame = np.linalg.qr(rng.normal(size=(dim, dim)))[0][:, :2]
    pts = flat @ frame.T
    first = int(rng.integers(1, n - 2))
    last = int(rng.integers(first + 1, n - 1))
    radii = np.full(n, 0.3 * step)
    radii[first:last + 1] = 0.5 * step
    radii[[0, -1]] = 0.0
    limits = trajcheck.random_limits(rng, dim, rng.uniform(0.5, 2.0), 2.0)
    return pts, radii, limits, range(first, last)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(touching_chains())
def test_random_touching_chains(problem):
    """Random chains of touching spheres: checked, through every touching point, not slower."""
    pts, radii, limits, touching = problem
    fast = plan(pts, radii, limits, mode='fast')
    best = plan(pts, radii, limits, mode='optimal')
    trajcheck.check_all(best, pts, radii, limits)
    assert best.duration <= fast.duration * (1 + 1e-9)
    assert best.fallback is None, best.fallback
    _check_point_junctions(best, pts, radii, touching)


def test_short_pieces_at_a_touching_point_are_merged():
    """
    Fast's pieces next to a touching point, much shorter than their neighbour, are merged away.

    (Fast's segments between touching spheres last ~2e-5 s against ~0.08 s
    for its blend pieces: kept as steps, the knot between them would be
    an interior knot at the touching point with a long step's bulge
    margin, and the chain had no feasible seed.)  The time is kept.
    """
    pieces, dropped = phase_chain._touching_side([2e-5, 1e-5], 0.08)
    assert pieces == [] and abs(dropped - 3e-5) <= 1e-15
    pieces, dropped = phase_chain._touching_side([0.05, 0.002], 0.08)
    assert np.allclose(pieces, [0.052], rtol=0, atol=1e-15) and dropped == 0.0
    assert phase_chain._touching_side([0.05, 0.03], 0.08) == ([0.05, 0.03], 0.0)
    # After the point, in time order: the mirror image (the point's piece first).
    pieces, dropped = phase_chain._touching_side([0.002, 0.05], 0.08, before=False)
    assert np.allclose(pieces, [0.052], rtol=0, atol=1e-15) and dropped == 0.0
    assert phase_chain._touching_side([1e-5, 0.05, 2e-5], 0.08, before=False) == (
        [1e-5 + 0.05, 2e-5], 0.0)
