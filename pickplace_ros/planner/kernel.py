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
The constant-jerk kernel: the one place where jerk phases are integrated.

Every motion of the planner is built from phases of constant jerk: the
seven phases of a segment (profile), the three of a fast blend's shape
(fast_blend) and of the stop's speed factor (stopping).  Two facts about
them live here:

- integrating a phase table (durations, jerks) from a start state gives
  each phase's cubic and the end state (:func:`phase_cubics`);
- a time-optimal ramp of size dv between zero accelerations, with
  acceleration limit a_max and jerk limit j_max, reaches a_max iff
  dv >= a_max^2 / j_max; it then has jerk phases of a_max / j_max and a
  constant phase of dv / a_max - a_max / j_max, else two jerk phases of
  sqrt(dv / j_max) and no constant phase.

Units are those of the caller's track (m, rad, or dimensionless for the
normalised shapes); times in s.  Scalar arithmetic: these run inside the
planner's sequential sweeps, where numpy on tiny arrays costs more.  The
``*_many`` twins do the same arithmetic elementwise on arrays, operation for
operation, so they give the scalar results bit for bit (where whole batches
of segments or blends are known at once).
"""

import math

import numpy as np


def ramp_shape(alpha, beta):
    """
    Return (t_jerk, t_edge) in s of a time-optimal ramp: THE ramp law of the planner.

    alpha = dv / a_max (s) and beta = dv / j_max (s^2) for a ramp of size
    dv >= 0 (a shape shared by several axes passes the largest ratios over
    its axes).  The ramp is jerk +j_max for t_jerk, 0 until t_edge, then
    -j_max for t_jerk (or mirrored): it reaches a_max iff beta <= alpha^2,
    and then t_jerk = a_max / j_max, t_edge = dv / a_max; else both are
    sqrt(dv / j_max).  Its duration is t_jerk + t_edge.
    """
    if alpha <= 0.0:
        return 0.0, 0.0
    if beta <= alpha * alpha:
        return beta / alpha, alpha
    t_jerk = math.sqrt(beta)
    return t_jerk, t_jerk


def ramp_phases(alpha, beta):
    """Return (t_jerk, t_const) in s: the jerk phases' and the constant phase's durations."""
    t_jerk, t_edge = ramp_shape(alpha, beta)
    return t_jerk, t_edge - t_jerk


def ramp_duration(alpha, beta):
    """Return the duration in s of the ramp of ramp_shape(alpha, beta)."""
    t_jerk, t_edge = ramp_shape(alpha, beta)
    return t_jerk + t_edge


def ramp_time(dv, a_max, j_max):
    """
    Return the shortest time (s) for a speed change of |dv| between zero accelerations.

    dv in units/s, a_max in units/s^2, j_max in units/s^3 (see ramp_phases):
    |dv| / a_max + a_max / j_max when a_max is reached, else 2 sqrt(|dv| / j_max).
    """
    dv = abs(dv)
    # ramp_shape directly rather than ramp_duration: this is the planner's hottest call.
    t_jerk, t_edge = ramp_shape(dv / a_max, dv / j_max)
    return t_jerk + t_edge


def ramp_distance(v_from, v_to, a_max, j_max):
    """
    Return the distance (units) covered by the time-optimal ramp v_from -> v_to (units/s).

    Point-symmetric in (t, v) about its midpoint, the ramp covers
    (v_from + v_to) / 2 times its duration.  Limits are not checked here
    (profile.ramp_distance checks them): this runs in the speed sweeps.
    """
    return 0.5 * (v_from + v_to) * ramp_time(v_to - v_from, a_max, j_max)


def phase_cubics(durations, jerks, v0, keep_empty=False):
    """
    Integrate constant-jerk phases from s = 0, speed v0, acceleration 0.

    durations (P,) in s, jerks (P,) in units/s^3.  Returns (durations,
    rows, end): over the phases of non-zero length (every phase with
    keep_empty), each row (s0, v0, a0 / 2, j / 6) the cubic of the phase in
    its local time (the form the piecewise-polynomial trajectories store);
    end the state (s, v, a) after the last phase.  Scalar arithmetic: this
    runs once per segment and blend.
    """
    s, v, a = 0.0, float(v0), 0.0
    kept, rows = [], []
    for d, j in zip(durations, jerks):
        d = float(d)
        j = float(j)
        if d <= 0.0:
            # Rounding can leave a phase a hair below zero: it is no phase.
            if keep_empty:
                kept.append(0.0)
                rows.append((s, v, 0.5 * a, j / 6.0))
            continue
        kept.append(d)
        rows.append((s, v, 0.5 * a, j / 6.0))
        s += d * (v + d * (0.5 * a + d * j / 6.0))
        v += d * (a + 0.5 * d * j)
        a += d * j
    return kept, rows, (s, v, a)


def ramp_shape_many(alpha, beta):
    """Return (t_jerk, t_edge) arrays in s: :func:`ramp_shape` of arrays alpha (s), beta (s^2)."""
    alpha = np.asarray(alpha, dtype=float)
    beta = np.asarray(beta, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        acc = beta <= alpha * alpha
        root = np.sqrt(beta)
        t_jerk = np.where(acc, beta / alpha, root)
        t_edge = np.where(acc, alpha, root)
    rest = alpha <= 0.0
    return np.where(rest, 0.0, t_jerk), np.where(rest, 0.0, t_edge)


def ramp_time_many(dv, a_max, j_max):
    """Return :func:`ramp_time` of arrays: the ramp times (s) of speed changes dv (units/s)."""
    dv = np.abs(dv)
    t_jerk, t_edge = ramp_shape_many(dv / a_max, dv / j_max)
    return t_jerk + t_edge


def ramp_distance_many(v_from, v_to, a_max, j_max):
    """Return :func:`ramp_distance` of arrays: distances (units) of the ramps v_from -> v_to."""
    return 0.5 * (v_from + v_to) * ramp_time_many(v_to - v_from, a_max, j_max)


def phase_cubics_many(durations, jerks, v0):
    """
    Integrate C phase tables at once: :func:`phase_cubics` with keep_empty, vectorised.

    durations, jerks: (C, P) in s and units/s^3; v0: (C,) start speeds
    (units/s).  Returns (rows (C, P, 4), kept (C, P) bool): the cubic
    (s0, v0, a0 / 2, j / 6) of every phase, and which phases have a
    non-zero length (phase_cubics keeps only those; a phase of length <= 0
    does not advance the state, as there).
    """
    durations = np.asarray(durations, dtype=float)
    jerks = np.asarray(jerks, dtype=float)
    kept = durations > 0.0
    d_all = np.where(kept, durations, 0.0)
    count, phases = durations.shape
    rows = np.empty((count, phases, 4))
    s = np.zeros(count)
    v = np.array(v0, dtype=float).reshape(count)
    a = np.zeros(count)
    for q in range(phases):
        d, j = d_all[:, q], jerks[:, q]
        rows[:, q, 0] = s
        rows[:, q, 1] = v
        rows[:, q, 2] = 0.5 * a
        rows[:, q, 3] = j / 6.0
        s = s + d * (v + d * (0.5 * a + d * j / 6.0))
        v = v + d * (a + 0.5 * d * j)
        a = a + d * j
    return rows, kept
