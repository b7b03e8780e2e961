"""hw_sim's realtime loop behind its schedule: before a cycle takes its command, the commands that
have already arrived are handled (a drive reads its mailbox every cycle), and no empty spin is
repeated (one costs ~70 us of the cycle)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from corhda_drive.drive_io import DriveCommand
from corhda_drive.setpoint_queue import APPLIED, EXTRAPOLATED, SetpointQueue
from corhda_hw_sim.hw_sim_node import HwSimNode

M = 2


def _cmd(pos: int) -> DriveCommand:
    return DriveCommand.make(np.full(M, pos, dtype=np.int64), 0.0, True, m=M)


class _Mailbox:
    """An executor whose ready events are the commands received and not yet handled; each
    spin_once handles one (as rclpy's EventsExecutor does) or nothing when none is ready."""

    def __init__(self, drive, ticks) -> None:
        self.drive, self.ready, self.spins = drive, list(ticks), 0

    def spin_once(self, timeout_sec: float | None = None) -> None:
        assert timeout_sec == 0.0                     # never waits: the cycle is already due
        self.spins += 1
        if self.ready:
            tick = self.ready.pop(0)
            self.drive._commands_received += 1
            self.drive.queue.push(tick, _cmd(100 + tick))


def _drive(tick: int):
    q = SetpointQueue(M, 1e-3, extrapolate_ticks=4, hold_ticks=10, capacity_ticks=8)
    q.reset(tick - 1, _cmd(0))
    q.push(tick - 1, _cmd(99))                          # a drive run under way: tick - 1 applied
    q.take(tick - 1)
    return SimpleNamespace(queue=q, state=SimpleNamespace(tick=tick), _commands_received=0)


def test_commands_already_received_reach_the_queue_before_the_cycle_takes_one():
    drive = _drive(5)
    box = _Mailbox(drive, [5, 6, 7])
    HwSimNode._take_arrived_commands(drive, box)
    assert drive.queue.has(5) and box.spins == 1       # stops once the cycle's command is queued
    cmd, event = drive.queue.take(5)
    assert event == APPLIED and int(cmd.position_counts[0]) == 105


def test_older_events_first_then_the_cycles_command():
    drive = _drive(5)
    box = _Mailbox(drive, [8, 9, 5])                    # later ticks arrived first
    HwSimNode._take_arrived_commands(drive, box)
    assert drive.queue.has(5) and box.spins == 3


def test_a_command_that_has_not_arrived_costs_one_empty_spin_then_the_drive_extrapolates():
    drive = _drive(5)
    box = _Mailbox(drive, [])
    HwSimNode._take_arrived_commands(drive, box)
    assert box.spins == 1
    _, event = drive.queue.take(5)
    assert event == EXTRAPOLATED


def test_nothing_is_spun_when_the_command_is_already_queued():
    drive = _drive(5)
    drive.queue.push(5, _cmd(105))
    box = _Mailbox(drive, [6])
    HwSimNode._take_arrived_commands(drive, box)
    assert box.spins == 0 and box.ready == [6]
