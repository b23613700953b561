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
Run every benchmark and write docs/benchmarks.md and its plots (entry point of make bench).

Motion time against the peers (bench/motion.py) and against the true optima
of the NLP references (bench/nlp.py, bench/references.py), planning time against
the number of waypoints and per segment against Ruckig (bench/planning.py),
the node's service round trip and setpoint stream (bench/node.py). Not a
test: it asserts nothing about times, but it stops if an NLP reference fails to converge
or its solution fails its checks (bench/nlp.py). Takes about 10 minutes on 2 cores.
The headline figures of each run are kept in docs/bench_last.json; the next run prints
and reports each against them (compare_with_previous_run).
"""

import argparse
import datetime
from importlib import metadata
import json
import os
import platform
import sys
import time

import answer_floor
import motion
import nlp
import node
import numpy as np
import planning
import references

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
DOCS = os.path.join(ROOT, 'docs')
SIZES = (10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000)
COMMAND = 'make bench'
#: Why the free-geometry optimum of the 21-waypoint zig-zag is so much shorter.
NOTE_TANGENT_SPHERES = (
    'On `zigzag-21x0.05` the radii are half a segment, so neighbouring spheres touch at '
    'the segment midpoints, and these all lie on one straight line (y = step / 2) that '
    'stays inside the union of the spheres: the free-geometry optimum runs almost straight'
    ' along it, 2.3 times faster than `fast`. No motion that turns at the corners comes '
    "near it; the ratio says more about the problem's definition (free inside touching "
    'spheres) than about a planner. The other zig-zags of 21 waypoints (not solved here) '
    'are built the same way.')


class Progress:
    """Print a line with the elapsed time (s) since the start."""

    def __init__(self):
        self.start = time.monotonic()

    def __call__(self, text):
        """Print text, prefixed with the elapsed time."""
        print(f'[bench {time.monotonic() - self.start:6.1f} s] {text}', flush=True)


def _version(name):
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return 'not installed'


def machine():
    """Return a dict describing this machine and the software versions."""
    model = ''
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as f:
            for line in f:
                if line.startswith('model name'):
                    model = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        'cores': os.cpu_count(), 'cpu': model or platform.processor(),
        'system': f'{platform.system()} {platform.release()}',
        'python': platform.python_version(), 'numpy': np.__version__,
        'ruckig': _version('ruckig'), 'toppra': _version('toppra'), 'scipy': _version('scipy'),
        'casadi': _version('casadi'), 'justblend': _version('justblend'),
        'matplotlib': _version('matplotlib'),
        'rclpy': _version('ros-jazzy-rclpy'), 'load': os.getloadavg(),
    }


def plot_planning(times, filename):
    """Plot planning time against waypoints (log-log) with a linear reference into filename."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    n = np.array(sorted(times), float)
    t = np.array([times[k] for k in sorted(times)])
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    ax.loglog(n, t, 'o-', label='plan(), fast mode, random 3-D path')
    ax.loglog(n, t[-1] * n / n[-1], 'k--', lw=0.8, label='linear in N (through 10,000)')
    ax.set_xlabel('waypoints N')
    ax.set_ylabel('planning time [s]')
    ax.grid(True, which='both', lw=0.3)
    ax.legend(fontsize=8)
    ax.set_title('Planning time against waypoints', fontsize=10)
    fig.tight_layout()
    fig.savefig(filename, dpi=80)
    plt.close(fig)


def _fmt_ms(seconds):
    return f'{seconds * 1e3:.2f}'


def motion_section(rows):
    """Return the Markdown lines of the motion-time section."""
    worst_dev = max(rows, key=lambda r: r['ruckig_dev'])
    rel = max(r['ruckig_dev'] / r['stop'] for r in rows)
    nudged = [(r['name'], seg) for r in rows for seg in r['ruckig_nudged']]
    peak_v = max(r['toppra_v'] for r in rows)
    peak_a = max(rows, key=lambda r: r['toppra_a'])
    grid = max(rows, key=lambda r: abs(r['toppra_coarse'] - r['toppra']) / r['toppra'])
    grid_rel = abs(grid['toppra_coarse'] - grid['toppra']) / grid['toppra']
    coarse_higher = all(r['toppra_coarse'] >= r['toppra'] for r in rows)
    lines = [
        '## Motion time',
        '',
        f'{len(rows)} seeded cases (`bench/motion.py`, `suite()`): the three worked examples '
        'of `config/examples/`; the zig-zag of 7 waypoints and the arch of issue 11 (family '
        '`issue`, defined below); zig-zags of 21 waypoints with blends of half a segment; '
        'long segments (1-3 m) with small blends (5-20 mm); random 3-D and 6-D walks of '
        '5-50 waypoints (steps 0.05-0.5 m, radii 0-0.15, random per-axis limits). The 6-D '
        'paths are planned with plain `plan()` on six Euclidean axes (the documented core API, '
        'D <= 6), not as poses with orientation (`plan_poses`), which these figures do not '
        'cover. Every case is seeded, so a rerun plans the same paths. Peers:',
        '',
        '- **Ruckig stop-and-go**: one 1-DOF Ruckig rest-to-rest solve per segment on the '
        'track, with the per-axis limits projected on the segment (min_i limit_i/|e_i|). '
        'What a plain time-optimal generator does with waypoints.',
        '- **TOPP-RA** on the geometric path of our `fast` plan, with the same per-axis '
        'velocity and acceleration limits and no jerk limit: a lower bound for that path. '
        f'The fast trajectory is sampled ({motion.TOPPRA_PER_PIECE} points per polynomial '
        'piece), re-parametrised by arc length as a cubic spline (`toppra.SplineInterpolator`), '
        'split where the fast plan stops (a kink every motion has to stop at), and each piece '
        'is parametrised rest to rest (`JointVelocityConstraint`, '
        '`JointAccelerationConstraint`, grid at the samples).',
        '- **normal / special**: the conventional constant-speed Lloyd-Hayward blend (seed 001).',
        '- **justblend**: the PyPI S-curve blender (C++ core) with our radii and limits, '
        'described and checked in the next section.',
        '',
        'Ratios below 1 mean `fast` is faster. Per family: geometric mean [min-max].',
        '',
    ]
    lines += motion.summary_table(rows)
    lines += ['', '![motion time per mode](motion_times.png)', '']
    lines += motion.case_table(rows)
    lines += [
        '',
        f'- Ruckig stop-and-go against `stop`: largest difference {worst_dev["ruckig_dev"]:.2e} s '
        f'({worst_dev["name"]}), relative {rel:.1e} (required: 1e-9).',
    ]
    if nudged:
        name, (length, v, a, j) = nudged[0]
        kinds = sorted({case for case, _ in nudged})
        degenerate = sum(motion.degenerate_rest_to_rest(*seg) for _, seg in nudged)
        lines.append(
            f'- Ruckig {_version("ruckig")} refused {len(nudged)} segment(s) '
            f'(`RuckigError` in step 1) in {", ".join(kinds)}; {degenerate} of them are '
            'rest-to-rest moves whose optimum reaches amax and vmax at the same instant with '
            f'no cruise (v = a^2/j, length = v (v/a + a/j)), e.g. {name}: length {length!r} m, '
            f'vmax {v!r}, amax {a!r}, jmax {j!r}. They were solved with amax raised by a '
            'relative 1e-12.')
    lines.append(
        f'- TOPP-RA results checked on 2,000 samples per piece: peak |v|/vmax {peak_v:.3f}, '
        f'peak |a|/amax {peak_a["toppra_a"]:.3f} ({peak_a["name"]}); the constraints are '
        'imposed at the grid points only. On a grid half as fine '
        f'({motion.TOPPRA_CHECK_PER_PIECE} points per piece) the TOPP-RA time is '
        f'{"higher" if coarse_higher else "different"} by at most a relative {grid_rel:.1e} '
        f'({grid["name"]}); it falls as the grid is refined, each halving changing it about '
        'half as much as the previous one, so the grid moves fast/TOPP-RA in the third decimal '
        'at most.')
    slower = [r for r in rows if r['fast'] > r['normal'] * (1 + 1e-12)]
    lines.append('- `fast` slower than `normal`: ' + (
        ', '.join(f'{r["name"]} ({r["fast"]:.4f} s vs {r["normal"]:.4f} s)' for r in slower)
        if slower else 'in no case.'))
    normal_slow = [r['name'] for r in rows if r['normal'] > r['stop']]
    if len(normal_slow) == len(rows):
        lines.append(f'- `normal` (Lloyd-Hayward) is slower than stopping at every waypoint in '
                     f'every case ({len(rows)}/{len(rows)}): its blends are crossed at one '
                     'constant speed, low enough for the blend to hold every limit.')
    elif normal_slow:
        lines.append('- `normal` (Lloyd-Hayward) is slower than stopping at every waypoint in: '
                     + ', '.join(normal_slow) + '.')
    equal = [r['name'] for r in rows if r['fast'] == r['stop']]
    if equal:
        lines.append('- `fast` equals `stop` (it stops at every corner, no blend being faster '
                     'than stopping there) in: ' + ', '.join(equal) + '.')
    return lines


def planning_section(times, sample_time, seg):
    """Return the Markdown lines of the planning-time section."""
    lines = [
        '## Planning time',
        '',
        'Random 3-D walks (`bench/planning.py`, steps 0.05-0.5 m, radii 0-0.1 m), `fast` mode, '
        'best of 3 runs each. Plain Python and numpy, one core.',
        '',
        '| waypoints | planning [s] | per waypoint [us] |',
        '|---:|---:|---:|',
    ]
    for n in sorted(times):
        lines.append(f'| {n} | {times[n]:.4f} | {times[n] / n * 1e6:.0f} |')
    lines += [
        '',
        f'Growth from 1,000 to 10,000 waypoints: {times[10000] / times[1000]:.2f}x. '
        f'Sampling a 60 s trajectory at 1 kHz: {sample_time * 1e3:.1f} ms.',
        '',
        '![planning time against waypoints](planning_time.png)',
        '',
        f'Per segment, on the {seg["segments"]} straight-line profiles of a 1,000-waypoint fast '
        'plan (same lengths, boundary speeds and projected limits), in one run:',
        '',
        '| solver | per segment [us] | / Ruckig |',
        '|---|---:|---:|',
        f'| ours, `segment_profile` (7-phase table) | {seg["ours_us"]:.2f} | '
        f'{seg["ratio"]:.1f} |',
        f'| ours, `segment_duration` | {seg["duration_us"]:.2f} | {seg["duration_ratio"]:.1f} |',
        f'| Ruckig 1-DOF `calculate` (C++) | {seg["ruckig_us"]:.2f} | 1.0 |',
        f'| ours, whole `plan()` per segment (blends, speed search) | '
        f'{seg["plan_us_per_segment"]:.1f} | '
        f'{seg["plan_us_per_segment"] / seg["ruckig_us"]:.0f} |',
        '',
        f'Durations agree to a relative {seg["max_rel_diff"]:.1e}; Ruckig rejected '
        f'{seg["ruckig_failed"]} of the profiles.',
    ]
    return lines


def node_section(trips, conversions, streams, busy=None, floor_lines=()):
    """Return the Markdown lines of the node section (floor_lines after the round trips)."""
    runs = max(r.get('run', 1) for r in streams)
    lines = [
        '## Node',
        '',
        'The node (`pickplace_ros.node`) runs as a child process on its own ROS_DOMAIN_ID with '
        'localhost-only discovery; the benchmark talks to it with `pickplace_ros.client`, and '
        'the setpoints are recorded by a separate subscriber process (rclpy, '
        'reliable, depth 10000), so that the handling of the service response does not '
        'delay them. Fast DDS, Python on both sides.',
        '',
        '### Service round trip (plan only)',
        '',
        'Random 3-D paths (steps 0.05-0.3 m) of 10 and 100 waypoints, and a helix of 10,000 '
        'waypoints 2 mm apart (`bench/node.py`, `dense_request_path`; the random walk would '
        'take more setpoints than one plan may have), update_rate 100 Hz: the response '
        'carries the whole sampled trajectory, so its size grows with the motion time. The '
        'stage columns time, in the benchmark process and on the same request, what the '
        'node and the client do with it (median): parse the request path, plan, sample, '
        "build the points, serialise (rclpy's conversion to the wire, as the node's send), "
        "deserialise (rclpy's conversion back, as the client's take) and convert to arrays. "
        "The node's planning and sampling is "
        + ', '.join(f'{r["planning_median"] / r["median"]:.0%} ({r["waypoints"]} waypoints)'
                    for r in trips)
        + ' of the median round trip.',
        '',
    ]
    lines += node.round_trip_table(trips, conversions)
    if floor_lines:
        lines += [''] + list(floor_lines)
    lines += [
        '',
        '### Setpoint stream',
        '',
        f'One executed plan per run ({streams[0]["motion"]:.2f} s of motion, a 7-waypoint '
        f'3-D loop), {runs} run{"s" if runs != 1 else ""} per rate one after the other (load: '
        'the 1-minute load average '
        "at the end of the run). Delay: arrival (system clock) minus the setpoint's time "
        "`header.stamp + time_from_start`, which is when the node's setpoint publisher (a "
        'process of its own, SCHED_FIFO where allowed) publishes it; the recording '
        'subscriber also runs under SCHED_FIFO where allowed, as a controller would. '
        "Publication lag: the middleware's source "
        "timestamp (the node's publication time) minus the setpoint's time; node lateness: "
        "the node's own record of each publish() return minus its due time; publication "
        'interval: between successive source timestamps, so the node side and the receiving '
        'side can be told apart. Delay build-up: median delay of the last tenth '
        'of the setpoints minus that of the first tenth. A run holds the rate when every '
        'setpoint arrives once and in order, the median inter-arrival is within 10 % of the '
        'period and the delay builds up by less than one period; separately, the last column '
        'says whether 99 % of the setpoints arrive less than one period after their time.',
        '',
    ]
    lines += node.stream_table(streams)
    lines += [''] + node.stream_verdict(streams)
    lines += ['', '![inter-arrival histograms](stream_interarrival.png)']
    for row in busy or ():
        lines += ['', '#### While the node answers a large plan-only call', '',
                  f'A stream at {row["rate"]:g} Hz runs while the node plans, samples, converts '
                  f'and sends a {row["waypoints"]:,}-waypoint plan-only answer (rclpy converts '
                  'it holding the interpreter lock of the node process, not of its setpoint '
                  'publisher); then ~/stop ends the stream.', '']
        lines += node.busy_table(row)
    return lines


def summary_section(rows, refs, times, seg, trips, streams):
    """Return the Markdown lines of the headline figures (what the README quotes)."""
    ratios = {f: r for f, _, r in motion.family_summary(rows)}
    zigzag = ratios.get('zigzag')

    def ratio(key, within=ratios['all']):
        mean, lo, hi = within[key]
        return f'{mean:.2f} ({lo:.2f}-{hi:.2f})'

    rel = max(r['ruckig_dev'] / r['stop'] for r in rows)
    lines = [
        '## Summary',
        '',
        f'- Motion time over {len(rows)} paths (geometric mean, range): `fast` takes '
        f'{ratio("fast/stop")} of the time of stopping at every waypoint, '
        f'{ratio("fast/normal")} of the Lloyd-Hayward blend (`normal`), and '
        f'{ratio("fast/TOPP-RA")} times the TOPP-RA lower bound on its own path (which '
        'ignores jerk).'
        + (f' On the zig-zags: {ratio("fast/stop", zigzag)} of stopping.' if zigzag else ''),
        f'- Ruckig stop-and-go equals `stop` to a relative {rel:.0e}.',
    ]
    nlp_ratios = references.ratios(rows, refs)

    def nratio(key):
        mean, lo, hi = nlp_ratios[key]
        return f'{mean:.3f} ({lo:.3f}-{hi:.3f})'

    for mode in references.FIXED_MODES:
        lines.append(
            f'- Against the true optima (NLP, {len(refs)} paths, geometric mean, range): `{mode}` '
            f'takes {nratio(f"{mode}/fixed")} times the optimum along its own path and '
            f'{nratio(f"{mode}/free")} times the optimum of the problem (free inside the '
            f'spheres); against justblend {nratio(f"{mode}/justblend")} ({len(rows)} paths).')
    lines += [
        f'- Planning (`fast`, random 3-D paths): {times[1000] * 1e3:.0f} ms for 1,000 '
        f'waypoints, {times[10000]:.2f} s for 10,000 (x{times[10000] / times[1000]:.1f}). Per '
        f'straight segment our solver takes {seg["ratio"]:.0f}x Ruckig\'s C++ time '
        f'({seg["ours_us"]:.1f} us against {seg["ruckig_us"]:.2f} us).',
        '- Node round trip (plan only, median / p99): ' + ', '.join(
            f'{r["waypoints"]} waypoints {r["median"] * 1e3:.0f} / {r["p99"] * 1e3:.0f} ms'
            for r in trips) + f', against {trips[0]["floor"] * 1e3:.1f} ms for a small request '
        '(get_parameters) in the same run.',
        '- Setpoint stream: ' + node.stream_verdict(streams)[-1],
    ]
    return lines


def optimum_section(rows, refs):
    """Return the Markdown lines of the section on the true optima and justblend."""
    jb_peak = max(max(r['justblend']['checks']['peaks']) for r in rows)
    jb_off = max(r['justblend']['checks']['off_path'] for r in rows)
    stops = [r['name'] for r in rows if 'S' in r['justblend']['corners']]
    lines = [
        '## Against the true optimum and justblend',
        '',
        'The references are nonlinear programs (`bench/nlp.py`, CasADi with IPOPT): multiple '
        'shooting, piecewise-constant jerk as the control with exact cubic integration, '
        'free durations, per-axis |v|, |a|, |j| limits at both ends and the midpoint of '
        'every interval, all constraint rows normalised by the limits, IPOPT tolerances '
        '1e-10 with bound relaxation off.',
        '',
        '- **Fixed path**: the geometric path of a plan re-timed. The path parameter is the '
        "plan's own time tau (the plan is piecewise polynomial, so q(tau) and its derivatives "
        "are exact); state (tau', tau'') on a fixed grid in tau containing every piece "
        "boundary, control tau''', interval durations free. The plan is at rest at pick and "
        'place and at every corner where it stops, and so is any re-timing: the kinks need no '
        'special case.',
        '- **Free geometry**: the problem itself. Phases segment 0, sphere 1, segment 1, ...: on '
        'a segment the point moves along the straight segment (1-D, the limits projected on it), '
        "in the phase of waypoint m it is free inside the sphere of the plan's effective blend "
        'radius (after clamping), entered and left on the segments at that distance; each phase '
        'has its own free duration on a uniform grid; at rest with zero acceleration at pick '
        'and place.',
        '- **Checks** (the bench stops if one fails): IPOPT success on every grid; the solution '
        f'resampled at {nlp.VERIFY_PER_INTERVAL} points per interval and by finite differences '
        f'of positions ({nlp.FD_STEP * 1e3:g} ms step): the limits, the geometry (on the path; '
        'inside the spheres and on the segments), the junctions, rest and exact pick and place. '
        'Between the nodes the limits can be passed by ~1e-5; the solution is then slowed down '
        'uniformly by the smallest factor that brings every sampled peak within its limit '
        '("slowed by" below), and that verified motion is the reference.',
        '- **Grids**: about 400 intervals, then every interval halved, until T moves by less '
        f'than {nlp.CONVERGED:.1%} or {nlp.GRIDS[-1]} intervals. The error falls about linearly '
        'with the interval (the fixed grid places jerk switches only to within an interval); '
        'the finest T is an upper bound of the optimum, so the ratios below are lower bounds '
        'of the true gaps by at most the last move.',
        f'- NLP cases ({len(refs)}): ' + ', '.join(refs) + '. They run two at a time and '
        "take most of the bench's time.",
        '- `zigzag-7` and `arch` are the two cases of issue 11 that are not example files, '
        'defined in `motion.suite()`: a 2-D zig-zag of 7 waypoints with 0.1 m steps (x and y), '
        'radii 0.05, limits v 1, a 5, j 50 (fast 2.007 s, as in the issue); the arch lifts 0.2 '
        'm, crosses 0.4 m and goes down, radii 0.1, same limits in 3-D. The issue does not '
        "define its arch; this one is not it (the issue's fast time 1.259 s, ours "
        f'{next(r["fast"] for r in rows if r["name"] == "arch"):.3f} s).',
        '',
    ]
    lines += references.nlp_table(rows, refs)
    if 'zigzag-21x0.05' in refs:
        lines += ['', NOTE_TANGENT_SPHERES]
    lines += ['', 'Grid convergence and checks (peaks of the verified solution, largest over '
              'the axes; FD dev.: largest |finite difference - analytic| over the limit; '
              'geometry: largest distance outside the path, sphere or segment):', '']
    lines += references.grid_table(refs)
    lines += [
        '',
        '### justblend',
        '',
        'justblend (PyPI, C++ core with pybind11) `SCurveTrajectoryGenerator` with '
        '`CornerHandling.HYBRID` (blend where it can, else stop) and its default Hermite '
        'blends, on our cleaned waypoints (duplicates removed) with our effective radius per '
        'corner as its `blend_radii` (its cut-back distance along each leg: the blend runs '
        'from W - r e_in to W + r e_out), same per-axis limits. Its output is checked from '
        f'samples ({motion.CHECK_RATE:.0f} per second) like ours: limits (jerk by finite '
        'differences of its acceleration), every sample on a segment or inside a sphere, rest '
        f'and exact ends. Largest peak over a limit: {jb_peak - 1:+.1e} (relative); largest '
        f'distance off the segments and spheres: {jb_off:.1e} m. Corners: B blended, S stopped'
        + (f'; it stopped in {", ".join(stops)}.' if stops else '; it blended every corner.')
        + ' Planning time: best of 20 generations, ours: one `plan()` call.',
        '',
    ]
    lines += references.justblend_table(rows)
    return lines


#: Where make bench keeps the headline figures of its run, for the next run to compare with.
LAST_RUN = os.path.join(DOCS, 'bench_last.json')
#: A timing this many times the previous run's is marked in the comparison.
REGRESSION = 1.5


def headline_figures(rows=(), refs=(), times=None, seg=None, trips=(), stages=(), streams=(),
                     floor=None, mode_times=None):
    """
    Return {name: (value, unit)}: the headline figures of whatever parts ran.

    rows, refs: the motion-time suite and its NLP references; times, seg:
    planning time per size and the per-segment cost; trips, stages,
    streams: the node's round trips, their stages and the stream runs;
    floor: bench/answer_floor.run's results; mode_times: planning time per
    mode, 3-D and poses.  A part left out contributes nothing.
    """
    figures = {}
    if rows:
        for key, value in ({f: r for f, _, r in motion.family_summary(rows)}['all']).items():
            figures[f'motion {key} (geometric mean)'] = (value[0], '')
    if rows and refs:
        for key, value in references.ratios(rows, refs).items():
            figures[f'motion {key} (geometric mean)'] = (value[0], '')
    for n in sorted(times or {}):
        figures[f'planning {n} waypoints (fast)'] = (times[n], 's')
    for key in sorted(mode_times or {}):
        figures[f'planning CPU {key}'] = (mode_times[key], 's')
    if seg:
        figures['segment profile, ours'] = (seg['ours_us'], 'us')
        figures['segment profile, Ruckig'] = (seg['ruckig_us'], 'us')
    for trip, stage in zip(trips, stages):
        name = f'round trip {trip["waypoints"]} waypoints'
        figures[f'{name}, median'] = (trip['median'] * 1e3, 'ms')
        figures[f'{name}, p99'] = (trip['p99'] * 1e3, 'ms')
        for key in node.STAGES:
            figures[f'{name}, stage {key}'] = (stage[key] * 1e3, 'ms')
    if trips:
        figures['small-request round trip (floor), median'] = (trips[0]['floor'] * 1e3, 'ms')
    for row in (floor or {}).get('default', {}).get('sizes', ()):
        for key in ('serialize', 'deserialize'):
            figures[f'rclpy {key} {row["waypoints"]} waypoints'] = (row[key] * 1e3, 'ms')
    for rate in sorted({r['rate'] for r in streams}):
        sel = [r for r in streams if r['rate'] == rate]
        figures[f'stream {rate:g} Hz, worst p99 delay'] = (
            max(r['delay'][1] for r in sel) * 1e3, 'ms')
        figures[f'stream {rate:g} Hz, worst p99 publication lag'] = (
            max(r['publish'][1] for r in sel) * 1e3, 'ms')
        figures[f'stream {rate:g} Hz, setpoints missing'] = (
            float(sum(r['missing'] for r in sel)), '')
    return figures


def compare_figures(figures, filename=LAST_RUN, save=True):
    """
    Return Markdown lines of figures against the previous run's kept in filename.

    Reads the previous run's figures (JSON, if there is one); with save,
    writes these there for the next run.  Each line: the figure, this run,
    the previous run and their ratio (this / previous), so a regression
    shows as a ratio well away from 1 on a figure that is not a timing's
    noise; a ratio above REGRESSION on a timing is marked.
    """
    previous, when = {}, None
    try:
        with open(filename, encoding='utf-8') as f:
            saved = json.load(f)
        previous, when = saved['figures'], saved.get('date')
    except (OSError, ValueError, KeyError, TypeError):
        pass
    if save:
        now = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
        with open(filename, 'w', encoding='utf-8') as f:
            json.dump({'date': now, 'load': os.getloadavg()[0],
                       'figures': {k: v for k, (v, _) in figures.items()}}, f,
                      indent=1, sort_keys=True)
    lines = ['## Against the previous run', '',
             (f'The previous run: {when} (`{os.path.relpath(filename, ROOT)}`, written at the '
              'end of every full run). Ratio: this run / the previous; timings vary with the '
              'load of the shared machine, computed figures (motion ratios) do not. '
              f"**slower** marks a timing more than {REGRESSION:g}x the previous run's.")
             if previous else 'No previous run to compare with: this run is the first.', '',
             '| figure | this run | previous run | ratio |', '|---|---:|---:|---:|']
    for key, (value, unit) in figures.items():
        old = previous.get(key)
        if not isinstance(old, (int, float)):
            lines.append(f'| {key} | {value:.4g}{" " + unit if unit else ""} | - | - |')
            continue
        ratio = f'{value / old:.3f}' if old else ('1' if value == old else '-')
        if unit in ('s', 'ms', 'us') and old and value / old > REGRESSION:
            ratio += ' **slower**'
        unit = f' {unit}' if unit else ''
        lines.append(f'| {key} | {value:.4g}{unit} | {old:.4g}{unit} | {ratio} |')
    return lines


def compare_with_previous_run(rows, refs, times, seg, trips, stages, streams, filename=LAST_RUN,
                              floor=None, mode_times=None):
    """Return compare_figures of a full run's headline_figures, and keep them in filename."""
    return compare_figures(headline_figures(rows, refs, times, seg, trips, stages, streams,
                                            floor, mode_times), filename)


def write_report(info, rows, refs, times, sample_time, seg, trips, conversions, streams, wall,
                 filename, previous=(), busy=None, mode_times=None, floor_lines=()):
    """
    Write docs/benchmarks.md.

    previous: the lines of compare_with_previous_run; busy: node.run's
    stream_while_planning rows; mode_times: bench/planning.py's per-mode
    planning times, if any; floor_lines: floor_section's, after the round trips.
    """
    now = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    load = ', '.join(f'{x:.2f}' for x in info['load'])
    load_end = ', '.join(f'{x:.2f}' for x in os.getloadavg())
    lines = [
        '# Benchmarks',
        '',
        f'Generated by `{COMMAND}` (`scripts/ros-env python bench/run.py`) on {now}, '
        f'in {wall:.0f} s. Rerun the same command to refresh this page and its plots.',
        '',
        f'- Machine: {info["cores"]} cores, {info["cpu"]}, {info["system"]}; load average '
        f'(1, 5, 15 min) {load} at the start, {load_end} at the end.',
        f'- Python {info["python"]}, numpy {info["numpy"]}, ruckig {info["ruckig"]}, '
        f'toppra {info["toppra"]} (scipy {info["scipy"]}), casadi {info["casadi"]} '
        '(IPOPT, MUMPS), '
        f'justblend {info["justblend"]}, matplotlib {info["matplotlib"]}, '
        f'rclpy {info["rclpy"]} (ROS 2 Jazzy wheels, Fast DDS).',
        '- **The machine is shared and noisy**: other agents run test suites on the same 2 '
        'cores (the load averages above say how busy it was during this run). Measured times '
        '(planning, round trips, stream jitter) vary '
        'from run to run; compare the ratios measured within one run (ours / Ruckig per '
        'segment, growth with the number of waypoints), which is how every such ratio here '
        'was taken. Motion times (and fast/stop, fast/normal, fast/TOPP-RA) are computed, '
        'not timed, and do not depend on the load.',
        '- Nothing here is a test: no figure is asserted anywhere, and no test asserts a time.',
        '',
    ]
    lines += summary_section(rows, refs, times, seg, trips, streams) + ['']
    lines += motion_section(rows) + ['']
    lines += optimum_section(rows, refs) + ['']
    lines += planning_section(times, sample_time, seg) + ['']
    if mode_times:
        lines += planning.modes_section(mode_times) + ['']
    lines += node_section(trips, conversions, streams, busy, floor_lines) + ['']
    lines += list(previous) + ['']
    with open(filename, 'w', encoding='utf-8') as f:
        f.write('\n'.join(lines))


#: The parts of a run, in order; --parts picks some for a short run.
PARTS = ('motion', 'planning', 'floor', 'node')


def floor_section(floor, trips):
    """Return the Markdown lines of the answer path's floor (bench/answer_floor.py)."""
    default = {r['waypoints']: r for r in floor['default']['sizes']}
    lines = [
        "### The answer path's floor: rclpy's own conversions",
        '',
        "`bench/answer_floor.py`: the node's exact plan-only response for each round-trip "
        "size (built by the node's own functions, outside any node), converted by "
        "`rclpy.serialization.serialize_message` (what the node's send pays: the generated "
        'C `convert_from_py` reading every field through its Python property, then CDR) and '
        "`deserialize_message` (what the client's take pays: CDR, then `convert_to_py` "
        "calling every nested message's Python constructor and property setters, ~11 "
        "messages a point); the generated classes' share timed one call at a time; each "
        'variant in a process of its own.',
        '',
    ]
    lines += answer_floor.table(floor)
    lines.append('')
    for trip in trips:
        row = default.get(trip['waypoints'])
        if row is None:
            continue
        both = row['serialize'] + row['deserialize']
        lines.append(
            f'- {trip["waypoints"]} waypoints: ' "rclpy's two conversions alone take "
            f'{both * 1e3:.1f} ms, {both / trip["median"]:.0%} of the median round trip '
            f'({trip["median"] * 1e3:.1f} ms); with the small-request round trip '
            f'({trip["floor"] * 1e3:.2f} ms) the floor is {(both + trip["floor"]) * 1e3:.1f} ms.')
    return lines


def main(argv=None):
    """Run all benchmarks (or --parts of them), write the report and plots; return 0."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--seeds', type=int, default=5, help='random paths per random family')
    parser.add_argument('--calls', type=int, default=100, help='service calls per size')
    parser.add_argument('--repeats', type=int, default=3, help='stream runs per rate')
    parser.add_argument('--nlp-cases', default=','.join(references.NLP_CASES),
                        help='comma-separated suite cases to solve the NLP references for')
    parser.add_argument('--parts', default=','.join(PARTS),
                        help='a short run of some of ' + ', '.join(PARTS) + ': compared with '
                        'the last full run, nothing written')
    parser.add_argument('--floor-sizes', default=','.join(map(str, answer_floor.SIZES)),
                        help="waypoints of the floor part's responses (short runs)")
    args = parser.parse_args(argv)
    parts = set(args.parts.split(','))
    if parts - set(PARTS):
        parser.error(f'unknown parts {sorted(parts - set(PARTS))}; use {", ".join(PARTS)}')
    if parts != set(PARTS):
        return short_run(parts, args)
    progress = Progress()
    os.makedirs(DOCS, exist_ok=True)
    info = machine()
    progress(f'machine: {info["cores"]} cores, Python {info["python"]}, numpy {info["numpy"]}, '
             f'ruckig {info["ruckig"]}, toppra {info["toppra"]}')

    progress('motion-time suite (our modes, Ruckig stop-and-go, TOPP-RA)')
    rows = motion.run(args.seeds, progress=progress)
    nlp_cases = tuple(name for name in args.nlp_cases.split(',') if name)
    progress(f'NLP references (CasADi + IPOPT), {len(nlp_cases)} cases, two at a time')
    refs = references.run(args.seeds, progress=progress, names=nlp_cases)
    print('\n'.join(references.nlp_table(rows, refs)), flush=True)
    motion.plot(rows, os.path.join(DOCS, 'motion_times.png'))
    print('\n'.join(motion.summary_table(rows)), flush=True)

    times, sample_time, mode_times, seg = planning_part(progress)
    plot_planning(times, os.path.join(DOCS, 'planning_time.png'))
    progress("the answer path's floor (rclpy's conversions of the exact responses)")
    floor = answer_floor.run()
    print('\n'.join(answer_floor.table(floor)), flush=True)

    progress('node: service round trip and setpoint stream')
    busy = []
    trips, conversions, streams = node.run(args.calls, repeats=args.repeats, progress=progress,
                                           busy=busy)
    node.plot(streams, os.path.join(DOCS, 'stream_interarrival.png'))

    report = os.path.join(DOCS, 'benchmarks.md')
    previous = compare_with_previous_run(rows, refs, times, seg, trips, conversions, streams,
                                         floor=floor, mode_times=mode_times)
    write_report(info, rows, refs, times, sample_time, seg, trips, conversions, streams,
                 time.monotonic() - progress.start, report, previous, busy, mode_times,
                 floor_section(floor, trips))
    print('\n'.join(previous), flush=True)
    print('\n'.join(summary_section(rows, refs, times, seg, trips, streams)), flush=True)
    progress(f'wrote {os.path.relpath(report, ROOT)} and docs/*.png')
    return 0


def planning_part(progress):
    """Return (times per size, sampling time, mode_times, seg): the planning benchmarks."""
    progress('planning time against waypoints')
    results = planning.main(['--sizes', ','.join(str(n) for n in SIZES)])
    times = {n: results[n] for n in SIZES}
    progress('planning time per mode, 3-D paths and poses')
    mode_times = planning.compare_modes()['new']
    progress('per-segment cost against Ruckig')
    seg = planning.segment_cost(repeat=5)
    progress(f'  segment_profile {seg["ours_us"]:.2f} us, Ruckig {seg["ruckig_us"]:.2f} us '
             f'per segment (ratio {seg["ratio"]:.1f})')
    return times, results['sample'], mode_times, seg


def short_run(parts, args):
    """Run only parts; print their figures against the last full run's; write nothing."""
    progress = Progress()
    found = {}
    if 'motion' in parts:
        progress('motion-time suite (our modes, Ruckig stop-and-go, TOPP-RA), no NLP')
        found['rows'] = motion.run(args.seeds, progress=progress)
    if 'planning' in parts:
        found['times'], _, found['mode_times'], found['seg'] = planning_part(progress)
    if 'floor' in parts:
        progress("the answer path's floor")
        found['floor'] = answer_floor.run(tuple(int(n) for n in args.floor_sizes.split(',')))
    if 'node' in parts:
        progress('node: service round trip and setpoint stream')
        found['trips'], found['stages'], found['streams'] = node.run(
            args.calls, repeats=args.repeats, progress=progress)
    lines = compare_figures(headline_figures(**found), save=False)
    print(f'load average {os.getloadavg()[0]:.1f}; parts: {", ".join(sorted(parts))}')
    print('\n'.join(lines), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
