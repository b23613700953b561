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
A piecewise-polynomial trajectory: duration, sampling and limit checks.

Every piece is a polynomial of degree <= 6 in its local time, one column per
axis.  Straight segments and the time-optimal blends are cubic (constant jerk
per phase); the Lloyd-Hayward blend is of degree 6.  Sampling is vectorised
over any number of times.
"""

import numpy as np

#: Polynomial coefficients stored per piece (degree 6 and lower).
N_COEFFS = 7

# Factors turning position coefficients into those of the derivatives.
_DERIV = [np.arange(1, N_COEFFS - d, dtype=float) for d in range(N_COEFFS)]


def track_coeffs(durations, jerks, v0):
    """
    Integrate a 1-D constant-jerk motion from s = 0, speed v0, acceleration 0.

    durations, jerks: sequences (P,) in s and units/s^3; zero-length phases
    are dropped.  Returns (durations, rows): lists over the kept phases, each
    row (s0, v0, a0 / 2, j / 6), the cubic in the phase's local time.
    Scalar arithmetic: this runs once per segment and blend.
    """
    s, v, a = 0.0, float(v0), 0.0
    kept, rows = [], []
    for d, j in zip(durations, jerks):
        d = float(d)
        j = float(j)
        if d <= 0.0:
            continue
        kept.append(d)
        rows.append((s, v, 0.5 * a, j / 6.0))
        s += d * (v + d * (0.5 * a + d * j / 6.0))
        v += d * (a + 0.5 * d * j)
        a += d * j
    return kept, rows


class PieceBuilder:
    """
    Collect polynomial pieces in time order and build the arrays once.

    A track piece is x0 + e_a s_a(tau) + e_b s_b(tau) with cubic 1-D tracks
    s_a, s_b (segments use one term, the time-optimal blends two); a block
    piece brings its own coefficients.  Building all at the end keeps numpy
    off the per-piece path, which matters for 10,000-waypoint plans.
    """

    def __init__(self, dim):
        self._dim = dim
        self._dur, self._kinds, self._indices = [], [], []
        self._x0, self._ea, self._ca, self._eb, self._cb, self._rows = [], [], [], [], [], []
        self._blocks = []
        self._zero = np.zeros(dim)
        self._zero4 = (0.0, 0.0, 0.0, 0.0)

    def add_track(self, kind, index, x0, durations, e_a, rows_a, e_b=None, rows_b=None):
        """Add pieces x0 + e_a s_a + e_b s_b; rows from :func:`track_coeffs` (same phases)."""
        for q, d in enumerate(durations):
            self._rows.append(len(self._dur))
            self._dur.append(d)
            self._kinds.append(kind)
            self._indices.append(index)
            self._x0.append(x0)
            self._ea.append(e_a)
            self._ca.append(rows_a[q])
            self._eb.append(self._zero if e_b is None else e_b)
            self._cb.append(self._zero4 if rows_b is None else rows_b[q])

    def add_block(self, kind, index, durations, coeffs):
        """Add pieces with their own coefficients, coeffs (Q, K, D) with K <= 7."""
        for q, d in enumerate(durations):
            self._blocks.append((len(self._dur), coeffs[q]))
            self._dur.append(float(d))
            self._kinds.append(kind)
            self._indices.append(index)

    def build(self):
        """Return (durations (P,), coeffs (P, 7, D), kinds, indices)."""
        coeffs = np.zeros((len(self._dur), N_COEFFS, self._dim))
        if self._rows:
            rows = np.array(self._rows)
            x0 = np.array(self._x0)
            ca = np.array(self._ca)
            cb = np.array(self._cb)
            block = ca[:, :, None] * np.array(self._ea)[:, None, :]
            block += cb[:, :, None] * np.array(self._eb)[:, None, :]
            block[:, 0] += x0
            coeffs[rows, :4] = block
        for row, c in self._blocks:
            coeffs[row, :c.shape[0]] = c
        return np.array(self._dur), coeffs, self._kinds, self._indices


def derivative_coeffs(coeffs):
    """Return the coefficients of the first derivative, same shape (P, 7, D)."""
    out = np.zeros_like(coeffs)
    out[:, :-1] = coeffs[:, 1:] * _DERIV[0][None, :, None]
    return out


def _horner(coeffs, tau):
    """Evaluate polynomials coeffs (K, 7, D) at local times tau (K,), giving (K, D)."""
    out = coeffs[:, -1].copy()
    for k in range(N_COEFFS - 2, -1, -1):
        out *= tau[:, None]
        out += coeffs[:, k]
    return out


# The least interval between the last grid time and the end, s: far above the nanosecond
# resolution of builtin_interfaces/Duration, far below any period (update_rate <= 1 kHz).
END_GAP_S = 1e-6


def uniform_times(duration, rate):
    """
    Return the times k / rate (k = 0, 1, ...) before duration, plus exactly duration, (K,) s.

    duration in s (>= 0), rate in Hz (> 0): the sampling of every sample_uniform. The times
    are strictly increasing by at least END_GAP_S: a grid time closer than that to the end
    (1.19, 1.2, 1.2000000000000002 at 100 Hz) is replaced by the end itself, since messages
    carry whole nanoseconds and a controller interpolating between two equal times divides
    by zero.
    """
    if not rate > 0:
        raise ValueError(f'rate must be > 0, got {rate!r}')
    count = int(np.floor(duration * rate))
    t = np.arange(count + 1, dtype=float) / rate
    t = t[t <= duration - END_GAP_S]
    return np.append(t, float(duration)) if len(t) else np.array([float(duration)])


def peak_ratios(velocity, acceleration, jerk, limits):
    """
    Return peak |v|, |a|, |j| per axis over the limits: what every limit_report gives.

    velocity, acceleration, jerk: (K, D) samples; limits: Limits with D axes.
    A dict with keys 'velocity', 'acceleration', 'jerk', each (D,) of
    peak / limit (<= 1 within the limits).
    """
    return {'velocity': np.abs(velocity).max(axis=0) / limits.velocity,
            'acceleration': np.abs(acceleration).max(axis=0) / limits.acceleration,
            'jerk': np.abs(jerk).max(axis=0) / limits.jerk}


class Trajectory:
    """
    A planned motion through waypoints, sampled on demand.

    Built by ``pickplace_ros.planner.plan``.  Attributes:

    - duration: motion time in s.
    - waypoints: (M, D) the waypoints actually planned through (after
      duplicate and colinear removal); effective_blend_radii: (N,) the
      blend radius used at each *input* waypoint, in the axes' units.
    - intervals: list of (kind, index, t_start, t_end), kind
      'segment' (index: segment i from waypoint i to i+1 of
      waypoints) or 'blend' (index: the waypoint of waypoints).
    - ``limits``: the ``Limits`` used;
      mode: the blend mode.
    """

    def __init__(self, durations, coeffs, kinds, indices, waypoints, effective_blend_radii,
                 limits, mode, input_index=None):
        self._dur = np.asarray(durations, dtype=float)
        self._c = [np.asarray(coeffs, dtype=float)]
        for _ in range(3):
            self._c.append(derivative_coeffs(self._c[-1]))
        self._t0 = np.concatenate(([0.0], np.cumsum(self._dur)[:-1]))[:self._dur.size]
        self.duration = float(self._dur.sum())
        self.waypoints = np.asarray(waypoints, dtype=float)
        self.effective_blend_radii = np.asarray(effective_blend_radii, dtype=float)
        self.limits = limits
        self.mode = mode
        self.input_index = input_index
        self._kinds = list(kinds)
        self._indices = list(indices)
        self.intervals = self._group_intervals()

    @property
    def dimension(self):
        """Return the number of axes D."""
        return self.waypoints.shape[1]

    @property
    def piece_boundaries(self):
        """Start times of all pieces plus the end time, shape (P + 1,), s."""
        return np.append(self._t0, self.duration)

    def _group_intervals(self):
        out = []
        for kind, index, t0, d in zip(self._kinds, self._indices, self._t0, self._dur):
            if out and out[-1][0] == kind and out[-1][1] == index:
                out[-1][3] = t0 + d
            else:
                out.append([kind, index, t0, t0 + d])
        return [tuple(item) for item in out]

    def sample(self, t):
        """
        Sample at time(s) t in s.

        Returns (position, velocity, acceleration, jerk): shape (len(t), D)
        for an array of times, (D,) for a scalar.  Times are clipped to
        [0, duration]; at and after the end the place position at rest.
        """
        scalar = np.ndim(t) == 0
        t = np.atleast_1d(np.asarray(t, dtype=float))
        dim = self.dimension
        if self._dur.size == 0:
            p = np.broadcast_to(self.waypoints[-1], (t.size, dim)).copy()
            z = np.zeros_like(p)
            out = (p, z, z.copy(), z.copy())
        else:
            tc = np.clip(t, 0.0, self.duration)
            idx = np.clip(np.searchsorted(self._t0, tc, side='right') - 1, 0, self._dur.size - 1)
            tau = np.clip(tc - self._t0[idx], 0.0, self._dur[idx])
            out = tuple(_horner(c[idx], tau) for c in self._c)
            # Pick and place are exact: the polynomials reproduce them only up to rounding.
            start = t <= 0.0
            out[0][start] = self.waypoints[0]
            end = t >= self.duration
            out[0][end] = self.waypoints[-1]
            for arr in out[1:]:
                arr[end] = 0.0
        if scalar:
            return tuple(arr[0] for arr in out)
        return out

    def sample_uniform(self, rate):
        """
        Sample at times k / rate (k = 0, 1, ...) before the end, plus exactly the end.

        rate in Hz.  Returns (t (K,), position, velocity, acceleration, jerk), each (K, D).
        """
        t = uniform_times(self.duration, rate)
        return (t,) + self.sample(t)

    def stop_trajectory(self, t_stop):
        """Return the jerk-limited stop along this path from t_stop in s (see stopping.py)."""
        from .stopping import stop_trajectory
        return stop_trajectory(self, t_stop)

    def dense_times(self, per_piece=24):
        """Return sample times covering every piece densely, boundaries included, shape (K,)."""
        if self._dur.size == 0:
            return np.zeros(1)
        u = np.linspace(0.0, 1.0, per_piece)
        t = (self._t0[:, None] + self._dur[:, None] * u[None, :]).ravel()
        return np.append(t, self.duration)

    def limit_report(self, per_piece=24):
        """
        Peak |v|, |a|, |j| per axis over the limits, from dense sampling.

        Returns a dict with keys 'velocity', 'acceleration', 'jerk', each an
        array (D,) of peak / limit (<= 1 within the limits).  Jerk is sampled
        inside the pieces only (it jumps between them).
        """
        if self._dur.size == 0:
            zero = np.zeros(self.dimension)
            return {'velocity': zero, 'acceleration': zero.copy(), 'jerk': zero.copy()}
        u = np.linspace(0.0, 1.0, per_piece)
        idx = np.repeat(np.arange(self._dur.size), per_piece)
        tau = (self._dur[:, None] * u[None, :]).ravel()
        _, v, a, j = (_horner(c[idx], tau) for c in self._c)
        return peak_ratios(v, a, j, self.limits)
