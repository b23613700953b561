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
The exact motion of a phase chain from its jerks and durations (the optimal mode).

An LP solution of :mod:`.phase_lp` holds its dynamics to the LP's
tolerance, and a linearised step only to first order.  :func:`exact_motion`
integrates the jerks exactly from the chain's start and makes every
junction exact by a least-norm jerk correction where the chain must meet
something (the place at rest, a fixed cut state, the outgoing line of a
blend); :func:`exact_peaks` gives the exact peaks of the result over each
phase's own limits and :func:`scale_factor` the least uniform time scaling
that keeps them.  A motion is a list, per phase, of (steps (n,) s, knots
(n + 1, 3, c): position, velocity, acceleration, jerk (n, c)).
"""

import numpy as np


def _transition(h):
    return np.array([[1.0, h, 0.5 * h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]])


def integrate(start, steps, jerk):
    """Return knot states (n + 1, 3, c) from start (3, c), steps (n,) s, jerk (n, c)."""
    h = np.asarray(steps, dtype=float)[:, None]
    jerk = np.asarray(jerk, dtype=float).reshape(len(h), start.shape[1])
    # Each quantity is its start plus the running sum of its increments, the acceleration's
    # first, then the velocity's (which need the accelerations at the knots), then the
    # position's: a cumulative sum adds in order, so this is the step-by-step recursion's
    # arithmetic exactly, in three array operations per quantity.
    acc = np.cumsum(np.vstack([start[2:3], h * jerk]), axis=0)
    vel = np.cumsum(np.vstack([start[1:2], h * (acc[:-1] + 0.5 * h * jerk)]), axis=0)
    pos = np.cumsum(np.vstack([start[0:1], h * (vel[:-1] + h * (0.5 * acc[:-1]
                                                                + h * jerk / 6.0))]), axis=0)
    return np.stack([pos, vel, acc], axis=1)


#: Relative residual of a repaired end state above which the repair has failed, per unit of
#: the state's scale (a correction that is exact up to rounding leaves ~1e-15).
REPAIR_TOL = 1e-10


def refine(steps, jerk):
    """
    Return (steps, jerk) with every step split in equal parts until >= 3 are non-zero.

    A repair matches three end quantities (position, velocity,
    acceleration) with one jerk per non-zero step, so it needs at least
    three: with fewer (the LP shrank the other groups of the phase to zero)
    the least-norm fix is only a least-squares fit and the junction jumps.
    Splitting a step with its own jerk leaves the motion unchanged.
    """
    live = int(np.count_nonzero(steps > 0.0))
    if live >= 3 or live == 0:
        return steps, jerk
    parts = -(-3 // live)
    return (np.repeat(np.where(steps > 0.0, steps / parts, 0.0), parts),
            np.repeat(jerk, parts, axis=0))


def repair(start, target, steps, jerk):
    """
    Return jerk (n, c) corrected by least norm so that start reaches target exactly.

    The LP's equalities hold to its tolerance (~1e-9); re-integrating its
    jerks from the exact start and correcting them keeps every junction
    (and the place) exact, so the trajectory is continuous to rounding.
    steps must hold >= 3 non-zero steps (:func:`refine`); raises
    ArithmeticError if the corrected end still misses the target.
    """
    n = len(steps)
    gamma = np.zeros((3, n))
    acc = np.eye(3)
    for i in range(n - 1, -1, -1):
        h = steps[i]
        gamma[:, i] = acc @ np.array([h ** 3 / 6.0, 0.5 * h * h, h])
        acc = acc @ _transition(h)
    end = integrate(start, steps, jerk)[-1]
    fix, *_ = np.linalg.lstsq(gamma, target - end, rcond=None)
    jerk = jerk + fix
    miss = np.abs(integrate(start, steps, jerk)[-1] - target)
    scale = 1.0 + np.abs(target) + np.abs(start)
    if np.any(miss > REPAIR_TOL * scale):
        raise ArithmeticError(f'a junction repair misses its state by {miss.max():.3g}')
    return jerk


def _target(phases, p, end):
    """Return the state (3, c) phase p must end in exactly, or None (its end is free)."""
    ph = phases[p]
    if ph.kind == 'segment':
        if ph.end_state is not None:
            return np.asarray(ph.end_state, dtype=float)[:, None]
        if ph.end_rest:
            return np.array([[ph.length], [0.0], [0.0]])
        if p + 1 < len(phases) and not ph.end_min <= end[0, 0] <= ph.length:
            # Drift from the LP tolerance put the junction outside the sphere or past the
            # corner (a blend of a tiny sphere, entered almost at rest): move it in.
            target = end.copy()
            target[0, 0] = min(max(end[0, 0], ph.end_min), ph.length)
            return target
        return None
    if phases[p + 1].kind == 'blend':
        # A point junction: exactly at the touching point, the velocity free.
        target = end.copy()
        target[0] = ph.end_point
        return target
    along = end @ ph.g_out
    along[0] = min(along[0], phases[p + 1].start_max)
    return np.outer(along, ph.g_out)


def exact_motion(phases, h, jerks):
    """
    Return the motion (per phase (steps, knots, jerk)) of the jerks, junctions exact.

    phases: the chain (or a window of it: its first phase may start and its
    last end in a fixed state); h (n_groups,) s; jerks: per phase (n, c).
    A segment ending in a blend needs no correction (it is on its line by
    construction); one ending at rest or in a fixed state is corrected to
    reach it exactly, and a blend to end exactly on its outgoing line with
    velocity and acceleration along it.  The corrections are of the order of
    the LP's error; skipping them where not needed keeps very short
    segments (blends meeting in the middle) free of large corrective jerks.
    """
    out = []
    first = phases[0]
    start = (np.zeros((3, 1)) if first.start_state is None
             else np.asarray(first.start_state, dtype=float)[:, None])
    for p, ph in enumerate(phases):
        jerk = jerks[p]
        steps = h[ph.groups]
        knots = integrate(start, steps, jerk)
        target = _target(phases, p, knots[-1])
        if target is not None:
            steps, jerk = refine(steps, jerk)
            jerk = repair(start, target, steps, jerk)
            knots = integrate(start, steps, jerk)
            knots[-1] = target
        out.append((steps, knots, jerk))
        end = knots[-1]
        if p + 1 < len(phases):
            nxt = phases[p + 1]
            if nxt.kind == 'blend' and ph.kind == 'blend':
                start = end @ (nxt.basis.T @ ph.basis).T
                start[0] = nxt.start_point
            elif nxt.kind == 'blend':
                start = np.outer([end[0, 0] - ph.length, end[1, 0], end[2, 0]], nxt.g_in)
            elif ph.kind == 'blend':
                start = (end @ ph.g_out)[:, None]
            else:
                start = np.zeros((3, 1))
    return out


def exact_peaks(axes, motion):
    """
    Return the largest (|v|, |a|, |j|) over their limits of a motion, per axis.

    axes: per phase (basis (D, c): the phase's coordinates to the axes it
    is limited on, vmax, amax, jmax (D,)).  Per step and axis the velocity
    is quadratic: its extremum inside the step (where the acceleration
    crosses zero) is found in closed form.  Returns three arrays (D,).
    """
    out = None
    for (basis, vmax, amax, jmax), (steps, knots, jerk) in zip(axes, motion):
        v, a = knots[:, 1] @ basis.T, knots[:, 2] @ basis.T     # (n + 1, D)
        u = jerk @ basis.T                                      # (n, D)
        with np.errstate(divide='ignore', invalid='ignore'):
            ts = np.where(u != 0.0, -a[:-1] / u, -1.0)
        inside = (ts > 0.0) & (ts < steps[:, None])
        ts = np.where(inside, ts, 0.0)
        vs = np.where(inside, v[:-1] + ts * (a[:-1] + 0.5 * ts * u), 0.0)
        ratios = (np.abs(np.vstack([v, vs])).max(axis=0) / vmax,
                  np.abs(a).max(axis=0) / amax,
                  np.abs(u[steps > 0.0]).max(axis=0, initial=0.0) / jmax)
        out = ratios if out is None else tuple(np.maximum(o, r) for o, r in zip(out, ratios))
    return out


def scale_factor(v_ratio, a_ratio, j_ratio):
    """Return the least lam >= 1 with v / lam, a / lam^2, j / lam^3 within their limits."""
    lam = max(1.0, float(np.max(v_ratio)), float(np.max(a_ratio)) ** 0.5,
              float(np.max(j_ratio)) ** (1.0 / 3.0))
    # The scaled peaks land on the limits up to rounding: a hair more keeps them within.
    return lam * (1.0 + 1e-12) if lam > 1.0 else lam
