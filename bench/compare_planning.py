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
Planning time of this tree against a git revision, same paths, ratios in one run.

``python bench/compare_planning.py REV [--head REV2]`` exports the core
planner of REV (``git archive``) into a temporary folder and plans the same
seeded paths (3-D random walks of 10, 100, 1000 waypoints as bench/planning.py
draws them; 6-D poses of 100 and 1000 waypoints) in every mode both trees
know, each tree in its own worker process, the two in alternation (the
order flips every round, so a slow spell of a shared machine hits both),
best of --rounds (each round the fastest of enough calls to take 50 ms),
timed by the worker's CPU time unless --clock wall.
Prints old and new time per case, new/old, and the
relative difference of the motion times (plans identical to rounding give
~1e-15).  Without --head the new side is the working tree.  Run it under
``nice`` on a shared machine; it is a benchmark, not a test.

``python bench/compare_planning.py REV --digests [--head REV2]`` instead
checks that the two trees plan the same, bit for bit: :func:`digest_cases`
(seeded 3-D paths of 1 to 6 axes with awkward corners, pose paths with
duplicates, pure rotations and half turns, and the walks of
``bench/planning.py --modes`` at 1,000 and 10,000 waypoints) in every mode
both trees know (``--modes`` to choose), each plan reduced to a
:func:`plan_digest`; prints the mismatches and exits 1 if there is one.
test/test_planner_batches.py holds the digests of a subset as recorded on
the main branch.
"""

import argparse
import contextlib
import hashlib
import json
import math
import os
import pickle
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
#: 3-D path sizes and pose path sizes (waypoints).
PATH_SIZES = (10, 100, 1000)
POSE_SIZES = (100, 1000)
#: The clocks: CPU time of the worker (what a loaded, shared machine disturbs least), or wall.
CLOCKS = {'cpu': time.process_time, 'wall': time.perf_counter}
#: Plan calls per timing (the fastest counts) where one call is short: at least this long, s.
MIN_TIMING_S = 0.05


def orientations(n, rng):
    """Return (quaternions (n, 4) xyzw, blend angles (n,) rad): a random walk of rotations."""
    # On the unit sphere of quaternions: neighbours a few tenths of a rad apart.
    quats = np.cumsum(np.vstack([[0.0, 0.0, 0.0, 1.0], 0.15 * rng.normal(size=(n - 1, 4))]),
                      axis=0)
    return quats / np.linalg.norm(quats, axis=1)[:, None], rng.uniform(0.0, 0.3, n)


def cases():
    """Return [(name, kind, args)]: the seeded inputs, kind 'path' (plan) or 'poses'."""
    # Imported here, in the parent only: planning imports this tree's planner.
    sys.path.insert(0, HERE)
    from planning import random_path

    out = [(f'3-D {n}', 'path', random_path(n, np.random.default_rng(n))) for n in PATH_SIZES]
    for n in POSE_SIZES:
        rng = np.random.default_rng(10 * n)
        positions, radii = random_path(n, rng)
        quats, angles = orientations(n, rng)
        out.append((f'poses {n}', 'poses', (positions, quats, radii, angles)))
    return out


def tricky_path(seed, dim):
    """
    Return (waypoints (N, dim), radii (N,), limits (v, a, j) (dim,) each): awkward corners.

    A seeded walk of 3 to 59 waypoints with steps from 1e-6 m to 2 m, reversals
    and radii from 0 to 5 m, per-axis limits a decade apart.
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 60))
    steps = rng.normal(size=(n, dim))
    steps /= np.linalg.norm(steps, axis=1)[:, None]
    steps *= rng.choice([1e-6, 1e-3, 0.02, 0.3, 2.0], size=n)[:, None]
    flip = rng.uniform(size=n) < 0.15
    steps[1:][flip[1:]] = -steps[:-1][flip[1:]]  # reversals
    pts = np.cumsum(steps, axis=0)
    radii = rng.choice([0.0, 0.001, 0.05, 0.3, 5.0], size=n)
    scale = 10.0 ** rng.uniform(-1.0, 1.0, size=(3, dim))
    return pts, radii, (scale[0], 5.0 * scale[1], 50.0 * scale[2])


def tricky_poses(seed):
    """
    Return (positions (N, 3), quaternions (N, 4), radii (N,), angles (N,), limits (v, a, j)).

    The positions of tricky_path; orientations with pure translations, pure
    rotations in place, exact half turns and large turns, either sign and
    any norm; orientation zones from 0 to 3 rad; six per-axis limits.
    """
    rng = np.random.default_rng(1000 + seed)
    pts, radii, _ = tricky_path(1000 + seed, 3)
    n = len(pts)
    turn = rng.choice([0.0, 0.05, 0.5, math.pi, 2.5], size=n)
    turn[0] = 0.0
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    halves = np.hstack([axes * np.sin(0.5 * turn)[:, None], np.cos(0.5 * turn)[:, None]])
    quats = np.empty((n, 4))
    quats[0] = rng.normal(size=4)
    for i in range(1, n):
        v, w = halves[i, :3], halves[i, 3]
        q = quats[i - 1]
        # Hamilton product halves[i] * q: each step turns by turn[i] about axes[i].
        quats[i, :3] = w * q[:3] + q[3] * v + np.cross(v, q[:3])
        quats[i, 3] = w * q[3] - v @ q[:3]
    still = rng.uniform(size=n) < 0.2
    pts[1:][still[1:]] = pts[:-1][still[1:]]  # rotations in place
    quats *= rng.choice([-1.0, 1.0], size=(n, 1)) * rng.uniform(0.5, 2.0, size=(n, 1))
    angles = rng.choice([0.0, 0.01, 0.2, 0.5, 3.0], size=n)
    scale = 10.0 ** rng.uniform(-0.5, 0.5, size=(3, 6))
    base = np.array([1.0, 1.0, 1.0, 1.5, 1.5, 1.5])
    return pts, quats, radii, angles, (base * scale[0], 5.0 * base * scale[1],
                                       50.0 * base * scale[2])


#: Digest cases: seeds of tricky_path (dimension 1 + seed % 6) and of tricky_poses.
DIGEST_PATH_SEEDS = range(24)
DIGEST_POSE_SEEDS = range(16)
#: The walks of bench/planning.py timed per mode: their sizes (waypoints; not in optimal).
DIGEST_WALK_SIZES = (1000, 10000)


def digest_cases(path_seeds=DIGEST_PATH_SEEDS, pose_seeds=DIGEST_POSE_SEEDS,
                 walk_sizes=DIGEST_WALK_SIZES):
    """Return [(name, kind, args)]: kind 'path' (plan args) or 'poses' (plan_poses args)."""
    sys.path.insert(0, HERE)
    from planning import LIMITS, POSE_LIMITS, random_path, random_poses

    out = [(f'path {s}', 'path', tricky_path(s, 1 + s % 6)) for s in path_seeds]
    out += [(f'poses {s}', 'poses', tricky_poses(s)) for s in pose_seeds]

    def plain(limits):
        return limits.velocity, limits.acceleration, limits.jerk
    for n in walk_sizes:
        # As bench/planning.mode_cases draws them (seed 11 + n).
        walk = random_path(n, np.random.default_rng(11 + n))
        out.append((f'walk {n}', 'path', walk + (plain(LIMITS),)))
        poses = random_poses(n, np.random.default_rng(11 + n))
        out.append((f'walk poses {n}', 'poses', poses + (plain(POSE_LIMITS),)))
    return out


def plan_digest(planner, kind, args, mode):
    """
    Return the SHA-256 (hex) of everything a plan shows, sampled.

    planner: a tree's pickplace_ros.planner module; kind, args: a
    digest_cases entry; mode: the blend mode.  Hashed: the intervals, the
    duration, the piece boundaries, the waypoints and effective radii (and
    for poses the orientations, input indices and effective angles), and
    every field of the samples before the start, at every piece boundary
    and piece midpoint, on a 101-point grid, after the end, and at one
    scalar time.  A planning error is hashed as its message.
    """
    *inputs, limits = args
    try:
        if kind == 'path':
            traj = planner.plan(*inputs, planner.Limits(*limits), mode)
            arrays = [traj.waypoints, traj.effective_blend_radii]
        else:
            traj = planner.plan_poses(*inputs, planner.Limits(*limits), mode)
            arrays = [traj.positions, traj.orientations, traj.input_index,
                      traj.effective_blend_radii, traj.effective_blend_angles]
    except planner.PlanningError as exc:
        return hashlib.sha256(str(exc).encode()).hexdigest()
    h = hashlib.sha256(repr([(str(k), int(i), float(a), float(b))
                             for k, i, a, b in traj.intervals]).encode())
    tb = np.asarray(traj.piece_boundaries, dtype=float)
    t = np.concatenate(([-1.0], tb, 0.5 * (tb[:-1] + tb[1:]),
                        np.linspace(0.0, traj.duration, 101), [traj.duration + 1.0]))
    fields = list(traj.sample(t)) + list(traj.sample(0.37 * traj.duration))
    for x in arrays + [np.array([traj.duration]), tb] + fields:
        h.update(np.ascontiguousarray(x, dtype=float).tobytes())
    return h.hexdigest()


def worker(tree, case_file, clock):
    """Serve timings of tree's planner: read 'index mode calls' lines, answer JSON lines."""
    sys.path.insert(0, tree)
    import pickplace_ros.planner as planner

    now = CLOCKS[clock]

    assert os.path.abspath(planner.__file__).startswith(os.path.abspath(tree)), planner.__file__
    with open(case_file, 'rb') as f:
        inputs = pickle.load(f)
    path_limits = planner.Limits([1.0, 1.0, 0.5], [5.0, 5.0, 2.5], [50.0, 50.0, 25.0])
    pose_limits = planner.Limits([1.0, 1.0, 0.5, 2.0, 2.0, 2.0], [5.0, 5.0, 2.5, 10.0, 10.0, 10.0],
                                 [50.0, 50.0, 25.0, 100.0, 100.0, 100.0])
    print(json.dumps({'modes': list(planner.MODES)}), flush=True)
    for line in sys.stdin:
        if line.startswith('digest '):
            _, index, mode = line.split()
            _, kind, args = inputs[int(index)]
            print(json.dumps({'digest': plan_digest(planner, kind, args, mode)}), flush=True)
            continue
        index, mode, calls = line.split()
        _, kind, args = inputs[int(index)]
        if kind == 'path':
            call = lambda: planner.plan(*args, path_limits, mode)  # noqa: E731
        else:
            call = lambda: planner.plan_poses(*args, pose_limits, mode)  # noqa: E731
        best = np.inf
        for _ in range(int(calls)):
            start = now()
            traj = call()
            best = min(best, now() - start)
        print(json.dumps({'time': best, 'duration': float(traj.duration)}), flush=True)


class Worker:
    """One tree's worker process (see worker())."""

    def __init__(self, tree, case_file, clock):
        self.process = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), '--worker', tree, case_file, clock],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.modes = json.loads(self.process.stdout.readline())['modes']

    def time(self, index, mode, calls):
        """Return (s of the fastest of calls plan calls, motion time s) of case index in mode."""
        self.process.stdin.write(f'{index} {mode} {calls}\n')
        self.process.stdin.flush()
        answer = json.loads(self.process.stdout.readline())
        return answer['time'], answer['duration']

    def digest(self, index, mode):
        """Return the plan_digest of case index in mode."""
        self.process.stdin.write(f'digest {index} {mode}\n')
        self.process.stdin.flush()
        return json.loads(self.process.stdout.readline())['digest']

    def close(self):
        """End the worker."""
        self.process.stdin.close()
        self.process.wait()


def export(rev, folder):
    """Write the pickplace_ros package of git revision rev into folder."""
    archive = subprocess.run(['git', '-C', ROOT, 'archive', rev, 'pickplace_ros'],
                             check=True, capture_output=True).stdout
    subprocess.run(['tar', '-x', '-C', folder], input=archive, check=True)


@contextlib.contextmanager
def workers(base, head, inputs, clock='cpu'):
    """Yield (old, new): Workers of the trees of git revision base and head (None: this tree)."""
    with tempfile.TemporaryDirectory(prefix='compare_planning_') as tmp:
        old_tree = os.path.join(tmp, 'old')
        os.mkdir(old_tree)
        export(base, old_tree)
        new_tree = ROOT
        if head is not None:
            new_tree = os.path.join(tmp, 'new')
            os.mkdir(new_tree)
            export(head, new_tree)
        case_file = os.path.join(tmp, 'cases.pickle')
        with open(case_file, 'wb') as f:
            pickle.dump(inputs, f)
        old, new = Worker(old_tree, case_file, clock), Worker(new_tree, case_file, clock)
        try:
            yield old, new
        finally:
            old.close()
            new.close()


def compare(base, head, rounds, only=None, clock='cpu'):
    """Return rows (case, mode, old s, new s, relative motion-time difference); only: modes."""
    inputs = cases()
    with workers(base, head, inputs, clock) as (old, new):
        modes = [m for m in new.modes if m in old.modes and (not only or m in only)]
        best, duration, calls = {}, {}, {}
        for r in range(rounds):
            for index, (name, _, _) in enumerate(inputs):
                for mode in modes:
                    key = (name, mode)
                    if key not in calls:  # sized once, from a first call of the old tree
                        one = old.time(index, mode, 1)[0]
                        calls[key] = max(1, int(MIN_TIMING_S / max(one, 1e-9)))
                    pair = (old, new) if r % 2 == 0 else (new, old)
                    for side in pair:
                        t, d = side.time(index, mode, calls[key])
                        best[key, side] = min(best.get((key, side), np.inf), t)
                        duration[key, side] = d
        return [(name, mode, best[(name, mode), old], best[(name, mode), new],
                 abs(duration[(name, mode), new] / duration[(name, mode), old] - 1.0))
                for name, _, _ in inputs for mode in modes]


def compare_digests(base, head, only=None):
    """Return (plans compared, [(case, mode)] whose digests differ); only: modes."""
    inputs = digest_cases()
    with workers(base, head, inputs) as (old, new):
        modes = [m for m in new.modes if m in old.modes and (not only or m in only)]
        count, differ = 0, []
        for index, (name, _, _) in enumerate(inputs):
            for mode in modes:
                if mode == 'optimal' and name.startswith('walk'):
                    continue  # minutes per plan at these sizes
                count += 1
                if old.digest(index, mode) != new.digest(index, mode):
                    differ.append((name, mode))
        return count, differ


def main(argv=None):
    """Print the comparison table and return its rows (--digests: print, return 0 or 1)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('base', help='the git revision to compare against (old)')
    parser.add_argument('--head', default=None,
                        help='the new git revision (default: the working tree)')
    parser.add_argument('--rounds', type=int, default=5, help='best of this many rounds')
    parser.add_argument('--modes', default='', help='comma-separated modes (default: all)')
    parser.add_argument('--clock', choices=sorted(CLOCKS), default='cpu',
                        help="the worker's CPU time (default) or wall time")
    parser.add_argument('--digests', action='store_true',
                        help='compare plan digests instead of times (exit status 1 if any differ)')
    args = parser.parse_args(argv)
    only = [m for m in args.modes.split(',') if m]
    if args.digests:
        count, differ = compare_digests(args.base, args.head, only)
        print(f'old: {args.base}, new: {args.head or "working tree"}: {count} plans, '
              f'{len(differ)} differ' + ''.join(f'\n  {name} {mode}' for name, mode in differ))
        return 1 if differ else 0
    rows = compare(args.base, args.head, args.rounds, only, args.clock)
    print(f'old: {args.base}, new: {args.head or "working tree"}; best of {args.rounds} rounds, '
          f'{args.clock} time')
    print(f'{"case":12s} {"mode":8s} {"old [ms]":>10s} {"new [ms]":>10s} {"new/old":>8s} '
          f'{"|motion time new/old - 1|":>26s}')
    for name, mode, t_old, t_new, diff in rows:
        print(f'{name:12s} {mode:8s} {t_old * 1e3:10.3f} {t_new * 1e3:10.3f} '
              f'{t_new / t_old:8.3f} {diff:26.1e}')
    return rows


if __name__ == '__main__':
    if len(sys.argv) == 5 and sys.argv[1] == '--worker':
        worker(*sys.argv[2:])
    else:
        result = main()
        sys.exit(result if isinstance(result, int) else 0)
