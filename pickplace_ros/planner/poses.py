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
Full 6-DOF poses: positions and orientations planned together, blended.

Tangent coordinates.  Near waypoint m an orientation is written
``q = exp(rho) * q_m`` with rho a world-frame rotation vector.  The slerp
from q_k to q_{k+1} is ``exp(lam w_k) * q_k``, lam in [0, 1], with the
shortest-arc step ``w_k = log(q_{k+1} * q_k^-1)``; since ``exp(w_k)`` and
``exp(lam w_k)`` commute it is a straight line through 0 in the tangent
coordinates of either end.  So the poses become "virtual" 6-D waypoints
``X_0 = (p_0, 0)``, ``X_{k+1} = X_k + (p_{k+1} - p_k, w_k)``, planned by
:mod:`~pickplace_ros.planner.blend_laws` with the six per-axis
limits, and each sample r (6,) maps back as ``q = exp(r[3:] - R_m) * q_m``
with ``R_m = X_m[3:]``: m the segment's start waypoint on a segment, the
corner on a blend.  On a segment rho moves along a fixed axis, where
``J_l(rho) rho' = rho'``: the angular rates are the planned ones exactly.

Signs.  q and -q are one orientation.  The waypoint quaternions are chained
so that the sampled quaternion is continuous (no sign jumps, which break
controllers that difference or interpolate setpoints): the pick keeps the
request's sign, and each later waypoint is its request quaternion times the
sign that makes ``exp(w_k) * q_k`` equal to it (``log`` picks w >= 0, and
for exactly 180 degrees the documented tie-break of
:mod:`~pickplace_ros.planner.rotation`).  The pick and the place are
sampled as exactly ``+-`` their normalised request quaternions, the
intermediate waypoints to rounding (where the motion stops at them); a path
with q and -q mixed gives the same samples, bit for bit (flipping the pick
flips every sampled quaternion, nothing else).

Budgets.  Waypoint m has a blend radius eps_p (m) and an orientation zone
eps_a (rad).  A blend lies in the triangle (X_m - d_in e1, X_m, X_m + d_out e2)
(fast mode; the Lloyd-Hayward blends inside the ball of the smaller extent),
e1, e2 the 6-D unit directions, so its translation deviates by at most
``d |e_pos|`` and its rotation by at most ``d |e_rot|``: hence
``eps_in = min(eps_p / |e1_pos|, eps_a / |e1_rot|)`` and likewise eps_out
with e2, a component that is 0 setting no bound.  eps_p is clamped with
:func:`~pickplace_ros.planner.waypoints.clamp_radii` against the translation
lengths and eps_a against the rotation angles (segments without translation,
or without rotation, set no bound on that budget), and eps_a to at most
:data:`MAX_BLEND_ANGLE`; so eps_in and eps_out never exceed half of a 6-D
segment and neighbouring blends never overlap.  The reported
``effective_blend_radii`` / ``effective_blend_angles`` are the deviation
bounds actually in force, ``max(eps_in |e1_pos|, eps_out |e2_pos|)`` and
the same with the rotation parts (0 where the motion stops, also where
the fast mode's speed planning found stopping faster than blending).

True angular rates inside a blend.  There ``omega = J_l(rho) rho'`` is not
rho' (see :mod:`~pickplace_ros.planner.rotation`): per-axis limits on the
planned rates do not bound the true ones.  Each blend at a corner whose two
rotation axes differ is therefore planned with reduced rotational limits
(``Path.corner_limits``), chosen from a closed bound; the straight
segments keep the full limits.  The bound, per rotation axis i, with
``theta`` >= |rho| over the blend (its zone in force), V, Ac, Jc bounds on the
Euclidean norms of rho', rho'', rho''' and v', a', j' the reduced per-axis
limits:

- rho and all its derivatives lie in the plane P spanned by the two
  segments' rotation directions (the blend is in span(e1, e2) around X_m).
  With n the unit normal of P, ``|n_i|`` and ``|p_i| = sqrt(1 - n_i^2)``
  split axis i into its normal and in-plane parts: a cross product of two
  vectors of P lies along n, a double cross product in P.
- ``|omega_i| <= v'_i + c_i V``, ``c_i = A(theta) theta |n_i| + B(theta)
  theta^2 |p_i|`` (``A t`` and ``B t^2`` increase on [0, pi / 2]).
- ``|alpha_i| <= a'_i + c_i Ac + d_i V^2``, ``d_i = 2 A_s theta^2 |n_i| + (2 B_s
  theta^3 + B theta) |p_i|``, from ``J_l'`` applied to rho'.
- ``|jerk_i| <= j'_i + c_i Jc + e_i V Ac + f_i V^3``, ``e_i = (A + 6 A_s
  theta^2) |n_i| + (4 B theta + 6 B_s theta^3) |p_i|``, ``f_i = (4 A_ss theta^3
  + 2 A_s theta) |n_i| + (4 B_ss theta^4 + 6 B_s theta^2) |p_i|``.  The term
  ``A rho' x rho''`` does not vanish at rho = 0: even a tiny zone needs
  jerk margin when the rotation turns fast.

Here A, B, A_s, ... are the sups of the magnitudes of the Jacobian
coefficients and their s-derivatives on [0, theta] (their values at 0,
:data:`~pickplace_ros.planner.rotation.A0` etc.).  The fast blend's velocity
is a convex combination of its end velocities, so ``V <= max_k v_k |e_k,rot|``
with the blend speeds v_k at most the segments' track limits, and (per-axis
limits scaled by lam) ``V <= lam W``; the Lloyd-Hayward blends use
``V <= lam |v_rot|``.  ``Ac <= |a'_rot|`` and ``Jc <= |j'_rot|`` (a shape
that keeps every axis within its limit keeps the Euclidean norm within the
norm of the limit vector).  The reduced limits are the full ones scaled by
lam_v, lam_a, lam_j, solved in that order so that the three inequalities
hold with the full limits on the left; V is first capped so that the
velocity-squared and -cubed terms take at most a quarter of the
acceleration limit and an eighth of the jerk limit, and Ac so that
``e V Ac`` takes at most a quarter of the jerk limit, which keeps every
scale positive.  This is sound on every blend by construction (nothing is
sampled), costs no re-planning, and needs no iteration; the price is a
margin on corners that would have been within the limits anyway.  Corners
whose rotation directions are parallel (or with rotation on one side only)
keep the full limits: rho and its derivatives are then parallel and
``omega = rho'`` exactly (the test tolerance covers directions parallel to
PARALLEL_PRECISION).

Modes: every law of :mod:`~pickplace_ros.planner.blend_laws`, in 6-D as
:func:`~pickplace_ros.planner.api.plan` uses them; a blending law supplies
the bound on the rotation inside its blends (``BlendLaw.rate_bounds``).
``optimal`` (:mod:`~pickplace_ros.planner.optimal`) keeps each blend inside
its position ball (the effective radius) and its rotation zone (the
effective angle, a ball in the tangent coordinates) and plans in the plane
of the two 6-D segments with the fast law's corner limits; the true angular
rates are then checked on dense samples and the time scaled uniformly if
one exceeds its limit.
"""

from collections import namedtuple
import math

import numpy as np

from . import rotation, rowwise
from .blend_laws import law_for
from .errors import PlanningError
from .interface import MotionTrajectory
from .limits import Limits
from .path import as_budgets, as_waypoints, clamp_radii, CornerLimits, group_max, Path
from .path import per_input
from .path import reduce_waypoints
from .sampling import DENSE_PER_PIECE, peak_ratios
from .stopping import stop_trajectory, StopTrajectory
from .tolerances import PARALLEL_PRECISION

#: The largest orientation zone used (rad); larger requests are clamped to it.
MAX_BLEND_ANGLE = 0.5 * math.pi

#: Samples per piece and relative margin of the optimal mode's check of the true angular rates.
RATE_SAMPLES = 64
RATE_SAMPLING_MARGIN = 1e-6

#: One sample of a :class:`PoseTrajectory`; each field (K, 3) or (3,), orientation (K, 4).
PoseSample = namedtuple('PoseSample', (
    'position', 'orientation', 'linear_velocity', 'linear_acceleration',
    'angular_velocity', 'angular_acceleration', 'linear_jerk', 'angular_jerk'))


def chain_orientations(quaternions):
    """
    Return (signed (N, 4), steps (N - 1, 3)) for unit quaternions (N, 4).

    signed[k] is quaternions[k] times +-1, signed[0] unchanged, such that
    ``exp(steps[k]) * signed[k] = signed[k + 1]`` (to rounding) with steps[k]
    the shortest-arc rotation vector (rad, world frame) from k to k + 1.
    """
    q = np.asarray(quaternions, dtype=float)
    # With signed[k] = c_k q[k] the relative rotation is c_k (q[k+1] q[k]^-1), and the
    # canonical sign is odd (sign(-r) = -sign(r), bit for bit; negation is exact), so
    # c_{k+1} = c_k sign(q[k+1] q[k]^-1): a running product, and log ignores the sign.
    raw = rotation.multiply(q[1:], rotation.conjugate(q[:-1]))
    sign = rotation.hemisphere_sign(raw)
    signs = np.concatenate(([1.0], np.cumprod(sign)))
    # log(raw) is that of the canonical raw: the sign is found once.
    return q * signs[:, None], rotation.log_canonical(raw * sign[:, None])


def _ratio(budget, component):
    """Return budget / component, inf where the component is 0 (it sets no bound)."""
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(component > 0.0, budget / np.where(component > 0.0, component, 1.0),
                        np.inf)


def _clamp(budgets, lengths):
    """clamp_radii with segments of zero length in this component treated as unbounding."""
    return clamp_radii(budgets, np.where(lengths > 0.0, lengths, np.inf))


def plane_normals(e1, e2):
    """
    Return (unit normals (C, 3) of span(e1, e2), planar (C,) bool: False where it is a line).

    e1, e2: (C, 3) rotation directions (any length, possibly 0); the normal
    of a line is returned as 0.
    """
    n1 = rowwise.norms(e1)[:, None]
    n2 = rowwise.norms(e2)[:, None]
    with np.errstate(divide='ignore', invalid='ignore'):
        cross = rowwise.cross(e1 / np.where(n1 > 0.0, n1, 1.0), e2 / np.where(n2 > 0.0, n2, 1.0))
        size = rowwise.norms(cross)[:, None]
        planar = (n1[:, 0] > 0.0) & (n2[:, 0] > 0.0) & (size[:, 0] > PARALLEL_PRECISION)
        normal = np.where(planar[:, None], cross / np.where(size > 0.0, size, 1.0), 0.0)
    return normal, planar


def rate_scales(theta, normal, v_max, a_max, j_max, v0, w):
    """
    Return (lam_v, lam_a, lam_j) (C,) each: the rotational limit scales of C blends.

    theta: (C,) bounds on |rho| in the blends (rad, in (0, pi / 2]); normal:
    (C, 3) unit normals of the rotation planes; v_max, a_max, j_max: full
    rotational limits (3,); v0, w: (C,) bounds on |rho'| in the blends,
    V <= min(v0, lam_v w).  With the rotational limits scaled by the
    returned factors the true angular velocity, acceleration and jerk stay
    within the full limits on every axis (see the module docstring for the
    bound).
    """
    v, a, j = (np.asarray(x, dtype=float) for x in (v_max, a_max, j_max))
    theta = np.asarray(theta, dtype=float)[:, None]
    v0 = np.asarray(v0, dtype=float)
    w = np.asarray(w, dtype=float)
    na = np.abs(np.asarray(normal, dtype=float))
    pa = np.sqrt(np.maximum(0.0, 1.0 - na * na))
    s = theta * theta
    coeff = rotation.jacobian_coefficients(s, derivatives=False)
    c = coeff[0] * theta * na + coeff[3] * s * pa
    d = 2.0 * rotation.AS0 * s * na + (2.0 * rotation.BS0 * s * theta + rotation.B0 * theta) * pa
    e = ((rotation.A0 + 6.0 * rotation.AS0 * s) * na
         + (4.0 * rotation.B0 * theta + 6.0 * rotation.BS0 * s * theta) * pa)
    f = ((4.0 * rotation.ASS0 * s * theta + 2.0 * rotation.AS0 * theta) * na
         + (4.0 * rotation.BSS0 * s * s + 6.0 * rotation.BS0 * s) * pa)
    # Velocity: either bound on V is valid, so the larger scale is.
    lam_v = np.minimum(1.0, np.maximum(rowwise.minima((v - c * v0[:, None]) / v),
                                       rowwise.minima(v / (v + c * w[:, None]))))
    speed = np.minimum(v0, lam_v * w)
    with np.errstate(divide='ignore'):
        cap = np.minimum(rowwise.minima(np.sqrt(0.25 * a / d)),
                         rowwise.minima(np.cbrt(0.125 * j / f)))
    capped = speed > cap
    speed = np.where(capped, cap, speed)
    lam_v = np.where(capped, np.minimum(lam_v, cap / w), lam_v)
    a_norm, j_norm = float(np.linalg.norm(a)), float(np.linalg.norm(j))
    sp = speed[:, None]
    lam_a = rowwise.minima((a - d * sp * sp) / (a + c * a_norm))
    with np.errstate(divide='ignore'):
        lam_a = np.minimum(lam_a, rowwise.minima(0.25 * j / (e * sp * a_norm)))
    acc = lam_a[:, None] * a_norm
    lam_j = rowwise.minima((j - e * sp * acc - f * sp ** 3) / (j + c * j_norm))
    return lam_v, np.minimum(1.0, lam_a), np.minimum(1.0, lam_j)


def plan_poses(positions, quaternions, blend_radii, blend_angles, limits: Limits,
               mode: str = 'fast') -> 'PoseTrajectory':
    """
    Plan a jerk-limited 6-DOF motion through poses.

    positions: (N, 3) in m, N >= 2; quaternions: (N, 4) x, y, z, w (any
    non-zero norm, either sign); blend_radii: (N,) m; blend_angles: (N,) rad
    (the orientation zones; the entries of the pick and the place are
    ignored).  limits: :class:`Limits` with 6 axes (x, y, z in m/s, m/s^2,
    m/s^3; rx, ry, rz in rad/s, rad/s^2, rad/s^3, world frame).  mode: one
    of :data:`MODES`.  Returns a :class:`PoseTrajectory`; raises
    :class:`PlanningError` on bad input, naming the waypoint.
    """
    law = law_for(mode)
    if not isinstance(limits, Limits):
        raise PlanningError(f'limits must be a Limits instance, got {type(limits).__name__}')
    if limits.dimension != 6:
        raise PlanningError(f'pose limits need 6 axes (x, y, z, rx, ry, rz), got '
                            f'{limits.dimension}', value=limits.dimension)
    pos, radii = as_waypoints(positions, blend_radii)
    n = len(pos)
    if pos.shape[1] != 3:
        raise PlanningError(f'positions must have shape (N, 3), got {pos.shape}')
    quats = rotation.normalize(quaternions)
    if len(quats) != n:
        raise PlanningError(f'{len(quats)} quaternions for {n} positions: need one per '
                            'waypoint', value=len(quats))
    angles = as_budgets(blend_angles, n, 'blend angle', 'blend angles')
    signed, steps = chain_orientations(quats)
    virtual = np.zeros((n, 6))
    virtual[:, :3] = pos
    virtual[1:, 3:] = np.cumsum(steps, axis=0)
    members = reduce_waypoints(virtual, merge_colinear=law.merge_colinear)
    kept = members.first
    points = virtual[kept]
    path = Path(points, limits)
    eps_in, eps_out, radius, zone = _budgets(path, members, radii, angles, law.blends)
    path = path.with_budgets(eps_in, eps_out, per_input(radius, members, n))
    # A new Path of its own: the corner limits, read off its budgets, go in place.
    path.corner_limits = _corner_limits(path, law)
    if law.name == 'optimal':
        plan6 = law.plan(path, balls=_optimal_balls(radius, zone),
                         peaks=_true_rates(signed[kept], kept, radius, zone))
    else:
        plan6 = law.plan(path)
    # Where the speed planning chose to stop rather than blend there is no deviation.
    blended = np.zeros(len(points), dtype=bool)
    is_blend, indices, _ = plan6.interval_arrays()
    blended[indices[is_blend]] = True
    radius[~blended] = 0.0
    zone[~blended] = 0.0
    return PoseTrajectory(plan6, signed[kept], kept, per_input(radius, members, n),
                          per_input(zone, members, n))


def _budgets(path, members, radii, angles, blends):
    """
    Return (eps_in, eps_out, radius, zone) (M,) each: the blend budgets of a pose path.

    path: the Path of the M kept virtual waypoints; members: their inputs;
    radii (N,) m and angles (N,) rad: the requested budgets.  eps_in and
    eps_out bound the blends along the 6-D segments, radius (m) and zone
    (rad) their deviations (see the module docstring); all 0 when the law
    does not blend (blends False), which then never reads them.
    """
    m_count = len(path.points)
    eps_in, eps_out = np.zeros(m_count), np.zeros(m_count)
    radius, zone = np.zeros(m_count), np.zeros(m_count)
    if not blends:
        return eps_in, eps_out, radius, zone
    delta = np.diff(path.points, axis=0)
    dirs = path.directions
    e_pos = rowwise.norms(dirs[:, :3])
    e_rot = rowwise.norms(dirs[:, 3:])
    eps_p = _clamp(group_max(radii, members), rowwise.norms(delta[:, :3]))
    eps_a = _clamp(np.minimum(group_max(angles, members), MAX_BLEND_ANGLE),
                   rowwise.norms(delta[:, 3:]))
    eps_in[1:-1] = np.minimum(_ratio(eps_p[1:-1], e_pos[:-1]), _ratio(eps_a[1:-1], e_rot[:-1]))
    eps_out[1:-1] = np.minimum(_ratio(eps_p[1:-1], e_pos[1:]), _ratio(eps_a[1:-1], e_rot[1:]))
    radius[1:-1] = np.maximum(eps_in[1:-1] * e_pos[:-1], eps_out[1:-1] * e_pos[1:])
    zone[1:-1] = np.maximum(eps_in[1:-1] * e_rot[:-1], eps_out[1:-1] * e_rot[1:])
    return eps_in, eps_out, radius, zone


def _optimal_balls(radius, zone):
    """Return per planned pose the optimal law's regions: position ball and rotation zone."""
    return [[] if r <= 0.0 and z <= 0.0 else
            [(np.arange(3), float(r)), (np.arange(3, 6), float(z))]
            for r, z in zip(radius, zone)]


def _true_rates(orientations, kept, radius, zone):
    """Return the optimal law's check of a 6-D plan: peaks of the true angular rates."""
    def peaks(plan6):
        pose = PoseTrajectory(plan6, orientations, kept, radius, zone)
        report = peak_ratios(*pose.rates(pose.dense_times(RATE_SAMPLES)), pose.limits)
        # Sampled, not exact: a relative hair covers the peaks between the samples.
        return {k: v * (1.0 + RATE_SAMPLING_MARGIN) for k, v in report.items()}
    return peaks


def _corner_limits(path, law):
    """Return the corner limits: a sequence (M) of None or (v_max, a_max, j_max) (6,) each."""
    m_count = len(path.points)
    out = [None] * m_count
    if not law.blends:
        return out
    limits = path.limits
    # Corners 1 .. M - 2 (rows), vectorised: this runs on every plan of up to 10,000 poses.
    normal, planar = plane_normals(path.directions[:-1, 3:], path.directions[1:, 3:])
    theta, v0, w = law.rate_bounds(path)
    rows = np.flatnonzero(planar & (theta > 0.0))
    if rows.size == 0:
        return out
    lam = np.stack(rate_scales(theta[rows], normal[rows], limits.velocity[3:],
                               limits.acceleration[3:], limits.jerk[3:], v0[rows], w[rows]),
                   axis=1)
    # Every scaled limit at once (R, 3 kinds, 6 axes): the rotation axes times their factor.
    full = np.stack([limits.velocity, limits.acceleration, limits.jerk])
    scaled = np.broadcast_to(full, (rows.size,) + full.shape).copy()
    scaled[:, :, 3:] *= lam[:, :, None]
    return CornerLimits(m_count, rows + 1, scaled)


class PoseTrajectory(MotionTrajectory):
    """
    A planned 6-DOF motion, sampled on demand.

    Built by :func:`plan_poses`.  Attributes:

    - duration: motion time in s.
    - path: the underlying 6-D :class:`~pickplace_ros.planner.trajectory.Trajectory`
      in (x, y, z, tangent rotation coordinates); its intervals and piece
      boundaries are this trajectory's.
    - positions (M, 3) m, orientations (M, 4) x, y, z, w: the poses planned
      through (after duplicate and straight-through removal), the
      orientations signed as returned by :meth:`sample`; input_index (M,)
      their indices in the request.
    - effective_blend_radii (N,) m and effective_blend_angles (N,) rad: per
      input pose, how far the position and the orientation may deviate from
      it while blending (0 where the motion stops or the pose was dropped).
    - limits, mode, intervals (see Trajectory).
    """

    flat_uniform = False

    def __init__(self, path, orientations, input_index, radii, angles):
        self.path = path
        # The 6-D plan's own timing and bookkeeping are this trajectory's.
        self.duration, self.limits, self.mode, self.intervals = (
            path.duration, path.limits, path.mode, path.intervals)
        self.positions = path.waypoints[:, :3]
        self.input_index = np.asarray(input_index)
        self.orientations, self.effective_blend_radii, self.effective_blend_angles = (
            np.asarray(x, dtype=float) for x in (orientations, radii, angles))
        self._rot = path.waypoints[:, 3:]
        _, self._refs, self._starts = path.interval_arrays()

    @property
    def piece_boundaries(self) -> np.ndarray:
        """Start times of all pieces plus the end time, shape (P + 1,), s."""
        return self.path.piece_boundaries

    def sample(self, t) -> PoseSample:
        """
        Sample at time(s) t in s, clipped to [0, duration].

        Returns a :data:`PoseSample`: position (K, 3) m, orientation (K, 4)
        unit x, y, z, w (continuous in sign), linear velocity, acceleration,
        jerk (K, 3) in m/s, m/s^2, m/s^3, and the true world-frame angular
        velocity, acceleration and jerk (K, 3) in rad/s, rad/s^2, rad/s^3.
        A scalar t gives (3,) and (4,) arrays.  At t <= 0 the pick pose, at
        t >= duration the place pose at rest, exactly.
        """
        scalar = np.ndim(t) == 0
        t = np.atleast_1d(np.asarray(t, dtype=float))
        quat, x, v, a, j = self._evaluate(t)
        out = PoseSample(x[:, :3], quat, v[:, :3], a[:, :3], v[:, 3:], a[:, 3:], j[:, :3],
                         j[:, 3:])
        if scalar:
            return PoseSample(*(arr[0] for arr in out))
        return out

    def _evaluate(self, t):
        """Return (orientation (K, 4), x, v, a, j (K, 6)) at times t (K,), rates true."""
        x, v, a, j = self.path.sample(t)
        idx = np.clip(np.searchsorted(self._starts, t, side='right') - 1, 0,
                      len(self._starts) - 1)
        ref = self._refs[idx]
        rho = x[:, 3:] - self._rot[ref]
        quat = rotation.multiply(rotation.exp(rho), self.orientations[ref])
        quat[t <= 0.0] = self.orientations[0]
        quat[t >= self.duration] = self.orientations[-1]
        v[:, 3:], a[:, 3:], j[:, 3:] = rotation.angular_rates(rho, v[:, 3:], a[:, 3:],
                                                              j[:, 3:])
        return quat, x, v, a, j

    def dense_times(self, per_piece: int = DENSE_PER_PIECE) -> np.ndarray:
        """Return the dense check times (K,) s: those of the 6-D plan."""
        return self.path.dense_times(per_piece)

    def split_rates(self, sample):
        """Return (v, a, j) (K, 6) of a PoseSample: linear rates, then the true angular ones."""
        return (np.hstack([sample.linear_velocity, sample.angular_velocity]),
                np.hstack([sample.linear_acceleration, sample.angular_acceleration]),
                np.hstack([sample.linear_jerk, sample.angular_jerk]))

    def join_rates(self, sample, rates):
        """Return the PoseSample with its rates replaced by rates (v, a, j) (K, 6)."""
        v, a, j = rates
        return sample._replace(linear_velocity=v[:, :3], angular_velocity=v[:, 3:],
                               linear_acceleration=a[:, :3], angular_acceleration=a[:, 3:],
                               linear_jerk=j[:, :3], angular_jerk=j[:, 3:])

    def stop_trajectory(self, t_stop: float) -> StopTrajectory:
        """Return the jerk-limited stop along this path from t_stop in s (see stopping.py)."""
        return stop_trajectory(self, t_stop)
