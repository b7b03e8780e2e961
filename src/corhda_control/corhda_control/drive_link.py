"""The controller's side of the drive link: one command per drive tick, whatever the link does.

Pure (no rclpy): the hybrid_controller node and the in-process harness (corhda_eval.closed_loop)
both run it, so validation and robustness measure the sequencing the robot runs. The caller
hands in each drive state as it arrives (:meth:`DriveLink.on_state`) and publishes, in order,
what :meth:`DriveLink.pop_outbox` returns: :class:`corhda_drive.drive_io.DrivePath` objects
(each before the first command that lies on it) and :class:`LinkCommand` objects.

The rules (docs/realtime.md, docs/safety.md):
- the first state of a drive run (its epoch) homes the controller and primes ticks k..k+d-1 with
  the disabled command; enable follows with the next state (``auto_enable``);
- a repeated or older state re-sends the commands already sent for its tick onwards (idempotent);
- a state far ahead of the sequence (> ``MAX_TICK_JUMP``) is ignored; ``IMPLAUSIBLE_FAULT_RUN`` of
  them in a row fault the controller;
- a gap (states lost) is filled with watchdog ticks (one command per drive tick, the plan time in
  step with the drive); a gap longer than ``gap_limit`` faults;
- a state of another epoch (the drive side restarted) faults; the next enable adopts the new run
  (and answers why it refused), the one after re-homes the hold from the measured state;
- :meth:`resync` (lifecycle re-activation): the next state restarts the stream, nothing judged;
- liveness (:meth:`check_liveness`): the newest state older than the limit, seen by two checks
  5+ ms apart, faults; states that resume after it fault the core again (stop, never carry on).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from corhda_control.core import ControllerCore
from corhda_control.interfaces import DriveCommand, DriveState
from corhda_control.safety import ControllerStateError, State

MAX_TICK_JUMP = 1000          # a drive state this far ahead of the last one is implausible
IMPLAUSIBLE_FAULT_RUN = 20    # ... and this many in a row fault the controller
LIVENESS_CONFIRM_S = 0.005    # two liveness checks this far apart must both see the silence
LIVENESS_ARM_TICKS = 100      # liveness is judged once this many states streamed (start-up hiccups aside)


@dataclass(frozen=True)
class LinkCommand:
    """One command to send: ``command`` (integer counts, stamped with the tick it is for), computed
    from the drive state of ``source_tick``."""

    command: DriveCommand
    source_tick: int

    @property
    def tick(self) -> int:
        return int(self.command.tick)


Log = Callable[[str, str], None]     # (level "info" | "warning" | "error", text)


def _no_log(level: str, text: str) -> None:
    return None


class DriveLink:
    """Sequencing, liveness and recovery of the command stream to one drive run (see module doc).

    ``home(state) -> str`` homes the core from the first state of a run and returns "" or the
    reason every enable is refused (e.g. the absolute encoder reference disagrees); ``fault(reason)``
    reports a fault found between ticks (default: the core's own fault).
    """

    def __init__(self, core: ControllerCore, lookahead_ticks: int, *, lockstep: bool, gap_limit: int,
                 home: Callable[[DriveState], str], auto_enable: bool = True,
                 fault: Callable[[str], None] | None = None, log: Log = _no_log,
                 before_answer: Callable[[], None] | None = None) -> None:
        self.core = core
        self.lookahead = int(lookahead_ticks)
        self.lockstep = bool(lockstep)
        self.gap_limit = int(gap_limit)
        self.auto_enable = bool(auto_enable)
        self._home = home
        self._fault = fault or core._fault
        self._log = log
        self._before_answer = before_answer     # e.g. install the plans prepared beside the loop
        self.active = True                     # lifecycle: False, enable is refused
        self.homed = False
        self.homing_refused = ""
        self.epoch: int | None = None          # the drive run we control
        self.last_tick: int | None = None      # newest drive state processed
        self.ticks = 0                         # states answered
        self.duplicate_states = 0
        self.implausible_states = 0
        self.foreign_states = 0
        self.filled_ticks = 0
        self._implausible_run = 0
        self._foreign_epochs: set[int] = set()
        self._newest_foreign: int | None = None
        self._sent: dict[int, LinkCommand] = {}   # the last commands by tick (re-sent on a repeated state)
        self._outbox: list = []
        self._pending_enable = False
        self._resync = False
        self._liveness_fault = False
        self._last_state_wall: float | None = None
        self._last_check = (0.0, False)

    # -- what the caller publishes ---------------------------------------------------------
    def pop_outbox(self) -> list:
        """DrivePath and LinkCommand objects in publishing order (each path before its first command)."""
        out, self._outbox = self._outbox, []
        return out

    def _emit(self, c: LinkCommand) -> None:
        self._outbox.extend(self.core.pop_drive_paths())
        self._outbox.append(c)

    def _send(self, cmd, source_tick: int) -> None:
        """Queue ``cmd`` (computed from the state of ``source_tick``) for tick source_tick + d."""
        if cmd is None:
            return
        stamped = dataclasses.replace(cmd, tick=source_tick + self.lookahead)
        c = LinkCommand(stamped.rounded(np.shape(cmd.position_counts)[0]), max(source_tick, 0))
        self._sent[c.tick] = c
        while len(self._sent) > 2 * (self.lookahead + 1):
            del self._sent[next(iter(self._sent))]
        self._emit(c)

    # -- the cycle ---------------------------------------------------------------------------
    def on_state(self, state: DriveState, epoch: int = 0, now: float | None = None) -> bool:
        """Take one drive state (of drive run ``epoch``, arrived at monotonic time ``now``); True
        when it was answered (the core ticked), False when it was ignored or only re-sent."""
        if self.epoch is not None and epoch != self.epoch:
            self._on_foreign_state(epoch, state.tick)
            return False
        tick = int(state.tick)
        if self._resync:
            self.last_tick = None               # the stream starts afresh: no gap, no jump
        if self.last_tick is not None and tick <= self.last_tick:
            # its commands went out already; the drive re-sends its state when it waits (lockstep):
            # a lost command is sent again, identical
            self.duplicate_states += 1
            for t, c in self._sent.items():
                if t >= tick:
                    self._emit(c)
            return False
        if self.last_tick is not None and tick > self.last_tick + MAX_TICK_JUMP:
            # corrupt, not a state of this run: ignored (no fault latches on one bad message); a drive
            # that really jumped keeps sending such states and faults the controller after a few
            self.implausible_states += 1
            self._implausible_run += 1
            if self._implausible_run == 1:
                self._log("error", f"drive state with tick {tick} after tick {self.last_tick} ignored "
                                   "(implausible jump)")
            if self._implausible_run == IMPLAUSIBLE_FAULT_RUN:
                self._fault(f"drive tick jumped from {self.last_tick} to {tick}")
            return False
        self._implausible_run = 0
        if now is not None:
            self._last_state_wall = now
        core = self.core
        first = not self.homed or self._resync
        if not self.homed:
            self.epoch = epoch
            self.homing_refused = self._home(state) or ""
            self.homed = True
        elif self._resync:
            self._resync = False
            core.watchdog.last_tick = None      # the silence while inactive is no missing state
            core.watchdog.missed = 0
        elif self.last_tick is not None and tick > self.last_tick + 1:
            # one watchdog tick (frozen integrators) per missing state: exactly one command per drive
            # tick; the core faults once watchdog_ticks are missing in a row
            gap = tick - self.last_tick - 1
            if gap > self.gap_limit and core.state is not State.DISABLED:
                core._fault(f"{gap} drive states lost (ticks {self.last_tick + 1}..{tick - 1})")
            for k in range(max(self.last_tick + 1, tick - self.gap_limit), tick):
                self.filled_ticks += 1
                cmd = core.tick(None)
                if self.lockstep or k + self.lookahead > tick:     # not already past at the drive
                    self._send(cmd, k)
        self.last_tick = tick
        if self._liveness_fault:
            self._liveness_fault = False
            core._fault("drive states resumed after a liveness fault")   # stop, do not carry on
        return self._answer(state, tick, first)

    def _answer(self, state: DriveState, tick: int, first: bool) -> bool:
        if self._before_answer is not None:
            self._before_answer()
        cmd = self.core.tick(state)
        if first:
            # prime ticks k .. k+d-1 with what the drive follows now (disabled); enable with the next
            # state, not this one (a writer's first publishes can block while DDS sets up its paths)
            for k in range(tick, tick + self.lookahead):
                self._send(cmd, k - self.lookahead)
            self._pending_enable = self.auto_enable
        self._send(cmd, tick)
        if self._pending_enable and not first:
            self._pending_enable = False
            self.enable(True)
        self.ticks += 1
        return True

    def _on_foreign_state(self, epoch: int, tick) -> None:
        """A state of another drive run: the drive side restarted under us. Never carry on."""
        self.foreign_states += 1
        if self.foreign_states == 1 or self.foreign_states % 1000 == 0:
            self._log("error", f"drive state of epoch {epoch:#x} (tick {tick}) while controlling epoch "
                               f"{self.epoch:#x}: the drive side restarted; commands stop. clear + enable "
                               "adopts the new run, the next enable re-homes from the measured state.")
        self._newest_foreign = epoch
        if epoch not in self._foreign_epochs:
            self._foreign_epochs.add(epoch)
            self._fault(f"drive restarted (epoch {self.epoch:#x} -> {epoch:#x}): reference discarded")

    # -- liveness ----------------------------------------------------------------------------
    @property
    def drive_silent(self) -> bool:
        """True from a liveness fault until drive states come again: no drive side answers."""
        return self._liveness_fault

    def check_liveness(self, now: float, limit_s: float) -> str | None:
        """The fault reason when the newest state is older than ``limit_s`` at two checks 5+ ms apart
        (a check that ran late because this process was busy does not count alone); else None."""
        if not self.homed or self.ticks < LIVENESS_ARM_TICKS or self._last_state_wall is None:
            return None
        age = now - self._last_state_wall
        prev, self._last_check = self._last_check, (now, age > limit_s)
        if age <= limit_s or self._liveness_fault or not prev[1] or now - prev[0] < LIVENESS_CONFIRM_S:
            return None
        self._liveness_fault = True
        reason = (f"liveness: no drive state for {age * 1e3:.0f} ms (limit {limit_s * 1e3:.0f} ms) after tick "
                  f"{self.last_tick}")
        self._fault(reason)
        return reason

    # -- enable, re-activation, restart ------------------------------------------------------
    def enable(self, on: bool) -> tuple[bool, str]:
        """The enable service: (success, why). Never success while the controller cannot follow."""
        if on and not self.homed:
            return False, "no drive state yet (not homed)"
        if on and not self.active:
            return False, "controller not active (lifecycle): activate it first"
        if on and self._newest_foreign is not None:
            # adopt the restarted run; its next states re-home the hold (the encoders are absolute:
            # the homing offsets stay), then the next enable tensions from there
            old, self.epoch = self.epoch, self._newest_foreign
            self._newest_foreign = None
            self._foreign_epochs.clear()
            self._sent.clear()
            self._resync = True
            self.core.last_state = None
            self.core.drive_stopped = True
            msg = (f"adopted the restarted drive run (epoch {old or 0:#x} -> {self.epoch:#x}); enable again once "
                   "its states arrive: it re-homes from where the drives are")
            self._log("warning", msg)
            return False, msg
        if on and self.homing_refused:
            self._log("error", f"enable refused: {self.homing_refused}")
            return False, self.homing_refused
        try:
            if on:
                self.core.enable()
            else:
                self.core.disable()
        except ControllerStateError as exc:
            self._log("error", f"{'enable' if on else 'disable'} refused: {exc}")
            return False, str(exc)
        return True, "tensioning" if on else "stopping"

    def request_enable(self) -> None:
        """Enable with the next answered state (as after homing with ``auto_enable``)."""
        self._pending_enable = True

    def resync(self) -> None:
        """The next state restarts the stream (no gap or jump judged, the queue primed), enable with
        the one after it (``auto_enable``): a lifecycle re-activation after states were not taken."""
        if self.homed:
            self._resync = True
            self._pending_enable = self.auto_enable

    def forget(self) -> None:
        """Lifecycle cleanup: the next drive state homes afresh."""
        self.homed, self.epoch, self.last_tick = False, None, None
        self._sent.clear()
        self._outbox.clear()

    def counters(self) -> dict[str, int]:
        return {"duplicate_states": self.duplicate_states, "foreign_states": self.foreign_states,
                "filled_ticks": self.filled_ticks, "implausible_states": self.implausible_states}
