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

1. From cruise on a straight line at v (per-axis limits A, J): the braking
   time of the stop (time-scaling) and of the per-axis brake against the
   closed form v / A + A / J (v >= A^2 / J; 2 sqrt(v / J) below).
2. On dense paths (a helix with waypoints 5 mm apart, zig-zags with 2-10 mm
   spacing, fast mode, where the time-scaling fails): per random instant,
   which method stopped, its braking time, and its reported path deviation.
"""

import math
import time

import numpy as np
from pickplace_ros.planner import braking, Limits, plan


def closed_form(v, a_max, j_max):
    """Return the 1-D jerk-limited stop time (s) from speed v at zero acceleration."""
    if v >= a_max * a_max / j_max:
        return v / a_max + a_max / j_max
    return 2.0 * math.sqrt(v / j_max)


def line_figures():
    """Print the braking time from cruise against the closed form for a few speeds."""
    print('cruise on a line: v, closed form, time-scaling (ratio), brake (ratio)')
    for v in (0.05, 0.2, 0.5, 1.0, 2.0):
        limits = Limits([v] * 3, [5.0] * 3, [50.0] * 3)
        traj = plan(np.array([[0.0, 0.0, 0.0], [6.0 * v + 1.0, 0.0, 0.0]]), [0.0, 0.0], limits)
        t_stop = 0.5 * traj.duration
        stop = traj.stop_trajectory(t_stop)
        _, vel, acc, _ = traj.sample(t_stop)
        brake = braking.Brake(np.zeros(3), None, vel, acc, limits)
        ideal = closed_form(v, 5.0, 50.0)
        scaled = stop.rest_time - t_stop
        print(f'  {v:5.2f} m/s  {ideal:.5f} s  {stop.method} {scaled:.5f} s '
              f'({scaled / ideal:.5f})  brake {brake.duration:.5f} s '
              f'({brake.duration / ideal:.5f})')


def helix(n):
    """Return the first n waypoints, 5 mm apart, on a helix of radius 0.3 m."""
    angle = np.arange(n) * 0.005 / 0.3
    return np.column_stack([0.3 * np.cos(angle), 0.3 * np.sin(angle), 1e-4 * np.arange(n)])


def dense_figures(count=30, seed=0):
    """Print method, braking time and deviation of stops at random instants of dense paths."""
    rng = np.random.default_rng(seed)
    limits = Limits([1.0] * 3, [5.0] * 3, [50.0] * 3)
    steps = rng.normal(size=(199, 3))
    steps *= (rng.uniform(0.002, 0.010, 199) / np.linalg.norm(steps, axis=1))[:, None]
    paths = {'helix 5 mm': (helix(200), 0.05),
             'zig-zag 2-10 mm': (np.vstack([np.zeros(3), np.cumsum(steps, axis=0)]), 0.01)}
    for name, (pts, radius) in paths.items():
        traj = plan(pts, np.full(len(pts), radius), limits)
        rows = []
        start = time.perf_counter()
        for t_stop in rng.uniform(0.0, traj.duration, count):
            stop = traj.stop_trajectory(t_stop)
            rows.append((stop.method == 'brake', stop.rest_time - t_stop, stop.path_deviation))
        cost = (time.perf_counter() - start) / count
        rows = np.array(rows)
        print(f'{name}: {count} stops, {int(rows[:, 0].sum())} by the brake; braking time '
              f'median {np.median(rows[:, 1]):.4f} s, max {rows[:, 1].max():.4f} s; '
              f'deviation max {rows[:, 2].max() * 1e3:.3f} mm; {cost * 1e3:.0f} ms per stop')


if __name__ == '__main__':
    line_figures()
    dense_figures()
