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
Planning time of the ``optimal`` mode against issue 11's targets (not a test: prints figures).

Two tables from one run: the examples and the two extra cases of issue 11
(motion times of ``fast`` and ``optimal``, planning CPU time, fallback), and
seeded random 3-D paths of 10, 30, 100 (``--sizes``) waypoints (the
planning-time benchmark's paths and limits, ``bench/planning.py``) with the
CPU time of ``optimal`` and of ``fast`` in the same run, their ratio and
the growth exponent between consecutive sizes (log t2/t1 / log n2/n1), and
the LPs and simplex iterations of one plan (``lp_solver.COUNTS``: counts,
the same on every machine).
Times are CPU seconds of this process (``time.process_time``) on one core
(BLAS threads pinned to 1), the smallest of ``--repeat`` plans for paths
of up to 10 waypoints; the targets are <= 50 ms for 10 waypoints and
<= 0.5 s for 100.  Motion times are computed, so they do not depend on the
machine; planning times do (ratios to ``fast`` in the same run are the
figures to compare across machines).

Run with ``python bench/optimal_speed.py`` (``--sizes 10,30,100,1000`` for the
1,000-waypoint path, which takes many minutes).
"""

import argparse
import os
import sys
import time

# One thread for BLAS (set before numpy loads): the target is for one core.
for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

from motion import suite  # noqa: E402
import numpy as np  # noqa: E402
from pickplace_ros.planner import lp_solver, plan  # noqa: E402
from planning import LIMITS, random_path  # noqa: E402

#: Issue 11's planning-time targets, s, by number of waypoints.
TARGETS = {10: 0.05, 100: 0.5}


def cpu_plan(pts, radii, limits, mode, repeat):
    """Return (trajectory, least CPU time of repeat plans in s, (LPs, simplex iterations))."""
    best, traj = np.inf, None
    for _ in range(repeat):
        before = dict(lp_solver.COUNTS)
        t0 = time.process_time()
        traj = plan(pts, radii, limits, mode)
        best = min(best, time.process_time() - t0)
        counts = tuple(lp_solver.COUNTS[k] - before[k] for k in ('lps', 'iterations'))
    return traj, best, counts


def example_rows(repeat):
    """Return one dict per example / issue case: name, n, fast, optimal (s), cpu (s), fallback."""
    rows = []
    for family, name, pts, radii, limits in suite(seeds=0):
        if family not in ('examples', 'issue'):
            continue
        fast = plan(pts, radii, limits, 'fast')
        best, cpu, counts = cpu_plan(pts, radii, limits, 'optimal', repeat)
        rows.append({'name': name, 'n': len(pts), 'fast': fast.duration,
                     'optimal': best.duration, 'cpu': cpu, 'fallback': best.fallback,
                     'lps': counts[0], 'iterations': counts[1]})
    return rows


def size_rows(sizes, repeat):
    """Return one dict per path size: n, cpu (optimal), cpu_fast (s), motion times, fallback."""
    rows = []
    for n in sizes:
        pts, radii = random_path(n, np.random.default_rng(n))
        reps = repeat if n <= 10 else 1
        fast, cpu_fast, _ = cpu_plan(pts, radii, LIMITS, 'fast', reps)
        best, cpu, counts = cpu_plan(pts, radii, LIMITS, 'optimal', reps)
        rows.append({'n': n, 'cpu': cpu, 'cpu_fast': cpu_fast, 'fast': fast.duration,
                     'optimal': best.duration, 'fallback': best.fallback,
                     'lps': counts[0], 'iterations': counts[1]})
        print(f'  {n} waypoints: {cpu:.2f} s', file=sys.stderr, flush=True)
    return rows


def tables(examples, sizes):
    """Return the Markdown lines of both tables."""
    lines = ['| case | N | fast [s] | optimal [s] | optimal/fast | planning [s] | LPs | '
             'simplex iterations | fallback |',
             '|---|---|---|---|---|---|---|---|---|']
    for r in examples:
        lines.append(f'| {r["name"]} | {r["n"]} | {r["fast"]:.4f} | {r["optimal"]:.4f} | '
                     f'{r["optimal"] / r["fast"]:.4f} | {r["cpu"]:.3f} | {r["lps"]} | '
                     f'{r["iterations"]} | {r["fallback"] or "-"} |')
    lines += ['', '| N | planning optimal [s] | planning fast [ms] | optimal/fast planning | '
              'target [s] | growth exponent | motion fast [s] | motion optimal [s] | LPs | '
              'simplex iterations |',
              '|---|---|---|---|---|---|---|---|---|---|']
    for i, r in enumerate(sizes):
        growth = '-'
        if i > 0:
            prev = sizes[i - 1]
            growth = f'{np.log(r["cpu"] / prev["cpu"]) / np.log(r["n"] / prev["n"]):.2f}'
        target = TARGETS.get(r['n'])
        lines.append(f'| {r["n"]} | {r["cpu"]:.3f} | {1e3 * r["cpu_fast"]:.2f} | '
                     f'{r["cpu"] / r["cpu_fast"]:.0f} | '
                     f'{"-" if target is None else f"{target:g}"} | {growth} | '
                     f'{r["fast"]:.3f} | {r["optimal"]:.3f} | {r["lps"]} | {r["iterations"]} |')
    return lines


def main(argv=None):
    """Run both tables and print them."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--sizes', default='10,30,100',
                        help='comma-separated numbers of waypoints of the random paths')
    parser.add_argument('--repeat', type=int, default=3,
                        help='plans per case of up to 10 waypoints (the least time counts)')
    args = parser.parse_args(argv)
    examples = example_rows(args.repeat)
    sizes = size_rows([int(n) for n in args.sizes.split(',') if n], args.repeat)
    print('\n'.join(tables(examples, sizes)))
    return examples, sizes


if __name__ == '__main__':
    main()
