"""Open-loop drive commands for a pose trajectory: a trivial command source (no controller).

For each 1 ms sample of a pose trajectory, with the CONTROLLER's model (a robot description):

    l = l_IK(x) + l_span,  f = simple force distribution (below),  L0 = l - f l / k,
    tau = f r_D + tau_F(f, l_dot) + tau_In(l_ddot)            (Eq. 3.1)
    theta_cmd = xi (L0 - L_home) - FE_set,  FE_set = c'_f tau   (Eq. 3.8; models.md 1.9)

which is the IKC-with-elastic-correction plus the "-FE_set" correction of the PC cables of
thesis 3.5.5 (L825-832), applied to all cables. The velocity feed-forward is the forward
difference of the commanded positions, so the drive's interpolated set-point at the end of
each period equals the next command.

The force distribution here is deliberately simple (it is NOT the project's FD, which lives
in corhda_fd): f = f_ref + A^+ (-w - A f_ref) with w = [m (g - a_G); d x m (g - a_G)] the
gravity + translational-inertia wrench about O' (rotational inertia neglected), i.e. the
minimum-norm deviation from a uniform reference tension. It is enough for open-loop
tests on a slow cycle; :func:`open_loop_commands` reports its minimum tension.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from corhda_kinematics.ik import inverse_kinematics, length_accelerations, length_rates
from corhda_kinematics.motion_laws import MotionLaw, Polynomial345
from corhda_kinematics.robot import RobotDescription, load_robot
from corhda_kinematics.rotation import angular_accel_from_euler, omega_from_euler_rates
from corhda_kinematics.winch import following_error_counts, motor_torque

from .ee_body import BodyParams

#: most samples :func:`point_to_point` builds (5 min at 1 ms; ~1 kB per sample here and
#: several more in open_loop_commands): checked before allocating
MAX_TRAJECTORY_SAMPLES = 300_001


@dataclass(frozen=True)
class PoseTrajectory:
    poses: np.ndarray      # (K, 6)
    twists: np.ndarray     # (K, 6) [p_dot, omega]
    accels: np.ndarray     # (K, 6) [p_ddot, omega_dot]


@dataclass(frozen=True)
class OpenLoopCommands:
    trajectory: PoseTrajectory
    tensions_n: np.ndarray                 # (K, m) the simple FD
    position_counts: np.ndarray            # (K, m) int64
    velocity_ff_counts_per_s: np.ndarray   # (K, m)
    fe_set_counts: np.ndarray              # (K, m)


def point_to_point(waypoints, durations_s, period_s: float = 1e-3, law: MotionLaw | None = None,
                   dwell_s: float = 0.0) -> PoseTrajectory:
    """Pose trajectory through ``waypoints`` (P, 6), each segment ``durations_s[k]`` long with
    ``law`` (default 3-4-5 polynomial) on every pose coordinate, ``dwell_s`` at rest after each."""
    law = law or Polynomial345()
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[1] != 6 or wp.shape[0] < 2:
        raise ValueError("waypoints: expected (P >= 2, 6)")
    dur = np.broadcast_to(np.asarray(durations_s, dtype=float), (wp.shape[0] - 1,))
    if not np.all(np.isfinite(wp)):
        raise ValueError("waypoints: non-finite value")
    if not (np.isfinite(period_s) and period_s > 0.0):
        raise ValueError(f"period_s = {period_s} must be finite and > 0")
    if not (np.all(np.isfinite(dur)) and np.all(dur > 0.0)):
        raise ValueError(f"durations_s: {dur.tolist()} must be finite and > 0")
    if not (np.isfinite(dwell_s) and dwell_s >= 0.0):
        raise ValueError(f"dwell_s = {dwell_s} must be finite and >= 0")
    total = float(np.sum(np.maximum(np.round(dur / period_s), 1)) + dur.size * round(dwell_s / period_s) + 1)
    if total > MAX_TRAJECTORY_SAMPLES:
        raise ValueError(f"durations_s/dwell_s: {total:.4g} samples at {period_s:g} s exceed MAX_TRAJECTORY_SAMPLES = "
                         f"{MAX_TRAJECTORY_SAMPLES}")
    x, xd, xdd = [], [], []
    for k in range(wp.shape[0] - 1):
        n = max(1, int(round(dur[k] / period_s)))
        t_seg = n * period_s          # the sampled duration: derivatives must use it, not dur[k]
        nd = int(round(dwell_s / period_s))
        tau = np.concatenate([np.arange(n) / n, np.ones(nd)])
        prof = law.evaluate(tau)
        h = wp[k + 1] - wp[k]
        x.append(wp[k] + prof.s[:, None] * h)
        xd.append(prof.ds[:, None] * h / t_seg)
        xdd.append(prof.dds[:, None] * h / t_seg ** 2)
    x.append(wp[-1:])
    xd.append(np.zeros((1, 6)))
    xdd.append(np.zeros((1, 6)))
    x, xd, xdd = (np.concatenate(a) for a in (x, xd, xdd))
    eps, deps, ddeps = x[:, 3:], xd[:, 3:], xdd[:, 3:]
    twist = np.concatenate([xd[:, :3], omega_from_euler_rates(eps, deps)], axis=1)
    accel = np.concatenate([xdd[:, :3], angular_accel_from_euler(eps, deps, ddeps)], axis=1)
    return PoseTrajectory(x, twist, accel)


def simple_force_distribution(robot: RobotDescription, body: BodyParams, ik, accels: np.ndarray,
                              f_ref_n: float) -> np.ndarray:
    """f = f_ref + A^+ (-w - A f_ref) (N, m); w = gravity + translational inertia about O'."""
    g = np.asarray(robot.gravity_mps2, dtype=float)
    rot = ik.rotation
    d = rot @ body.com_m                                            # (N, 3) O' -> G
    a_g = accels[:, :3]                                             # p_ddot of O' ~ of G (slow rotation)
    force = body.mass_kg * (g[None, :] - a_g)
    w = np.concatenate([force, np.cross(d, force)], axis=1)         # (N, 6)
    a_mat = ik.structure_matrix                                     # (N, 6, m)
    m = a_mat.shape[2]
    ref = np.full((a_mat.shape[0], m), float(f_ref_n))
    rhs = -w - np.einsum("nkm,nm->nk", a_mat, ref)
    return ref + np.einsum("nmk,nk->nm", np.linalg.pinv(a_mat), rhs)


def open_loop_commands(trajectory: PoseTrajectory, model: str | RobotDescription = "corhda", *,
                       ee: str | None = "ee2", f_ref_n: float = 60.0,
                       home_pose=None, period_s: float | None = None) -> OpenLoopCommands:
    """Drive commands of the trajectory computed with the controller's ``model``.

    ``home_pose``: the pose at which the model assumes theta = 0 with zero tension (its
    homing); default the model's task.home_pose, the plant profiles' default encoder home.
    """
    rob = load_robot(model) if isinstance(model, str) else model
    geo = rob.geometry
    body = BodyParams.from_ee(rob.ee(ee), geo.pick_offset_m)
    period = rob.period_s if period_s is None else period_s
    ik = inverse_kinematics(geo, trajectory.poses)
    span = geo.drum_to_pulley_length_m
    l = ik.lengths_m + span
    ldot = length_rates(ik, trajectory.twists)
    lddot = length_accelerations(ik, geo, trajectory.twists, trajectory.accels)
    f = simple_force_distribution(rob, body, ik, trajectory.accels, f_ref_n)
    k = rob.cable.axial_stiffness_n
    l0 = l - f * l / k
    tau = motor_torque(rob.winch, rob.friction, f, ldot, lddot)
    fe_set = following_error_counts(rob.drive, tau)
    home = np.asarray(rob.home_pose if home_pose is None else home_pose, dtype=float)
    l_home = inverse_kinematics(geo, home).lengths_m[0] + span
    xi = rob.winch.counts_per_m
    theta = xi * (l0 - l_home[None, :]) - fe_set
    pos = np.rint(theta).astype(np.int64)
    ff = np.zeros_like(theta)
    ff[:-1] = (theta[1:] - theta[:-1]) / period
    return OpenLoopCommands(trajectory, f, pos, ff, fe_set)


def static_tensions(robot: RobotDescription, body: BodyParams, pose, f_ref_n: float = 60.0) -> np.ndarray:
    """Tensions (m,) that hold the EE at rest at ``pose`` (gravity only), by the simple FD above.

    E.g. for a pretensioned start: ``plant.reset(pose, static_tensions(plant.robot, plant.body, pose))``.
    """
    ik = inverse_kinematics(robot.geometry, np.asarray(pose, dtype=float))
    return simple_force_distribution(robot, body, ik, np.zeros((1, 6)), f_ref_n)[0]
