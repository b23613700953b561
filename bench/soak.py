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
A seeded random campaign verifying plans from their samples: python bench/soak.py.

Each seed draws one request: 2-50 waypoints, 1-6 axes or 6-D poses, per-axis
limits differing up to 100x between axes, blend radii from 0 to beyond the
segment lengths, and degenerate geometry (colinear runs, reversals,
duplicates, 180-degree turns).  It is planned in every mode of MODES
('optimal' only on every OPTIMAL_EVERY-th seed: its LPs take ~95 % of such a
seed's time, ~65 % of the campaign's) and each trajectory is checked with
test/trajcheck.py from its samples (limits, continuity, endpoints,
derivatives, geometry against the request's radii; check_pose_all for
poses), and the motion times of the plans already made compared (fast <=
stop, optimal <= fast: nothing is planned twice).

Each trajectory is sampled once (trajcheck.shared_times: the uniform grid,
the piece boundaries and the continuity probes in one call) and every check
reads those samples.  The limits, continuity and derivatives are checked at
CHECK_RATE and at every piece boundary, the geometry at every
GEOMETRY_EVERY-th uniform sample, the last and every piece boundary.

Runs on all cores (multiprocessing; each worker imports once and runs seeds
until the end), prints a progress line, appends each finished seed to a
state file (JSON lines; a rerun skips those seeds, a last line cut short is
redone) and prints a summary: trajectories, samples, the worst ratio per
check (peak / limit overall and per rate, fast / stop, optimal / fast), the
seeds of any failure and this run's wall time and rate.  SIGTERM or Ctrl-C
stop it cleanly (the finished seeds kept, the summary printed).

    python bench/soak.py --seeds 0:100000 --state soak_state.jsonl [--processes N]
        [--optimal-every K]
"""

import argparse
import functools
import json
import multiprocessing
import os
import signal
import sys
import time
import traceback

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))
import trajcheck  # noqa: E402  (the test helpers: one copy of every check)
from pickplace_ros.planner import MODES, plan, plan_poses  # noqa: E402, I100

#: Slack on the motion-time comparisons (relative): rounding of the speed sweeps.
TIME_SLACK = 1e-9
#: Uniform sampling rate of the checks (Hz), plus every piece boundary.
CHECK_RATE = 1000.0
#: The geometry is checked at every GEOMETRY_EVERY-th uniform sample (250 Hz) and every
#: piece boundary (where each blend starts and ends).  No sampling rate bounds the geometry
#: between samples (1 kHz did not either); this one keeps every piece's ends and a sample
#: every 4 ms, at most 4 mm of travel at 1 m/s.  The limits keep CHECK_RATE: a coarser grid
#: would not bound them (the Lloyd-Hayward blends are of degree 6 in time, the angular rates
#: not polynomial), and the finite-difference checks' error bounds grow with the step.
GEOMETRY_EVERY = 4
#: 'optimal' is planned and checked on the seeds divisible by this (1: every seed).
OPTIMAL_EVERY = 20
#: The per-seed worst ratios, each the largest over the seed's trajectories (0.0: none).
RATIOS = ('limit', 'velocity', 'acceleration', 'jerk', 'fast_over_stop', 'optimal_over_fast')


def draw_path(rng, n, dim):
    """Return (n, dim) waypoints with degenerate geometry mixed in."""
    pts = rng.uniform(-1.0, 1.0, size=(n, dim)) * rng.choice([0.01, 0.1, 1.0])
    for i in range(1, n):
        kind = rng.uniform()
        if kind < 0.08:
            pts[i] = pts[i - 1]                                   # duplicate
        elif kind < 0.16 and i >= 2:
            pts[i] = pts[i - 1] + rng.uniform(0.1, 2.0) * (pts[i - 1] - pts[i - 2])  # colinear
        elif kind < 0.24 and i >= 2:
            pts[i] = pts[i - 1] - rng.uniform(0.1, 2.0) * (pts[i - 1] - pts[i - 2])  # 180 turn
        elif kind < 0.30 and i >= 2:
            pts[i] = pts[i - 2]                                   # reversal onto the last
    if np.abs(pts - pts[0]).max() <= 1e-6:
        pts[-1] += 0.3
    return pts


def draw_case(seed):
    """Return (kind, waypoints, quaternions or None, radii, angles or None, limits)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 51))
    pose = rng.uniform() < 0.25
    dim = 6 if pose else int(rng.integers(1, 7))
    pts = draw_path(rng, n, 3 if pose else dim)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    scale = float(np.median(seg[seg > 0])) if np.any(seg > 0) else 1.0
    radii = rng.uniform(0.0, 1.0, n) * scale * rng.choice([0.0, 0.1, 0.5, 2.0])
    limits = trajcheck.random_limits(rng, dim, rng.uniform(0.2, 2.0), 100.0)
    if not pose:
        return 'path', pts, None, radii, None, limits
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    turn = np.cumsum(rng.uniform(-1.0, 1.0, n)) * rng.choice([0.0, 0.3, 1.5])
    quats = np.hstack([axes * np.sin(0.5 * turn)[:, None], np.cos(0.5 * turn)[:, None]])
    angles = rng.uniform(0.0, 0.6, n) * rng.choice([0.0, 1.0])
    return 'poses', pts, quats, radii, angles, limits


def run_seed(seed, optimal_every=OPTIMAL_EVERY):
    """
    Plan and check one seed in every mode; return its result dict (JSON-serialisable).

    'optimal' only if seed % optimal_every == 0 (result key 'optimal').
    """
    out = {'seed': seed, 'trajectories': 0, 'samples': 0, 'failures': [],
           **dict.fromkeys(RATIOS, 0.0), 'optimal': seed % optimal_every == 0}
    kind, pts, quats, radii, angles, limits = draw_case(seed)
    durations = {}
    ratios = {}   # peak / limit per rate (velocity, acceleration, jerk) over the modes
    for mode in MODES:
        if mode == 'optimal' and not out['optimal']:
            continue
        try:
            if kind == 'path':
                traj = plan(pts, radii, limits, mode=mode)
                worst = trajcheck.check_all(traj, pts, radii, limits, CHECK_RATE, GEOMETRY_EVERY,
                                            ratios=ratios)
            else:
                traj = plan_poses(pts, quats, radii, angles, limits, mode=mode)
                worst = trajcheck.check_pose_all(traj, pts, quats, limits, CHECK_RATE,
                                                 GEOMETRY_EVERY, ratios=ratios)
            out['limit'] = max(out['limit'], worst)
            out['trajectories'] += 1
            out['samples'] += int(traj.duration * CHECK_RATE) + len(traj.piece_boundaries)
            durations[mode] = traj.duration
        except Exception as exc:  # a failure of any kind is a finding: keep the seed
            out['failures'].append(f'{mode}: {type(exc).__name__}: {exc}'[:400])
            out['traceback'] = traceback.format_exc()[-2000:]
    out.update(ratios)
    for key, small, large in (('fast_over_stop', 'fast', 'stop'),
                              ('optimal_over_fast', 'optimal', 'fast')):
        if small in durations and large in durations and durations[large] > 0.0:
            ratio = durations[small] / durations[large]
            out[key] = ratio
            if ratio > 1.0 + TIME_SLACK:
                out['failures'].append(f'{small} slower than {large}: ratio {ratio:.12g}')
    return out


def summarise(results):
    """Return the summary dict of result dicts."""
    return {'seeds': len(results),
            'optimal_seeds': sum(1 for r in results if r.get('optimal', True)),
            'trajectories': sum(r['trajectories'] for r in results),
            'samples': sum(r['samples'] for r in results),
            # Records of before the per-rate ratios lack those keys: 0.0 (unknown) there.
            'worst': {key: max((r.get(key, 0.0) for r in results), default=0.0)
                      for key in RATIOS},
            'failed_seeds': sorted(r['seed'] for r in results if r['failures'])}


def load_state(path):
    """Return the result dicts already in the state file (none if it does not exist)."""
    if not path or not os.path.exists(path):
        return []
    with open(path) as handle:
        return [json.loads(line) for line in handle if line.strip()]


def cut_partial_line(path):
    """Truncate the state file after its last complete line (a run killed mid-write)."""
    if not path or not os.path.exists(path):
        return
    with open(path, 'rb+') as handle:
        data = handle.read()
        if data and not data.endswith(b'\n'):
            handle.truncate(data.rfind(b'\n') + 1)


def _worker_init():
    """Leave SIGTERM to its default in the workers: the parent stops them (Pool.terminate)."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _interrupt(signum, frame):
    """Turn SIGTERM into KeyboardInterrupt: the campaign stops cleanly and summarises."""
    raise KeyboardInterrupt


def campaign(seeds, state=None, processes=None, progress=True, optimal_every=OPTIMAL_EVERY):
    """
    Run the seeds not yet in the state file; return the summary of all of them.

    seeds: iterable of ints; state: path of the JSON-lines state file (or
    None: nothing kept); processes: worker count (default all cores);
    optimal_every: 'optimal' on the seeds divisible by it.
    """
    cut_partial_line(state)
    done = load_state(state)
    finished = {r['seed'] for r in done}
    todo = [s for s in seeds if s not in finished]
    start = time.monotonic()
    handle = open(state, 'a') if state else None
    work = functools.partial(run_seed, optimal_every=optimal_every)
    trajectories = k = 0
    interrupted = False
    try:
        with multiprocessing.Pool(processes or os.cpu_count(), _worker_init) as pool:
            for k, result in enumerate(pool.imap_unordered(work, todo, chunksize=4), 1):
                done.append(result)
                trajectories += result['trajectories']
                if handle:
                    handle.write(json.dumps(result) + '\n')
                    handle.flush()
                if progress and (k % 20 == 0 or k == len(todo)):
                    elapsed = max(time.monotonic() - start, 1e-9)
                    bad = sum(1 for r in done if r['failures'])
                    print(f'\r{k}/{len(todo)} seeds, {k / elapsed:.2f} seeds/s, '
                          f'{trajectories / elapsed:.2f} trajectories/s, {bad} failing, '
                          f'eta {(len(todo) - k) * elapsed / k:.0f} s', end='', file=sys.stderr,
                          flush=True)
    except KeyboardInterrupt:   # Ctrl-C or SIGTERM (main): keep what finished, summarise
        interrupted = True
    finally:
        if handle:
            handle.close()
    if progress and todo:
        print(file=sys.stderr)
    elapsed = time.monotonic() - start
    return dict(summarise(done), this_run={
        'seeds': k, 'trajectories': trajectories, 'seconds': round(elapsed, 1),
        'trajectories_per_s': round(trajectories / max(elapsed, 1e-9), 3),
        'interrupted': interrupted})


def main():
    """Parse the arguments, run the campaign, print the summary; exit 1 on any failure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seeds', default='0:1000', help='first:last (exclusive)')
    parser.add_argument('--state', default='soak_state.jsonl')
    parser.add_argument('--processes', type=int, default=None)
    parser.add_argument('--optimal-every', type=int, default=OPTIMAL_EVERY)
    args = parser.parse_args()
    first, last = (int(x) for x in args.seeds.split(':'))
    signal.signal(signal.SIGTERM, _interrupt)
    summary = campaign(range(first, last), args.state, args.processes,
                       optimal_every=args.optimal_every)
    summary['optimal_every'] = args.optimal_every
    print(json.dumps(summary, indent=1))
    return 1 if summary['failed_seeds'] else 0


if __name__ == '__main__':
    sys.exit(main())
