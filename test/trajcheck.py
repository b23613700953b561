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
from pickplace_ros.planner.sampling import uniform_times

REL = 1e-6


def check_limits(v, a, j, vmax, amax, jmax, rel=REL, ratios=None):
    """
    Assert no axis exceeds its velocity, acceleration or jerk limit (relative rel).

    Returns the largest peak / limit over the rates given and every axis.
    ratios: a dict to keep the largest peak / limit of each rate in (keys
    'velocity', 'acceleration', 'jerk'; raised to this call's), or None.
    """
    worst = 0.0
    for name, x, lim in (('velocity', v, vmax), ('acceleration', a, amax), ('jerk', j, jmax)):
        if x is None:
            continue
        ratio = np.abs(x).max(axis=0) / np.asarray(lim)
        assert (ratio <= 1.0 + rel).all(), f'{name} limit exceeded: peak/limit = {ratio}'
        worst = max(worst, float(ratio.max()))
        if ratios is not None:
            ratios[name] = max(ratios.get(name, 0.0), float(ratio.max()))
    return worst


def check_endpoints(p, v, a, waypoints, atol=0.0):
    """Assert the first and last samples are the pick and place positions at rest."""
    assert np.abs(p[0] - waypoints[0]).max() <= atol, f'pick {p[0]} != {waypoints[0]}'
    assert np.abs(p[-1] - waypoints[-1]).max() <= atol, f'place {p[-1]} != {waypoints[-1]}'
    for x in (v, a):
        if x is not None:
            assert np.abs(x[0]).max() <= atol and np.abs(x[-1]).max() <= atol, \
                'not at rest at pick or place'


def continuity_times(times, delta=1e-7):
    """Return the probe times (2 M,) of check_continuity: times (M,) - delta, then + delta."""
    times = np.asarray(times, dtype=float)
    return np.concatenate([times - delta, times + delta])


def check_jumps(times, probes, vmax, amax, jmax, delta=1e-7, tol=1e-9):
    """
    Assert p, v, a sampled at continuity_times(times, delta) do not jump across times.

    probes: (p, v, a) each (2 M, D) at those probe times.  Across any
    instant a C2 motion changes p, v, a by at most 2 delta times the
    limit of the next derivative.
    """
    m = len(times)
    inside = np.asarray(times, dtype=float) - delta > 0.0
    for k, lim in enumerate((vmax, amax, jmax)):
        jump = np.abs(probes[k][m:] - probes[k][:m])[inside]
        bound = 2.0 * delta * np.asarray(lim) * (1.0 + 1e-3) + tol * (1.0 + np.asarray(lim))
        assert (jump <= bound).all(), \
            f'derivative {k} jumps by {jump.max()} (bound {np.max(bound)})'


def check_continuity(sample, times, vmax, amax, jmax, delta=1e-7, tol=1e-9):
    """
    Assert position, velocity and acceleration are continuous at the given times.

    sample(t) returns (p, v, a, j) for an array of times; see check_jumps.
    """
    check_jumps(times, sample(continuity_times(times, delta)), vmax, amax, jmax, delta, tol)


def check_derivatives(t, p, v, a, jmax, amax):
    """Assert v and a agree with central finite differences of p and v (uniform t)."""
    h = t[1] - t[0]
    fd_v = (p[2:] - p[:-2]) / (2.0 * h)
    fd_a = (v[2:] - v[:-2]) / (2.0 * h)
    jm = np.max(jmax)
    err_v, err_a = np.abs(fd_v - v[1:-1]).max(), np.abs(fd_a - a[1:-1]).max()
    assert err_v <= jm * h * h + 1e-9 * (1 + np.max(np.abs(v))), \
        f'velocity differs from differences of the positions by {err_v}'
    assert err_a <= jm * h + 1e-9 * (1 + np.max(amax)), \
        f'acceleration differs from differences of the velocities by {err_a}'


#: Samples per block of the vectorised geometry checks: bounds their (block, N, D) arrays
#: (2,048 x 50 waypoints x 6 axes: 5 MB) while keeping numpy's per-call cost negligible.
BLOCK = 2048


def _blocks(count):
    """Yield slices of at most BLOCK of range(count)."""
    return (slice(i, i + BLOCK) for i in range(0, count, BLOCK))


def segment_distances(p, waypoints):
    """Return the distances (K, N - 1) of samples p (K, D) to each segment of the polyline."""
    waypoints = np.asarray(waypoints, dtype=float)
    d = np.diff(waypoints, axis=0)
    ll = np.einsum('sd,sd->s', d, d)
    rel = np.asarray(p, dtype=float)[:, None, :] - waypoints[None, :-1]
    # A zero-length segment is its first point (s = 0).
    s = np.clip(np.einsum('ksd,sd->ks', rel, d) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
    return np.linalg.norm(rel - (s * (ll > 0))[..., None] * d, axis=2)


def _pair_distances(p, waypoints, rows, ks):
    """Return the distances (R,) of samples p[rows] (p: (K, D)) to segments ks (R,), exactly."""
    start, d = waypoints[ks], waypoints[ks + 1] - waypoints[ks]
    ll = np.einsum('rd,rd->r', d, d)
    rel = p[rows] - start
    s = np.clip(np.einsum('rd,rd->r', rel, d) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
    return np.linalg.norm(rel - (s * (ll > 0))[:, None] * d, axis=1)


#: Absolute slack, relative to the squared coordinate scale, under which two segments'
#: screened squared distances count as equal (their rounding is ~1e-15 of that scale).
SCREEN_SLACK = 1e-10


def _screened_squares(p, waypoints):
    """
    Return (K, N - 1) squared sample-segment distances from matrix products: fast, rounded.

    Expanded as |p - w|^2 - 2 s (p - w).d + s^2 |d|^2 with the dot products
    of the (K, D) x (D, N) kind, so no (K, N, D) array is made.  Their error
    is ~1e-15 of the squared coordinate scale: they choose candidates only.
    """
    start, d = waypoints[:-1], np.diff(waypoints, axis=0)
    ll = np.einsum('sd,sd->s', d, d)
    pp = np.einsum('kd,kd->k', p, p)[:, None]
    rr = pp - 2.0 * (p @ start.T) + np.einsum('sd,sd->s', start, start)
    rd = p @ d.T - np.einsum('sd,sd->s', start, d)
    s = np.clip(rd / np.where(ll > 0, ll, 1.0), 0.0, 1.0) * (ll > 0)
    return rr - 2.0 * s * rd + s * s * ll


#: From this many segments on, distance_to_polyline first prunes by chunks of segments (a dense
#: polyline of plan samples: 20,000 segments took a stop check's whole time screened).
CHUNKED_FROM = 256


def _chunks(waypoints):
    """
    Return (first (C,), count (C,), lo (C, D), hi (C, D)): chunks of consecutive segments.

    Chunk c holds segments first[c] .. first[c] + count[c] - 1, about sqrt(N) each; lo
    and hi bound its points (a segment lies in the box of its two ends).
    """
    segments = len(waypoints) - 1
    size = max(16, int(np.sqrt(segments)))
    first = np.arange(0, segments, size)
    count = np.minimum(first + size, segments) - first
    ends = waypoints[first + count]
    lo = np.minimum(np.minimum.reduceat(waypoints[:-1], first, axis=0), ends)
    hi = np.maximum(np.maximum.reduceat(waypoints[:-1], first, axis=0), ends)
    return first, count, lo, hi


def _chunk_candidates(p, waypoints, chunks, slack):
    """
    Return (rows, ks): every segment ks of a chunk that may hold sample p[rows]'s nearest.

    A chunk is kept where the squared distance to its box does not exceed, by
    slack, the squared distance to the nearest first point of any chunk (a
    point of the polyline): the nearest segment's chunk always is.
    """
    first, count, lo, hi = chunks
    gap = np.maximum(np.maximum(lo[None] - p[:, None], p[:, None] - hi[None]), 0.0)
    lower = np.einsum('kcd,kcd->kc', gap, gap)
    rel = p[:, None] - waypoints[first][None]
    upper = np.einsum('kcd,kcd->kc', rel, rel).min(axis=1)
    rows, cs = np.nonzero(lower <= upper[:, None] + slack)
    sizes = count[cs]
    offsets = np.arange(sizes.sum()) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    return np.repeat(rows, sizes), np.repeat(first[cs], sizes) + offsets


def distance_to_polyline(p, waypoints):
    """
    Return the distance (K,) of each sample p (K, D) to the polyline through waypoints.

    Each distance is computed exactly (as segment_distances does) to every
    segment whose screened squared distance (_screened_squares) is within
    SCREEN_SLACK of the sample's least: the nearest segment is always among
    them, and most samples have one or two.  From CHUNKED_FROM segments on,
    the segments measured exactly are those of the chunks _chunk_candidates
    keeps instead: the nearest is among them too, so the distances are the
    same, bit for bit.
    """
    p = np.asarray(p, dtype=float)
    waypoints = np.asarray(waypoints, dtype=float)
    best = np.full(len(p), np.inf)
    if len(waypoints) < 2 or not len(p):
        return best
    slack = SCREEN_SLACK * (1.0 + max(np.abs(waypoints).max(), np.abs(p).max())) ** 2
    chunks = _chunks(waypoints) if len(waypoints) > CHUNKED_FROM else None
    for b in _blocks(len(p)):
        if chunks is None:
            squares = _screened_squares(p[b], waypoints)
            rows, ks = np.nonzero(squares <= squares.min(axis=1)[:, None] + slack)
        else:
            rows, ks = _chunk_candidates(p[b], waypoints, chunks, slack)
        np.minimum.at(best[b], rows, _pair_distances(p[b], waypoints, rows, ks))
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
    p = np.asarray(p, dtype=float)
    scale = 1.0 + np.abs(waypoints).max()
    bound = run_max(radii, repeats(waypoints))[1:-1]
    zone = bound > 0
    centres, reach = waypoints[1:-1][zone], bound[zone] * (1 + 1e-9) + tol * scale
    inside = np.zeros(len(p), dtype=bool)
    slack = SCREEN_SLACK * (scale + np.abs(p).max(initial=0.0)) ** 2
    for b in _blocks(len(p)):
        # Screened squared gaps decide all but the samples within their rounding of a sphere's
        # surface; those are measured exactly.
        pb = p[b]
        excess = (np.einsum('kd,kd->k', pb, pb)[:, None] - 2.0 * (pb @ centres.T)
                  + np.einsum('zd,zd->z', centres, centres) - reach * reach)
        inside[b] = (excess < -slack).any(axis=1)
        rows, zs = np.nonzero((np.abs(excess) <= slack) & ~inside[b][:, None])
        exact = np.linalg.norm(pb[rows] - centres[zs], axis=1) <= reach[zs]
        inside[b][rows[exact]] = True
    # Only the samples outside every sphere need the polyline (the same verdict, less work).
    out = np.flatnonzero(~inside)
    bad = out[distance_to_polyline(p[out], waypoints) > tol * scale]
    assert not bad.size, f'{bad.size} samples off the path, first at {p[bad[0]]}'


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


def shared_times(traj, rate):
    """
    Return (times, parts): every time the checks sample traj at, once, and its parts.

    The parts are slices of times: 'uniform' (k / rate and the end),
    'boundaries' (the pieces' ends) and 'probes' (continuity_times of the
    inner boundaries).  One sample call serves every check.
    """
    tb = traj.piece_boundaries
    groups = (('uniform', uniform_times(traj.duration, rate)), ('boundaries', tb),
              ('probes', continuity_times(tb[1:-1])))
    ends = np.cumsum([len(g) for _, g in groups])
    parts = {name: slice(end - len(g), end) for (name, g), end in zip(groups, ends)}
    return np.concatenate([g for _, g in groups]), parts


def check_all(traj, waypoints, radii, limits, rate=1000.0, geometry_every=1, ratios=None):
    """
    Run every check on a planner Trajectory sampled at rate and at its piece boundaries.

    waypoints (N, D), radii (N,): the request; limits: its Limits.  The
    geometry (its cost grows with samples x waypoints) is checked at every
    geometry_every-th uniform sample and at every piece boundary.  Returns
    the largest sampled peak / limit (check_limits; ratios: as its).
    """
    times, parts = shared_times(traj, rate)
    x = traj.sample(times)
    u, b = parts['uniform'], parts['boundaries']
    t, (p, v, a) = times[u], (arr[u] for arr in x[:3])
    vmax, amax, jmax = limits.velocity, limits.acceleration, limits.jerk
    worst = check_limits(x[1][:b.stop], x[2][:b.stop], x[3][:b.stop], vmax, amax, jmax,
                         ratios=ratios)
    check_endpoints(p, v, a, np.asarray(waypoints, dtype=float))
    check_jumps(traj.piece_boundaries[1:-1], [arr[parts['probes']] for arr in x], vmax, amax,
                jmax)
    if len(t) > 3:
        check_derivatives(t[:-1], p[:-1], v[:-1], a[:-1], jmax, amax)
    check_effective_radii(traj.effective_blend_radii, waypoints, radii)
    check_geometry(np.vstack([p[::geometry_every], p[-1:], x[0][b]]), waypoints, radii)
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


#: Bound (rad) of |screened_angles - rotation.angle_between|: a dot product of two unit
#: quaternions is off by at most ~1e-15, which 2 arccos (1/2-Hoelder, constant 2 sqrt 2) turns
#: into at most 2 sqrt(2e-14) = 2.8e-7 rad.
ANGLE_SCREEN = 1e-6


def screened_angles(q, quats):
    """
    Return the angles (K, N) in rad between orientations q (K, 4) and unit quats (N, 4), fast.

    One matrix product, 2 arccos |q . w| / |q|: within ANGLE_SCREEN of
    rotation.angle_between, so they only choose which pairs to measure exactly.
    """
    q = np.asarray(q, dtype=float)
    cos_half = np.abs(q @ np.asarray(quats, dtype=float).T) / np.linalg.norm(q, axis=1)[:, None]
    return 2.0 * np.arccos(np.minimum(cos_half, 1.0))


def angles_within(q, quats, reach):
    """
    Return (K, Z) bool: rotation.angle_between(q[k], quats[z]) <= reach[z], exactly.

    q (K, 4), unit quats (Z, 4), reach (Z,) rad.  Decided by screened_angles
    where they are clear of reach by ANGLE_SCREEN, by angle_between elsewhere.
    """
    cheap = screened_angles(q, quats)
    within = cheap + ANGLE_SCREEN <= reach
    rows, zs = np.nonzero(~within & ~(cheap - ANGLE_SCREEN > reach))
    within[rows, zs] = rotation.angle_between(q[rows], quats[zs]) <= reach[zs]
    return within


def _end_angles(q, quats, ks):
    """Return the angles (M, 2) of q (M, 4) to quats[ks] and quats[ks + 1] (ks (M,)), exactly."""
    return rotation.angle_between(q[:, None, :], quats[np.stack([ks, ks + 1], axis=1)])


def _arc(q0, q1):
    """Return the shortest-arc rotation vectors (..., 3) from q0 to q1 (..., 4) (world frame)."""
    return rotation.log(rotation.multiply(q1, rotation.conjugate(q0)))


def _rowdot(x, y):
    """Return the row-wise dot products (K,) of x and y (K, D)."""
    return np.einsum('kd,kd->k', x, y)


class PosePath:
    """
    The straight 6-D path of a pose request, segment by segment (see pose_path_distance).

    positions (N, 3) m and unit quaternions (N, 4); arcs (N - 1, 3) the
    shortest-arc rotation vectors of the segments (rad); live (N - 1,) the
    segments that move (in position or orientation).
    """

    def __init__(self, positions, quaternions):
        self.positions = np.asarray(positions, dtype=float)
        self.quats = unit_quaternions(quaternions)
        self.steps = np.diff(self.positions, axis=0)
        self.arcs = _arc(self.quats[:-1], self.quats[1:])
        self.step2 = _rowdot(self.steps, self.steps)
        self.arc2 = _rowdot(self.arcs, self.arcs)
        self.live = self.step2 + self.arc2 > 0.0

    def scores(self, p, q, k, angles):
        """
        Return (distance (M,), angle (M,)) of samples p (M, 3), q (M, 4) to segments k (M,).

        angles: (M, 2) the samples' angles to the segments' first and last
        orientations.  Segment k moves the position along p_k -> p_k+1 and
        the orientation along ``exp(lam w_k) q_k`` together, at one fraction
        lam in [0, 1] (lam weighs the translation in m and the rotation in
        rad).  Only live segments.
        """
        d, w, dd, ww = self.steps[k], self.arcs[k], self.step2[k], self.arc2[k]
        p0, q0, q1 = self.positions[k], self.quats[k], self.quats[k + 1]
        lam_p = np.where(dd > 0.0, _rowdot(p - p0, d) / np.where(dd > 0.0, dd, 1.0), 0.0)
        # Project the rotation from the nearer end: its arc is below pi / 2, log is exact.
        # Only that end's arc is computed (the log is the costly part).
        wsafe = np.maximum(ww, 1e-300)
        near0 = angles[:, 0] <= angles[:, 1]
        lam_r = _rowdot(_arc(np.where(near0[:, None], q0, q1), q), w) / wsafe
        lam_r = np.where(near0, lam_r, 1.0 + lam_r)
        lam = np.clip((lam_p * dd + lam_r * ww) / (dd + ww), 0.0, 1.0)
        dist = np.linalg.norm(p - p0 - lam[:, None] * d, axis=1)
        on_arc = rotation.multiply(rotation.exp(lam[:, None] * w), q0)
        return dist, rotation.angle_between(q, on_arc)

    def lower_bounds(self, p, angles):
        """
        Return (K, N - 1) lower bounds of max(distance, angle) (scores) of samples p (K, 3).

        angles: (K, N) the samples' angles to every waypoint's orientation.
        The distance is at least the one to the position segment; the
        orientation exp(lam w) q_k is lam |w| from q_k and (1 - lam) |w| from
        q_k+1, so by the triangle inequality of the rotation angle the angle
        is at least (a_k + a_k+1 - |w|) / 2.  Dead segments: inf.  The
        distances are the screened ones (_screened_squares) less their
        rounding slack: lower bounds still, a little weaker than the exact
        ones and without their (K, N, D) arrays (the scores are exact).
        """
        ang = 0.5 * (angles[:, :-1] + angles[:, 1:] - np.sqrt(self.arc2))
        slack = SCREEN_SLACK * (1.0 + max(np.abs(self.positions).max(), np.abs(p).max())) ** 2
        near = np.sqrt(np.maximum(_screened_squares(p, self.positions) - slack, 0.0))
        lower = np.maximum(near, ang)
        lower[:, ~self.live] = np.inf
        return lower


def pose_path_distance(p, q, positions, quaternions):
    """
    Return (distance (K,), angle (K,)) of each pose sample to the straight 6-D path.

    For each sample the segment with the smallest max(distance, angle) is
    taken (the first of equal ones), see PosePath.scores.  Only the segments
    whose lower bound (PosePath.lower_bounds) does not exceed the score of
    the segment with the smallest bound are scored: the others cannot win.
    """
    path = PosePath(positions, quaternions)
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    best = np.full((2, len(p)), np.inf)
    if not path.live.any():
        return best[0], best[1]
    for b in _blocks(len(p)):
        pb, qb = p[b], q[b]
        # The bounds from screened angles are within ANGLE_SCREEN of those from exact ones;
        # the scores take exact angles.
        lower = path.lower_bounds(pb, screened_angles(qb, path.quats))
        rows = np.arange(len(pb))
        first = np.argmin(lower, axis=1)
        dist, ang = path.scores(pb, qb, first, _end_angles(qb, path.quats, first))
        top = np.maximum(dist, ang)
        # Slack on the bound: rounding of the angles (1e-15 rad) and their screening must not
        # drop the winner.  The segment with the smallest bound is scored already: only the
        # others are added.
        maybe = lower - ANGLE_SCREEN <= top[:, None] * (1.0 + 1e-9) + 1e-12
        maybe[rows, first] = False
        more_rows, more_k = np.nonzero(maybe)
        more = path.scores(pb[more_rows], qb[more_rows], more_k,
                           _end_angles(qb[more_rows], path.quats, more_k))
        rows, ks = np.concatenate([rows, more_rows]), np.concatenate([first, more_k])
        dist, ang = np.concatenate([dist, more[0]]), np.concatenate([ang, more[1]])
        order = np.lexsort((ks, np.maximum(dist, ang), rows))
        win = order[np.concatenate(([True], rows[order][1:] != rows[order][:-1]))]
        best[0, b][rows[win]], best[1, b][rows[win]] = dist[win], ang[win]
    return best[0], best[1]


def check_pose_geometry(p, q, positions, quaternions, radii, angles, tol=1e-9):
    """
    Assert each pose sample is on the 6-D path or inside an intermediate waypoint's zone.

    Inside the zone of waypoint m: within radii[m] (m) of its position and
    angles[m] (rad) of its orientation, both at once; only waypoints with
    a radius or an angle > 0 have a zone.
    """
    positions = np.asarray(positions, dtype=float)
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    quats = unit_quaternions(quaternions)
    scale = 1.0 + np.abs(positions).max()
    radii, angles = np.asarray(radii, dtype=float), np.asarray(angles, dtype=float)
    zone = np.zeros(len(positions), dtype=bool)
    zone[1:-1] = (radii[1:-1] > 0.0) | (angles[1:-1] > 0.0)
    reach = radii[zone] * (1 + 1e-9) + tol * scale, angles[zone] * (1 + 1e-9) + tol
    inside = np.zeros(len(p), dtype=bool)
    for b in _blocks(len(p)):
        near = np.linalg.norm(p[b, None, :] - positions[zone][None], axis=2) <= reach[0]
        turn = angles_within(q[b], quats[zone], reach[1])
        inside[b] = (near & turn).any(axis=1)
    # Only the samples outside every zone need the path (the same verdict, less work).
    out = np.flatnonzero(~inside)
    dist, ang = pose_path_distance(p[out], q[out], positions, quats)
    off = (dist > tol * scale) | (ang > tol)
    assert not off.any(), (
        f'{off.sum()} pose samples off the path and outside every zone, first '
        f'{p[out][off][0]}, {q[out][off][0]} (distance {dist[off][0]:.3g} m, angle '
        f'{ang[off][0]:.3g} rad)')


def check_pose_samples(t, s, positions, quaternions, radii, angles, limits, geometry_every=1):
    """
    Run the orientation and position checks on sampled poses (e.g. received setpoints).

    t: (K,) times, uniform but for the last; s: a PoseSample-like object
    with position, orientation, linear_velocity, linear_acceleration,
    angular_velocity, angular_acceleration (K, ...) (jerks optional).
    The geometry is checked at every geometry_every-th sample and the last
    (geometry_every None: not at all, the caller checks it).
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
    if geometry_every is None:
        return
    every = np.unique(np.append(np.arange(0, len(t), geometry_every), len(t) - 1))
    check_pose_geometry(s.position[every], s.orientation[every], positions, quaternions, radii,
                        angles)


def pose_samples(traj, rate=1000.0):
    """Return (times, parts, PoseSample) of traj at shared_times(traj, rate) (see its parts)."""
    times, parts = shared_times(traj, rate)
    return times, parts, traj.sample(times)


def check_pose_all(traj, positions, quaternions, limits, rate=1000.0, geometry_every=1,
                   ratios=None, sampled=None):
    """
    Run every check on a PoseTrajectory sampled at rate and at its piece boundaries.

    geometry_every: as check_pose_samples's.  sampled: pose_samples(traj,
    rate) when the caller has them (they are not sampled again), or None.
    Returns the largest sampled peak / limit (check_limits; ratios: as its).
    """
    times, parts, x = pose_samples(traj, rate) if sampled is None else sampled
    u, b = parts['uniform'], parts['boundaries']
    radii, angles = traj.effective_blend_radii, traj.effective_blend_angles
    s = type(x)(*(arr[u] for arr in x))
    check_pose_samples(times[u], s, positions, quaternions, radii, angles, limits, None)
    vmax, amax, jmax = limits.velocity, limits.acceleration, limits.jerk
    # The 6 rates (linear, then angular) of the uniform and the boundary samples together.
    six = [np.hstack([getattr(x, f'linear_{r}'), getattr(x, f'angular_{r}')])
           for r in ('velocity', 'acceleration', 'jerk')]
    worst = check_limits(*(arr[:b.stop] for arr in six), vmax, amax, jmax, ratios=ratios)
    every = np.concatenate([np.arange(0, u.stop, geometry_every), [u.stop - 1],
                            np.arange(b.start, b.stop)])
    check_pose_geometry(x.position[every], x.orientation[every], positions, quaternions, radii,
                        angles)
    probes = parts['probes']
    # The quaternion moves at |omega| / 2 <= |w_max| / 2 per component at most.
    qrate = 0.5 * float(np.linalg.norm(vmax[3:]))
    check_jumps(traj.piece_boundaries[1:-1],
                [np.hstack([x.position, x.orientation])[probes]] + [arr[probes] for arr in six],
                np.concatenate([vmax[:3], np.full(4, qrate)]), amax, jmax)
    return worst
