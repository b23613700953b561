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
Motion-time benchmark: our modes against Ruckig stop-and-go, TOPP-RA, justblend (not a test).

For every case of a seeded suite (the worked examples, the two extra cases
of issue 11, zig-zags, long segments with small blends, random 3-D and 6-D
paths of 5-50 waypoints) it plans every mode of MODES, and computes

- Ruckig stop-and-go: one 1-DOF Ruckig rest-to-rest solve per segment of
  the input path on the track, with the per-axis limits projected on the
  segment's direction (min_i limit_i / |e_i|); it must equal ``stop``.
- TOPP-RA on the geometric path of our ``fast`` plan with the same
  per-axis velocity and acceleration limits and no jerk limit: a lower
  bound for that path. The path is the fast trajectory sampled densely and
  re-parametrised by arc length (exact tangent and curvature), split where
  the fast plan stops (a kink that any motion must stop at); each piece is
  parametrised rest to rest.
- justblend (PyPI, C++ core): its S-curve generator with our effective
  radii per corner, checked from samples like our plans.

The NLP references (true optima) are in bench/nlp.py and bench/references.py.
Run alone with ``python bench/motion.py`` (needs ruckig, toppra and justblend).
"""

import argparse
import logging
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from pickplace_ros.cli import load_problem  # noqa: E402
from pickplace_ros.planner import Limits, MODES, plan  # noqa: E402
from pickplace_ros.planner.path import clean_path  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
EXAMPLES = ('five_points_2d', 'seven_points_3d', 'zigzag')
#: Families in the order of the tables; each case is (family, name, waypoints, radii, Limits).
FAMILIES = ('examples', 'issue', 'zigzag', 'long', 'random3d', 'random6d')
#: Samples per polynomial piece of the fast plan for the TOPP-RA path (and its grid).
TOPPRA_PER_PIECE = 192
#: The coarser grid that TOPP-RA is run on too, to show how far the grid moves the bound.
TOPPRA_CHECK_PER_PIECE = 96


# --------------------------------------------------------------------------- the suite


def _zigzag(n, step, dim=2):
    """Return (n, dim) waypoints of a zig-zag with segments of length step*sqrt(2) (m)."""
    pts = np.zeros((n, dim))
    pts[:, 0] = step * np.arange(n)
    pts[1::2, 1] = step
    return pts


def walk(n, dim, step_lo, step_hi, rng):
    """Return (n, dim) waypoints of a random walk with step lengths in [step_lo, step_hi]."""
    steps = rng.normal(size=(n - 1, dim))
    steps *= (rng.uniform(step_lo, step_hi, n - 1) / np.linalg.norm(steps, axis=1))[:, None]
    return np.vstack([np.zeros(dim), np.cumsum(steps, axis=0)])


def _random_limits(dim, rng):
    """Return per-axis Limits: xyz in m/s, m/s^2, m/s^3, rotation axes (4-6) in rad units."""
    v = rng.uniform(0.5, 1.5, dim)
    a = rng.uniform(2.0, 10.0, dim)
    j = rng.uniform(20.0, 100.0, dim)
    if dim > 3:
        v[3:], a[3:], j[3:] = (rng.uniform(lo, hi, dim - 3) for lo, hi in
                               ((1.0, 2.0), (5.0, 10.0), (50.0, 100.0)))
    return Limits(v, a, j)


def suite(seeds=5):
    """
    Return the benchmark cases, seeded: a list of (family, name, waypoints, radii, Limits).

    waypoints: (N, D) in m (rad for axes 4-6), radii: (N,) in the same units.
    seeds: number of random paths per random family.
    """
    cases = []
    for name in EXAMPLES:
        pts, radii, limits = load_problem(os.path.join(ROOT, 'config', 'examples', name + '.yaml'))
        cases.append(('examples', name, pts, radii, limits))
    # The two cases of issue 11 that are not example files: a zig-zag of 7 waypoints with
    # 0.1 m steps (the fast plan takes 2.007 s, the issue's figure), and a pick-and-place
    # arch (up 0.2 m, across 0.4 m, down), radii 0.1 m.
    issue_limits = Limits([1.0] * 3, [5.0] * 3, [50.0] * 3)
    cases.append(('issue', 'zigzag-7', _zigzag(7, 0.1), np.full(7, 0.05),
                  Limits([1.0] * 2, [5.0] * 2, [50.0] * 2)))
    arch = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.2], [0.4, 0.0, 0.2], [0.4, 0.0, 0.0]])
    cases.append(('issue', 'arch', arch, np.array([0.0, 0.1, 0.1, 0.0]), issue_limits))
    zig_limits = Limits([1.0, 1.0], [10.0, 10.0], [100.0, 100.0])
    for step in (0.05, 0.1, 0.2):
        pts = _zigzag(21, step)
        # Blends of half a segment: the largest that leave no straight part.
        radii = np.full(len(pts), 0.5 * step * np.sqrt(2.0))
        cases.append(('zigzag', f'zigzag-21x{step:g}', pts, radii, zig_limits))
    long_limits = Limits([1.0, 1.0, 1.0], [5.0, 5.0, 5.0], [50.0, 50.0, 50.0])
    for seed in range(3):
        rng = np.random.default_rng(100 + seed)
        pts = walk(10, 3, 1.0, 3.0, rng)
        cases.append(('long', f'long-s{seed}', pts, rng.uniform(0.005, 0.02, len(pts)),
                      long_limits))
    for family, dim, base in (('random3d', 3, 200), ('random6d', 6, 300)):
        for seed in range(seeds):
            rng = np.random.default_rng(base + seed)
            n = int(rng.integers(5, 51))
            pts = walk(n, dim, 0.05, 0.5, rng)
            radii = rng.uniform(0.0, 0.15, n)
            cases.append((family, f'{family}-s{seed}-n{n}', pts, radii,
                          _random_limits(dim, rng)))
    return cases


# --------------------------------------------------------------------------- the peers


def _projected(limit, e):
    """Return min_i limit_i / |e_i| over the axes a unit direction e (D,) moves along."""
    used = np.abs(e) > 1e-12
    return float(np.min(np.asarray(limit, float)[used] / np.abs(e[used])))


def ruckig_stop_and_go(waypoints, limits):
    """
    Return (total time s, nudged) of stopping at every waypoint, one Ruckig 1-DOF solve each.

    waypoints: (N, D); segments of zero length are skipped. Each segment is
    solved on its track coordinate 0 -> length, at rest at both ends, with
    the per-axis limits projected on its direction. nudged: a list of the
    (length, v, a, j) that Ruckig refused until a was raised by a relative 1e-12.
    """
    import ruckig

    otg = ruckig.Ruckig(1)
    traj = ruckig.Trajectory(1)
    total, nudged = 0.0, []
    for q0, q1 in zip(waypoints[:-1], waypoints[1:]):
        d = np.asarray(q1, float) - np.asarray(q0, float)
        length = float(np.linalg.norm(d))
        if length == 0.0:
            continue
        e = d / length
        inp = ruckig.InputParameter(1)
        inp.current_position = [0.0]
        inp.target_position = [length]
        inp.current_velocity = inp.current_acceleration = [0.0]
        inp.target_velocity = inp.target_acceleration = [0.0]
        inp.max_velocity = [_projected(limits.velocity, e)]
        inp.max_acceleration = [_projected(limits.acceleration, e)]
        inp.max_jerk = [_projected(limits.jerk, e)]
        try:
            result = otg.calculate(inp, traj)
        except ruckig.RuckigError:
            # Ruckig 0.19.4 rejects some rest-to-rest moves whose optimum just reaches amax
            # and vmax together with no cruise (the zig-zag of 0.2 m steps hits it exactly);
            # raising amax by a relative 1e-12 gets its solution, changed by ~1e-12 s.
            # run.py reports each such segment and whether it is of that kind.
            inp.max_acceleration = [inp.max_acceleration[0] * (1.0 + 1e-12)]
            result = otg.calculate(inp, traj)
            nudged.append((length, inp.max_velocity[0], inp.max_acceleration[0] / (1.0 + 1e-12),
                           inp.max_jerk[0]))
        if result != ruckig.Result.Working:
            raise RuntimeError(f'ruckig: {result} on a segment of {length} m')
        total += traj.duration
    return total, nudged


def degenerate_rest_to_rest(length, v, a, j, rtol=1e-9):
    """
    Return True if a rest-to-rest move reaches a and v at the same instant with no cruise.

    That is v = a^2 / j (the jerk phases alone reach v) and length = v (v / a
    + a / j), the distance of accelerating to v and back to rest (m, m/s,
    m/s^2, m/s^3), both to a relative rtol.
    """
    return (abs(v - a * a / j) <= rtol * v
            and abs(length - v * (v / a + a / j)) <= rtol * length)


#: Samples per second of motion for the sample checks of justblend's output.
CHECK_RATE = 20000.0


def sample_checks(times, pos, vel, acc, points, radii, limits):
    """
    Check a sampled motion the way our trajectories are checked; return a dict of figures.

    times: (K,) s, uniform; pos, vel, acc: (K, D) as the generator reports
    them; points: (M, D) the waypoints; radii: (M,) the sphere radius at each
    (0 at the ends). Jerk is the finite difference of acc. Keys: peaks
    (v, a, j over the limits, largest over the axes), fd_dev (largest
    |finite difference of pos - vel| / vmax and of vel - acc over amax),
    off_path (m: the largest distance of a sample from the union of the
    straight segments and the spheres), ends (m: pick and place error),
    rest (largest |v|, |a| at both ends).
    """
    dt = np.diff(times)
    jerk = np.diff(acc, axis=0) / dt[:, None]
    peaks = (float(np.max(np.abs(vel) / limits.velocity)),
             float(np.max(np.abs(acc) / limits.acceleration)),
             float(np.max(np.abs(jerk) / limits.jerk)))
    v_fd = np.diff(pos, axis=0) / dt[:, None]
    a_fd = np.diff(vel, axis=0) / dt[:, None]
    mid_v = 0.5 * (vel[1:] + vel[:-1])
    mid_a = 0.5 * (acc[1:] + acc[:-1])
    fd_dev = (float(np.max(np.abs(v_fd - mid_v) / limits.velocity)),
              float(np.max(np.abs(a_fd - mid_a) / limits.acceleration)))
    off = np.full(len(pos), np.inf)
    for p0, p1 in zip(points[:-1], points[1:]):
        d = p1 - p0
        along = np.clip((pos - p0) @ d / (d @ d), 0.0, 1.0)
        off = np.minimum(off, np.linalg.norm(pos - p0 - along[:, None] * d, axis=1))
    for point, r in zip(points, radii):
        off = np.minimum(off, np.maximum(0.0, np.linalg.norm(pos - point, axis=1) - r))
    ends = float(max(np.max(np.abs(pos[0] - points[0])), np.max(np.abs(pos[-1] - points[-1]))))
    rest = float(max(np.max(np.abs(vel[[0, -1]])), np.max(np.abs(acc[[0, -1]]))))
    return {'peaks': peaks, 'fd_dev': fd_dev, 'off_path': float(np.max(off)), 'ends': ends,
            'rest': rest}


def justblend_plan(points, radii, limits, repeat=20):
    """
    Plan with justblend's S-curve generator; return a dict of figures.

    points: (M, D) cleaned waypoints (no duplicates, as our planner keeps
    them), radii: (M,) our effective blend radii there, used as justblend's
    per-corner ``blend_radii`` (its cut-back distance along each leg: the
    blend runs from W - r e_in to W + r e_out, inside our sphere of radius
    r), ``CornerHandling.HYBRID`` (blend where it can, stop elsewhere), its
    default Hermite blends (the jerk-limited ones). Keys: duration (s),
    plan_ms (best of repeat generations), corners (justblend's corner
    types: B blend, S stop), checks (sample_checks at CHECK_RATE).
    """
    import justblend

    gen = justblend.SCurveTrajectoryGenerator(points.shape[1])
    gen.set_limits(justblend.Limits(v_max=np.array(limits.velocity, float),
                                    a_max=np.array(limits.acceleration, float),
                                    j_max=np.array(limits.jerk, float)))
    gen.set_options(justblend.GenerationOptions(
        blend_radii=np.array(radii[1:-1], float),
        corner_handling=justblend.CornerHandling.HYBRID))
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        traj = gen.generate(points)
        best = min(best, time.perf_counter() - t0)
    duration = traj.duration()
    times = np.linspace(0.0, duration, max(2, int(duration * CHECK_RATE)) + 1)
    s = traj.samples(times)
    letters = {justblend.CornerType.BLEND: 'B', justblend.CornerType.STOP: 'S',
               justblend.CornerType.PASS: 'P'}
    corners = ''.join(letters.get(c, '') for c in traj.corner_types()[1:-1])
    return {'duration': duration, 'plan_ms': best * 1e3, 'corners': corners,
            'checks': sample_checks(np.asarray(s.t), np.asarray(s.q), np.asarray(s.qd),
                                    np.asarray(s.qdd), points, radii, limits)}


def _stop_times(traj):
    """Return the times (s) inside the motion where the plan is at rest (no blend between)."""
    out = []
    for prev, nxt in zip(traj.intervals[:-1], traj.intervals[1:]):
        if prev[0] == 'segment' and nxt[0] == 'segment':
            out.append(prev[3])
    return out


def _arc_length_path(traj, t0, t1, per_piece):
    """
    Return (toppra path, gridpoints) of traj's geometric path from time t0 to t1 (s).

    The path is parametrised by arc length s (m, rad for axes 4-6): s(t) is
    tabulated from traj sampled at per_piece points per polynomial piece
    (chord lengths; samples closer than 1e-9 are merged), and a position s
    maps back to a time on that table. At that time the position is
    traj's own; the derivatives are exact: the unit tangent dq/ds = v/|v|
    and the curvature d2q/ds2 = (a - (a.u) u) / |v|^2 inside blends, the
    segment's direction and zero on straight segments (where the plan starts
    or ends at rest and v/|v| is 0/0). The grid is the tabulated s.
    """
    from toppra.interpolator import AbstractGeometricPath

    times = np.unique(traj.dense_times(per_piece))
    times = times[(times >= t0) & (times <= t1)]
    pos = traj.sample(times)[0]
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    keep = np.concatenate(([True], step > 1e-9))
    s_table = np.concatenate(([0.0], np.cumsum(step)))[keep]
    t_table = times[keep]
    if t_table[-1] < times[-1]:  # keep the end exact
        t_table[-1] = times[-1]
    starts = np.array([iv[2] for iv in traj.intervals])
    kinds = np.array([iv[0] == 'segment' for iv in traj.intervals])
    dirs = np.zeros((len(traj.intervals), traj.waypoints.shape[1]))
    for i, (kind, k, _, _) in enumerate(traj.intervals):
        if kind == 'segment':
            d = traj.waypoints[k + 1] - traj.waypoints[k]
            dirs[i] = d / np.linalg.norm(d)

    class ArcLengthPath(AbstractGeometricPath):
        """traj between t0 and t1 as a toppra path in arc length."""

        def __call__(self, ss, order=0):
            scalar = np.ndim(ss) == 0
            t = np.interp(np.atleast_1d(np.asarray(ss, float)), s_table, t_table)
            p, v, a = traj.sample(t)[:3]
            if order == 0:
                out = p
            else:
                which = np.clip(np.searchsorted(starts, t, side='right') - 1, 0, len(starts) - 1)
                straight = kinds[which]
                speed = np.linalg.norm(v, axis=1)
                safe = np.where(straight | (speed == 0.0), 1.0, speed)
                u = np.where(straight[:, None], dirs[which], v / safe[:, None])
                if order == 1:
                    out = u
                else:
                    perp = a - np.sum(a * u, axis=1)[:, None] * u
                    out = np.where(straight[:, None], 0.0, perp / (safe ** 2)[:, None])
            return out[0] if scalar else out

        @property
        def dof(self):
            return traj.waypoints.shape[1]

        @property
        def path_interval(self):
            return np.array([0.0, s_table[-1]])

    return ArcLengthPath(), s_table


def toppra_lower_bound(traj, per_piece=TOPPRA_PER_PIECE):
    """
    Return (duration s, peak |v|/vmax, peak |a|/amax) of TOPP-RA on traj's geometric path.

    traj: our fast Trajectory. Between the stops of traj its path, in arc
    length with exact tangent and curvature (_arc_length_path, per_piece
    samples per polynomial piece), is parametrised by TOPP-RA rest to rest
    with the per-axis velocity and acceleration limits of traj and no jerk
    limit, on a grid at those samples. The peaks are checked on the
    returned trajectories (sampled at 2,000 points per piece) and say how
    well the grid holds the limits. Returns (nan, nan, nan) if TOPP-RA fails.
    """
    import toppra.algorithm
    import toppra.constraint

    logging.getLogger('toppra').setLevel(logging.ERROR)
    limits = traj.limits
    cuts = [0.0] + _stop_times(traj) + [traj.duration]
    total, peak_v, peak_a = 0.0, 0.0, 0.0
    for t0, t1 in zip(cuts[:-1], cuts[1:]):
        if t1 <= t0:
            continue
        path, grid = _arc_length_path(traj, t0, t1, per_piece)
        if len(grid) < 2:
            continue
        constraints = [toppra.constraint.JointVelocityConstraint(limits.velocity),
                       toppra.constraint.JointAccelerationConstraint(limits.acceleration)]
        algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid,
                                       parametrizer='ParametrizeConstAccel')
        out = algo.compute_trajectory(0.0, 0.0)
        if out is None:
            return float('nan'), float('nan'), float('nan')
        duration = float(out.path_interval[1])
        tt = np.linspace(0.0, duration, 2000)
        peak_v = max(peak_v, float(np.max(np.abs(out(tt, 1)) / limits.velocity)))
        peak_a = max(peak_a, float(np.max(np.abs(out(tt, 2)) / limits.acceleration)))
        total += duration
    return total, peak_v, peak_a


# --------------------------------------------------------------------------- the run


def run_case(family, name, pts, radii, limits):
    """
    Plan one case in every mode and compute its peers; return a dict of figures.

    Keys: family, name, n (waypoints), dim, one duration (s) per mode in
    MODES, plan_ms per mode, ruckig (s), ruckig_dev (|ruckig - stop| s),
    ruckig_nudged (segments Ruckig refused at first),
    toppra (s), toppra_v / toppra_a (peak ratios of the TOPP-RA result),
    toppra_coarse (s, on the TOPPRA_CHECK_PER_PIECE grid), justblend
    (justblend_plan's dict, on our cleaned waypoints and effective radii).
    """
    row = {'family': family, 'name': name, 'n': len(pts), 'dim': pts.shape[1], 'plan_ms': {}}
    trajs = {}
    for mode in MODES:
        t0 = time.perf_counter()
        trajs[mode] = plan(pts, radii, limits, mode)
        row['plan_ms'][mode] = (time.perf_counter() - t0) * 1e3
        row[mode] = trajs[mode].duration
    row['ruckig'], row['ruckig_nudged'] = ruckig_stop_and_go(pts, limits)
    row['ruckig_dev'] = abs(row['ruckig'] - row['stop'])
    row['toppra'], row['toppra_v'], row['toppra_a'] = toppra_lower_bound(trajs['fast'])
    row['toppra_coarse'] = toppra_lower_bound(trajs['fast'], TOPPRA_CHECK_PER_PIECE)[0]
    clean = clean_path(pts, radii, limits)
    row['justblend'] = justblend_plan(clean.points, np.asarray(clean.eps_in), limits)
    return row


def run(seeds=5, progress=print):
    """Run the whole suite; return the list of run_case rows (progress: a print function)."""
    rows = []
    cases = suite(seeds)
    for i, case in enumerate(cases):
        t0 = time.perf_counter()
        row = run_case(*case)
        rows.append(row)
        progress(f'  motion {i + 1:2d}/{len(cases)} {row["name"]:22s} fast {row["fast"]:7.3f} s '
                 + (f'optimal {row["optimal"]:7.3f} s ' if 'optimal' in row else '')
                 + f'stop {row["stop"]:7.3f} s TOPP-RA {row["toppra"]:7.3f} s '
                 f'justblend {row["justblend"]["duration"]:7.3f} s '
                 f'({time.perf_counter() - t0:.1f} s)')
    return rows


def _geomean(values):
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    return float(np.exp(np.mean(np.log(values)))) if values.size else float('nan')


def _ratio_keys(rows):
    """Return the (name, numerator, denominator) of the per-family ratios."""
    keys = [('fast/stop', 'fast', 'stop'), ('fast/normal', 'fast', 'normal'),
            ('fast/special', 'fast', 'special'), ('fast/TOPP-RA', 'fast', 'toppra'),
            ('fast/justblend', 'fast', 'justblend')]
    if rows and 'optimal' in rows[0]:
        keys += [('optimal/fast', 'optimal', 'fast'), ('optimal/justblend', 'optimal',
                                                       'justblend')]
    return keys


def _value(row, key):
    """Return a motion time (s) of a row: a mode, a peer (justblend's is a dict)."""
    return row[key]['duration'] if key == 'justblend' else row[key]


def family_summary(rows):
    """Return [(family, cases, {ratio: (geomean, min, max)})] per family and 'all'."""
    out = []
    for family in FAMILIES + ('all',):
        sel = [r for r in rows if family in ('all', r['family'])]
        if not sel:
            continue
        ratios = {}
        for key, num, den in _ratio_keys(rows):
            vals = np.array([_value(r, num) / _value(r, den) for r in sel])
            fin = vals[np.isfinite(vals)]
            ratios[key] = (_geomean(fin), float(fin.min()), float(fin.max()))
        out.append((family, len(sel), ratios))
    return out


def case_table(rows):
    """Return the per-case table as Markdown lines."""
    opt = bool(rows) and 'optimal' in rows[0]
    lines = ['| case | N | D | fast [s] | ' + ('optimal [s] | ' if opt else '')
             + 'normal [s] | special [s] | stop [s] | Ruckig s&g [s] | TOPP-RA [s] '
             '| justblend [s] | fast/stop | fast/normal | fast/TOPP-RA | fast/justblend |',
             '|---|---:|---:|---:|' + ('---:|' if opt else '') + '---:|' * 10]
    for r in rows:
        jb = r['justblend']['duration']
        lines.append(
            f'| {r["name"]} | {r["n"]} | {r["dim"]} | {r["fast"]:.3f} | '
            + (f'{r["optimal"]:.3f} | ' if opt else '')
            + f'{r["normal"]:.3f} | '
            f'{r["special"]:.3f} | {r["stop"]:.3f} | {r["ruckig"]:.3f} | {r["toppra"]:.3f} | '
            f'{jb:.3f} | {r["fast"] / r["stop"]:.3f} | {r["fast"] / r["normal"]:.3f} | '
            f'{r["fast"] / r["toppra"]:.3f} | {r["fast"] / jb:.3f} |')
    return lines


def summary_table(rows):
    """Return the per-family ratio table (geometric mean [min-max]) as Markdown lines."""
    keys = [key for key, _, _ in _ratio_keys(rows)]
    lines = ['| family | cases | ' + ' | '.join(keys) + ' |',
             '|---|---:|' + '---:|' * len(keys)]
    for family, count, ratios in family_summary(rows):
        cells = [f'{ratios[k][0]:.3f} [{ratios[k][1]:.3f}-{ratios[k][2]:.3f}]' for k in keys]
        lines.append(f'| {family} | {count} | ' + ' | '.join(cells) + ' |')
    return lines


def plot(rows, filename):
    """Plot every mode's and TOPP-RA's motion time over stop's, per case, into filename (PNG)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    keys = ['fast', 'normal', 'special', 'toppra', 'justblend']
    labels = ['fast', 'normal (Lloyd-Hayward)', 'special (Lloyd-Hayward)',
              'TOPP-RA on fast path (no jerk limit)', 'justblend']
    if rows and 'optimal' in rows[0]:
        keys.insert(1, 'optimal')
        labels.insert(1, 'optimal')
    x = np.arange(len(rows))
    width = 0.8 / len(keys)
    fig, ax = plt.subplots(figsize=(12, 4.5))
    for i, (key, label) in enumerate(zip(keys, labels)):
        ax.bar(x + (i - (len(keys) - 1) / 2) * width,
               [_value(r, key) / r['stop'] for r in rows], width, label=label)
    ax.axhline(1.0, color='k', lw=0.8, label='stop (= Ruckig stop-and-go)')
    ax.set_xticks(x)
    ax.set_xticklabels([r['name'] for r in rows], rotation=60, ha='right', fontsize=7)
    ax.set_ylabel('motion time / stop-mode time')
    ax.set_title('Motion time per mode across the suite (lower is faster)')
    top = max(_value(r, key) / r['stop'] for r in rows for key in keys)
    ax.set_ylim(0.0, 1.22 * top)
    ax.legend(fontsize=7, ncol=4, loc='upper center')
    fig.tight_layout()
    fig.savefig(filename, dpi=80)
    plt.close(fig)


def main(argv=None):
    """Run the suite and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--seeds', type=int, default=5)
    parser.add_argument('--plot', default='')
    args = parser.parse_args(argv)
    rows = run(args.seeds)
    print('\n'.join(case_table(rows)))
    print('\n'.join(summary_table(rows)))
    if args.plot:
        plot(rows, args.plot)
    return rows


if __name__ == '__main__':
    main()
