"""Forward kinematics: pose from cable lengths (numerical, thesis 2.1; no closed form exists).

Levenberg-Marquardt (scipy ``least_squares``, MINPACK) on the length residuals
r(x) = l(x) - l_meas with l(x) the swivel-pulley IK of :mod:`ik` and the analytic Jacobian
dl/dx = [J_p, J_omega H(eps)] (Eq. 2.34 with omega = H eps_dot, Eq. 2.1). m = 8 > 6, so
consistent lengths give a zero residual; inconsistent ones (noise, elongation) give the
least-squares pose. A result whose residual norm exceeds ``residual_tol_m``, that did not
converge, or that lies outside the frame box (O' or any EE anchor B_i, the reachable frame of
the robot description) / at the Euler singularity raises :class:`ForwardKinematicsError`
instead of returning a silently wrong pose. Inputs are checked first: lengths longer than any
pose inside the frame box allows (:func:`max_cable_lengths`), a seed outside the frame box and
a tolerance outside (0, :data:`MAX_RESIDUAL_TOL_M`] are rejected before the solver runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .ik import InverseKinematicsError, frame_reasons, frame_violations, inverse_kinematics
from .rotation import SINGULAR_COS_EY, h_matrix, rotation_matrix

#: default convergence threshold on |l(x) - l_meas| (m); ~2 encoder counts of cable.
RESIDUAL_TOL_M = 1e-6
#: loosest threshold accepted (m): a 1 mm residual is no longer a solution of the lengths
MAX_RESIDUAL_TOL_M = 1e-3
MAX_ITERATIONS = 10_000


class ForwardKinematicsError(ValueError):
    """FK failed (bad input, no convergence, residual too large, pose outside the frame)."""


@dataclass(frozen=True)
class FKResult:
    pose: np.ndarray             # (6,) [p, eps]
    residual_m: np.ndarray       # (m,) l(pose) - lengths
    residual_norm_m: float
    iterations: int              # Jacobian evaluations (LM iterations)
    function_evaluations: int
    converged: bool
    message: str


def default_seed(geometry) -> np.ndarray:
    """Workspace centre: O' such that the centroid of the B_i sits at the centroid of the A_0,i, R = I.

    For CORHDA this is (0.6, 1.15, 0.9, 0, 0, 0).
    """
    p = geometry.frame_anchors_m.mean(axis=0) - geometry.ee_anchors_m.mean(axis=0)
    return np.concatenate([p, np.zeros(3)])


def max_cable_lengths(geometry) -> np.ndarray:
    """(m,) upper bound on l_i over every pose with its B_i inside the frame box.

    |A_0,i - B_i| is at most the distance from A_0,i to the farthest box corner (B_i is in the
    box), the exit point A_i lies within 2 r_i of A_0,i and the wrap adds at most pi r_i.
    """
    lo, hi = geometry.frame_min_m, geometry.frame_max_m
    corners = np.array([[(lo, hi)[(k >> a) & 1][a] for a in range(3)] for k in range(8)])
    far = np.linalg.norm(geometry.frame_anchors_m[:, None, :] - corners[None], axis=-1).max(axis=1)
    return far + (2.0 + np.pi) * geometry.pulley_radius_m


def forward_kinematics(
    geometry,
    lengths_m,
    seed=None,
    *,
    residual_tol_m: float = RESIDUAL_TOL_M,
    max_iterations: int = 200,
) -> FKResult:
    """Pose [p, eps] whose IK lengths match ``lengths_m`` (m,), starting from ``seed`` (6,).

    Raises :class:`ForwardKinematicsError` with the residual and iteration count when the
    solver does not reach ``residual_tol_m``.
    """
    m = geometry.frame_anchors_m.shape[0]
    try:
        target = np.asarray(lengths_m, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ForwardKinematicsError(f"lengths_m: not numeric ({exc})") from None
    if target.shape != (m,):
        raise ForwardKinematicsError(f"lengths_m: expected {m} cable lengths, got {target.size}")
    if not np.all(np.isfinite(target)) or np.any(target <= 0.0):
        raise ForwardKinematicsError(f"lengths_m: must be finite and > 0, got {target.tolist()}")
    longest = max_cable_lengths(geometry)
    if np.any(target > longest):
        i = int(np.argmax(target - longest))
        raise ForwardKinematicsError(
            f"lengths_m: cable {i + 1} = {target[i]:.6g} m is longer than any pose inside the frame box allows "
            f"(<= {longest[i]:.4g} m)"
        )
    try:
        tol = float(residual_tol_m)
    except (TypeError, ValueError):
        raise ForwardKinematicsError(f"residual_tol_m: expected a number, got {residual_tol_m!r}") from None
    if not 0.0 < tol <= MAX_RESIDUAL_TOL_M:
        raise ForwardKinematicsError(f"residual_tol_m = {tol} must lie in (0, {MAX_RESIDUAL_TOL_M}] m")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)) \
            or not 1 <= max_iterations <= MAX_ITERATIONS:
        raise ForwardKinematicsError(f"max_iterations = {max_iterations!r} must be an integer in [1, {MAX_ITERATIONS}]")
    try:
        x0 = default_seed(geometry) if seed is None else np.asarray(seed, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ForwardKinematicsError(f"seed: not numeric: {seed!r}") from None
    if x0.shape != (6,) or not np.all(np.isfinite(x0)):
        raise ForwardKinematicsError(f"seed: expected 6 finite values, got {np.asarray(seed).tolist()}")
    seed_anchors = x0[:3] + geometry.ee_anchors_m @ np.asarray(rotation_matrix(x0[3:])).reshape(3, 3).T
    seed_out = frame_violations(geometry, x0[:3], seed_anchors)
    if seed_out[0] or np.any(seed_out[1]):
        raise ForwardKinematicsError(f"seed: {'; '.join(frame_reasons(geometry, x0[:3], seed_out[1]))}")
    if m < 6:
        raise ForwardKinematicsError(f"FK needs at least 6 cables for a 6-DOF pose, the robot has {m}")

    def residual(x: np.ndarray) -> np.ndarray:
        try:
            return inverse_kinematics(geometry, x).lengths_m[0] - target
        except InverseKinematicsError:
            return np.full(m, 1e3)         # push the solver away from invalid poses

    def jacobian(x: np.ndarray) -> np.ndarray:
        try:
            jac = inverse_kinematics(geometry, x).jacobian[0]
        except InverseKinematicsError:
            return np.zeros((m, 6))
        return np.concatenate([jac[:, :3], jac[:, 3:] @ h_matrix(x[3:])], axis=1)

    with np.errstate(over="ignore", invalid="ignore"):       # far iterates are penalised, not warned about
        sol = least_squares(
            residual, x0, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15,
            max_nfev=max_iterations * 7,
        )
        res = residual(sol.x)
    norm = float(np.linalg.norm(res))
    iters = int(sol.njev) if sol.njev is not None else int(sol.nfev)
    pose = sol.x.copy()
    pose[3:] = (pose[3:] + np.pi) % (2.0 * np.pi) - np.pi
    converged = bool(norm <= tol)
    if not converged:
        raise ForwardKinematicsError(
            f"FK did not converge: residual {norm:.3e} m > {tol:.1e} m after {iters} iterations"
            f" ({sol.message}); last pose {np.round(pose, 6).tolist()}"
        )
    if abs(np.cos(pose[4])) < SINGULAR_COS_EY:
        raise ForwardKinematicsError(f"FK pose at the Euler singularity ey = {pose[4]:.6f}")
    ik = inverse_kinematics(geometry, pose)
    if ik.outside_frame[0]:
        _, b_out = frame_violations(geometry, pose[:3], ik.anchor_world_m[0])
        raise ForwardKinematicsError(
            f"FK converged to {np.round(pose[:3], 4).tolist()}, not a pose of the robot: "
            f"{'; '.join(frame_reasons(geometry, pose[:3], b_out))} (wrong branch; try another seed)"
        )
    return FKResult(pose, res, norm, iters, int(sol.nfev), converged, str(sol.message))
