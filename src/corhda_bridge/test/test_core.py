"""The bridge core: the set-points it gives are SetpointQueue's (the class hw_sim runs) through the
axis mapping, the feedback comes back as the contract's DriveState with the status word complete."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from corhda_bridge import cia402 as c
from corhda_bridge.core import BridgeCore, BridgeError, Feedback
from corhda_drive.drive_io import DriveCommand, DrivePath
from corhda_drive.setpoint_queue import (
    COMMAND_SOURCE,
    EXTRAPOLATED,
    STATUS_QUICK_STOP,
    STATUS_SETPOINT_EXTRAPOLATED,
    STOPPING,
    SetpointQueue,
    drive_limits,
)
from corhda_kinematics.robot import load_robot

M = 8
ROBOT = load_robot("corhda")


def _mapping() -> c.AxisMapping:
    axes = [{"cable": i + 1, "axis": M - i, "direction": 1 if i % 2 else -1, "encoder_reference_counts": 1000 * i,
             "rated_torque_nm": 2.1} for i in range(M)]
    return c.parse_axis_mapping({"axes": axes}, "test")


def _path(pid: int = 7, n: int = 400) -> DrivePath:
    s = np.arange(n)[:, None] * 50 + np.arange(M)[None, :] * 10
    pos = (s * np.where(np.arange(M) % 2, 1, -1)).astype(np.int64)
    vel = np.gradient(pos.astype(float), axis=0) * 1000.0
    return DrivePath.make(pid, pos, pos - 30, vel, 0.2, M)


def _cmd(path: DrivePath, k: int) -> DriveCommand:
    return DriveCommand.make(path.position_counts[k], path.velocity_ff_counts_per_s[k], True, M, path_id=path.path_id,
                             path_sample=float(k), path_rate=1.0)


def _back(core: BridgeCore, sp) -> np.ndarray:
    return core.mapping.position_counts(sp.target_position)


def test_set_points_are_the_queues_through_the_mapping_also_when_starved():
    path = _path()
    core = BridgeCore(_mapping(), ROBOT)
    ref = SetpointQueue(M, 0.001, **drive_limits(ROBOT, 0.001))
    hold = DriveCommand.make(path.position_counts[0], None, False, M)
    core.queue.reset(0, hold)
    ref.reset(0, hold)
    drive = core.add_path(path)
    ref.add_path(path)
    assert drive.position_counts.shape == path.position_counts.shape
    events = []
    for k in range(200):
        if k < 60:                          # the stream ends at tick 60: extrapolation, then the stop
            core.push(k, _cmd(path, k))
            ref.push(k, _cmd(path, k))
        sp = core.take(k)
        want, event = ref.take(k)
        assert sp.event == event
        assert np.array_equal(_back(core, sp), want.position_counts)
        assert np.allclose(core.mapping.velocity_counts_per_s(sp.velocity_offset),
                           np.rint(want.velocity_ff_counts_per_s))
        assert sp.enable.tolist() == core.mapping.per_axis(np.asarray(want.enable)).tolist()
        events.append(event)
    assert EXTRAPOLATED in events and STOPPING in events and core.queue.counters.path_stops == 1


def test_the_drive_path_goes_to_the_plc_in_axis_order_and_drive_units():
    mp = _mapping()
    path = _path()
    d = BridgeCore(mp, ROBOT).add_path(path)
    for k in (0, 123, 399):
        assert np.array_equal(mp.position_counts(d.position_counts[k]), path.position_counts[k])
        assert np.array_equal(mp.position_counts(d.static_position_counts[k]), path.static_position_counts[k])
    assert d.stop_time_s == path.stop_time_s and d.path_id == path.path_id


def _feedback(mp: c.AxisMapping, tick: int, state: c.State, **kw) -> Feedback:
    pos = np.arange(M, dtype=np.int64) * 100 + 5000
    fe = np.full(M, 40, dtype=np.int64)
    fields = dict(statusword=np.full(M, c.statusword_of(state)), position_actual=mp.target_position(pos),
                  velocity_actual=mp.velocity_offset(np.full(M, 1000.0)), torque_actual=mp.torque_offset(np.ones(M)),
                  following_error=mp.following_error_actual(fe), error_code=np.zeros(M, dtype=np.uint16))
    fields.update(kw)
    return Feedback(tick, **fields)


def test_feedback_becomes_the_contracts_drive_state():
    mp = _mapping()
    core = BridgeCore(mp, ROBOT)
    fb = _feedback(mp, 5, c.State.OPERATION_ENABLED)
    core.reset(5, fb)
    assert np.array_equal(core.queue._out_pos, np.arange(M) * 100 + 5000 - 40)    # holds the drives' set-point
    st, source = core.state(fb)
    assert st.tick == 5 and np.array_equal(st.position_counts, np.arange(M) * 100 + 5000)
    assert np.array_equal(st.following_error_counts, np.full(M, 40))
    assert np.allclose(st.torque_nm, 1.0, atol=2e-3) and np.allclose(st.velocity_counts_per_s, 1000.0)
    assert np.all(st.status_word == 1) and source == COMMAND_SOURCE["idle"]
    # a faulted axis 3 (the mapping's cable 6), the PLC queue extrapolating on every axis
    words = np.full(M, c.statusword_of(c.State.OPERATION_ENABLED))
    words[2] = c.statusword_of(c.State.FAULT)
    fb = _feedback(mp, 6, c.State.OPERATION_ENABLED, statusword=words,
                   queue_bits=np.full(M, STATUS_SETPOINT_EXTRAPOLATED, dtype=np.uint16), queue_source=2)
    st, source = core.state(fb)
    assert source == 2
    assert st.status_word[5] & 2 and st.status_word[5] & 16 and not st.status_word[0] & 2
    assert np.all(st.status_word & STATUS_SETPOINT_EXTRAPOLATED)


def test_the_queues_own_bits_reach_the_state_of_the_tick_after():
    mp = _mapping()
    path = _path()
    core = BridgeCore(mp, ROBOT)
    core.queue.reset(0, DriveCommand.make(path.position_counts[0], None, False, M))
    core.add_path(path)
    for k in range(3):
        core.push(k, _cmd(path, k))
        core.take(k)
    for k in range(3, 3 + 12):              # starved: 10 extrapolated, then the stop latches
        core.take(k)
    st, source = core.state(_feedback(mp, 4, c.State.OPERATION_ENABLED))
    assert st.status_word[0] & STATUS_SETPOINT_EXTRAPOLATED and source == COMMAND_SOURCE[EXTRAPOLATED]
    st, source = core.state(_feedback(mp, 14, c.State.OPERATION_ENABLED))
    assert st.status_word[0] & STATUS_QUICK_STOP and source == COMMAND_SOURCE[STOPPING]


def test_what_the_drives_cannot_take_is_a_one_line_error():
    core = BridgeCore(_mapping(), None)
    core.queue.reset(0, DriveCommand.make(np.zeros(M, dtype=np.int64), None, False, M))
    core.push(0, DriveCommand.make(np.full(M, 2**40), None, False, M))
    with pytest.raises(BridgeError, match=r"set-point of tick 0 .*cable 1: .*0x607A"):
        core.take(0)
    far = DrivePath.make(3, np.full((2, M), 2**33), np.zeros((2, M), dtype=np.int64), np.zeros((2, M)), 0.2, M)
    with pytest.raises(BridgeError, match=r"drive path 3 not given to the PLC: path 3 set-point, cable 1 \(sample 0\)"):
        core.add_path(far)
    assert 3 in core.queue._paths         # the bridge's own queue still stops along it
    with pytest.raises(BridgeError, match="8 axes, robot six 6 cables"):
        BridgeCore(_mapping(), SimpleNamespace(name="six", num_cables=6))


def _back_to_back(n: int = 400, seam: int = 200) -> tuple[DrivePath, DrivePath]:
    """Two plans back to back at speed: one path cut at ``seam`` (b's sample 0 is a's last)."""
    s = np.arange(n, dtype=float)
    shape = 6000.0 * (1.0 - np.cos(np.pi * s / (n - 1))) / 2.0          # rest to rest, fastest at the seam
    pos = np.rint(shape[:, None] * np.where(np.arange(M) % 2, 1.0, -1.0)[None, :]
                  + np.arange(M)[None, :] * 100).astype(np.int64)
    vel = np.gradient(pos.astype(float), axis=0) * 1000.0
    a = DrivePath.make(7, pos[:seam + 1], pos[:seam + 1] - 30, vel[:seam + 1], 0.2, M)
    b = DrivePath.make(8, pos[seam:], pos[seam:] - 30, vel[seam:], 0.2, M)
    return a, b


def _seam_commands(a: DrivePath, b: DrivePath, start: int, next_path: bool) -> dict[int, DriveCommand]:
    """The controller's commands (corhda_control.executor): a from ``start``, a's commands naming b next;
    the tick of a's last sample is b's sample 0 on b's path; then b."""
    out = {}
    nxt = b.path_id if next_path else 0
    for j in range(a.num_samples - 1):
        out[start + j] = DriveCommand.make(a.position_counts[j], a.velocity_ff_counts_per_s[j], True, M,
                                           path_id=a.path_id, path_sample=float(j), path_rate=1.0, next_path_id=nxt)
    for j in range(b.num_samples):
        out[start + a.num_samples - 1 + j] = DriveCommand.make(b.position_counts[j], b.velocity_ff_counts_per_s[j],
                                                               True, M, path_id=b.path_id, path_sample=float(j),
                                                               path_rate=1.0)
    return out


@pytest.mark.parametrize("next_path", [True, False], ids=["next_path", "without"])
def test_a_9_tick_gap_at_the_seam_of_two_plans_carries_on_along_the_next_path(next_path):
    """The slow-day finding of issue [U1] at the bridge: the command stream misses 9 ticks at the seam of
    two plans back to back (3 before a's end, 6 after). The bridge's queue carries on along b as the
    controller does: its set-points through the gap are the very commands it missed (the queue's, through
    the mapping), and the commands after it go on without a step. Without next_path_id it rests at a's end."""
    a, b = _back_to_back()
    start, gap = 5, 9
    cmds = _seam_commands(a, b, start, next_path)
    first_missed = start + a.num_samples - 1 - 3
    missed = set(range(first_missed, first_missed + gap))
    core = BridgeCore(_mapping(), ROBOT)
    ref = SetpointQueue(M, 0.001, **drive_limits(ROBOT, 0.001))
    hold = DriveCommand.make(a.position_counts[0], None, False, M)
    for q in (core.queue, ref):
        q.reset(0, hold)
    for p in (a, b):
        core.add_path(p)
        ref.add_path(p)
    got = {}
    for k in range(start, start + 300):
        if k not in missed:
            core.push(k, cmds[k])
            ref.push(k, cmds[k])
        sp = core.take(k)
        want, event = ref.take(k)
        assert sp.event == event and np.array_equal(_back(core, sp), want.position_counts)
        assert sp.path_id == want.path_id and sp.next_path_id == want.next_path_id
        got[k] = (_back(core, sp), event, sp)
    assert [got[k][1] for k in sorted(missed)] == [EXTRAPOLATED] * gap
    through = np.array([got[k][0] for k in sorted(missed)])
    wanted = np.array([cmds[k].position_counts for k in sorted(missed)])
    if next_path:
        np.testing.assert_array_equal(through, wanted)
        assert core.queue.counters.refused == 0 and core.queue.counters.quick_stops == 0
    else:          # a's end, 6 ticks long, while the commands move on along b
        np.testing.assert_array_equal(through[3:], np.broadcast_to(a.position_counts[-1], (gap - 3, M)))
        assert np.abs(through[-1] - wanted[-1]).max() > 100
    # the set-point of an applied command names its next path (for the PLC's queue: ST_Setpoint.nNextPathId)
    assert got[first_missed - 1][2].next_path_id == (b.path_id if next_path else 0)


def _announced_commands(path: DrivePath, sample0: int, notice: int = 11) -> dict[int, DriveCommand]:
    """A plan from hold as corhda_control.executor gives it: announced for ``notice`` ticks (its path at
    samples -notice+1 .. 0, the EE at rest at sample 0), then along it; ``sample0`` is sample 0's tick.
    Before the notice: the hold, enabled, on no path."""
    out = {}
    for k in range(sample0 - notice - 5, sample0 + path.num_samples):
        s = k - sample0
        if s <= -notice:
            out[k] = DriveCommand.make(path.position_counts[0], None, True, M)
        elif s <= 0:
            out[k] = DriveCommand.make(path.position_counts[0], None, True, M, path_id=path.path_id,
                                       path_sample=float(s), path_rate=1.0)
        else:
            out[k] = _cmd(path, s)
    return out


@pytest.mark.parametrize("budget", [10, 2], ids=["starts", "stops_before"])
def test_a_plan_announced_at_sample_minus_3_then_starved_starts_on_its_tick_or_stays_at_rest(budget):
    """The from-hold twin of the seam (6f1433c): the stream ends right after the command at sample -3.
    The bridge's queue follows SetpointQueue tick by tick: the EE at rest at sample 0 for 3 ticks, then
    along the path from sample 1 on the 4th (the very commands missed, as the controller goes on), and
    the stream takes over again without a step. With an extrapolation budget (2) that ends before the
    start, the stop latches at a negative sample: at rest at sample 0 at once, nothing moves."""
    a = _back_to_back()[0]
    sample0 = 30
    cmds = _announced_commands(a, sample0)
    missed = set(range(sample0 - 2, sample0 + 7))            # samples -2 .. 6: 9 ticks
    core = BridgeCore(_mapping(), ROBOT, extrapolate_ticks=budget, hold_ticks=20)
    ref = SetpointQueue(M, 0.001, extrapolate_ticks=budget, hold_ticks=20, **drive_limits(ROBOT, 0.001))
    hold = DriveCommand.make(a.position_counts[0], None, False, M)
    for q in (core.queue, ref):
        q.reset(0, hold)
    core.add_path(a)
    ref.add_path(a)
    got = {}
    for k in range(min(cmds), sample0 + 40):
        if k not in missed:
            core.push(k, cmds[k])
            ref.push(k, cmds[k])
        sp = core.take(k)
        want, event = ref.take(k)
        assert sp.event == event, k
        assert np.array_equal(_back(core, sp), want.position_counts), k
        got[k] = (_back(core, sp), sp)
    # the announced set-point carries its negative sample unchanged (the ring slot's fPathSample)
    last = got[sample0 - 3][1]
    assert last.event == "applied" and last.path_id == a.path_id and last.path_sample == -3.0
    through = np.array([got[k][0] for k in sorted(missed)])
    c = core.queue.counters
    if budget == 10:
        np.testing.assert_array_equal(through[:3], np.broadcast_to(a.position_counts[0], (3, M)))
        np.testing.assert_array_equal(through, np.array([cmds[k].position_counts for k in sorted(missed)]))
        assert c.quick_stops == 0 and c.refused == 0 and c.starved == len(missed), c
    else:
        assert [got[k][1].event for k in sorted(missed)[:4]] == [EXTRAPOLATED, EXTRAPOLATED, STOPPING, "held"]
        np.testing.assert_array_equal(through, np.broadcast_to(a.position_counts[0], (len(missed), M)))
        assert c.path_stops == 1 and c.axis_stops == 0 and c.stopping == 1 and core.queue.in_quick_stop, c
        assert np.array_equal(got[sample0 + 39][0], a.position_counts[0])     # the commands after it: ignored
