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
Independent checks of sampled trajectories (no planner bookkeeping used).

The checks take plain arrays: times (K,), positions, velocities,
accelerations, jerks (K, D); the input waypoints (N, D) and blend radii
(N,) of the request (the geometry is bounded by what was asked for, not by
what the planner reports, and the reported effective radii must not exceed
the request's); and the per-axis limit vectors (D,).
They are shared by the planner tests and the node tests (which feed them the
streamed setpoints).  The pose checks (check_pose_*) take sampled positions
and quaternions, the request's poses and the effective blend radii and
angles; angular rates are checked against the quaternions' own differences.
"""

import numpy as np
from pickplace_ros.planner import Limits, MODES, plan, rotation

REL = 1e-6


def check_limits(v, a, j, vmax, amax, jmax, rel=REL):
    """
    Assert no axis exceeds its velocity, acceleration or jerk limit (relative rel).

    Returns the largest peak / limit over the rates given and every axis.
    """
    worst = 0.0
    for name, x, lim in (('velocity', v, vmax), ('acceleration', a, amax), ('jerk', j, jmax)):
        if x is None:
            continue
        ratio = np.abs(x).max(axis=0) / np.asarray(lim)
        assert (ratio <= 1.0 + rel).all(), f'{name} limit exceeded: peak/limit = {ratio}'
        worst = max(worst, float(ratio.max()))
    return worst


def check_endpoints(p, v, a, waypoints, atol=0.0):
    """Assert the first and last samples are the pick and place positions at rest."""
    assert np.abs(p[0] - waypoints[0]).max() <= atol, f'pick {p[0]} != {waypoints[0]}'
    assert np.abs(p[-1] - waypoints[-1]).max() <= atol, f'place {p[-1]} != {waypoints[-1]}'
    for x in (v, a):
        if x is not None:
            assert np.abs(x[0]).max() <= atol and np.abs(x[-1]).max() <= atol, \
                'not at rest at pick or place'


def check_continuity(sample, times, vmax, amax, jmax, delta=1e-7, tol=1e-9):
    """
    Assert position, velocity and acceleration are continuous at the given times.

    sample(t) returns (p, v, a, j) for an array of times.  Across any
    instant a C2 motion changes p, v, a by at most 2 delta times the
    limit of the next derivative.
    """
    times = np.asarray(times, dtype=float)
    left = sample(times - delta)
    right = sample(times + delta)
    inside = (times - delta > 0.0)
    for k, lim in enumerate((vmax, amax, jmax)):
        jump = np.abs(right[k] - left[k])[inside]
        bound = 2.0 * delta * np.asarray(lim) * (1.0 + 1e-3) + tol * (1.0 + np.asarray(lim))
        assert (jump <= bound).all(), \
            f'derivative {k} jumps by {jump.max()} (bound {np.max(bound)})'


def check_derivatives(t, p, v, a, jmax, amax):
    """Assert v and a agree with central finite differences of p and v (uniform t)."""
    h = t[1] - t[0]
    fd_v = (p[2:] - p[:-2]) / (2.0 * h)
    fd_a = (v[2:] - v[:-2]) / (2.0 * h)
    jm = np.max(jmax)
    assert np.abs(fd_v - v[1:-1]).max() <= jm * h * h + 1e-9 * (1 + np.max(np.abs(v)))
    assert np.abs(fd_a - a[1:-1]).max() <= jm * h + 1e-9 * (1 + np.max(amax))


def distance_to_polyline(p, waypoints):
    """Return the distance (K,) of each sample p (K, D) to the polyline through waypoints."""
    best = np.full(len(p), np.inf)
    for q0, q1 in zip(waypoints[:-1], waypoints[1:]):
        d = q1 - q0
        ll = float(d @ d)
        s = np.clip(((p - q0) @ d) / ll, 0.0, 1.0) if ll > 0 else np.zeros(len(p))
        best = np.minimum(best, np.linalg.norm(p - (q0 + s[:, None] * d), axis=1))
    return best


#: Adjacent waypoints at most this far apart are one waypoint (a duplicate), in the axes' units.
DUPLICATE_DISTANCE = 1e-9


def repeats(waypoints):
    """Return (N - 1,) bool: waypoint k + 1 repeats waypoint k (within DUPLICATE_DISTANCE)."""
    step = np.linalg.norm(np.diff(np.asarray(waypoints, dtype=float), axis=0), axis=1)
    return step <= DUPLICATE_DISTANCE


def run_max(values, same):
    """
    Return (N,) the largest of values (N,) over each waypoint's run of repeats.

    same: (N - 1,) bool, waypoint k + 1 is the same waypoint as k (repeats()
    for points; the pose tests add the orientation).
    """
    values = np.asarray(values, dtype=float)
    run = np.concatenate(([0], np.cumsum(~np.asarray(same, dtype=bool))))
    top = np.full(run[-1] + 1, -np.inf)
    np.maximum.at(top, run, values)
    return top[run]


def check_effective_radii(effective, waypoints, radii, rel=1e-12):
    """Assert the planner's effective radii (N,) are within the requested ones (N,)."""
    bound = run_max(radii, repeats(waypoints))
    effective = np.asarray(effective, dtype=float)
    bad = effective > bound * (1.0 + rel)
    assert not bad.any(), (f'effective blend radius {effective[np.argmax(bad)]} at waypoint '
                           f'{np.argmax(bad)} exceeds the requested {bound[np.argmax(bad)]}')


def check_geometry(p, waypoints, radii, tol=1e-9):
    """
    Assert each sample lies on the polyline or inside a requested blend sphere.

    radii: (N,) the request's blend radii (pick and place ignored: they are
    reached exactly), each waypoint's sphere the largest of its duplicates'.
    """
    waypoints = np.asarray(waypoints, dtype=float)
    scale = 1.0 + np.abs(waypoints).max()
    on_line = distance_to_polyline(p, waypoints) <= tol * scale
    inside = np.zeros(len(p), dtype=bool)
    bound = run_max(radii, repeats(waypoints))
    for q, r in zip(waypoints[1:-1], bound[1:-1]):
        if r > 0:
            inside |= np.linalg.norm(p - q, axis=1) <= r * (1 + 1e-9) + tol * scale
    bad = ~(on_line | inside)
    assert not bad.any(), f'{bad.sum()} samples off the path, first at {p[np.argmax(bad)]}'


def random_limits(rng, dim, base, spread):
    """
    Return per-axis Limits (dim axes) of base, 5 base, 50 base (m/s, m/s^2, m/s^3).

    Each entry is scaled by a factor in [1, spread] drawn from rng, so axes differ.
    """
    return Limits(base * rng.uniform(1.0, spread, dim), 5 * base * rng.uniform(1.0, spread, dim),
                  50 * base * rng.uniform(1.0, spread, dim))


def plan_every_mode(waypoints, radii, limits, modes=MODES):
    """
    Plan in every mode (or those given) and run check_all on each; return {mode: Trajectory}.

    optimal is checked never to be slower than fast (relative 1e-9).
    """
    out = {}
    for mode in modes:
        out[mode] = plan(waypoints, radii, limits, mode=mode)
        check_all(out[mode], waypoints, radii, limits)
    if 'optimal' in out:
        fast = out.get('fast') or plan(waypoints, radii, limits, mode='fast')
        assert out['optimal'].duration <= fast.duration * (1 + 1e-9), (out['optimal'].duration,
                                                                       fast.duration)
    return out


def check_all(traj, waypoints, radii, limits, rate=1000.0, geometry_every=1):
    """
    Run every check on a planner Trajectory sampled at rate and at its piece boundaries.

    waypoints (N, D), radii (N,): the request; limits: its Limits.  The
    geometry (its cost grows with samples x waypoints) is checked at every
    geometry_every-th uniform sample and at every piece boundary.  Returns
    the largest sampled peak / limit (check_limits).
    """
    t, p, v, a, j = traj.sample_uniform(rate)
    tb = traj.piece_boundaries
    pb, vb, ab, jb = traj.sample(tb)
    vmax, amax, jmax = limits.velocity, limits.acceleration, limits.jerk
    worst = check_limits(np.vstack([v, vb]), np.vstack([a, ab]), np.vstack([j, jb]),
                         vmax, amax, jmax)
    check_endpoints(p, v, a, np.asarray(waypoints, dtype=float))
    check_continuity(traj.sample, tb[1:-1], vmax, amax, jmax)
    if len(t) > 3:
        check_derivatives(t[:-1], p[:-1], v[:-1], a[:-1], jmax, amax)
    check_effective_radii(traj.effective_blend_radii, waypoints, radii)
    check_geometry(np.vstack([p[::geometry_every], p[-1:], pb]), waypoints, radii)
    return worst


# --------------------------------------------------------------------------- orientation
#
# Quaternions are (x, y, z, w) arrays; the algebra (product, exp, log, angle) is
# pickplace_ros.planner.rotation, which test_rotation.py checks against rotation
# matrices.  The checks below use the sampled quaternions and the request only.


def unit_quaternions(quaternions):
    """Return the request's quaternions (N, 4) normalised (sign kept)."""
    q = np.asarray(quaternions, dtype=float)
    return q / np.linalg.norm(q, axis=1)[:, None]


def check_unit_quaternions(q, tol=1e-12):
    """Assert every sampled quaternion (K, 4) has norm 1 and consecutive ones share a sign."""
    norm = np.linalg.norm(q, axis=1)
    assert np.abs(norm - 1.0).max() <= tol, f'quaternion norm off by {np.abs(norm - 1).max()}'
    dots = np.sum(q[1:] * q[:-1], axis=1)
    assert (dots > 0.0).all(), f'quaternion sign jumps at sample {int(np.argmin(dots > 0)) + 1}'


def check_orientation_endpoints(q, pick, place, atol=1e-15):
    """Assert the first and last samples are the pick and place orientations, up to sign."""
    for sample, want, name in ((q[0], pick, 'pick'), (q[-1], place, 'place')):
        want = np.asarray(want, dtype=float)
        want = want / np.linalg.norm(want)
        err = min(np.abs(sample - want).max(), np.abs(sample + want).max())
        assert err <= atol, f'{name} orientation {sample} != +-{want}'


def quaternion_rates(t, q):
    """
    Return (omega, alpha) (K - 2, 3) from central differences of quaternions q (K, 4).

    t: uniform times (K,).  World frame: omega = vec(2 q' q^-1) and, since
    q'' = (alpha q + omega q') / 2 with omega omega = -|omega|^2 scalar,
    alpha = vec(2 q'' q^-1).
    """
    h = t[1] - t[0]
    conj = rotation.conjugate(q[1:-1])
    dq = (q[2:] - q[:-2]) / (2.0 * h)
    ddq = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / (h * h)
    return (2.0 * rotation.multiply(dq, conj)[:, :3],
            2.0 * rotation.multiply(ddq, conj)[:, :3])


def check_angular_rates(t, q, omega, alpha, vmax, amax, jmax):
    """
    Assert omega, alpha (K, 3) agree with finite differences of q (K, 4) (uniform t).

    vmax, amax, jmax: the rotational limits (3,).  With |q'''| <= (J + 3 W A
    + W^3 / 4) / 2 (J, A, W the norms of the limit vectors), the central
    differences are off by at most h^2 |q'''| / 3 (velocity) and h |q'''| / 3
    (acceleration), doubled by 2 q^-1.
    """
    h = t[1] - t[0]
    w, a, j = (float(np.linalg.norm(x)) for x in (vmax, amax, jmax))
    q3 = 0.5 * (j + 3.0 * w * a + 0.25 * w ** 3)
    fd_omega, fd_alpha = quaternion_rates(t, q)
    err_v = np.abs(fd_omega - omega[1:-1]).max()
    err_a = np.abs(fd_alpha - alpha[1:-1]).max()
    assert err_v <= 2.0 * h * h * q3 / 3.0 + 1e-9 * (1.0 + w), \
        f'angular velocity differs from differences of the quaternions by {err_v}'
    assert err_a <= 2.0 * h * q3 / 3.0 + 1e-9 * (1.0 + a), \
        f'angular acceleration differs from differences of the quaternions by {err_a}'
    # The difference quotient of alpha is an average of the jerk: it keeps the jerk limit.
    fd_jerk = (alpha[2:] - alpha[:-2]) / (2.0 * h)
    check_limits(fd_omega, fd_alpha, fd_jerk, np.asarray(vmax) + 2.0 * h * h * q3 / 3.0,
                 np.asarray(amax) + 2.0 * h * q3 / 3.0, jmax)


def _arc(q0, q1):
    """Return the shortest-arc rotation vector (3,) from q0 to q1 (world frame)."""
    return rotation.log(rotation.multiply(q1, rotation.conjugate(q0)))


def pose_path_distance(p, q, positions, quaternions):
    """
    Return (distance (K,), angle (K,)) of each pose sample to the straight 6-D path.

    Segment k moves the position along p_k -> p_k+1 and the orientation along
    the shortest arc ``exp(lam w_k) q_k`` together, at one fraction lam in
    [0, 1] (lam weighs the translation in m and the rotation in rad).  For
    each sample the segment with the smallest max(distance, angle) is taken.
    """
    positions = np.asarray(positions, dtype=float)
    quats = unit_quaternions(quaternions)
    best = np.full((2, len(p)), np.inf)
    for k in range(len(positions) - 1):
        d = positions[k + 1] - positions[k]
        w = _arc(quats[k], quats[k + 1])
        dd, ww = float(d @ d), float(w @ w)
        if dd + ww == 0.0:
            continue
        lam_p = (p - positions[k]) @ d / dd if dd > 0.0 else np.zeros(len(p))
        # Project the rotation from the nearer end: its arc is below pi / 2, log is exact.
        near_start = rotation.angle_between(q, quats[k]) <= rotation.angle_between(
            q, quats[k + 1])
        lam_r = np.where(near_start, _arc(quats[k], q) @ w / max(ww, 1e-300),
                         1.0 + _arc(quats[k + 1], q) @ w / max(ww, 1e-300))
        lam = np.clip((lam_p * dd + lam_r * ww) / (dd + ww), 0.0, 1.0)
        dist = np.linalg.norm(p - positions[k] - lam[:, None] * d, axis=1)
        on_arc = rotation.multiply(rotation.exp(lam[:, None] * w), quats[k])
        ang = rotation.angle_between(q, on_arc)
        better = np.maximum(dist, ang) < np.maximum(best[0], best[1])
        best[:, better] = dist[better], ang[better]
    return best[0], best[1]


def check_pose_geometry(p, q, positions, quaternions, radii, angles, tol=1e-9):
    """
    Assert each pose sample is on the 6-D path or inside an intermediate waypoint's zone.

    Inside the zone of waypoint m: within radii[m] (m) of its position and
    angles[m] (rad) of its orientation, both at once; only waypoints with
    a radius or an angle > 0 have a zone.
    """
    positions = np.asarray(positions, dtype=float)
    quats = unit_quaternions(quaternions)
    scale = 1.0 + np.abs(positions).max()
    dist, ang = pose_path_distance(p, q, positions, quats)
    ok = (dist <= tol * scale) & (ang <= tol)
    for m in range(1, len(positions) - 1):
        if radii[m] > 0.0 or angles[m] > 0.0:
            ok |= ((np.linalg.norm(p - positions[m], axis=1) <= radii[m] * (1 + 1e-9)
                    + tol * scale)
                   & (rotation.angle_between(q, quats[m]) <= angles[m] * (1 + 1e-9) + tol))
    bad = ~ok
    assert not bad.any(), (f'{bad.sum()} pose samples off the path and outside every zone, '
                           f'first {p[np.argmax(bad)]}, {q[np.argmax(bad)]} (distance '
                           f'{dist[np.argmax(bad)]:.3g} m, angle {ang[np.argmax(bad)]:.3g} rad)')


def check_pose_samples(t, s, positions, quaternions, radii, angles, limits, geometry_every=1):
    """
    Run the orientation and position checks on sampled poses (e.g. received setpoints).

    t: (K,) times, uniform but for the last; s: a PoseSample-like object
    with position, orientation, linear_velocity, linear_acceleration,
    angular_velocity, angular_acceleration (K, ...) (jerks optional).
    The geometry is checked at every geometry_every-th sample and the last.
    """
    vmax, amax, jmax = (np.asarray(x, dtype=float)
                        for x in (limits.velocity, limits.acceleration, limits.jerk))
    v = np.hstack([s.linear_velocity, s.angular_velocity])
    a = np.hstack([s.linear_acceleration, s.angular_acceleration])
    check_limits(v, a, None, vmax, amax, jmax)
    check_unit_quaternions(s.orientation)
    check_orientation_endpoints(s.orientation, quaternions[0], quaternions[-1])
    check_endpoints(s.position, v, a, np.asarray(positions, dtype=float))
    if len(t) > 4:
        u = slice(0, -1)   # the last sample is the exact end, off the uniform grid
        check_angular_rates(t[u], s.orientation[u], s.angular_velocity[u],
                            s.angular_acceleration[u], vmax[3:], amax[3:], jmax[3:])
        check_derivatives(t[u], s.position[u], s.linear_velocity[u],
                          s.linear_acceleration[u], jmax[:3], amax[:3])
    every = np.unique(np.append(np.arange(0, len(t), geometry_every), len(t) - 1))
    check_pose_geometry(s.position[every], s.orientation[every], positions, quaternions, radii,
                        angles)


def check_pose_all(traj, positions, quaternions, limits, rate=1000.0, geometry_every=1):
    """
    Run every check on a PoseTrajectory sampled at rate and at its piece boundaries.

    geometry_every: as check_pose_samples's.  Returns the largest sampled
    peak / limit (check_limits).
    """
    t, s = traj.sample_uniform(rate)
    check_pose_samples(t, s, positions, quaternions, traj.effective_blend_radii,
                       traj.effective_blend_angles, limits, geometry_every)
    tb = traj.piece_boundaries
    sb = traj.sample(tb)
    vmax, amax, jmax = limits.velocity, limits.acceleration, limits.jerk
    # The 6 rates (linear, then angular) of the uniform and the boundary samples together.
    rates = (np.hstack([np.vstack([getattr(s, f'{kind}_{x}'), getattr(sb, f'{kind}_{x}')])
                        for kind in ('linear', 'angular')])
             for x in ('velocity', 'acceleration', 'jerk'))
    worst = check_limits(*rates, vmax, amax, jmax)
    check_pose_geometry(sb.position, sb.orientation, positions, quaternions,
                        traj.effective_blend_radii, traj.effective_blend_angles)

    def sample6(times):
        x = traj.sample(times)
        return (np.hstack([x.position, x.orientation]),
                np.hstack([x.linear_velocity, x.angular_velocity]),
                np.hstack([x.linear_acceleration, x.angular_acceleration]),
                np.hstack([x.linear_jerk, x.angular_jerk]))

    # The quaternion moves at |omega| / 2 <= |w_max| / 2 per component at most.
    qrate = 0.5 * float(np.linalg.norm(vmax[3:]))
    check_continuity(sample6, tb[1:-1], np.concatenate([vmax[:3], np.full(4, qrate)]),
                     amax, jmax)
    return worst
