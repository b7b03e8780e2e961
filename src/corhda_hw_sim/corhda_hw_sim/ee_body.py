"""The end-effector as a 6-DOF rigid body (thesis 2.2, Newton-Euler about the centre of mass).

State (all in the fixed frame O-xyz except omega_b): p_G position of the centre of mass
G, R rotation (EE frame -> fixed frame, a rotation matrix), v_G, and the angular velocity
in the BODY frame omega_b (omega = R omega_b). Equations of motion with the resultant
force F and moment M about G (fixed frame):

    m v_G_dot = F + m g,        I'_G omega_b_dot = R^T M - omega_b x I'_G omega_b,
    p_G_dot = v_G,              R_dot = R [omega_b]x.

Integrated by semi-implicit (symplectic) Euler with the exact rotation update
R <- R exp(dt [omega_b]x) (Rodrigues), so R stays a rotation to round-off.

A payload m_p at the pick point P' (robot.geometry.pick_offset_m, EE frame) is folded into
mass, centre of mass and inertia as a rigidly attached point mass (parallel-axis theorem).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from corhda_kinematics.robot import EndEffector
from corhda_kinematics.rotation import rotation_matrix, rotation_to_euler


@dataclass(frozen=True)
class BodyParams:
    """Inertial parameters of EE + payload: mass, d' (O' -> G, EE frame), I'_G (about G, EE frame)."""

    mass_kg: float
    com_m: np.ndarray
    inertia_kgm2: np.ndarray
    inertia_inv: np.ndarray

    @staticmethod
    def from_ee(ee: EndEffector, pick_offset_m: np.ndarray, payload_kg: float | None = None) -> BodyParams:
        mp = ee.payload_kg if payload_kg is None else float(payload_kg)
        if mp < 0.0 or not math.isfinite(mp):
            raise ValueError(f"payload_kg: expected a finite value >= 0, got {payload_kg!r}")
        m0 = ee.mass_kg
        m = m0 + mp
        d0 = np.asarray(ee.com_m, float)
        pp = np.asarray(pick_offset_m, float)
        com = (m0 * d0 + mp * pp) / m
        r0, rp = d0 - com, pp - com
        eye = np.eye(3)
        inertia = (np.asarray(ee.inertia_kgm2, float) + m0 * (r0 @ r0 * eye - np.outer(r0, r0))
                   + mp * (rp @ rp * eye - np.outer(rp, rp)))
        return BodyParams(m, com, inertia, np.linalg.inv(inertia))


def rotation_step(rot: np.ndarray, w_b: np.ndarray, dt: float) -> np.ndarray:
    """R exp(dt [omega_b]x) by Rodrigues' formula (scalar maths: one 3x3 product)."""
    ax, ay, az = float(w_b[0]) * dt, float(w_b[1]) * dt, float(w_b[2]) * dt
    th2 = ax * ax + ay * ay + az * az
    if th2 < 1e-30:
        return rot
    th = math.sqrt(th2)
    s = math.sin(th) / th
    c = (1.0 - math.cos(th)) / th2
    d = np.array((
        (1.0 - c * (ay * ay + az * az), c * ax * ay - s * az, c * ax * az + s * ay),
        (c * ax * ay + s * az, 1.0 - c * (ax * ax + az * az), c * ay * az - s * ax),
        (c * ax * az - s * ay, c * ay * az + s * ax, 1.0 - c * (ax * ax + ay * ay)),
    ))
    return rot @ d


def orthonormalize(rot: np.ndarray) -> np.ndarray:
    """Nearest rotation (polar factor by SVD); removes round-off drift."""
    u, _, vt = np.linalg.svd(rot)
    r = u @ vt
    if np.linalg.det(r) < 0.0:
        u[:, -1] *= -1.0
        r = u @ vt
    return r


def gyro_torque(inertia: np.ndarray, w_b: np.ndarray) -> np.ndarray:
    """omega_b x (I'_G omega_b) (body frame)."""
    h = inertia @ w_b
    return np.array((w_b[1] * h[2] - w_b[2] * h[1], w_b[2] * h[0] - w_b[0] * h[2], w_b[0] * h[1] - w_b[1] * h[0]))


def pose_of_origin(p_g: np.ndarray, rot: np.ndarray, com_m: np.ndarray) -> np.ndarray:
    """Pose vector [p_O', eps] (R = Rx Ry Rz) of the EE frame origin from the CoM state
    (also batched: p_g (..., 3), rot (..., 3, 3) -> (..., 6))."""
    return np.concatenate([p_g - rot @ com_m, rotation_to_euler(rot)], axis=-1)


def com_from_pose(pose: np.ndarray, com_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p_G, R) from a pose vector of O'."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (6,) or not np.all(np.isfinite(pose)):
        raise ValueError(f"pose: expected 6 finite numbers [px, py, pz, ex, ey, ez], got {pose!r}")
    rot = rotation_matrix(pose[3:])
    return pose[:3] + rot @ com_m, rot


def twist_of_origin(v_g: np.ndarray, rot: np.ndarray, w_b: np.ndarray, com_m: np.ndarray) -> np.ndarray:
    """Twist [p_dot_O', omega] (omega in the fixed frame) from the CoM state (also batched over
    leading axes)."""
    w = np.einsum("...ij,...j->...i", rot, w_b)
    d = rot @ com_m
    return np.concatenate([v_g - np.cross(w, d), w], axis=-1)


def com_twist_from_origin(twist: np.ndarray, rot: np.ndarray, com_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(v_G, omega_b) from a twist [p_dot_O', omega] of O'."""
    twist = np.asarray(twist, dtype=float)
    if twist.shape != (6,) or not np.all(np.isfinite(twist)):
        raise ValueError(f"twist: expected 6 finite numbers [vx, vy, vz, wx, wy, wz], got {twist!r}")
    w = twist[3:]
    return twist[:3] + np.cross(w, rot @ com_m), rot.T @ w


def kinetic_energy(body: BodyParams, v_g: np.ndarray, w_b: np.ndarray) -> float:
    return float(0.5 * body.mass_kg * v_g @ v_g + 0.5 * w_b @ body.inertia_kgm2 @ w_b)
