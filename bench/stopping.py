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
Stop-quality figures (not a test): python bench/stopping.py.

1. From cruise on a straight line at v (along x, and along a diagonal with
   per-axis limits projected on it): the braking time of the stop and of the
   per-axis brake against the closed form v / A + A / J (v >= A^2 / J;
   2 sqrt(v / J) below).
2. Over test_node_stops' seeded draws (dense helices, zig-zags, poses;
   planned offline as the node plans them): the methods now and at a git
   revision (default main; its planner imported beside this one), the worst
   deviation, the braking time now / then, and the CPU time per stop (both
   timed draw by draw in one process).  ``python bench/stopping.py [N
   [REVISION]]`` (N draws, default 200).
3. The stops of LATER_STOPS (a draw asked a lead later, as the node asks
   it), now and at the revision: their CPU time (regression figures).
The fixed-path optimum from the same state: ``bench/stop_nlp.py``.
"""

import importlib.util
import io
import math
import os
import subprocess
import sys
import tarfile
import tempfile
import time

import numpy as np
from pickplace_ros.planner import braking, Limits, plan, plan_poses

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))
import test_node_stops as node_stops  # noqa: E402  (its generator of dense paths)

#: The node's default limits (config/planner.yaml): x, y, z, then the angular rates.
NODE_LIMITS_ARGS = ([1.0, 1.0, 1.0, 1.5, 1.5, 1.5], [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
                    [50.0, 50.0, 50.0, 80.0, 80.0, 80.0])
NODE_LIMITS = Limits(*NODE_LIMITS_ARGS)


def closed_form(v, a_max, j_max):
    """Return the 1-D jerk-limited stop time (s) from speed v at zero acceleration."""
    if v >= a_max * a_max / j_max:
        return v / a_max + a_max / j_max
    return 2.0 * math.sqrt(v / j_max)


def line_figures():
    """
    Print the braking time from cruise against the closed form for a few speeds.

    Along x, and along the diagonal (1, 2, 2) / 3 with different limits per
    axis: there the closed form takes the per-axis limits projected on the
    direction (path limits min_i L_i / |e_i|), and the per-axis brake, off
    the path, can be faster.
    """
    print('cruise on a line: direction, v, closed form, stop method and time (ratio), '
          'per-axis brake (ratio)')
    diagonal = np.array([1.0, 2.0, 2.0]) / 3.0
    for name, e, scale in (('x', np.array([1.0, 0.0, 0.0]), np.ones(3)),
                           ('(1,2,2)/3', diagonal, np.array([1.0, 2.0, 0.5]))):
        for v in (0.05, 0.2, 0.5, 1.0, 2.0):
            limits = Limits(list(v * scale), list(5.0 * scale), list(50.0 * scale))
            traj = plan(np.array([np.zeros(3), (6.0 * v + 1.0) * e]), [0.0, 0.0], limits)
            t_stop = 0.5 * traj.duration
            stop = traj.stop_trajectory(t_stop)
            _, vel, acc, _ = traj.sample(t_stop)
            brake = braking.Brake(np.zeros(3), None, vel, acc, limits)
            along = np.abs(e) > 0.0
            speed = float(np.linalg.norm(vel))
            ideal = closed_form(speed, float(np.min(5.0 * scale[along] / np.abs(e[along]))),
                                float(np.min(50.0 * scale[along] / np.abs(e[along]))))
            scaled = stop.rest_time - t_stop
            print(f'  {name:9s} {speed:5.2f} m/s  {ideal:.5f} s  {stop.method} {scaled:.5f} s '
                  f'({scaled / ideal:.5f})  brake {brake.duration:.5f} s '
                  f'({brake.duration / ideal:.5f})')


def node_plan(seed, planner=None):
    """
    Return (kind, plan, t_stop) of test_node_stops' seeded random stop, planned offline.

    The same draw (its generator, by import) planned as the node plans it
    (plan_poses, the node's default limits, radii and angles, fast mode);
    t_stop is the drawn fraction of the motion time (the node brakes a
    margin later).  planner: the planner package to plan with (default
    this checkout's; see base_planner).
    """
    rng = np.random.default_rng(seed)
    kind, positions, quats, radii = node_stops.dense_path(rng)
    n = len(positions)
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)) if quats is None else quats
    radii = np.full(n, 0.05) if len(radii) == 0 else np.asarray(radii)
    plan_of = plan_poses if planner is None else planner.plan_poses
    limits = NODE_LIMITS if planner is None else planner.Limits(*NODE_LIMITS_ARGS)
    traj = plan_of(positions, quats, radii, np.full(n, 0.2), limits)
    return kind, traj, max(0.0, rng.uniform(-0.02, 0.5)) * traj.duration


def base_planner(revision):
    """
    Return the planner package of a git revision, imported beside this one (as base_planner).

    Its files (git archive of pickplace_ros/planner) go to a temporary
    folder; the package imports only itself (relative imports), so both
    run in one process and their stops are timed under the same load.
    """
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
    folder = tempfile.mkdtemp(prefix='stopping-base-')
    archive = subprocess.run(['git', '-C', root, 'archive', revision, 'pickplace_ros/planner'],
                             check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter='data')
    package = os.path.join(folder, 'pickplace_ros', 'planner')
    spec = importlib.util.spec_from_file_location(
        'base_planner', os.path.join(package, '__init__.py'),
        submodule_search_locations=[package])
    module = importlib.util.module_from_spec(spec)
    sys.modules['base_planner'] = module
    spec.loader.exec_module(module)
    return module


def timed_stop(traj, t_stop):
    """Return (stop, CPU seconds) of traj.stop_trajectory(t_stop)."""
    start = time.process_time()
    stop = traj.stop_trajectory(t_stop)
    return stop, time.process_time() - start


#: (seed, s after its instant) of node-stop draws that were slow a lead later: draw 51 at
#: t_stop + 0.15 s took 61 s of CPU on b80b438 (warm LPs crawling for 20,000 iterations),
#: 0.77 s on 69933de (two of them capped at 150 iterations).
LATER_STOPS = ((51, 0.15),)


def later_stop_figures(base, revision):
    """Print the CPU time of the LATER_STOPS, now and with base (the revision's planner)."""
    print(f'stops asked later (seed, s after its instant): CPU now / at {revision}')
    for seed, later in LATER_STOPS:
        seconds, rests = [], []
        for planner in (None, base):
            _, traj, t_stop = node_plan(seed, planner)
            asked = min(t_stop + later, traj.duration)
            stop, cpu = timed_stop(traj, asked)
            seconds.append(cpu)
            rests.append(f'{stop.method} {stop.rest_time - asked:.5f} s')
        print(f'  {seed} +{later:g} s: {seconds[0] * 1e3:.0f} ms / {seconds[1] * 1e3:.0f} ms '
              f'(braking {rests[0]} / {rests[1]})')


def node_stop_figures(seeds=range(200), revision='main'):
    """
    Print, over test_node_stops' seeded stops, methods, deviation, times and CPU.

    Now (this checkout) and at revision (its planner, base_planner), each
    draw planned and stopped by both in turn (the same load for both CPU
    figures).
    """
    base = base_planner(revision)
    runs = {'now': (None, {}, []), revision: (base, {}, [])}
    worst = dict.fromkeys(runs, 0.0)
    ratio, changed, longer, by_method = [], [], [], {}
    for seed in seeds:
        rests = {}
        for name, (planner, methods, cpu) in runs.items():
            kind, traj, t_stop = node_plan(seed, planner)
            stop, seconds = timed_stop(traj, t_stop)
            cpu.append((seconds, seed, stop.method))
            methods[stop.method] = methods.get(stop.method, 0) + 1
            worst[name] = max(worst[name], stop.path_deviation)
            rests[name] = (stop.method, stop.rest_time - t_stop)
        if rests[revision][1] > 0.0:
            ratio.append(rests['now'][1] / rests[revision][1])
            by_method.setdefault(rests[revision][0], []).append(ratio[-1])
            if ratio[-1] > 1.001:
                longer.append(f'{seed} ({rests[revision][0]} -> {rests["now"][0]}) '
                              f'{ratio[-1]:.4f}')
        if rests['now'][0] != rests[revision][0]:
            changed.append(f'{seed}: {rests[revision][0]} -> {rests["now"][0]}')
    print(f'{len(seeds)} node stops (test_node_stops.dense_path, planned offline), '
          f'now and at {revision}:')
    for name, (_, methods, timed) in runs.items():
        cpu = np.array([t[0] for t in timed]) * 1e3
        print(f'  {name:8s} {methods}, worst deviation {worst[name] * 1e3:.3f} mm; CPU per '
              f'stop median {np.median(cpu):.0f} ms, 90 % {np.percentile(cpu, 90):.0f} ms, '
              f'99 % {np.percentile(cpu, 99):.0f} ms, max {cpu.max():.0f} ms')
        slowest = sorted(timed)[::-1][:5]
        listed = ', '.join(f'{seed} ({method}) {seconds * 1e3:.0f} ms'
                           for seconds, seed, method in slowest)
        print(f'    slowest: {listed}')
    print(f'  braking time now / {revision}: median {np.median(ratio):.3f}, '
          f'min {np.min(ratio):.3f}, max {np.max(ratio):.3f}')
    for method, ratios in sorted(by_method.items()):
        print(f'    stops by {method} at {revision} ({len(ratios)}): braking time now / then '
              f'median {np.median(ratios):.4f}, min {np.min(ratios):.4f}, '
              f'max {np.max(ratios):.4f}')
    print(f'  longer than at {revision} by more than 0.1 %: {", ".join(longer) or "none"}')
    print(f'  method changed: {", ".join(changed) or "none"}')
    later_stop_figures(base, revision)


if __name__ == '__main__':
    # python bench/stopping.py [N [REVISION]]: N draws (200), compared with REVISION (main).
    line_figures()
    node_stop_figures(range(int(sys.argv[1]) if len(sys.argv) > 1 else 200),
                      sys.argv[2] if len(sys.argv) > 2 else 'main')
