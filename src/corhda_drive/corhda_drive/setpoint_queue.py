"""Drive-side set-point queue: what a CSP servo bridge (and hw_sim) does with stamped commands.

The controller sends each DriveCommand ``d`` ticks ahead (lookahead), stamped with the tick it
is for. The drive side keeps the commands in a short queue and, every cycle, applies the one
stamped for that cycle. When none is there the drive is *starved* and follows the documented
CSP behaviour (src/corhda_msgs/README.md, docs/realtime.md):

1. ``extrapolate_ticks`` cycles: continue the motion. When the last applied command lies on a
   :class:`~corhda_drive.drive_io.DrivePath` the controller sent (its ``path_id``), the
   set-points follow that path at the command's path rate (the plan's own feed-forward, all
   axes consistent), and past its last sample along the path the command names next
   (``next_path_id``: the next plan, queued back to back, from its sample 0), as the controller
   itself goes on; a command at a sample < 0 announces a plan that starts from rest that many ticks
   later, which the extrapolation starts on the same tick (a stop that latches before it leaves the
   EE at rest at the plan's sample 0); otherwise the last set-point is extrapolated with its velocity
   feed-forward (position += v_ff T per cycle). A command arriving in time for a later cycle
   is applied again at once: nothing latches.
2. then the stop, which latches. **Along the path** when there is one (a controlled stop, IEC
   60204-1 category 2, the controller's own stop law): the path rate falls linearly to 0 in
   the path's ``stop_time_s`` while the set-points follow the path, the dynamic part of the
   FE_set shrinking with the rate (:meth:`DrivePath.setpoint`: towards each pose's hold FD at
   rest), the closed-loop correction of the last applied command fading out over the path's
   ``correction_fade_ticks``; the EE comes to rest on its planned path with the cables
   consistent and the force-controlled ones pulled. **Per axis** only without a path (the EE at
   rest: hold, tensioning; or a path that never arrived, counted in ``axis_stops``): the
   set-point is frozen where extrapolation left it.
3. then ``hold_ticks`` cycles at rest (v_ff = 0, torque on), then the brakes: ``enable`` false
   (torque off, holding brakes closed).

Plausibility (as a CiA 402 drive checks its set-points): an enabling command whose step from
the drive's previous set-point exceeds ``max_step_counts`` (the axis's speed) or whose step
changes by more than ``max_step_change_counts`` (its acceleration and torque), or, from rest
(the first enabling command after a disabled or idle drive), that starts more than
``max_start_step_counts`` from the drive's set-point, is refused (``refused``,
:attr:`SetpointQueue.fault`, status bit 7) and the stop latches at once: nothing moves towards it.
:func:`plausibility_limits` derives the limits from the robot's winch and drive.

Following-error window (as a CiA 402 drive's 0x6065 / 0x6066): an enabled axis whose |FE| stays
above ``fe_window_counts`` for ``fe_window_ticks`` cycles in a row is not following its set-points
(blocked, runaway, a winch that slips); its drive faults (status bit 1 on that axis, named in
:attr:`SetpointQueue.fault`) and the stop latches at once, along the path when there is one (a
per-axis torque-off would drop the EE). :func:`fe_window_counts` sets the window above the largest FE
the force control itself commands (the FE of a full torque, c'_f tau_max, Eq. 3.8), so HC-e never
trips it. It is acknowledged as a latched stop is (below).

Starvation is counted only while the last applied command enables a drive: disabled drives
(torque off, brakes closed) stay as they are, whatever arrives late.

A latched stop ends only when the controller acknowledges it: a command with ``enable = False``
is applied (the controller disabled the drives; it must re-home from measured state before it
enables them again), and only once the drives have held at rest for ``ACK_AT_REST_TICKS`` (a
disabling command while the stop still brakes along the path, or right after a per-axis stop, is
ignored: torque off mid-motion would drop the cables). Until then every command is ignored (counted).

Queue rules (one command per tick): a second command for a tick already queued is a
*duplicate* when identical (ignored) and a *conflict* otherwise (the first one stays, counted);
a command for a tick already past is *late* (dropped, counted) unless it repeats exactly the command
applied for that tick (a re-send answering a repeated state: a duplicate); one more than
``capacity_ticks`` ahead of the current tick is *too early* (dropped, counted).

Pure Python/numpy, no ROS: hw_sim, the in-process lockstep harness and tests use this one
implementation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .drive_io import (
    COMMAND_APPLIED,
    COMMAND_EXTRAPOLATED,
    COMMAND_HELD,
    COMMAND_IDLE,
    COMMAND_QUICK_STOP,
    COMMAND_STOPPING,
    STATUS_FAULT,
    STATUS_QUICK_STOP,
    STATUS_SETPOINT_EXTRAPOLATED,
    STATUS_SETPOINT_REFUSED,
    DriveCommand,
    DrivePath,
)

# What push() did with a command.
QUEUED = "queued"
DUPLICATE = "duplicate"
CONFLICT = "conflict"
LATE = "late"
TOO_EARLY = "too_early"
IGNORED_IN_STOP = "ignored_in_stop"

# What take() applied this tick.
APPLIED = "applied"            # the command stamped for this tick
IDLE = "idle"                  # no command and nothing enabled (start-up, or disabled): drives as they are
EXTRAPOLATED = "extrapolated"  # starved: last set-point extrapolated with its feed-forward
HELD = "held"                  # starved: holding at zero velocity (quick stop, torque on)
QUICK_STOP = "quick_stop"      # latched quick stop, brakes closed
STOPPING = "stopping"          # latched stop, braking along the drive path (all axes consistent)

# Drive status bits the queue sets (DriveState.msg bits 5-7) and the DriveState.command_source
# code of each event (DriveState.COMMAND_*).
STATUS_BITS_OF_EVENT = {APPLIED: 0, IDLE: 0, EXTRAPOLATED: STATUS_SETPOINT_EXTRAPOLATED,
                        HELD: STATUS_QUICK_STOP, QUICK_STOP: STATUS_QUICK_STOP, STOPPING: STATUS_QUICK_STOP}
COMMAND_SOURCE = {IDLE: COMMAND_IDLE, APPLIED: COMMAND_APPLIED, EXTRAPOLATED: COMMAND_EXTRAPOLATED,
                  HELD: COMMAND_HELD, QUICK_STOP: COMMAND_QUICK_STOP, STOPPING: COMMAND_STOPPING}

#: the drive side's defaults (hw_sim's parameters and the in-process harness alike): cycles the
#: motion is continued without commands before the stop latches, then cycles held at rest before the brakes
DEFAULT_EXTRAPOLATE_TICKS = 10
DEFAULT_HOLD_TICKS = 200
#: a latched stop takes the controller's acknowledgment (a disabling command) only once the drives
#: have held at rest this long (or hold_ticks, if shorter): brakes closed on moving drums drop cables
ACK_AT_REST_TICKS = 50
#: drive paths kept (by id, the newest): the active plan's, the next one's, and spares
MAX_PATHS = 4
#: margin of the plausibility limits over the axis's physics (:func:`plausibility_limits`)
PLAUSIBILITY_MARGIN = 1.5


def plausibility_limits(winch, period_s: float, f_max_n: float, fe_per_torque_counts_per_nm: float,
                        margin: float = PLAUSIBILITY_MARGIN) -> tuple[float, float, float]:
    """(max step, max change of step, max step from rest) [counts per tick] an axis can follow,
    times ``margin``. The step at the motor's top speed (``speed_max_rpm``); the step change at the
    acceleration its peak torque gives the drum against the largest cable force,
    (tau_max + f_max r_D) / J_D, plus the set-point shift of a full torque step (c'_f tau_max: a
    CSP set-point carries the FE the force control commands, Eq. 3.8); from rest (the first
    enabling command after a disabled or idle drive) only the acceleration: such a command starts
    at the drive's present set-point."""
    cpr = float(winch.encoder_counts_per_rev) / (2.0 * math.pi)
    omega_max = 2.0 * math.pi * float(winch.speed_max_rpm) / 60.0
    alpha_max = (float(winch.torque_max_nm) + float(f_max_n) * float(winch.drum_radius_m)) / float(winch.inertia_kgm2)
    accel = alpha_max * period_s**2 * cpr
    torque = float(fe_per_torque_counts_per_nm) * float(winch.torque_max_nm)
    return margin * omega_max * period_s * cpr, margin * (accel + torque), margin * accel


#: following-error window: margin over c'_f tau_max, and the cycles in a row beyond it that fault
FE_WINDOW_MARGIN = 2.0
FE_WINDOW_TICKS = 10


def fe_window_counts(winch, fe_per_torque_counts_per_nm: float, margin: float = FE_WINDOW_MARGIN) -> float:
    """The following-error window [counts]: ``margin`` times the FE of the motor's peak torque (c'_f
    tau_max, the largest FE the force control can ask for: HC-e's force signal at f_max is below it)."""
    return float(margin) * float(fe_per_torque_counts_per_nm) * float(winch.torque_max_nm)


def drive_limits(robot, period_s: float) -> dict[str, float]:
    """The drive side's checks of a robot (nominal winch and drive, f_max) as SetpointQueue keywords:
    the plausibility limits and the following-error window. hw_sim, the harness and a bridge use these."""
    step, dstep, start = plausibility_limits(robot.winch, period_s, robot.tension.f_max_n,
                                             robot.drive.fe_per_torque_counts_per_nm)
    return {"max_step_counts": step, "max_step_change_counts": dstep, "max_start_step_counts": start,
            "fe_window_counts": fe_window_counts(robot.winch, robot.drive.fe_per_torque_counts_per_nm)}


class _Branch:
    """The drive side's own continuation along a drive path from the last applied command (and,
    extrapolating past its end, along the path the command names next: plans back to back)."""

    __slots__ = ("path", "sample", "rate", "delta", "enable", "at_rest", "period", "ticks", "next_path")

    def __init__(self, path: DrivePath, cmd: DriveCommand, period_s: float,
                 next_path: DrivePath | None = None) -> None:
        self.path, self.period, self.next_path = path, float(period_s), next_path
        self.sample, self.rate = float(cmd.path_sample), float(cmd.path_rate)
        # the closed-loop part of the last command (FC corrections, bias): fades out over the branch
        self.delta = np.asarray(cmd.position_counts, dtype=float) - path.setpoint(self.sample, self.rate)
        self.enable = cmd.enable
        self.at_rest = False
        self.ticks = 0

    def advance(self, braking: bool) -> DriveCommand:
        p = self.path
        if braking and self.sample < 0.0:
            # the plan was announced, not started: the EE is at rest at its sample 0 and stays there
            self.at_rest = True
        else:
            if braking:          # the executor's stop law: rate first, then the sample moves by it
                self.rate = max(self.rate - self.period / p.stop_time_s, 0.0)
            end = p.num_samples - 1.0
            if not braking and self.next_path is not None and self.rate >= 1.0 and self.sample + self.rate > end:
                # the controller's next plan starts where this one ends (its sample 0): carry on along
                # it, as the controller does; a stop brakes along it from there
                p, self.path, self.next_path = self.next_path, self.next_path, None
                self.sample -= end
                end = p.num_samples - 1.0
            self.sample = min(self.sample + self.rate, end)
            if braking and (self.rate <= 0.0 or self.sample >= p.num_samples - 1.0):
                self.at_rest = True
                self.rate = 0.0
        self.ticks += 1
        fade = p.correction_fade_ticks
        keep = max(1.0 - self.ticks / fade, 0.0) if fade > 0 else 1.0
        pos = np.rint(p.setpoint(self.sample, self.rate) + keep * self.delta).astype(np.int64)
        return DriveCommand(pos, p.velocity(self.sample, self.rate), self.enable)


def _same(a: DriveCommand, b: DriveCommand) -> bool:
    return (np.array_equal(a.position_counts, b.position_counts)
            and np.array_equal(a.velocity_ff_counts_per_s, b.velocity_ff_counts_per_s)
            and np.array_equal(a.enable, b.enable))


class SetpointQueueError(ValueError):
    """Bad configuration of the queue."""


@dataclass
class QueueCounters:
    """Running totals since the last reset (all in ticks or commands)."""

    applied: int = 0
    starved: int = 0               # ticks without their own command (extrapolated + held + quick stop)
    extrapolated: int = 0
    held: int = 0
    quick_stop_ticks: int = 0
    quick_stops: int = 0           # times a quick stop latched
    late: int = 0
    duplicates: int = 0
    conflicts: int = 0
    too_early: int = 0
    ignored_in_stop: int = 0
    path_stops: int = 0            # stops along a drive path (controlled, all axes consistent)
    axis_stops: int = 0            # stops per axis (no path: the EE at rest, or the path missing)
    stopping: int = 0              # ticks braking along a path
    refused: int = 0               # commands refused by the plausibility check
    fe_window_faults: int = 0      # axes faulted by the following-error window

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


@dataclass
class SetpointQueue:
    """Stamped set-points of m drives, applied one per tick (see the module docstring)."""

    num_cables: int
    period_s: float
    extrapolate_ticks: int = DEFAULT_EXTRAPOLATE_TICKS
    hold_ticks: int = DEFAULT_HOLD_TICKS
    capacity_ticks: int = 32
    max_step_counts: float | None = None          # plausibility: step per tick (None: unchecked)
    max_step_change_counts: float | None = None   # plausibility: change of step per tick
    max_start_step_counts: float | None = None    # plausibility: step from rest (first after disabled/idle)
    fe_window_counts: float | None = None         # following-error window (None: unchecked)
    fe_window_ticks: int = FE_WINDOW_TICKS
    counters: QueueCounters = field(default_factory=QueueCounters)

    def __post_init__(self) -> None:
        if self.num_cables < 1:
            raise SetpointQueueError(f"num_cables must be >= 1, got {self.num_cables}")
        if not (self.period_s > 0.0):
            raise SetpointQueueError(f"period_s must be > 0, got {self.period_s}")
        for name in ("extrapolate_ticks", "hold_ticks"):
            if getattr(self, name) < 0:
                raise SetpointQueueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.capacity_ticks < 1:
            raise SetpointQueueError(f"capacity_ticks must be >= 1, got {self.capacity_ticks}")
        if self.fe_window_ticks < 1:
            raise SetpointQueueError(f"fe_window_ticks must be >= 1, got {self.fe_window_ticks}")
        for name in ("max_step_counts", "max_step_change_counts", "max_start_step_counts", "fe_window_counts"):
            v = getattr(self, name)
            if v is not None and not (v > 0.0):
                raise SetpointQueueError(f"{name} must be > 0 or None, got {v}")
        self._paths: dict[int, DrivePath] = {}
        self._pending: dict[int, DriveCommand] = {}
        self._last: DriveCommand | None = None
        self._last_tick = -1
        self._applied: tuple[int, DriveCommand] | None = None
        self._starved_run = 0
        self._stopped = False
        self._stop_run = 0
        self._started = False
        self._branch = None
        self._out_pos: np.ndarray | None = None
        self._out_step = np.zeros(self.num_cables)
        self._stop_now = False
        self._fe_run = np.zeros(self.num_cables, dtype=np.int64)
        self._fe_faulted = np.zeros(self.num_cables, dtype=bool)
        self.fault = ""
        self.tick = 0
        self.last_event = IDLE

    # ------------------------------------------------------------------ set-up
    def reset(self, tick: int, hold: DriveCommand) -> None:
        """Start (or restart) at ``tick``; ``hold`` is what the drives do before any command."""
        self._pending.clear()
        self._last = hold
        self._last_tick = int(tick) - 1
        self._applied: tuple[int, DriveCommand] | None = None    # the last applied (tick, command)
        self._starved_run = 0
        self._stopped = False
        self._stop_run = 0
        self._started = False
        self._branch: _Branch | None = None
        self._out_pos = np.asarray(hold.position_counts, dtype=np.int64)   # the drive's set-point
        self._out_step = np.zeros(self.num_cables)                          # its last step
        self._stop_now = False
        self._paths.clear()
        self._fe_run = np.zeros(self.num_cables, dtype=np.int64)     # cycles in a row beyond the FE window
        self._fe_faulted = np.zeros(self.num_cables, dtype=bool)     # axes faulted by it
        self.fault = ""               # the refusal / FE-window fault that latched the stop ("" none)
        self.tick = int(tick)
        self.last_event = IDLE
        self.counters = QueueCounters()

    # ------------------------------------------------------------------ state
    @property
    def in_quick_stop(self) -> bool:
        """True from the first held tick until the controller acknowledged with enable = False."""
        return self._stopped

    @property
    def starved_run(self) -> int:
        """Consecutive starved ticks up to now (0 after an applied command)."""
        return self._starved_run

    @property
    def depth(self) -> int:
        """Commands waiting for a future tick."""
        return len(self._pending)

    @property
    def stopping_along_path(self) -> bool:
        """True while the latched stop brakes along a drive path (or holds where it ended)."""
        return self._stopped and self._branch is not None

    def has(self, tick: int) -> bool:
        return int(tick) in self._pending

    def add_path(self, path: DrivePath) -> None:
        """Keep a drive path (the newest :data:`MAX_PATHS` by id) for the stops along it."""
        if path.position_counts.shape[1] != self.num_cables:
            raise SetpointQueueError(f"drive path {path.path_id}: {path.position_counts.shape[1]} cables, "
                                     f"the drive has {self.num_cables}")
        self._paths.pop(path.path_id, None)
        self._paths[path.path_id] = path
        while len(self._paths) > MAX_PATHS:
            del self._paths[next(iter(self._paths))]

    def with_status(self, state, event: str):
        """The drive state of the cycle that applied ``event``, with the queue's status bits (5-7) set on
        every drive (bit 7 while a refused set-point's stop is latched) and bit 1 on an axis the FE
        window faulted; the same object if none. Judges the FE window on this state first."""
        self._check_fe_window(state)
        refused = bool(self.fault) and not self._fe_faulted.any()
        bits = STATUS_BITS_OF_EVENT[event] | (STATUS_SETPOINT_REFUSED if refused else 0)
        if (not bits and not self._fe_faulted.any()) or state.status_word is None:
            return state
        words = np.asarray(state.status_word) | int(bits)
        if self._fe_faulted.any():
            words = np.where(self._fe_faulted, words | STATUS_FAULT, words)
        return dataclasses.replace(state, status_word=words)

    def _check_fe_window(self, state) -> None:
        """The following-error window on the state that ends a cycle (module docstring)."""
        if self.fe_window_counts is None or self._last is None or state.following_error_counts is None:
            return
        enabled = np.broadcast_to(np.asarray(self._last.enable, dtype=bool), (self.num_cables,))
        over = enabled & (np.abs(np.asarray(state.following_error_counts, dtype=float)) > self.fe_window_counts)
        self._fe_run = np.where(over, self._fe_run + 1, 0)
        new = (self._fe_run >= self.fe_window_ticks) & ~self._fe_faulted
        if not new.any() or self._fe_faulted.any():
            return
        i = int(np.argmax(new))
        self._fe_faulted[i] = True
        self.counters.fe_window_faults += 1
        fe = float(np.asarray(state.following_error_counts, dtype=float)[i])
        self.fault = (f"following error window on cable {i + 1}: |FE| {abs(fe):.0f} counts above "
                      f"{self.fe_window_counts:.0f} for {self.fe_window_ticks} cycles (tick {state.tick})")
        self._stop_now = True         # the axis is not following: stop at once, along the path

    def lead_ticks(self) -> int:
        """How far ahead the queue reaches: the largest queued tick minus the current tick (-1: empty)."""
        return (max(self._pending) - self.tick) if self._pending else -1

    # ------------------------------------------------------------------ input
    def push(self, tick: int, cmd: DriveCommand) -> str:
        """Queue the command for ``tick``; returns what was done with it (QUEUED, LATE, ...)."""
        tick = int(tick)
        c = self.counters
        if tick < self.tick:
            if self._applied is not None and tick == self._applied[0] and _same(self._applied[1], cmd):
                c.duplicates += 1          # the command applied for that tick, sent again
                return DUPLICATE
            c.late += 1
            return LATE
        if tick > self.tick + self.capacity_ticks:
            c.too_early += 1
            return TOO_EARLY
        old = self._pending.get(tick)
        if old is not None:
            if _same(old, cmd):
                c.duplicates += 1
                return DUPLICATE
            c.conflicts += 1
            return CONFLICT
        self._pending[tick] = cmd
        return QUEUED

    # ------------------------------------------------------------------ output
    def take(self, tick: int | None = None) -> tuple[DriveCommand, str]:
        """The command to apply during ``tick`` (default: the queue's current tick), then advance.

        Returns (command, event) with event one of APPLIED, IDLE, EXTRAPOLATED, HELD, QUICK_STOP.
        """
        tick = self.tick if tick is None else int(tick)
        if tick < self.tick:
            raise SetpointQueueError(f"take({tick}): the queue is already at tick {self.tick}")
        for stale in [k for k in self._pending if k < tick]:
            del self._pending[stale]      # skipped ticks (take jumped ahead): their commands are late
            self.counters.late += 1
        self.tick = tick + 1
        cmd = self._pending.pop(tick, None)
        c = self.counters
        if self._stopped:
            at_rest = (self._branch is None or self._branch.at_rest) and (
                self._stop_run >= min(ACK_AT_REST_TICKS, self.hold_ticks) or not np.any(self._last.enable))
            if cmd is not None and not np.any(cmd.enable) and at_rest:
                self._stopped = False     # acknowledged at rest: the controller disabled the drives
                self.fault = ""
                self._fe_faulted[:] = False
                self._fe_run[:] = 0
                return self._out(self._apply(tick, cmd))
            if cmd is not None:
                c.ignored_in_stop += 1
            return self._out(self._starve(tick))
        if self._stop_now and self.fault:
            # a drive-side fault between cycles (the FE window): no command is followed any more
            if cmd is not None:
                c.ignored_in_stop += 1
            return self._out(self._starve(tick))
        if cmd is not None:
            why = self._implausible(cmd)
            if not why:
                return self._out(self._apply(tick, cmd))
            c.refused += 1
            self.fault = f"set-point for tick {tick} refused: {why}"
            self._stop_now = True         # the stream is not to be trusted: stop at once
            if not self._started or not np.any(self._last.enable):
                self._started = True      # nothing was moving: the latched stop holds the brakes
            return self._out(self._starve(tick))
        if not self._started or not np.any(self._last.enable):
            self.last_event = IDLE        # nothing enabled: nothing to keep fed
            return self._out((self._last, IDLE))
        return self._out(self._starve(tick))

    def _out(self, result: tuple[DriveCommand, str]) -> tuple[DriveCommand, str]:
        """Track the set-point the drive follows (the plausibility check's reference)."""
        cmd, _ = result
        pos = np.asarray(cmd.position_counts, dtype=np.int64)
        if self._out_pos is None or not np.any(cmd.enable):
            self._out_step = np.zeros(self.num_cables)
        else:
            self._out_step = (pos - self._out_pos).astype(float)
        self._out_pos = pos
        return result

    def _implausible(self, cmd: DriveCommand) -> str:
        """Why an enabling command is beyond what the axes can follow ("" if it is not)."""
        if self._out_pos is None or not np.any(cmd.enable):
            return ""
        step = np.asarray(cmd.position_counts, dtype=float) - self._out_pos
        if self.max_step_counts is not None:
            i = int(np.argmax(np.abs(step)))
            if abs(step[i]) > self.max_step_counts:
                return (f"cable {i + 1} steps {step[i]:.0f} counts in one cycle, beyond the axis's speed "
                        f"({self.max_step_counts:.0f} counts per cycle)")
        moving = bool(np.any(self._last.enable)) and self._started
        limit = self.max_step_change_counts if moving else self.max_start_step_counts
        if limit is not None:
            dstep = step - (self._out_step if moving else 0.0)
            i = int(np.argmax(np.abs(dstep)))
            if abs(dstep[i]) > limit:
                if not moving:
                    return (f"cable {i + 1} starts {step[i]:.0f} counts from the drive's set-point, far beyond what "
                            f"the axis can do from rest in one cycle ({limit:.0f} counts)")
                return (f"cable {i + 1} step changes by {dstep[i]:.0f} counts in one cycle, beyond the axis's "
                        f"acceleration and torque ({limit:.0f} counts per cycle)")
        return ""

    def _apply(self, tick: int, cmd: DriveCommand) -> tuple[DriveCommand, str]:
        self._last, self._last_tick = cmd, tick
        self._applied = (tick, cmd)
        self._starved_run = 0
        self._branch = None
        self._started = True
        self.counters.applied += 1
        self.last_event = APPLIED
        return cmd, APPLIED

    def _new_branch(self) -> _Branch | None:
        """The continuation along the last applied command's drive path, if the drive has it."""
        last = self._applied[1] if self._applied is not None else None
        if last is None or not last.path_id or not np.any(last.enable) or last is not self._last:
            return None
        path = self._paths.get(int(last.path_id))
        nxt = self._paths.get(int(last.next_path_id)) if last.next_path_id else None
        return None if path is None else _Branch(path, last, self.period_s, nxt)

    def _starve(self, tick: int) -> tuple[DriveCommand, str]:
        c = self.counters
        c.starved += 1
        self._starved_run += 1
        if self._starved_run == 1 and not self._stopped:
            self._branch = self._new_branch()
        br = self._branch
        last = self._last
        n_ex, n_hold = self.extrapolate_ticks, self.hold_ticks
        if self._starved_run <= n_ex and not self._stopped and not self._stop_now:
            c.extrapolated += 1
            self.last_event = EXTRAPOLATED
            if br is not None:
                return br.advance(braking=False), EXTRAPOLATED
            steps = tick - self._last_tick
            pos = last.position_counts + np.rint(last.velocity_ff_counts_per_s * self.period_s * steps
                                                 ).astype(np.int64)
            return DriveCommand(pos, last.velocity_ff_counts_per_s, last.enable), EXTRAPOLATED
        if not self._stopped:
            self._stopped = True          # the stop latches here
            self._stop_run = 0
            c.quick_stops += 1
            if br is not None:
                c.path_stops += 1
            else:
                c.axis_stops += 1
                # freeze the set-point where extrapolation left it
                steps = min(tick - self._last_tick - 1, n_ex) if not self._stop_now else 0
                pos = last.position_counts + np.rint(last.velocity_ff_counts_per_s * self.period_s * steps
                                                     ).astype(np.int64)
                self._last = DriveCommand(pos, np.zeros(self.num_cables), last.enable)
                self._last_tick = tick
            self._stop_now = False
        if br is not None and not br.at_rest:
            cmd = br.advance(braking=True)
            c.stopping += 1
            if br.at_rest:                # the EE is at rest on its path: hold there
                self._last = DriveCommand(cmd.position_counts, np.zeros(self.num_cables), last.enable)
                self._last_tick = tick
            self.last_event = STOPPING
            return cmd, STOPPING
        self._stop_run += 1
        if self._stop_run <= n_hold and np.any(self._last.enable):
            c.held += 1
            self.last_event = HELD
            return self._last, HELD
        c.quick_stop_ticks += 1
        off = DriveCommand(self._last.position_counts, np.zeros(self.num_cables),
                                 np.zeros(self.num_cables, dtype=bool))
        self.last_event = QUICK_STOP
        return off, QUICK_STOP
