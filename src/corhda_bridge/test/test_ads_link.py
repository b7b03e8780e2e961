"""The ADS transport against the PLC emulator (pyads' ADS test server in this process, real ADS over
loopback): the protocol, the emulated drives end to end, and each link fault ending in the PLC's own
stop along the drive path with a fault that names it. No ROS."""

from __future__ import annotations

import time

import numpy as np
import pytest

from corhda_bridge import cia402
from corhda_bridge import plc_layout as pl
from corhda_bridge.ads_transport import AdsLink, AdsLinkError
from corhda_bridge.bridge_loop import BridgeLoop, feedback_of
from corhda_bridge.core import BridgeCore
from corhda_bridge.plc_emulator import (
    DETERMINISTIC_HEARTBEAT_S,
    INJECT_STALL_RING,
    EmulatorError,
    PlcEmulator,
    bind_free_address,
)
from corhda_drive.drive_io import DriveCommand, DrivePath
from corhda_drive.setpoint_queue import SetpointQueue, drive_limits
from corhda_kinematics.robot import load_robot

pytestmark = pytest.mark.slow      # real ADS over loopback to an emulated PLC, paced cycles: ~1-3 s a test

M = 8
ROBOT = load_robot("corhda")


@pytest.fixture(scope="module")
def mapping():
    return cia402.load_axis_mapping("corhda", M)


def _emulator(**kw) -> PlcEmulator:
    kw.setdefault("wait_s", 0.2)
    return bind_free_address(lambda address: PlcEmulator(address, **kw)).start()


@pytest.fixture
def plc():
    emu = _emulator()
    yield emu
    emu.close()


def _loop(plc: PlcEmulator, mapping, mode: str = "deterministic", **kw) -> BridgeLoop:
    link = AdsLink(plc.address, timeout_ms=200)
    loop = BridgeLoop(BridgeCore(mapping, ROBOT), link, mode=mode, **kw)
    loop.start(epoch=0x1234)
    return loop


class Motion:
    """A small motion of every cable along a drive path from the drives' hold (a stand-in controller)."""

    def __init__(self, hold: np.ndarray, start: int, n: int = 1500, amplitude: float = 4000.0) -> None:
        s = np.arange(n)
        shape = amplitude * (1.0 - np.cos(np.pi * s / (n - 1))) / 2.0
        signs = np.where(np.arange(M) % 2, 1.0, -1.0)
        pos = np.rint(hold[None, :] + shape[:, None] * signs[None, :]).astype(np.int64)
        vel = np.gradient(shape)[:, None] * signs[None, :] * 1000.0
        self.path = DrivePath.make(11, pos, pos, vel, 0.3, M)
        self.hold, self.start, self.n = hold, start, n

    def command(self, tick: int) -> DriveCommand:
        j = tick - self.start
        if j < 0:
            return DriveCommand.make(self.hold, None, True, M)
        j = min(j, self.n - 1)
        return DriveCommand.make(self.path.position_counts[j], self.path.velocity_ff_counts_per_s[j], True, M,
                                 path_id=self.path.path_id, path_sample=float(j), path_rate=1.0)


def _drive(loop: BridgeLoop, ticks: int, command, lookahead: int = 0, timeout_s: float = 60.0) -> list:
    """Answer each state k with the command for k + lookahead (as the controller does) for ``ticks``
    states or until the loop faults; the states seen (a poll can bring several, so at least ``ticks``)."""
    seen: list = []
    deadline = time.monotonic() + timeout_s
    if lookahead:
        for t in range(loop.next_write, loop.next_write + lookahead):
            loop.push(t, command(t), t, time.monotonic())
    while len(seen) < ticks and time.monotonic() < deadline:
        got = loop.poll()
        for s in got:
            loop.note_published(s.state.tick, time.monotonic())
            t = s.state.tick + lookahead
            loop.push(t, command(t), s.state.tick, time.monotonic())
        seen += got
        loop.pump()
        if loop.fault:
            break
        if not got:
            time.sleep(0.0002)
    return seen


def _hold_of(loop: BridgeLoop) -> np.ndarray:
    header, rows = loop.link.read(loop.next_state, 1)
    return loop.core.hold_of(feedback_of(rows[0])).position_counts


def test_the_link_reads_the_layout_and_refuses_what_does_not_fit(plc):
    link = AdsLink(plc.address, timeout_ms=200)
    link.connect()
    assert link.symbol_version == 1
    assert set(link.symbols) == set(pl.make_layout(M).symbols)
    header, rows = link.read(0, 3)
    assert int(header["nCycle"]) == 0 and int(rows[0]["nTick"]) == 0
    link.close()
    with pytest.raises(AdsLinkError, match="only loopback addresses") as e:
        AdsLink("10.0.0.1")
    assert e.value.kind == "connection"


def test_a_wrong_ams_address_is_refused_by_name(plc):
    link = AdsLink(plc.address, ams_net_id="5.6.7.8.1.1", timeout_ms=200)
    want = r"5\.6\.7\.8\.1\.1:851 at 127\.0\.0\.\d+ refused .*Target machine not found"
    with pytest.raises(AdsLinkError, match=want) as e:
        link.connect()
    assert e.value.kind == "ams_address" and "\n" not in str(e.value)
    link = AdsLink(plc.address, ams_port=852, timeout_ms=200)
    with pytest.raises(AdsLinkError, match="Target port not found"):
        link.connect()


def test_emulator_addresses_are_loopback_only():
    with pytest.raises(EmulatorError, match="loopback addresses only"):
        PlcEmulator("192.168.1.5")
    with pytest.raises(EmulatorError, match="six numbers"):
        PlcEmulator("127.0.0.1", "1.2.3")


def test_set_points_reach_the_drives_and_their_states_come_back(plc, mapping):
    loop = _loop(plc, mapping)
    hold = _hold_of(loop)
    motion = Motion(hold, start=20, n=400)
    loop.add_path(motion.path)                      # ~77 kB in pieces: far beyond one 4096-byte recv
    seen = _drive(loop, 480, motion.command)
    assert not loop.fault, loop.fault
    assert [s.state.tick for s in seen] == list(range(len(seen))) and len(seen) >= 480
    assert plc.queue.counters.starved == 0 and plc.queue.counters.applied >= 470
    assert int(plc.header["aPathLoaded"][0]) == 11 and 11 in plc.queue._paths   # the PLC holds the path
    assert np.array_equal(plc.queue._paths[11].position_counts, mapping.drive_path(motion.path).position_counts)
    last = seen[-1].state
    assert np.all(last.status_word & 1)             # enabled through the CiA 402 sequence
    # the contract's state is the plant's (through the mapping and the 32-bit process data)
    plant = plc.history[last.tick]
    assert np.array_equal(last.position_counts, plant.position_counts)
    assert np.array_equal(last.following_error_counts, plant.following_error_counts)
    assert np.allclose(last.torque_nm, plant.torque_nm, atol=2.1e-3)              # 1 per mille of 2.1 N m
    assert np.allclose(last.velocity_counts_per_s, plant.velocity_counts_per_s, atol=0.5)
    assert np.abs(last.position_counts - last.following_error_counts - motion.command(479).position_counts).max() < 5


def _move_then(plc: PlcEmulator, mapping, fault, **loop_kw) -> BridgeLoop:
    """Enable and move along a path; at mid-motion apply ``fault(loop)``; then keep the stand-in controller
    going until the bridge faults. Returns the loop."""
    loop = _loop(plc, mapping, **loop_kw)
    motion = Motion(_hold_of(loop), start=20, n=1500)
    loop.add_path(motion.path)
    _drive(loop, 400, motion.command)
    assert not loop.fault, loop.fault
    assert not loop.uploading and int(plc.header["aPathLoaded"][0]) == 11
    fault(loop)
    _drive(loop, 5000, motion.command, timeout_s=20.0)
    return loop


def _stopped_along_the_path(plc: PlcEmulator, timeout_s: float = 30.0) -> None:
    """The PLC's own queue stops along the drive path, holds, then closes the brakes."""
    q = plc.queue
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and q.counters.quick_stop_ticks == 0:
        time.sleep(0.05)
    assert q.counters.path_stops == 1 and q.counters.axis_stops == 0, q.counters
    assert q.counters.quick_stop_ticks > 0, "the brakes never closed"
    assert np.all(np.abs(plc.plant.drives.omega) < 1e-6)          # drums at rest (brakes)
    assert np.min(plc.plant.tensions_n) > 5.0                      # and every cable still pulled


def test_the_link_cut_ends_in_the_plcs_stop_along_the_path(plc, mapping):
    loop = _move_then(plc, mapping, lambda lp: plc.server.drop_clients(refuse_s=60.0))
    assert loop.fault_kind == "connection" and "lost" in loop.fault, loop.fault
    _stopped_along_the_path(plc)
    # the PLC's side of the heartbeat: it names the bridge's silence
    assert int(plc.header["nFaultCode"]) == pl.PLC_FAULT_BRIDGE_HEARTBEAT
    assert bytes(plc.header["sFault"]).startswith(b"bridge heartbeat lost")


def test_plc_stop_is_named_and_the_drives_stop_along_the_path(plc, mapping):
    import pyads

    def stop(lp: BridgeLoop) -> None:
        ctl = pyads.Connection(plc.ams_net_id, pl.AMS_PORT_PLC, plc.address)    # as TwinCAT's tools do it
        ctl.open()
        ctl.write_control(pyads.ADSSTATE_STOP, 0, 0, pyads.PLCTYPE_INT)
        ctl.close()

    loop = _move_then(plc, mapping, stop, deterministic_timeout_s=0.5)
    assert loop.fault_kind == "plc_stop" and "STOP" in loop.fault, loop.fault
    _stopped_along_the_path(plc)


def test_a_changed_symbol_version_is_named_and_the_drives_stop_along_the_path(plc, mapping):
    loop = _move_then(plc, mapping, lambda lp: plc.change_symbol_version())
    assert loop.fault_kind == "symbol_version" and "from 1 to 2" in loop.fault, loop.fault
    _stopped_along_the_path(plc)


def test_a_stalled_ring_overruns_and_the_drives_stop_along_the_path(plc, mapping):
    def stall(lp: BridgeLoop) -> None:
        plc.inject[:] = (INJECT_STALL_RING, 1)         # as a test in another process writes it over ADS

    loop = _move_then(plc, mapping, stall)
    assert loop.fault_kind in ("ring_overrun", "ring_stalled") and "ring buffer" in loop.fault, loop.fault
    _stopped_along_the_path(plc)


def test_a_hung_plc_task_is_a_lost_plc_heartbeat(mapping):
    plc = _emulator(mode="realtime", heartbeat_timeout_ticks=10**6)   # this machine: the bridge side only
    try:
        # 0.5 s: a loaded machine (fresh-clone CI beside a sweep, load 5) stalled the emulated PLC's cycle
        # thread for 124 ms while it still ran; the hung task below stays hung for the whole 5 s
        loop = _loop(plc, mapping, mode="realtime", plc_timeout_s=0.5)
        hold = _hold_of(loop)
        _drive(loop, 100, lambda t: DriveCommand.make(hold, None, False, M), lookahead=5)
        assert not loop.fault, loop.fault
        plc.paused.set()
        t0 = time.monotonic()
        while not loop.fault and time.monotonic() - t0 < 5.0:
            loop.poll()
            loop.pump()
            time.sleep(0.001)
        assert loop.fault_kind == "plc_heartbeat" and "PLC heartbeat lost" in loop.fault, loop.fault
    finally:
        plc.close()


def test_a_dead_plc_is_a_lost_connection(mapping):
    plc = _emulator()
    loop = _loop(plc, mapping)
    _drive(loop, 50, lambda t: DriveCommand.make(_hold_of(loop), None, False, M))
    plc.close()
    t0 = time.monotonic()
    while not loop.fault and time.monotonic() - t0 < 5.0:
        loop.poll()
        loop.pump()
    assert loop.fault_kind == "connection", loop.fault
    assert loop.poll() == [] and loop.pump() == 0        # nothing more is read or written


def test_a_new_run_after_a_fault_reconnects_and_the_disabled_stream_acknowledges_the_plcs_stop(plc, mapping):
    loop = _move_then(plc, mapping, lambda lp: plc.change_symbol_version())
    assert loop.fault_kind == "symbol_version"
    _stopped_along_the_path(plc)
    assert plc.queue.in_quick_stop
    loop.start(epoch=0x5678)                    # what an activation does: the link opened again, version 2 taken
    assert not loop.fault and loop.link.symbol_version == 2
    hold = _hold_of(loop)
    # ahead of the PLC, as a controller is: the stopped PLC cycles on the wall clock until a set-point is
    # in its ring for its present cycle; answering each state for its own tick never catches up on a slow day
    seen = _drive(loop, 300, lambda t: DriveCommand.make(hold, None, False, M), lookahead=20)
    assert not loop.fault, loop.fault
    assert len(seen) >= 300 and not plc.queue.in_quick_stop       # acknowledged at rest, drives disabled
    assert np.all(seen[-1].state.status_word & 16) and not np.any(seen[-1].state.status_word & 0x40)


class BackToBack:
    """Two plans back to back from the drives' hold, at speed at their seam (a stand-in controller that
    does what corhda_control.executor does: a's commands name b next; the tick of a's last sample is b's
    sample 0 on b's path)."""

    def __init__(self, hold: np.ndarray, start: int, n: int = 400, seam: int = 200, amplitude: float = 4000.0,
                 next_path: bool = True) -> None:
        s = np.arange(n)
        shape = amplitude * (1.0 - np.cos(np.pi * s / (n - 1))) / 2.0
        signs = np.where(np.arange(M) % 2, 1.0, -1.0)
        pos = np.rint(hold[None, :] + shape[:, None] * signs[None, :]).astype(np.int64)
        vel = np.gradient(shape)[:, None] * signs[None, :] * 1000.0
        self.a = DrivePath.make(11, pos[:seam + 1], pos[:seam + 1], vel[:seam + 1], 0.3, M)
        self.b = DrivePath.make(12, pos[seam:], pos[seam:], vel[seam:], 0.3, M)
        self.hold, self.start, self.seam = hold, start, seam
        self.next_id = self.b.path_id if next_path else 0

    def command(self, tick: int) -> DriveCommand:
        j = tick - self.start
        if j < 0:
            return DriveCommand.make(self.hold, None, True, M)
        if j < self.seam:
            a = self.a
            return DriveCommand.make(a.position_counts[j], a.velocity_ff_counts_per_s[j], True, M, path_id=a.path_id,
                                     path_sample=float(j), path_rate=1.0, next_path_id=self.next_id)
        b, i = self.b, min(j - self.seam, self.b.num_samples - 1)
        return DriveCommand.make(b.position_counts[i], b.velocity_ff_counts_per_s[i], True, M, path_id=b.path_id,
                                 path_sample=float(i), path_rate=1.0)


@pytest.mark.parametrize("next_path", [True, False], ids=["next_path", "without"])
def test_a_9_tick_gap_at_the_seam_the_plcs_queue_carries_on_along_the_next_path(mapping, next_path):
    """The slow-day finding of issue [U1] at the PLC: its ring runs dry for 9 cycles at the seam of two plans
    back to back (3 before a's end, 6 after; deterministic, so exactly those 9). The slots carry
    nNextPathId over ADS and the PLC's queue carries on along b, as the controller does: what the drives
    follow through the gap is SetpointQueue's continuation, the very commands the PLC missed (in drive
    units), no stop, and the stream goes on. Without next_path_id the drives rest at a's end."""
    start, seam, gap = 40, 200, 9
    stall: dict[int, bool] = {}

    def on_cycle(tick: int, plant) -> None:      # the PLC thread: its ring stalled for the cycles of the gap
        if tick in stall:
            plc.ring_stalled = stall[tick]

    plc = _emulator(on_cycle=on_cycle)
    took: dict[int, tuple[np.ndarray, str]] = {}
    take = plc.queue.take

    def recorded(tick=None):
        cmd, event = take(tick)
        took[plc.queue.tick - 1] = (np.asarray(cmd.position_counts).copy(), event)
        return cmd, event

    plc.queue.take = recorded
    try:
        loop = _loop(plc, mapping)
        start += loop.next_write
        plan = BackToBack(_hold_of(loop), start=start, seam=seam, next_path=next_path)
        first = start + seam - 3            # b's sample 0 (a's last) at start + seam: 3 ticks before it, 6 after
        stall.update({first: True, first + gap: False})
        for p in (plan.a, plan.b):
            loop.add_path(p)
        seen = _drive(loop, 2 * seam + 60, plan.command)
        assert not loop.fault, loop.fault
        assert {11, 12} <= set(plc.queue._paths), "the PLC never held both paths"
    finally:
        plc.close()
    ticks = list(range(first, first + gap))
    assert [took[k][1] for k in ticks] == ["extrapolated"] * gap, [took[k][1] for k in ticks]
    through = np.array([took[k][0] for k in ticks])
    missed = np.array([mapping.target_position(plan.command(k).position_counts) for k in ticks])
    # the reference: SetpointQueue (the class hw_sim runs) given the same slots in drive units
    ref = SetpointQueue(M, plc.period_s, **drive_limits(plc.plant.robot, plc.period_s))

    def in_drive_units(c: DriveCommand) -> DriveCommand:
        return DriveCommand.make(mapping.target_position(c.position_counts),
                                 mapping.velocity_offset(c.velocity_ff_counts_per_s).astype(float), True, M,
                                 path_id=c.path_id, path_sample=c.path_sample, path_rate=c.path_rate,
                                 next_path_id=c.next_path_id)

    ref.reset(first - 5, in_drive_units(plan.command(first - 6)))
    for p in (plan.a, plan.b):
        ref.add_path(mapping.drive_path(p))
    for k in range(first - 5, first + gap):
        if k < first:
            ref.push(k, in_drive_units(plan.command(k)))
        want, event = ref.take(k)
        if k >= first:
            assert event == "extrapolated" and np.array_equal(want.position_counts, took[k][0]), k
    c = plc.queue.counters
    if next_path:
        np.testing.assert_array_equal(through, missed)
        assert c.quick_stops == 0 and c.refused == 0 and c.starved == gap, c
        assert len(seen) >= 2 * seam + 60 and np.all(seen[-1].state.status_word & 1)
    else:
        np.testing.assert_array_equal(through[3:], np.broadcast_to(through[3], (gap - 3, M)))
        assert np.abs(through[-1] - missed[-1]).max() > 50


@pytest.mark.parametrize("keepalive_s", [0.01, 1e6], ids=["keepalive", "without"])
def test_a_deterministic_bridge_without_commands_keeps_its_heartbeat(plc, mapping, keepalive_s):
    """The controller stopped commanding (its drives disabled, the end of a demo): the deterministic PLC
    stops waiting and runs on, and the bridge, alive, writes its heartbeat alone every keepalive_s: the
    PLC does not name a live bridge's silence. Without the keepalive it does (PLC fault 1)."""
    loop = _loop(plc, mapping, keepalive_s=keepalive_s)
    hold = _hold_of(loop)
    _drive(loop, 50, lambda t: DriveCommand.make(hold, None, False, M))
    assert not loop.fault, loop.fault
    last = loop.next_write
    # 300 cycles on its own, and longer than deterministic mode's wall-clock patience with a silent bridge
    run = 300 + int(DETERMINISTIC_HEARTBEAT_S / plc.period_s)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and not loop.fault and plc.tick < last + run:
        loop.poll()
        loop.pump()
        time.sleep(0.001)
    if keepalive_s < 1.0:
        assert plc.tick >= last + run and not loop.fault, loop.fault       # on its own, no fault
        assert int(plc.header["nFaultCode"]) == pl.PLC_FAULT_NONE and plc.queue.counters.starved == 0
    else:
        assert loop.fault_kind == "plc_fault" and "bridge heartbeat lost" in loop.fault, loop.fault


class Announced:
    """A plan from the drives' hold as corhda_control.executor gives it (6f1433c): the hold on no path, then
    announced for ``notice`` ticks (its path at samples -notice+1 .. 0, the EE at rest at sample 0), then
    along the path; ``sample0`` is the tick of its sample 0."""

    def __init__(self, hold: np.ndarray, sample0: int, n: int = 300, notice: int = 11,
                 amplitude: float = 4000.0) -> None:
        s = np.arange(n)
        shape = amplitude * (1.0 - np.cos(np.pi * s / (n - 1))) / 2.0
        signs = np.where(np.arange(M) % 2, 1.0, -1.0)
        pos = np.rint(hold[None, :] + shape[:, None] * signs[None, :]).astype(np.int64)
        vel = np.gradient(shape)[:, None] * signs[None, :] * 1000.0
        self.path = DrivePath.make(21, pos, pos, vel, 0.3, M)
        self.hold, self.sample0, self.notice = hold, sample0, notice

    def command(self, tick: int) -> DriveCommand:
        s = tick - self.sample0
        p = self.path
        if s <= -self.notice:
            return DriveCommand.make(self.hold, None, True, M)
        if s <= 0:
            return DriveCommand.make(p.position_counts[0], None, True, M, path_id=p.path_id, path_sample=float(s),
                                     path_rate=1.0)
        s = min(s, p.num_samples - 1)
        return DriveCommand.make(p.position_counts[s], p.velocity_ff_counts_per_s[s], True, M, path_id=p.path_id,
                                 path_sample=float(s), path_rate=1.0)


@pytest.mark.parametrize("budget", [None, 2], ids=["starts", "stops_before"])
def test_a_plan_announced_at_sample_minus_3_then_a_stalled_ring_starts_on_its_tick_in_the_plc(mapping, budget):
    """The from-hold twin of the seam at the PLC: its ring stalls (deterministic, exactly 9 cycles) right
    after the slot at path sample -3. The slots carry the negative fPathSample unchanged over ADS, and the
    PLC's queue does what SetpointQueue does: at rest at sample 0 for 3 cycles, then along the path from
    sample 1 on the 4th (the very slots missed), no stop. With an extrapolation budget (2 cycles) that ends
    before the start, its stop latches at a negative sample: at rest at sample 0 at once, nothing moves."""
    gap = 9
    stall: dict[int, bool] = {}

    def on_cycle(tick: int, plant) -> None:      # the PLC thread: its ring stalled for the cycles of the gap
        if tick in stall:
            plc.ring_stalled = stall[tick]

    plc = _emulator(on_cycle=on_cycle, **({} if budget is None else {"extrapolate_ticks": budget}))
    took: dict[int, tuple[np.ndarray, str]] = {}
    pushed: dict[int, float] = {}
    take, push = plc.queue.take, plc.queue.push

    def recorded_take(tick=None):
        cmd, event = take(tick)
        took[plc.queue.tick - 1] = (np.asarray(cmd.position_counts).copy(), event)
        return cmd, event

    def recorded_push(tick, cmd):
        pushed[int(tick)] = float(cmd.path_sample) if cmd.path_id else float("nan")
        return push(tick, cmd)

    plc.queue.take, plc.queue.push = recorded_take, recorded_push
    try:
        loop = _loop(plc, mapping)
        sample0 = loop.next_write + 60
        plan = Announced(_hold_of(loop), sample0)
        first = sample0 - 2                  # the first slot missed: sample -2
        stall.update({first: True, first + gap: False})
        loop.add_path(plan.path)
        seen = _drive(loop, 200, plan.command)
        assert not loop.fault, loop.fault
        assert 21 in plc.queue._paths, "the PLC never held the path"
    finally:
        plc.close()
    # the announced slots reached the PLC's queue with their samples as the controller gave them
    assert [pushed[k] for k in range(sample0 - 10, first)] == [float(s) for s in range(-10, -2)]
    ticks = list(range(first, first + gap))
    assert all(k not in pushed for k in ticks)
    through = np.array([took[k][0] for k in ticks])
    missed = np.array([mapping.target_position(plan.command(k).position_counts) for k in ticks])
    # the reference: SetpointQueue (the class hw_sim runs) given the same slots in drive units
    kw = {} if budget is None else {"extrapolate_ticks": budget}
    ref = SetpointQueue(M, plc.period_s, **kw, **drive_limits(plc.plant.robot, plc.period_s))

    def in_drive_units(c: DriveCommand) -> DriveCommand:
        return DriveCommand.make(mapping.target_position(c.position_counts),
                                 mapping.velocity_offset(c.velocity_ff_counts_per_s).astype(float), True, M,
                                 path_id=c.path_id, path_sample=c.path_sample, path_rate=c.path_rate)

    ref.reset(first - 5, in_drive_units(plan.command(first - 6)))
    ref.add_path(mapping.drive_path(plan.path))
    for k in range(first - 5, first + gap):
        if k < first:
            ref.push(k, in_drive_units(plan.command(k)))
        want, event = ref.take(k)
        if k >= first:
            assert event == took[k][1] and np.array_equal(want.position_counts, took[k][0]), k
    rest = mapping.target_position(plan.path.position_counts[0])
    c = plc.queue.counters
    if budget is None:
        np.testing.assert_array_equal(through[:3], np.broadcast_to(rest, (3, M)))
        np.testing.assert_array_equal(through, missed)
        assert [took[k][1] for k in ticks] == ["extrapolated"] * gap
        assert c.quick_stops == 0 and c.refused == 0 and c.starved == gap, c
        assert len(seen) >= 200 and np.all(seen[-1].state.status_word & 1)
    else:
        assert [took[k][1] for k in ticks[:4]] == ["extrapolated", "extrapolated", "stopping", "held"]
        np.testing.assert_array_equal(through, np.broadcast_to(rest, (gap, M)))
        assert c.path_stops == 1 and c.axis_stops == 0 and c.stopping == 1 and plc.queue.in_quick_stop, c
        assert np.array_equal(took[max(took)][0], rest)        # the slots after the gap: ignored in the stop
