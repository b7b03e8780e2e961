"""PLC emulator for tests: the bridge's PLC without TwinCAT, over real ADS traffic on loopback.

Built on pyads' own ADS test server (``pyads.testserver``): its server thread and its
AdvancedHandler (symbol info, handles, the symbol table), extended where a test needs what the
stock handler does not do:

* a framed connection (the stock one takes one ``recv`` of up to 4096 bytes as one request: a sum
  write of several set-points or a path chunk is larger), TCP_NODELAY, no request history (at
  1 kHz it grows without bound);
* PLC memory (index group 0x4020) read and written by offset and length as on a real PLC, sum read
  and sum write (0xF080 / 0xF081) of any parts of it, the symbol version (0xF008);
* ADS state RUN / STOP (ADS WriteControl, as TwinCAT takes it), a refused wrong AMS net id
  ("target machine not found") or port, a symbol version that changes on request.

The PLC program is mirrored in Python (:class:`PlcProgram`, the logic of the Structured Text of
docs/bridge.md) and runs each 1 ms cycle around hw_sim's drive and plant models
(:class:`EmulatedDrives`: one CiA 402 state machine per AX8000 axis around
:class:`corhda_hw_sim.plant.Plant`): take the ring slot stamped with the cycle's tick into the
PLC's own SetpointQueue (so a ring that runs dry is a starved drive side: extrapolation, then the
stop along the drive path the bridge uploaded), drive the CiA 402 enable sequence, step the plant,
write the feedback of the next tick. ``deterministic`` mode waits for the cycle's set-point (as
hw_sim's lockstep waits for its command) for at most ``wait_s``, then runs on the wall clock;
``realtime`` runs every 1 ms on the wall clock.

What this verifies and what it does not: docs/bridge.md. Only 127.0.0.0/8 addresses are served.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import random
import select
import signal
import socket
import struct
import sys
import threading
import time
from collections import OrderedDict
from collections.abc import Callable

import numpy as np
from pyads import constants as adsc
from pyads.testserver import AdsTestServer, AdvancedHandler, PLCVariable
from pyads.testserver.handler import AmsPacket, AmsResponseData
from pyads.testserver.testserver import ADS_PORT, AdsClientConnection

from corhda_drive.drive_io import STATUS_SPEED_LIMIT, STATUS_TORQUE_LIMIT, DriveCommand, DrivePath, DriveState
from corhda_drive.setpoint_queue import (
    COMMAND_SOURCE,
    STATUS_FAULT,
    STATUS_QUICK_STOP,
    STATUS_SETPOINT_EXTRAPOLATED,
    STATUS_SETPOINT_REFUSED,
    SetpointQueue,
    drive_limits,
)
from corhda_hw_sim.openloop import static_tensions
from corhda_hw_sim.plant import Plant

from . import cia402
from . import plc_layout as pl

# ADS error codes (pyads.errorcodes)
ERR_TARGET_PORT = 6
ERR_TARGET_MACHINE = 7
ERR_SERVICE = 1793
ERR_INDEX_GROUP = 1794
ERR_INDEX_OFFSET = 1795
ERR_ACCESS = 1796
ERR_PARAMETER = 1798
ERR_SYMBOL = 1808

#: emulator-only control symbols (fault injection from another process, over ADS)
INJECT_NONE, INJECT_SYMBOL_VERSION, INJECT_STALL_RING, INJECT_DROP_CONNECTIONS = 0, 1, 2, 3
INJECT_DRIVE_FAULT, INJECT_CLEAR_DRIVE_FAULTS = 4, 5
QUEUE_BITS = STATUS_FAULT | STATUS_SETPOINT_EXTRAPOLATED | STATUS_QUICK_STOP | STATUS_SETPOINT_REFUSED
NO_TICK = np.iinfo(np.uint64).max     # a slot never written


class EmulatorError(ValueError):
    """A bad emulator set-up (one line)."""


def net_id_bytes(net_id: str) -> bytes:
    parts = net_id.split(".")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 6 or not all(0 <= v <= 255 for v in values):
        raise EmulatorError(f"AMS net id {net_id!r}: expected six numbers 0..255, e.g. 127.0.0.1.1.1")
    return bytes(values)


def check_loopback(address: str) -> str:
    """``address`` if it is an IPv4 loopback address (127.0.0.0/8); EmulatorError otherwise."""
    try:
        ok = ipaddress.IPv4Address(address).is_loopback
    except ValueError:
        ok = False
    if not ok:
        raise EmulatorError(f"address {address!r}: the emulator serves loopback addresses only (127.x.y.z)")
    return address


# ---------------------------------------------------------------------------------------------
# the server: pyads' test server with framed, history-free connections


class _FramedConnection(AdsClientConnection):
    """A client connection that splits the TCP stream into AMS/TCP frames by their length."""

    def run(self) -> None:
        self._run = True
        sock = self.client
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except OSError:
            pass
        buf = bytearray()
        while self._run:
            try:
                ready, _, _ = select.select([sock], [], [], 0.1)
                if not ready:
                    continue
                data = sock.recv(1 << 16)
            except (OSError, ValueError):
                break
            if not data:
                break
            buf += data
            while len(buf) >= 6:
                length = struct.unpack_from("<I", buf, 2)[0]
                if len(buf) < 6 + length:
                    break
                frame = bytes(buf[:6 + length])
                del buf[:6 + length]
                if len(frame) < 38:
                    continue
                request = self.construct_request(frame)
                response = self.handler.handle_request(request)
                try:
                    sock.sendall(self.construct_response(response, request))
                except OSError:
                    self._run = False
                    break
        self._run = False
        try:
            sock.close()
        except OSError:
            pass

    def stop(self) -> None:
        self._run = False
        try:
            self.client.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        if threading.current_thread() is not self and self.is_alive():
            self.join(1.0)


class EmulatorServer(AdsTestServer):
    """pyads' AdsTestServer accepting framed connections; can drop its clients and refuse new ones."""

    def __init__(self, handler: AdvancedHandler, ip_address: str) -> None:
        super().__init__(handler=handler, ip_address=check_loopback(ip_address), port=ADS_PORT, logging=False)
        self.refuse_until = 0.0

    def drop_clients(self, refuse_s: float = 0.0) -> None:
        """Close every client connection (a cut cable); refuse new ones for ``refuse_s``."""
        self.refuse_until = time.monotonic() + float(refuse_s)
        for c in list(self.clients):
            c.stop()
        self.clients = [c for c in self.clients if c.is_alive()]

    def run(self) -> None:
        self._run = True
        self.server.listen(5)
        while self._run:
            try:
                ready, _, _ = select.select([self.server], [], [], 0.1)
                if not ready:
                    continue
                client, address = self.server.accept()
            except (OSError, ValueError):
                if not self._run:
                    break
                continue
            if time.monotonic() < self.refuse_until:
                client.close()
                continue
            conn = _FramedConnection(handler=self.handler, client=client, address=address, server=self)
            conn.daemon = True
            conn.start()
            self.clients = [c for c in self.clients if c.is_alive()] + [conn]


class _MemoryVariable(PLCVariable):
    """A PLCVariable whose value lives in the emulator's PLC memory (index group 0x4020)."""

    def __init__(self, memory: bytearray, sym: pl.Symbol) -> None:
        self._memory, self._sym, self._ready = memory, sym, False
        super().__init__(sym.name, bytes(sym.size), sym.ads_type, sym.plc_type,
                         index_group=pl.INDEX_GROUP_MEMORY, index_offset=sym.offset)
        self._ready = True          # PLCVariable's constructor set a value: not into the memory

    @property
    def value(self) -> bytes:
        return bytes(self._memory[self._sym.offset:self._sym.offset + self._sym.size])

    @value.setter
    def value(self, data: bytes) -> None:
        if not self._ready:
            return
        data = bytes(data)[:self._sym.size]
        self._memory[self._sym.offset:self._sym.offset + len(data)] = data

    def write(self, value: bytes, request: AmsPacket | None = None) -> None:
        self.value = value


class EmulatorHandler(AdvancedHandler):
    """AdvancedHandler over the emulator's PLC memory, with RUN/STOP, the AMS address and the symbol version."""

    def __init__(self, plc: PlcEmulator) -> None:
        super().__init__()
        self.plc = plc
        for sym in plc.symbols.values():
            self.add_variable(_MemoryVariable(plc.memory, sym))

    @staticmethod
    def _reply(request: AmsPacket, result: int, content: bytes = b"") -> AmsResponseData:
        state = struct.unpack("<H", request.ams_header.state_flags)[0] | 0x0001
        return AmsResponseData(struct.pack("<H", state), b"\0\0\0\0", struct.pack("<I", result) + content)

    def _area(self, group: int, offset: int, size: int, write: bool) -> tuple[int, memoryview | bytes]:
        plc = self.plc
        if group == pl.INDEX_GROUP_MEMORY:
            if offset < 0 or size < 0 or offset + size > len(plc.memory):
                return ERR_INDEX_OFFSET, b""
            return 0, memoryview(plc.memory)[offset:offset + size]
        if group == pl.INDEX_GROUP_SYMBOL_VERSION:
            if write:
                return ERR_ACCESS, b""
            return (0, bytes([plc.symbol_version & 0xFF])) if offset == 0 and size == 1 else (ERR_INDEX_OFFSET, b"")
        return ERR_INDEX_GROUP, b""

    def handle_request(self, request: AmsPacket) -> AmsResponseData:
        plc = self.plc
        hdr = request.ams_header
        if bytes(hdr.target_net_id) != plc.net_id:
            return self._reply(request, ERR_TARGET_MACHINE)
        if struct.unpack("<H", hdr.target_port)[0] != pl.AMS_PORT_PLC:
            return self._reply(request, ERR_TARGET_PORT)
        command = struct.unpack("<H", hdr.command_id)[0]
        data = bytes(hdr.data)
        with plc.lock:
            try:
                return self._handle(request, command, data)
            except (KeyError, IndexError, struct.error, ValueError):
                return self._reply(request, ERR_SYMBOL if command == adsc.ADSCOMMAND_READWRITE else ERR_PARAMETER)
            finally:
                plc.cond.notify_all()

    def _handle(self, request: AmsPacket, command: int, data: bytes) -> AmsResponseData:
        plc = self.plc
        if command == adsc.ADSCOMMAND_READSTATE:
            return self._reply(request, 0, struct.pack("<HH", plc.ads_state, 0))
        if command == adsc.ADSCOMMAND_WRITECTRL:
            ads_state = struct.unpack_from("<H", data, 0)[0]
            if ads_state not in (adsc.ADSSTATE_RUN, adsc.ADSSTATE_STOP):
                return self._reply(request, ERR_PARAMETER)
            plc.set_ads_state(ads_state)
            return self._reply(request, 0)
        if command == adsc.ADSCOMMAND_READ:
            group, offset, size = struct.unpack_from("<III", data, 0)
            if group in (pl.INDEX_GROUP_MEMORY, pl.INDEX_GROUP_SYMBOL_VERSION):
                err, area = self._area(group, offset, size, False)
                return self._reply(request, err, struct.pack("<I", len(area)) + bytes(area))
        if command == adsc.ADSCOMMAND_WRITE:
            group, offset, size = struct.unpack_from("<III", data, 0)
            if group in (pl.INDEX_GROUP_MEMORY, pl.INDEX_GROUP_SYMBOL_VERSION):
                err, area = self._area(group, offset, size, True)
                if not err:
                    area[:] = data[12:12 + size]
                return self._reply(request, err)
        if command == adsc.ADSCOMMAND_READWRITE:
            group, count, read_len, write_len = struct.unpack_from("<IIII", data, 0)
            payload = data[16:16 + write_len]
            if group == adsc.ADSIGRP_SUMUP_READ:
                return self._sum_read(request, count, payload)
            if group == adsc.ADSIGRP_SUMUP_WRITE:
                return self._sum_write(request, count, payload)
        return super().handle_request(request)

    def _sum_read(self, request: AmsPacket, count: int, payload: bytes) -> AmsResponseData:
        errors, values = [], []
        for i in range(count):
            group, offset, size = struct.unpack_from("<III", payload, 12 * i)
            err, area = self._area(group, offset, size, False)
            errors.append(err)
            values.append(bytes(area) if not err else bytes(size))
        out = struct.pack(f"<{count}I", *errors) + b"".join(values)
        return self._reply(request, 0, struct.pack("<I", len(out)) + out)

    def _sum_write(self, request: AmsPacket, count: int, payload: bytes) -> AmsResponseData:
        errors, pos = [], 12 * count
        for i in range(count):
            group, offset, size = struct.unpack_from("<III", payload, 12 * i)
            err, area = self._area(group, offset, size, True)
            if not err:
                area[:] = payload[pos:pos + size]
            errors.append(err)
            pos += size
        out = struct.pack(f"<{count}I", *errors)
        return self._reply(request, 0, struct.pack("<I", len(out)) + out)


# ---------------------------------------------------------------------------------------------
# the drives: CiA 402 state machines around hw_sim's plant


class EmulatedDrives:
    """The AX8000 axes on the EtherCAT: one CiA 402 drive (:class:`cia402.DriveStateMachine`, the master
    side :class:`cia402.Cia402Master` in the PLC) per axis around hw_sim's plant. The PLC side is in drive
    units and axis order; the plant in the contract's units and cable order (the mapping is the cell's
    wiring)."""

    def __init__(self, plant: Plant, mapping: cia402.AxisMapping, start_enabled: bool = False) -> None:
        self.plant, self.mapping, self.m = plant, mapping, plant.m
        self.drives = [cia402.DriveStateMachine() for _ in range(self.m)]
        self.masters = [cia402.Cia402Master() for _ in range(self.m)]
        for d in self.drives:
            d.power_up()
            if start_enabled:
                d.state = cia402.State.OPERATION_ENABLED
        self.controlword = np.zeros(self.m, dtype=np.uint16)
        self.feedback: dict[str, np.ndarray] = {}

    @property
    def torque_on(self) -> np.ndarray:
        return np.array([d.torque_on for d in self.drives])

    def statuswords(self, limit: np.ndarray | None = None) -> np.ndarray:
        extra = np.zeros(self.m, dtype=bool) if limit is None else limit
        return np.array([d.statusword | (cia402.SW_INTERNAL_LIMIT if extra[i] else 0)
                         for i, d in enumerate(self.drives)], dtype=np.uint16)

    def record(self, st: DriveState) -> None:
        """The feedback (drive units, axis order) of a plant state. ST: FB_Ax8000Axis.M_Feedback."""
        mp = self.mapping
        limit = mp.per_axis((np.asarray(st.status_word) & (STATUS_TORQUE_LIMIT | STATUS_SPEED_LIMIT)) != 0)
        self.feedback = {"aStatusword": self.statuswords(limit),
                         "aErrorCode": np.array([d.error_code for d in self.drives], dtype=np.uint16),
                         "aControlword": self.controlword.copy(),
                         "aPositionActual": mp.target_position(st.position_counts),
                         "aVelocityActual": mp.velocity_offset(st.velocity_counts_per_s),
                         "aTorqueActual": mp.torque_offset(st.torque_nm),
                         "aFollowingError": mp.following_error_actual(st.following_error_counts)}

    def cycle(self, cmd: DriveCommand) -> DriveState:
        """One cycle: controlwords from the wanted enables, the drives' transitions, the plant under the
        set-points (torque only where the drive is in a torque state); returns the plant's state.
        ST: FB_Ax8000Axis.M_Command (the master's part, per axis; the drive and the plant are the cell's)."""
        want = np.broadcast_to(np.asarray(cmd.enable, dtype=bool), (self.m,))
        for i, (d, master) in enumerate(zip(self.drives, self.masters, strict=True)):
            self.controlword[i] = master.controlword(d.statusword, bool(want[i]))
            d.step(int(self.controlword[i]))
        mp = self.mapping
        pc = DriveCommand.make(mp.position_counts(cmd.position_counts).astype(np.int64),
                               mp.velocity_counts_per_s(cmd.velocity_ff_counts_per_s), mp.per_cable(self.torque_on),
                               self.m)
        st = self.plant.step(pc)
        self.record(st)
        return st


# ---------------------------------------------------------------------------------------------
# the PLC program (Python mirror of the Structured Text) and the emulator around it


class PlcEmulator:
    """The PLC (program, memory, ADS server) and its drives; see the module docstring.

    ``on_cycle(tick, plant)``, when given, is called after every cycle (e.g. the truth publisher)."""

    def __init__(self, address: str = "127.0.0.1", ams_net_id: str | None = None, *, profile: str = "thesis_like",
                 ee: str | None = None, mapping: str = "corhda", mode: str = "deterministic", wait_s: float = 1.0,
                 start_enabled: bool = False, initial_pose=None, extrapolate_ticks: int | None = None,
                 hold_ticks: int | None = None,
                 heartbeat_timeout_ticks: int = pl.BRIDGE_HEARTBEAT_TIMEOUT_TICKS,
                 on_cycle: Callable[[int, Plant], None] | None = None) -> None:
        if mode not in ("deterministic", "realtime"):
            raise EmulatorError(f"mode {mode!r}: expected 'deterministic' or 'realtime'")
        self.address = check_loopback(address)
        self.ams_net_id = ams_net_id or f"{address}.1.1"
        self.net_id = net_id_bytes(self.ams_net_id)
        self.mode, self.wait_s = mode, float(wait_s)
        self.plant = Plant(profile, ee=ee or None)      # the truth robot's EE (as hw_sim's `ee`)
        m = self.m = self.plant.m
        self.period_s = float(self.plant.profile.period_s)
        self.mapping = cia402.load_axis_mapping(mapping, m)
        self.layout = layout = pl.make_layout(m)
        extra = [("GVL_Emulator.nInject", 4), ("GVL_Emulator.nArgument", 4)]
        self.symbols = dict(layout.symbols)
        offset = layout.memory_size
        for name, size in extra:
            self.symbols[name] = pl.Symbol(name, offset, size, "UDINT", pl.ADST_UINT32)
            offset += size
        self.memory = bytearray(offset)
        self.lock = threading.RLock()
        self.cond = threading.Condition(self.lock)
        self.ads_state = adsc.ADSSTATE_RUN
        self.symbol_version = 1
        self.ring_stalled = False
        self.paused = threading.Event()     # tests: the PLC task hangs (its ADS server still answers)
        self._view_setup()
        pose = np.asarray(self.plant.profile.encoder.home_pose if initial_pose is None else initial_pose, dtype=float)
        self.plant.reset(pose, static_tensions(self.plant.robot, self.plant.body, pose), enable=bool(start_enabled))
        self.plant.step(self.plant.hold_command())      # compiles the kernel now
        st = self.plant.reset(pose, static_tensions(self.plant.robot, self.plant.body, pose),
                              enable=bool(start_enabled))
        self.drives = EmulatedDrives(self.plant, self.mapping, start_enabled)
        self.drives.record(st)
        self.history: OrderedDict[int, DriveState] = OrderedDict({0: st})   # the plant's states by tick (tests)
        kw = {k: v for k, v in (("extrapolate_ticks", extrapolate_ticks), ("hold_ticks", hold_ticks)) if v is not None}
        self.queue = SetpointQueue(m, self.period_s, **kw, **drive_limits(self.plant.robot, self.period_s))
        hold = self.plant.hold_command()
        self.queue.reset(0, DriveCommand.make(self.mapping.target_position(hold.position_counts).astype(np.int64),
                                              None, self.mapping.enable_axes(hold.enable), m))
        self.program = PlcProgram(self, heartbeat_timeout_ticks)
        self.program.publish(0)         # ST: FB_PlcProgram.M_Start (the queue's reset, publish(0))
        self.on_cycle = on_cycle
        self.tick = 0
        self.late_cycles = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.handler = EmulatorHandler(self)
        self.server = EmulatorServer(self.handler, self.address)
        self.error = ""

    def _view_setup(self) -> None:
        lay, mem, m = self.layout, self.memory, self.m

        def view(short: str, dtype, shape=()):
            return np.ndarray(shape, dtype=dtype, buffer=mem, offset=lay.sym(short).offset)

        view("nLayoutVersion", "<u4")[...] = pl.LAYOUT_VERSION
        self.header = view("stHeader", lay.header)
        self.bridge = view("stBridge", lay.bridge)
        self.ring = view("aSetpoint", lay.setpoint, (pl.RING_SLOTS,))
        self.ring["nTick"] = NO_TICK
        self.feedback = view("aFeedback", lay.feedback, (pl.FEEDBACK_SLOTS,))
        self.feedback["nTick"] = NO_TICK
        self.path_headers = view("aPathHeader", lay.path_header, (pl.MAX_PATHS,))
        shape = (pl.MAX_PATHS, pl.PATH_MAX_SAMPLES, m)
        self.path_arrays = {name: view(name, "<i4", shape)
                            for name in ("aPathPosition", "aPathStatic", "aPathVelocity")}
        off = self.symbols["GVL_Emulator.nInject"].offset
        self.inject = np.ndarray((2,), dtype="<u4", buffer=mem, offset=off)

    # -- control ---------------------------------------------------------------------------------
    def set_ads_state(self, state: int) -> None:
        with self.lock:
            self.ads_state = int(state)
            self.cond.notify_all()

    def change_symbol_version(self) -> None:
        with self.lock:
            self.symbol_version = (self.symbol_version + 1) & 0xFF

    def start(self) -> PlcEmulator:
        self.server.start()
        self._thread = threading.Thread(target=self._run, name="plc_cycle", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        with self.lock:
            self.cond.notify_all()
        if self._thread is not None:
            self._thread.join(5.0)
        self.server.close()

    def __enter__(self) -> PlcEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the cycle ---------------------------------------------------------------------------------
    def _slot_ready(self, k: int) -> bool:
        return int(self.ring[k % pl.RING_SLOTS]["nTick"]) == k

    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:  # noqa: BLE001 - the PLC stops; the error is what a test reports
            self.error = f"{type(exc).__name__}: {exc}"
            print(f"plc_emulator: cycle failed at tick {self.tick}: {self.error}", file=sys.stderr, flush=True)

    def _loop(self) -> None:
        # ST: MAIN (the 1 ms task; deterministic mode waits for the set-point, the real task cannot)
        t0 = time.monotonic()
        k0 = self.tick
        free = self.mode == "realtime"
        while not self._stop.is_set():
            k = self.tick
            if self.paused.is_set():
                self._stop.wait(0.01)
                t0, k0 = time.monotonic(), k
                continue
            if not free:
                with self.lock:
                    deadline = time.monotonic() + self.wait_s
                    while not self._stop.is_set() and not self._slot_ready(k) and (
                            not self.program.streaming or time.monotonic() < deadline):
                        self.cond.wait(0.05)
                    if self._stop.is_set():
                        return
                    if not self._slot_ready(k):
                        free = True           # the stream stopped: on the wall clock from here
                        t0, k0 = time.monotonic(), k
            else:
                due = t0 + (k - k0) * self.period_s
                now = time.monotonic()
                if now < due:
                    self._stop.wait(due - now)
                elif now - due > self.period_s:
                    self.late_cycles += 1
                    if now - due > 50 * self.period_s:
                        t0, k0 = now, k       # far behind: re-anchor
                if self.mode == "deterministic" and (self._slot_ready(k) or not self.program.streaming):
                    free = False              # the stream is back, or a new run began: wait for it again
            self.program.cycle(k)
            self.tick = k + 1
            if self.on_cycle is not None:
                self.on_cycle(self.tick, self.plant)


#: deterministic mode: the bridge's heartbeat is lost after this much wall time too (besides the
#: cycles of BRIDGE_HEARTBEAT_TIMEOUT_TICKS): a CI machine stalled the bridge's thread for > 50 ms
DETERMINISTIC_HEARTBEAT_S = 0.5


class PlcProgram:
    """The PLC program's logic per cycle (the Structured Text's Python mirror: plc/MAIN.st; every unit
    and its mirror in corhda_bridge.plc_source.MIRRORS)."""

    def __init__(self, plc: PlcEmulator, heartbeat_timeout_ticks: int) -> None:
        self.plc = plc
        self.streaming = False          # a set-point has come since the bridge's run started
        self.loaded = [0] * pl.MAX_PATHS
        self.hb_last = 0
        self.hb_age = 0
        self.hb_wall = time.monotonic()   # when the heartbeat last changed (deterministic mode's judge)
        self.epoch = 0
        self.heartbeat_timeout = int(heartbeat_timeout_ticks)
        self.read_tick = 0

    def _fault(self, code: int, text: str) -> None:
        # ST: FB_PlcProgram.M_Fault
        h = self.plc.header
        if int(h["nFaultCode"]) == pl.PLC_FAULT_NONE:
            h["nFaultCode"] = code
            h["sFault"] = text.encode()[:pl.FAULT_TEXT_BYTES - 1]

    def _take_paths(self) -> None:
        # ST: FB_PlcProgram.M_TakePaths (DrivePath.make's checks, then FB_SetpointQueue.M_AddPath)
        plc = self.plc
        for j in range(pl.MAX_PATHS):
            ph = plc.path_headers[j]
            pid = int(ph["nPathId"])
            if not ph["bValid"] or pid == self.loaded[j]:
                continue
            n = int(ph["nSamples"])
            try:
                if not 1 <= n <= pl.PATH_MAX_SAMPLES:
                    raise ValueError(f"{n} samples (1..{pl.PATH_MAX_SAMPLES})")
                a = plc.path_arrays
                path = DrivePath.make(pid, a["aPathPosition"][j, :n].astype(np.int64),
                                      a["aPathStatic"][j, :n].astype(np.int64),
                                      a["aPathVelocity"][j, :n].astype(float), float(ph["fStopTime"]), plc.m,
                                      int(ph["nFadeTicks"]))
                plc.queue.add_path(path)
                plc.header["aPathLoaded"][j] = pid
            except ValueError as exc:
                plc.header["nPathsRefused"] += 1
                self._fault(pl.PLC_FAULT_PATH, f"drive path {pid} refused: {exc}")
            self.loaded[j] = pid

    def _inject(self) -> None:
        plc = self.plc
        what, arg = int(plc.inject[0]), int(plc.inject[1])
        if what == INJECT_NONE:
            return
        if what == INJECT_SYMBOL_VERSION:
            plc.change_symbol_version()
        elif what == INJECT_STALL_RING:
            plc.ring_stalled = bool(arg)
        elif what == INJECT_DROP_CONNECTIONS:
            threading.Thread(target=plc.server.drop_clients, args=(arg / 1000.0,), daemon=True).start()
        elif what == INJECT_DRIVE_FAULT and 1 <= arg <= plc.m:
            plc.drives.drives[int(plc.mapping.axis_of_cable[arg - 1])].fault(cia402.ERROR_GENERIC)
        elif what == INJECT_CLEAR_DRIVE_FAULTS:
            for d in plc.drives.drives:
                d.clear_cause()
        plc.inject[:] = 0

    def cycle(self, k: int) -> None:
        # ST: FB_PlcProgram (its body); the queue's push + take: FB_SetpointQueue.M_Take, with_status:
        # FB_SetpointQueue.M_StatusBits (judged there at the start of the next task cycle: the same order)
        plc = self.plc
        q = plc.queue
        with plc.lock:
            self._inject()
            running = plc.ads_state == adsc.ADSSTATE_RUN
            if running:
                b = plc.bridge
                if int(b["nEpoch"]) != self.epoch:        # a new bridge run
                    self.epoch, self.streaming, self.hb_age = int(b["nEpoch"]), False, 0
                    self.loaded = [0] * pl.MAX_PATHS
                    plc.header["nFaultCode"] = pl.PLC_FAULT_NONE
                    plc.header["sFault"] = b""
                hb = int(b["nHeartbeat"])
                if hb != self.hb_last:
                    self.hb_last, self.hb_age, self.hb_wall = hb, 0, time.monotonic()
                elif self.streaming:
                    self.hb_age += 1
                    # deterministic mode (emulator only: the real task is realtime, MAIN.st counts cycles)
                    # runs its cycles at the bridge's pace, then on at 1 kHz: a bridge descheduled on a
                    # loaded machine is not a dead one, so its silence also takes DETERMINISTIC_HEARTBEAT_S
                    late = (plc.mode != "deterministic"
                            or time.monotonic() - self.hb_wall >= DETERMINISTIC_HEARTBEAT_S)
                    if self.hb_age >= self.heartbeat_timeout and late:   # latched once (M_Fault)
                        self._fault(pl.PLC_FAULT_BRIDGE_HEARTBEAT,
                                    f"bridge heartbeat lost at tick {k} (unchanged for {self.hb_age} cycles)")
                self._take_paths()
                if not plc.ring_stalled:
                    slot = plc.ring[k % pl.RING_SLOTS].copy()
                    if int(slot["nTick"]) == k:
                        cmd = DriveCommand.make(slot["aTargetPosition"].astype(np.int64),
                                                slot["aVelocityOffset"].astype(float), slot["aEnable"].astype(bool),
                                                plc.m, path_id=int(slot["nPathId"]),
                                                path_sample=float(slot["fPathSample"]),
                                                path_rate=float(slot["fPathRate"]),
                                                next_path_id=int(slot["nNextPathId"]))
                        q.push(k, cmd)
                        self.streaming = True
                    elif self.streaming:
                        plc.header["nUnderruns"] += 1
                        if int(slot["nTick"]) != NO_TICK and int(slot["nTick"]) > k:
                            self._fault(pl.PLC_FAULT_RING_OVERRUN, f"ring buffer overrun: slot of tick {k} holds "
                                        f"tick {int(slot['nTick'])}")
                    self.read_tick = k + 1
        cmd, event = q.take(k)
        st = plc.drives.cycle(cmd)
        plc.history[k + 1] = st
        while len(plc.history) > 256:
            plc.history.popitem(last=False)
        fb = plc.drives.feedback
        mine = DriveState(tick=k + 1, position_counts=fb["aPositionActual"].astype(np.int64),
                          following_error_counts=fb["aFollowingError"].astype(np.int64),
                          torque_nm=np.zeros(plc.m), status_word=np.zeros(plc.m, dtype=np.int64))
        bits = (np.asarray(q.with_status(mine, event).status_word) & QUEUE_BITS).astype(np.uint16)
        with plc.lock:
            if plc.ads_state == adsc.ADSSTATE_RUN:
                self.publish(k + 1, bits, COMMAND_SOURCE[event])
            plc.cond.notify_all()

    def publish(self, tick: int, bits: np.ndarray | None = None, source: int = 0) -> None:
        """The feedback of ``tick`` into its slot, then the header (the bridge reads the header first).
        ST: FB_PlcProgram.M_Publish."""
        plc = self.plc
        slot = plc.feedback[tick % pl.FEEDBACK_SLOTS]
        for name, values in plc.drives.feedback.items():
            slot[name] = values
        slot["aQueueBits"] = 0 if bits is None else bits
        slot["nQueueSource"] = source
        slot["nPlcStarved"] = min(plc.queue.counters.starved, 2**32 - 1)
        slot["nTick"] = tick
        h = plc.header
        h["nCycle"] = tick
        h["nReadTick"] = self.read_tick
        h["nHeartbeat"] = (int(h["nHeartbeat"]) + 1) & 0xFFFFFFFF
        h["nBridgeHeartbeat"] = self.hb_last


# ---------------------------------------------------------------------------------------------
# command line


def ads_hosts() -> range:
    """The hosts x of the loopback addresses 127.0.0.x an emulator may take: CORHDA_ADS_HOSTS ("40-59": the
    hosts a session keeps to) if set, else 2..254."""
    hosts = os.environ.get("CORHDA_ADS_HOSTS", "")
    if not hosts:
        return range(2, 255)
    try:
        lo, hi = (int(v) for v in hosts.split("-", 1))
    except ValueError:
        lo = hi = -1
    if not 1 <= lo <= hi <= 254:
        raise EmulatorError(f"CORHDA_ADS_HOSTS={hosts!r}: expected a range of hosts like 40-59")
    return range(lo, hi + 1)


def bind_free_address(make: Callable[[str], PlcEmulator], tries: int = 40) -> PlcEmulator:
    """An emulator on a free loopback address 127.0.0.x of :func:`ads_hosts` (the ADS port is fixed:
    parallel tests each take their own address)."""
    hosts = ads_hosts()
    last = None
    for x in random.sample(hosts, min(tries, len(hosts))):
        try:
            return make(f"127.0.0.{x}")
        except OSError as exc:
            last = exc
    raise EmulatorError(f"no free loopback address for the ADS port {ADS_PORT}: {last}")


def free_address(tries: int = 40) -> str:
    """A loopback address of :func:`ads_hosts` whose ADS port nobody serves now: for a launcher that
    hands the same address to the emulator and to the bridge before either runs (the emulator binds it
    moments later, with the same SO_REUSEADDR as pyads' test server)."""
    hosts = ads_hosts()
    for x in random.sample(hosts, min(tries, len(hosts))):
        address = f"127.0.0.{x}"
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind((address, ADS_PORT))
            except OSError:
                continue
        return address
    raise EmulatorError(f"no free loopback address for the ADS port {ADS_PORT} among 127.0.0.{hosts.start}-"
                        f"{hosts.stop - 1}")


_PARAMS = {"address": str, "ams_net_id": str, "profile": str, "ee": str, "axes": str, "mode": str, "wait_s": float,
           "start_enabled": bool, "truth": bool}


def _ros_parameters(ros_args: list[str]) -> dict:
    """The emulator's settings among a launcher's ``--ros-args`` (its --params-file and -p name:=value); the
    graph's common parameters it has no use for are ignored."""
    import yaml

    out: dict = {}
    for i, arg in enumerate(ros_args[:-1]):
        nxt = ros_args[i + 1]
        if arg == "--params-file":
            try:
                raw = yaml.safe_load(open(nxt).read()) or {}
            except (OSError, yaml.YAMLError) as exc:
                raise EmulatorError(f"params file {nxt}: {exc}".splitlines()[0]) from None
            for section in raw.values():
                out.update((section or {}).get("ros__parameters", {}))
        elif arg in ("-p", "--param") and ":=" in nxt:
            key, value = nxt.split(":=", 1)
            out[key] = yaml.safe_load(value)
    return {k: _PARAMS[k](v) for k, v in out.items() if k in _PARAMS}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:          # started as a scenario node (corhda launch): settings as ROS parameters
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    ap = argparse.ArgumentParser(prog="plc_emulator", description="The bridge's PLC emulated over ADS on loopback.")
    ap.add_argument("--address", default="auto", help="loopback address to serve (auto: a free 127.0.0.x)")
    ap.add_argument("--ams-net-id", default="", help="AMS net id to answer (default: <address>.1.1)")
    ap.add_argument("--profile", default="thesis_like", help="hw_sim plant profile (truth)")
    ap.add_argument("--ee", default="", help="end-effector of the truth robot (empty: the profile's; as hw_sim)")
    ap.add_argument("--axes", default="corhda", help="per-axis mapping: robot name or YAML")
    ap.add_argument("--mode", default="deterministic", choices=("deterministic", "realtime"))
    ap.add_argument("--wait-s", type=float, default=1.0, help="deterministic: longest wait for a set-point")
    ap.add_argument("--start-enabled", action="store_true", help="drives in Operation enabled at start (as hw_sim)")
    ap.add_argument("--truth-namespace", default="",
                    help="publish sim/ground_truth and sim/load_cells in this ROS namespace (evaluation only)")
    try:
        params = _ros_parameters(ros_args)
    except EmulatorError as exc:
        print(f"plc_emulator: {exc}", file=sys.stderr, flush=True)
        return 2
    ap.set_defaults(**params)
    args = ap.parse_args(argv)
    if ros_args and params.get("truth", True):
        args.truth_namespace = args.truth_namespace or "-"     # the remapped namespace of the scenario
    stop = threading.Event()

    def on_signal(signum, frame) -> None:  # noqa: ARG001 - signal handler signature
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, on_signal)
    truth = None
    try:
        if args.truth_namespace:
            from .emulator_truth import TruthPublisher

            truth = TruthPublisher(args.truth_namespace, ros_args=ros_args)

        def make(address: str) -> PlcEmulator:
            return PlcEmulator(address, args.ams_net_id or None, profile=args.profile, ee=args.ee, mapping=args.axes,
                               mode=args.mode, wait_s=args.wait_s, start_enabled=args.start_enabled,
                               on_cycle=truth.on_cycle if truth else None)

        plc = bind_free_address(make) if args.address == "auto" else make(args.address)
    except (ValueError, OSError) as exc:
        print(f"plc_emulator: {exc}".splitlines()[0], file=sys.stderr, flush=True)
        if truth is not None:
            truth.close()
        return 2
    with plc:
        print(f"plc_emulator: ADS on {plc.address}:{ADS_PORT}, AMS net id {plc.ams_net_id} port "
              f"{pl.AMS_PORT_PLC}, {plc.mode}, profile {args.profile}", flush=True)
        while not stop.wait(0.2):
            if plc.error:
                break
    if truth is not None:
        truth.close()
    c = plc.queue.counters
    print(f"plc_emulator: stopped at tick {plc.tick}: starved_ticks={c.starved} path_stops={c.path_stops} "
          f"axis_stops={c.axis_stops} refused_setpoints={c.refused} late_cycles={plc.late_cycles}"
          + (f", error: {plc.error}" if plc.error else ""), flush=True)
    return 1 if plc.error else 0


if __name__ == "__main__":
    sys.exit(main())
