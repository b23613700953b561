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
Sampling helpers shared by every trajectory kind: a leaf module (numpy only).

The uniform time grid of every ``sample_uniform`` and the peak ratios of
every ``limit_report`` live here, so the trajectory kinds (plan, poses,
stop) share them without importing one another.
"""

import numpy as np

#: The least interval between the last grid time and the end, s: far above the nanosecond
#: resolution of builtin_interfaces/Duration, far below any period (update_rate <= 1 kHz).
END_GAP_S = 1e-6
#: Samples per polynomial piece in the dense limit checks (both piece ends included).
DENSE_PER_PIECE = 24


def uniform_times(duration: float, rate: float) -> np.ndarray:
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


def piece_times(starts: np.ndarray, durations: np.ndarray,
                per_piece: int = DENSE_PER_PIECE) -> np.ndarray:
    """
    Return per_piece times across each piece, both ends included, plus the end, (K,) s.

    starts, durations: (P,) piece start times and durations in s.
    """
    if durations.size == 0:
        return np.zeros(1)
    u = np.linspace(0.0, 1.0, per_piece)
    t = (starts[:, None] + durations[:, None] * u[None, :]).ravel()
    return np.append(t, float(starts[-1] + durations[-1]))


def peak_ratios(velocity, acceleration, jerk, limits) -> dict:
    """
    Return peak |v|, |a|, |j| per axis over the limits: what every limit_report gives.

    velocity, acceleration, jerk: (K, D) samples; limits: Limits with D axes.
    A dict with keys 'velocity', 'acceleration', 'jerk', each (D,) of
    peak / limit (<= 1 within the limits).
    """
    return {'velocity': np.abs(velocity).max(axis=0) / limits.velocity,
            'acceleration': np.abs(acceleration).max(axis=0) / limits.acceleration,
            'jerk': np.abs(jerk).max(axis=0) / limits.jerk}
