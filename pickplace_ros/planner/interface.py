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
The trajectory interface shared by the 3-D, pose and stop trajectories.

An abstract base class rather than a ``typing.Protocol``: the three kinds
share real behaviour (the uniform grid of ``sample_uniform``, the dense
``limit_report``, reading the limited rates), which a Protocol cannot hold,
and a new kind (the optimal mode's re-timed plan, say) that forgets a method
fails when it is built, not when a node first calls it.

What a trajectory is, for its users (node, CLI, tests)::

    traj.duration                  # s, motion from t = 0 to rest
    traj.limits, traj.mode         # the Limits kept and the blend law's name
    traj.effective_blend_radii     # (N,) per input waypoint
    traj.piece_boundaries          # (P + 1,) s: where a derivative may jump
    traj.sample(t)                 # the kind's sample at time(s) t in s
    traj.sample_uniform(rate)      # (t, *sample) or (t, sample), rate in Hz
    traj.limit_report()            # dict of peak / limit per axis, dense
    traj.stop_trajectory(t_stop)   # a jerk-limited stop along the path

What a kind provides: ``sample``, ``piece_boundaries``, ``dense_times`` (the
times of the limit check), ``split_rates`` / ``join_rates`` (the limited
rates of a sample as (v, a, j) arrays (K, D), D the number of limits) and
``stop_trajectory``.
"""

import abc

import numpy as np

from .sampling import peak_ratios, uniform_times


class MotionTrajectory(abc.ABC):
    """
    A planned motion on the time base t in [0, duration] s (see the module docstring).

    Subclasses set ``duration`` (s), ``limits`` (Limits), ``mode`` (str) and
    ``effective_blend_radii`` ((N,) in the axes' units).
    """

    #: Whether sample_uniform returns (t, *sample) (True: 3-D plans) or (t, sample).
    flat_uniform = True

    @abc.abstractmethod
    def sample(self, t):
        """Return the sample at time(s) t in s: fields (K, ...) for arrays, (...) for scalars."""

    @property
    @abc.abstractmethod
    def piece_boundaries(self) -> np.ndarray:
        """Return the times (s) where a derivative may jump, start and end included."""

    @abc.abstractmethod
    def dense_times(self) -> np.ndarray:
        """Return the sample times (K,) s of the dense limit check."""

    @abc.abstractmethod
    def split_rates(self, sample) -> tuple:
        """Return (v, a, j) of the limited axes of an array sample, each (K, D)."""

    @abc.abstractmethod
    def join_rates(self, sample, rates):
        """Return sample (array times) with its limited rates replaced by rates (v, a, j)."""

    @abc.abstractmethod
    def stop_trajectory(self, t_stop: float) -> 'MotionTrajectory':
        """Return the jerk-limited stop along this path from t_stop in s."""

    def rates(self, t) -> tuple:
        """Return (v, a, j) of the limited axes at times t (K,) s, each (K, D)."""
        return self.split_rates(self.sample(np.asarray(t, dtype=float)))

    def sample_uniform(self, rate: float) -> tuple:
        """
        Sample at times k / rate (k = 0, 1, ...) before the end, plus exactly the end.

        rate in Hz.  Returns (t (K,), *sample) when flat_uniform (a 3-D
        plan: t, position, velocity, acceleration, jerk, each (K, D)), else
        (t, sample) (a pose plan: t, PoseSample).
        """
        t = uniform_times(self.duration, rate)
        sample = self.sample(t)
        return (t,) + tuple(sample) if self.flat_uniform else (t, sample)

    def limit_report(self) -> dict:
        """
        Peak |v|, |a|, |j| per limited axis over the limits, from dense sampling.

        Returns a dict with keys 'velocity', 'acceleration', 'jerk', each an
        array (D,) of peak / limit (<= 1 within the limits).
        """
        return peak_ratios(*self.rates(self.dense_times()), self.limits)


def first_of(sample):
    """Return the sample of the first time of an array sample (same type, fields (...))."""
    values = [np.asarray(field)[0] for field in sample]
    return sample._make(values) if hasattr(sample, '_make') else tuple(values)
