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

"""Quaternion algebra, rotation vectors and the left Jacobian against rotation matrices."""

import math

import numpy as np
from pickplace_ros.planner import PlanningError, rotation
import pytest

RNG = np.random.default_rng(5)


def matrix(q):
    """Return the 3 x 3 rotation of a unit quaternion (x, y, z, w): the textbook formula."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rodrigues(r):
    """Return the rotation matrix of rotation vector r (Rodrigues' formula)."""
    t = np.linalg.norm(r)
    if t == 0.0:
        return np.eye(3)
    k = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]]) / t
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k


def _quaternions(n):
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1)[:, None]


def test_product_exp_log_against_matrices():
    q1, q2 = _quaternions(50), _quaternions(50)
    for a, b, ab in zip(q1, q2, rotation.multiply(q1, q2)):
        np.testing.assert_allclose(matrix(ab), matrix(a) @ matrix(b), atol=1e-14)
        np.testing.assert_allclose(matrix(rotation.conjugate(a)), matrix(a).T, atol=1e-14)
    r = RNG.normal(size=(50, 3)) * RNG.uniform(0, 1, size=(50, 1)) * 3.0
    for v, q in zip(r, rotation.exp(r)):
        np.testing.assert_allclose(matrix(q), rodrigues(v), atol=1e-14)
    for q, v in zip(q1, rotation.log(q1)):
        assert np.linalg.norm(v) <= math.pi
        np.testing.assert_allclose(rodrigues(v), matrix(q), atol=1e-13)
    np.testing.assert_array_equal(rotation.log(q1), rotation.log(-q1))
    np.testing.assert_allclose(rotation.exp(np.zeros(3)), [0, 0, 0, 1])
    np.testing.assert_allclose(rotation.log(np.array([1e-20, 0, 0, 1.0])), [2e-20, 0, 0])


def test_angle_between():
    q1, q2 = _quaternions(50), _quaternions(50)
    for a, b, ang in zip(q1, q2, rotation.angle_between(q1, q2)):
        cos = (np.trace(matrix(a) @ matrix(b).T) - 1) / 2
        assert ang == pytest.approx(math.acos(np.clip(cos, -1, 1)), abs=1e-7)
    np.testing.assert_array_equal(rotation.angle_between(q1, -q2),
                                  rotation.angle_between(q1, q2))


def test_half_turn_tie_break():
    # Exact and rounded half turns: +pi about the axis whose first clear component is > 0.
    for axis in ([0, 0, 1], [0, 0, -1], [0, -1, 1], [-1, 2, 0.5], [1e-13, -1, 0]):
        axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        lead = axis[np.argmax(np.abs(axis) > rotation.HALF_TURN_PRECISION)]
        want = math.pi * axis * math.copysign(1.0, lead)
        for w in (0.0, -0.0, 1e-13, -1e-13):
            q = np.append(axis * math.sqrt(1 - w * w), w)
            np.testing.assert_allclose(rotation.log(q), want, atol=1e-12)
            np.testing.assert_array_equal(rotation.log(q), rotation.log(-q))
            assert rotation.hemisphere_sign(q) == -rotation.hemisphere_sign(-q)


def test_normalize_errors_name_the_waypoint():
    q = [[0, 0, 0, 2.0], [0, 0, 0, 0]]
    with pytest.raises(PlanningError, match='waypoint 1: quaternion .* has norm 0') as info:
        rotation.normalize(q)
    assert info.value.index == 1
    with pytest.raises(PlanningError, match='pose 0: quaternion .* not finite'):
        rotation.normalize([[math.nan, 0, 0, 1]], what='pose')
    np.testing.assert_array_equal(rotation.normalize([[0, 0, 0, -2.0]]), [[0, 0, 0, -1.0]])


def test_jacobian_coefficients_series_and_bounds():
    # Series (t <= 4) and closed forms agree where they meet; magnitudes fall on [0, pi],
    # so the values at 0 (A0, ...) bound them there (the pose module relies on this).
    t = np.array([rotation.SERIES_ANGLE * (1 - 1e-12), rotation.SERIES_ANGLE * (1 + 1e-12)])
    lo, hi = np.array(rotation.jacobian_coefficients(t * t)).T
    np.testing.assert_allclose(lo, hi, rtol=1e-9, atol=1e-15)
    s = np.linspace(0, math.pi, 2001) ** 2
    coeffs = np.abs(np.array(rotation.jacobian_coefficients(s)))
    assert (np.diff(coeffs, axis=1) <= 1e-15).all()
    np.testing.assert_allclose(coeffs[:, 0], [rotation.A0, rotation.AS0, rotation.ASS0,
                                              rotation.B0, rotation.BS0, rotation.BSS0])
    # The closed forms themselves at a few angles, and the s-derivatives numerically.
    for t in (0.1, 1.0, 3.0, 5.0):
        a, a_s, a_ss, b, b_s, b_ss = rotation.jacobian_coefficients(np.array(t * t))
        assert a == pytest.approx((1 - math.cos(t)) / t ** 2, rel=1e-12)
        assert b == pytest.approx((t - math.sin(t)) / t ** 3, rel=1e-12)
        h = 1e-5
        lo = rotation.jacobian_coefficients(np.array(t * t - h))
        hi = rotation.jacobian_coefficients(np.array(t * t + h))
        assert a_s == pytest.approx((hi[0] - lo[0]) / (2 * h), rel=1e-6, abs=1e-12)
        assert a_ss == pytest.approx((hi[1] - lo[1]) / (2 * h), rel=1e-6, abs=1e-12)
        assert b_s == pytest.approx((hi[3] - lo[3]) / (2 * h), rel=1e-6, abs=1e-12)
        assert b_ss == pytest.approx((hi[4] - lo[4]) / (2 * h), rel=1e-6, abs=1e-12)


def test_angular_rates_against_differences():
    """omega, alpha, jerk of q = exp(rho(t)) q0 for a cubic rho(t), from differences of q."""
    q0 = _quaternions(1)[0]
    c = RNG.normal(size=(4, 3)) * np.array([[1.0], [1.0], [1.0], [1.0]])
    h = 1e-4
    t = np.arange(-3, 4) * h + 0.4
    powers = t[:, None] ** np.arange(4)
    rho = powers @ c
    d1 = (powers[:, :3] * [1, 2, 3]) @ c[1:]
    d2 = (powers[:, :2] * [2, 6]) @ c[2:]
    d3 = np.tile(6 * c[3], (len(t), 1))
    omega, alpha, jerk = rotation.angular_rates(rho, d1, d2, d3)
    q = rotation.multiply(rotation.exp(rho), q0)
    i = 3
    conj = rotation.conjugate(q[i])
    dq = (q[i + 1] - q[i - 1]) / (2 * h)
    np.testing.assert_allclose(2 * rotation.multiply(dq, conj)[:3], omega[i], atol=1e-6)
    np.testing.assert_allclose(omega[i], rotation.left_jacobian(rho[i]) @ d1[i], atol=1e-14)
    np.testing.assert_allclose((omega[i + 1] - omega[i - 1]) / (2 * h), alpha[i], atol=1e-6)
    np.testing.assert_allclose((alpha[i + 1] - alpha[i - 1]) / (2 * h), jerk[i], atol=1e-5)
