"""DriveLink's sequencing rules, in milliseconds: a recording core double answers each tick with a
command that names the tick it answered (the real core runs through the link in the harness tests,
corhda_eval/test, and in the DDS graph tests)."""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from corhda_control.drive_link import IMPLAUSIBLE_FAULT_RUN, LIVENESS_ARM_TICKS, MAX_TICK_JUMP, DriveLink, LinkCommand
from corhda_control.interfaces import DriveState
from corhda_control.safety import ControllerStateError, State
from corhda_drive.drive_io import DriveCommand

M = 2


@dataclass
class RecordingCore:
    """Counts ticks; the command's position is the number of core ticks so far (fills included)."""

    state: State = State.DISABLED
    ticks: list = field(default_factory=list)       # the state's tick, None for a watchdog tick
    faults: list = field(default_factory=list)
    paths: list = field(default_factory=list)
    watchdog: SimpleNamespace = field(default_factory=lambda: SimpleNamespace(last_tick=None, missed=0))
    last_state: object = None
    drive_stopped: bool = False
    refuse: str = ""

    def tick(self, state):
        self.ticks.append(None if state is None else state.tick)
        return DriveCommand(np.full(M, float(len(self.ticks))), np.zeros(M), self.state is not State.DISABLED)

    def pop_drive_paths(self):
        out, self.paths = self.paths, []
        return out

    def _fault(self, reason: str) -> None:
        self.faults.append(reason)
        self.state = State.FAULT

    def enable(self) -> None:
        if self.refuse:
            raise ControllerStateError(self.refuse)
        self.state = State.TENSIONING

    def disable(self) -> None:
        self.state = State.DISABLED


def state(tick: int) -> DriveState:
    return DriveState(tick, np.zeros(M), np.zeros(M), np.zeros(M))


def link(lookahead: int = 0, lockstep: bool = True, gap_limit: int = 20, refused: str = "", **kw):
    core = RecordingCore()
    homed = []
    lk = DriveLink(core, lookahead, lockstep=lockstep, gap_limit=gap_limit,
                   home=lambda s: (homed.append(s.tick), refused)[1], **kw)
    return lk, core, homed


def commands(lk: DriveLink) -> list[LinkCommand]:
    return [c for c in lk.pop_outbox() if isinstance(c, LinkCommand)]


def test_first_state_homes_primes_the_lookahead_and_enables_with_the_next():
    lk, core, homed = link(lookahead=3, lockstep=False)
    assert lk.on_state(state(100), epoch=7)
    assert homed == [100] and lk.epoch == 7
    cmds = commands(lk)
    assert [c.tick for c in cmds] == [100, 101, 102, 103]          # ticks k..k+d primed, then k+d
    assert all(not c.command.enable.any() for c in cmds) and core.state is State.DISABLED
    lk.on_state(state(101), epoch=7)
    assert core.state is State.TENSIONING                            # auto_enable with the next state
    assert [c.tick for c in commands(lk)] == [104]


def test_a_repeated_state_resends_identical_commands_and_does_not_tick():
    lk, core, _ = link()
    lk.on_state(state(5))
    lk.on_state(state(6))
    first = commands(lk)
    assert not lk.on_state(state(6))
    again = commands(lk)
    assert [c.tick for c in again] == [6] and again[0] is first[-1]
    assert lk.duplicate_states == 1 and core.ticks == [5, 6]


def test_a_gap_is_filled_with_watchdog_ticks_one_command_per_drive_tick():
    lk, core, _ = link(lookahead=0, lockstep=True)
    lk.on_state(state(10))
    commands(lk)
    lk.on_state(state(14))
    assert core.ticks == [10, None, None, None, 14]
    assert [c.tick for c in commands(lk)] == [11, 12, 13, 14]       # lockstep: late ones sent too
    assert lk.filled_ticks == 3 and not core.faults


def test_realtime_fill_sends_only_what_is_not_past_at_the_drive():
    lk, core, _ = link(lookahead=2, lockstep=False)
    lk.on_state(state(10))
    commands(lk)
    lk.on_state(state(15))                                            # 11..14 lost
    # a command computed from tick k is for k + 2: only k = 14 (for 16) is still ahead of tick 15
    assert [c.tick for c in commands(lk)] == [16, 17]


def test_a_gap_beyond_the_limit_faults():
    lk, core, _ = link(gap_limit=5)
    lk.on_state(state(0))
    lk.on_state(state(1))
    lk.on_state(state(20))
    assert core.faults and "18 drive states lost (ticks 2..19)" in core.faults[0]
    assert core.ticks.count(None) == 5                                # only the last gap_limit filled


def test_implausible_jumps_are_ignored_and_a_run_of_them_faults():
    logs = []
    lk, core, _ = link(log=lambda lvl, t: logs.append((lvl, t)))
    lk.on_state(state(0))
    for _ in range(IMPLAUSIBLE_FAULT_RUN - 1):
        assert not lk.on_state(state(MAX_TICK_JUMP + 5))
    assert not core.faults and len(logs) == 1                        # logged once per run
    lk.on_state(state(MAX_TICK_JUMP + 5))
    assert core.faults == [f"drive tick jumped from 0 to {MAX_TICK_JUMP + 5}"]


def test_a_restarted_drive_faults_then_enable_adopts_then_enable_rehomes():
    lk, core, homed = link()
    lk.on_state(state(0), epoch=1)
    lk.on_state(state(1), epoch=1)
    assert not lk.on_state(state(0), epoch=2)
    assert core.faults[-1].startswith("drive restarted (epoch 0x1 -> 0x2)")
    ok, why = lk.enable(True)
    assert not ok and "adopted the restarted drive run" in why and lk.epoch == 2
    assert core.drive_stopped and core.last_state is None
    commands(lk)
    assert lk.on_state(state(0), epoch=2)                             # restarts the stream: no gap judged
    assert len(core.faults) == 1 and homed == [0]                     # no homing of the offsets again
    core.state = State.DISABLED
    assert lk.enable(True) == (True, "tensioning")


def test_enable_says_why_it_refuses():
    lk, core, _ = link(refused="encoder reference 12 mm away")
    assert lk.enable(True) == (False, "no drive state yet (not homed)")
    lk.on_state(state(0))
    lk.on_state(state(1))                                             # auto enable refused: homing
    assert core.state is State.DISABLED
    assert lk.enable(True) == (False, "encoder reference 12 mm away")
    lk.homing_refused = ""
    lk.active = False
    assert lk.enable(True) == (False, "controller not active (lifecycle): activate it first")
    lk.active = True
    core.refuse = "still latched"
    assert lk.enable(True) == (False, "still latched")


def test_resync_restarts_the_stream_without_judging_the_silence():
    lk, core, _ = link(lookahead=1, lockstep=False)
    lk.on_state(state(0))
    lk.on_state(state(1))
    core.watchdog.missed = 3
    lk.resync()
    commands(lk)
    lk.on_state(state(5000))                                          # far ahead, after a pause
    assert not core.faults and core.watchdog.missed == 0 and core.ticks[-1] == 5000
    assert [c.tick for c in commands(lk)] == [5000, 5001]              # primed again


def test_liveness_needs_two_checks_apart_and_resumed_states_fault_again():
    lk, core, _ = link()
    for k in range(LIVENESS_ARM_TICKS):
        lk.on_state(state(k), now=0.0)
    assert lk.check_liveness(0.2, 0.05) is None                      # the first late check alone
    assert lk.check_liveness(0.203, 0.05) is None                    # too close to it
    assert not lk.drive_silent
    reason = lk.check_liveness(0.21, 0.05)
    assert reason and reason.startswith("liveness: no drive state for 210 ms") and core.faults == [reason]
    assert lk.drive_silent                                           # the node's finish() has none to stop with
    lk.on_state(state(LIVENESS_ARM_TICKS), now=0.3)
    assert core.faults[-1] == "drive states resumed after a liveness fault" and not lk.drive_silent


def test_paths_go_out_before_the_command_that_follows_them():
    lk, core, _ = link()
    core.paths = ["path-1"]
    lk.on_state(state(0))
    out = lk.pop_outbox()
    assert out[0] == "path-1" and isinstance(out[1], LinkCommand)


def test_forget_rehomes_with_the_next_state():
    lk, core, homed = link()
    lk.on_state(state(0))
    lk.forget()
    lk.on_state(state(3), epoch=9)
    assert homed == [0, 3] and lk.epoch == 9
