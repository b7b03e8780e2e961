"""Drive-side set-point queue: what a CSP servo bridge (and hw_sim) does with stamped commands.

The controller sends each DriveCommand ``d`` ticks ahead (lookahead), stamped with the tick it
is for. The drive side keeps the commands in a short queue and, every cycle, applies the one
stamped for that cycle. When none is there the drive is *starved* and follows the documented
CSP behaviour (src/corhda_msgs/README.md, docs/realtime.md):

1. ``extrapolate_ticks`` cycles: extrapolate the last applied set-point with its velocity
   feed-forward (position += v_ff T per cycle, v_ff kept). A command arriving in time for a
   later cycle is applied again at once: nothing latches.
2. then ``hold_ticks`` cycles: hold at zero velocity (the last extrapolated position, v_ff = 0,
   torque on): the drives' position loop brings the motors to rest within their torque limit.
   This is the start of a quick stop and it latches.
3. then quick stop with brakes: ``enable`` false (torque off, holding brakes closed).

Starvation is counted only while the last applied command enables a drive: disabled drives
(torque off, brakes closed) stay as they are, whatever arrives late.

A latched quick stop ends only when the controller acknowledges it: a command with
``enable = False`` is applied (the controller disabled the drives; it must re-home from measured
state before it enables them again). Until then every command is ignored (counted).

Queue rules (one command per tick): a second command for a tick already queued is a
*duplicate* when identical (ignored) and a *conflict* otherwise (the first one stays, counted);
a command for a tick already past is *late* (dropped, counted) unless it repeats exactly the command
applied for that tick (a re-send answering a repeated state: a duplicate); one more than
``capacity_ticks`` ahead of the current tick is *too early* (dropped, counted).

Pure Python/numpy, no ROS: hw_sim, the in-process lockstep harness and tests use this one
implementation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .drive import DriveCommandArrays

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

# Drive status bits the queue sets (DriveState.msg bits 5 and 6) and the DriveState.command_source
# code of each event (DriveState.COMMAND_*).
STATUS_SETPOINT_EXTRAPOLATED = 1 << 5
STATUS_QUICK_STOP = 1 << 6
STATUS_BITS_OF_EVENT = {APPLIED: 0, IDLE: 0, EXTRAPOLATED: STATUS_SETPOINT_EXTRAPOLATED,
                        HELD: STATUS_QUICK_STOP, QUICK_STOP: STATUS_QUICK_STOP}
COMMAND_SOURCE = {IDLE: 0, APPLIED: 1, EXTRAPOLATED: 2, HELD: 3, QUICK_STOP: 4}


def _same(a: DriveCommandArrays, b: DriveCommandArrays) -> bool:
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

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


@dataclass
class SetpointQueue:
    """Stamped set-points of m drives, applied one per tick (see the module docstring)."""

    num_cables: int
    period_s: float
    extrapolate_ticks: int = 4
    hold_ticks: int = 200
    capacity_ticks: int = 32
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
        self._pending: dict[int, DriveCommandArrays] = {}
        self._last: DriveCommandArrays | None = None
        self._last_tick = -1
        self._applied: tuple[int, DriveCommandArrays] | None = None
        self._starved_run = 0
        self._stopped = False
        self._stop_run = 0
        self._started = False
        self.tick = 0
        self.last_event = IDLE

    # ------------------------------------------------------------------ set-up
    def reset(self, tick: int, hold: DriveCommandArrays) -> None:
        """Start (or restart) at ``tick``; ``hold`` is what the drives do before any command."""
        self._pending.clear()
        self._last = hold
        self._last_tick = int(tick) - 1
        self._applied: tuple[int, DriveCommandArrays] | None = None    # the last applied (tick, command)
        self._starved_run = 0
        self._stopped = False
        self._stop_run = 0
        self._started = False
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

    def has(self, tick: int) -> bool:
        return int(tick) in self._pending

    def lead_ticks(self) -> int:
        """How far ahead the queue reaches: the largest queued tick minus the current tick (-1: empty)."""
        return (max(self._pending) - self.tick) if self._pending else -1

    # ------------------------------------------------------------------ input
    def push(self, tick: int, cmd: DriveCommandArrays) -> str:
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
    def take(self, tick: int | None = None) -> tuple[DriveCommandArrays, str]:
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
            if cmd is not None and not np.any(cmd.enable):
                self._stopped = False     # acknowledged: the controller disabled the drives
                return self._apply(tick, cmd)
            if cmd is not None:
                c.ignored_in_stop += 1
            return self._starve(tick)
        if cmd is not None:
            return self._apply(tick, cmd)
        if not self._started or not np.any(self._last.enable):
            self.last_event = IDLE        # nothing enabled: nothing to keep fed
            return self._last, IDLE
        return self._starve(tick)

    def _apply(self, tick: int, cmd: DriveCommandArrays) -> tuple[DriveCommandArrays, str]:
        self._last, self._last_tick = cmd, tick
        self._applied = (tick, cmd)
        self._starved_run = 0
        self._started = True
        self.counters.applied += 1
        self.last_event = APPLIED
        return cmd, APPLIED

    def _starve(self, tick: int) -> tuple[DriveCommandArrays, str]:
        c = self.counters
        c.starved += 1
        self._starved_run += 1
        last = self._last
        n_ex, n_hold = self.extrapolate_ticks, self.hold_ticks
        if self._starved_run <= n_ex and not self._stopped:
            c.extrapolated += 1
            steps = tick - self._last_tick
            pos = last.position_counts + np.rint(last.velocity_ff_counts_per_s * self.period_s * steps
                                                 ).astype(np.int64)
            self.last_event = EXTRAPOLATED
            return DriveCommandArrays(pos, last.velocity_ff_counts_per_s, last.enable), EXTRAPOLATED
        if not self._stopped:
            # freeze the set-point where extrapolation left it; the quick stop latches here
            steps = min(tick - self._last_tick - 1, n_ex)
            pos = last.position_counts + np.rint(last.velocity_ff_counts_per_s * self.period_s * steps
                                                 ).astype(np.int64)
            self._last = DriveCommandArrays(pos, np.zeros(self.num_cables), last.enable)
            self._last_tick = tick
            self._stopped = True
            self._stop_run = 0
            c.quick_stops += 1
        self._stop_run += 1
        if self._stop_run <= n_hold and np.any(self._last.enable):
            c.held += 1
            self.last_event = HELD
            return self._last, HELD
        c.quick_stop_ticks += 1
        off = DriveCommandArrays(self._last.position_counts, np.zeros(self.num_cables),
                                 np.zeros(self.num_cables, dtype=bool))
        self.last_event = QUICK_STOP
        return off, QUICK_STOP
