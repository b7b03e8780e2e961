"""ControllerCore: one object the ROS node drives once per drive state (like a PLC cycle).

    core = ControllerCore(robot, controller_params(robot, "hce"), hold_fd=...)
    core.set_hold(pose, ik_lengths, hold_tensions, fc_mask)     # spawn pose + hold FD
    core.set_homing(offsets)  or  core.home_from_state(state, tensions_n=0)
    core.enable()                                                # -> TENSIONING -> ACTIVE
    every 1 ms:  cmd = core.tick(drive_state)    # or core.tick(None) if no state arrived
    any time:    core.submit_trajectory(...), core.submit_force_plan(...), core.status(),
                 core.pop_events(), core.disable()

Composition: :class:`~.executor.PlanExecutor` (what to track), the per-winch law of
:mod:`.hce` / :mod:`.baselines` (how), :mod:`.safety` (whether). No ROS, no threads: the
caller serialises calls (a single-threaded executor or a lock in the node).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from corhda_drive.drive_io import STATUS_BRAKE_ENGAGED, STATUS_QUICK_STOP, DrivePath
from corhda_kinematics.robot import RobotDescription

from .baselines import make_controller
from .encoder_monitor import EncoderMonitor
from .executor import ForcePlan, HoldFd, PlanEvent, PlanExecutor, Reference, TrajectoryPlan
from .hce import FeedforwardTerms, estimate_tension, homing_offsets
from .interfaces import DriveCommand, DriveState
from .params import ControllerParams
from .safety import ControllerStateError, LimitMonitor, State, TensioningPhase, Watchdog

#: re-homing from the measured positions (ControllerCore.measured_pose) refuses a pose that leaves
#: a cable farther off than this: the 8 lengths then describe no pose (slack cable, encoder lost)
MAX_REHOME_RESIDUAL_M = 0.005
#: at most this many entries in :attr:`ControllerCore.faults` (status messages, diagnostics)
MAX_FAULT_ENTRIES = 16


class FaultLog:
    """The latched fault reasons, bounded in entries and in memory (issue 12: a fault storm must
    not grow the status).

    A reason is "what: detail"; its key is the text before the first ':' (the whole text
    without one), e.g. "cable 3 slack or broken". The text just recorded under its key, again,
    is the same fault still present and changes nothing; another text under a key already
    listed is counted on that entry, "<first text> (x3)" (the first text is kept: it carries the
    first occurrence's numbers). The first ``limit - 1`` keys are listed (the earliest fault is
    the root cause, later ones are mostly its consequences); reasons under further keys are only
    counted, in a last entry "... and N more fault(s)".
    """

    def __init__(self, limit: int = MAX_FAULT_ENTRIES) -> None:
        if limit < 2:
            raise ValueError(f"limit must be >= 2, got {limit}")
        self.limit = int(limit)
        self.clear()

    def clear(self) -> None:
        self._listed: dict[str, list] = {}    # key -> [first text, last text, count]
        self._more_last = ""
        self._more = 0
        self._entries: list[str] = []

    def add(self, reason: str) -> None:
        key = reason.split(":", 1)[0]
        e = self._listed.get(key)
        if e is not None:
            if reason == e[1]:
                return
            e[1] = reason
            e[2] += 1
        elif len(self._listed) < self.limit - 1:
            self._listed[key] = [reason, reason, 1]
        else:
            if reason == self._more_last:
                return
            self._more_last = reason
            self._more += 1
        self._entries = [first if n == 1 else f"{first} (x{n})" for first, _, n in self._listed.values()]
        if self._more:
            self._entries.append(f"... and {self._more} more fault(s)")

    @property
    def entries(self) -> list[str]:
        return list(self._entries)


@dataclass(frozen=True)
class ControllerStatus:
    """Snapshot for the status message / diagnostics (arrays (m,), cables 0-based). As a
    ControllerStatus row: plan, sample, modes, FE_set and desired tensions are of the command
    just computed (tick k + d); fe_act and the estimate of the drive state it answered (tick k)."""

    state: str
    kind: str
    faults: tuple[str, ...]
    tick: int
    plan_id: str | None
    sample: int
    moving: bool
    stopping: bool
    queued: int
    watchdog_missed: int
    watchdog_total_missed: int
    k_i: float
    tensioning_progress: float
    mode: tuple[str, ...]              # per cable: "PC", "FC", "PC>FC", "FC>PC"
    fc_cables: tuple[int, ...]         # cables targeted for force control, 1-based (Table 4.1)
    h: np.ndarray
    fe_set_counts: np.ndarray
    fe_act_counts: np.ndarray
    delta_theta_counts: np.ndarray
    command_counts: np.ndarray
    velocity_ff_counts_per_s: np.ndarray
    tension_des_n: np.ndarray
    tension_est_n: np.ndarray


class ControllerCore:
    """HC-e (or a baseline, by ``params.kind``) with plans and the safety layer."""

    def __init__(self, robot: RobotDescription, params: ControllerParams, hold_fd: HoldFd | None = None,
                 homing_offset_counts: np.ndarray | None = None, ee: str | None = None) -> None:
        self.robot = robot
        self.params = params
        self.m = robot.num_cables
        self.ff, self.law = make_controller(robot, params)
        self.feedback = self.law.feedback
        self.fe_scale = 1.0 if self.feedback is None else float(self.feedback.fe_equivalent(robot))
        self.executor = PlanExecutor(self.ff, params.period_s, params.start_tolerance_m,
                                     params.force_plan_timeout_s, params.stop_time_s, hold_fd=hold_fd,
                                     start_notice_ticks=params.start_notice_ticks,
                                     prepare_timeout_s=params.prepare_timeout_s)
        self.executor.ee = ee
        self.watchdog = Watchdog(params.watchdog_ticks)
        #: the least missing states that fault (set_watchdog_floor): realtime judges state age instead
        self.watchdog_floor_ticks = 0
        self.limits = LimitMonitor(params)
        self.tensioning = TensioningPhase(params)
        self.encoders = EncoderMonitor(self.m, params.stuck_encoder_ticks, params.stuck_encoder_travel_counts)
        self._stuck = np.zeros(self.m, dtype=bool)     # stuck encoders already reported
        self.state = State.DISABLED
        self.fault_log = FaultLog()
        self.offset = None if homing_offset_counts is None else self._vec("homing_offset_counts",
                                                                          homing_offset_counts)
        self.bias = np.zeros(self.m)
        self._frozen: Reference | None = None   # tensioning reference held after a fault while tensioning
        self._tension_terms: FeedforwardTerms | None = None   # the tensioning ramp's model terms, batched
        self.last_state: DriveState | None = None
        self.last_command: DriveCommand | None = None
        self.ref: Reference | None = None
        self.tension_est = np.zeros(self.m)
        self.fe_act = np.zeros(self.m)
        self.ticks = 0
        self._zeros = np.zeros(self.m)
        self.k_pos = float(robot.drive.position_gain_per_s)
        self.ref_command: Reference | None = None
        self._stamp: int | None = None
        #: the drive side stopped on its own (quick-stop bit seen): in FAULT the controller acknowledges
        #: with disabled commands (the drive accepts them once at rest) and enable re-homes the hold
        self.drive_stopped = False
        self._rereference = np.zeros(self.m, dtype=bool)   # cables whose encoder reference enable re-takes
        self._path_bound = None          # the executing plan whose drive path was issued
        self._path_id = 0                # the last path id given out
        self._active_path_id = 0         # the executing plan's drive path
        # the drive path issued ahead for the plan queued behind the executing one: (plan id, offset, path)
        self._next_path: tuple[str, np.ndarray, DrivePath] | None = None
        self._new_paths: list[DrivePath] = []
        self._reset_histories(None)

    # ------------------------------------------------------------------ set-up
    def _vec(self, name: str, a, dtype=float) -> np.ndarray:
        out = np.asarray(a, dtype=dtype)
        if out.shape != (self.m,):
            raise ValueError(f"{name}: shape {out.shape}, expected ({self.m},)")
        if dtype is float and not np.all(np.isfinite(out)):
            raise ValueError(f"{name}: contains non-finite values")
        return out

    def set_hold(self, pose, ik_lengths_m, tensions_n, fc_mask) -> None:
        """Pose to hold when idle (spawn pose at start-up) with its hold FD and FC cables."""
        if self.executor.moving:
            raise ControllerStateError("cannot replace the hold pose while a plan is executing")
        self.executor.set_hold(pose, ik_lengths_m, tensions_n, fc_mask)

    def set_homing(self, offset_counts) -> None:
        if self.state is not State.DISABLED:
            raise ControllerStateError("homing offsets can only change while disabled")
        self.offset = self._vec("offset_counts", offset_counts)

    def home_from_state(self, state: DriveState, tensions_n=0.0) -> np.ndarray:
        """Homing at the hold pose: offset = theta_act - xi l0(hold lengths, tensions)."""
        hold = self.executor.hold
        if hold is None:
            raise ControllerStateError("set_hold(pose, ...) before homing")
        offs = homing_offsets(self.robot, self.params, hold.lengths_m, state.position_counts,
                              np.broadcast_to(np.asarray(tensions_n, dtype=float), (self.m,)))
        self.set_homing(offs)
        return offs

    STATUS_BRAKE_ENGAGED = STATUS_BRAKE_ENGAGED    # holding brake closed (torque off)
    STATUS_QUICK_STOP = STATUS_QUICK_STOP          # the drive side's own stop latched

    STRUCTURAL = ("kind", "num_cables", "period_s", "use_friction", "elastic_correction", "fe_compensation",
                  "feedback", "axial_stiffness_n", "torque_filter_s", "velocity_feedforward", "inertia_feedforward",
                  "fc_fe_feedforward", "stretch_smoothing_s", "pretension_margin_n", "pretension_floor_n",
                  "pretension_cap_margin_n", "pretension_accel_ref_mps2", "pretension_smoothing_s", "lookahead_ticks")

    def set_watchdog_floor(self, ticks: int) -> None:
        """Missing drive states fault only from max(watchdog_ticks, ``ticks``) in a row on, also after
        :meth:`update_params` (realtime: the drive side is fed ahead, the state's age judges)."""
        self.watchdog_floor_ticks = int(ticks)
        self.watchdog.limit = max(self.params.watchdog_ticks, self.watchdog_floor_ticks)

    def update_params(self, new: ControllerParams) -> None:
        """Apply a validated parameter set (e.g. from a ROS parameter update).

        Gains, ramps and limits change live, keeping the controller state (integrators, h,
        plans). Model/structure fields (:attr:`STRUCTURAL`) change only while DISABLED; then
        the model side is rebuilt and queued plans are aborted (their terms were computed
        with the old model). Raises :class:`ControllerStateError` otherwise.
        """
        old = self.params
        structural = [f for f in self.STRUCTURAL if getattr(new, f) != getattr(old, f)]
        if structural and self.state is not State.DISABLED:
            raise ControllerStateError(f"{', '.join(structural)}: can only change while disabled")
        self.params = new
        if structural:
            hold, hold_fd = self.executor.hold, self.executor.hold_fd
            external_prepare, ee = self.executor.external_prepare, self.executor.ee
            self.executor.cancel_queued("controller model changed")
            events = self.executor.pop_events()
            self.ff, self.law = make_controller(self.robot, new)
            self.feedback = self.law.feedback
            self.fe_scale = 1.0 if self.feedback is None else float(self.feedback.fe_equivalent(self.robot))
            self.executor = PlanExecutor(self.ff, new.period_s, new.start_tolerance_m, new.force_plan_timeout_s,
                                         new.stop_time_s, hold_fd=hold_fd, start_notice_ticks=new.start_notice_ticks,
                                         prepare_timeout_s=new.prepare_timeout_s)
            self.executor.external_prepare = external_prepare
            self.executor.ee = ee
            self.executor.events.extend(events)
            if hold is not None:
                self.executor.set_hold(hold.pose, hold.lengths_m, hold.tensions_n, hold.fc_mask)
        else:
            law = self.law
            law.params = new
            law.ramp.delta = new.blend_delta_rad
            law.ki.set_gains(new.k_i_min, new.k_i_max, new.k_i_ramp_s, new.period_s)
            law.pid.k_hl = new.k_hl
            law.pid.k_d = new.k_hl * new.t_v_s
            law.pid.t_d = new.t_d_s
            law.pid.limit = new.integrator_limit_counts
            ex = self.executor
            ex.start_tolerance = new.start_tolerance_m
            ex.force_timeout_ticks = int(np.ceil(new.force_plan_timeout_s / new.period_s))
            ex.prepare_timeout_ticks = int(np.ceil(new.prepare_timeout_s / new.period_s))
            ex.start_notice_ticks = int(new.start_notice_ticks)
            ex.stop_time = new.stop_time_s
        self.watchdog.limit = max(new.watchdog_ticks, self.watchdog_floor_ticks)
        self.encoders.stuck_ticks = int(new.stuck_encoder_ticks)
        self.encoders.min_motion = float(new.stuck_encoder_travel_counts)
        self.limits.p = new
        progress = (self.tensioning.k, self.tensioning.settled_ticks, self.tensioning.f_start,
                    self.tensioning.f_hold, self.tensioning.bias0, self.tensioning.progress)
        self.tensioning = TensioningPhase(new)
        self._tension_terms = None
        (self.tensioning.k, self.tensioning.settled_ticks, self.tensioning.f_start, self.tensioning.f_hold,
         self.tensioning.bias0, self.tensioning.progress) = progress

    # ------------------------------------------------------------------ plans
    def submit_trajectory(self, plan: TrajectoryPlan) -> bool:
        if self.state in (State.FAULT, State.DISABLING, State.DISABLED):
            self.executor._event(plan.plan_id, "rejected", f"controller {self.state.value}"
                                 + (f": {'; '.join(self.faults)}" if self.faults else ""))
            return False
        return self.executor.submit_trajectory(plan)

    def submit_force_plan(self, plan: ForcePlan) -> bool:
        return self.executor.submit_force_plan(plan)

    def pop_events(self) -> list[PlanEvent]:
        return self.executor.pop_events()

    def pop_drive_paths(self) -> list[DrivePath]:
        """The drive paths issued since the last call (one per started plan), for the drive side:
        it brakes along them when the set-point stream ends (msgs README, bridge rule 4)."""
        out, self._new_paths = self._new_paths, []
        return out

    def _drive_path(self, t, tensions_n: np.ndarray) -> DrivePath:
        """A plan (its model terms ``t`` and planned tensions) as drive set-points: everything but
        feedback, at the plan's speed and at rest (each pose with its hold FD, v = a = 0:
        executor.rest_terms)."""
        if t.theta_rest_counts is not None:
            theta_rest, fe_rest = t.theta_rest_counts, t.fe_rest_counts
        else:       # not prepared by prepare_plan: the plan's own tensions at rest
            theta_rest, fe_rest = t.theta_counts, self.ff.static_fe_set_counts(tensions_n)
        comp = bool(self.params.fe_compensation)
        pos = t.theta_counts - (t.fe_set_counts if comp else 0.0) + self.offset
        static = theta_rest - (fe_rest if comp else 0.0) + self.offset
        self._path_id = self._path_id % 0xFFFFFFFF + 1
        return DrivePath.make(self._path_id, np.rint(pos).astype(np.int64), np.rint(static).astype(np.int64),
                              t.ff_counts_per_s, self.params.stop_time_s, m=self.m,
                              correction_fade_ticks=self.params.correction_fade_ticks)

    def _path_of_command(self) -> tuple[int, float, float, int]:
        """(path id, sample, rate, next path id) of this tick's command: the executing plan's drive
        path, and the drive path of the plan queued behind it (issued ahead, before the seam, so
        that a drive side extrapolating past the end of this plan carries on along the next one as
        the executor does; bridge rule 4)."""
        b = self.executor.active
        if self.offset is None:
            return 0, 0.0, 0.0, 0
        if b is None:          # holding: the next plan's path goes out ahead too, not in its start tick
            self._issue_next_path()
            return 0, 0.0, 0.0, 0
        ref, done, ahead = self.executor.current, self._path_bound, self._next_path
        if (b is not done and done is not None and ref is not None and ref.plan_id == done.traj.plan_id
                and ahead is not None and ahead[0] == b.traj.plan_id and np.array_equal(ahead[1], self.offset)):
            # the seam of plans back to back: this tick's reference is the last sample of the plan that
            # just finished (the next one moves from its sample 0 on the next tick), so the command is
            # labelled on that plan's path, naming the next path. Labelled as the next plan's sample 0,
            # the two plans' different dynamic set-points there (FE_set of the end's and of the start's
            # planned acceleration) read as feedback, which a drive side starved from here carried
            # into the next plan, fading over correction_fade_ticks (stop suite, plan_seam)
            return self._active_path_id, float(ref.sample), 1.0, ahead[2].path_id
        if b is not self._path_bound:
            self._path_bound = b
            ahead = self._next_path
            if ahead is not None and ahead[0] == b.traj.plan_id and np.array_equal(ahead[1], self.offset):
                self._active_path_id = ahead[2].path_id        # issued already
            else:
                path = self._drive_path(b.terms, b.force.tensions_n)
                self._new_paths.append(path)
                self._active_path_id = path.path_id
            self._next_path = None
        sample, rate = self.executor.path_position()
        nxt = 0 if self.executor.stopping else self._issue_next_path()
        return self._active_path_id, sample, rate, nxt

    def _issue_next_path(self) -> int:
        """The drive path of the plan queued next, issued once it is prepared (0: none yet)."""
        queued = self.executor.next_prepared()
        if queued is None:
            return 0
        pid, fp, terms = queued
        ahead = self._next_path
        if ahead is None or ahead[0] != pid or not np.array_equal(ahead[1], self.offset):
            path = self._drive_path(terms, fp.tensions_n)
            self._new_paths.append(path)
            self._next_path = ahead = (pid, self.offset.copy(), path)
        return ahead[2].path_id

    # ------------------------------------------------------------------ enable / disable
    def enable(self) -> None:
        """DISABLED or FAULT -> TENSIONING (needs hold pose, homing and fresh drive states)."""
        if self.state in (State.TENSIONING, State.ACTIVE):
            return
        if self.executor.hold is None:
            raise ControllerStateError("no hold pose: call set_hold(pose, ...) first")
        if self.offset is None:
            raise ControllerStateError("no homing offsets: call set_homing() or home_from_state()")
        if self.last_state is None or self.watchdog.tripped:
            raise ControllerStateError("no fresh drive state")
        bad = self._drive_faults(self.last_state)
        if bad and self.drive_stopped and self._quick_stop_bits(self.last_state):
            raise ControllerStateError(f"the drive side's stop is still latched ({bad}): it clears when the "
                                       "disabled drives are at rest; enable again then")
        if bad:
            raise ControllerStateError(bad)
        if self.executor.moving:
            raise ControllerStateError("still stopping; enable once the robot holds")
        st = self.last_state
        if self._rereference.any():
            self._rereference_cables(st)
        elif self.drive_stopped:
            self.rehome_hold(st)
        hold = self.executor.hold
        fe_act = np.asarray(st.following_error_counts, dtype=float)
        f_start = np.maximum(estimate_tension(self.robot, fe_act, self._zeros, self._zeros), 0.0)
        t0 = self.ff.compute(hold.lengths_m, self._zeros, self._zeros, f_start)
        model_cmd = t0.theta_counts - (t0.fe_set_counts if self.params.fe_compensation else 0.0) + self.offset
        bias0 = st.drive_setpoint_counts - model_cmd
        self.law.reset()
        self.limits.reset()
        self.encoders.reset()
        self._stuck[:] = False
        self.tensioning.start(f_start, hold.tensions_n, bias0)
        self._tension_terms = None
        self._tension_terms_at(0)     # the whole ramp now, while the drives are still disabled
        self.bias = bias0.copy()
        self._frozen = None
        self.drive_stopped = False
        self.fault_log.clear()
        # the states that answer the commands still to come before the first one applies are
        # compared with the tensioning's starting reference (the tensions found at enable)
        self._reset_histories(Reference(t0.theta_counts, t0.fe_set_counts, t0.ff_counts_per_s, t0.torque_nm,
                                        t0.est_offset_n, t0.est_per_count_n, f_start, hold.lengths_m, self._zeros,
                                        self._zeros, hold.fc_mask, hold.pose, None, 0, False))
        self.state = State.TENSIONING

    def _quick_stop_bits(self, st: DriveState) -> bool:
        return st.status_word is not None and bool(np.any(np.asarray(st.status_word, dtype=np.int64)
                                                          & self.STATUS_QUICK_STOP))

    def measured_pose(self, st: DriveState, iterations: int = 8, exclude: np.ndarray | None = None,
                      tensions_n: np.ndarray | None = None, start: np.ndarray | None = None,
                      check: bool = True) -> np.ndarray:
        """The pose whose model angles (at its hold tensions, or ``tensions_n``) match the drives' measured
        positions: forward kinematics through the controller's own model (stretch, pulleys, homing
        offsets), least squares over the m cables without the ``exclude`` mask's (at least 6 remain),
        Levenberg-Marquardt from the held pose (or ``start``). ``check``: refuse a residual beyond
        MAX_REHOME_RESIDUAL_M on any cable used (no pose describes the measurements)."""
        from corhda_kinematics.ik import inverse_kinematics

        hold = self.executor.hold
        fit = np.ones(self.m, dtype=bool) if exclude is None else ~np.asarray(exclude, dtype=bool)
        if int(fit.sum()) < 6:
            raise ControllerStateError(f"cannot locate the EE on {int(fit.sum())} taut cables (6 needed)")
        measured = np.asarray(st.position_counts, dtype=float) - self.offset
        tensions = hold.tensions_n if tensions_n is None else np.asarray(tensions_n, dtype=float)
        z = np.zeros(self.m)

        def theta(x: np.ndarray) -> np.ndarray:
            lengths = inverse_kinematics(self.robot.geometry, x).lengths_m[0]
            return self.ff.compute(lengths, z, z, tensions).theta_counts

        def residual(x: np.ndarray) -> np.ndarray:
            return (measured - theta(x))[fit]

        x = np.asarray(hold.pose if start is None else start, dtype=float).copy()
        step = 1e-5
        r = residual(x)
        cost, lam = float(r @ r), 1e-6
        # Levenberg-Marquardt: on the six cables left after a break plain Gauss-Newton diverged
        for _ in range(4 * int(iterations)):
            jac = np.stack([(r - residual(x + step * e)) / step for e in np.eye(6)], axis=1)
            jtj, g = jac.T @ jac, jac.T @ r
            dx = np.linalg.solve(jtj + lam * np.diag(np.diag(jtj)) + 1e-12 * np.eye(6), g)
            r_try = residual(x + dx)
            c = float(r_try @ r_try)
            if c < cost:
                x, r, cost, lam = x + dx, r_try, c, max(lam * 0.1, 1e-9)
                if np.max(np.abs(dx[:3])) < 1e-7:
                    break
            else:
                lam *= 10.0
                if lam > 1e6:
                    break
        residual_m = np.zeros(self.m)
        residual_m[fit] = np.abs(residual(x)) / self.robot.winch.counts_per_m
        worst = int(np.argmax(residual_m))
        if check and residual_m[worst] > MAX_REHOME_RESIDUAL_M:
            raise ControllerStateError(
                f"cannot locate the EE from the measured drive positions: cable {worst + 1} is "
                f"{residual_m[worst] * 1e3:.1f} mm off every pose (limit {MAX_REHOME_RESIDUAL_M * 1e3:.0f} mm); "
                "a cable slack or broken, or an encoder reference lost: re-commission before enabling")
        return x

    def request_rereference(self, cable: int) -> str:
        """After a cable was replaced (or re-attached, straight at 0 N): its encoder reference is
        re-taken at the next :meth:`enable`, from the EE located on the other cables. Returns what
        will happen; raises ControllerStateError while the controller drives the cables."""
        if not 1 <= int(cable) <= self.m:
            raise ControllerStateError(f"cable {cable}: expected 1..{self.m}")
        if self.state in (State.TENSIONING, State.ACTIVE, State.DISABLING):
            raise ControllerStateError(f"cable {cable} can be re-referenced only while stopped (fault or "
                                       f"disabled), not {self.state.value}")
        self._rereference[int(cable) - 1] = True
        return (f"cable {cable} is re-referenced at the next enable (EE located on the other cables, the "
                "cable taken as straight at its measured tension), then tensioned")

    def _rereference_cables(self, st: DriveState) -> None:
        """The pending re-references (:meth:`request_rereference`): locate the EE on the other (taut)
        cables with their measured tensions, then each pending cable's offset from that pose and its
        own measured tension (Eq. 3.1 inverted, >= 0); the hold moves to the located pose."""
        from corhda_kinematics.ik import inverse_kinematics

        pending = self._rereference.copy()
        f = np.maximum(estimate_tension(self.robot, np.asarray(st.following_error_counts, dtype=float),
                                        self._zeros, self._zeros), 0.0)
        try:                # on every other cable: a nearly slack one still fits within a millimetre
            pose = self.measured_pose(st, exclude=pending, tensions_n=f)
        except ControllerStateError:
            # one cable lost often leaves another slack (the EE hangs on six): located on the taut
            # ones, from the fit over all (six cables admit mirror poses: start near the right one)
            rough = self.measured_pose(st, exclude=pending, tensions_n=f, check=False)
            slack = f < self.params.tension_stop_min_n
            pose = self.measured_pose(st, exclude=pending | slack, tensions_n=f, start=rough)
        lengths = inverse_kinematics(self.robot.geometry, pose).lengths_m[0]
        offs = homing_offsets(self.robot, self.params, lengths, st.position_counts, f)
        offset = np.asarray(self.offset, dtype=float).copy()
        offset[pending] = offs[pending]
        self.offset = offset        # inside enable: the tensioning's bias starts from the drives' set-points
        self._rereference[:] = False
        self._hold_at(pose, lengths)

    def _hold_at(self, pose: np.ndarray, lengths: np.ndarray) -> None:
        hold = self.executor.hold
        hold_fd = self.executor.hold_fd
        try:
            tensions = hold.tensions_n if hold_fd is None else np.asarray(hold_fd(pose), dtype=float)
        except (ValueError, RuntimeError) as exc:     # e.g. no force-feasible hold there
            raise ControllerStateError(f"cannot hold at the measured pose {np.round(pose, 4).tolist()}: "
                                       f"{exc}".splitlines()[0]) from None
        self.executor.set_hold(pose, lengths, tensions, hold.fc_mask)

    def rehome_hold(self, st: DriveState) -> bool:
        """After a stop the controller did not drive (the drive side braked along its path): hold
        where the drives are (:meth:`measured_pose`), with that pose's hold FD. Returns True when the
        hold moved (more than ``start_tolerance_m`` on a cable)."""
        from corhda_kinematics.ik import inverse_kinematics

        hold = self.executor.hold
        pose = self.measured_pose(st)
        lengths = inverse_kinematics(self.robot.geometry, pose).lengths_m[0]
        if np.max(np.abs(lengths - hold.lengths_m)) <= self.params.start_tolerance_m:
            return False
        self._hold_at(pose, lengths)
        return True

    def _tension_terms_at(self, k: int) -> FeedforwardTerms:
        """Model terms of tensioning tick k: the whole ramp is evaluated once, batched (a per-tick
        evaluation of the friction model costs more than the 1 ms cycle can spare)."""
        tp = self.tensioning
        if self._tension_terms is None or self._tension_terms.theta_counts.shape[0] != tp.ramp_ticks + 1:
            ks = np.arange(tp.ramp_ticks + 1, dtype=float)
            s = np.sin(0.5 * np.pi * np.minimum(ks / tp.ramp_ticks, 1.0)) ** 2      # TensioningPhase.step's ramp
            f = tp.f_start + s[:, None] * (tp.f_hold - tp.f_start)
            lengths = np.broadcast_to(self.executor.hold.lengths_m, f.shape)
            z = np.zeros_like(f)
            self._tension_terms = self.ff.compute(lengths, z, z, f, along_plan=False)
        t = self._tension_terms
        i = min(int(k), tp.ramp_ticks)
        # the per-tick evaluation had one sample, hence no theta-rate feed-forward: keep xi l_dot = 0
        return FeedforwardTerms(t.theta_counts[i], t.fe_set_counts[i], self._zeros, t.torque_nm[i],
                                t.est_offset_n[i], t.est_per_count_n[i])

    def disable(self) -> None:
        """Controlled stop, FC cables ramp to position control, then DISABLED."""
        if self.state is State.DISABLED:
            return
        if self.state is State.FAULT and self.drive_stopped:
            # the drive side stopped on its own and is acknowledged with disabled drives: they are
            # off already. A controlled stop now would enable them again from rest (refused by the
            # drive side's plausibility check, seen at a demo's end after a starvation)
            self.state = State.DISABLED
            return
        if self.state is State.TENSIONING and self.ref_command is not None:
            self._frozen = self.ref_command
        self.executor.stop("disable requested")
        self.state = State.DISABLING

    @property
    def faults(self) -> list[str]:
        """Latched fault reasons (bounded, see :class:`FaultLog`); cleared by :meth:`enable`."""
        return self.fault_log.entries

    def _fault(self, reason: str) -> None:
        self.fault_log.add(reason)
        if self.state is State.DISABLED:
            return
        if self.state is State.TENSIONING and self.ref_command is not None:
            self._frozen = self.ref_command      # hold the partly ramped reference (and bias): no jump
        self.executor.stop(reason)
        self.state = State.FAULT

    def _check_encoders(self, st: DriveState) -> None:
        """Stuck encoders (:class:`~.encoder_monitor.EncoderMonitor`): the state's reading and FE
        against the set-point sent for its period at the sampling instant (the command plus its
        velocity feed-forward over the period: the drive's FE is taken against that interpolated
        set-point; without it a hard acceleration alone moves the implied drum hundreds of counts a
        tick). Drives that report a fault or a closed brake (drums held on purpose) are not
        judged. One fault per stuck episode and cable."""
        judged = None
        if st.status_word is not None:
            held = int(self.params.status_fault_mask) | self.STATUS_BRAKE_ENGAGED
            judged = (np.asarray(st.status_word, dtype=np.int64) & held) == 0
        enc = self.encoders
        setpoint = self._sent_pos[0] + self._sent_ff[0] * self.params.period_s
        stuck = enc.update(st.position_counts, setpoint, st.following_error_counts, judged)
        new = stuck & ~self._stuck
        self._stuck = stuck
        for i in np.flatnonzero(new):
            self._fault(f"stuck encoder on cable {i + 1}: reading frozen at {int(st.position_counts[i])} counts "
                        f"for {enc.stuck_ticks} moving ticks while set-point + FE moved {enc.travel[i]:.0f} counts "
                        f"(> {enc.min_motion:.0f})")

    def _drive_faults(self, st: DriveState) -> str:
        if st.status_word is None or not self.params.status_fault_mask:
            return ""
        sw = np.asarray(st.status_word, dtype=np.int64)
        bad = np.flatnonzero(sw & int(self.params.status_fault_mask))
        if bad.size == 0:
            return ""
        return "drive fault on cable(s) " + ", ".join(f"{i + 1} (status 0x{int(sw[i]):04X})" for i in bad)

    # ------------------------------------------------------------------ the cycle
    def tick(self, state: DriveState | None) -> DriveCommand | None:
        """One 1 ms cycle. ``state`` None = no drive state arrived this period (watchdog).

        Returns the drive command for tick ``state.tick + lookahead_ticks`` (stamped in
        ``DriveCommand.tick``), or None while disabled before any drive state was seen.

        With lookahead d the executor runs d samples ahead of the drive state: the command
        follows the reference of tick k + d (:attr:`ref_command`), the FE error, the tension
        estimate and the limits compare the state of tick k with the reference of tick k
        (:attr:`ref`, the command reference of d ticks ago). ``delay_compensation`` "smith"
        adds to the FE error the FC corrections sent but not yet applied when the state was
        measured (the set-points in flight), so the integrator does not wind up over the delay.
        """
        self.ticks += 1
        fresh = state is not None
        p = self.params
        if fresh:
            was_tripped = self.watchdog.tripped            # already reported by the tick(None) path
            missed_before = self.watchdog.fresh(state.tick)
            self.last_state = state
            if missed_before >= self.watchdog.limit and not was_tripped:
                self._fault(f"watchdog: {missed_before} drive states missing "
                            f"(limit {self.watchdog.limit})")
            bad = self._drive_faults(state)
            if bad:
                self._fault(bad)
            if self.state is not State.DISABLED and self._quick_stop_bits(state):
                self.drive_stopped = True
            if self.state is not State.DISABLED:
                self._check_encoders(state)
            self._stamp = None if state.tick is None else int(state.tick) + p.lookahead_ticks
        else:
            self.watchdog.miss()
            if self.watchdog.tripped and self.state is not State.DISABLED:
                self._fault(f"watchdog: no drive state for {self.watchdog.limit} ticks")
            self._stamp = None if self._stamp is None else self._stamp + 1

        if self.state is State.DISABLED:
            return self._disabled_command()

        if self.state is State.TENSIONING:
            hold = self.executor.hold
            f_des, self.bias = self.tensioning.step()
            t = self._tension_terms_at(self.tensioning.k)
            ref_cmd = Reference(t.theta_counts, t.fe_set_counts, t.ff_counts_per_s, t.torque_nm, t.est_offset_n,
                                t.est_per_count_n, f_des,
                                hold.lengths_m, self._zeros, self._zeros, hold.fc_mask, hold.pose, None, 0, False)
        elif self._frozen is not None and self.state in (State.FAULT, State.DISABLING):
            ref_cmd = self._frozen
        else:
            ref_cmd = self.executor.tick(allow_start=self.state is State.ACTIVE)
        self._refs.append(ref_cmd)
        ref = self._refs[0]                  # the reference of the state's tick (d ticks ago)
        self.ref, self.ref_command = ref, ref_cmd

        error = control_error = None
        if fresh:
            self.fe_act = np.asarray(state.following_error_counts, dtype=float)
            if self.feedback is not None:
                error = self.feedback(state, ref.fe_set_counts, ref.torque_nm, ref.tensions_n)
                control_error = error
                if p.delay_compensation == "smith" and len(self._dev) > 1:
                    in_flight = self._dev[-1] - self._dev[0]
                    control_error = error + (p.delay_compensation_gain / self.fe_scale) * in_flight
        targets = ref_cmd.fc_mask if self.state is not State.DISABLING else np.zeros(self.m, dtype=bool)
        law_cmd = self.law.step(ref_cmd.theta_counts, ref_cmd.fe_set_counts, control_error, targets,
                                ref_cmd.moving, freeze=not fresh)
        base = ref_cmd.theta_counts - (ref_cmd.fe_set_counts if p.fe_compensation else 0.0)
        self._dev.append(law_cmd - base)     # the FC correction of this command
        position = law_cmd + self.offset
        if self.state is State.TENSIONING or ref_cmd is self._frozen:
            position = position + self.bias

        if fresh:
            self.tension_est = self._estimate(state, ref)
            if self.state in (State.ACTIVE, State.TENSIONING):
                reasons = self.limits.check(self.fe_act, ref.fe_set_counts, self.tension_est,
                                            arm_low=self.state is State.ACTIVE and p.slack_stop)
                if reasons:
                    for r in reasons:
                        self._fault(r)

        if self.state is State.TENSIONING:
            err_fc = np.zeros(0) if (fresh and self.feedback is None) else None   # IKC: no FC cables
            if error is not None:
                # FE-equivalent error; FC cables whose h has not reached 1 are not converged
                err = np.where(self.law.h >= 1.0, np.abs(error) * self.fe_scale, np.inf)
                err_fc = err[ref.fc_mask]
            done, why = self.tensioning.update(err_fc)
            if why is not None:
                self._fault(why)
            elif done:
                self.bias = np.zeros(self.m)
                self.state = State.ACTIVE
        elif self.state is State.DISABLING and not self.executor.moving and self.law.ramp.settled:
            self.state = State.DISABLED
        if p.velocity_feedforward == "command_rate" and self.last_command is not None \
                and np.any(self.last_command.enable):
            ff = (position - np.asarray(self.last_command.position_counts, dtype=float)) / p.period_s
        else:
            ff = ref_cmd.ff_counts_per_s
        self._sent_ff.append(np.asarray(ff, dtype=float))
        self._sent_pos.append(np.asarray(position, dtype=float))
        path_id, sample, rate, next_path = (0, 0.0, 0.0, 0) if ref_cmd is self._frozen else self._path_of_command()
        if self.drive_stopped and self.state is State.FAULT and self.last_state is not None:
            # acknowledge the drive side's own stop: drives disabled at the set-point they hold now (actual -
            # FE: the brakes keep the tensions, and the next enable resumes that torque); the drive takes it
            # once its stop has come to rest; enable re-homes from the measured state
            self.last_command = DriveCommand(self.last_state.drive_setpoint_counts, self._zeros, False, self._stamp)
            return self.last_command
        self.last_command = DriveCommand(position, ff, self.state is not State.DISABLED, self._stamp, path_id,
                                         sample, rate, next_path)
        return self.last_command

    def _estimate(self, state: DriveState, ref: Reference) -> np.ndarray:
        """Tension estimate from the drive state of the reference's tick (Eq. 3.8 + Eq. 3.1
        inverted, affine in FE). "fe_velocity": FE corrected by the drive's velocity-loop term,
        c'_f tau = FE + cpr (omega - omega_ff) / K_pos, with the measured omega and the
        feed-forward applied during the period the state ends."""
        fe = self.fe_act
        if self.params.tension_estimate == "fe_velocity" and state.velocity_counts_per_s is not None:
            fe = fe + (np.asarray(state.velocity_counts_per_s, dtype=float) - self._sent_ff[0]) / self.k_pos
        return ref.est_offset_n + ref.est_per_count_n * fe

    def _disabled_command(self) -> DriveCommand | None:
        if self.last_command is not None:
            return DriveCommand(self.last_command.position_counts, self._zeros, False, self._stamp)
        if self.last_state is not None:
            return DriveCommand(self.last_state.drive_setpoint_counts, self._zeros, False, self._stamp)
        return None

    def _reset_histories(self, ref: Reference | None) -> None:
        """Lookahead histories (d + 1 ticks): references, FC corrections and feed-forwards sent."""
        n = self.params.lookahead_ticks + 1
        self._refs = deque([] if ref is None else [ref] * self.params.lookahead_ticks, maxlen=n)
        self._dev = deque(maxlen=n)
        ff0 = self._zeros if self.last_command is None else np.asarray(self.last_command.velocity_ff_counts_per_s,
                                                                        dtype=float)
        self._sent_ff = deque([ff0] * n, maxlen=n)
        # set-points sent (the stuck-encoder check); before the first: what the drive follows now
        pos0 = self._zeros if self.last_state is None else self.last_state.drive_setpoint_counts
        self._sent_pos = deque([pos0] * n, maxlen=n)

    # ------------------------------------------------------------------ status
    def status(self) -> ControllerStatus:
        h = self.law.h
        ramp = self.law.ramp
        modes = []
        for i in range(self.m):
            if ramp.targets[i]:
                modes.append("FC" if h[i] >= 1.0 else "PC>FC")
            else:
                modes.append("PC" if h[i] <= 0.0 else "FC>PC")
        # the reference of the command just computed (tick k + d), as ControllerStatus rows are
        # stamped; fe_act and the estimate are of the measured tick k (the row's lookahead)
        ref = self.ref_command or self.ref or self.executor.hold
        z = self._zeros
        fe_set = ref.fe_set_counts if ref is not None else z
        cmd = self.last_command
        return ControllerStatus(
            state=self.state.value,
            kind=self.params.kind,
            faults=tuple(self.faults),
            tick=self.ticks,
            plan_id=self.executor.active_plan_id,
            sample=0 if ref is None else int(ref.sample),
            moving=self.executor.moving,
            stopping=self.executor.stopping,
            queued=len(self.executor.queue),
            watchdog_missed=self.watchdog.missed,
            watchdog_total_missed=self.watchdog.total_missed,
            k_i=float(self.law.ki.value),
            tensioning_progress=float(self.tensioning.progress),
            mode=tuple(modes),
            fc_cables=tuple(int(i) + 1 for i in np.flatnonzero(ramp.targets)),
            h=h.copy(),
            fe_set_counts=np.array(fe_set, dtype=float),
            fe_act_counts=self.fe_act.copy(),
            delta_theta_counts=np.where(h > 0.0, self.law.delta_theta, 0.0),
            command_counts=z.copy() if cmd is None else np.array(cmd.position_counts, dtype=float),
            velocity_ff_counts_per_s=(z.copy() if cmd is None
                                      else np.array(cmd.velocity_ff_counts_per_s, dtype=float)),
            tension_des_n=z.copy() if ref is None else np.array(ref.tensions_n, dtype=float),
            tension_est_n=self.tension_est.copy(),
        )
