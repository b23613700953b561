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
   planned offline as the node plans them): the methods now and as 00e9154
   chose them (no path brake), the worst deviation, the braking time now /
   before, and the CPU time per stop.  ``python bench/stopping.py [N]``
   (N draws, default 200).
The fixed-path optimum from the same state: ``bench/stop_nlp.py``.
"""

import math
import os
import sys
import time

import numpy as np
from pickplace_ros.planner import braking, Limits, plan, plan_poses, stopping

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))
import test_node_stops as node_stops  # noqa: E402  (its generator of dense paths)

#: The node's default limits (config/planner.yaml): x, y, z, then the angular rates.
NODE_LIMITS = Limits([1.0, 1.0, 1.0, 1.5, 1.5, 1.5], [5.0, 5.0, 5.0, 8.0, 8.0, 8.0],
                     [50.0, 50.0, 50.0, 80.0, 80.0, 80.0])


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


def node_plan(seed):
    """
    Return (kind, plan, t_stop) of test_node_stops' seeded random stop, planned offline.

    The same draw (its generator, by import) planned as the node plans it
    (plan_poses, the node's default limits, radii and angles, fast mode);
    t_stop is the drawn fraction of the motion time (the node brakes a
    margin later).
    """
    rng = np.random.default_rng(seed)
    kind, positions, quats, radii = node_stops.dense_path(rng)
    n = len(positions)
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)) if quats is None else quats
    radii = np.full(n, 0.05) if len(radii) == 0 else np.asarray(radii)
    traj = plan_poses(positions, quats, radii, np.full(n, 0.2), NODE_LIMITS)
    return kind, traj, max(0.0, rng.uniform(-0.02, 0.5)) * traj.duration


def stop_without_path_brake(traj, t_stop):
    """Return the stop as 00e9154 computed it: time-scaling, else the per-axis brake."""
    saved = stopping.PATH_BRAKE_GAIN
    stopping.PATH_BRAKE_GAIN = math.inf
    try:
        return traj.stop_trajectory(t_stop)
    finally:
        stopping.PATH_BRAKE_GAIN = saved


def node_stop_figures(seeds=range(200)):
    """Print, over test_node_stops' seeded stops, methods now and before, times and CPU."""
    now, before, ratio, cpu = {}, {}, [], []
    worst = {'now': 0.0, 'before': 0.0}
    for seed in seeds:
        kind, traj, t_stop = node_plan(seed)
        start = time.process_time()
        stop = traj.stop_trajectory(t_stop)
        cpu.append(time.process_time() - start)
        old = stop_without_path_brake(traj, t_stop)
        now[stop.method] = now.get(stop.method, 0) + 1
        before[old.method] = before.get(old.method, 0) + 1
        worst['now'] = max(worst['now'], stop.path_deviation)
        worst['before'] = max(worst['before'], old.path_deviation)
        if old.rest_time > t_stop:
            ratio.append((stop.rest_time - t_stop) / (old.rest_time - t_stop))
    cpu = np.array(cpu) * 1e3
    print(f'{len(seeds)} node stops (test_node_stops.dense_path, planned offline):')
    print(f'  now:    {now}, worst deviation {worst["now"] * 1e3:.3f} mm')
    print(f'  before: {before}, worst deviation {worst["before"] * 1e3:.3f} mm')
    print(f'  braking time now / before: median {np.median(ratio):.3f}, '
          f'min {np.min(ratio):.3f}, max {np.max(ratio):.3f}')
    print(f'  CPU per stop: median {np.median(cpu):.0f} ms, 90 % {np.percentile(cpu, 90):.0f} '
          f'ms, max {cpu.max():.0f} ms')


if __name__ == '__main__':
    line_figures()
    node_stop_figures(range(int(sys.argv[1]) if len(sys.argv) > 1 else 200))
