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
  configuration (its ``assumptions``).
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

from corhda_kinematics.robot import RobotDescription, check_assumptions, package_config_dir, read_yaml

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
#: lookahead the controller runs with unless told otherwise (bench/bench_lookahead.py, docs/controller.md);
#: in realtime mode under SCHED_FIFO
DEFAULT_LOOKAHEAD_TICKS = 5
#: realtime mode without SCHED_FIFO: another process can hold the CPU for 10-20 ms, so more set-points
#: are kept in flight (bench/bench_realtime.py; force tracking is unchanged in lockstep, docs/realtime.md)
NORMAL_SCHEDULING_LOOKAHEAD_TICKS = 10


def realtime_lookahead_ticks(fifo: bool) -> int:
    """The realtime lookahead's default: DEFAULT_LOOKAHEAD_TICKS with SCHED_FIFO, else
    NORMAL_SCHEDULING_LOOKAHEAD_TICKS."""
    return DEFAULT_LOOKAHEAD_TICKS if fifo else NORMAL_SCHEDULING_LOOKAHEAD_TICKS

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
    "slack_debounce_ticks", "watchdog_ticks", "stop_time_s", "stuck_encoder_ticks", "stuck_encoder_travel_counts",
    "tension_ramp_s", "tension_tolerance_counts", "tension_settle_ticks", "tension_timeout_s",
    "start_tolerance_m", "force_plan_timeout_s",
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
    # --- transport (issue R1): the command answering the state of tick k is for tick k + d ---
    lookahead_ticks: int                  # d
    delay_compensation: str               # DELAY_COMPENSATIONS: FE error corrected by the set-points in flight
    delay_compensation_gain: float        # FE counts per count of correction in flight (1: counted in full)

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
    "f_min_n": ("minimum admissible cable tension [N] (L667)", 0.0, 1e4),
    "f_max_n": ("maximum admissible cable tension [N] (L923)", 0.0, 1e4),
    "fe_error_limit_counts": ("|FE_act - FE_set| stop limit [counts]", 1.0, 1e7),
    "tension_stop_min_n": ("estimated-tension stop limit, low (slack/broken cable) [N]", 0.0, 1e4),
    "tension_stop_max_n": ("estimated-tension stop limit, high [N]", 0.0, 1e5),
    "limit_debounce_ticks": ("ticks a limit must persist before the stop", 1, 10000),
    "slack_debounce_ticks": ("ticks the low-tension estimate must persist before the slack stop", 1, 10000),
    "watchdog_ticks": ("missing drive states tolerated before fault + hold", 1, 100000),
    "stop_time_s": ("controlled-stop deceleration time along the path [s]", 1e-3, 10.0),
    "status_fault_mask": ("drive status-word bits meaning drive fault (corhda_hw_sim: 0x0002)", 0, 0xFFFF),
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
    "stretch_smoothing_s": ("sigma of the zero-phase Gaussian smoothing of the planned elastic stretch [s]",
                            0.0, 0.1),
    "pretension_margin_n": ("pretension scheduling: floor raised by this at full dynamics [N] (0: off)",
                            0.0, 200.0),
    "pretension_floor_n": ("pretension scheduling: constant extra floor over f'_min, held at rest too [N] (0: off)",
                           0.0, 200.0),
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


class ControllerParamsError(ValueError):
    """Bad controller parameter (the message names it)."""


_FIELD_TYPES = {f.name: str(f.type) for f in dataclasses.fields(ControllerParams)}


def controller_config_path(robot_name: str) -> Path:
    return package_config_dir("corhda_control", CONFIG_DIR) / f"{robot_name}.yaml"


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ControllerParamsError(f"{where}: expected a finite number, got {v!r}")
    return v


def _in_range(name: str, v: Any, where: str = "") -> float:
    """``v`` if it is a finite number in the PARAMETER_SPECS range of ``name`` (the error names
    ``where`` + ``name``)."""
    _, lo, hi = PARAMETER_SPECS[name]
    _number(v, f"{where}{name}")
    if lo is not None and v < lo:
        raise ControllerParamsError(f"{where}{name}: {v} below the allowed range (>= {lo})")
    if hi is not None and v > hi:
        raise ControllerParamsError(f"{where}{name}: {v} above the allowed range (<= {hi})")
    return v


def parse_controller_config(raw: Any, source: str = "<dict>") -> ControllerConfig:
    """Validate a parsed controller configuration (raises naming the first bad key)."""
    if not isinstance(raw, Mapping):
        raise ControllerParamsError(f"{source}: top level must be a mapping")
    keys = {"schema_version", "robot", "gains", "baseline_gains", "parameters", "assumptions"}
    if set(raw) - keys:
        raise ControllerParamsError(f"{source}: {sorted(set(raw) - keys)[0]}: unknown key; allowed: {sorted(keys)}")
    if raw.get("schema_version") != 1:
        raise ControllerParamsError(f"{source}: schema_version: expected 1, got {raw.get('schema_version')!r}")
    gains_raw = raw.get("gains")
    if not isinstance(gains_raw, Mapping) or not gains_raw:
        raise ControllerParamsError(f"{source}: gains: expected a mapping end-effector -> gains")
    gains = {}
    for ee, g in gains_raw.items():
        if not isinstance(g, Mapping) or set(g) != set(GAIN_FIELDS):
            raise ControllerParamsError(f"{source}: gains.{ee}: expected exactly {list(GAIN_FIELDS)}")
        gains[str(ee)] = ControllerGains(**{k: float(_in_range(k, g[k], f"{source}: gains.{ee}."))
                                            for k in GAIN_FIELDS})
        if gains[str(ee)].k_i_max < gains[str(ee)].k_i_min:
            raise ControllerParamsError(f"{source}: gains.{ee}.k_i_max: below k_i_min")
    base = raw.get("baseline_gains")
    if not isinstance(base, Mapping) or set(base) != set(BASELINE_KINDS):
        raise ControllerParamsError(f"{source}: baseline_gains: expected exactly {list(BASELINE_KINDS)}")
    baseline = {k: float(_number(base[k], f"{source}: baseline_gains.{k}")) for k in BASELINE_KINDS}
    params = raw.get("parameters")
    if not isinstance(params, Mapping):
        raise ControllerParamsError(f"{source}: parameters: expected a mapping")
    for key in params:
        if key not in CONFIG_PARAMETERS:
            raise ControllerParamsError(f"{source}: parameters.{key}: not a configurable controller parameter; "
                                        f"allowed: {', '.join(CONFIG_PARAMETERS)}")
    values = {}
    for key in CONFIG_PARAMETERS:
        if key not in params:
            raise ControllerParamsError(f"{source}: parameters.{key}: missing")
        v = _in_range(key, params[key], f"{source}: parameters.")
        if _FIELD_TYPES[key] == "int":
            if int(v) != v:
                raise ControllerParamsError(f"{source}: parameters.{key}: expected an integer, got {v!r}")
            v = int(v)
        values[key] = float(v) if _FIELD_TYPES[key] == "float" else v
    assumptions = check_assumptions(raw, ControllerParamsError)
    return ControllerConfig(robot=str(raw.get("robot", "")), gains=MappingProxyType(gains),
                            baseline_gains=MappingProxyType(baseline), parameters=MappingProxyType(values),
                            assumptions=MappingProxyType(assumptions), source=source)


@functools.lru_cache(maxsize=16)
def _load_config(path: Path) -> ControllerConfig:
    return parse_controller_config(read_yaml(path, "controller configuration", ControllerParamsError), str(path))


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
        status_fault_mask=0x0002,         # corhda_hw_sim STATUS_FAULT (bit 1); a bridge maps to it
        pretension_margin_n=0.0,
        pretension_floor_n=0.0,
        pretension_accel_ref_mps2=100.0,
        pretension_smoothing_s=0.02,
        lookahead_ticks=DEFAULT_LOOKAHEAD_TICKS,
        delay_compensation="smith",
        delay_compensation_gain=1.0,
    )
    base.update(_PRESETS[kind])
    if kind in BASELINE_KINDS:
        k_i = cfg.baseline_gains[kind]
        base.update(k_hl=0.0, k_i_min=k_i, k_i_max=k_i, t_v_s=0.0, t_d_s=0.0)
    names = {f.name for f in dataclasses.fields(ControllerParams)}
    for key in overrides:
        if key not in names:
            raise ControllerParamsError(f"{key}: not a controller parameter")
        if key in ("kind", "num_cables"):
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
        _in_range(name, getattr(p, name))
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
