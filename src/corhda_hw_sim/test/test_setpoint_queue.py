"""SetpointQueue: the drive side of the lookahead contract (apply the stamped command, extrapolate,
hold, quick stop; duplicates, conflicts, late and early commands)."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_hw_sim.drive import DriveCommandArrays
from corhda_hw_sim.setpoint_queue import (
    APPLIED,
    CONFLICT,
    DUPLICATE,
    EXTRAPOLATED,
    HELD,
    IDLE,
    LATE,
    QUEUED,
    QUICK_STOP,
    TOO_EARLY,
    SetpointQueue,
    SetpointQueueError,
)

M = 3
T = 1e-3


def cmd(pos, vel=0.0, enable=True) -> DriveCommandArrays:
    return DriveCommandArrays.make(np.full(M, pos, dtype=np.int64), vel, enable, m=M)


def make(**kw) -> SetpointQueue:
    q = SetpointQueue(M, T, **kw)
    q.reset(0, cmd(0, enable=False))
    return q


def test_applies_the_command_stamped_for_each_tick_in_any_arrival_order():
    q = make()
    for k in (2, 0, 1):
        assert q.push(k, cmd(100 + k)) == QUEUED
    for k in range(3):
        c, ev = q.take()
        assert ev == APPLIED and int(c.position_counts[0]) == 100 + k
    assert q.counters.applied == 3 and q.counters.starved == 0


def test_idle_before_the_first_command_is_not_starvation():
    q = make()
    c, ev = q.take()
    assert ev == IDLE and not np.any(c.enable)
    assert q.counters.starved == 0


def test_starved_extrapolates_with_the_last_feed_forward_then_resumes():
    q = make(extrapolate_ticks=3, hold_ticks=5)
    q.push(0, cmd(1000, vel=2.0e5))          # 200 counts per tick
    q.take()
    for j in (1, 2, 3):
        c, ev = q.take()
        assert ev == EXTRAPOLATED
        assert int(c.position_counts[0]) == 1000 + 200 * j
        np.testing.assert_array_equal(c.velocity_ff_counts_per_s, 2.0e5)
    q.push(4, cmd(1800, vel=2.0e5))          # back in time: nothing latched
    c, ev = q.take()
    assert ev == APPLIED and int(c.position_counts[0]) == 1800
    assert q.counters.extrapolated == 3 and q.counters.starved == 3 and not q.in_quick_stop


def test_long_starvation_holds_at_zero_velocity_then_quick_stops_with_brakes():
    q = make(extrapolate_ticks=2, hold_ticks=3)
    q.push(0, cmd(0, vel=1.0e5))
    q.take()
    events = [q.take() for _ in range(8)]
    kinds = [ev for _, ev in events]
    assert kinds == [EXTRAPOLATED] * 2 + [HELD] * 3 + [QUICK_STOP] * 3
    held = events[2][0]
    assert int(held.position_counts[0]) == 200          # where extrapolation left it
    np.testing.assert_array_equal(held.velocity_ff_counts_per_s, 0.0)
    assert np.all(held.enable)
    off = events[-1][0]
    assert not np.any(off.enable) and int(off.position_counts[0]) == 200
    assert q.in_quick_stop and q.counters.quick_stops == 1


def test_quick_stop_latches_until_the_controller_disables():
    q = make(extrapolate_ticks=0, hold_ticks=1)
    q.push(0, cmd(0))
    q.take()
    q.take()                                            # starved -> held (latched)
    assert q.in_quick_stop
    q.push(2, cmd(5000))                                # an enable command is not enough
    c, ev = q.take()
    assert ev == QUICK_STOP and q.counters.ignored_in_stop == 1
    q.push(3, cmd(7, enable=False))                     # acknowledged
    c, ev = q.take()
    assert ev == APPLIED and not q.in_quick_stop and int(c.position_counts[0]) == 7
    q.push(4, cmd(8))
    assert q.take()[1] == APPLIED


def test_one_command_per_tick_duplicates_conflicts_late_and_early():
    q = make(capacity_ticks=4)
    assert q.push(1, cmd(1)) == QUEUED
    assert q.push(1, cmd(1)) == DUPLICATE
    assert q.push(1, cmd(2)) == CONFLICT
    assert q.push(5, cmd(5)) == TOO_EARLY
    assert q.push(4, cmd(4)) == QUEUED
    q.take()                                            # tick 0: idle
    c, ev = q.take()                                    # tick 1: the first of the two
    assert ev == APPLIED and int(c.position_counts[0]) == 1
    assert q.push(1, cmd(9)) == LATE
    assert (q.counters.duplicates, q.counters.conflicts, q.counters.late, q.counters.too_early) == (1, 1, 1, 1)
    assert q.depth == 1 and q.lead_ticks() == 2


def test_bad_configuration_is_refused():
    with pytest.raises(SetpointQueueError, match="extrapolate_ticks"):
        SetpointQueue(M, T, extrapolate_ticks=-1)
    with pytest.raises(SetpointQueueError, match="period_s"):
        SetpointQueue(M, 0.0)


def test_a_disabled_drive_is_never_starved():
    q = make(extrapolate_ticks=1, hold_ticks=1)
    q.push(0, cmd(5, enable=False))
    q.take()
    for _ in range(10):
        c, ev = q.take()
        assert ev == IDLE and not np.any(c.enable)
    assert q.counters.starved == 0 and not q.in_quick_stop
    q.push(11, cmd(6))
    assert q.take()[1] == APPLIED


def test_a_resent_copy_of_the_applied_command_is_a_duplicate_not_late():
    """Lockstep re-send: the command applied for a tick arrives again -> duplicate; a different
    command for that tick, or one for a tick that was starved, stays late."""
    q = make()
    q.push(0, cmd(5))
    assert q.take()[1] == APPLIED
    assert q.push(0, cmd(5)) == DUPLICATE
    assert q.push(0, cmd(6)) == LATE
    q.take()                      # tick 1: starved (extrapolated), nothing applied for it
    assert q.push(1, cmd(5)) == LATE
    assert q.counters.duplicates == 1 and q.counters.late == 2
