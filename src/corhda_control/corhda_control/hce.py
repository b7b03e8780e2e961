"""HC-e: the hybrid position/force controller of thesis Figs. 3.15/3.16 (CORHDA), vectorised.

Per cable i and per 1 ms cycle (signs: l, v = l_dot, a = l_ddot and theta grow as the cable
pays out; FE = actual - commanded > 0 under tension; see corhda_kinematics.winch):

- set-point (L821 + Eq. 2.55): theta_i = xi (l_i - f_i l_i / k) + offset_i, the motor angle
  whose unstretched cable gives tension f_i at the geometric free length l_i (the whole free
  cable from the drum, i.e. IK length + drum_to_pulley_length_m, as in the plant);
- desired torque (Eq. 3.1): tau_i = f_i r_D + tau_F(f_i, v_i) + tau_In(a_i), tau_In = -J_D a_i / r_D,
  friction (Eq. 3.3) on the PLANNED f and v (L768, L775); a_i is the planned cable acceleration
  (thesis) or, with ``inertia_feedforward`` "drum", the planned DRUM acceleration r_D theta_ddot
  = l_ddot - s_ddot, s = f l / k the elastic stretch: while a tension changes fast the drum
  must also wind the stretch, which at the benchmark's 3 ms jerk phases needs several N m;
- desired following error (Eq. 3.8): FE_set_i = c'_f tau_i;
- force-controlled (FC) cables: PID_HL (Eq. 3.10) on e_i = FE_set_i - FE_act_i, output Delta_theta_i;
  the integrator reels the cable in (Delta_theta decreases) when FE_act < FE_set (control.md 7.2);
- position-controlled (PC) cables: theta_i - FE_set_i (Fig. 3.16);
- blend while switching (control.md 3.7 proposal, issue S5):
      cmd_i = theta_i - (1 - h_i) FE_set_i + h_i Delta_theta_i,
  with Delta_theta_i := -FE_set_i when cable i starts activating (h = 0), so nothing jumps;
- velocity feed-forward on every command (``velocity_feedforward``): xi v_i ("cable_rate"),
  d(theta_model)/dt = xi (v_i - s_dot_i) ("model_rate"), or d(cmd)/dt of the commands sent, as
  a CSP drive's own pre-control computes it ("command_rate", :class:`HybridWinchController`).

The per-tick path only indexes precomputed plan rows (:class:`ModelFeedforward` is evaluated
once per plan, batched over samples x cables) and runs :class:`HybridWinchController.step`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from corhda_kinematics.robot import RobotDescription
from corhda_kinematics.winch import (
    following_error_counts,
    length_to_counts,
    motor_torque,
    tension_from_torque,
    torque_from_following_error,
)

from .blend import KiSchedule, Sin2Ramp
from .params import ControllerParams
from .smoothing import gaussian_smooth


def free_cable_length(robot: RobotDescription, ik_lengths_m: np.ndarray) -> np.ndarray:
    """Whole free cable l_i from the drum tangent to B_i: IK length (pulley tangent point to
    B_i, Eq. 2.15) + the drum-to-pulley span of the description (thesis section 4.3.2)."""
    return np.asarray(ik_lengths_m, dtype=float) + robot.geometry.drum_to_pulley_length_m


def unstretched_length(free_length_m: np.ndarray, tension_n: np.ndarray,
                       axial_stiffness_n: float) -> np.ndarray:
    """Eq. 2.55 inverted, linearised: l0 = l - f l / k (unstretched length giving tension f at l)."""
    l_free = np.asarray(free_length_m, dtype=float)
    return l_free - np.asarray(tension_n, dtype=float) * l_free / axial_stiffness_n


@dataclass(frozen=True)
class FeedforwardTerms:
    """Model terms of the controller, (..., m) arrays (one row per plan sample)."""

    theta_counts: np.ndarray      # xi l0 (no homing offset); xi l for rigid IKC
    fe_set_counts: np.ndarray     # Eq. 3.8: c'_f tau
    ff_counts_per_s: np.ndarray   # velocity feed-forward (see ModelFeedforward)
    torque_nm: np.ndarray         # Eq. 3.1
    # tension estimate from a measured FE (Eq. 3.8 + Eq. 3.1 inverted, affine in FE):
    # f_est = est_offset_n + est_per_count_n * FE (see estimate_tension; FE as measured, or
    # corrected by the velocity-loop term, see ControllerCore)
    est_offset_n: np.ndarray
    est_per_count_n: np.ndarray
    # the same poses at rest (the hold FD of each pose, v = a = 0): model angle and FE_set of the
    # drive path's static set-points (prepare_plan; None: the plan's own tensions at rest)
    theta_rest_counts: np.ndarray | None = None
    fe_rest_counts: np.ndarray | None = None


class ModelFeedforward:
    """Evaluates the model side of HC-e (and of the baselines) batched over samples.

    ``use_friction`` False gives tau_F = 0 (HC-e without friction); ``elastic_correction``
    False gives theta = xi l (rigid IKC). FE_set is always computed (it is also the monitor's
    reference); whether the command subtracts it is the controller's ``fe_compensation``.
    """

    def __init__(self, robot: RobotDescription, params: ControllerParams) -> None:
        if robot.num_cables != params.num_cables:
            raise ValueError(f"robot has {robot.num_cables} cables, params {params.num_cables}")
        self.robot = robot
        self.params = params
        self.winch = robot.winch
        self.friction = robot.friction if params.use_friction else None
        self.drive = robot.drive
        self.m = robot.num_cables

    def static_fe_set_counts(self, tensions_n: np.ndarray) -> np.ndarray:
        """FE_set of the tensions at rest (v = a = 0): Eq. 3.8 of Eq. 3.1 without its dynamic terms."""
        f = np.asarray(tensions_n, dtype=float)
        z = np.zeros_like(f)
        return following_error_counts(self.drive, motor_torque(self.winch, self.friction, f, z, z))

    def compute(self, ik_lengths_m: np.ndarray, rates_mps: np.ndarray, accels_mps2: np.ndarray,
                tensions_n: np.ndarray, along_plan: bool = True,
                lead_stretch_m: tuple[np.ndarray, np.ndarray] | None = None) -> FeedforwardTerms:
        """All terms for (N, m) (or (m,)) planned lengths, rates, accelerations and tensions.
        ``along_plan`` False treats (N, m) rows as independent poses at rest (no derivative or
        smoothing along the rows), e.g. the steps of the tensioning ramp. ``lead_stretch_m``
        (a plan queued back to back, :func:`executor.lead_stretch`): (raw stretch (K, m) of the
        previous plan's last rows, its last row the join sample; the stretch it commands there (m,)):
        the smoothing sees across the join and the stretch starts from the commanded one."""
        arrays = [np.asarray(a, dtype=float) for a in (ik_lengths_m, rates_mps, accels_mps2, tensions_n)]
        shape = arrays[0].shape
        names = ("ik_lengths_m", "rates_mps", "accels_mps2", "tensions_n")
        for name, a in zip(names, arrays, strict=True):
            if a.shape != shape or a.shape[-1] != self.m:
                raise ValueError(f"{name}: shape {a.shape}, expected (..., {self.m}) "
                                 f"like ik_lengths_m {shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: contains non-finite values")
        lengths, rates, accels, tensions = arrays
        l_free = free_cable_length(self.robot, lengths)
        p = self.params
        if p.elastic_correction:
            l0 = unstretched_length(l_free, tensions, p.axial_stiffness_n)
        else:
            l0 = l_free
        along_plan = along_plan and l0.ndim == 2 and l0.shape[0] >= 3
        stretch_rate = stretch_accel = np.zeros_like(l_free)
        if along_plan and p.elastic_correction:
            stretch = l_free - l0
            if p.stretch_smoothing_s > 0.0:
                # zero phase (the whole plan is known): the drum can wind a stretch whose rate
                # changes within a few ms, not one whose rate jumps at every corner of the FD
                sigma = p.stretch_smoothing_s / p.period_s
                if lead_stretch_m is not None:
                    raw_prev, end_prev = (np.asarray(a, dtype=float) for a in lead_stretch_m)
                    joined = gaussian_smooth(np.concatenate([raw_prev[:-1], stretch]), sigma,
                                             axis=0)[raw_prev.shape[0] - 1:]
                    # the previous plan's end cannot change: start from it, fade to the joined smoothing
                    fade = np.exp(-0.5 * (np.arange(joined.shape[0]) / (2.0 * sigma)) ** 2)[:, None]
                    stretch = joined + (end_prev - joined[0]) * fade
                else:
                    stretch = gaussian_smooth(stretch, sigma, axis=0)
                l0 = l_free - stretch
            stretch_rate, stretch_accel = sample_derivatives(stretch, p.period_s)
        theta = length_to_counts(self.winch, l0)
        drum_accels = accels - stretch_accel if p.inertia_feedforward == "drum" else accels
        tau = motor_torque(self.winch, self.friction, tensions, rates, drum_accels)
        fe_set = following_error_counts(self.drive, tau)
        if p.velocity_feedforward == "model_rate":
            # the rate of the commanded model angle: cable rate minus the rate of the stretch
            ff = length_to_counts(self.winch, rates - stretch_rate)
        else:   # cable_rate; command_rate is formed from the commands by the law
            ff = length_to_counts(self.winch, rates)
        # estimate_tension is affine in FE: precompute its value at FE = 0 and its slope
        est0 = estimate_tension(self.robot, 0.0, rates, drum_accels)
        est1 = estimate_tension(self.robot, 1.0, rates, drum_accels)
        return FeedforwardTerms(theta, fe_set, ff, tau, est0, est1 - est0)


def sample_derivatives(x: np.ndarray, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivative of (N, m) samples along axis 0: central differences, compact
    3-point second difference; the end rows take their neighbour's value (plans start and end
    at rest, where both are ~0)."""
    d1 = np.gradient(x, period_s, axis=0)
    d2 = np.empty_like(x)
    d2[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / (period_s * period_s)
    d2[0], d2[-1] = d2[1], d2[-2]
    return d1, d2


def homing_offsets(robot: RobotDescription, params: ControllerParams, ik_lengths_m: np.ndarray,
                   position_counts: np.ndarray, tensions_n: np.ndarray) -> np.ndarray:
    """Homing: offset_i = theta_act,i - xi l0_i at a known pose with known tensions.

    ``ik_lengths_m`` are the IK lengths of the known pose, ``position_counts`` the drives'
    actual positions there and ``tensions_n`` the tensions the cables carry (0 when slack and
    just taut). Uses the same model switch (elastic or rigid) as the controller.
    """
    ff = ModelFeedforward(robot, params)
    zeros = np.zeros(robot.num_cables)
    terms = ff.compute(np.asarray(ik_lengths_m, dtype=float), zeros, zeros,
                       np.broadcast_to(np.asarray(tensions_n, dtype=float), (robot.num_cables,)))
    return np.asarray(position_counts, dtype=float) - terms.theta_counts


def estimate_tension(robot: RobotDescription, fe_act_counts: np.ndarray, rates_mps: np.ndarray,
                     accels_mps2: np.ndarray) -> np.ndarray:
    """Cable tension estimated from the measured FE (Eq. 3.8 then Eq. 3.1 inverted exactly,
    corhda_kinematics.winch.tension_from_torque) with the planned v and a. Always uses the
    description's friction model (also for the tau_F = 0 controller variant)."""
    tau = torque_from_following_error(robot.drive, fe_act_counts)
    return tension_from_torque(robot.winch, robot.friction, tau, rates_mps, accels_mps2)


class PidHL:
    """Vectorised PID_HL of Eq. 3.10, output Delta_theta [counts].

    G(s) = K_HL (1 + 1/(T_i s) + T_v s / (1 + T_d s)) with the integral gain given directly as
    K_i = K_HL / T_i (Table 3.8 has K_HL = 0 and K_i = 100..500). Discretisation (1 ms,
    [ASSUMPTION] control.md 7.2): forward-Euler integrator, backward-Euler derivative filter.
    Sign: Delta_theta = I - K_HL e - D with I_k = I_{k-1} - K_i T e_k, so a positive error
    (too little tension/FE) reels the cable in. Anti-windup: I is clamped to
    centre +- limit (centre = -FE_set: the PC command), i.e. |Delta_theta + FE_set| <= limit.
    """

    def __init__(self, size: int, period_s: float, k_hl: float, t_v_s: float, t_d_s: float,
                 limit_counts: float) -> None:
        self.period = float(period_s)
        self.k_hl = float(k_hl)
        self.k_d = float(k_hl) * float(t_v_s)     # derivative gain K_HL T_v
        self.t_d = float(t_d_s)
        self.limit = float(limit_counts)
        self.integral = np.zeros(size)
        self.deriv = np.zeros(size)
        self.e_prev = np.zeros(size)
        self.output = np.zeros(size)
        self.saturated = np.zeros(size, dtype=bool)

    def start(self, mask: np.ndarray, integral_init: np.ndarray, e_now: np.ndarray) -> None:
        """Bumpless (re)start of the channels in ``mask``: I := integral_init, D := 0."""
        self.integral[mask] = integral_init[mask]
        self.deriv[mask] = 0.0
        self.e_prev[mask] = e_now[mask]

    def step(self, e: np.ndarray, k_i: float | np.ndarray, active: np.ndarray, centre: np.ndarray,
             freeze: bool = False) -> np.ndarray:
        """One cycle on the ``active`` channels (others keep their state); returns Delta_theta."""
        if not freeze:
            i_new = self.integral - (k_i * self.period) * e
            lo = centre - self.limit
            hi = centre + self.limit
            clipped = np.clip(i_new, lo, hi)
            self.saturated = active & (clipped != i_new)
            self.integral = np.where(active, clipped, self.integral)
            if self.k_d != 0.0:
                d_new = (self.t_d * self.deriv + self.k_d * (e - self.e_prev)) / (self.t_d + self.period)
                self.deriv = np.where(active, d_new, self.deriv)
            self.e_prev = np.where(active, e, self.e_prev)
        if self.k_hl != 0.0 or self.k_d != 0.0:
            self.output = self.integral - self.k_hl * e - self.deriv
        else:
            self.output = self.integral
        return self.output


class HybridWinchController:
    """The per-winch HC-e law (and its baselines), one object holding arrays for all m winches.

    ``feedback`` is a callable ``(state, terms_row, tensions_row) -> error (m,)`` in the units of
    the gains (counts for HC-e, N for HC-f, N m for HC-tau; see :mod:`.baselines`), or None
    for the IKC (no force control: every cable stays position-controlled).
    """

    def __init__(self, params: ControllerParams, feedback=None) -> None:
        self.params = params
        m = params.num_cables
        self.m = m
        self.feedback = feedback
        self.fe_compensation = params.fe_compensation
        self.ramp = Sin2Ramp(m, params.blend_delta_rad)
        self.ki = KiSchedule(params.k_i_min, params.k_i_max, params.k_i_ramp_s, params.period_s)
        self.pid = PidHL(m, params.period_s, params.k_hl, params.t_v_s, params.t_d_s,
                         params.integrator_limit_counts)
        self.error = np.zeros(m)
        self.command = np.zeros(m)
        self.delta_theta = np.zeros(m)

    def reset(self) -> None:
        self.ramp.reset(False)
        self.ki.reset(False)
        self.pid.integral[:] = 0.0
        self.pid.deriv[:] = 0.0
        self.error[:] = 0.0

    @property
    def h(self) -> np.ndarray:
        return self.ramp.h

    def step(self, theta_counts: np.ndarray, fe_set_counts: np.ndarray, error: np.ndarray | None,
             fc_targets: np.ndarray, moving: bool, freeze: bool = False) -> np.ndarray:
        """One cycle: returns the position command (m,) [counts], without the homing offset.

        ``theta_counts``/``fe_set_counts`` are the current plan row; ``error`` the feedback
        error (None when no fresh drive state: the integrators then hold, ``freeze``).
        """
        if self.feedback is None:
            self.ki.step(moving)
            if self.fe_compensation:
                self.command = theta_counts - fe_set_counts
            else:
                self.command = theta_counts.copy()
            return self.command
        ramp = self.ramp
        ramp.set_targets(fc_targets)
        if error is None:
            error = self.error
            freeze = True
        else:
            self.error = error
        k_i = self.ki.step(moving)
        # Delta_theta starts at (and is clamped around) the PC correction, so nothing jumps
        centre = -fe_set_counts if self.fe_compensation else np.zeros(self.m)
        # with fc_fe_feedforward Delta_theta = -FE_set(k) + I: the part of the PC correction that
        # follows FE_set is fed forward and the integrator works around 0 on the residual only
        follow = centre if (self.params.fc_fe_feedforward and self.fe_compensation) else np.zeros(self.m)
        starting = ramp.starting()
        if starting.any():
            self.pid.start(starting, centre - follow, error)
        h = ramp.step()
        active = h > 0.0
        dtheta = follow + self.pid.step(error, k_i, active, centre - follow, freeze=freeze)
        self.delta_theta = dtheta
        if self.fe_compensation:
            self.command = theta_counts - (1.0 - h) * fe_set_counts + h * dtheta
        else:
            self.command = theta_counts + h * dtheta
        return self.command
