"""Commissioning: identify the plant the controller does not know, through the drive interface only.

``corhda commission --profile P --out calibrated.yaml`` runs identification motions on a
simulated plant; ``corhda commission --bag B --out calibrated.yaml`` fits the same runs
recorded on real drives (a bag written by ``--save-runs`` or by a user's own rig, with the
sidecar ``commissioning_runs.yaml`` naming the runs). Every fit reads only what a drive
reports and what was commanded: position set-point and velocity feed-forward sent, encoder
position and velocity, following error and motor torque. Never load cells, never the plant's
truth. Known test loads (calibration masses hung on a detached cable, thesis L669-L682) are
part of the protocol, not of the plant.

Runs and what each identifies (:data:`PROTOCOL`):

``rig_hold``      calibration masses at rest on the winch rig (the thesis's static FE test):
                  FE = c'_f tau, pooled with the runs below
``rig_speed``     masses moved up and down at constant speeds with the velocity feed-forward,
                  and the same without it (the drive's velocity-loop term then shows):
                  FE = c'_f tau - cpr (omega - omega_ff) / K_pos  ->  c'_f and K_pos (the
                  effective K_pos: with the staircase set-point of the runs without feed-forward
                  the current-loop lag biases it by a few %, docs/robustness.md);
                  tau_F = tau - m g r_D at constant speed with the feed-forward  ->  friction
                  Eq. 3.3 (Table 3.6 form)
``rig_spin``      the unloaded drum (cable coiled, L682) accelerated and braked:
                  J_D omega_dot = tau_F(0, v) - tau  ->  J_D
``robot_moves``   the robot moved fast (~60 m/s^2) back and forth by the (uncommissioned)
                  controller: sum_i f_i u_i = m (a - g), f_i from the drive torque with the
                  identified drum inertia and friction  ->  EE mass (at rest the EE weight is
                  6 N against ~400 N of internal force: a static balance cannot resolve it)
``robot_steps``   at the home pose, the controller's command frozen and stepped on one drive
                  at a time: the static FE changes of all drives against the stiffness of
                  cables in series with the drive springs, the EE free  ->  cable EA

Not identified (kept from the robot description, uncertainty = the prior's): cable damping
(no protocol here excites it separably from the drive damping), pulley radius offsets (the
homing at a known pose absorbs them at that pose; elsewhere they are below the survey errors).
The overlay written is a robot description overlay (``overlay_of`` + ``overrides``, loaded by
:func:`corhda_kinematics.robot.load_robot`), so every node takes it as ``robot:=calibrated.yaml``.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from corhda_drive.drive_io import DriveCommand, DriveState
from corhda_hw_sim.identification import _ramp_position, fit_friction
from corhda_hw_sim.profiles import PlantProfile, load_profile
from corhda_hw_sim.rig import WinchRig
from corhda_kinematics.ik import inverse_kinematics
from corhda_kinematics.robot import RobotDescription, load_robot
from corhda_kinematics.winch import friction_torque

RIG_MASSES_KG = (1.04, 2.66, 4.58, 7.58, 10.50, 12.5, 15.90)     # Table 3.4 (L676-678)
RIG_SPEEDS_MPS = (0.05, 0.10, 0.20, 0.30, 0.50, 1.00, 2.00)       # Table 3.5 (L679-681), 0.4 left out
SPIN_ACCELS_MPS2 = (20.0, 50.0, 100.0)                           # unloaded drum, cable-speed units
STEP_COUNTS = 1500.0                                             # command step of robot_steps (~0.7 mm)
PROTOCOL = ("rig_hold", "rig_speed", "rig_spin", "robot_moves", "robot_steps")
MOVE_OFFSETS_M = ((0.2, 0.0, 0.0), (0.0, 0.0, 0.2), (0.0, 0.15, 0.0))  # back-and-forth strokes from home
MOVE_PEAKS = (2.0, 60.0)                                                # m/s, m/s^2 of each stroke
RUNS_FILE = "commissioning_runs.yaml"


class CommissioningError(ValueError):
    """Bad input or runs that cannot be fitted (the message says why)."""


@dataclass
class Run:
    """One identification run: what was commanded and what the drives reported, per tick."""

    name: str
    protocol: str
    params: dict[str, Any]
    cmd_pos: np.ndarray       # (K, n) set-point sent for the period that ends at row k's state
    cmd_ff: np.ndarray        # (K, n) its velocity feed-forward
    pos: np.ndarray           # (K, n) encoder position
    vel: np.ndarray           # (K, n) encoder velocity
    fe: np.ndarray            # (K, n) following error
    tau: np.ndarray           # (K, n) motor torque (noisy)

    @property
    def num_ticks(self) -> int:
        return int(self.fe.shape[0])


class _Recorder:
    def __init__(self) -> None:
        self.rows: list[tuple[np.ndarray, ...]] = []

    def add(self, cmd: DriveCommand, st: DriveState) -> None:
        self.rows.append((np.asarray(cmd.position_counts, float), np.asarray(cmd.velocity_ff_counts_per_s, float),
                          np.asarray(st.position_counts, float), np.asarray(st.velocity_counts_per_s, float),
                          np.asarray(st.following_error_counts, float), np.asarray(st.torque_nm, float)))

    def run(self, name: str, protocol: str, params: dict) -> Run:
        cols = [np.array(c) for c in zip(*self.rows, strict=True)]
        return Run(name, protocol, params, *cols)


# ----------------------------------------------------------------------------------------
# simulated identification motions (drive interface only)


def _rig(profile: PlantProfile, masses: np.ndarray) -> tuple[WinchRig, DriveState]:
    rig = WinchRig(profile, masses)
    z0 = np.full(masses.size, 0.3)
    return rig, rig.reset(z0)


def rig_runs(profile: PlantProfile) -> list[Run]:
    """The winch-rig protocols of :data:`PROTOCOL` on the profile's winch chain."""
    period = profile.period_s
    runs: list[Run] = []
    masses = np.asarray(RIG_MASSES_KG, dtype=float)
    # rig_hold: the drives keep their own set-point (actual - FE) with the masses hanging
    rig, st = _rig(profile, masses)
    hold = DriveCommand.make(np.rint(st.drive_setpoint_counts).astype(np.int64), 0.0, True)
    rec = _Recorder()
    for _ in range(600):
        st = rig.step(hold)
        rec.add(hold, st)
    runs.append(rec.run("rig_hold", "rig_hold", {"masses_kg": masses.tolist(), "settle_ticks": 200}))
    # rig_speed: every mass at every speed, down and up, with and without the feed-forward
    mm, vv = np.meshgrid(masses, np.asarray(RIG_SPEEDS_MPS), indexing="ij")
    ch_m = np.concatenate([mm.ravel(), mm.ravel()])
    ch_v = np.concatenate([vv.ravel(), -vv.ravel()])
    for with_ff in (True, False):
        runs.append(_speed_run(profile, ch_m, ch_v, with_ff, period))
    # rig_spin: unloaded drums, sin^2 velocity ramps up to 5 m/s of cable speed and back
    accels = np.asarray(SPIN_ACCELS_MPS2, dtype=float)
    spin_v = np.concatenate([np.full(accels.size, 5.0), np.full(accels.size, -5.0)])
    spin_a = np.concatenate([accels, accels])
    runs.append(_speed_run(profile, np.zeros(spin_v.size), spin_v, True, period, accel=spin_a, hold_s=0.3,
                           name="rig_spin", protocol="rig_spin"))
    return runs


def _speed_run(profile: PlantProfile, masses: np.ndarray, speeds: np.ndarray, with_ff: bool, period: float,
               accel: np.ndarray | None = None, hold_s: float = 1.2, name: str | None = None,
               protocol: str = "rig_speed") -> Run:
    g = float(np.linalg.norm(profile.robot.gravity_mps2))
    a = np.full(speeds.size, 4.0) if accel is None else np.asarray(accel, dtype=float)
    if np.any((masses > 0) & (a >= g)):
        raise CommissioningError("rig_speed: a descending mass needs an acceleration below g")
    t_ramp = np.maximum(0.6 if accel is None else 0.05, 0.5 * math.pi * np.abs(speeds) / a)
    t_hold = np.full(speeds.size, hold_s)
    stroke = np.abs(speeds) * (t_ramp + t_hold)
    rig = WinchRig(profile, masses)
    st = rig.reset(np.where(speeds > 0.0, 0.2, 0.2 + stroke))
    base = np.rint(st.drive_setpoint_counts).astype(np.int64)
    n_ticks = int(math.ceil(float(np.max(2 * t_ramp + t_hold)) / period)) + 1
    t = np.arange(n_ticks + 1) * period
    x, spd = _ramp_position(t, speeds, t_ramp, t_hold)
    cpr = rig.dconst.counts_per_rad
    rd = profile.robot.winch.drum_radius_m
    rec = _Recorder()
    for k in range(n_ticks):
        cmd = DriveCommand.make(base + np.rint(x[k] / rd * cpr).astype(np.int64),
                                spd[k] / rd * cpr if with_ff else 0.0, True)
        st = rig.step(cmd)
        rec.add(cmd, st)
    return rec.run(name or f"rig_speed_{'ff' if with_ff else 'noff'}", protocol,
                   {"masses_kg": masses.tolist(), "speeds_mps": speeds.tolist(), "feedforward": with_ff,
                    "t_ramp_s": t_ramp.tolist(), "t_hold_s": t_hold.tolist()})


def robot_runs(profile: PlantProfile, model: RobotDescription, ee: str) -> list[Run]:
    """The robot protocols: fast moves (controller moving) and frozen-command steps at home."""
    from corhda_eval.closed_loop import LockstepLoop, LoopSpec, Trajectory
    from corhda_kinematics.motion_laws import DoubleS

    home = np.asarray(model.home_pose, dtype=float)
    loop = LockstepLoop(LoopSpec(kind="hce", ee=ee, profile=profile, robot=model, truth_every_ticks=1000),
                        start_pose=home)
    loop.tension_up(settle_s=0.3)
    rec0 = loop.record().num_ticks
    for off in MOVE_OFFSETS_M:
        far = home + np.r_[np.asarray(off), 0.0, 0.0, 0.0]
        law, dur = DoubleS.from_peaks(float(np.linalg.norm(off)), *MOVE_PEAKS)
        traj = Trajectory.waypoints([home, far, home], dur, law=law, dwell_s=0.05)
        loop.run_trajectory(traj, extra_s=0.2)
        loop.hold(0.1)
    rec = loop.record()
    move_run = _from_record(rec, rec0, "robot_moves", {"ee": ee}, poses=True)
    # robot_steps: back home, then the controller's command frozen and stepped drive by drive
    loop.run_trajectory(Trajectory.waypoints([loop.held_pose, home], 0.6), extra_s=0.3)
    loop.hold(0.3)
    frozen = loop.core.last_command.rounded(loop.m)
    st = loop._state
    rec = _Recorder()
    segments = []
    for j in [-1, *range(loop.m)]:
        delta = np.zeros(loop.m)
        if j >= 0:
            delta[j] = -STEP_COUNTS                  # reel in: more tension
        cmd = DriveCommand.make(frozen.position_counts + delta.astype(np.int64), 0.0, True)
        k0 = len(rec.rows)
        for _ in range(300):
            st = loop.plant.step(cmd)
            rec.add(cmd, st)
        segments.append((j, k0 + 150, k0 + 300))
        cmd0 = DriveCommand.make(frozen.position_counts, 0.0, True)
        for _ in range(100):                         # back to the frozen command between steps
            st = loop.plant.step(cmd0)
            rec.add(cmd0, st)
    step_run = rec.run("robot_steps", "robot_steps", {"pose": home.tolist(), "step_counts": STEP_COUNTS,
                                                      "segments": segments, "ee": ee})
    return [move_run, step_run]


def _from_record(rec, start: int, name: str, params: dict, poses: bool = False) -> Run:
    """A run from the harness record (drive signals only; row k: the state at the end of the
    period driven by the command of row k). The plan's poses and accelerations of O' ride
    along in ``params`` (what was commanded, not what the EE did)."""
    s = slice(start, rec.num_ticks)
    ff_prev = np.vstack([rec.v_ff[start - 1:start] if start > 0 else rec.v_ff[:1], rec.v_ff[s][:-1]])
    cmd_prev = np.vstack([rec.cmd[start - 1:start] if start > 0 else rec.cmd[:1], rec.cmd[s][:-1]])
    pos = cmd_prev + ff_prev * rec.period_s + rec.fe_act[s]          # encoder = set-point at the end + FE
    if poses:
        p = rec.pose_plan[s]
        params = dict(params, poses=p.tolist(), moving=(rec.phase[s] == 2).tolist())
    return Run(name, name, params, cmd_prev, ff_prev, pos, rec.vel[s], rec.fe_act[s], rec.tau_meas[s])


# ----------------------------------------------------------------------------------------
# fits


@dataclass
class Identified:
    """One identified value with its 1-sigma uncertainty, where it goes in the robot YAML."""

    key: str                       # dotted robot-description key
    value: Any
    sigma: Any
    method: str
    model_value: Any = None


@dataclass
class Commissioning:
    model: str
    source: str
    values: list[Identified] = field(default_factory=list)
    not_identified: dict[str, str] = field(default_factory=dict)

    def get(self, key: str) -> Identified:
        for v in self.values:
            if v.key == key:
                return v
        raise KeyError(key)


def _lstsq(a: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least squares with the coefficients' standard errors."""
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ coef
    dof = max(a.shape[0] - a.shape[1], 1)
    cov = np.linalg.pinv(a.T @ a) * float(resid @ resid) / dof
    return coef, np.sqrt(np.diag(cov))


def _steady(run: Run, robot: RobotDescription) -> np.ndarray:
    """(K, n) rows in the constant-speed (or hold) phase of a rig run, after 0.4 s of settling."""
    p = run.params
    t = np.arange(1, run.num_ticks + 1) * robot.period_s
    if run.protocol == "rig_hold":
        return np.broadcast_to((np.arange(run.num_ticks) >= p["settle_ticks"])[:, None], run.fe.shape)
    tr, th = np.asarray(p["t_ramp_s"]), np.asarray(p["t_hold_s"])
    return (t[:, None] > tr[None, :] + 0.4) & (t[:, None] <= (tr + th)[None, :])


def fit_drive(runs: list[Run], robot: RobotDescription) -> tuple[Identified, Identified]:
    """c'_f and K_pos from FE = c'_f tau - (vel - ff) / K_pos over the steady rig rows."""
    a_cols, y = [], []
    for r in runs:
        if r.protocol not in ("rig_hold", "rig_speed"):
            continue
        m = _steady(r, robot)
        a_cols.append(np.stack([r.tau[m], -(r.vel[m] - r.cmd_ff[m])], axis=1))
        y.append(r.fe[m])
    if not a_cols:
        raise CommissioningError("no rig_hold / rig_speed runs: c'_f and K_pos cannot be identified")
    a, yy = np.vstack(a_cols), np.concatenate(y)
    (cf, inv_kpos), (s_cf, s_inv) = _lstsq(a, yy)
    kpos = 1.0 / inv_kpos
    return (Identified("drive.fe_per_torque_counts_per_nm", float(cf), float(s_cf),
                       "static + constant-speed rig runs, FE = c'_f tau - (vel - ff)/K_pos",
                       robot.drive.fe_per_torque_counts_per_nm),
            Identified("drive.position_gain_per_s", float(kpos), float(s_inv * kpos * kpos),
                       "the velocity-loop term of the same regression (runs without feed-forward)",
                       robot.drive.position_gain_per_s))


def _torque(run: Run, cf: float, kpos: float) -> np.ndarray:
    """Motor torque from the FE and the drive law (cleaner than the measured torque)."""
    return (run.fe + (run.vel - run.cmd_ff) / kpos) / cf


def fit_winch_friction(runs: list[Run], robot: RobotDescription, cf: float, kpos: float):
    """Eq. 3.3 from the constant-speed rows of the loaded rig runs (f = m g there)."""
    g = float(np.linalg.norm(robot.gravity_mps2))
    rd = robot.winch.drum_radius_m
    f_all, v_all, tf_all = [], [], []
    for r in runs:
        # without the feed-forward the set-point is a staircase: the end-of-period torque is one
        # phase of a sawtooth, not the period's mean (only the c'_f / K_pos fit uses those runs)
        if r.protocol != "rig_speed" or not r.params["feedforward"]:
            continue
        m = _steady(r, robot)
        masses = np.asarray(r.params["masses_kg"])
        speeds = np.asarray(r.params["speeds_mps"])
        tau = _torque(r, cf, kpos)
        mean_tau = np.array([tau[m[:, i], i].mean() for i in range(tau.shape[1])])
        f = masses * g
        f_all.append(f)
        v_all.append(speeds)
        tf_all.append(mean_tau - f * rd)
    if not f_all:
        raise CommissioningError("no rig_speed runs: friction cannot be identified")
    f, v, tf = (np.concatenate(x) for x in (f_all, v_all, tf_all))
    fr = robot.friction
    fitted, res = fit_friction(f, v, tf, fr.v_low_mps, fr.v_high_mps)
    pred = friction_torque(fitted, f, v)
    sigma_tau = float(np.sqrt(np.mean((tf - pred) ** 2)))
    try:
        cov = np.linalg.pinv(res.jac.T @ res.jac) * sigma_tau**2
        sig = np.sqrt(np.diag(cov))
    except (ValueError, np.linalg.LinAlgError):
        sig = np.full(8, np.nan)
    return (Identified("friction.positive", [float(x) for x in fitted.positive], [float(x) for x in sig[:4]],
                       "Eq. 3.3 fitted (least_squares) to the constant-speed rig rows, tau_F = tau - m g r_D",
                       [float(x) for x in fr.positive]),
            Identified("friction.negative", [float(x) for x in fitted.negative], [float(x) for x in sig[4:]],
                       "as friction.positive (reeling in)", [float(x) for x in fr.negative]),
            fitted, sigma_tau)


def fit_inertia(runs: list[Run], robot: RobotDescription, cf: float, kpos: float, friction) -> Identified:
    """J_D from the unloaded spins: J (omega_k+1 - omega_k) / T = tau_F - mean torque of the period.

    The torque of a period is not its end sample: the set-point moves with a constant
    feed-forward inside the period while the drum accelerates, so the drive torque is a
    sawtooth. The drive law gives it at both ends, at the start from the state k and the new
    command k (FE_start = pos_k - cmd_k, velocity term vel_k - ff_k), at the end from the state
    k + 1; their mean is the period's mean torque."""
    rd = robot.winch.drum_radius_m
    cpr = robot.winch.counts_per_rad
    dt = robot.period_s
    xs, ys = [], []
    for r in runs:
        if r.protocol != "rig_spin":
            continue
        # row k holds the state at the end of the period driven by cmd row k
        tau_end = _torque(r, cf, kpos)[1:]
        tau_start = ((r.pos[:-1] - r.cmd_pos[1:]) + (r.vel[:-1] - r.cmd_ff[1:]) / kpos) / cf
        tau_mean = 0.5 * (tau_start + tau_end)
        omega = r.vel / cpr
        d_omega = (omega[1:] - omega[:-1]) / dt
        rhs = friction_torque(friction, 0.0, 0.5 * (omega[1:] + omega[:-1]) * rd) - tau_mean
        sel = np.abs(d_omega) > 0.3 * np.abs(d_omega).max(axis=0, keepdims=True)
        xs.append(d_omega[sel])
        ys.append(rhs[sel])
    if not xs:
        raise CommissioningError("no rig_spin runs: the winch inertia cannot be identified")
    (j,), (s,) = _lstsq(np.concatenate(xs)[:, None], np.concatenate(ys))
    return Identified("winch.inertia_kgm2", float(j), float(s),
                      "unloaded drum spins, J omega_dot = tau_F(0, v) - tau (period-mean drive torque)",
                      robot.winch.inertia_kgm2)


def _period_torque(run: Run, cf: float, kpos: float) -> np.ndarray:
    """(K-1, n) mean drive torque of the periods between consecutive states (see fit_inertia)."""
    tau_end = _torque(run, cf, kpos)[1:]
    tau_start = ((run.pos[:-1] - run.cmd_pos[1:]) + (run.vel[:-1] - run.cmd_ff[1:]) / kpos) / cf
    return 0.5 * (tau_start + tau_end)


def fit_ee_mass(run: Run, robot: RobotDescription, cf: float, kpos: float, inertia: float, friction) -> Identified:
    """EE mass from the fast moves: sum_i f_i u_i = m (a_G - g) over the moving rows, f_i from
    the period-mean drive torque, the identified drum inertia and friction (Eq. 3.1 inverted)."""
    ee = run.params["ee"]
    g = np.asarray(robot.gravity_mps2, dtype=float)
    rd = robot.winch.drum_radius_m
    cpr = robot.winch.counts_per_rad
    dt = robot.period_s
    poses = np.asarray(run.params["poses"], dtype=float)
    moving = np.asarray(run.params["moving"], dtype=bool)
    tau = _period_torque(run, cf, kpos)                       # periods k-1 -> k, k = 1..K-1
    omega = run.vel / cpr
    alpha = (omega[1:] - omega[:-1]) / dt
    v = 0.5 * (omega[1:] + omega[:-1]) * rd
    # Eq. 3.1 as a law of motion: J omega_dot = f r + tau_F(f, v) - tau, tau_F affine in f
    t0 = friction_torque(friction, 0.0, v)
    s1 = friction_torque(friction, 1.0, v) - t0
    f = (tau + inertia * alpha - t0) / (rd + s1)
    mid = 0.5 * (poses[1:] + poses[:-1])
    acc = np.gradient(np.gradient(poses[:, :3], dt, axis=0), dt, axis=0)
    acc_mid = 0.5 * (acc[1:] + acc[:-1])
    sel = moving[1:] & moving[:-1]
    ik = inverse_kinematics(robot.geometry, mid[sel])
    force = np.einsum("nmk,nm->nk", ik.unit, f[sel])           # cables pull along u (B -> A)
    target = acc_mid[sel] - g
    m_total = float(np.sum(force * target) / np.sum(target * target))
    resid = force - m_total * target
    sigma = float(np.sqrt(np.sum(resid * resid) / max(resid.size - 1, 1) / np.sum(target * target)))
    mass = m_total - robot.ee(ee).payload_kg
    return Identified(f"end_effectors.{ee}.mass_kg", mass, sigma,
                      f"fast back-and-forth moves ({MOVE_PEAKS[1]:g} m/s^2): sum f_i u_i = m (a - g)",
                      robot.ee(ee).mass_kg)


def step_response_model(robot: RobotDescription, pose: np.ndarray, ea: float, cf: float) -> np.ndarray:
    """(m, m) static FE change of every drive per count of command step on each drive: cables
    k_i = EA / l_i in series with the drive springs, the EE in equilibrium (free)."""
    ik = inverse_kinematics(robot.geometry, pose)
    jac = ik.jacobian[0]                                          # dl = J dx
    l_free = ik.lengths_m[0] + robot.geometry.drum_to_pulley_length_m
    xi = robot.winch.counts_per_m
    rd = robot.winch.drum_radius_m
    k = ea / l_free
    d = np.diag(k / (1.0 + k * cf * rd / xi))                    # cable + drive spring in series
    proj = d - d @ jac @ np.linalg.solve(jac.T @ d @ jac, jac.T @ d)
    return -cf * rd * proj / xi                                   # dFE = -c'_f r_D P dcmd / xi


def fit_cable_ea(run: Run, robot: RobotDescription, cf: float) -> Identified:
    from scipy.optimize import minimize_scalar

    pose = np.asarray(run.params["pose"], dtype=float)
    base = None
    cols = {}
    for j, a, b in run.params["segments"]:
        mean_fe = run.fe[a:b].mean(axis=0)
        if j < 0:
            base = mean_fe
        else:
            cols[j] = mean_fe
    if base is None or not cols:
        raise CommissioningError("robot_steps: the run has no baseline or no steps")
    m = robot.num_cables
    meas = np.stack([(cols[j] - base) / -run.params["step_counts"] for j in range(m)], axis=1)   # per count

    def cost(log_ea):
        return float(np.sum((step_response_model(robot, pose, math.exp(log_ea), cf) - meas) ** 2))

    res = minimize_scalar(cost, bounds=(math.log(1e4), math.log(1e6)), method="bounded",
                          options={"xatol": 1e-5})
    ea = math.exp(res.x)
    h = 1e-3
    curv = (cost(res.x + h) - 2 * cost(res.x) + cost(res.x - h)) / h**2
    sigma2 = cost(res.x) / max(meas.size - 1, 1)
    s_log = math.sqrt(2 * sigma2 / curv) if curv > 0 else float("nan")
    return Identified("cable.axial_stiffness_n", float(ea), float(ea * s_log),
                      "frozen-command steps at the home pose, static FE changes of all drives vs cables in "
                      "series with the drive springs (EE free)", robot.cable.axial_stiffness_n)


def fit_all(runs: list[Run], model: RobotDescription, source: str) -> Commissioning:
    out = Commissioning(model=model.name, source=source)
    cf_i, kpos_i = fit_drive(runs, model)
    cf, kpos = cf_i.value, kpos_i.value
    out.values += [cf_i, kpos_i]
    kv = model.winch.counts_per_rad / (cf * kpos)
    out.values.append(Identified("drive.velocity_gain", kv, kv * math.hypot(cf_i.sigma / cf, kpos_i.sigma / kpos),
                                 "K_v = cpr / (c'_f K_pos)", model.drive.velocity_gain))
    fp, fn, fitted, _ = fit_winch_friction(runs, model, cf, kpos)
    out.values += [fp, fn]
    inertia = fit_inertia(runs, model, cf, kpos, fitted)
    out.values.append(inertia)
    for r in runs:
        if r.protocol == "robot_moves":
            out.values.append(fit_ee_mass(r, model, cf, kpos, inertia.value, fitted))
        elif r.protocol == "robot_steps":
            out.values.append(fit_cable_ea(r, model, cf))
    out.not_identified = {
        "cable.damping_time_s": "no protocol excites the cable damping separably from the drive's",
        "geometry.pulley_radius_m": "absorbed by the homing at the home pose; elsewhere below the survey errors",
    }
    return out


# ----------------------------------------------------------------------------------------
# overlay, run files, command line


def _nest(d: dict, dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    for p in parts[:-1]:
        d = d.setdefault(p, {})
    d[parts[-1]] = value


def overlay(result: Commissioning, base: str) -> dict[str, Any]:
    """The robot-description overlay (corhda_kinematics.robot.apply_overlay)."""
    over: dict[str, Any] = {}
    unc: dict[str, Any] = {}
    how: dict[str, Any] = {}
    for v in result.values:
        _nest(over, v.key, v.value)
        _nest(unc, v.key, v.sigma)
        how[v.key] = {"method": v.method, "model_value": v.model_value}
    for key, why in result.not_identified.items():
        how[key] = {"method": f"not identified: {why}"}
    return {"schema_version": 1, "overlay_of": base,
            "description": f"commissioned from {result.source} (corhda commission)",
            "overrides": over, "uncertainty": unc, "identification": how}


def commission_profile(profile: str | PlantProfile, robot: str | RobotDescription = "corhda",
                       ee: str | None = None) -> tuple[Commissioning, list[Run]]:
    """Run every protocol on a simulated plant (drive interface only) and fit."""
    prof = load_profile(profile)
    model = robot if isinstance(robot, RobotDescription) else load_robot(robot)
    ee = ee or model.default_ee
    runs = rig_runs(prof) + robot_runs(prof, model, ee)
    return fit_all(runs, model, f"simulated plant profile {prof.name!r}"), runs


def save_runs(runs: list[Run], directory: Path) -> Path:
    """The runs as a rosbag2 (MCAP, DriveCommand + DriveState per tick) plus the sidecar that
    names them: what real drives would record."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from corhda_bag.bag import typestore
    from corhda_ros import ros_contract as rc

    store = typestore()
    T = store.types
    directory = Path(directory)
    if directory.exists():
        raise CommissioningError(f"--save-runs {directory}: exists already")
    side: list[dict] = []
    tick = 0
    with Writer(directory, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cs = w.add_connection(rc.DRIVE_STATE.name, rc.DRIVE_STATE.type_name, typestore=store)
        cc = w.add_connection(rc.DRIVE_COMMAND.name, rc.DRIVE_COMMAND.type_name, typestore=store)
        for r in runs:
            side.append({"name": r.name, "protocol": r.protocol, "first_tick": tick, "ticks": r.num_ticks,
                         "channels": int(r.fe.shape[1]), "params": r.params})
            for k in range(r.num_ticks):
                ns = 1_000_000_000 + tick * 1_000_000
                n = r.fe.shape[1]
                hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                                                                      nanosec=ns % 10**9),
                                               frame_id="")
                # row k: the command applied in the period that ends with state k (stamped for it)
                cmd = T[rc.DRIVE_COMMAND.type_name](header=hdr, epoch=1, tick=tick, source_tick=tick, enable=True,
                                                    num_cables=n,
                                                    position_counts=np.rint(r.cmd_pos[k]).astype(np.int64),
                                                    velocity_ff_counts_per_s=r.cmd_ff[k].astype(np.float64),
                                                    path_id=0, path_sample=0.0, path_rate=0.0, next_path_id=0)
                st = T[rc.DRIVE_STATE.type_name](header=hdr, epoch=1, tick=tick, num_cables=n,
                                                 position_counts=np.rint(r.pos[k]).astype(np.int64),
                                                 following_error_counts=np.rint(r.fe[k]).astype(np.int32),
                                                 torque_nm=r.tau[k].astype(np.float64),
                                                 velocity_counts_per_s=r.vel[k].astype(np.float64),
                                                 status_word=np.zeros(n, np.uint16), command_source=1,
                                                 command_round_trip_us=0, command_margin_us=0, queue_depth=0,
                                                 starved_ticks=0, late_commands=0, rejected_commands=0)
                w.write(cc, ns, store.serialize_cdr(cmd, rc.DRIVE_COMMAND.type_name))
                w.write(cs, ns, store.serialize_cdr(st, rc.DRIVE_STATE.type_name))
                tick += 1
    (directory / RUNS_FILE).write_text(yaml.safe_dump({"schema_version": 1, "runs": side}, sort_keys=False))
    return directory


def load_runs(bag: Path) -> list[Run]:
    """Identification runs from a bag with its sidecar (see :func:`save_runs`)."""
    from corhda_bag.bag import read_messages
    from corhda_ros import ros_contract as rc

    bag = Path(bag)
    side_path = bag / RUNS_FILE
    try:
        side = yaml.safe_load(side_path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise CommissioningError(f"--bag {bag}: no readable {RUNS_FILE} naming the identification runs ({exc})"
                                 ) from exc
    states: dict[int, Any] = {}
    cmds: dict[int, Any] = {}
    for topic, _, msg in read_messages(bag, [rc.DRIVE_STATE.name, rc.DRIVE_COMMAND.name]):
        (states if topic == rc.DRIVE_STATE.name else cmds)[int(msg.tick)] = msg
    runs = []
    for spec in side.get("runs", []):
        ticks = range(int(spec["first_tick"]), int(spec["first_tick"]) + int(spec["ticks"]))
        missing = [t for t in ticks if t not in states or t not in cmds]
        if missing:
            raise CommissioningError(f"--bag {bag}: run {spec['name']!r} misses ticks, first {missing[0]}")
        rows = [(np.asarray(cmds[t].position_counts, float), np.asarray(cmds[t].velocity_ff_counts_per_s, float),
                 np.asarray(states[t].position_counts, float), np.asarray(states[t].velocity_counts_per_s, float),
                 np.asarray(states[t].following_error_counts, float), np.asarray(states[t].torque_nm, float))
                for t in ticks]
        cols = [np.array(c) for c in zip(*rows, strict=True)]
        runs.append(Run(spec["name"], spec["protocol"], spec["params"], *cols))
    if not runs:
        raise CommissioningError(f"--bag {bag}: {RUNS_FILE} lists no runs")
    return runs


def report_lines(result: Commissioning) -> list[str]:
    lines = [f"commissioned {result.model} from {result.source}"]
    for v in result.values:
        val = np.round(np.asarray(v.value, dtype=float), 6).tolist()
        sig = np.round(np.asarray(v.sigma, dtype=float), 6).tolist()
        model = np.round(np.asarray(v.model_value, dtype=float), 6).tolist()
        lines.append(f"  {v.key}: {val} +- {sig} (model {model})")
    for k, why in result.not_identified.items():
        lines.append(f"  {k}: not identified ({why})")
    return lines


def _cmd(args: argparse.Namespace) -> int:
    if (args.profile is None) == (args.bag is None):
        print("corhda commission: give exactly one of --profile (simulated plant) or --bag (recorded runs)",
              file=sys.stderr)
        return 2
    out = Path(args.out)
    if out.suffix not in (".yaml", ".yml"):
        print(f"corhda commission: --out {out}: expected a .yaml file", file=sys.stderr)
        return 2
    try:
        model = load_robot(args.robot)
        if args.bag is not None:
            runs = load_runs(Path(args.bag))
            result = fit_all(runs, model, f"recorded runs {Path(args.bag).name}")
        else:
            result, runs = commission_profile(args.profile, model, args.ee)
            if args.save_runs:
                save_runs(runs, Path(args.save_runs))
    except (CommissioningError, ValueError, OSError) as exc:
        print(f"corhda commission: {exc}", file=sys.stderr)
        return 2
    out.write_text(yaml.safe_dump(overlay(result, args.robot), sort_keys=False))
    load_robot(out)                                  # the overlay must load as a robot description
    print("\n".join(report_lines(result)))
    print(f"wrote {out} (use it as robot:={out})")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("commission", help="identify the plant through the drive interface; write a robot overlay")
    p.add_argument("--profile", default=None, help="simulated plant profile (name or YAML) to commission")
    p.add_argument("--bag", default=None, help="recorded identification runs (bag + commissioning_runs.yaml)")
    p.add_argument("--out", required=True, help="robot-description overlay to write (calibrated.yaml)")
    p.add_argument("--robot", default="corhda", help="the robot description it calibrates (default corhda)")
    p.add_argument("--ee", default=None, help="end-effector held during the robot runs (default: the description's)")
    p.add_argument("--save-runs", default=None, help="also write the simulated runs as a bag directory")
    p.set_defaults(handler=_cmd)
