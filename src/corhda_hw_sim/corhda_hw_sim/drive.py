"""Winch drum + servo drive of the plant, vectorised over m channels (thesis 3.2-3.3, 4.3.1).

Units and signs (the stack conventions, corhda_kinematics.winch):

* motor angle theta [rad] and drum speed omega [rad/s] increase as the cable PAYS OUT;
  the paid-out cable length is r_D theta (direct drive, fixed drum);
* motor torque tau [N m] is positive in the TENSIONING (reel-in) sense;
* FE = actual - commanded [counts] > 0 under tension; statically FE = c'_f tau (Eq. 3.8).

Drum (Eq. 3.1 read as a law of motion, tau_In = -J_D a / r_D with a = r_D omega_dot):

    J_D omega_dot = f r_D + tau_F(f, r_D omega) - tau                                (3.1)

Drive (control.md 7.1): cyclic synchronous position. Every I/O period T it receives a
position set-point theta_c and a velocity feed-forward omega_ff; inside the period it
interpolates theta_ref(t) = theta_c + omega_ff (t - t_k) and, at its own loop rate, closes

    omega_cmd = sat(K_pos (theta_ref - theta) + omega_ff, omega_max)     (position loop)
    tau_cmd   = sat(K_v (omega - omega_cmd), tau_max)                    (pure-P velocity loop)

so that statically theta - theta_ref = tau / (K_v K_pos), i.e. FE = c'_f tau with
c'_f = counts_per_rad / (K_v K_pos) (Eq. 3.8). The torque follows tau_cmd through a
first-order current-loop lag. FE is reported against the interpolated set-point at the
sampling instant (end of the period), so a constant-speed motion adds no v T / 2 artefact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from corhda_drive.drive_io import (  # the one status-bit table, named here for the plant
    STATUS_BRAKE_ENGAGED,
    STATUS_ENABLED,
    STATUS_FAULT,
    STATUS_SIM_CABLE_BROKEN,
    STATUS_SIM_ENCODER_STUCK,
    STATUS_SIM_STATE_DROPPED,
    STATUS_SPEED_LIMIT,
    STATUS_TORQUE_LIMIT,
    DriveCommand,
    DriveState,
)
from corhda_kinematics.robot import FrictionModel, Winch
from corhda_kinematics.winch import friction_torque

from .profiles import DriveTruth, FrictionTruth, NoiseTruth

# ----------------------------------------------------------------------------------------
# status word (one bit per condition; bits >= 8 are simulator diagnostics a real drive
# does not have: a controller may read them in tests, a real servo bridge leaves them 0)

STATUS_BITS = {
    "enabled": STATUS_ENABLED,
    "fault": STATUS_FAULT,
    "torque_limit": STATUS_TORQUE_LIMIT,
    "speed_limit": STATUS_SPEED_LIMIT,
    "brake_engaged": STATUS_BRAKE_ENGAGED,
    "sim_cable_broken": STATUS_SIM_CABLE_BROKEN,
    "sim_encoder_stuck": STATUS_SIM_ENCODER_STUCK,
    "sim_state_dropped": STATUS_SIM_STATE_DROPPED,
}


def decode_status(word: int) -> list[str]:
    """Names of the bits set in one status word."""
    return [name for name, bit in STATUS_BITS.items() if int(word) & bit]


# ----------------------------------------------------------------------------------------
# plant friction (truth): Eq. 3.3 scaled, plus smoothed stiction, tabulated for speed


class PlantFriction:
    """tau_F,plant(f, v) = scale * tau_F(f, v) [Eq. 3.3/3.4 via corhda_kinematics.winch]
    - stiction * tanh(v / v_s)   (opposes motion: < 0 paying out, > 0 reeling in).

    Eq. 3.3 is affine in f, so tau_F,plant = t0(v) + s1(v) f; both are tabulated once on a
    non-uniform grid (dense around v = 0 where the quartic bridge and the tanh live) and
    interpolated linearly in the per-substep path. :meth:`exact` evaluates the formula
    directly (reference for tests and identification); the table agrees to < 1e-6 N m.
    Beyond +-v_table the table holds its end values.
    """

    def __init__(self, model: FrictionModel, truth: FrictionTruth, v_table_mps: float):
        self.model = model
        self.truth = truth
        vl = model.v_low_mps
        vs = truth.stiction_velocity_mps
        vmax = float(v_table_mps)
        pos = np.unique(np.concatenate([
            np.linspace(0.0, min(8.0 * vs, vmax), 801),
            np.linspace(0.0, min(2.0 * vl, vmax), 801),
            np.linspace(0.0, min(1.0, vmax), 1001),
            np.linspace(0.0, vmax, 2001),
        ]))
        self.grid = np.concatenate([-pos[::-1], pos[1:]])
        t0 = self.exact(0.0, self.grid)
        self.t0 = np.ascontiguousarray(t0)
        self.s1 = np.ascontiguousarray(self.exact(1.0, self.grid) - t0)

    def exact(self, f, v) -> np.ndarray:
        """Direct evaluation (no table)."""
        v = np.asarray(v, dtype=float)
        out = self.truth.scale * friction_torque(self.model, f, v)
        if self.truth.stiction_nm > 0.0:
            out = out - self.truth.stiction_nm * np.tanh(v / self.truth.stiction_velocity_mps)
        return out

    def torque(self, f: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Tabulated tau_F,plant(f, v) for the per-substep path."""
        g = self.grid
        return np.interp(v, g, self.t0) + np.interp(v, g, self.s1) * f


# ----------------------------------------------------------------------------------------
# the drive bank: m drums + m drives, stepped in sub-steps of one I/O period


@dataclass(frozen=True)
class DriveConstants:
    """Numbers of the drive/drum chain in internal units (rad, s, N m)."""

    num: int
    period_s: float
    drive_updates: int                 # drive-loop updates per period
    substeps_per_update: int
    dt_s: float                        # physics sub-step
    drum_radius_m: float
    inertia_kgm2: float
    counts_per_rad: float
    k_pos: float
    k_v: float
    tau_max: float
    omega_max: float
    lag_alpha: float                   # 1 - exp(-dt / T_current) (1: ideal current loop)
    brake_on_disable: bool
    fe_per_torque: float

    @staticmethod
    def build(num: int, winch: Winch, drive: DriveTruth, period_s: float, substeps_per_update: int
              ) -> DriveConstants:
        updates = int(round(drive.loop_rate_hz * period_s))
        dt = period_s / (updates * substeps_per_update)
        tc = drive.current_time_constant_s
        return DriveConstants(
            num=num, period_s=period_s, drive_updates=updates, substeps_per_update=substeps_per_update,
            dt_s=dt, drum_radius_m=winch.drum_radius_m, inertia_kgm2=winch.inertia_kgm2,
            counts_per_rad=winch.counts_per_rad, k_pos=drive.position_gain_per_s, k_v=drive.velocity_gain,
            tau_max=winch.torque_max_nm, omega_max=2.0 * math.pi * winch.speed_max_rpm / 60.0,
            lag_alpha=1.0 if tc <= 0.0 else 1.0 - math.exp(-dt / tc),
            brake_on_disable=drive.brake_on_disable, fe_per_torque=drive.fe_per_torque_counts_per_nm,
        )


class DriveBank:
    """State and per-substep law of m drum+drive chains (numpy, vectorised over channels).

    Call :meth:`begin_period` with the command, then for j in range(substeps):
    :meth:`drive_update` (every ``substeps_per_update``-th sub-step) and :meth:`drum_substep`
    with the cable tensions; then :meth:`end_period` for the reported state.
    """

    def __init__(self, const: DriveConstants, friction: PlantFriction, noise: NoiseTruth,
                 offset_counts: np.ndarray, rng: np.random.Generator):
        self.c = const
        self.friction = friction
        self.noise = noise
        self.offset_counts = np.broadcast_to(np.asarray(offset_counts, dtype=np.int64), (const.num,)).copy()
        self.rng = rng
        n = const.num
        self.theta = np.zeros(n)
        self.omega = np.zeros(n)
        self.tau = np.zeros(n)             # actual motor torque (after the current lag)
        self.tau_cmd = np.zeros(n)         # last drive-loop output (before the lag)
        self.theta_c = np.zeros(n)         # command of the current period [rad]
        self.omega_ff = np.zeros(n)        # [rad/s]
        self.enable = np.zeros(n, dtype=bool)
        self.fault = np.zeros(n, dtype=bool)
        self.stuck = np.zeros(n, dtype=bool)
        self.stuck_counts = np.zeros(n, dtype=np.int64)
        self.torque_on = np.zeros(n, dtype=bool)
        self.locked = np.zeros(n, dtype=bool)
        self.flags = np.zeros(n, dtype=np.int64)   # per-period saturation flags
        self._on_f = np.zeros(n)
        self._free = np.ones(n)

    # --- set-up --------------------------------------------------------------------------

    def set_state(self, theta: np.ndarray, omega: np.ndarray, tau: np.ndarray, enable: bool | np.ndarray
                  ) -> None:
        """Place drums and drives; the drive's set-point is chosen so that it holds ``tau``."""
        self.theta[:] = theta
        self.omega[:] = omega
        self.tau[:] = tau
        self.tau_cmd[:] = tau
        self.enable[:] = enable
        self.theta_c[:] = self.hold_theta_c()
        self.omega_ff[:] = omega
        self._refresh_masks()

    def hold_theta_c(self) -> np.ndarray:
        """Set-point [rad] at which the static drive produces the present torque (omega = 0)."""
        return self.theta - self.tau / (self.c.k_v * self.c.k_pos)

    def _refresh_masks(self) -> None:
        self.torque_on = self.enable & ~self.fault
        self.locked = ~self.torque_on & self.c.brake_on_disable
        self._on_f = self.torque_on.astype(float)
        self._free = (~self.locked).astype(float)

    # --- one period ----------------------------------------------------------------------

    def begin_period(self, cmd: DriveCommand) -> None:
        c = self.c
        self.theta_c = (cmd.position_counts - self.offset_counts) / c.counts_per_rad
        self.omega_ff = cmd.velocity_ff_counts_per_s / c.counts_per_rad
        self.enable[:] = cmd.enable
        self._refresh_masks()
        self.flags[:] = 0
        if np.any(self.locked):
            self.omega[self.locked] = 0.0
            self.tau[self.locked] = 0.0
            self.tau_cmd[self.locked] = 0.0

    def drive_update(self, t_in_period: float) -> None:
        """Position loop + pure-P velocity loop, sampled at ``t_in_period`` (s into the period)."""
        c = self.c
        w_cmd = c.k_pos * (self.theta_c + self.omega_ff * t_in_period - self.theta) + self.omega_ff
        if np.any(np.abs(w_cmd) > c.omega_max):
            self.flags |= np.where(np.abs(w_cmd) > c.omega_max, STATUS_SPEED_LIMIT, 0)
            w_cmd = np.clip(w_cmd, -c.omega_max, c.omega_max)
        tau = c.k_v * (self.omega - w_cmd)
        if np.any(np.abs(tau) > c.tau_max):
            self.flags |= np.where(np.abs(tau) > c.tau_max, STATUS_TORQUE_LIMIT, 0)
            tau = np.clip(tau, -c.tau_max, c.tau_max)
        self.tau_cmd = tau * self._on_f

    def drum_substep(self, f_n: np.ndarray) -> None:
        """Eq. 3.1 as J_D omega_dot = f r_D + tau_F(f, v) - tau; semi-implicit Euler; current lag."""
        c = self.c
        tau_f = self.friction.torque(f_n, c.drum_radius_m * self.omega)
        self.omega += (c.dt_s / c.inertia_kgm2) * (f_n * c.drum_radius_m + tau_f - self.tau)
        self.omega *= self._free
        self.theta += c.dt_s * self.omega
        self.tau += c.lag_alpha * (self.tau_cmd - self.tau)

    def end_period(self, tick: int, dropped: bool = False, t_ref: float | None = None) -> DriveState:
        """Sample the feedback; FE against the set-point interpolated to ``t_ref`` (default: T)."""
        c = self.c
        n = c.num
        nz = self.noise
        theta_ref_end = self.theta_c + self.omega_ff * (c.period_s if t_ref is None else t_ref)
        pos_f = self.theta * c.counts_per_rad
        fe_f = (self.theta - theta_ref_end) * c.counts_per_rad
        if nz.fe_counts > 0.0:
            e = self.rng.normal(0.0, nz.fe_counts, n)
            pos_f = pos_f + e
            fe_f = fe_f + e
        torque = self.tau.copy()
        if nz.torque_nm > 0.0:
            torque += self.rng.normal(0.0, nz.torque_nm, n)
        pos = np.rint(pos_f).astype(np.int64) + self.offset_counts
        if np.any(self.stuck):
            pos = np.where(self.stuck, self.stuck_counts, pos)
        status = self.flags.copy()
        status |= np.where(self.torque_on, STATUS_ENABLED, 0)
        status |= np.where(self.fault, STATUS_FAULT, 0)
        status |= np.where(self.locked, STATUS_BRAKE_ENGAGED, 0)
        status |= np.where(self.stuck, STATUS_SIM_ENCODER_STUCK, 0)
        if dropped:
            status |= STATUS_SIM_STATE_DROPPED
        return DriveState(
            tick=tick,
            position_counts=pos,
            following_error_counts=np.rint(fe_f).astype(np.int64),
            torque_nm=torque,
            velocity_counts_per_s=self.omega * c.counts_per_rad,
            status_word=status,
            dropped=dropped,
        )

    # --- faults --------------------------------------------------------------------------

    def set_fault(self, i: int, active: bool) -> None:
        self.fault[i] = active
        self._refresh_masks()
        if self.locked[i]:
            self.omega[i] = 0.0
        if not self.torque_on[i]:
            self.tau[i] = 0.0
            self.tau_cmd[i] = 0.0

    def set_stuck(self, i: int, active: bool) -> None:
        if active and not self.stuck[i]:
            self.stuck_counts[i] = int(np.rint(self.theta[i] * self.c.counts_per_rad)) + self.offset_counts[i]
        self.stuck[i] = active

    def hold_command(self) -> DriveCommand:
        """A command that keeps the present torque with the drums at rest (enable as now)."""
        pos = np.rint(self.hold_theta_c() * self.c.counts_per_rad).astype(np.int64) + self.offset_counts
        return DriveCommand(pos, np.zeros(self.c.num), self.enable.copy())
