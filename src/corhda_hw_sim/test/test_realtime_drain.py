"""hw_sim's realtime loop: before a cycle takes its command, every command that has arrived is taken
straight from the subscription's reader (a drive reads its mailbox every cycle), in whatever order
they arrived, also when the loop runs behind its schedule; an empty reader costs one take."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from corhda_drive.drive_io import DriveCommand
from corhda_drive.setpoint_queue import APPLIED, EXTRAPOLATED, SetpointQueue
from corhda_hw_sim.hw_sim_node import HwSimNode

M = 2


def _cmd(pos: int) -> DriveCommand:
    return DriveCommand.make(np.full(M, pos, dtype=np.int64), 0.0, True, m=M)


class _Reader:
    """A subscription whose reader holds the commands received and not yet taken (raw: here the
    tick stands for the serialized sample); take_message gives one or None, as rclpy's does."""

    def __init__(self, ticks, endless: bool = False) -> None:
        self.ready, self.takes, self.endless = list(ticks), 0, endless
        self.handle = SimpleNamespace(take_message=self.take_message)

    def take_message(self, msg_type, raw: bool):
        assert raw
        self.takes += 1
        if self.endless:
            return (5, {})
        return (self.ready.pop(0), {}) if self.ready else None


def _drive(tick: int, reader: _Reader | None):
    q = SetpointQueue(M, 1e-3, extrapolate_ticks=4, hold_ticks=10, capacity_ticks=8)
    q.reset(tick - 1, _cmd(0))
    q.push(tick - 1, _cmd(99))                          # a drive run under way: tick - 1 applied
    q.take(tick - 1)
    drive = SimpleNamespace(queue=q, state=SimpleNamespace(tick=tick), _command_sub=reader, handled=[])

    def on_command(data) -> None:
        drive.handled.append(data)
        q.push(data, _cmd(100 + data))
    drive._on_command = on_command
    return drive


def test_every_command_received_reaches_the_queue_before_the_cycle_takes_one():
    reader = _Reader([5, 6, 7])
    drive = _drive(5, reader)
    HwSimNode._take_arrived_commands(drive)
    assert drive.handled == [5, 6, 7] and reader.takes == 4 and not reader.ready
    cmd, event = drive.queue.take(5)
    assert event == APPLIED and int(cmd.position_counts[0]) == 105
    assert drive.queue.has(6) and drive.queue.has(7)


def test_later_ticks_that_arrived_first_are_queued_too():
    reader = _Reader([8, 9, 5])
    drive = _drive(5, reader)
    HwSimNode._take_arrived_commands(drive)
    assert drive.handled == [8, 9, 5] and all(drive.queue.has(k) for k in (5, 8, 9))


def test_an_empty_reader_costs_one_take_then_the_drive_extrapolates():
    reader = _Reader([])
    drive = _drive(5, reader)
    HwSimNode._take_arrived_commands(drive)
    assert reader.takes == 1 and not drive.handled
    _, event = drive.queue.take(5)
    assert event == EXTRAPOLATED


def test_the_drain_is_bounded_and_an_unconfigured_node_takes_nothing():
    reader = _Reader([], endless=True)
    drive = _drive(5, reader)
    HwSimNode._take_arrived_commands(drive)
    assert reader.takes == 2 * drive.queue.capacity_ticks
    HwSimNode._take_arrived_commands(_drive(5, None))     # no subscription (cleaned up): no error
