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
Sums, norms, minima and maxima along a short last axis, and cross products.

Column by column, with numpy's bits.

numpy sums a row of fewer than 8 elements from left to right, starting
from 0 (its pairwise summation pairs only from 8 on), but with a loop per
row: on the (K, 3) and (K, 6) arrays of a 10,000-waypoint plan that costs
about 0.4 ms a call, the same operations column by column (one numpy call
per column) a tenth of that.  :func:`sums` and :func:`norms` do those very
operations in that order, so they return the bits of their numpy
counterparts, signed zeros, infinities and NaN included; :func:`minima`
and :func:`maxima` return the values of ``x.min(axis=-1)`` and
``x.max(axis=-1)``, bit for bit on rows of up to 4 (numpy's order there)
and on any row without zeros of both signs or NaN (an extremum is then the
same in any order); rows of 8 or more go to numpy itself.  :func:`cross`
is ``np.cross`` of (..., 3) vectors, its operations without its set-up.
``test_planner_batches`` checks them all.
"""

import numpy as np

#: Rows at least this long are reduced by numpy itself (pairwise, not left to right).
_SHORT = 8


def sums(x):
    """Return ``x.sum(axis=-1)`` (...,) of x (..., D), the same bits."""
    x = np.asarray(x, dtype=float)
    if x.shape[-1] >= _SHORT or x.shape[-1] == 0:
        return x.sum(axis=-1)
    out = 0.0 + x[..., 0]
    for k in range(1, x.shape[-1]):
        out += x[..., k]
    return out


def norms(x):
    """Return ``np.linalg.norm(x, axis=-1)`` (...,) of x (..., D), the same bits."""
    x = np.asarray(x, dtype=float)
    return np.sqrt(sums(x * x))


def minima(x):
    """Return ``x.min(axis=-1)`` (...,) of x (..., D), D >= 1 (bits: see the module docstring)."""
    return _extrema(x, np.minimum)


def maxima(x):
    """Return ``x.max(axis=-1)`` (...,) of x (..., D), D >= 1 (bits: see the module docstring)."""
    return _extrema(x, np.maximum)


def _extrema(x, pick):
    """Reduce x (..., D) along its last axis by pick (np.minimum or np.maximum)."""
    x = np.asarray(x, dtype=float)
    if x.shape[-1] >= _SHORT:
        return pick.reduce(x, axis=-1)
    out = x[..., 0].copy()
    for k in range(1, x.shape[-1]):
        pick(out, x[..., k], out=out)
    return out


def cross(a, b):
    """Return the cross products (..., 3) of vectors a, b (..., 3), broadcast: numpy's bits."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out
