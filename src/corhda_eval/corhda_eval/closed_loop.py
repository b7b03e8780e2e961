"""In-process lockstep closed loop: the corhda_hw_sim plant and the corhda_control core (no DDS).

The ONE closed-loop harness of the project (validation, robustness, commissioning, tests and
benches use it). One tick is what ``hw_sim`` + ``hybrid_controller`` do per 1 ms period: the
controller answers the plant's drive state of tick k with a command stamped for tick k + d
(lookahead ``d``), the command reaches the drive side after a round-trip latency drawn from a
:class:`LatencyModel` (none by default), the drive side applies, each tick, the command
stamped for that tick through :class:`corhda_drive.setpoint_queue.SetpointQueue` (a late
command is extrapolated / held / quick-stopped exactly as hw_sim does), the plant advances
one period and returns the next drive state. With d = 0 and no latency this is the classic
lockstep (the command answering state k drives the period k -> k + 1). Nothing here is
a model of its own: the truth is :class:`corhda_hw_sim.plant.Plant` (a declared mismatch
profile, never the controller's model), the controller is
:class:`corhda_control.core.ControllerCore`, plans come from
:func:`corhda_control.plans.assemble_plan` (the nodes' chain: cable profiles, FD, pair
selection), the indices from :mod:`corhda_eval.metrics` (thesis Eqs. 5.1-5.5).

    loop = LockstepLoop(LoopSpec(kind="hce", ee="ee2", profile="thesis_like"), start_pose=pose)
    loop.tension_up()                                  # start-up tensioning at the start pose
    loop.run_trajectory(Trajectory.waypoints([a, b, a], T, law=BENCH_LAW))
    loop.hold(0.2)
    rec = loop.record()                                # per-tick arrays (LoopRecord)
    rec.indices(rec.window("plan"))                    # thesis id1..id4 per cable

Homing (``LoopSpec.homing``):

``"zero"``          EE at the plant's encoder home pose, cables straight at zero tension, read
                    the encoders (ControllerCore.home_from_state with f = 0), as the
                    controller tests do. Then, if the start pose differs, the EE is placed at
                    the start pose with straight, tension-free cables ("moved there slack");
                    the tensioning phase pulls them to the model's command.
``"pretensioned"``  what the ROS graph of ``scenarios/demo.yaml`` does: hw_sim starts at the
                    home pose pretensioned with ``openloop.static_tensions`` (its simple FD),
                    the controller homes assuming the hold FD (``homing_tensions: hold``).
                    The start pose must be the home pose.

IKC homing (``LoopSpec.ikc_homed_tensioned``, default True) [ASSUMPTION]: the IKC commands
theta = xi (l - f l / k) without the FE compensation, so with offsets from a slack homing
the P-velocity drive spring (20 N/mm at the cable) in series with the cable (~36 N/mm)
keeps only 20-45 % of every planned tension (at the home pose: lower cables ~18 %, upper
~44 %) and the lower cables are below f_min all the time. The
thesis's IKC errors (Tables 5.18-5.37: 10-60 %, cables 1-4 often taut) fit an IKC whose
offsets were taken with the robot tensioned at the home pose: the offsets then hold the
FE of the hold FD at the home pose, and the errors come from how the tensions and the
drive torques change between the home pose and along the path. False gives the
slack-homed IKC.

The slack stop of the safety layer is armed for the force-controlled kinds and disarmed
for the IKC ones by default (``LoopSpec.slack_stop``, the controller parameter
``slack_stop``), as in the controller's own baseline comparisons: the IKC's slack cables are
the point. :meth:`LoopRecord.estimate_stop_row` replays the armed rule (threshold and
debounce of the run's controller parameters) on a recorded estimate.

The thesis scheme as written is its own controller kind (``hce_thesis``), reported beside
the improved ``hce`` (docs/controller.md).

:class:`TwoWinchBench` couples two winch chains of :class:`corhda_hw_sim.rig.WinchRig` (truth
drive, friction, noise and cable model of a plant profile) through one EE point mass, the
vertical two-winch test bench of thesis section 5.2 (robot description ``bench2``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from corhda_control.core import ControllerCore
from corhda_control.drive_link import DriveLink, LinkCommand
from corhda_control.executor import ForcePlan, TrajectoryPlan
from corhda_control.params import POSITION_ONLY_KINDS, ControllerParams, controller_params
from corhda_control.plans import (
    BuiltPlan,
    PlanAssemblyError,
    assemble_plan,
    cable_motion,
    executable_plan,
    hold_reference,
    hold_tensions,
)
from corhda_control.safety import State, debounced_low_row
from corhda_drive import setpoint_queue as sq
from corhda_drive.drive_io import DriveCommand, DriveState
from corhda_eval import metrics
from corhda_fd.pair_selection import PairSelector
from corhda_hw_sim.cable import unstretched_for_tension
from corhda_hw_sim.openloop import point_to_point, static_tensions
from corhda_hw_sim.plant import Plant
from corhda_hw_sim.profiles import PlantProfile, load_profile
from corhda_hw_sim.rig import WinchRig
from corhda_kinematics.ik import inverse_kinematics
from corhda_kinematics.motion_laws import MotionLaw
from corhda_kinematics.robot import RobotDescription, load_robot

#: per-tick phase labels of a :class:`LoopRecord`
PHASE_TENSIONING, PHASE_HOLD, PHASE_PLAN = 0, 1, 2
#: controller states as integer codes (index into this tuple)
STATE_CODES = tuple(s.value for s in State)
HOMING_MODES = ("zero", "pretensioned")
#: per-row drive-side events (index into this tuple), corhda_drive.setpoint_queue
DRIVE_EVENTS = (sq.APPLIED, sq.IDLE, sq.EXTRAPOLATED, sq.HELD, sq.QUICK_STOP, sq.STOPPING)


class ClosedLoopError(RuntimeError):
    """The closed loop cannot do what was asked (the message says why)."""


# ----------------------------------------------------------------------------------------
# trajectories


@dataclass(frozen=True)
class Trajectory:
    """Planned EE motion of O' sampled at the control period: poses (N, 6), twist (N, 6)
    [p_dot, omega (fixed frame)], accel (N, 6) [p_ddot, omega_dot]."""

    poses: np.ndarray
    twist: np.ndarray
    accel: np.ndarray
    period_s: float = 1e-3
    name: str = ""

    def __post_init__(self) -> None:
        p = np.asarray(self.poses, dtype=float)
        if p.ndim != 2 or p.shape[1] != 6 or p.shape[0] < 2:
            raise ValueError(f"poses: expected (N >= 2, 6), got {p.shape}")
        for nm in ("twist", "accel"):
            a = np.asarray(getattr(self, nm), dtype=float)
            if a.shape != p.shape:
                raise ValueError(f"{nm}: shape {a.shape}, expected {p.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{nm}: contains non-finite values")
        if not np.all(np.isfinite(p)):
            raise ValueError("poses: contains non-finite values")
        if not (math.isfinite(self.period_s) and self.period_s > 0):
            raise ValueError(f"period_s: {self.period_s} must be > 0")

    @classmethod
    def from_plan(cls, plan, name: str = "") -> Trajectory:
        """From a :class:`corhda_kinematics.planner.Plan` (pick-and-place cycle)."""
        return cls(np.asarray(plan.pose), np.asarray(plan.twist), np.asarray(plan.accel), float(plan.period_s),
                   name)

    @classmethod
    def waypoints(cls, waypoints, durations_s, law: MotionLaw | None = None, dwell_s: float = 0.0,
                  period_s: float = 1e-3, name: str = "") -> Trajectory:
        """Rest-to-rest segments through pose waypoints (corhda_hw_sim.openloop.point_to_point:
        every pose coordinate follows ``law`` (default 3-4-5), Euler angles interpolated linearly,
        omega = H(eps) eps_dot). Durations are rounded to whole periods first, so that the
        samples, spaced by the period, and the derivatives, scaled by the duration, agree."""
        n_wp = np.asarray(waypoints).shape[0]
        dur = np.broadcast_to(np.asarray(durations_s, dtype=float), (max(n_wp - 1, 1),))
        dur = np.maximum(np.rint(dur / period_s), 1.0) * period_s
        pt = point_to_point(waypoints, dur, period_s, law=law, dwell_s=dwell_s)
        return cls(pt.poses, pt.twists, pt.accels, period_s, name)

    @classmethod
    def hold(cls, pose, duration_s: float, period_s: float = 1e-3, name: str = "") -> Trajectory:
        n = max(int(round(duration_s / period_s)), 1) + 1
        p = np.repeat(np.asarray(pose, dtype=float).reshape(1, 6), n, axis=0)
        z = np.zeros_like(p)
        return cls(p, z, z.copy(), period_s, name)

    @property
    def num_samples(self) -> int:
        return int(np.asarray(self.poses).shape[0])

    @property
    def duration_s(self) -> float:
        return (self.num_samples - 1) * self.period_s

    def then(self, other: Trajectory, tol_m: float = 1e-9) -> Trajectory:
        """Concatenation; ``other`` must start where this one ends (its first sample is dropped)."""
        if abs(other.period_s - self.period_s) > 1e-12:
            raise ValueError("then: trajectories with different periods")
        gap = float(np.max(np.abs(np.asarray(other.poses[0]) - np.asarray(self.poses[-1]))))
        if gap > tol_m:
            raise ValueError(f"then: the second trajectory starts {gap:.3g} away from the end of the first")
        cat = [np.concatenate([np.asarray(a), np.asarray(b)[1:]]) for a, b in
               ((self.poses, other.poses), (self.twist, other.twist), (self.accel, other.accel))]
        return Trajectory(*cat, period_s=self.period_s, name=self.name or other.name)

    def peaks(self) -> dict[str, float]:
        """Peak EE (O') speed and acceleration, and peak |omega| [m/s, m/s^2, rad/s]."""
        tw, ac = np.asarray(self.twist), np.asarray(self.accel)
        return {"v_mps": float(np.linalg.norm(tw[:, :3], axis=1).max()),
                "a_mps2": float(np.linalg.norm(ac[:, :3], axis=1).max()),
                "omega_radps": float(np.linalg.norm(tw[:, 3:], axis=1).max())}


# ----------------------------------------------------------------------------------------
# the transport between controller and drives


#: PROVISIONAL round-trip latency (state -> controller -> command) until samples measured
#: through ROS are committed: lognormal through the platform notes' 1 kHz ping-pong numbers
#: between two rclpy processes (SingleThreadedExecutor), p50 0.80-1.07 ms and p99 3.5-4.7 ms;
#: the mid-points 0.93 ms and 4.1 ms set the median and the spread.
PROVISIONAL_RTT_P50_S = 0.93e-3
PROVISIONAL_RTT_P99_S = 4.1e-3
_Z99 = 2.3263478740408408          # standard normal 99th percentile


@dataclass(frozen=True)
class LatencyModel:
    """Round-trip latencies [s] from the drive state of tick k to its command reaching the
    drive side, drawn i.i.d. from ``samples_s`` (measured round trips) with a seeded RNG."""

    samples_s: np.ndarray
    source: str
    seed: int = 0

    def __post_init__(self) -> None:
        a = np.asarray(self.samples_s, dtype=float).ravel()
        if a.size == 0 or not np.all(np.isfinite(a)) or np.any(a < 0.0):
            raise ValueError(f"latency samples ({self.source}): need >= 1 finite value >= 0 s")
        object.__setattr__(self, "samples_s", a)

    @classmethod
    def provisional(cls, seed: int = 0, n: int = 20000) -> LatencyModel:
        """The clearly provisional distribution of the platform notes (see the constants)."""
        sigma = math.log(PROVISIONAL_RTT_P99_S / PROVISIONAL_RTT_P50_S) / _Z99
        rng = np.random.default_rng(np.random.SeedSequence([12345, n]))
        samples = PROVISIONAL_RTT_P50_S * np.exp(sigma * rng.standard_normal(n))
        return cls(samples, "PROVISIONAL lognormal (platform notes: RTT p50 0.93 ms, p99 4.1 ms)", seed)

    @classmethod
    def from_file(cls, path, seed: int = 0) -> LatencyModel:
        """Measured round trips in seconds: ``.npy`` or text (one value per line or comma separated)."""
        from pathlib import Path

        path = Path(path)
        try:
            if path.suffix == ".npy":
                a = np.load(path)
            else:
                a = np.array([float(x) for x in path.read_text().replace(",", " ").split()])
        except (OSError, ValueError) as exc:
            raise ValueError(f"latency samples {path}: cannot read ({exc})") from exc
        return cls(a, f"measured round trips from {path.name} ({np.size(a)} samples)", seed)

    @classmethod
    def from_bag(cls, bag, num_cables: int, seed: int = 0, source: str = "") -> LatencyModel:
        """The round trips a run measured through ROS: DriveState.command_round_trip_us of every
        tick whose command arrived (drive state published -> its command queued at the drive)."""
        from pathlib import Path

        from corhda_eval.report import load_run

        run = load_run(bag, num_cables)
        rt = np.asarray(run.ds_round_trip_us if run.ds_round_trip_us is not None else [], dtype=float)
        rt = rt[rt > 0.0]
        if rt.size == 0:
            raise ValueError(f"latency samples {bag}: no measured round trip in its drive states")
        return cls(rt * 1e-6, source or f"measured round trips of {Path(bag).name} ({rt.size} samples)", seed)

    @classmethod
    def zero(cls) -> LatencyModel:
        return cls(np.zeros(1), "zero latency (lockstep)")

    def percentiles_ms(self) -> dict[str, float]:
        q = np.percentile(self.samples_s, [50, 99]) * 1e3
        return {"p50_ms": float(q[0]), "p99_ms": float(q[1]), "max_ms": float(self.samples_s.max() * 1e3)}


# ----------------------------------------------------------------------------------------
# the loop


@dataclass(frozen=True)
class LoopSpec:
    """One closed-loop configuration: controller kind, EE, truth profile, homing, FD limit."""

    kind: str = "hce"
    ee: str = "ee2"
    profile: str | PlantProfile = "thesis_like"
    robot: str | RobotDescription = "corhda"
    fd_f_min_n: float | None = None          # FD lower limit f'_min (None: robot's; 50 N: Table 5.17 IKC)
    homing: str = "zero"
    slack_stop: bool | None = None           # None: armed unless IKC
    tension_ramp_s: float = 0.4
    controller_overrides: Mapping[str, Any] = field(default_factory=dict)
    truth_every_ticks: int = 5               # ground-truth pose/motor sampling decimation
    backend: str = "auto"
    ikc_homed_tensioned: bool = True         # IKC kinds: homing offsets absorb FE_set of the hold FD at home
    lookahead_ticks: int | None = None       # None: the controller's default (ControllerParams)
    latency: LatencyModel | None = None      # None: zero latency
    drive_queue: bool = True                 # drive side through SetpointQueue (False: command -> plant)

    def __post_init__(self) -> None:
        if self.homing not in HOMING_MODES:
            raise ValueError(f"homing: expected one of {HOMING_MODES}, got {self.homing!r}")
        if int(self.truth_every_ticks) < 1:
            raise ValueError("truth_every_ticks: must be >= 1")
        if self.fd_f_min_n is not None and not (math.isfinite(self.fd_f_min_n) and self.fd_f_min_n >= 0):
            raise ValueError(f"fd_f_min_n: {self.fd_f_min_n} must be a finite value >= 0")
        if self.lookahead_ticks is not None and int(self.lookahead_ticks) < 0:
            raise ValueError(f"lookahead_ticks: {self.lookahead_ticks} must be >= 0")
        if self.latency is not None and not self.drive_queue and float(np.max(self.latency.samples_s)) > 0.0:
            raise ValueError("latency needs the drive queue (drive_queue=True)")

    @property
    def profile_name(self) -> str:
        return self.profile.name if isinstance(self.profile, PlantProfile) else str(self.profile)


class _Recorder:
    """Per-tick buffers (lists of (m,) rows, stacked once at the end)."""

    FIELDS = ("f_true", "f_cell", "f_des", "f_est", "fe_set", "fe_act", "tau_des", "tau_meas", "h", "fc",
              "v_plan", "a_plan", "pose_plan", "cmd", "v_ff", "vel")

    def __init__(self) -> None:
        self.rows: dict[str, list[np.ndarray]] = {k: [] for k in self.FIELDS}
        self.tick: list[int] = []
        self.phase: list[int] = []
        self.plan: list[int] = []
        self.sample: list[int] = []
        self.state: list[int] = []
        self.drive_event: list[int] = []
        self.truth_tick: list[int] = []
        self.pose_true: list[np.ndarray] = []
        self.motor_speed: list[np.ndarray] = []
        self.motor_torque: list[np.ndarray] = []


@dataclass(frozen=True)
class LoopRecord:
    """Everything recorded per tick (K ticks, m cables; cable i+1 in column i).

    ``f_true`` true tensions (plant), ``f_cell`` load cells (truth + noise), ``f_des`` desired
    (force plan / hold FD / tensioning ramp), ``f_est`` the controller's FE-based estimate,
    ``fe_set``/``fe_act`` [counts], ``tau_des`` model torque (Eq. 3.1) and ``tau_meas`` measured
    torque [N m], ``h`` blend (Eq. 3.9), ``fc`` FC targets of the reference, ``v_plan``/``a_plan``
    planned l_dot/l_ddot, ``pose_plan`` reference pose. Ground truth every
    ``truth_every_ticks``: ``truth_index`` (row of the per-tick arrays), ``pose_true``,
    ``motor_speed_radps``, ``motor_torque_nm`` (noise-free). ``drive_event`` what the drive
    side did in the period the row's command starts (index into :data:`DRIVE_EVENTS`);
    ``transport`` its counters (:class:`corhda_drive.setpoint_queue.QueueCounters`), the
    lookahead and the latency source. ``stop_threshold_n``/``stop_debounce_ticks`` are the
    slack-stop rule of the run's controller parameters.
    """

    period_s: float
    kind: str
    ee: str
    profile: str
    f_min_n: float
    f_max_n: float
    stop_threshold_n: float
    stop_debounce_ticks: int
    transport: dict
    tick: np.ndarray
    phase: np.ndarray
    plan: np.ndarray             # index into plan_ids, -1 when no plan
    plan_ids: tuple[str, ...]
    sample: np.ndarray
    state: np.ndarray            # index into STATE_CODES
    drive_event: np.ndarray      # index into DRIVE_EVENTS
    f_true: np.ndarray
    f_cell: np.ndarray
    f_des: np.ndarray
    f_est: np.ndarray
    fe_set: np.ndarray
    fe_act: np.ndarray
    tau_des: np.ndarray
    tau_meas: np.ndarray
    h: np.ndarray
    fc: np.ndarray
    v_plan: np.ndarray
    a_plan: np.ndarray
    pose_plan: np.ndarray
    cmd: np.ndarray              # the command the drive applied in the row's period [counts]
    v_ff: np.ndarray             # its velocity feed-forward [counts/s]
    vel: np.ndarray              # the measured motor velocity of the row's drive state [counts/s]
    truth_index: np.ndarray
    pose_true: np.ndarray
    motor_speed_radps: np.ndarray
    motor_torque_nm: np.ndarray
    events: tuple[tuple[int, str, str, str], ...]     # (row, plan_id, status, reason)
    faults: tuple[tuple[int, str], ...]               # (row, reason), first occurrence

    @property
    def num_ticks(self) -> int:
        return int(self.tick.shape[0])

    @property
    def t_s(self) -> np.ndarray:
        return np.arange(self.num_ticks) * self.period_s

    def window(self, what: str | Sequence[str] = "plan") -> np.ndarray:
        """Boolean row mask: "plan" (any plan executing), "hold", "tensioning", or plan ids."""
        if isinstance(what, str) and what in ("plan", "hold", "tensioning"):
            code = {"plan": PHASE_PLAN, "hold": PHASE_HOLD, "tensioning": PHASE_TENSIONING}[what]
            return self.phase == code
        ids = [what] if isinstance(what, str) else list(what)
        want = [self.plan_ids.index(p) for p in ids if p in self.plan_ids]
        if len(want) != len(ids):
            missing = [p for p in ids if p not in self.plan_ids]
            raise KeyError(f"no plan {missing[0]!r} in this record (have {list(self.plan_ids)})")
        return np.isin(self.plan, want) & (self.phase == PHASE_PLAN)

    def indices(self, mask: np.ndarray | None = None, source: str = "cells",
                f_min_n: float | None = None) -> metrics.TensionIndices:
        """Thesis indices id1..id5 (Eqs. 5.1-5.5) per cable over ``mask`` rows; ``source`` "cells"
        (load cells, as the thesis measured) or "true"; limits f_min (default 20 N) and f_max."""
        mask = np.ones(self.num_ticks, bool) if mask is None else np.asarray(mask, bool)
        f = {"cells": self.f_cell, "true": self.f_true}[source]
        return metrics.tension_indices(f[mask], self.f_des[mask], self.f_min_n if f_min_n is None else f_min_n,
                                       self.f_max_n)

    def fc_cables(self, mask: np.ndarray | None = None) -> np.ndarray:
        """(m,) cables force-controlled at some row of ``mask``."""
        mask = np.ones(self.num_ticks, bool) if mask is None else np.asarray(mask, bool)
        return self.fc[mask].any(axis=0) if mask.any() else np.zeros(self.fc.shape[1], bool)

    def min_tension(self, mask: np.ndarray | None = None, source: str = "true") -> np.ndarray:
        mask = np.ones(self.num_ticks, bool) if mask is None else np.asarray(mask, bool)
        f = {"cells": self.f_cell, "true": self.f_true, "estimate": self.f_est}[source]
        return metrics.min_tension(f[mask])

    def time_below(self, f_min_n: float, mask: np.ndarray | None = None, source: str = "true") -> np.ndarray:
        mask = np.ones(self.num_ticks, bool) if mask is None else np.asarray(mask, bool)
        f = {"cells": self.f_cell, "true": self.f_true, "estimate": self.f_est}[source]
        return metrics.time_below(self.t_s[mask], f[mask], f_min_n)

    def first_fault(self) -> tuple[int, str] | None:
        return self.faults[0] if self.faults else None

    def starved_ticks(self, mask: np.ndarray | None = None) -> int:
        """Rows in ``mask`` whose period the drive side ran without its own command."""
        mask = np.ones(self.num_ticks, bool) if mask is None else np.asarray(mask, bool)
        starved = np.isin(self.drive_event, [DRIVE_EVENTS.index(e) for e in (sq.EXTRAPOLATED, sq.HELD,
                                                                            sq.QUICK_STOP, sq.STOPPING)])
        return int(np.count_nonzero(starved & mask))

    def estimate_stop_row(self, threshold_n: float | None = None, debounce_ticks: int | None = None,
                          mask: np.ndarray | None = None) -> tuple[int, int] | None:
        """First (row, cable index) where the FE-based estimate stays below the threshold for the
        debounce (default: the run's slack-stop parameters), i.e. where the armed stop trips."""
        mask = np.ones(self.num_ticks, bool) if mask is None else np.asarray(mask, bool)
        thr = self.stop_threshold_n if threshold_n is None else threshold_n
        n = self.stop_debounce_ticks if debounce_ticks is None else int(debounce_ticks)
        return debounced_low_row(np.where(mask[:, None], self.f_est, np.inf), thr, n)

    def truth_rows(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Indices into pose_true/motor_* whose row lies in ``mask``."""
        if mask is None:
            return np.arange(self.truth_index.shape[0])
        return np.flatnonzero(np.asarray(mask, bool)[self.truth_index])

    def pose_error_mm(self, mask: np.ndarray | None = None) -> np.ndarray:
        """|p_true - p_plan| of O' at the truth samples inside ``mask`` [mm]."""
        j = self.truth_rows(mask)
        return metrics.position_error_mm(self.pose_plan[self.truth_index[j], :3], self.pose_true[j, :3])


def _drive_state(s: DriveState, cells: np.ndarray | None) -> DriveState | None:
    """What reaches the controller: nothing for a dropped state; load cells for HC-f only."""
    if s.dropped:
        return None
    return DriveState.of(s, load_cells_n=cells)


class _LoopBase:
    """The tick, the recording and the plan bookkeeping shared by the 6-DOF loop and the bench."""

    robot: RobotDescription
    core: ControllerCore
    params: ControllerParams
    m: int
    period: float

    def _init_transport(self, latency: LatencyModel | None, drive_queue: bool) -> None:
        """Controller side: the node's DriveLink (sequencing, gap fill, priming); drive side:
        SetpointQueue (as hw_sim) fed by the link's commands arriving after their latency."""
        self.latency = latency
        self._rng_latency = np.random.default_rng(0 if latency is None else latency.seed)
        self.queue = sq.SetpointQueue(self.m, self.period, **sq.drive_limits(self.robot, self.period)) \
            if drive_queue else None
        self._in_flight: list[tuple[float, int, DriveCommand]] = []
        self._t = 0.0
        #: False: the link to the drive side is down (commands and drive paths are lost; fault injection)
        self.link_up = True
        # lockstep (the plant waits for nothing but the harness does not lose states): gap limit as the node's
        self.link = DriveLink(self.core, int(self.params.lookahead_ticks), lockstep=True,
                              gap_limit=2 * int(self.params.watchdog_ticks), home=self._home_link, auto_enable=False)
        self._answered: int | None = None       # the tick of the drive state the link last took
        self._direct: DriveCommand | None = None  # drive_queue=False: the newest command, straight to the plant

    def _home_link(self, state: DriveState) -> str:
        """Homing of the link's first state (LoopSpec.homing "pretensioned": the node's homing with the
        hold FD); the harness's other homings run before the link starts (:meth:`_link_homed`)."""
        # the node's homing_tensions "hold": the hold FD itself (not the lifted hold reference)
        self.core.home_from_state(state, self._hold_fd(self.core.executor.hold.pose))
        return ""

    def _link_homed(self) -> None:
        """The harness homed the core itself: the link takes the next state as the stream's first
        answered one (no homing, no priming)."""
        self.link.homed, self.link.epoch = True, 0

    def _reset_transport(self, state: DriveState, hold: DriveCommand) -> None:
        """(Re)start the drive side at the plant's present tick with the drives holding."""
        self._in_flight = []
        self._t = float(state.tick) * self.period
        if self.queue is not None:
            self.queue.reset(int(state.tick), hold)

    def _answer(self, state: DriveState | None) -> None:
        """The controller side of one period: the link takes the drive state (None: it was lost on
        the way and never arrives; the link fills the gap with the next one)."""
        if state is not None and state.tick != self._answered:
            self.link.on_state(state, now=float(state.tick) * self.period)   # sim time as the link's clock
            self._answered = state.tick

    def _to_drive(self, tick: int) -> tuple[DriveCommand, int]:
        """Deliver what the link sent; return what the drive applies during ``tick``'s period."""
        out = self.link.pop_outbox()
        if self.queue is None:
            for item in out:
                if isinstance(item, LinkCommand):
                    self._direct = item.command
            if self._direct is None:
                raise ClosedLoopError("controller sent no command (no drive state answered)")
            return self._direct, 0
        if not self.link_up:
            applied, event = self.queue.take(tick)
            return applied, DRIVE_EVENTS.index(event)
        now = tick * self.period
        for item in out:
            if not isinstance(item, LinkCommand):
                self.queue.add_path(item)
                continue
            delay = 0.0 if self.latency is None else float(self._rng_latency.choice(self.latency.samples_s))
            if delay == 0.0 and not self._in_flight:          # lockstep fast path
                self.queue.push(item.tick, item.command)
            else:
                self._in_flight.append((now + delay, item.tick, item.command))
        if self._in_flight:
            arrived = [x for x in self._in_flight if x[0] <= now + 1e-12]
            self._in_flight = [x for x in self._in_flight if x[0] > now + 1e-12]
            for _, st, c in sorted(arrived, key=lambda x: x[0]):
                self.queue.push(st, c)
        applied, event = self.queue.take(tick)
        return applied, DRIVE_EVENTS.index(event)

    def transport_summary(self) -> dict:
        out = {"lookahead_ticks": int(self.params.lookahead_ticks),
               "latency": "zero" if self.latency is None else self.latency.source}
        if self.queue is not None:
            out.update(self.queue.counters.as_dict())
        return out

    def _init_loop(self, kind: str, ee: str, profile: str, truth_every: int) -> None:
        self.kind, self.ee, self.profile_name = kind, ee, profile
        self._truth_every = int(truth_every)
        self._rec = _Recorder()
        self._plan_ids: list[str] = []
        self._events: list[tuple[int, str, str, str]] = []
        self._faults: list[tuple[int, str]] = []
        self._row = 0
        self._plan_counter = 0
        self._state: DriveState | None = None
        self._status_by_plan: dict[str, tuple[str, str]] = {}
        self._zeros = np.zeros(self.m)
        self._need_cells = kind == "hcf"

    # plant hooks -------------------------------------------------------------------------
    def _plant_step(self, cmd: DriveCommand) -> DriveState:  # pragma: no cover - abstract
        raise NotImplementedError

    def _plant_tick(self) -> int:  # pragma: no cover - abstract
        raise NotImplementedError

    def _plant_tensions(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _plant_cells(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _plant_truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    # the tick ----------------------------------------------------------------------------
    def _capture(self, s: DriveState) -> None:
        """Take the plant's drive state at the end of a period and the truth at that instant."""
        cells = self._plant_cells()
        self._state = _drive_state(s, cells if self._need_cells else None)
        self._vel = self._zeros if s.velocity_counts_per_s is None else np.asarray(s.velocity_counts_per_s, float)
        self._meas = (self._plant_tensions(), cells, np.asarray(s.torque_nm, dtype=float))

    def step(self, n: int = 1) -> None:
        """Run ``n`` lockstep ticks, recording each.

        Row r holds what happens at the instant t_r: the controller's reference for that tick
        (plan sample k), its FE-based estimate from the drive state sampled at t_r, and the
        plant's truth at t_r (tensions, load cells, measured torque; pose and motors every
        ``truth_every_ticks``). The command of row r then drives the period t_r -> t_r+1.
        """
        core, rec = self.core, self._rec
        rows = rec.rows
        for _ in range(int(n)):
            self._answer(self._state)
            if self.link.ticks == 0:
                raise ClosedLoopError("controller returned no command (no drive state seen)")
            applied, event = self._to_drive(self._plant_tick())
            ref = core.ref or core.executor.hold          # disabled before the first enable: the hold
            st = core.state
            f_true, cells, tau_meas = self._meas
            rec.tick.append(self._row)
            if st is State.TENSIONING:
                ph = PHASE_TENSIONING
            elif ref.moving:
                ph = PHASE_PLAN
            else:
                ph = PHASE_HOLD
            rec.phase.append(ph)
            pid = ref.plan_id
            if pid is None:
                rec.plan.append(-1)
            else:
                if pid not in self._plan_ids:
                    self._plan_ids.append(pid)
                rec.plan.append(self._plan_ids.index(pid))
            rec.sample.append(int(ref.sample))
            rec.state.append(STATE_CODES.index(st.value))
            rec.drive_event.append(event)
            rows["f_true"].append(f_true)
            rows["f_cell"].append(cells)
            rows["f_des"].append(ref.tensions_n)
            rows["f_est"].append(core.tension_est)
            rows["fe_set"].append(ref.fe_set_counts)
            rows["fe_act"].append(core.fe_act)
            rows["tau_des"].append(ref.torque_nm)
            rows["tau_meas"].append(tau_meas)
            rows["h"].append(core.law.h.copy())
            rows["fc"].append(np.asarray(ref.fc_mask, dtype=bool))
            rows["v_plan"].append(ref.rates_mps)
            rows["a_plan"].append(ref.accels_mps2)
            rows["pose_plan"].append(ref.pose)
            rows["cmd"].append(applied.position_counts)
            rows["v_ff"].append(applied.velocity_ff_counts_per_s)
            rows["vel"].append(self._vel)
            if self._row % self._truth_every == 0:
                pose, speed, torque = self._plant_truth()
                rec.truth_tick.append(self._row)
                rec.pose_true.append(pose)
                rec.motor_speed.append(speed)
                rec.motor_torque.append(torque)
            for ev in core.pop_events():
                self._events.append((self._row, ev.plan_id, ev.status, ev.reason))
                self._status_by_plan[ev.plan_id] = (ev.status, ev.reason)
            if core.faults:
                for r in core.faults:
                    if all(r != x for _, x in self._faults):
                        self._faults.append((self._row, r))
            self._row += 1
            state = self._plant_step(applied)
            if self.queue is not None:           # the drive side's status bits, as hw_sim sets them
                state = self.queue.with_status(state, DRIVE_EVENTS[event])
            self._capture(state)

    def tension_up(self, timeout_s: float = 12.0, settle_s: float = 0.1) -> None:
        """enable() and tick until ACTIVE (the start-up tensioning of the safety layer), then hold
        ``settle_s``. Raises ClosedLoopError on a fault or time-out."""
        self.core.enable()
        k, limit = 0, int(timeout_s / self.period)
        while self.core.state is State.TENSIONING:
            self.step(25)
            k += 25
            if k > limit:
                raise ClosedLoopError(f"tensioning did not finish in {timeout_s} s")
        if self.core.state is not State.ACTIVE:
            raise ClosedLoopError(f"tensioning failed: {'; '.join(self.core.faults)}")
        self.step(int(round(settle_s / self.period)))

    # plans -------------------------------------------------------------------------------
    def _next_id(self, plan_id: str | None) -> str:
        self._plan_counter += 1
        return plan_id or f"plan{self._plan_counter}"

    def submit_built(self, built_traj: TrajectoryPlan, built_force: ForcePlan) -> bool:
        ok = self.core.submit_trajectory(built_traj)
        return self.core.submit_force_plan(built_force) and ok

    def run_until_done(self, plan_ids: Iterable[str], max_ticks: int) -> dict[str, tuple[str, str]]:
        """Tick until every plan of ``plan_ids`` finished/stopped/rejected/aborted, or ``max_ticks``."""
        ids = list(plan_ids)
        final = ("finished", "stopped", "rejected", "aborted")
        k = 0
        while k < max_ticks:
            if all(self._status_by_plan.get(p, ("", ""))[0] in final for p in ids):
                break
            self.step(10)
            k += 10
        return {p: self._status_by_plan.get(p, ("timeout", f"not done after {max_ticks} ticks")) for p in ids}

    def hold(self, seconds: float) -> None:
        self.step(int(round(seconds / self.period)))

    def record(self) -> LoopRecord:
        r = self._rec
        m = self.m

        def stack(name: str, dtype=float) -> np.ndarray:
            rows = r.rows[name]
            return np.array(rows, dtype=dtype) if rows else np.zeros((0, m if name != "pose_plan" else 6), dtype)

        t = self.robot.tension
        return LoopRecord(
            period_s=self.period, kind=self.kind, ee=self.ee, profile=self.profile_name,
            f_min_n=float(t.f_min_n), f_max_n=float(t.f_max_n),
            stop_threshold_n=float(self.params.tension_stop_min_n),
            stop_debounce_ticks=int(self.params.slack_debounce_ticks), transport=self.transport_summary(),
            tick=np.array(r.tick, dtype=np.int64), phase=np.array(r.phase, dtype=np.int8),
            plan=np.array(r.plan, dtype=np.int32), plan_ids=tuple(self._plan_ids),
            sample=np.array(r.sample, dtype=np.int64), state=np.array(r.state, dtype=np.int8),
            drive_event=np.array(r.drive_event, dtype=np.int8),
            f_true=stack("f_true"), f_cell=stack("f_cell"), f_des=stack("f_des"), f_est=stack("f_est"),
            fe_set=stack("fe_set"), fe_act=stack("fe_act"), tau_des=stack("tau_des"), tau_meas=stack("tau_meas"),
            h=stack("h"), fc=stack("fc", bool), v_plan=stack("v_plan"), a_plan=stack("a_plan"),
            pose_plan=stack("pose_plan"), cmd=stack("cmd"), v_ff=stack("v_ff"), vel=stack("vel"),
            truth_index=np.array(r.truth_tick, dtype=np.int64),
            pose_true=np.array(r.pose_true).reshape(-1, 6),
            motor_speed_radps=np.array(r.motor_speed).reshape(-1, m),
            motor_torque_nm=np.array(r.motor_torque).reshape(-1, m),
            events=tuple(self._events), faults=tuple(self._faults),
        )


def loop_params(robot: RobotDescription, kind: str, ee: str | None, tension_ramp_s: float,
                slack_stop: bool | None, lookahead_ticks: int | None,
                overrides: Mapping[str, Any]) -> ControllerParams:
    """The controller parameters of a run: the kind's, the harness's tensioning ramp, the slack
    stop (None: armed unless position-only kind) and the lookahead, then ``overrides``."""
    over = dict(overrides)
    over.setdefault("tension_ramp_s", tension_ramp_s)
    over.setdefault("slack_stop", kind not in POSITION_ONLY_KINDS if slack_stop is None else bool(slack_stop))
    if lookahead_ticks is not None:
        over.setdefault("lookahead_ticks", int(lookahead_ticks))
    return controller_params(robot, kind, ee=ee, **over)


class LockstepLoop(_LoopBase):
    """CORHDA (6 DOF): :class:`corhda_hw_sim.plant.Plant` + :class:`ControllerCore` in lockstep."""

    def __init__(self, spec: LoopSpec, start_pose=None) -> None:
        self.spec = spec
        self.robot = robot = spec.robot if isinstance(spec.robot, RobotDescription) else load_robot(spec.robot)
        self.m = robot.num_cables
        self.period = float(robot.period_s)
        self.profile = load_profile(spec.profile)
        if self.profile.robot.num_cables != self.m:
            raise ClosedLoopError(f"profile {self.profile.name!r} has {self.profile.robot.num_cables} cables, "
                                  f"robot {self.m}")
        self.plant = Plant(self.profile, ee=spec.ee, backend=spec.backend)
        self.selector = PairSelector.from_robot(robot, use_index=False)
        self.params = loop_params(robot, spec.kind, spec.ee, spec.tension_ramp_s, spec.slack_stop,
                                  spec.lookahead_ticks, spec.controller_overrides)
        ee = spec.ee
        self.core = ControllerCore(robot, self.params, hold_fd=self._hold_fd, ee=spec.ee)
        self._init_loop(spec.kind, ee, self.profile.name, spec.truth_every_ticks)
        self._init_transport(spec.latency, spec.drive_queue)
        self.last_pair: tuple[int, int] | None = None
        home = np.asarray(self.profile.encoder.home_pose, dtype=float)
        start = home if start_pose is None else np.asarray(start_pose, dtype=float).reshape(6)
        fe_home = np.zeros(self.m)
        if spec.homing == "pretensioned":
            if np.max(np.abs(start - home)) > 1e-9:
                raise ClosedLoopError("homing 'pretensioned' starts at the plant's home pose (like the ROS graph)")
            f0 = static_tensions(self.plant.robot, self.plant.body, home)
            s0 = self.plant.reset(home, f0)
            self._set_hold(home)
            fe_home = self.core.executor.hold.fe_set_counts.copy()
        else:
            s0 = self.plant.reset(home, None)
            self._set_hold(home)
            st = _drive_state(s0, self.plant.load_cells())
            self.core.tick(st)
            self.core.home_from_state(st, 0.0)
            fe_home = self.core.executor.hold.fe_set_counts.copy()
            if np.max(np.abs(start - home)) > 0.0:
                s0 = self.plant.reset(start, None)
                self._set_hold(start)
                st = _drive_state(s0, self.plant.load_cells())
                self.core.tick(st)
        self._capture(s0)
        self._reset_transport(s0, self.plant.hold_command())
        if spec.homing == "pretensioned":
            self._answer(self._state)        # as the node: the link homes from the first drive state
        else:
            self._link_homed()
        if spec.ikc_homed_tensioned and not self.params.fe_compensation:
            # [ASSUMPTION] an IKC homed with the cables tensioned at the home pose: its offsets
            # hold the drive set-points there, i.e. they absorb the FE of the hold FD at home
            # (else the drive spring eats ~2/3 of every tension, see the module docstring).
            self.core.set_homing(self.core.offset - fe_home)
        self.start_pose = start

    def _hold_fd(self, pose) -> np.ndarray:
        try:
            return hold_tensions(self.robot, self.spec.ee, pose)
        except PlanAssemblyError as exc:
            raise ClosedLoopError(str(exc)) from exc

    def _set_hold(self, pose) -> None:
        try:
            h = hold_reference(self.robot, self.spec.ee, self.selector, pose, initial_pair=self.last_pair)
        except PlanAssemblyError as exc:
            raise ClosedLoopError(str(exc)) from exc
        self.last_pair = h.pair
        self.core.set_hold(h.pose, h.lengths_m, h.tensions_n, h.fc_mask)

    # plant hooks
    def _plant_step(self, cmd):
        return self.plant.step(cmd)

    def _plant_tick(self) -> int:
        return int(self.plant.tick)

    def _plant_tensions(self):
        return self.plant.tensions_n

    def _plant_cells(self):
        return self.plant.load_cells()

    def _plant_truth(self):
        gt = self.plant.ground_truth()
        return gt.pose, gt.motor_speed_radps, gt.motor_torque_nm

    # plans
    @property
    def held_pose(self) -> np.ndarray:
        return np.asarray(self.core.executor.current.pose, dtype=float)

    def build(self, traj: Trajectory, plan_id: str | None = None, fd_f_min_n: float | None = None) -> BuiltPlan:
        """The plan of ``traj`` as the nodes assemble it (corhda_control.plans.assemble_plan)."""
        pid = self._next_id(plan_id)
        f_min = self.spec.fd_f_min_n if fd_f_min_n is None else fd_f_min_n
        built = assemble_plan(self.robot, pid, traj.poses, traj.twist, traj.accel, ee=self.spec.ee,
                              selector=self.selector, initial_pair=self.last_pair, f_min_n=f_min)
        if not built.fd.all_feasible:
            raise ClosedLoopError(f"plan {pid}: force distribution infeasible: {built.fd.summary()}")
        self.last_pair = built.last_pair
        return built

    def submit(self, traj: Trajectory, plan_id: str | None = None, fd_f_min_n: float | None = None) -> BuiltPlan:
        built = self.build(traj, plan_id, fd_f_min_n)
        self.submit_built(built.trajectory, built.force)
        return built

    def run_trajectory(self, traj: Trajectory, plan_id: str | None = None, fd_f_min_n: float | None = None,
                       extra_s: float = 2.0) -> tuple[str, str, tuple[str, str]]:
        """Build, submit and execute one plan; returns (plan_id, status, ...) when it is done."""
        built = self.submit(traj, plan_id, fd_f_min_n)
        pid = built.trajectory.plan_id
        res = self.run_until_done([pid], traj.num_samples + int(extra_s / self.period))
        return pid, res[pid][0], res[pid]

    def run_sequence(self, trajs: Sequence[Trajectory], prefix: str = "cycle", extra_s: float = 2.0
                     ) -> dict[str, tuple[str, str]]:
        """Queue several plans back to back (as the trajectory node does) and execute them all."""
        ids = []
        for k, tr in enumerate(trajs):
            ids.append(self.submit(tr, f"{prefix}{k + 1}").trajectory.plan_id)
        total = sum(t.num_samples for t in trajs)
        return self.run_until_done(ids, total + int(extra_s / self.period))


# ----------------------------------------------------------------------------------------
# the two-winch bench (thesis 5.2)


class TwoWinchBench(WinchRig):
    """Two opposite vertical cables (1: upper, 2: lower) on one EE point mass, driven by two
    winch chains of a plant profile's truth (corhda_hw_sim.rig.WinchRig: drive, friction,
    noise, elastic cable with the profile's EA and damping).

    Geometry from a 1-DOF robot description (``bench2``: point anchors, straight vertical
    cables): l_i = |c_i - y| with c_i = A_i,y - b'_i,y. EE: m y_ddot = f_1 - f_2 - m g
    (the only equation added here). Reports the drive states like the plant.
    """

    def __init__(self, profile: str | PlantProfile, bench: RobotDescription, ee: str, y_m: float,
                 tensions_n=None) -> None:
        g = bench.geometry
        if bench.num_cables != 2 or np.any(np.asarray(g.pulley_radius_m) != 0.0):
            raise ClosedLoopError("TwoWinchBench needs a 2-cable description with point anchors (bench2)")
        self.c_m = np.asarray(g.frame_anchors_m, dtype=float)[:, 1] - np.asarray(g.ee_anchors_m, dtype=float)[:, 1]
        self.sign = np.array([-1.0, 1.0])          # dl/dy: the upper cable shortens as the EE rises
        self.ee_mass_kg = float(bench.ee(ee).mass_kg)
        self._init = (float(y_m), tensions_n)      # WinchRig.__init__ calls reset(0.5): use these
        super().__init__(profile, [self.ee_mass_kg, self.ee_mass_kg], span_m=g.drum_to_pulley_length_m)
        self._init = None

    def reset(self, y_m, tensions_n=None, enable: bool = True) -> DriveState:  # type: ignore[override]
        """EE at rest at height ``y_m`` with cable tensions ``tensions_n`` (default: the lower
        cable at 50 N, the upper one carrying the EE weight in addition)."""
        if self._init is not None:
            y_m, tensions_n = self._init
        y = float(y_m)
        if tensions_n is None:
            tensions_n = [50.0 + self.ee_mass_kg * self.g, 50.0]
        f = np.broadcast_to(np.asarray(tensions_n, dtype=float), (2,)).copy()
        self.y = y
        self.ydot = 0.0
        self.z = np.abs(self.c_m - y)
        if np.any(self.z <= 0.0):
            raise ClosedLoopError(f"bench: EE at y = {y} touches a pulley")
        self.zdot = np.zeros(2)
        self.L_home_m = unstretched_for_tension(self.z + self.span_m, f, self.axial_stiffness_n)
        self.drives.fault[:] = False
        self.drives.stuck[:] = False
        self.drives.set_state(np.zeros(2), np.zeros(2), f * self.dconst.drum_radius_m, enable)
        self.tick = 0
        return self.drives.end_period(0, t_ref=0.0)

    def step(self, command: DriveCommand) -> DriveState:
        if not isinstance(command, DriveCommand) or command.position_counts.shape != (2,):
            raise ClosedLoopError("command: expected a DriveCommand of 2 channels")
        d, c = self.drives, self.dconst
        d.begin_period(command)
        dt = c.dt_s
        nsub = c.substeps_per_update
        for j in range(c.drive_updates * nsub):
            if j % nsub == 0:
                d.drive_update(j * dt)
            f, _ = self.tension()
            self.ydot += dt * ((f[0] - f[1]) / self.ee_mass_kg - self.g)
            self.y += dt * self.ydot
            self.z = np.abs(self.c_m - self.y)
            self.zdot = self.sign * self.ydot
            d.drum_substep(f)
        self.tick += 1
        return d.end_period(self.tick)


class BenchLoop(_LoopBase):
    """The two-winch bench (``bench2`` model, :class:`TwoWinchBench` truth) with the controller:
    the lower cable force-controlled (K_i constant 200, L1417), the upper one position-controlled.
    Desired forces: the protocol's f_des on the lower cable, the upper one
    f_des + m (g + y_ddot) (1-D equilibrium of the EE, the bench's whole FD)."""

    def __init__(self, kind: str = "hce", ee: str = "loadcell", profile: str | PlantProfile = "thesis_like",
                 y_m: float = 0.8, f_lower_n: float = 50.0, robot: str = "bench2",
                 tension_ramp_s: float = 0.4, truth_every_ticks: int = 1, lookahead_ticks: int | None = None,
                 latency: LatencyModel | None = None, drive_queue: bool = True,
                 controller_overrides: Mapping[str, Any] | None = None) -> None:
        self.robot = load_robot(robot)
        if self.robot.num_cables != 2:
            raise ClosedLoopError(f"bench robot {robot!r} must have 2 cables")
        self.m = 2
        self.period = float(self.robot.period_s)
        self.profile = load_profile(profile)
        self.mass = float(self.robot.ee(ee).mass_kg)
        self.g = float(np.linalg.norm(self.robot.gravity_mps2))
        f0 = np.array([f_lower_n + self.mass * self.g, f_lower_n])
        self.bench = TwoWinchBench(self.profile, self.robot, ee, y_m, f0)
        self.params = loop_params(self.robot, kind, ee, tension_ramp_s, None, lookahead_ticks,
                                  controller_overrides or {})
        self.fc = np.array([False, True])
        self.core = ControllerCore(self.robot, self.params, hold_fd=None)
        self._init_loop(kind, ee, self.profile.name, truth_every_ticks)
        self._init_transport(latency, drive_queue)
        pose = np.array([0.0, y_m, 0.0, 0.0, 0.0, 0.0])
        ik = inverse_kinematics(self.robot.geometry, pose)
        self.core.set_hold(pose, ik.lengths_m[0], f0, self.fc)
        s0 = self.bench.reset(y_m, f0)
        st = _drive_state(s0, None)
        self.core.tick(st)
        self.core.home_from_state(st, f0)       # homing at a known, pretensioned position
        self._capture(s0)
        self._reset_transport(s0, self.bench.hold_command())
        self._link_homed()
        self.y0 = y_m

    def _plant_step(self, cmd):
        return self.bench.step(cmd)

    def _plant_tick(self) -> int:
        return int(self.bench.tick)

    def _plant_tensions(self):
        return self.bench.tension()[0]

    def _plant_cells(self):
        return self.bench.tension()[0]      # the thesis's Eq. 5.6-corrected cell = the true lower tension

    def _plant_truth(self):
        return (np.array([0.0, self.bench.y, 0.0, 0.0, 0.0, 0.0]), self.bench.drives.omega.copy(),
                self.bench.drives.tau.copy())

    def plan(self, y: np.ndarray, y_dot: np.ndarray, y_ddot: np.ndarray, f_lower_n: np.ndarray,
             plan_id: str | None = None) -> tuple[TrajectoryPlan, ForcePlan]:
        """A bench plan from EE heights (N,) and the lower cable's desired force (N,)."""
        pid = self._next_id(plan_id)
        n = y.shape[0]
        poses = np.zeros((n, 6))
        poses[:, 1] = y
        tw = np.zeros((n, 6))
        tw[:, 1] = y_dot
        ac = np.zeros((n, 6))
        ac[:, 1] = y_ddot
        prof = cable_motion(self.robot, poses, tw, ac)
        f_low = np.broadcast_to(np.asarray(f_lower_n, dtype=float), (n,))
        f = np.stack([f_low + self.mass * (self.g + y_ddot), f_low], axis=1)
        return executable_plan(pid, poses, prof.lengths_m, prof.rates_mps, prof.accels_mps2, f, np.ones(n, bool),
                               None, fc_mask=np.broadcast_to(self.fc, (n, 2)))

    def run_plan(self, y, y_dot, y_ddot, f_lower_n, plan_id: str | None = None,
                 extra_s: float = 1.0) -> tuple[str, str]:
        tp, fp = self.plan(np.asarray(y, float), np.asarray(y_dot, float), np.asarray(y_ddot, float),
                           f_lower_n, plan_id)
        self.submit_built(tp, fp)
        res = self.run_until_done([tp.plan_id], tp.num_samples + int(extra_s / self.period))
        return tp.plan_id, res[tp.plan_id][0]
