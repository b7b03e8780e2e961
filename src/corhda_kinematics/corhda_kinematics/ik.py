"""Inverse kinematics with swivel pulleys, velocity and acceleration closure (thesis 2.1.1-2.1.2).

Model: models.md 1.3-1.6, Eqs. 2.3-2.37. Cable i leaves the drum, enters its swivel pulley
at the fixed point A_0,i (where the swivel axis j_fp,i is tangent to the pulley), wraps by
alpha_i and leaves tangentially at the exit point A_i towards the EE anchor B_i.

Sign conventions (models.md 1.3 items 1-5; the thesis leaves them to its figures):

1. j_p,i = j_fp,i points along the swivel axis in the direction the cable travels from the
   drum into the pulley; zero wrap gives u_i = -j_p,i, a 180 deg wrap u_i = +j_p,i.
2. i_p,i points from A_0,i towards the EE side (rho_0 . i_p <= 0); k_p,i = i_p,i x j_p,i.
   With this choice the "+" root of Eq. 2.14 is the physical one.
3. Swivel angle phi_i = atan2(-i_p . k_fp, i_p . i_fp) (Eq. 2.16 read backwards).
4. rho_i points from B_i to A_i, u_i = rho_i / |rho_i| (EE -> frame), total length
   l_i = |rho_i| + r_i alpha_i (Eq. 2.15); it and l_dot increase as the cable pays out.
5. J (m x 6) with l_dot = J v, v = [p_dot, omega] (omega in the fixed frame): J = -J_k of
   Eq. 2.34, row i = -[u_i^T, (b_i x u_i)^T]. Structure matrix A = -J^T = J_k^T
   (column i = [u_i; b_i x u_i]); statics A f + w_T = 0 (Eq. 2.49).

r_i = 0 reduces exactly to the point-anchor model l_i = |a_0,i - p - R b'_i|: then
rho_i = rho_0,i whatever gamma_i is, and the wrap angle reported is the geometric
deflection atan2(-u.i_p, -u.j_p).

Everything is batched over N samples and vectorised over the m cables (no Python loop per
cable). The pose validator :func:`check_poses` and the segment distance used for the
cable-cable interference condition Eq. 2.57 live here too, for the workspace code to reuse.

The frame. The robot description's ``geometry.frame_box_m`` is the reachable frame: a pose
whose O' or any EE anchor B_i lies outside it is not a pose of this robot. Every IK result
says so per sample (``IKResult.outside_frame``, vectorised); ``require_in_frame=True`` makes
:func:`inverse_kinematics` raise :class:`InverseKinematicsError` with the reason instead
(default False: the simulator and the solvers evaluate such poses on purpose), and
:func:`check_poses` lists it among its reasons. One wording for the reason:
:func:`frame_reasons`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rotation import cross, rotation_matrix, rotation_to_euler

#: horizontal distance (m) of B_i from the swivel axis below which a pulley cable (r_i > 0)
#: is reported as a singular wrap by :func:`check_poses` (phi_dot = k.v / |rho_0 . i_p|).
AXIS_CLEARANCE_M = 0.01
#: straight cable part |rho_i| (m) at or below which a pose is rejected.
MIN_STRAIGHT_M = 1e-6
#: largest |Euler angle| (rad) :func:`check_poses` accepts: 1000 rad is ~160 turns, a unit or
#: parsing error rather than an orientation (float64 still resolves it to 1e-13 rad)
MAX_ABS_EULER_RAD = 1e3
#: samples per block in :func:`check_poses` (bounds its working memory on long plans)
CHECK_BLOCK = 4096
_ON_AXIS = 1e-12


class InverseKinematicsError(ValueError):
    """A pose cannot be mapped to cable lengths; the message names sample and cable (1-based)."""


@dataclass(frozen=True)
class IKResult:
    """Batched IK at N poses (leading axis N always; m cables).

    Contract fields (see the module docstring for signs): lengths_m (N,m), straight_m (N,m),
    unit (N,m,3), b_world_m (N,m,3), anchor_world_m (N,m,3), exit_points_m (N,m,3),
    swivel_rad (N,m), wrap_rad (N,m), rotation (N,3,3), jacobian (N,m,6),
    structure_matrix (N,6,m). The remaining fields are pulley-frame intermediates needed
    for J_dot (Eqs. 2.20-2.25).
    """

    poses: np.ndarray             # (N, 6)
    lengths_m: np.ndarray         # (N, m) l_i = |rho_i| + r_i alpha_i
    straight_m: np.ndarray        # (N, m) |rho_i|
    unit: np.ndarray              # (N, m, 3) u_i, B_i -> A_i
    b_world_m: np.ndarray         # (N, m, 3) b_i = R b'_i
    anchor_world_m: np.ndarray    # (N, m, 3) B_i = p + R b'_i
    exit_points_m: np.ndarray     # (N, m, 3) A_i
    swivel_rad: np.ndarray        # (N, m) phi_i
    wrap_rad: np.ndarray          # (N, m) alpha_i = pi - gamma_i
    rotation: np.ndarray          # (N, 3, 3)
    jacobian: np.ndarray          # (N, m, 6) J = -J_k
    structure_matrix: np.ndarray  # (N, 6, m) A = -J^T
    rho0_m: np.ndarray            # (N, m, 3) rho_0,i = a_0,i - p - b_i (Eq. 2.5)
    pulley_i_axis: np.ndarray     # (N, m, 3) i_p,i
    pulley_k_axis: np.ndarray     # (N, m, 3) k_p,i
    swivel_axis: np.ndarray       # (m, 3) j_p,i = j_fp,i
    rho0_dot_i_m: np.ndarray      # (N, m) rho_0 . i_p = -(distance of B_i from the swivel axis)
    gamma_rad: np.ndarray         # (N, m) gamma_i of Eq. 2.14
    pulley_radius_m: np.ndarray   # (m,)
    outside_frame: np.ndarray     # (N,) O' or some B_i outside geometry.frame_box_m (not a pose of the robot)

    @property
    def num_samples(self) -> int:
        return self.lengths_m.shape[0]

    @property
    def num_cables(self) -> int:
        return self.lengths_m.shape[1]


def _as_batch(a: np.ndarray | list, width: int, name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InverseKinematicsError(f"{name}: expected shape ({width},) or (N, {width}), got {np.shape(a)}")
    return arr


def frame_violations(geometry, positions_m: np.ndarray, anchors_world_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(O' outside the frame box (N,), B_i outside it (N, m)): positions (N, 3), anchors (N, m, 3)."""
    lo, hi = geometry.frame_min_m, geometry.frame_max_m
    o_out = ((positions_m < lo) | (positions_m > hi)).any(axis=-1)
    b_out = ((anchors_world_m < lo) | (anchors_world_m > hi)).any(axis=-1)
    return o_out, b_out


def frame_reasons(geometry, position_m: np.ndarray, b_outside: np.ndarray) -> list[str]:
    """The reasons (one wording everywhere) why one pose is outside the frame box."""
    lo, hi = geometry.frame_min_m, geometry.frame_max_m
    out = []
    if np.any((position_m < lo) | (position_m > hi)):
        out.append(f"O' {np.round(position_m, 4).tolist()} outside the frame box {lo.tolist()}-{hi.tolist()}")
    out += [f"cable {i + 1}: EE anchor B outside the frame box" for i in np.flatnonzero(b_outside)]
    return out


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _solve(geometry, p: np.ndarray, rot: np.ndarray, poses: np.ndarray, strict: bool) -> IKResult:
    """IK recipe of models.md 1.3 item 4, vectorised over (N, m)."""
    a0 = geometry.frame_anchors_m                       # (m, 3)
    j_p = geometry.swivel_axis                          # (m, 3)
    radius = geometry.pulley_radius_m                   # (m,)
    b = np.matmul(rot, geometry.ee_anchors_m.T).transpose(0, 2, 1)   # (N, m, 3) b_i = R b'_i
    anchor = p[:, None, :] + b
    rho0 = a0[None] - anchor                            # Eq. 2.5
    rho0_j = _dot(rho0, j_p)
    perp = rho0 - rho0_j[..., None] * j_p
    dist = np.sqrt(_dot(perp, perp))                    # distance of B_i from the swivel axis
    on_axis = dist < _ON_AXIS
    i_p = -perp / np.where(on_axis, 1.0, dist)[..., None]          # item 2: towards the EE side
    if np.any(on_axis):
        i_p = np.where(on_axis[..., None], geometry.pulley_i_axis[None], i_p)
    k_p = cross(i_p, j_p)
    phi = np.arctan2(-_dot(i_p, geometry.pulley_k_axis), _dot(i_p, geometry.pulley_i_axis))  # item 3
    rho0_i = -dist                                      # rho_0 . i_p
    # Eq. 2.14, "+" root, t = tan(gamma/2) = q + sqrt(q^2 + 1 + 2r/c), q = rho0.j / c,
    # c = rho0.i = -dist < 0:  t = (sqrt(D) - rho0.j) / dist, D = rho0.j^2 + dist^2 - 2 r dist
    #                            = (dist - 2r) / (rho0.j + sqrt(D))   (rationalised)
    # The first form is used where rho0.j < 0, the second where rho0.j >= 0: neither then
    # cancels, and neither divides by zero except exactly on the axis, where atan2 gives the
    # limit (zero wrap above an upper pulley, 180 deg below it).
    disc = rho0_j**2 + dist**2 - 2.0 * radius * dist
    root = np.sqrt(np.maximum(disc, 0.0))
    neg = rho0_j < 0.0
    gamma = 2.0 * np.arctan2(np.where(neg, root - rho0_j, dist - 2.0 * radius), np.where(neg, dist, rho0_j + root))
    cg, sg = np.cos(gamma), np.sin(gamma)
    # Eq. 2.6: rho = rho_0 + r i_p + r (cos g i_p + sin g j_p)
    rho = rho0 + (radius * (1.0 + cg))[..., None] * i_p + (radius * sg)[..., None] * j_p
    straight = np.sqrt(_dot(rho, rho))
    inside = disc < 0.0                                 # B_i inside the pulley circle: no tangent
    bad = inside | ~(straight > 0.0)
    o_out, b_out = frame_violations(geometry, p, anchor)
    if strict and np.any(bad):
        n, i = np.argwhere(bad)[0]
        if o_out[n] or b_out[n].any():   # the first cause, e.g. a position 1e300 away
            raise InverseKinematicsError(
                f"sample {n}: not a pose of the robot: {'; '.join(frame_reasons(geometry, p[n], b_out[n]))}")
        why = "EE anchor B inside the pulley circle" if inside[n, i] else "zero straight cable length"
        raise InverseKinematicsError(f"sample {n}, cable {i + 1}: {why}")
    u = rho / np.where(bad, 1.0, straight)[..., None]   # Eq. 2.7 (rho is parallel to it)
    alpha_pt = np.arctan2(-_dot(u, i_p), -_dot(u, j_p))
    alpha = np.where(radius > 0.0, np.pi - gamma, alpha_pt)
    lengths = straight + radius * alpha                 # Eq. 2.15
    if np.any(inside):
        nan = np.where(inside, np.nan, 0.0)
        lengths = lengths + nan
        straight = straight + nan
        u = u + nan[..., None]
    jk = np.concatenate([u, cross(b, u)], axis=-1)      # Eq. 2.34 rows [u^T, (b x u)^T]
    jac = -jk
    return IKResult(
        poses=poses,
        lengths_m=lengths,
        straight_m=straight,
        unit=u,
        b_world_m=b,
        anchor_world_m=anchor,
        exit_points_m=anchor + rho,
        swivel_rad=phi,
        wrap_rad=alpha,
        rotation=rot,
        jacobian=jac,
        structure_matrix=jk.transpose(0, 2, 1),
        rho0_m=rho0,
        pulley_i_axis=i_p,
        pulley_k_axis=k_p,
        swivel_axis=j_p,
        rho0_dot_i_m=rho0_i,
        gamma_rad=gamma,
        pulley_radius_m=radius,
        outside_frame=o_out | b_out.any(axis=-1),
    )


def _require_in_frame(geometry, positions_m: np.ndarray, rot: np.ndarray) -> None:
    """Raise for the first pose whose O' or some B_i is outside the frame box (checked before solving,
    so that a position 1e300 away is this error and not an overflow)."""
    anchors = positions_m[:, None, :] + np.matmul(rot, geometry.ee_anchors_m.T).transpose(0, 2, 1)
    o_out, b_out = frame_violations(geometry, positions_m, anchors)
    bad = o_out | b_out.any(axis=-1)
    if np.any(bad):
        n = int(np.flatnonzero(bad)[0])
        raise InverseKinematicsError(
            f"sample {n}: not a pose of the robot: {'; '.join(frame_reasons(geometry, positions_m[n], b_out[n]))}")


def inverse_kinematics(geometry, poses: np.ndarray, *, require_in_frame: bool = False) -> IKResult:
    """Swivel-pulley IK (Eqs. 2.3-2.15, 2.34) at poses (N,6) or (6,); result has leading axis N.

    Raises :class:`InverseKinematicsError` for a bad shape, a non-finite pose or a pose
    where some B_i lies inside its pulley circle (no tangent exists), and, with
    ``require_in_frame``, for a pose outside the frame box (else ``outside_frame`` says it).
    """
    x = _as_batch(poses, 6, "poses")
    if not np.all(np.isfinite(x)):
        n = int(np.argwhere(~np.isfinite(x))[0, 0])
        raise InverseKinematicsError(f"poses: sample {n} is not finite: {x[n].tolist()}")
    rot = rotation_matrix(x[:, 3:])
    if require_in_frame:
        _require_in_frame(geometry, x[:, :3], rot)
    return _solve(geometry, x[:, :3], rot, x, strict=True)


def inverse_kinematics_rot(geometry, positions_m: np.ndarray, rotations: np.ndarray, *,
                           require_in_frame: bool = False, strict: bool = True) -> IKResult:
    """IK from O' positions (N,3) and rotation matrices (N,3,3) directly (no Euler angles).

    ``strict=False``: a sample with some B_i inside its pulley circle gets nan lengths for
    those cables instead of raising (batch screening, e.g. the workspace map).
    """
    p = _as_batch(positions_m, 3, "positions_m")
    rot = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    if rot.shape[0] != p.shape[0]:
        raise InverseKinematicsError(f"rotations: {rot.shape[0]} matrices for {p.shape[0]} positions")
    if require_in_frame:
        _require_in_frame(geometry, p, rot)
    poses = np.concatenate([p, rotation_to_euler(rot)], axis=1)
    return _solve(geometry, p, rot, poses, strict=strict)


def cable_lengths(geometry, poses: np.ndarray) -> np.ndarray:
    """l(x) (N, m): the length function the differential kinematics differentiate."""
    return inverse_kinematics(geometry, poses).lengths_m


def point_anchor_lengths(geometry, poses: np.ndarray) -> np.ndarray:
    """Pulley-free model l_i = |a_0,i - p - R b'_i| (L178) (N, m); the r_i -> 0 limit."""
    x = _as_batch(poses, 6, "poses")
    rot = rotation_matrix(x[:, 3:])
    b = np.matmul(rot, geometry.ee_anchors_m.T).transpose(0, 2, 1)
    return np.linalg.norm(geometry.frame_anchors_m[None] - x[:, None, :3] - b, axis=-1)


def _twist_batch(ik: IKResult, v: np.ndarray, name: str) -> np.ndarray:
    arr = _as_batch(v, 6, name)
    if arr.shape[0] not in (1, ik.num_samples):
        raise InverseKinematicsError(f"{name}: {arr.shape[0]} samples for an IK of {ik.num_samples}")
    return arr


def length_rates(ik: IKResult, twist: np.ndarray) -> np.ndarray:
    """Eq. 2.34: l_dot = J v with v = [p_dot, omega]; (N, m)."""
    v = _twist_batch(ik, twist, "twist")
    return np.einsum("nmk,nk->nm", ik.jacobian, np.broadcast_to(v, (ik.num_samples, 6)))


@dataclass(frozen=True)
class PulleyRates:
    """Rates of the pulley variables at (pose, twist): Eqs. 2.20, 2.24, 2.25, 2.37."""

    swivel_rate_radps: np.ndarray    # (N, m) phi_dot (Eq. 2.20; nan on a swivel axis)
    wrap_rate_radps: np.ndarray      # (N, m) alpha_dot = -gamma_dot (Eq. 2.24)
    rho_dot_mps: np.ndarray          # (N, m, 3) Eq. 2.25
    unit_dot: np.ndarray             # (N, m, 3) Eq. 2.37
    b_dot_mps: np.ndarray            # (N, m, 3) omega x b_i (Eq. 2.26)


def pulley_rates(ik: IKResult, geometry, twist: np.ndarray) -> PulleyRates:
    """Swivel/wrap rates and u_dot (Eqs. 2.20, 2.24-2.26, 2.37) at the IK poses."""
    v = np.broadcast_to(_twist_batch(ik, twist, "twist"), (ik.num_samples, 6))
    radius = ik.pulley_radius_m
    j_p = ik.swivel_axis
    i_p, k_p = ik.pulley_i_axis, ik.pulley_k_axis
    b_dot = cross(v[:, None, 3:], ik.b_world_m)                 # Eq. 2.26 (R_dot b')
    c = v[:, None, :3] + b_dot                                  # p_dot + b_dot = -rho0_dot
    den = np.where(ik.rho0_dot_i_m != 0.0, ik.rho0_dot_i_m, np.nan)   # nan on a swivel axis
    phi_dot = _dot(k_p, c) / den                                # Eq. 2.20
    cg, sg = np.cos(ik.gamma_rad), np.sin(ik.gamma_rad)
    gamma_dot = _dot(cg[..., None] * i_p + sg[..., None] * j_p, c) / ik.straight_m   # Eq. 2.24
    r_phi_dot = np.where(radius > 0.0, radius * phi_dot, 0.0)  # r = 0: the swivel is irrelevant
    # Eq. 2.25
    rho_dot = (
        -c
        - (r_phi_dot * (1.0 + cg))[..., None] * k_p
        - (radius * gamma_dot)[..., None] * (sg[..., None] * i_p - cg[..., None] * j_p)
    )
    u = ik.unit
    straight_dot = _dot(u, rho_dot)                             # = l_dot - r alpha_dot
    u_dot = (rho_dot - straight_dot[..., None] * u) / ik.straight_m[..., None]   # Eq. 2.37
    return PulleyRates(phi_dot, -gamma_dot, rho_dot, u_dot, b_dot)


def jacobian_dot(ik: IKResult, geometry, twist: np.ndarray) -> np.ndarray:
    """Eq. 2.36 (exact, no differencing): J_dot (N, m, 6) = -[u_dot^T, (b_dot x u + b x u_dot)^T]."""
    rates = pulley_rates(ik, geometry, twist)
    ang = cross(rates.b_dot_mps, ik.unit) + cross(ik.b_world_m, rates.unit_dot)
    return -np.concatenate([rates.unit_dot, ang], axis=-1)


def length_accelerations(ik: IKResult, geometry, twist: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """Eq. 2.35: l_ddot = J v_dot + J_dot v (N, m); accel = [p_ddot, omega_dot]."""
    v = np.broadcast_to(_twist_batch(ik, twist, "twist"), (ik.num_samples, 6))
    a = np.broadcast_to(_twist_batch(ik, accel, "accel"), (ik.num_samples, 6))
    jd = jacobian_dot(ik, geometry, v)
    return np.einsum("nmk,nk->nm", ik.jacobian, a) + np.einsum("nmk,nk->nm", jd, v)


# ----------------------------------------------------------------------------------------
# interference (Eq. 2.57) and the pose validator


def segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Minimum distance between segments p0-p1 and q0-q1 (broadcast over leading axes).

    Closest points of two segments (Ericson, Real-Time Collision Detection 5.1.9),
    vectorised with clamping instead of branches; degenerate segments are handled.
    """
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    f = _dot(d2, r)
    c = _dot(d1, r)
    b = _dot(d1, d2)
    tiny = 1e-300
    denom = a * e - b * b
    s = np.where(denom > 1e-14 * np.maximum(a * e, tiny), np.clip((b * f - c * e) / np.maximum(denom, tiny), 0, 1), 0.0)
    s = np.where(e > tiny, s, np.clip(-c / np.maximum(a, tiny), 0, 1))      # q degenerate: closest to q0
    s = np.where(a > tiny, s, 0.0)
    t = np.where(e > tiny, (b * s + f) / np.maximum(e, tiny), 0.0)
    t_low, t_high = t < 0.0, t > 1.0
    s = np.where(t_low, np.clip(-c / np.maximum(a, tiny), 0, 1), s)
    s = np.where(t_high, np.clip((b - c) / np.maximum(a, tiny), 0, 1), s)
    s = np.where(a > tiny, s, 0.0)
    t = np.clip(t, 0.0, 1.0)
    diff = (p0 + s[..., None] * d1) - (q0 + t[..., None] * d2)
    return np.sqrt(_dot(diff, diff))


def cable_pairs(num_cables: int) -> np.ndarray:
    """All pairs (j, k), j < k, 0-based, shape (m (m - 1) / 2, 2)."""
    jj, kk = np.triu_indices(num_cables, k=1)
    return np.stack([jj, kk], axis=1)


def cable_pair_distances(ik: IKResult) -> np.ndarray:
    """d_jk of Eq. 2.57 between the straight parts A_i-B_i of every cable pair; (N, P)."""
    pairs = cable_pairs(ik.num_cables)
    a, bb = ik.exit_points_m, ik.anchor_world_m
    return segment_distances(a[:, pairs[:, 0]], bb[:, pairs[:, 0]], a[:, pairs[:, 1]], bb[:, pairs[:, 1]])


@dataclass(frozen=True)
class PoseCheck:
    """Per-sample verdict of :func:`check_poses`."""

    ok: np.ndarray                      # (N,) bool
    reasons: tuple[tuple[str, ...], ...]  # per sample, empty when ok
    min_cable_distance_m: np.ndarray    # (N,) smallest d_jk (nan when IK not evaluated)
    closest_cables: np.ndarray          # (N, 2) 1-based cable numbers of that pair

    def first_failure(self) -> tuple[int, tuple[str, ...]] | None:
        bad = np.flatnonzero(~self.ok)
        if bad.size == 0:
            return None
        return int(bad[0]), self.reasons[int(bad[0])]


def check_poses(
    geometry,
    poses: np.ndarray,
    *,
    axis_clearance_m: float = AXIS_CLEARANCE_M,
    min_straight_m: float = MIN_STRAIGHT_M,
    cable_clearance_m: float | None = None,
    check_frame: bool = True,
) -> PoseCheck:
    """Validate poses for what geometry can tell; batched over (N, 6) in blocks of :data:`CHECK_BLOCK`.

    Reasons (strings naming 1-based cables): non-finite pose; an Euler angle beyond
    :data:`MAX_ABS_EULER_RAD`; O' or a B_i outside the frame box (:func:`frame_reasons`);
    B_i inside its pulley circle or closer than ``axis_clearance_m`` to the swivel axis
    of a pulley cable (singular wrap, Eq. 2.20 divides by that distance); straight length
    |rho_i| <= ``min_straight_m``; cable-cable interference d_jk <= d_c (Eq. 2.57, d_c =
    ``cable_clearance_m``, default the cable diameter) between the straight segments A_i-B_i.
    Cable-EE interference is not checked (the EE body geometry is not given, models.md 6 #15).
    """
    x = np.asarray(poses, dtype=float)
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != 6:
        raise InverseKinematicsError(f"poses: expected shape (6,) or (N, 6), got {np.shape(poses)}")
    n_samples = x.shape[0]
    d_c = geometry.cable_diameter_m if cable_clearance_m is None else float(cable_clearance_m)
    reasons: list[list[str]] = [[] for _ in range(n_samples)]
    finite = np.all(np.isfinite(x), axis=1)
    for n in np.flatnonzero(~finite):
        reasons[n].append(f"non-finite pose {x[n].tolist()}")
    wound = finite & np.any(np.abs(x[:, 3:]) > MAX_ABS_EULER_RAD, axis=1)
    for n in np.flatnonzero(wound):
        reasons[n].append(f"Euler angles {x[n, 3:].tolist()} beyond +-{MAX_ABS_EULER_RAD:g} rad")
    min_d = np.full(n_samples, np.nan)
    closest = np.zeros((n_samples, 2), dtype=int)
    idx = np.flatnonzero(finite & ~wound)
    for a in range(0, idx.size, CHECK_BLOCK):
        _check_block(geometry, x, idx[a:a + CHECK_BLOCK], reasons, min_d, closest,
                     axis_clearance_m, min_straight_m, d_c, check_frame)
    ok = np.array([not r for r in reasons], dtype=bool)
    return PoseCheck(ok, tuple(tuple(r) for r in reasons), min_d, closest)


def _check_block(geometry, x: np.ndarray, idx: np.ndarray, reasons: list[list[str]], min_d: np.ndarray,
                 closest: np.ndarray, axis_clearance_m: float, min_straight_m: float, d_c: float,
                 check_frame: bool) -> None:
    """:func:`check_poses` on the finite samples ``idx`` (vectorised), filling its outputs in place."""
    xf = x[idx]
    with np.errstate(over="ignore", invalid="ignore"):
        ik = _solve(geometry, xf[:, :3], rotation_matrix(xf[:, 3:]), xf, strict=False)
    p_out, b_out = frame_violations(geometry, xf[:, :3], ik.anchor_world_m)
    p_out &= check_frame
    b_out &= check_frame
    radius = geometry.pulley_radius_m
    dist_axis = -ik.rho0_dot_i_m
    inside = ~np.isfinite(ik.lengths_m)
    singular = (radius > 0.0) & (dist_axis < axis_clearance_m) & ~inside
    short = ~inside & ~(ik.straight_m > min_straight_m)
    pairs = cable_pairs(geometry.frame_anchors_m.shape[0])
    if pairs.size:
        with np.errstate(invalid="ignore"):
            dists = cable_pair_distances(ik)
        dists = np.where(np.isfinite(dists), dists, np.inf)
        arg = np.argmin(dists, axis=1)
        min_d[idx] = dists[np.arange(idx.size), arg]
        closest[idx] = pairs[arg] + 1
        interfere = dists <= d_c
    else:
        interfere = np.zeros((idx.size, 0), dtype=bool)
    any_bad = p_out | b_out.any(1) | inside.any(1) | singular.any(1) | short.any(1) | interfere.any(1)
    for k in np.flatnonzero(any_bad):
        r = reasons[idx[k]]
        if p_out[k] or b_out[k].any():
            r += frame_reasons(geometry, xf[k, :3], b_out[k])
        for i in np.flatnonzero(inside[k]):
            r.append(f"cable {i + 1}: EE anchor B inside the pulley circle (no tangent)")
        for i in np.flatnonzero(singular[k]):
            r.append(
                f"cable {i + 1}: singular wrap, EE anchor B {dist_axis[k, i] * 1e3:.1f} mm from the swivel axis"
                f" (< {axis_clearance_m * 1e3:.1f} mm)"
            )
        for i in np.flatnonzero(short[k]):
            r.append(f"cable {i + 1}: non-positive straight length {ik.straight_m[k, i]:.3g} m")
        for q in np.flatnonzero(interfere[k]):
            j, i = pairs[q] + 1
            r.append(f"cables {j} and {i} interfere: distance {dists[k, q] * 1e3:.2f} mm <= {d_c * 1e3:.2f} mm")


def check_pose(geometry, pose: np.ndarray, **kwargs) -> list[str]:
    """Reasons why one pose (6,) is invalid (empty list: fine). See :func:`check_poses`."""
    res = check_poses(geometry, np.asarray(pose, dtype=float).reshape(1, -1), **kwargs)
    return list(res.reasons[0])
