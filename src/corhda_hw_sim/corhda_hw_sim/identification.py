"""Identification replays of the thesis protocols on the simulated winch (rig.py).

* :func:`identify_fe` - static FE test (L714-L747): hanging masses at rest, mean FE and
  mean measured torque per load, least-squares slope FE = c'_f tau (Eq. 3.8).
* :func:`identify_friction` - friction test (L669-L686): each mass of Table 3.4 moved up
  and down at each speed of Table 3.5 (plus, optionally, the no-load spins of L682 up to
  v_H); during the constant-speed phase tau_In = 0 and f = m g, so tau_F = mean(tau) - m g r_D;
  Eq. 3.3 (with the Eq. 3.4 bridge) is fitted with scipy least_squares, tolerance 1e-6
  as the thesis's lsqnonlin (L629, L686). The velocity used is the commanded one (L592).

Both run with the plant profile's sensor noise on; they compare the result with the
plant's truth (which the identification does not use).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from corhda_drive.drive_io import DriveCommand
from corhda_kinematics.robot import FrictionModel
from corhda_kinematics.winch import friction_torque

from .profiles import PlantProfile, load_profile
from .rig import WinchRig

TABLE_3_4_MASSES_KG = (1.04, 2.66, 4.58, 7.58, 10.50, 12.5, 15.90)     # L676-678
TABLE_3_5_SPEEDS_MPS = (0.05, 0.10, 0.20, 0.30, 0.40, 0.50, 1.00, 2.00)  # L679-681
NO_LOAD_SPEEDS_MPS = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 15.0)   # L682: 0.05 to 15 m/s
MIN_RAMP_S = 0.6


@dataclass(frozen=True)
class FeIdentification:
    """Result of the static FE test."""

    profile: str
    fe_per_torque_counts_per_nm: float     # fitted c'_f (slope through the origin)
    intercept_counts: float                # of a separate affine fit (should be ~0)
    r_squared: float
    truth_counts_per_nm: float
    relative_error: float
    loads_n: np.ndarray
    fe_mean_counts: np.ndarray
    torque_mean_nm: np.ndarray

    def as_dict(self) -> dict:
        return {
            "test": "static_fe", "profile": self.profile,
            "c_f_counts_per_nm": self.fe_per_torque_counts_per_nm,
            "intercept_counts": self.intercept_counts, "r_squared": self.r_squared,
            "truth_c_f_counts_per_nm": self.truth_counts_per_nm, "relative_error": self.relative_error,
            "loads_n": self.loads_n.tolist(), "fe_mean_counts": self.fe_mean_counts.tolist(),
            "torque_mean_nm": self.torque_mean_nm.tolist(),
        }


@dataclass(frozen=True)
class FrictionIdentification:
    """Result of the friction test: fitted Eq. 3.3 coefficients and their check vs the truth."""

    profile: str
    positive: np.ndarray                   # c1p..c4p (v > 0, paying out)
    negative: np.ndarray                   # c1n..c4n
    model: FrictionModel
    r_squared: float
    forces_n: np.ndarray                   # data points
    speeds_mps: np.ndarray
    tau_f_measured_nm: np.ndarray
    grid_max_error_nm: float               # max |fit - truth| over Table 3.4 x 3.5 (both directions)
    grid_max_truth_nm: float               # max |truth| over that grid
    relative_error: float                  # their ratio
    success: bool

    def as_dict(self) -> dict:
        return {
            "test": "friction", "profile": self.profile,
            "positive": self.positive.tolist(), "negative": self.negative.tolist(),
            "v_low_mps": self.model.v_low_mps, "v_high_mps": self.model.v_high_mps,
            "r_squared": self.r_squared, "points": int(self.forces_n.size),
            "grid_max_error_nm": self.grid_max_error_nm, "grid_max_truth_nm": self.grid_max_truth_nm,
            "relative_error": self.relative_error, "fit_converged": self.success,
        }


# ----------------------------------------------------------------------------------------
# motion profiles


def _ramp_position(t: np.ndarray, v: np.ndarray, t_ramp: np.ndarray, t_hold: np.ndarray) -> tuple[np.ndarray,
                                                                                                   np.ndarray]:
    """Displacement and speed of a sin^2-ramp / constant-speed / sin^2-ramp motion, (K, N)."""
    t = t[:, None]
    tr, th = t_ramp[None, :], t_hold[None, :]
    vv = v[None, :]
    t1 = np.minimum(t, tr)
    s_up = t1 / 2.0 - tr / (2.0 * math.pi) * np.sin(math.pi * t1 / tr)           # int sin^2
    hold = np.clip(t - tr, 0.0, th)
    t3 = np.clip(t - tr - th, 0.0, tr)
    s_dn = t3 / 2.0 + tr / (2.0 * math.pi) * np.sin(math.pi * t3 / tr)            # int cos^2
    x = vv * (s_up + hold + s_dn)
    spd = np.where(t < tr, np.sin(math.pi * t1 / (2 * tr)) ** 2,
                   np.where(t < tr + th, 1.0, np.where(t < 2 * tr + th, np.cos(math.pi * t3 / (2 * tr)) ** 2, 0.0)))
    return x, vv * spd


def constant_speed_torques(profile: str | PlantProfile, masses_kg, speeds_mps, *, accel_mps2: float = 4.0,
                           accel_no_load_mps2: float = 50.0, settle_s: float = 0.5, window_s: float = 1.0,
                           seed_offset: int = 0) -> ConstantSpeedResult:
    """Mean reported torque and FE during the constant-speed phase, one channel per (mass, speed).

    masses_kg and speeds_mps are equal-length 1-D arrays (signed speed: > 0 pays out, the
    mass goes down). Each channel accelerates with a sin^2 velocity ramp (peak acceleration
    ``accel_mps2``, below g so that a descending mass never slackens its cable; unloaded
    drums use ``accel_no_load_mps2``), waits ``settle_s`` for the mass oscillation excited by
    the ramp to decay, and averages the torque over ``window_s``. The simulated rig has no
    stroke limit: the thesis's frame height limited its hold times, which it names as the
    reason for its low R^2 (L684, L695); the travel used is reported by :func:`motion_strokes`.
    """
    masses = np.asarray(masses_kg, dtype=float)
    v = np.asarray(speeds_mps, dtype=float)
    if masses.shape != v.shape or masses.ndim != 1:
        raise ValueError("masses_kg and speeds_mps: equal-length 1-D arrays expected")
    if np.any(v == 0.0):
        raise ValueError("speeds_mps: zero speed has no constant-speed phase")
    prof = load_profile(profile)
    g = float(np.linalg.norm(prof.robot.gravity_mps2))
    if not 0.0 < accel_mps2 < g:
        raise ValueError(f"accel_mps2: must lie in (0, g = {g}) so that a descending mass keeps its cable taut")
    rig = WinchRig(prof, masses, seed_offset=seed_offset)
    t_ramp, t_hold = _ramp_times(masses, v, accel_mps2, accel_no_load_mps2, settle_s + window_s)
    z0 = np.where(v > 0.0, 0.2, 0.2 + motion_strokes(masses, v, accel_mps2, accel_no_load_mps2,
                                                     settle_s + window_s))
    rig.reset(z0)
    period = prof.period_s
    n_ticks = int(math.ceil(float(np.max(2 * t_ramp + t_hold)) / period)) + 1
    t = np.arange(1, n_ticks + 1) * period
    x, spd = _ramp_position(np.concatenate([[0.0], t]), v, t_ramp, t_hold)
    base = rig.hold_command()
    cpr = rig.dconst.counts_per_rad
    rd = rig.dconst.drum_radius_m
    pos = base.position_counts[None, :] + np.rint(x / rd * cpr).astype(np.int64)
    vel = spd / rd * cpr
    enable = np.ones(rig.n, dtype=bool)
    w_lo = t_ramp + settle_s
    w_hi = t_ramp + t_hold
    acc = np.zeros(rig.n)
    acc_fe = np.zeros(rig.n)
    cnt = np.zeros(rig.n)
    for k in range(n_ticks):
        # command for period k -> k+1: the set-point at its start, ff = speed at its start
        st = rig.step(DriveCommand(pos[k], vel[k], enable))
        inwin = (t[k] > w_lo) & (t[k] <= w_hi)
        acc += np.where(inwin, st.torque_nm, 0.0)
        acc_fe += np.where(inwin, st.following_error_counts, 0.0)
        cnt += inwin
    return ConstantSpeedResult(acc / cnt, acc_fe / cnt,
                               motion_strokes(masses, v, accel_mps2, accel_no_load_mps2, settle_s + window_s))


@dataclass(frozen=True)
class ConstantSpeedResult:
    torque_mean_nm: np.ndarray       # (N,) mean reported torque in the window
    fe_mean_counts: np.ndarray       # (N,) mean reported FE in the window
    stroke_m: np.ndarray             # (N,) cable travel of each channel


def _ramp_times(masses, v, accel, accel_no_load, hold_s):
    a = np.where(np.asarray(masses) > 0.0, accel, accel_no_load)
    # sin^2 ramp: peak acceleration a, but never shorter than MIN_RAMP_S so that a slow ramp
    # does not excite the weakly damped hanging-mass mode (period ~0.2 s for 16 kg)
    t_ramp = np.maximum(MIN_RAMP_S, 0.5 * math.pi * np.abs(v) / a)
    return t_ramp, np.full(np.shape(v), float(hold_s))


def motion_strokes(masses_kg, speeds_mps, accel_mps2: float = 4.0, accel_no_load_mps2: float = 50.0,
                   hold_s: float = 1.5) -> np.ndarray:
    """Cable travel [m] of each constant-speed test channel (ramps + hold)."""
    v = np.asarray(speeds_mps, dtype=float)
    t_ramp, t_hold = _ramp_times(masses_kg, v, accel_mps2, accel_no_load_mps2, hold_s)
    return np.abs(v) * (t_ramp + t_hold)


# ----------------------------------------------------------------------------------------
# static FE test


def identify_fe(profile: str | PlantProfile = "thesis_like", masses_kg=(0.0,) + TABLE_3_4_MASSES_KG, *,
                settle_s: float = 0.3, window_s: float = 0.5) -> FeIdentification:
    """Static FE test: FE and torque averaged at rest under each hanging load; fit FE = c'_f tau."""
    prof = load_profile(profile)
    masses = np.asarray(masses_kg, dtype=float)
    rig = WinchRig(prof, masses)
    rig.reset(0.8)
    cmd = rig.hold_command()
    n_settle = int(round(settle_s / prof.period_s))
    n_win = int(round(window_s / prof.period_s))
    fe = np.zeros(rig.n)
    tau = np.zeros(rig.n)
    for k in range(n_settle + n_win):
        st = rig.step(cmd)
        if k >= n_settle:
            fe += st.following_error_counts
            tau += st.torque_nm
    fe /= n_win
    tau /= n_win
    slope = float(tau @ fe / (tau @ tau))
    aff = np.polyfit(tau, fe, 1)
    pred = slope * tau
    ss_res = float(np.sum((fe - pred) ** 2))
    ss_tot = float(np.sum((fe - fe.mean()) ** 2))
    truth = prof.drive.fe_per_torque_counts_per_nm
    return FeIdentification(
        profile=prof.name,
        fe_per_torque_counts_per_nm=slope,
        intercept_counts=float(aff[1]),
        r_squared=1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0,
        truth_counts_per_nm=truth,
        relative_error=abs(slope - truth) / truth,
        loads_n=masses * rig.g,
        fe_mean_counts=fe,
        torque_mean_nm=tau,
    )


# ----------------------------------------------------------------------------------------
# friction test


def fit_friction(forces_n, speeds_mps, tau_f_nm, v_low_mps: float, v_high_mps: float):
    """Fit Eq. 3.3 (c_ip, c_in; Eq. 3.4 bridge) to (f, v, tau_F) by scipy least_squares.

    Returns (FrictionModel, least_squares result).
    """
    f = np.asarray(forces_n, dtype=float)
    v = np.asarray(speeds_mps, dtype=float)
    y = np.asarray(tau_f_nm, dtype=float)

    def model(x):
        return FrictionModel(v_low_mps, v_high_mps, x[:4], x[4:])

    def resid(x):
        return friction_torque(model(x), f, v) - y

    res = least_squares(resid, np.zeros(8), xtol=1e-6, ftol=1e-6, gtol=1e-10, x_scale="jac")
    return model(res.x), res


def identify_friction(profile: str | PlantProfile = "thesis_like", masses_kg=TABLE_3_4_MASSES_KG,
                      speeds_mps=TABLE_3_5_SPEEDS_MPS, *, no_load_speeds_mps=NO_LOAD_SPEEDS_MPS,
                      accel_mps2: float = 4.0) -> FrictionIdentification:
    """Friction test of L669-L686 on the simulated winch; fit Eq. 3.3; compare with the truth."""
    prof = load_profile(profile)
    masses = np.asarray(masses_kg, dtype=float)
    speeds = np.asarray(speeds_mps, dtype=float)
    mm, vv = np.meshgrid(masses, speeds, indexing="ij")
    ch_m = np.concatenate([mm.ravel(), mm.ravel()])
    ch_v = np.concatenate([vv.ravel(), -vv.ravel()])               # down (pay out) and up (reel in)
    nl = np.asarray(no_load_speeds_mps if no_load_speeds_mps is not None else (), dtype=float)
    ch_m = np.concatenate([ch_m, np.zeros(2 * nl.size)])
    ch_v = np.concatenate([ch_v, nl, -nl])
    tau = constant_speed_torques(prof, ch_m, ch_v, accel_mps2=accel_mps2).torque_mean_nm
    g = float(np.linalg.norm(prof.robot.gravity_mps2))
    rd = prof.robot.winch.drum_radius_m
    forces = ch_m * g
    tau_f = tau - forces * rd                                       # L577: tau_F = tau - f r_D
    fr = prof.robot.friction
    fitted, res = fit_friction(forces, ch_v, tau_f, fr.v_low_mps, fr.v_high_mps)
    pred = friction_torque(fitted, forces, ch_v)
    r2 = 1.0 - float(np.sum((tau_f - pred) ** 2) / np.sum((tau_f - tau_f.mean()) ** 2))
    # truth on the Table 3.4 x 3.5 grid, both directions
    from .drive import PlantFriction

    truth = PlantFriction(fr, prof.friction, 1.0)
    gf = np.concatenate([mm.ravel(), mm.ravel()]) * g
    gv = np.concatenate([vv.ravel(), -vv.ravel()])
    t_true = truth.exact(gf, gv)
    t_fit = friction_torque(fitted, gf, gv)
    err = float(np.max(np.abs(t_fit - t_true)))
    mx = float(np.max(np.abs(t_true)))
    return FrictionIdentification(
        profile=prof.name,
        positive=np.asarray(fitted.positive),
        negative=np.asarray(fitted.negative),
        model=fitted,
        r_squared=r2,
        forces_n=forces,
        speeds_mps=ch_v,
        tau_f_measured_nm=tau_f,
        grid_max_error_nm=err,
        grid_max_truth_nm=mx,
        relative_error=err / mx,
        success=bool(res.success),
    )
