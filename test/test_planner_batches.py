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
The planner's batched steps against their scalar references, bit for bit.

The fast sweeps take most corners' outcome from one batch, the segment
times are summed without math.fsum per row, the kept waypoints' radii are
spread by runs and the intervals grouped with numpy: each must give exactly
what the one-at-a-time computation gives, on paths made to hit its edges
(short and zero-radius segments, reversals, duplicates, straight-through
points, per-axis limits far apart).
"""

import hashlib
import math
import os
import platform
import sys

import numpy as np
import pickplace_ros.planner as planner
from pickplace_ros.planner import Limits, plan, plan_poses, rowwise
from pickplace_ros.planner.fast_blend import Corners
from pickplace_ros.planner.path import clean_path, reduce_waypoints
from pickplace_ros.planner.segment_batch import exact_row_sums
from pickplace_ros.planner.sequencing import speeds_fast
from pickplace_ros.planner.trajectory import blend_flags, Pieces, TrackPieces
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'bench'))
import compare_planning  # noqa: E402, I100

#: The seeded plans of the digest test (compare_planning.digest_cases): tricky paths of 1 to
#: 6 axes and tricky pose paths; the optimal mode (an LP per plan) on two of them.  The
#: benchmark's walks (1,000 and 10,000 waypoints) are compared by compare_planning --digests.
DIGEST_CASES = compare_planning.digest_cases(range(6), range(4), ())
DIGEST_OPTIMAL = ('path 0', 'poses 1')
#: Per mode, the SHA-256 of the cases' plan_digest, as the main branch planned them (commit
#: d53085f, numpy 2.4.6, before the 6-D speed work of issue 13; recorded again on 17 December
#: 2026 after rotation.jacobian_coefficients' series went from a power table to Horner: pose
#: plans moved by <= 1e-13 relative, 174 of 324 pose plans of four modes in at least one bit,
#: the path plans not at all).  A change of any bit of any plan changes these;
#: `bench/compare_planning.py REV --digests` compares more plans with any revision.
MAIN_DIGESTS = {
    'fast': '25297a5e6461c114a7df61652a3f5bcabd4288a9126feeb81fa9bc1abe06b09e',
    'normal': '93e995b829a904556e6a1ab298884ebf4b81943062aa452219fb3986b88d24b0',
    'special': '0795f01f2db3bf8accb85010c489a43cd9fb36d88e4e255ce84c70593c213b81',
    'stop': '2b038869bc19b5aa4e8f1ed043c3a01bb64142048a0afdcf12a2ad9ef5fdc8d9',
    'optimal': '0fbcc02d73461eb1a57d8ff13854d7b69b7d01693da363bc1b9ec861c13dfbef',
}


def _numeric_platform():
    """Return what decides numpy's bits here: its version, the machine, the SIMD it may use."""
    flags = set()
    try:
        with open('/proc/cpuinfo', encoding='ascii', errors='replace') as info:
            flags = set(next((line for line in info if line.startswith('flags')), '').split())
    except OSError:
        pass
    simd = tuple(f for f in ('avx512f', 'avx2', 'fma', 'sse4_2') if f in flags)
    return (np.__version__, platform.machine(), simd)


#: Where MAIN_DIGESTS were recorded.  numpy picks its kernels (pow, exp, dot products) by
#: version and by the CPU's instruction set, so other bits elsewhere are no regression: there
#: the test is skipped and `bench/compare_planning.py REV --digests` compares two revisions on
#: the same machine.
DIGESTS_PLATFORM = ('2.4.6', 'x86_64', ('avx2', 'fma', 'sse4_2'))


@pytest.mark.skipif(_numeric_platform() != DIGESTS_PLATFORM,
                    reason=f'digests recorded on {DIGESTS_PLATFORM}, not {_numeric_platform()}')
@pytest.mark.parametrize('mode', sorted(MAIN_DIGESTS))
def test_plans_are_bit_for_bit_those_of_main(mode):
    digest = hashlib.sha256()
    for name, kind, args in DIGEST_CASES:
        if mode != 'optimal' or name in DIGEST_OPTIMAL:
            digest.update(compare_planning.plan_digest(planner, kind, args, mode).encode())
    assert digest.hexdigest() == MAIN_DIGESTS[mode], f'{mode}: the plans differ from main'


def test_plan_digest_sees_one_bit():
    # The digest covers the samples: one ulp on one coefficient of one piece changes it.
    name, kind, args = DIGEST_CASES[0]
    before = compare_planning.plan_digest(planner, kind, args, 'stop')
    real = TrackPieces.coeffs

    def nudged(self, which):
        out = real(self, which)
        out[which == 0, 1, 0] = np.nextafter(out[which == 0, 1, 0], np.inf)
        return out
    TrackPieces.coeffs = nudged
    try:
        after = compare_planning.plan_digest(planner, kind, args, 'stop')
    finally:
        TrackPieces.coeffs = real
    assert after != before


def _special_values(rng, shape, zeros=True, nan=True):
    """Return floats of shape over 600 decades, with zeros of both signs, infinities, NaN."""
    x = rng.normal(size=shape) * 10.0 ** rng.integers(-300, 300, size=shape)
    u = rng.uniform(size=shape)
    if zeros:
        x[u < 0.1] = 0.0
        x[(u >= 0.1) & (u < 0.2)] = -0.0
    x[(u >= 0.2) & (u < 0.23)] = np.inf
    x[(u >= 0.23) & (u < 0.26)] = -np.inf
    if nan:
        x[(u >= 0.26) & (u < 0.28)] = np.nan
    return x


@pytest.mark.parametrize('width', range(1, 10))
def test_rowwise_has_the_bits_of_numpy(width):
    rng = np.random.default_rng(width)
    with np.errstate(all='ignore'):
        for lead in ((300,), (7, 40)):
            x = _special_values(rng, lead + (width + 2,))
            for rows in (x[..., :width], x[..., 1:width + 1],
                         np.ascontiguousarray(x[..., :width])):
                assert rowwise.sums(rows).tobytes() == rows.sum(axis=-1).tobytes()
                assert rowwise.norms(rows).tobytes() == np.linalg.norm(rows, axis=-1).tobytes()
                # Extrema: any row up to 4, longer ones without signed zeros or NaN.
                free = rows if width <= 4 else np.abs(np.nan_to_num(rows, nan=1.0)) + 0.0
                assert rowwise.minima(free).tobytes() == free.min(axis=-1).tobytes()
                assert rowwise.maxima(free).tobytes() == free.max(axis=-1).tobytes()
            a, b = _special_values(rng, lead + (3,)), _special_values(rng, lead + (3,))
            assert rowwise.cross(a, b).tobytes() == np.cross(a, b).tobytes()
            one = a[..., :1, :]
            assert rowwise.cross(one, b).tobytes() == np.cross(one, b).tobytes()


def test_pieces_taken_are_the_pieces_built():
    # Coefficients built for the pieces asked for, in any order, with repeats, from several
    # parts; a part asked for more rows than it has is built once and then gathered.
    rng = np.random.default_rng(3)
    dim, count = 4, 9
    track = TrackPieces(rng.integers(0, 3, count), rng.normal(size=(count, 4)),
                        rng.normal(size=(3, dim)), rng.normal(size=(3, dim)),
                        rng.normal(size=(count, 4)), rng.normal(size=(3, dim)))
    block = rng.normal(size=(5, 7, dim))
    part = rng.permutation(np.repeat([0, 1], [count, 5]))
    local = np.empty(part.size, dtype=int)
    local[part == 0], local[part == 1] = rng.permutation(count), rng.permutation(5)
    pieces = Pieces([track, block], part, local, dim)
    full = np.array([track.coeffs(np.array([q]))[0] if p == 0 else block[q]
                     for p, q in zip(part, local)])
    assert pieces.coefficients().tobytes() == full.tobytes()
    for size in (3, 40):
        idx = rng.integers(0, part.size, size)
        assert pieces.take(idx).tobytes() == full[idx].tobytes()
    assert pieces.take(idx).tobytes() == full[idx].tobytes()  # from the kept arrays
    manual = np.zeros((count, 7, dim))
    r = track.ref
    manual[:, :4] = track.rows_a[:, :, None] * track.vec_a[r][:, None, :]
    manual[:, :4] += track.rows_b[:, :, None] * track.vec_b[r][:, None, :]
    manual[:, 0] += track.origin[r]
    assert track.coeffs(np.arange(count)).tobytes() == manual.tobytes()


def test_piece_kinds():
    assert blend_flags(['segment', 'blend', 'segment']).tolist() == [False, True, False]
    assert blend_flags(np.array([True, False])).tolist() == [True, False]
    with pytest.raises(ValueError, match="piece 1: kind 'bend'"):
        blend_flags(['segment', 'bend'])


def _tricky_path(seed, dim):
    """Return (waypoints (N, dim), radii (N,), Limits): a seeded walk with awkward corners."""
    pts, radii, limits = compare_planning.tricky_path(seed, dim)
    return pts, radii, Limits(*limits)


@pytest.mark.parametrize('seed', range(60))
def test_fast_sweeps_batched_equal_scalar(seed):
    pts, radii, limits = _tricky_path(seed, 1 + seed % 6)
    path = clean_path(pts, radii, limits)
    if path.segment_count < 2:
        pytest.skip('a single segment has no corner')
    batched = speeds_fast(path, Corners(path))
    scalar = speeds_fast(path, Corners(path), speculate=False)
    assert [np.array(x).tobytes() for x in batched] == [np.array(x).tobytes() for x in scalar]


@pytest.mark.parametrize('seed', range(12))
def test_fast_sweeps_batched_equal_scalar_with_corner_limits(seed, monkeypatch):
    # Pose paths bring per-corner limits (the true angular rates): the same comparison inside
    # plan_poses, once with every sweep step scalar.
    rng = np.random.default_rng(100 + seed)
    pts, radii, _ = _tricky_path(100 + seed, 3)
    axes = rng.normal(size=(len(pts), 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    turn = np.cumsum(rng.uniform(-1.0, 1.0, len(pts)))
    quats = np.hstack([axes * np.sin(0.5 * turn)[:, None], np.cos(0.5 * turn)[:, None]])
    angles = rng.choice([0.0, 0.1, 0.5], size=len(pts))
    limits = Limits([1.0, 0.8, 0.5, 1.5, 1.2, 2.0], [5.0, 4.0, 2.5, 8.0, 6.0, 9.0],
                    [50.0, 40.0, 25.0, 80.0, 70.0, 90.0])
    batched = plan_poses(pts, quats, radii, angles, limits, 'fast')
    from pickplace_ros.planner import sequencing

    real = sequencing.speeds_fast
    monkeypatch.setattr(sequencing, 'speeds_fast',
                        lambda path, corners: real(path, corners, speculate=False))
    from pickplace_ros.planner import blend_laws

    monkeypatch.setattr(blend_laws, 'speeds_fast', sequencing.speeds_fast)
    scalar = plan_poses(pts, quats, radii, angles, limits, 'fast')
    t = np.linspace(0.0, batched.duration, 501)
    assert batched.duration == scalar.duration
    for a, b in zip(batched.sample(t), scalar.sample(t)):
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_exact_row_sums_are_fsum():
    rng = np.random.default_rng(5)
    rows = rng.uniform(0.0, 1.0, (20000, 7)) * 10.0 ** rng.integers(-15, 4, (20000, 7))
    rows[rng.uniform(size=rows.shape) < 0.3] = 0.0
    # Exact ties and near ties of the rounding: where a naive sum and fsum part.
    rows[:200, 1] = rows[:200, 0] * 2.0 ** -53
    rows[200:400, 1] = rows[200:400, 0] * 2.0 ** -53 * (1.0 + 2.0 ** -40)
    rows[400:600, 2] = rows[400:600, 1] = rows[400:600, 0] * 2.0 ** -54
    rows[600:700] = 0.0
    expected = np.array([math.fsum(r) for r in rows.tolist()])
    assert exact_row_sums(rows).tobytes() == expected.tobytes()
    assert exact_row_sums(rows[:, :1]).tobytes() == rows[:, 0].tobytes()


def _members_reference(points, merge_colinear):
    """Return (first, group_max, per_input) as lists of lists would give them."""
    members = [list(g) for g in reduce_waypoints(points, merge_colinear)]
    first = [g[0] for g in members]

    def group_max(values):
        return np.array([max(values[min(g[0], g[-1]):max(g[0], g[-1]) + 1]) for g in members])

    def per_input(values):
        out = np.zeros(len(points))
        for value, g in zip(values, members):
            out[min(g[0], g[-1]):max(g[0], g[-1]) + 1] = value
        out[0] = out[-1] = 0.0
        return out
    return first, group_max, per_input


@pytest.mark.parametrize('merge_colinear', [True, False])
@pytest.mark.parametrize('seed', range(10))
def test_kept_waypoints_spread_like_the_lists(seed, merge_colinear):
    from pickplace_ros.planner.path import group_max, per_input

    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 40))
    pts = np.cumsum(rng.normal(size=(n, 2)), axis=0)
    dup = rng.uniform(size=n) < 0.3
    pts[1:][dup[1:]] = pts[:-1][dup[1:]]  # runs of duplicates
    mid = rng.uniform(size=n) < 0.2
    for i in np.flatnonzero(mid[1:-1]) + 1:
        pts[i] = 0.5 * (pts[i - 1] + pts[i + 1])  # straight-through points
    if np.allclose(pts, pts[0]):
        pts[-1] += 1.0
    values = rng.choice([0.0, -0.0, 0.1, 0.2], size=n).tolist()
    members = reduce_waypoints(pts, merge_colinear)
    first, ref_max, ref_spread = _members_reference(pts, merge_colinear)
    assert members.first.tolist() == first
    assert group_max(values, members).tobytes() == ref_max(values).tobytes()
    kept = rng.uniform(size=len(members))
    assert per_input(kept, members, n).tobytes() == ref_spread(kept.tolist()).tobytes()
    assert [members[i] for i in range(len(members))][-1][0] == first[-1]


@pytest.mark.parametrize('mode', ['fast', 'normal', 'stop'])
def test_intervals_group_the_pieces(mode):
    pts, radii, limits = _tricky_path(3, 3)
    traj = plan(pts, radii, limits, mode)
    out = []
    kinds = np.where(traj._blend, 'blend', 'segment')
    for kind, index, t0, d in zip(kinds.tolist(), traj._indices, traj._t0, traj._dur):
        if out and out[-1][0] == kind and out[-1][1] == index:
            out[-1][3] = t0 + d
        else:
            out.append([kind, index, t0, t0 + d])
    assert traj.intervals == [tuple(item) for item in out]
    assert len(traj.intervals) > 3


def test_corner_reaches_equal_the_scalar_corner():
    pts, radii, limits = _tricky_path(8, 3)
    path = clean_path(pts, radii, limits)
    corners = Corners(path)
    rng = np.random.default_rng(8)
    count = path.segment_count - 1
    v_in, v_out = rng.uniform(0.0, 1.0, count), rng.uniform(0.0, 1.0, count)
    d_in, d_out = corners.reaches(np.arange(count), v_in, v_out)
    for r in range(count):
        assert (d_in[r], d_out[r]) == corners.each[r + 1].reach(v_in[r], v_out[r])
    assert corners.each[0] is None and corners.each[count + 1] is None


def test_reach_margin_of_the_forward_guess_is_safe():
    # The batch trusts max_reachable_speed to reach v wherever the ramp to v is shorter than
    # the length by the margin; right at that margin (from below) it must.
    from pickplace_ros.planner.kernel import ramp_distance
    from pickplace_ros.planner.profile import max_reachable_speed
    from pickplace_ros.planner.sequencing import _GUESS_MARGIN

    rng = np.random.default_rng(9)
    for _ in range(5000):
        a, j = 10.0 ** rng.uniform(-1.0, 2.0), 10.0 ** rng.uniform(0.0, 3.0)
        u = rng.uniform(0.0, 2.0) * rng.choice([0.0, 1e-9, 1.0])
        v = u + 10.0 ** rng.uniform(-12.0, 0.5)
        v_max = v * rng.choice([1.0, 1.5])
        length = ramp_distance(u, v, a, j) / (1.0 - _GUESS_MARGIN)
        assert max_reachable_speed(u, length, v_max, a, j) >= v
