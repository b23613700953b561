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
Tests of the Lloyd-Hayward blend, checked on the returned polynomial only.

Everything is measured from the coefficients blend_coefficients returns:
dense evaluation (positions and this file's own derivatives of the
polynomial), finite differences across the joints with the straight
motions, and an independent evaluation of x1 + alpha(s) (x2 - x1).  None of
the module's peak bookkeeping is reused except where it is the thing under
test (normalized_peaks against closed forms and against sampling).
"""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
from numpy.polynomial import polynomial as npoly
from pickplace_ros.planner import lloyd_hayward as lh
import pytest

VARIANTS = ('normal', 'special')
N_SAMPLES = 40001
REL_LIMIT = 1e-6
REL_SPHERE = 1e-9


def _expected_layout(eps, v, variant):
    """Return (duration, d_in, d_out) as the module docstring states them."""
    if variant == 'normal':
        return 2.0 * eps / v, eps, eps
    return eps / v, eps, 0.0


def _reference(tau, p, e1, e2, v, eps, duration):
    """
    Evaluate x1 + alpha(s) (x2 - x1) directly; tau (n,) -> (n, D).

    Both variants leave the incoming line at t_c - eps / v, so t - t_c is
    tau - eps / v; only the window length (duration) differs.
    """
    # Computed axis-major, (D, n): numpy's loops then run over the n samples, not the D axes.
    u = tau - eps / v
    s = tau / duration
    # 10 s^3 - 15 s^4 + 6 s^5, in Horner form (powers of an array cost ten times more).
    alpha = s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
    x1 = p[:, None] + (e1 * v)[:, None] * u
    x2 = p[:, None] + (e2 * v)[:, None] * u
    return (x1 + alpha * (x2 - x1)).T


def _pair(dim, angle_deg, rng):
    """Return unit (e1, e2) in a random plane of R^dim, angle_deg apart."""
    basis, _ = np.linalg.qr(rng.normal(size=(dim, 2)))
    u, w = basis[:, 0], basis[:, 1]
    t = math.radians(angle_deg)
    e2 = math.cos(t) * u + math.sin(t) * w
    return u, e2 / np.linalg.norm(e2)


def _random_unit(dim, rng):
    e = rng.normal(size=dim)
    return e / np.linalg.norm(e)


def _dense(tau, coeffs):
    """
    Return npoly.polyval(tau, coeffs) (D, n) of coeffs (7, D) at tau (n,), with its bits.

    The same Horner steps (times tau, plus the next coefficient), done in place on one
    array: a third of polyval's cost on the 40,001 samples.
    """
    out = np.empty((coeffs.shape[1], len(tau)))
    out[:] = coeffs[-1][:, None]
    for c in coeffs[-2::-1]:
        out *= tau
        out += c[:, None]
    return out


def _piecewise(tau, p, e1, e2, v, d_in, d_out, duration, coeffs):
    """
    Position of straight-in, blend, straight-out at times tau (n,) -> (n, D).

    tau = 0 is the start of the blend, tau = duration its end.
    """
    tau = np.asarray(tau, dtype=float)
    blend = npoly.polyval(np.clip(tau, 0.0, duration), coeffs).T
    before = (p - d_in * e1) + np.outer(tau, v * e1)
    after = (p + d_out * e2) + np.outer(tau - duration, v * e2)
    return np.where((tau < 0)[:, None], before, np.where((tau > duration)[:, None], after, blend))


def check_geometry(p, e1, e2, v, eps, variant):
    """Check one blend: shape, window, ends, C2 joints, sphere, reference formula."""
    p, e1, e2 = (np.asarray(a, dtype=float) for a in (p, e1, e2))
    dim = p.size
    duration, coeffs = lh.blend_coefficients(p, e1, e2, v, eps, variant=variant)
    coeffs = np.asarray(coeffs)
    assert coeffs.shape == (7, dim)
    want_dur, d_in, d_out = _expected_layout(eps, v, variant)
    assert duration == pytest.approx(want_dur, rel=1e-12)
    assert lh.blend_extent(eps, variant) == pytest.approx((d_in, d_out), rel=1e-12, abs=0)

    tau = np.linspace(0.0, duration, N_SAMPLES)
    x = _dense(tau, coeffs).T
    scale = eps + np.max(np.abs(p))
    # The polynomial is the Lloyd-Hayward blend itself, everywhere (what assert_allclose with
    # rtol 0 asserts, without its cost of a per-element report on 40,001 x D samples).
    off = np.abs(x - _reference(tau, p, e1, e2, v, eps, duration))
    assert off.shape == x.shape and off.max() <= 1e-10 * scale, \
        f'blend off the reference formula by {off.max()} at tau = {tau[off.argmax() // dim]}'
    # Inside the blend sphere.
    assert np.max(np.linalg.norm(x - p, axis=1)) <= eps * (1 + REL_SPHERE)

    # End conditions, from this file's own derivatives of the polynomial.
    vel_c, acc_c = npoly.polyder(coeffs, 1), npoly.polyder(coeffs, 2)
    at = np.array([0.0, duration])
    xs, vs, acs = (npoly.polyval(at, c).T for c in (coeffs, vel_c, acc_c))
    np.testing.assert_allclose(xs[0], p - d_in * e1, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(xs[1], p + d_out * e2, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(vs[0], v * e1, rtol=0, atol=1e-9 * v)
    np.testing.assert_allclose(vs[1], v * e2, rtol=0, atol=1e-9 * v)
    acc_scale = v * v / eps
    np.testing.assert_allclose(acs, 0.0, rtol=0, atol=1e-9 * acc_scale)

    # Analytic derivatives agree with central differences of the positions.
    h = duration * 1e-4
    mid = np.linspace(2 * h, duration - 2 * h, 101)
    fd_v = (npoly.polyval(mid + h, coeffs) - npoly.polyval(mid - h, coeffs)).T / (2 * h)
    fd_a = (npoly.polyval(mid + h, coeffs) - 2 * npoly.polyval(mid, coeffs)
            + npoly.polyval(mid - h, coeffs)).T / (h * h)
    np.testing.assert_allclose(fd_v, npoly.polyval(mid, vel_c).T, rtol=0, atol=1e-6 * v)
    np.testing.assert_allclose(fd_a, npoly.polyval(mid, acc_c).T, rtol=0,
                               atol=1e-4 * acc_scale)

    # C2 across both joints with the straight motions: the first difference
    # tends to the line's velocity and the second difference to zero, at the
    # rate of a jerk step (linear in h), not an acceleration step (constant).
    for joint, v_line in ((0.0, v * e1), (duration, v * e2)):
        seconds = []
        for h in (duration * 1e-3, duration * 1e-4):
            t3 = np.array([joint - h, joint, joint + h])
            y = _piecewise(t3, p, e1, e2, v, d_in, d_out, duration, coeffs)
            np.testing.assert_allclose((y[2] - y[0]) / (2 * h), v_line, rtol=0, atol=1e-5 * v)
            seconds.append(np.max(np.abs(y[2] - 2 * y[1] + y[0])) / (h * h))
        assert seconds[1] <= 1e-3 * acc_scale + 0.2 * seconds[0]
    return duration, coeffs


def _sampled_peaks(duration, coeffs):
    """
    Per-axis peak |d^k x / dtau^k| for k = 1, 2, 3 by dense sampling; (3, D).

    Each sampled maximum is refined on a fine grid around its sample so
    that an interior extremum is not underestimated by the grid spacing.
    """
    tau = np.linspace(0.0, duration, N_SAMPLES)
    step = tau[1] - tau[0]
    out = np.zeros((3, coeffs.shape[1]))
    for k in range(3):
        c = npoly.polyder(coeffs, k + 1)
        vals = np.abs(_dense(tau, c))
        for i in range(coeffs.shape[1]):
            j = int(np.argmax(vals[i]))
            fine = np.linspace(max(0.0, tau[j] - step), min(duration, tau[j] + step), 401)
            out[k, i] = max(vals[i, j], np.max(np.abs(npoly.polyval(fine, c[:, i]))))
    return out


def check_limits(e1, e2, eps, vmax, amax, jmax, variant, p=None):
    """Check that max_blend_speed is feasible on every axis and the largest such."""
    e1, e2 = np.asarray(e1, dtype=float), np.asarray(e2, dtype=float)
    dim = e1.size
    lims = np.stack([np.broadcast_to(np.asarray(a, dtype=float), (dim,))
                     for a in (vmax, amax, jmax)])
    v = lh.max_blend_speed(e1, e2, eps, vmax, amax, jmax, variant=variant)
    assert v > 0 and math.isfinite(v)
    p = np.zeros(dim) if p is None else np.asarray(p, dtype=float)
    duration, coeffs = check_geometry(p, e1, e2, v, eps, variant)
    ratio = _sampled_peaks(duration, coeffs) / lims
    assert np.max(ratio) <= 1 + REL_LIMIT, ratio
    assert np.max(ratio) >= 1 - REL_LIMIT, ratio
    return v, ratio


# --- closed forms and exact peaks ---------------------------------------

def _closed_form_acc_jerk(variant):
    """
    Peak |q''|, |q'''| per unit |e2_i - e1_i|, derived by hand.

    normal: q = (2s - 1) e1 + g(s) (e2 - e1) with g = (2s - 1) alpha(s),
    s = sigma / 2, g'' = 60 s (s - 1)(6 s^2 - 6 s + 1), |g''| <= 7.5 at s = 1/2,
    |g'''| <= 60 at the ends; each sigma-derivative halves.  special:
    h(sigma) = (sigma - 1) alpha(sigma); with r = 1 - sigma, h'' = (r alpha)''
    = 120 r^2 - 300 r^3 + 180 r^4, peak at r = (15 - sqrt 33) / 24, and
    |h'''| <= 60 at r = 1.
    """
    if variant == 'normal':
        return 7.5 / 4, 60.0 / 8
    r = (15 - math.sqrt(33)) / 24
    return 120 * r ** 2 - 300 * r ** 3 + 180 * r ** 4, 60.0


@pytest.mark.parametrize('variant', VARIANTS)
@pytest.mark.parametrize('angle', [1, 5, 30, 60, 90, 120, 150, 170, 179, 179.9])
def test_normalized_peaks_closed_form_and_sampling(variant, angle):
    rng = np.random.default_rng(int(angle * 10))
    e1, e2 = _pair(4, angle, rng)
    vel, acc, jerk = lh.normalized_peaks(e1, e2, variant=variant)
    a_unit, j_unit = _closed_form_acc_jerk(variant)
    de = np.abs(e2 - e1)
    np.testing.assert_allclose(acc, a_unit * de, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(jerk, j_unit * de, rtol=1e-9, atol=1e-12)
    duration, coeffs = lh.blend_coefficients(np.zeros(4), e1, e2, 1.0, 1.0, variant=variant)
    sampled = _sampled_peaks(duration, coeffs)
    np.testing.assert_allclose(np.stack([vel, acc, jerk]), sampled, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize('variant', VARIANTS)
def test_velocity_peak_exceeds_segment_velocities(variant):
    # A right-angle corner: the blend's axis speed exceeds v * max(|e1_i|, |e2_i|).
    e1, e2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    vel, _, _ = lh.normalized_peaks(e1, e2, variant=variant)
    assert np.max(vel) > 1.17
    # With loose acceleration and jerk limits the velocity limit decides, below
    # the straight-line track limit of either segment.
    v, ratio = check_limits(e1, e2, 0.5, [1.0, 1.0], 1e6, 1e9, variant)
    assert v < 1.0 / 1.17
    assert np.max(ratio[0]) == pytest.approx(1.0, rel=REL_LIMIT)
    # At the track limit itself the blend would break the velocity limit.
    duration, coeffs = lh.blend_coefficients(np.zeros(2), e1, e2, 1.0, 0.5, variant=variant)
    assert np.max(_sampled_peaks(duration, coeffs)[0]) > 1.17


# --- max_blend_speed: special cases ------------------------------------

@pytest.mark.parametrize('variant', VARIANTS)
def test_zero_radius_is_no_blend(variant):
    e1, e2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    assert lh.max_blend_speed(e1, e2, 0.0, 1.0, 1.0, 1.0, variant=variant) == 0.0


@pytest.mark.parametrize('variant', VARIANTS)
@pytest.mark.parametrize('dim', [2, 3, 6])
def test_colinear_is_track_limit(variant, dim):
    rng = np.random.default_rng(dim)
    e = _random_unit(dim, rng)
    vmax = rng.uniform(0.5, 5.0, dim)
    v = lh.max_blend_speed(e, e.copy(), 0.2, vmax, 1e-3, 1e-3, variant=variant)
    assert v == pytest.approx(np.min(vmax / np.abs(e)), rel=1e-12)
    duration, coeffs = check_geometry(np.ones(dim), e, e, v, 0.2, variant)
    # A straight line at constant speed: no acceleration anywhere.
    tau = np.linspace(0, duration, 1001)
    np.testing.assert_allclose(npoly.polyval(tau, npoly.polyder(coeffs, 2)), 0.0, atol=1e-9)


@pytest.mark.parametrize('variant', VARIANTS)
def test_speed_scales_with_radius(variant):
    # Only the jerk limit can bind: v = cbrt(j eps^2 / J), so v ~ eps^(2/3).
    e1, e2 = _pair(3, 100, np.random.default_rng(7))
    v1 = lh.max_blend_speed(e1, e2, 0.1, 1e9, 1e9, 1.0, variant=variant)
    v2 = lh.max_blend_speed(e1, e2, 0.8, 1e9, 1e9, 1.0, variant=variant)
    assert v2 / v1 == pytest.approx(8 ** (2 / 3), rel=1e-12)
    # Only the acceleration limit: v ~ sqrt(eps).
    v1 = lh.max_blend_speed(e1, e2, 0.1, 1e9, 1.0, 1e12, variant=variant)
    v2 = lh.max_blend_speed(e1, e2, 0.4, 1e9, 1.0, 1e12, variant=variant)
    assert v2 / v1 == pytest.approx(2.0, rel=1e-12)


def test_special_is_slower_than_normal():
    # Half the window for the same turn: never faster than the symmetric blend.
    rng = np.random.default_rng(3)
    for _ in range(50):
        dim = int(rng.integers(2, 7))
        e1, e2 = _random_unit(dim, rng), _random_unit(dim, rng)
        lim = [rng.uniform(0.5, 5, dim) for _ in range(3)]
        assert (lh.max_blend_speed(e1, e2, 0.3, *lim, variant='special')
                <= lh.max_blend_speed(e1, e2, 0.3, *lim, variant='normal') * (1 + 1e-12))


# --- input checks -------------------------------------------------------

def test_rejects_bad_input():
    e1, e2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    with pytest.raises(ValueError):
        lh.blend_coefficients([0, 0], e1, e2, 1.0, 0.1, variant='fast')
    with pytest.raises(ValueError):
        lh.normalized_peaks(e1, e2, variant='Normal')
    with pytest.raises(ValueError):
        lh.blend_coefficients([0, 0], [2.0, 0.0], e2, 1.0, 0.1)
    with pytest.raises(ValueError):
        lh.blend_coefficients([0, 0, 0], e1, e2, 1.0, 0.1)
    with pytest.raises(ValueError):
        lh.blend_coefficients([0, 0], e1, [0.0, 1.0, 0.0], 1.0, 0.1)
    for v, eps in ((0.0, 0.1), (-1.0, 0.1), (1.0, 0.0), (1.0, -0.1), (math.nan, 0.1)):
        with pytest.raises(ValueError):
            lh.blend_coefficients([0, 0], e1, e2, v, eps)
    with pytest.raises(ValueError):
        lh.max_blend_speed(e1, e2, -0.1, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        lh.max_blend_speed(e1, e2, 0.1, [1.0, 0.0], 1.0, 1.0)
    with pytest.raises(ValueError):
        lh.max_blend_speed(e1, e2, 0.1, 1.0, [1.0, 1.0, 1.0], 1.0)
    with pytest.raises(ValueError):
        lh.blend_extent(0.1, 'stop')


# --- angles, dimensions, differing limits --------------------------------

ANGLES = [1, 2, 10, 30, 45, 60, 90, 120, 135, 150, 170, 178, 179, 179.9]


@pytest.mark.parametrize('variant', VARIANTS)
@pytest.mark.parametrize('dim', [2, 3, 4, 5, 6])
@pytest.mark.parametrize('angle', ANGLES)
def test_angles_and_dimensions(variant, dim, angle):
    rng = np.random.default_rng(1000 * dim + int(angle * 10))
    e1, e2 = _pair(dim, angle, rng)
    # Per-axis limits that differ by 10x between axes.
    spread = 10.0 ** (np.arange(dim) % 2)
    vmax, amax, jmax = 1.5 * spread, 4.0 * spread[::-1], 40.0 * rng.permutation(spread)
    p = rng.uniform(-2, 2, dim)
    check_limits(e1, e2, 0.05, vmax, amax, jmax, variant, p=p)


@pytest.mark.parametrize('variant', VARIANTS)
@pytest.mark.parametrize('kind', ['velocity', 'acceleration', 'jerk'])
def test_each_limit_can_be_the_active_one(variant, kind):
    e1, e2 = _pair(3, 80, np.random.default_rng(11))
    big = 1e9
    lims = {'velocity': (1.0, big, big), 'acceleration': (big, 1.0, big),
            'jerk': (big, big, 1.0)}[kind]
    spread = np.array([1.0, 10.0, 1.0])
    _, ratio = check_limits(e1, e2, 0.3, *(lim * spread for lim in lims), variant)
    row = ('velocity', 'acceleration', 'jerk').index(kind)
    assert np.max(ratio[row]) == pytest.approx(1.0, rel=REL_LIMIT)


N_RANDOM = 320


@pytest.mark.parametrize('variant', VARIANTS)
@pytest.mark.parametrize('case', range(N_RANDOM))
def test_seeded_random(variant, case):
    rng = np.random.default_rng(20260 + case)
    dim = int(rng.integers(2, 7))
    if case % 4 == 0:
        e1, e2 = _pair(dim, float(rng.uniform(1, 179.9)), rng)
    else:
        e1, e2 = _random_unit(dim, rng), _random_unit(dim, rng)
    eps = float(10 ** rng.uniform(-3, 0))
    vmax, amax, jmax = (base * 10 ** rng.uniform(0, 1, dim) for base in (0.5, 2.0, 20.0))
    p = rng.uniform(-3, 3, dim)
    check_limits(e1, e2, eps, vmax, amax, jmax, variant, p=p)


@st.composite
def _cases(draw):
    dim = draw(st.integers(2, 6))
    floats = st.floats(-1, 1, allow_nan=False)
    vec = st.lists(floats, min_size=dim, max_size=dim).map(np.array).filter(
        lambda a: np.linalg.norm(a) > 0.1)
    e1, e2 = draw(vec), draw(vec)
    lim = st.lists(st.floats(0.1, 10), min_size=dim, max_size=dim).map(np.array)
    return (e1 / np.linalg.norm(e1), e2 / np.linalg.norm(e2), draw(st.floats(1e-3, 2.0)),
            draw(lim), draw(lim) * 5, draw(lim) * 50, draw(st.sampled_from(VARIANTS)))


@settings(max_examples=200, deadline=None)
@given(_cases())
def test_property_limits_hold_and_bind(case):
    e1, e2, eps, vmax, amax, jmax, variant = case
    check_limits(e1, e2, eps, vmax, amax, jmax, variant)
