"""Controller parameter set: one frozen dataclass built from the robot description and the
controller configuration.

Every gain and limit the controller uses lives in :class:`ControllerParams`. It is built by
:func:`controller_params` from a :class:`~corhda_kinematics.robot.RobotDescription` (the
controller's model of the robot: geometry and physics, ``corhda_kinematics/config/corhda.yaml``),
the controller configuration of that robot (gains per end-effector, safety limits, tensioning:
``corhda_control/config/<robot>.yaml``, :func:`load_controller_config`), a controller *kind*
preset and explicit overrides, validated once; the per-tick code only reads it. :data:`PARAMETER_SPECS` carries a
description and an allowed range per field so that the ROS node can declare its parameters
with ``ParameterDescriptor`` ranges from the same source.

Controller kinds (thesis chapter 5 comparisons, same interface and same topics):

``hce``            HC-e, the improved scheme (the default): the thesis's HC-e (Fig. 3.15/3.16:
                   FE feedback on the force-controlled pair, friction model of Eq. 3.3,
                   inertia term, elastic cable model, PC cables theta - FE_set) with the
                   refinements that carry the fast cycles (docs/controller.md "The improved
                   scheme"): explicit velocity feed-forward d(theta_model)/dt (the CSP velocity
                   offset 0x60B1 on a real drive), FE_set fed forward on the FC pair, the drum's
                   inertia on the planned DRUM acceleration (cable plus elastic stretch).
``hce_thesis``     HC-e as written in the thesis: no FE_set feed-forward on the FC pair (the
                   integrator carries the whole FC correction), inertia on the planned cable
                   acceleration (Eq. 3.1 with a_i), and the velocity feed-forward a standard
                   CSP drive pre-control computes from the set-points it receives, d(cmd)/dt.
``hce_nofriction`` the improved HC-e with tau_F = 0 (the primed rows of thesis Tables 5.12-5.13).
``ikc``            pure inverse kinematics with the elastic cable model (the CORHDA IKC,
                   L1549): command theta_i = xi (l_i - f_i l_i / k), no FE compensation and no
                   force control.  The "f'_min = 50 N" IKC of thesis Table 5.17 is this kind
                   fed with a force plan computed with f'_min = 50 N (a force-plan option,
                   not a controller option).
``ikc_rigid``      pure inverse kinematics, rigid cables: theta_i = xi l_i.
``hcf``            HC-f: load-cell tension feedback on the FC pair (PI on f_des - f_meas).
``hctau``          HC-tau: filtered measured motor torque feedback on the FC pair.

Assumptions (not in the thesis; each is also written next to the value below):
- K_i unit: counts of Delta_theta per count of FE error per second (control.md 3.5.6).
- HC-f and HC-tau gains are NOT thesis values (thesis Table 3.7 is for the IPAnema): they were
  tuned in simulation on CORHDA (corhda_hw_sim thesis-like profile, static hold + slow
  trajectory), see docs/controller.md "Baseline gains"; values in the controller configuration.
- Safety limits (FE error, slack/over-tension estimates, watchdog, stop time, stuck encoder) are
  engineering choices; the thesis describes no safety layer. Values and reasons: the controller
  configuration (its ``assumptions``). The tension stops, the FE limit, the watchdog and the
  debounces are chosen INSIDE bounds that the robot's physics sets (:func:`safety_bounds`, from
  :class:`PhysicalLimits` of the robot description): a configuration, an override or a ROS
  parameter update outside them is refused with one line naming the parameter, the value and the
  bound, so a safety limit cannot be configured away (issue U1 item 4).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from corhda_kinematics import schema
from corhda_kinematics.robot import RobotDescription, package_config_dir
from corhda_kinematics.schema import Choice, Int, Map, Num, Spec, Value, Where

CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"

KINDS = ("hce", "hce_thesis", "hce_nofriction", "ikc", "ikc_rigid", "hcf", "hctau")
FEEDBACKS = ("fe", "load_cell", "torque", "none")
#: velocity feed-forward: xi l_dot | d(theta_model)/dt (theta_model incl. the elastic stretch) |
#: d(cmd)/dt of the commands sent (what a CSP drive's own pre-control computes)
VELOCITY_FEEDFORWARDS = ("cable_rate", "model_rate", "command_rate")
#: inertia term of Eq. 3.1: J_D times the planned cable acceleration (thesis) or the planned
#: drum acceleration, d^2(theta_model)/dt^2 (the cable's plus its elastic stretch's)
INERTIA_FEEDFORWARDS = ("cable", "drum")
#: tension estimate of the safety layer: FE = c'_f tau (Eq. 3.8) with the planned v and a, or the
#: drive's full law FE = c'_f tau - cpr (omega - omega_ff) / K_pos with the measured omega
TENSION_ESTIMATES = ("fe", "fe_velocity")
DELAY_COMPENSATIONS = ("none", "smith")
#: [ASSUMPTION, docs/controller.md "The improved scheme"] sigma of the stretch smoothing
STRETCH_SMOOTHING_S = 0.002
#: [ASSUMPTION, docs/controller.md "Pretension scheduling"] the improved HC-e's extra floor at
#: full dynamics: the dynamic tension errors measured at 228 m/s^2 are of this size
PRETENSION_MARGIN_N = 15.0
#: [ASSUMPTION, docs/controller.md "Pretension scheduling"] the improved HC-e's constant extra floor,
#: held at rest too: back-to-back plans ring across their seam, where the dynamic part is tapered
#: off (docs/controller.md "Pretension scheduling"; pass rates with it in docs/robustness.md)
PRETENSION_FLOOR_N = 15.0
#: [ASSUMPTION, docs/controller.md "Pretension scheduling"] the pretension lift's cap: no planned tension is
#: lifted above f_max - this (the thesis gives only f_max = 350 N). The dynamic error of a force-controlled
#: cable at 228 m/s^2 reaches ~23 N on top of its planned tension (measured on the robustness population,
#: the lift's cap 335 N -> 358 N true): 30 N covers it with ~7 N to spare
PRETENSION_CAP_MARGIN_N = 30.0

_IMPROVED = dict(velocity_feedforward="model_rate", fc_fe_feedforward=True, inertia_feedforward="drum",
                 stretch_smoothing_s=STRETCH_SMOOTHING_S)
_PRETENSION = dict(pretension_margin_n=PRETENSION_MARGIN_N, pretension_floor_n=PRETENSION_FLOOR_N)
# Kind presets: structural switches of each controller variant.
_PRESETS: dict[str, dict[str, Any]] = {
    "hce": dict(use_friction=True, elastic_correction=True, fe_compensation=True, feedback="fe", **_IMPROVED,
                **_PRETENSION),
    "hce_thesis": dict(use_friction=True, elastic_correction=True, fe_compensation=True, feedback="fe",
                       velocity_feedforward="command_rate", fc_fe_feedforward=False, inertia_feedforward="cable",
                       stretch_smoothing_s=0.0),
    "hce_nofriction": dict(use_friction=False, elastic_correction=True, fe_compensation=True, feedback="fe",
                           **_IMPROVED, **_PRETENSION),
    "ikc": dict(use_friction=True, elastic_correction=True, fe_compensation=False, feedback="none", **_IMPROVED),
    "ikc_rigid": dict(use_friction=True, elastic_correction=False, fe_compensation=False, feedback="none",
                      **_IMPROVED),
    "hcf": dict(use_friction=True, elastic_correction=True, fe_compensation=True, feedback="load_cell",
                **_IMPROVED),
    "hctau": dict(use_friction=True, elastic_correction=True, fe_compensation=True, feedback="torque",
                  **_IMPROVED),
}
#: the kinds whose slack stop is disarmed in comparisons (their slack cables are the point)
POSITION_ONLY_KINDS = ("ikc", "ikc_rigid")
#: lookahead of the in-process harness unless told otherwise (ControllerParams; bench/bench_lookahead.py,
#: docs/controller.md)
DEFAULT_LOOKAHEAD_TICKS = 5
#: realtime mode without SCHED_FIFO: another process can hold the CPU for 10-20 ms, so more set-points
#: are kept in flight (bench/bench_realtime.py; force tracking is unchanged in lockstep, docs/realtime.md)
NORMAL_SCHEDULING_LOOKAHEAD_TICKS = 10
#: realtime mode under SCHED_FIFO: on a slow day the state -> command round trip of the two 1 kHz processes
#: (each ~half a core busy) reaches the 5 ms a lookahead of 5 allowed, in bursts, and the drive side
#: stopped along its path; 10 ticks absorb them at a small cost in force tracking (docs/controller.md)
FIFO_LOOKAHEAD_TICKS = 10


def realtime_lookahead_ticks(fifo: bool) -> int:
    """The realtime lookahead's default: FIFO_LOOKAHEAD_TICKS with SCHED_FIFO, else
    NORMAL_SCHEDULING_LOOKAHEAD_TICKS."""
    return FIFO_LOOKAHEAD_TICKS if fifo else NORMAL_SCHEDULING_LOOKAHEAD_TICKS

# HC-f / HC-tau integral gains (controller configuration ``baseline_gains``), tuned in simulation
# on CORHDA (NOT thesis Table 3.7, which is for the IPAnema). Units: HC-f counts/(N s), HC-tau
# counts/(N m s). Procedure and table: docs/controller.md "Baseline gains" (bench/bench_controller.py
# --tune reproduces it): slow 1.5 s trajectory with a pair switch, EE-2, plant profile thesis_like,
# constant K_i swept by factors of 2. HC-f: best FC id2 at 3e4, loop unstable at ~4.8e5 (margin
# ~16x). HC-tau: FC id2 flattens out above ~8e5 (limited by the torque model, not by the gain)
# while the hold noise and the PC-cable dips grow; 8e5 is the knee.
BASELINE_KINDS = ("hcf", "hctau")
#: the fields of ``parameters`` a controller configuration gives (every one, no other): the
#: robot-specific defaults; the model's physics comes from the robot description, the scheme's
#: switches from the kind presets
CONFIG_PARAMETERS = (
    "blend_delta_rad", "k_i_ramp_s", "integrator_limit_counts", "torque_filter_s",
    "fe_error_limit_counts", "tension_stop_min_n", "tension_stop_max_n", "limit_debounce_ticks",
    "slack_debounce_ticks", "watchdog_ticks", "stop_time_s", "correction_fade_ticks", "start_notice_ticks",
    "stuck_encoder_ticks",
    "stuck_encoder_travel_counts",
    "tension_ramp_s", "tension_tolerance_counts", "tension_settle_ticks", "tension_timeout_s",
    "start_tolerance_m", "force_plan_timeout_s", "prepare_timeout_s",
)
GAIN_FIELDS = ("k_hl", "k_i_min", "k_i_max", "t_v_s", "t_d_s")


@dataclass(frozen=True)
class ControllerGains:
    """PID_HL gains of one end-effector (Eq. 3.10, Table 3.8)."""

    k_hl: float
    k_i_min: float
    k_i_max: float
    t_v_s: float
    t_d_s: float


@dataclass(frozen=True)
class ControllerConfig:
    """A robot's controller configuration (``corhda_control/config/<robot>.yaml``)."""

    robot: str
    gains: Mapping[str, ControllerGains]        # per end-effector name
    baseline_gains: Mapping[str, float]         # HC-f / HC-tau integral gain per kind
    parameters: Mapping[str, float]             # CONFIG_PARAMETERS -> value
    assumptions: Mapping[str, str]
    source: str = ""

    def gains_for(self, ee: str) -> ControllerGains:
        if ee not in self.gains:
            raise ControllerParamsError(f"{self.source}: gains has no entry for end-effector {ee!r}; "
                                        f"have {sorted(self.gains)}")
        return self.gains[ee]


@dataclass(frozen=True)
class PhysicalLimits:
    """What the robot description fixes about the safety limits (:func:`safety_bounds`): carried by
    every :class:`ControllerParams` (field ``physics``), so a run-time update is checked against
    the robot it was built for. Not a parameter: nothing overrides it."""

    robot: str
    period_s: float                       # the drive cycle: one tick [s]
    f_min_n: float                        # true slack limit of the description
    f_max_n: float                        # maximum admissible tension of the description
    f_min_fd_n: float                     # f'_min of the description: the force distribution's lower bound
    fe_per_newton_counts: float           # c'_f r_D: FE per N of cable tension (Eq. 3.8, tau = f r_D)
    drive_fe_max_counts: float            # c'_f tau_max: the FE of the motor's peak torque
    drive_tension_max_n: float            # tau_max / r_D: the most tension the motor can hold

    @classmethod
    def of(cls, robot: RobotDescription) -> PhysicalLimits:
        cf, r, tau_max = robot.drive.fe_per_torque_counts_per_nm, robot.winch.drum_radius_m, robot.winch.torque_max_nm
        return cls(robot=robot.name, period_s=float(robot.period_s), f_min_n=float(robot.tension.f_min_n),
                   f_max_n=float(robot.tension.f_max_n), f_min_fd_n=float(robot.tension.f_min_fd_n),
                   fe_per_newton_counts=float(cf * r),
                   drive_fe_max_counts=float(cf * tau_max), drive_tension_max_n=float(tau_max / r))


@dataclass(frozen=True)
class ControllerParams:
    """All gains and limits of one controller instance (SI units, counts where named)."""

    kind: str
    num_cables: int
    period_s: float                       # 1 ms PLC cycle (L739)
    # --- model switches (kind presets) ---
    use_friction: bool                    # tau_F of Eq. 3.3 in Eq. 3.1 (False: tau_F = 0)
    elastic_correction: bool              # theta = xi (l - f l / k) instead of xi l
    fe_compensation: bool                 # subtract FE_set (Fig. 3.16); False for IKC
    feedback: str                         # "fe" | "load_cell" | "torque" | "none"
    velocity_feedforward: str             # VELOCITY_FEEDFORWARDS
    fc_fe_feedforward: bool               # FC cables: Delta_theta = -FE_set(k) + I (FE_set fed forward)
    inertia_feedforward: str              # INERTIA_FEEDFORWARDS
    stretch_smoothing_s: float            # zero-phase smoothing of the planned elastic stretch (0: none)
    pretension_margin_n: float            # pretension scheduling: extra floor at full dynamics (0: off)
    pretension_floor_n: float             # pretension scheduling: constant extra floor, also at rest (0: off)
    pretension_cap_margin_n: float        # pretension scheduling: no planned tension lifted above f_max - this
    pretension_accel_ref_mps2: float      # planned cable acceleration at which the full margin applies
    pretension_smoothing_s: float         # time scale of the lift (hold + zero-phase smoothing)
    tension_estimate: str                 # TENSION_ESTIMATES (safety layer and status)
    axial_stiffness_n: float              # k = EA of Eq. 2.55 (controller's model)
    # --- PID_HL of Eq. 3.10 (units of the feedback: counts, N or N m) ---
    k_hl: float                           # proportional gain K_HL (Table 3.8: 0)
    k_i_min: float                        # integral gain at rest (Table 3.8: 100)
    k_i_max: float                        # integral gain in motion (Table 3.8: 500 EE-1 / 200 EE-2)
    t_v_s: float                          # derivative time T_v (Table 3.8: 0)
    t_d_s: float                          # derivative filter time T_d (Table 3.8: 0)
    k_i_ramp_s: float                     # sin^2 transition K_iMin <-> K_iMax [ASSUMPTION 100 ms]
    integrator_limit_counts: float        # anti-windup clamp on |Delta_theta + FE_set|
    torque_filter_s: float                # HC-tau measured-torque low-pass time constant
    # --- blending (Eq. 3.9) ---
    blend_delta_rad: float                # delta per tick (0.053: 30 ticks; thesis says 60 ms, L1587)
    # --- tension limits ---
    f_min_n: float
    f_max_n: float
    # --- safety ---
    fe_error_limit_counts: float          # |FE_act - FE_set| above this -> controlled stop
    tension_stop_min_n: float             # estimated tension below this (slack/broken) -> stop
    tension_stop_max_n: float             # estimated tension above this -> stop
    limit_debounce_ticks: int             # a limit must hold this many consecutive ticks
    slack_debounce_ticks: int             # ... for the low-tension (slack/broken) stop
    slack_stop: bool                      # low-tension stop armed (False: position-only comparisons)
    watchdog_ticks: int                   # drive states missing this many ticks -> fault + hold
    stop_time_s: float                    # controlled stop: deceleration time along the path
    correction_fade_ticks: int            # drive side's stop: the last command's FC correction fades over these
    start_notice_ticks: int               # a plan from hold starts this many ticks after it is announced
    status_fault_mask: int                # drive status-word bits that mean "drive fault"
    stuck_encoder_ticks: int              # identical encoder readings in motion -> stuck-encoder stop
    stuck_encoder_travel_counts: float    # ... while the set-point travelled more than this [counts]
    # --- start-up tensioning (control.md 7.2 "Initial tensioning") ---
    tension_ramp_s: float                 # slack -> hold FD ramp duration
    tension_tolerance_counts: float       # |FE_set - FE_act| on FC cables to declare "tensioned"
    tension_settle_ticks: int             # ... for this many consecutive ticks
    tension_timeout_s: float              # give up (fault) after this long
    # --- plans ---
    start_tolerance_m: float              # a plan must start within this of the held lengths
    force_plan_timeout_s: float           # wait this long for a missing force plan, then reject
    prepare_timeout_s: float              # realtime: wait this long for a plan's preparation, then reject
    # --- transport (issue R1): the command answering the state of tick k is for tick k + d ---
    lookahead_ticks: int                  # d
    delay_compensation: str               # DELAY_COMPENSATIONS: FE error corrected by the set-points in flight
    delay_compensation_gain: float        # FE counts per count of correction in flight (1: counted in full)
    # --- the robot's physics bounding the safety limits (safety_bounds; not a parameter) ---
    physics: PhysicalLimits

    @property
    def delta_ki_rad(self) -> float:
        """Per-tick step of the K_i sin^2 schedule so that the ramp lasts k_i_ramp_s."""
        if self.k_i_ramp_s <= 0.0:
            return math.pi / 2.0
        return (math.pi / 2.0) * self.period_s / self.k_i_ramp_s

    @property
    def force_control(self) -> bool:
        return self.feedback != "none"


# name -> (description, lo, hi); None = unbounded. Used for validation and by the node.
PARAMETER_SPECS: dict[str, tuple[str, float | None, float | None]] = {
    "period_s": ("control period [s] (1 ms PLC cycle, L739)", 1e-5, 0.1),
    "axial_stiffness_n": ("cable axial stiffness k = EA of Eq. 2.55 [N]", 1e2, 1e8),
    "k_hl": ("PID_HL proportional gain K_HL (Eq. 3.10; Table 3.8: 0)", 0.0, 1e7),
    "k_i_min": ("PID_HL integral gain at rest (Table 3.8 K_iMin)", 0.0, 1e8),
    "k_i_max": ("PID_HL integral gain in motion (Table 3.8 K_iMax)", 0.0, 1e8),
    "t_v_s": ("PID_HL derivative time T_v [s] (Eq. 3.10)", 0.0, 1.0),
    "t_d_s": ("PID_HL derivative filter time T_d [s] (Eq. 3.10)", 0.0, 1.0),
    "k_i_ramp_s": ("K_iMin <-> K_iMax sin^2 transition time [s]", 0.0, 10.0),
    "integrator_limit_counts": ("anti-windup clamp on |Delta_theta + FE_set| [counts]", 1.0, 1e7),
    "torque_filter_s": ("HC-tau measured-torque low-pass time constant [s]", 0.0, 1.0),
    "blend_delta_rad": ("h ramp step delta per tick [rad] (Eq. 3.9; 0.053 on CORHDA, L1587)",
                        1e-6, math.pi / 2),
    "f_min_n": ("minimum admissible cable tension [N] (L667); may be raised, not lowered below the robot's",
                0.0, 1e4),
    "f_max_n": ("maximum admissible cable tension [N] (L923); may be lowered, not raised above the robot's",
                0.0, 1e4),
    "fe_error_limit_counts": ("|FE_act - FE_set| stop limit [counts]; within [c'_f r_D f_min, c'_f tau_max] "
                              "of the robot", 1.0, 1e7),
    "tension_stop_min_n": ("estimated-tension stop limit, low (slack/broken cable) [N]; within "
                           "[f_min / 20, f_min] of the robot", 0.0, 1e4),
    "tension_stop_max_n": ("estimated-tension stop limit, high [N]; within [f_max, min(1.5 f_max, "
                           "tau_max / r_D)] of the robot", 0.0, 1e5),
    "limit_debounce_ticks": ("ticks a limit must persist before the stop; at most stop_time_s in ticks",
                             1, 10000),
    "slack_debounce_ticks": ("ticks the low-tension estimate must persist before the slack stop; at most "
                             "stop_time_s in ticks", 1, 10000),
    "watchdog_ticks": ("missing drive states tolerated before fault + hold; at most stop_time_s in ticks",
                       1, 100000),
    # hi: the stop runs along the path with ds/dt falling from 1 to 0, i.e. through stop_time_s / 2 of
    # plan time; at 100 picks/min a pick cycle is 0.6 s (motions of ~0.3 s): a longer "stop" would
    # run on through whole motions after a fault. It also caps the watchdog and the debounces
    # (safety_bounds), which may not exceed it.
    "stop_time_s": ("controlled-stop deceleration time along the path [s]", 1e-3, 1.0),
    "correction_fade_ticks": ("the drive side's stop along the path: ticks over which the last command's closed-loop "
                              "correction fades out (DrivePath.correction_fade_ticks; 0: kept)", 0, 1000),
    # lo 0: no notice (a starved first command can then meet the drives at rest); it must exceed the
    # drive side's extrapolate_ticks (hw_sim 10) for the announcement to cover every starvation
    "start_notice_ticks": ("a plan that starts from hold is announced on the drive path this many ticks ahead "
                           "(negative path samples; the drive side either starts it at the same tick or has "
                           "latched its stop by then): more than the drive side's extrapolate_ticks", 0, 1000),
    "status_fault_mask": ("drive status-word bits meaning drive fault (DriveState: 0x0042, fault and the drive "
                          "side's own stop)", 0, 0xFFFF),
    "stuck_encoder_ticks": ("stuck encoder: consecutive moving ticks with a bit-identical encoder reading "
                            "before the stop", 2, 10000),
    "stuck_encoder_travel_counts": ("stuck encoder: set-point travel over those ticks needed to judge [counts]",
                                    1.0, 1e7),
    "tension_ramp_s": ("start-up tensioning ramp duration [s]", 1e-3, 60.0),
    "tension_tolerance_counts": ("FC-cable |FE_set - FE_act| to finish tensioning [counts]", 1.0, 1e6),
    "tension_settle_ticks": ("ticks within tolerance to finish tensioning", 1, 100000),
    "tension_timeout_s": ("tensioning time-out [s]", 0.01, 600.0),
    "start_tolerance_m": ("max |plan start - held lengths| to start a plan [m]", 0.0, 1.0),
    "force_plan_timeout_s": ("wait for a missing force plan before rejecting [s]", 0.0, 60.0),
    # holding while a plan is prepared beside the loop is safe; the preparation's time is CPU the
    # loops leave over (a 1.5 s plan on the slow day of 2026-12-24 took more than 0.5 s)
    "prepare_timeout_s": ("realtime: wait for a plan's preparation (pretension, model terms; computed beside the "
                          "loop) before rejecting it [s]", 0.0, 60.0),
    "stretch_smoothing_s": ("sigma of the zero-phase Gaussian smoothing of the planned elastic stretch [s]",
                            0.0, 0.1),
    "pretension_margin_n": ("pretension scheduling: floor raised by this at full dynamics [N] (0: off)",
                            0.0, 200.0),
    "pretension_floor_n": ("pretension scheduling: constant extra floor over f'_min, held at rest too [N] (0: off)",
                           0.0, 200.0),
    "pretension_cap_margin_n": ("pretension scheduling: the lift's cap, no planned tension is lifted above f_max - "
                                "this [N] ([ASSUMPTION] 30 N: the dynamic error on top of a planned tension reaches "
                                "~23 N at 228 m/s^2; the thesis gives only f_max); below f_max - f'_min of the robot",
                                0.0, 1e4),
    "pretension_accel_ref_mps2": ("planned cable acceleration of the full pretension margin [m/s^2]", 1.0, 1e4),
    "pretension_smoothing_s": ("time scale of the pretension lift (held and smoothed) [s]", 1e-3, 1.0),
    "delay_compensation_gain": ("Smith predictor: FE counts per count of FC correction still in flight", 0.0, 2.0),
}
#: string-valued switches and the values each accepts
CHOICES: dict[str, tuple[str, ...]] = {
    "feedback": FEEDBACKS, "velocity_feedforward": VELOCITY_FEEDFORWARDS,
    "inertia_feedforward": INERTIA_FEEDFORWARDS, "tension_estimate": TENSION_ESTIMATES,
    "delay_compensation": DELAY_COMPENSATIONS,
}


# ---- safety limits bounded by the robot's physics (issue U1 item 4) ----
# The controller configuration and the ROS parameters choose each safety limit; these bounds,
# derived from the robot description (PhysicalLimits) and the stop time, say where a choice stops
# being a limit at all. Outside them a value is refused (validate_params, which controller_params
# and replace_params -- the node's start-up overrides and its parameter updates -- both call).
#
# tension_stop_min_n (slack / broken-cable stop) in [SLACK_STOP_FLOOR_FRACTION f_min, f_min]:
#   lo: a broken cable's estimate scatters around 0 N (Eq. 3.8 + Eq. 3.1 inverted, nothing on the
#       drum but the modelled friction and inertia), so a threshold at or near 0 trips on a few of its
#       samples, never for slack_debounce_ticks in a row: the stop would be gone. f_min / 20 (1 N on
#       CORHDA = 103 FE counts, 2-5 sigma of the drives' 20-50 count FE noise, control.md 7.1) keeps
#       it a threshold; how far above is the configuration's choice (5 N: a cable below is slack or
#       broken).
#   hi: f_min, the true slack limit: a higher threshold stops on admissible tensions.
# tension_stop_max_n (over-tension stop) in [f_max, min(TENSION_STOP_MAX_FACTOR f_max, tau_max / r_D)]:
#   lo: f_max: the force distribution plans up to f_max, a lower threshold stops on admissible plans.
#   hi: tau_max / r_D (455 N on CORHDA, 1.3 f_max) is the most tension the motor can hold: above it
#       the drive is saturated and the cable pulls out, the stop could not trip before. The robot
#       description gives no breaking load (the cable's ~950 kg break is far beyond either), so the
#       over-tension margin is also capped at 50 % over f_max. The packaged 402.5 N is the middle.
# fe_error_limit_counts (|FE_act - FE_set|) in [c'_f r_D f_min, c'_f tau_max]:
#   lo: the FE of a tension error of f_min (2058 counts on CORHDA): a cable held at f_min that goes
#       slack shows just this error, and the slack stop covers that case; a smaller limit stops on
#       errors below the slack margin, i.e. on tracking noise, not faults (normal tracking errors are
#       larger still: the thesis's HC-e stays below 60 N = 6174 counts; the packaged limit is 200 N).
#       (The FE the force controller itself uses at f_max, c'_f r_D f_max = 36013 counts, is no lower
#       bound for an ERROR limit: the packaged 200 N of error, 20579 counts, is far below it.)
#   hi: c'_f tau_max (46817 counts), the FE of the motor's peak torque: a drive still in control
#       never shows a larger FE, so a larger error limit trips only once the drive has saturated.
# watchdog_ticks, limit_debounce_ticks, slack_debounce_ticks in [1, stop_time_s / period]:
#   lo: 1 tick, the shortest wait there is.
#   hi: while drive states are missing the controller commands blind (no FE, no tension estimate:
#       every other limit is off), and a debounced limit is blind to a fault for its debounce. That
#       wait comes on top of the controlled stop; longer than the stop itself (100 ticks on CORHDA),
#       the reaction is dominated by the wait and the limit is configured away (stop_time_s <= 1 s).
# f_min_n, f_max_n (the controller's copy of the tension band) in [f_min, f_max] of the description:
#   the band may be narrowed, never widened; the bounds above use the description's, not these.
SLACK_STOP_FLOOR_FRACTION = 0.05
TENSION_STOP_MAX_FACTOR = 1.5
#: the parameters safety_bounds bounds, in the order they are checked
SAFETY_BOUNDED = ("f_min_n", "f_max_n", "tension_stop_min_n", "tension_stop_max_n", "fe_error_limit_counts",
                  "watchdog_ticks", "limit_debounce_ticks", "slack_debounce_ticks")


def safety_bounds(physics: PhysicalLimits, stop_time_s: float) -> dict[str, tuple[float, float, str, str]]:
    """name -> (lo, hi, why lo, why hi) of every SAFETY_BOUNDED parameter for a robot's physics and
    a stop time (reasons above; the whys carry the unit and the robot)."""
    ph = physics
    robot = f"robot {ph.robot}"
    floor = SLACK_STOP_FLOOR_FRACTION * ph.f_min_n
    over = min(TENSION_STOP_MAX_FACTOR * ph.f_max_n, ph.drive_tension_max_n)
    if over < ph.drive_tension_max_n:
        over_why = f"N, {TENSION_STOP_MAX_FACTOR:g} f_max of {robot}: the most over-tension margin allowed"
    else:
        over_why = f"N, tau_max / r_D of {robot}: above it the stop could not trip before the drive saturates"
    ticks = int(stop_time_s / ph.period_s + 1e-9)
    tick_why = (f"ticks, stop_time_s {stop_time_s:g} s / period {ph.period_s:g} s: a longer wait than the "
                "controlled stop configures the limit away")
    return {
        "f_min_n": (ph.f_min_n, ph.f_max_n, f"N, f_min of {robot}: the band may be narrowed, not widened",
                    f"N, f_max of {robot}"),
        "f_max_n": (ph.f_min_n, ph.f_max_n, f"N, f_min of {robot}",
                    f"N, f_max of {robot}: the band may be narrowed, not widened"),
        "tension_stop_min_n": (floor, ph.f_min_n,
                               f"N, f_min / {1 / SLACK_STOP_FLOOR_FRACTION:g} of {robot}: nearer 0 N a slack or "
                               "broken cable never trips the stop",
                               f"N, f_min of {robot}: a higher threshold stops on admissible tensions"),
        "tension_stop_max_n": (ph.f_max_n, over, f"N, f_max of {robot}: a lower threshold stops on admissible "
                               "tensions", over_why),
        "fe_error_limit_counts": (ph.fe_per_newton_counts * ph.f_min_n, ph.drive_fe_max_counts,
                                  f"counts, c'_f r_D f_min of {robot}: a smaller limit stops on tracking noise",
                                  f"counts, c'_f tau_max of {robot}: a drive in control never shows more"),
        "watchdog_ticks": (1, ticks, "ticks", tick_why),
        "limit_debounce_ticks": (1, ticks, "ticks", tick_why),
        "slack_debounce_ticks": (1, ticks, "ticks", tick_why),
    }


class ControllerParamsError(ValueError):
    """Bad controller parameter (the message names it)."""


_FIELD_TYPES = {f.name: str(f.type) for f in dataclasses.fields(ControllerParams)}


def controller_config_path(robot_name: str) -> Path:
    return package_config_dir("corhda_control", CONFIG_DIR) / f"{robot_name}.yaml"


def _range(name: str) -> Num:
    """The PARAMETER_SPECS range of ``name`` as a spec: a finite number (never a string or a bool)."""
    _, lo, hi = PARAMETER_SPECS[name]
    return Num(lo, hi, strings=False, noun="a finite number")


def _field_spec(name: str) -> Spec:
    """A configuration file's spec of the ``ControllerParams`` field ``name``: its range, and an
    integer (``25.0`` too) for an int field, a float otherwise."""
    if _FIELD_TYPES[name] == "int":
        _, lo, hi = PARAMETER_SPECS[name]
        return Int(lo, hi, integral=True)
    return _range(name)


def check_safety_bounds(values: Mapping[str, Any], physics: PhysicalLimits, where: str = "") -> None:
    """Raise :class:`ControllerParamsError` for the first SAFETY_BOUNDED entry of ``values``
    outside :func:`safety_bounds` (the stop time is ``values``' own ``stop_time_s``). One line:
    ``where`` + name, the value, the bound and its reason."""
    bounds = safety_bounds(physics, float(values["stop_time_s"]))
    for name in SAFETY_BOUNDED:
        if name not in values:
            continue
        v = values[name]
        lo, hi, why_lo, why_hi = bounds[name]
        if v < lo:
            raise ControllerParamsError(f"{where}{name}: {v} below its physical bound {lo:.6g} {why_lo}")
        if v > hi:
            raise ControllerParamsError(f"{where}{name}: {v} above its physical bound {hi:.6g} {why_hi}")


#: a controller configuration (``config/<robot>.yaml``): every key, type and range (the ranges of
#: PARAMETER_SPECS); end-effector names under ``gains`` are free
CONFIG_SCHEMA = Map({
    "schema_version": Choice((1,)),
    "robot": Value(default=""),
    "gains": Map(other=Map({k: _field_spec(k) for k in GAIN_FIELDS}, exact=True), nonempty=True,
                 expected="a mapping end-effector -> gains"),
    "baseline_gains": Map({k: Num(strings=False, noun="a finite number") for k in BASELINE_KINDS}, exact=True),
    "parameters": Map({k: _field_spec(k) for k in CONFIG_PARAMETERS},
                      unknown="not a configurable controller parameter"),
    "assumptions": Map(other=Value(), default={}),
})


def parse_controller_config(raw: Any, source: str = "<dict>") -> ControllerConfig:
    """Validate a parsed controller configuration (raises naming ``source``, the first bad key and
    what was expected)."""
    top = Where(ControllerParamsError, source)
    v = CONFIG_SCHEMA.check(raw, top)
    gains = {}
    for ee, g in v["gains"].items():
        gains[str(ee)] = ControllerGains(**g)
        if gains[str(ee)].k_i_max < gains[str(ee)].k_i_min:
            top.key("gains").key(ee).key("k_i_max").fail("below k_i_min")
    assumptions = schema.check_assumptions(raw, top)
    return ControllerConfig(robot=str(v["robot"]), gains=MappingProxyType(gains),
                            baseline_gains=MappingProxyType(v["baseline_gains"]),
                            parameters=MappingProxyType(v["parameters"]),
                            assumptions=MappingProxyType(assumptions), source=source)


@functools.lru_cache(maxsize=16)
def _load_config(path: Path) -> ControllerConfig:
    return parse_controller_config(schema.read_yaml(path, "controller configuration", ControllerParamsError), str(path))


def load_controller_config(robot: RobotDescription | str, path: str | Path | None = None) -> ControllerConfig:
    """The controller configuration of ``robot`` (a description or its name): ``path``, or the
    packaged file of the robot's name."""
    name = robot if isinstance(robot, str) else robot.name
    p = Path(path) if path else controller_config_path(name)
    if not path and not p.is_file():
        raise ControllerParamsError(f"robot {name!r}: no controller configuration {p} (give one: parameter "
                                    "controller_config)")
    return _load_config(p)


def controller_params(robot: RobotDescription, kind: str = "hce", ee: str | None = None,
                      config: ControllerConfig | None = None, **overrides: Any) -> ControllerParams:
    """Build and validate the parameter set for ``kind`` from the robot description and its
    controller configuration (default: the packaged one of the robot's name).

    Gains come from the configuration's ``gains[ee]`` (thesis Table 3.8) for the FE-feedback
    kinds and from its ``baseline_gains`` for HC-f/HC-tau; ``overrides`` replace any field by
    name (unknown names raise :class:`ControllerParamsError`).
    """
    if kind not in _PRESETS:
        raise ControllerParamsError(f"kind: unknown controller kind {kind!r}; expected one of {KINDS}")
    cfg = config or load_controller_config(robot)
    physics = PhysicalLimits.of(robot)
    # the configuration's own values first, so that the error names its file
    check_safety_bounds(cfg.parameters, physics, f"{cfg.source}: parameters.")
    g = cfg.gains_for(ee or robot.default_ee)
    base: dict[str, Any] = dict(
        kind=kind,
        num_cables=robot.num_cables,
        period_s=robot.period_s,
        axial_stiffness_n=robot.cable.axial_stiffness_n,
        k_hl=g.k_hl, k_i_min=g.k_i_min, k_i_max=g.k_i_max, t_v_s=g.t_v_s, t_d_s=g.t_d_s,
        f_min_n=robot.tension.f_min_n,
        f_max_n=robot.tension.f_max_n,
        **cfg.parameters,
        slack_stop=True,
        # [ASSUMPTION] with the velocity-loop term in the estimate the estimate follows the true
        # tension through the fast cycles (docs/controller.md "Tension estimate")
        tension_estimate="fe_velocity",
        status_fault_mask=0x0042,         # DriveState STATUS_FAULT (bit 1) | STATUS_QUICK_STOP (bit 6: the drive
                                          # side stopped on its own); the node and the harness alike
        pretension_margin_n=0.0,
        pretension_floor_n=0.0,
        pretension_cap_margin_n=PRETENSION_CAP_MARGIN_N,
        pretension_accel_ref_mps2=100.0,
        pretension_smoothing_s=0.02,
        lookahead_ticks=DEFAULT_LOOKAHEAD_TICKS,
        delay_compensation="smith",
        delay_compensation_gain=1.0,
        physics=physics,
    )
    base.update(_PRESETS[kind])
    if kind in BASELINE_KINDS:
        k_i = cfg.baseline_gains[kind]
        base.update(k_hl=0.0, k_i_min=k_i, k_i_max=k_i, t_v_s=0.0, t_d_s=0.0)
    names = {f.name for f in dataclasses.fields(ControllerParams)}
    for key in overrides:
        if key not in names:
            raise ControllerParamsError(f"{key}: not a controller parameter")
        if key in ("kind", "num_cables", "physics"):
            raise ControllerParamsError(f"{key}: cannot be overridden")
    base.update(overrides)
    params = ControllerParams(**base)
    validate_params(params)
    return params


def replace_params(params: ControllerParams, **changes: Any) -> ControllerParams:
    """A validated copy with some fields changed (for parameter updates at run time)."""
    names = {f.name for f in dataclasses.fields(ControllerParams)}
    for key in changes:
        if key not in names:
            raise ControllerParamsError(f"{key}: not a controller parameter")
        if key == "physics":
            raise ControllerParamsError(f"{key}: fixed by the robot description, cannot be changed")
    out = dataclasses.replace(params, **changes)
    validate_params(out)
    return out


def validate_params(p: ControllerParams) -> None:
    """Raise :class:`ControllerParamsError` naming the first bad field."""
    if p.kind not in _PRESETS:
        raise ControllerParamsError(f"kind: unknown controller kind {p.kind!r}")
    for name, allowed in CHOICES.items():
        if getattr(p, name) not in allowed:
            raise ControllerParamsError(f"{name}: expected one of {allowed}, got {getattr(p, name)!r}")
    for name in ("use_friction", "elastic_correction", "fe_compensation", "fc_fe_feedforward", "slack_stop"):
        if not isinstance(getattr(p, name), bool):
            raise ControllerParamsError(f"{name}: expected true or false, got {getattr(p, name)!r}")
    for name in PARAMETER_SPECS:
        _range(name).check(getattr(p, name), Where(ControllerParamsError, path=name))
    for name in ("limit_debounce_ticks", "slack_debounce_ticks", "watchdog_ticks", "tension_settle_ticks",
                 "status_fault_mask", "stuck_encoder_ticks"):
        if int(getattr(p, name)) != getattr(p, name):
            raise ControllerParamsError(f"{name}: expected an integer, got {getattr(p, name)!r}")
    # lookahead_ticks is the node's own ROS parameter (it also stamps the commands), not a PARAMETER_SPECS one
    d = p.lookahead_ticks
    if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= 64:
        raise ControllerParamsError(f"lookahead_ticks: expected an integer in [0, 64], got {p.lookahead_ticks!r}")
    if p.k_i_max < p.k_i_min:
        raise ControllerParamsError(f"k_i_max: {p.k_i_max} below k_i_min {p.k_i_min}")
    if p.f_max_n <= p.f_min_n:
        raise ControllerParamsError("f_max_n: must exceed f_min_n")
    if p.tension_stop_max_n <= p.tension_stop_min_n:
        raise ControllerParamsError("tension_stop_max_n: must exceed tension_stop_min_n")
    if p.num_cables < 1:
        raise ControllerParamsError("num_cables: must be >= 1")
    if not isinstance(p.physics, PhysicalLimits):
        raise ControllerParamsError(f"physics: expected the robot's PhysicalLimits, got {p.physics!r}")
    check_safety_bounds({name: getattr(p, name) for name in (*SAFETY_BOUNDED, "stop_time_s")}, p.physics)
    check_pretension_cap(p.pretension_cap_margin_n, p.physics)


def check_pretension_cap(margin_n: float, physics: PhysicalLimits, where: str = "") -> None:
    """pretension_cap_margin_n in [0, f_max - f'_min) of the robot (0: the PARAMETER_SPECS range): at or above
    f_max - f'_min the cap f_max - margin leaves no room above the force distribution's floor f'_min, the lift
    (floor, margin) would be gone. One line naming the value and the bound."""
    hi = physics.f_max_n - physics.f_min_fd_n
    if not margin_n < hi:
        raise ControllerParamsError(f"{where}pretension_cap_margin_n: {margin_n} not below its physical bound {hi:.6g} "
                                    f"N, f_max - f'_min of robot {physics.robot}: the cap f_max - margin must leave "
                                    "room above the force distribution's floor f'_min")
