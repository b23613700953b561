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
"""

import argparse
import json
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

    def close(self):
        """End the worker."""
        self.process.stdin.close()
        self.process.wait()


def export(rev, folder):
    """Write the pickplace_ros package of git revision rev into folder."""
    archive = subprocess.run(['git', '-C', ROOT, 'archive', rev, 'pickplace_ros'],
                             check=True, capture_output=True).stdout
    subprocess.run(['tar', '-x', '-C', folder], input=archive, check=True)


def compare(base, head, rounds, only=None, clock='cpu'):
    """Return rows (case, mode, old s, new s, relative motion-time difference); only: modes."""
    with tempfile.TemporaryDirectory(prefix='compare_planning_') as tmp:
        old_tree = os.path.join(tmp, 'old')
        os.mkdir(old_tree)
        export(base, old_tree)
        new_tree = ROOT
        if head is not None:
            new_tree = os.path.join(tmp, 'new')
            os.mkdir(new_tree)
            export(head, new_tree)
        inputs = cases()
        case_file = os.path.join(tmp, 'cases.pickle')
        with open(case_file, 'wb') as f:
            pickle.dump(inputs, f)
        old, new = Worker(old_tree, case_file, clock), Worker(new_tree, case_file, clock)
        try:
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
        finally:
            old.close()
            new.close()


def main(argv=None):
    """Print the comparison table; return its rows."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('base', help='the git revision to compare against (old)')
    parser.add_argument('--head', default=None,
                        help='the new git revision (default: the working tree)')
    parser.add_argument('--rounds', type=int, default=5, help='best of this many rounds')
    parser.add_argument('--modes', default='', help='comma-separated modes (default: all)')
    parser.add_argument('--clock', choices=sorted(CLOCKS), default='cpu',
                        help="the worker's CPU time (default) or wall time")
    args = parser.parse_args(argv)
    rows = compare(args.base, args.head, args.rounds, [m for m in args.modes.split(',') if m],
                   args.clock)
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
        main()
