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
The true optima (bench/nlp.py) on a subset of the suite, and the tables against them.

The NLPs take seconds to minutes per case, so they run on NLP_CASES only
(the three example files, the two extra cases of issue 11, a zig-zag of 21
waypoints, the smallest random 3-D and 6-D walk), two cases at a time.
Every solve must converge and every solution must pass its checks
(bench/nlp.py raises otherwise, and so does the bench); grid convergence
to CONVERGED is reported, not required. justblend runs on every case
(motion.run_case); its tables are here too.

Command line (the motion suite and the NLP cases in one run, no report
written): ``python bench/references.py [--cases a,b,...]``.
"""

import argparse
import multiprocessing
import time

import motion
import nlp
import numpy as np
from pickplace_ros.planner import MODES

#: The cases the NLP references are solved for (names of motion.suite()).
NLP_CASES = ('five_points_2d', 'seven_points_3d', 'zigzag', 'zigzag-7', 'arch',
             'zigzag-21x0.05', 'random3d-s0-n6', 'random6d-s0-n7')
#: The modes whose own path is re-timed by the fixed-path NLP.
FIXED_MODES = tuple(m for m in ('fast', 'optimal') if m in MODES)


def _summary(res):
    """Return the picklable figures of an nlp.refine result."""
    return {key: res[key] for key in ('duration', 'raw_duration', 'grids', 'converged',
                                      'stretch', 'checks')}


def solve_case(case):
    """
    Solve the references of one case; return a dict (worker of run()).

    case: (name, waypoints, radii, Limits). Keys: name, fixed ({mode:
    summary} for FIXED_MODES), free (summary), seconds. A summary holds
    duration (s, the verified solution on the finest grid), raw_duration,
    grids [(intervals, T, iterations, solve s)], converged, stretch, checks.
    """
    name, pts, radii, limits = case
    t0 = time.perf_counter()

    def progress(text):
        print(f'      [{name}] {text.strip()}', flush=True)

    out = {'name': name, 'fixed': {}}
    for mode in FIXED_MODES:
        res = nlp.references(pts, radii, limits, mode, which=('fixed',), progress=progress)
        out['fixed'][mode] = _summary(res['fixed'])
    res = nlp.references(pts, radii, limits, 'fast', which=('free',), progress=progress)
    out['free'] = _summary(res['free'])
    out['seconds'] = time.perf_counter() - t0
    return out


def run(seeds=5, progress=print, workers=2, names=NLP_CASES):
    """Solve the references of the cases `names` in `workers` processes; {name: solve_case}."""
    cases = [(name, pts, radii, limits) for _, name, pts, radii, limits in motion.suite(seeds)
             if name in names]
    out = {}
    with multiprocessing.get_context('fork').Pool(workers) as pool:
        for res in pool.imap_unordered(solve_case, cases):
            out[res['name']] = res
            fixed = ', '.join(f'fixed ({mode} path) {res["fixed"][mode]["duration"]:.4f} s'
                              for mode in FIXED_MODES)
            progress(f'  NLP {len(out)}/{len(cases)} {res["name"]:16s} {fixed}, free geometry '
                     f'{res["free"]["duration"]:.4f} s ({res["seconds"]:.0f} s)')
    return {name: out[name] for name in names if name in out}


def _geomean(values):
    return float(np.exp(np.mean(np.log(np.asarray(values, float)))))


def ratios(rows, refs):
    """
    Return {key: (geometric mean, min, max)} of the motion-time ratios.

    Keys: 'fast/fixed', 'fast/free' (over the NLP cases), 'fast/justblend'
    (over every case), and with the optimal mode 'optimal/fixed' (against
    the fixed-path optimum on optimal's own path), 'optimal/free',
    'optimal/justblend'.
    """
    by_name = {r['name']: r for r in rows}
    values = {}
    for name, ref in refs.items():
        row = by_name[name]
        for mode in FIXED_MODES:
            values.setdefault(f'{mode}/fixed', []).append(row[mode]
                                                          / ref['fixed'][mode]['duration'])
            values.setdefault(f'{mode}/free', []).append(row[mode] / ref['free']['duration'])
    for row in rows:
        for mode in FIXED_MODES:
            values.setdefault(f'{mode}/justblend', []).append(
                row[mode] / row['justblend']['duration'])
    return {key: (_geomean(v), float(min(v)), float(max(v))) for key, v in values.items()}


def nlp_table(rows, refs):
    """Return the Markdown table of the modes against the NLP references, per case."""
    by_name = {r['name']: r for r in rows}
    modes = FIXED_MODES
    head = (['case', 'N', 'D'] + [f'{m} [s]' for m in modes] + ['justblend [s]']
            + [f'fixed-path NLP, {m} path [s]' for m in modes] + ['free-geometry NLP [s]']
            + [f'{m}/fixed' for m in modes] + [f'{m}/free' for m in modes])
    lines = ['| ' + ' | '.join(head) + ' |', '|---|' + '---:|' * (len(head) - 1)]
    for name, ref in refs.items():
        r = by_name[name]
        cells = [name, str(r['n']), str(r['dim'])]
        cells += [f'{r[m]:.4f}' for m in modes] + [f'{r["justblend"]["duration"]:.4f}']
        cells += [f'{ref["fixed"][m]["duration"]:.4f}' for m in modes]
        cells += [f'{ref["free"]["duration"]:.4f}']
        cells += [f'{r[m] / ref["fixed"][m]["duration"]:.4f}' for m in modes]
        cells += [f'{r[m] / ref["free"]["duration"]:.4f}' for m in modes]
        lines.append('| ' + ' | '.join(cells) + ' |')
    stats = ratios(rows, refs)
    cells = ['geometric mean [min-max]', '', ''] + [''] * (2 * len(modes) + 2)
    cells += [f'{stats[f"{m}/fixed"][0]:.4f} [{stats[f"{m}/fixed"][1]:.3f}-'
              f'{stats[f"{m}/fixed"][2]:.3f}]' for m in modes]
    cells += [f'{stats[f"{m}/free"][0]:.4f} [{stats[f"{m}/free"][1]:.3f}-'
              f'{stats[f"{m}/free"][2]:.3f}]' for m in modes]
    lines.append('| ' + ' | '.join(cells) + ' |')
    return lines


def grid_table(refs):
    """Return the Markdown table of the grid-convergence evidence and the checks."""
    lines = ['| case | NLP | T per grid: intervals T [s] | moved last | converged (< 0.1 %) '
             '| slowed by | peak v, a, j / limit | FD dev. v, a | geometry [m] | solve [s] |',
             '|---|---|---|---:|---|---:|---|---|---:|---:|']
    for name, ref in refs.items():
        items = [(f'fixed ({m} path)', ref['fixed'][m]) for m in FIXED_MODES]
        items.append(('free geometry', ref['free']))
        for label, res in items:
            grids = res['grids']
            moved = (abs(grids[-1][1] - grids[-2][1]) / grids[-1][1]) if len(grids) > 1 else 0
            chk = res['checks']
            geometry = chk.get('geometry', chk.get('path_dev', 0.0))
            lines.append(
                f'| {name} | {label} | '
                + '; '.join(f'{n} {T:.5f}' for n, T, _, _ in grids)
                + f' | {moved:.2%} | {"yes" if res["converged"] else "no"} | '
                f'{res["stretch"] - 1:.1e} | '
                + ', '.join(f'{x:.6f}' for x in chk['peaks'])
                + ' | ' + ', '.join(f'{x:.0e}' for x in chk['fd_dev'])
                + f' | {geometry:.0e} | {sum(g[3] for g in grids):.0f} |')
    return lines


def justblend_table(rows):
    """Return the Markdown table of justblend against our modes on every case."""
    modes = FIXED_MODES
    lines = ['| case | justblend [s] | corners | ' + ' | '.join(f'{m}/justblend' for m in modes)
             + ' | planning justblend / fast [ms] | peak v, a, j / limit - 1 | off path [m] '
             '| FD dev. v, a |',
             '|---|---:|---|' + '---:|' * len(modes) + '---|---|---:|---|']
    for r in rows:
        jb = r['justblend']
        chk = jb['checks']
        lines.append(
            f'| {r["name"]} | {jb["duration"]:.4f} | {jb["corners"]} | '
            + ' | '.join(f'{r[m] / jb["duration"]:.4f}' for m in modes)
            + f' | {jb["plan_ms"]:.3f} / {r["plan_ms"]["fast"]:.2f} | '
            + ', '.join(f'{x - 1:+.0e}' for x in chk['peaks'])
            + f' | {chk["off_path"]:.0e} | ' + ', '.join(f'{x:.0e}' for x in chk['fd_dev'])
            + ' |')
    return lines


def main(argv=None):
    """Run the motion suite and the NLP cases; print the tables against the optima."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--seeds', type=int, default=5, help='random paths per random family')
    parser.add_argument('--cases', default=','.join(NLP_CASES),
                        help='comma-separated suite cases to solve the NLP references for')
    parser.add_argument('--workers', type=int, default=2, help='NLP cases solved at a time')
    args = parser.parse_args(argv)
    rows = motion.run(args.seeds)
    refs = run(args.seeds, names=tuple(name for name in args.cases.split(',') if name),
               workers=args.workers)
    print('\n'.join(nlp_table(rows, refs)))
    for key, (mean, low, high) in ratios(rows, refs).items():
        print(f'{key}: geometric mean {mean:.4f} [{low:.4f}-{high:.4f}]')
    print('planning [ms]: ' + ', '.join(
        f'{r["name"]} ' + '/'.join(f'{r["plan_ms"][m]:.0f}' for m in FIXED_MODES)
        for r in rows) + ' (' + '/'.join(FIXED_MODES) + ', wall clock)')
    return 0


if __name__ == '__main__':
    main()
