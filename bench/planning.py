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
Planning-time benchmark of the core planner (not a test: prints figures).

Plans random 3-D paths of 10 to 10,000 waypoints in "fast" mode and samples a
60 s trajectory at 1 kHz.  Run with ``python bench/planning.py``.

``python bench/planning.py --modes [--base ROOT]`` times instead 3-D paths and
6-D poses of 1,000 and 10,000 waypoints in every mode but ``optimal``
(:func:`mode_times`): per mode and size the 3-D and the pose time, their
ratio, and with ``--base`` the same for the tree at ROOT (an older checkout
of the repository), timed in alternation with this one in a worker process,
and new / old.  Times are CPU seconds of the planning process, best of
--rounds, so a shared machine's load weighs less.
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

# A worker times another tree's planner: its root goes first on the path.
_ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
if __name__ == '__main__' and '--worker' in sys.argv:
    _ROOT = sys.argv[sys.argv.index('--worker') + 1]
sys.path.insert(0, _ROOT)

from pickplace_ros.planner import Limits, plan, plan_poses  # noqa: E402, I202

#: The limits of every path here: x, y in m/s, m/s^2, m/s^3; z half as fast.
LIMITS = Limits([1.0, 1.0, 0.5], [5.0, 5.0, 2.5], [50.0, 50.0, 25.0])
#: The pose limits: LIMITS, then rx, ry, rz in rad/s, rad/s^2, rad/s^3.
POSE_LIMITS = Limits([1.0, 1.0, 0.5, 1.5, 1.2, 2.0], [5.0, 5.0, 2.5, 8.0, 6.0, 9.0],
                     [50.0, 50.0, 25.0, 80.0, 70.0, 90.0])
#: The modes and sizes of mode_times: every mode but optimal (bench/nlp.py times that one).
TIMED_MODES = ('fast', 'normal', 'special', 'stop')
TIMED_SIZES = (1000, 10000)


def random_path(n, rng):
    """Return (waypoints (n, 3), radii (n,)): a random walk with 0.05-0.5 m steps."""
    steps = rng.normal(size=(n, 3))
    steps *= (rng.uniform(0.05, 0.5, n) / np.linalg.norm(steps, axis=1))[:, None]
    pts = np.cumsum(steps, axis=0)
    return pts, rng.uniform(0.0, 0.1, n)


def random_poses(n, rng):
    """
    Return (positions (n, 3) m, quaternions (n, 4), radii (n,) m, angles (n,) rad).

    The positions and radii of random_path; the orientation turns about a
    random axis per pose by a random walk of angles (steps up to 0.5 rad).
    """
    pts, radii = random_path(n, rng)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    turn = np.cumsum(rng.uniform(-0.5, 0.5, n))
    quats = np.hstack([axes * np.sin(0.5 * turn)[:, None], np.cos(0.5 * turn)[:, None]])
    return pts, quats, radii, rng.uniform(0.0, 0.4, n)


def mode_cases(sizes=TIMED_SIZES, seed=11):
    """Return {(kind, n): (planner, arguments)}: one 3-D path and one pose path per size."""
    cases = {}
    for n in sizes:
        pts, radii = random_path(n, np.random.default_rng(seed + n))
        cases[('3-D', n)] = (plan, (pts, radii, LIMITS))
        cases[('poses', n)] = (plan_poses,
                               random_poses(n, np.random.default_rng(seed + n)) + (POSE_LIMITS,))
    return cases


def mode_times(sizes=TIMED_SIZES, modes=TIMED_MODES, rounds=1):
    """
    Return {'kind mode n': best CPU time in s} of plan (3-D) and plan_poses per mode and size.

    One call per case and round (two for paths below 1,000 waypoints), best
    of rounds; CPU time (time.process_time) of this process.
    """
    out = {}
    cases = mode_cases(sizes)
    for _ in range(rounds):
        for (kind, n), (fn, args) in cases.items():
            for mode in modes:
                best = np.inf
                for _ in range(1 if n >= 1000 else 2):
                    t0 = time.process_time()
                    fn(*args, mode)
                    best = min(best, time.process_time() - t0)
                key = f'{kind} {mode} {n}'
                out[key] = min(out.get(key, np.inf), best)
    return out


def _worker_times(root, sizes, modes):
    """Return mode_times of the tree at root, from a worker process (one round)."""
    cmd = [sys.executable, os.path.abspath(__file__), '--worker', root,
           '--sizes', ','.join(map(str, sizes)), '--modes', ','.join(modes)]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True,
                                     text=True).stdout.splitlines()[-1])


def compare_modes(sizes=TIMED_SIZES, modes=TIMED_MODES, rounds=3, base=None):
    """
    Time every mode on 3-D and pose paths (and the tree at base, alternating); print a table.

    Returns {'new': mode_times, 'old': the base tree's or None}, best of rounds.
    """
    new, old = {}, ({} if base else None)
    for r in range(rounds):
        # Alternate which tree goes first, so a slow spell of a shared machine hits both.
        order = ('new', 'old') if r % 2 == 0 else ('old', 'new')
        for side in order:
            if side == 'old' and base:
                got, into = _worker_times(base, sizes, modes), old
            elif side == 'new':
                got, into = mode_times(sizes, modes), new
            else:
                continue
            for key, value in got.items():
                into[key] = min(into.get(key, np.inf), value)
    head = f'{"mode":>8s} {"waypoints":>9s} {"3-D [s]":>9s} {"poses [s]":>9s} {"poses/3-D":>9s}'
    if base:
        head += f' {"old 3-D":>9s} {"old poses":>9s} {"old p/3-D":>9s} {"3-D new/old":>11s}'
        head += f' {"poses new/old":>13s}'
    print(head)
    for mode in modes:
        for n in sizes:
            t3, t6 = new[f'3-D {mode} {n}'], new[f'poses {mode} {n}']
            line = f'{mode:>8s} {n:9d} {t3:9.4f} {t6:9.4f} {t6 / t3:9.2f}'
            if base:
                o3, o6 = old[f'3-D {mode} {n}'], old[f'poses {mode} {n}']
                line += (f' {o3:9.4f} {o6:9.4f} {o6 / o3:9.2f} {t3 / o3:11.2f}'
                         f' {t6 / o6:13.2f}')
            print(line, flush=True)
    return {'new': new, 'old': old}


def modes_section(times, sizes=TIMED_SIZES, modes=TIMED_MODES):
    """Return the Markdown lines of the per-mode planning times (times: mode_times' dict)."""
    lines = [
        '### Planning time per mode, 3-D paths and poses',
        '',
        'Random 3-D walks and 6-D pose walks (`bench/planning.py --modes`, '
        '`random_poses`: the 3-D walk plus an orientation turning up to 0.5 rad per pose), '
        'CPU time of one `plan()` / `plan_poses()` call, best of 3 rounds.',
        '',
        '| mode | waypoints | 3-D [s] | poses [s] | poses / 3-D |',
        '|---|---:|---:|---:|---:|',
    ]
    for mode in modes:
        for n in sizes:
            t3, t6 = times[f'3-D {mode} {n}'], times[f'poses {mode} {n}']
            lines.append(f'| {mode} | {n} | {t3:.4f} | {t6:.4f} | {t6 / t3:.2f} |')
    return lines


def best_of(fn, repeat):
    """Return the smallest wall time of repeat calls of fn(), in s."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def fast_plan_segments(n=1000, seed=7):
    """
    Return the straight-line profiles of a fast plan of a random n-waypoint path.

    A list of (length m, v0 m/s, v1 m/s, vmax m/s, amax m/s^2, jmax m/s^3),
    one per segment piece of the plan, read off the sampled trajectory: the
    length between its end points, the speeds there and the per-axis limits
    projected on the segment's direction.
    """
    from pickplace_ros.planner.profile import track_limits

    pts, radii = random_path(n, np.random.default_rng(seed))
    traj = plan(pts, radii, LIMITS, 'fast')
    out = []
    for kind, k, t0, t1 in traj.intervals:
        if kind != 'segment':
            continue
        p, v = traj.sample(np.array([t0, t1]))[:2]
        direction = traj.waypoints[k + 1] - traj.waypoints[k]
        speeds = np.linalg.norm(v, axis=1)
        out.append((float(np.linalg.norm(p[1] - p[0])), float(speeds[0]), float(speeds[1]))
                   + track_limits(direction, LIMITS.velocity, LIMITS.acceleration, LIMITS.jerk))
    return out, traj


def segment_cost(n=1000, seed=7, repeat=3):
    """
    Time our 1-D segment solve against Ruckig's on the same profiles, in one run.

    The profiles are those of fast_plan_segments(n, seed). Ours is
    profile.segment_profile (the full seven-phase table, as the planner
    builds it) and profile.segment_duration (its duration only, what the
    speed search calls); Ruckig's is Ruckig.calculate of the 1-DOF problem
    with the same boundary speeds (inputs built beforehand, not timed).
    Returns a dict: segments, ours_us, duration_us and ruckig_us (best
    per-segment times, us), ratio and duration_ratio (ours / Ruckig),
    max_rel_diff (largest relative difference of the durations),
    ruckig_failed (profiles Ruckig rejected, left out of the comparison)
    and plan_us_per_segment (a whole fast plan over its
    segments, blends included).
    """
    import ruckig

    from pickplace_ros.planner.profile import segment_duration, segment_profile

    segs, _ = fast_plan_segments(n, seed)
    pts, radii = random_path(n, np.random.default_rng(seed))
    t_plan = best_of(lambda: plan(pts, radii, LIMITS, 'fast'), repeat)
    otg = ruckig.Ruckig(1)
    out = ruckig.Trajectory(1)
    inputs, kept, failed = [], [], 0
    for length, v0, v1, vmax, amax, jmax in segs:
        inp = ruckig.InputParameter(1)
        inp.current_position, inp.target_position = [0.0], [length]
        inp.current_velocity, inp.target_velocity = [v0], [v1]
        inp.current_acceleration = inp.target_acceleration = [0.0]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [vmax], [amax], [jmax]
        try:
            otg.calculate(inp, out)
        except ruckig.RuckigError:
            failed += 1
            continue
        inputs.append(inp)
        kept.append((length, v0, v1, vmax, amax, jmax))

    def ours():
        for args in kept:
            segment_profile(*args)

    def ours_duration():
        for args in kept:
            segment_duration(*args)

    def theirs():
        for inp in inputs:
            otg.calculate(inp, out)

    t_ours = best_of(ours, repeat)
    t_duration = best_of(ours_duration, repeat)
    t_theirs = best_of(theirs, repeat)
    diff = 0.0
    for args, inp in zip(kept, inputs):
        otg.calculate(inp, out)
        mine = segment_profile(*args).duration
        diff = max(diff, abs(mine - out.duration) / mine)
    count = max(len(kept), 1)
    return {'segments': len(segs), 'ours_us': t_ours / count * 1e6,
            'duration_us': t_duration / count * 1e6, 'ruckig_us': t_theirs / count * 1e6,
            'ratio': t_ours / t_theirs, 'duration_ratio': t_duration / t_theirs,
            'max_rel_diff': diff, 'ruckig_failed': failed,
            'plan_us_per_segment': t_plan / len(segs) * 1e6}


def main(argv=None):
    """Print planning time per size and the sampling time; return the figures as a dict."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--sizes', default='10,100,1000,10000')
    parser.add_argument('--mode', default='fast')
    parser.add_argument('--modes', nargs='?', const=','.join(TIMED_MODES), default=None,
                        help='time these modes (3-D and poses, --sizes default 1000,10000)')
    parser.add_argument('--base', default=None, help='with --modes: also time the tree here')
    parser.add_argument('--rounds', type=int, default=3)
    parser.add_argument('--worker', default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.modes is not None:
        modes = tuple(args.modes.split(','))
        sizes = (TIMED_SIZES if '--sizes' not in (argv or sys.argv)
                 else tuple(int(x) for x in args.sizes.split(',')))
        if args.worker:
            print(json.dumps(mode_times(sizes, modes)))
            return None
        return compare_modes(sizes, modes, args.rounds, args.base)
    rng = np.random.default_rng(7)
    limits = LIMITS
    results = {}
    print(f'{"waypoints":>10s} {"plan [s]":>10s} {"per waypoint [us]":>18s} {"motion [s]":>11s}')
    for n in (int(x) for x in args.sizes.split(',')):
        pts, radii = random_path(n, rng)
        traj = plan(pts, radii, limits, args.mode)
        dt = best_of(lambda: plan(pts, radii, limits, args.mode), 3)
        results[n] = dt
        print(f'{n:10d} {dt:10.4f} {dt / n * 1e6:18.1f} {traj.duration:11.2f}', flush=True)
    if 1000 in results and 10000 in results:
        print(f'growth 10,000 / 1,000 waypoints: {results[10000] / results[1000]:.2f}x')
    # A trajectory of about 60 s sampled at 1 kHz.
    n = 40
    while True:
        pts, radii = random_path(n, np.random.default_rng(3))
        traj = plan(pts, radii, limits, args.mode)
        if traj.duration >= 60.0:
            break
        n = int(n * 1.5)
    t_sample = best_of(lambda: traj.sample_uniform(1000.0), 3)
    count = len(traj.sample_uniform(1000.0)[0])
    print(f'sample_uniform at 1 kHz over {traj.duration:.1f} s ({count} samples): '
          f'{t_sample:.4f} s')
    results['sample'] = t_sample
    return results


if __name__ == '__main__':
    main()
