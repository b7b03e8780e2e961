"""The ADS transport to the PLC (pyads, Beckhoff's ADS library inside): no rclpy, no queue rules.

One :class:`AdsLink` per bridge run: it opens the route, checks the AMS address answers, resolves
the PLC's symbols (their offsets are the PLC's, their sizes must be :mod:`plc_layout`'s), checks the
layout version and remembers the symbol version. Then per cycle:

* :meth:`AdsLink.read`: ONE sum read (0xF080) of the header, the symbol version and a batch of
  feedback slots (device notifications are not used: pyads' test server delivers them only
  in-process, and a batch read is deterministic);
* :meth:`AdsLink.write`: ONE sum write (0xF081) of the set-point slots of new ticks (a chunk), the
  bridge heartbeat and, when a drive path is being uploaded, one piece of it.

Every failure is an :class:`AdsLinkError` whose ``kind`` names it (connection, ams_address,
symbol_version, layout, ...). Only loopback addresses are used unless CORHDA_ALLOW_SUBNET=1
(a real cell's PLC).
"""

from __future__ import annotations

import ipaddress
import os
import socket
import struct
from dataclasses import dataclass

import numpy as np

from . import plc_layout as pl
from .core import Setpoint

#: ADS error codes -> the fault they mean (pyads.errorcodes)
ERR_TARGET_PORT, ERR_TARGET_MACHINE = 6, 7
ERR_TIMEOUT = 1861
ADS_TCP_PORT = 48898        # the AMS router's TCP port (0xBF02)


class AdsLinkError(RuntimeError):
    """A fault of the ADS link; ``kind`` names it (see the module docstring)."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def check_address(address: str) -> str:
    """``address`` if it is an IPv4 loopback address, or any IPv4 address with CORHDA_ALLOW_SUBNET=1."""
    try:
        ip = ipaddress.IPv4Address(address)
    except ValueError:
        raise AdsLinkError("connection", f"PLC address {address!r}: expected an IPv4 address") from None
    if not ip.is_loopback and os.environ.get("CORHDA_ALLOW_SUBNET") != "1":
        raise AdsLinkError("connection", f"PLC address {address}: only loopback addresses here (a real cell's PLC "
                                         "needs CORHDA_ALLOW_SUBNET=1, as every network use does)")
    return address


def _classify(exc: Exception, what: str, target: str) -> AdsLinkError:
    code = getattr(exc, "err_code", None)
    if code in (ERR_TARGET_MACHINE, ERR_TARGET_PORT):
        return AdsLinkError("ams_address", f"{what}: {target} refused ({exc}); wrong AMS net id or port?".strip())
    return AdsLinkError("connection", f"{what}: ADS connection to {target} lost ({str(exc).strip()})")


@dataclass(frozen=True)
class Resolved:
    offset: int
    size: int


class AdsLink:
    """The bridge's ADS connection to its PLC (see the module docstring)."""

    def __init__(self, address: str, ams_net_id: str = "", ams_port: int = pl.AMS_PORT_PLC, timeout_ms: int = 100,
                 num_axes: int = pl.NUM_AXES) -> None:
        self.address = check_address(address)
        self.ams_net_id = ams_net_id or f"{address}.1.1"
        self.ams_port = int(ams_port)
        self.timeout_ms = int(timeout_ms)
        self.layout = pl.make_layout(num_axes)
        self.target = f"{self.ams_net_id}:{self.ams_port} at {self.address}"
        self.conn = None
        self.symbols: dict[str, Resolved] = {}
        self.symbol_version = -1
        self.reads = self.writes = 0

    # -- set-up ------------------------------------------------------------------------------------
    def connect(self) -> None:
        import pyads
        from pyads import pyads_ex

        self.close()
        # the ADS library reports an unreachable router as "target port not found": ask TCP first
        try:
            socket.create_connection((self.address, ADS_TCP_PORT), timeout=max(self.timeout_ms / 1000.0, 0.05)).close()
        except OSError as exc:
            raise AdsLinkError("connection", f"connect: the ADS router at {self.address}:{ADS_TCP_PORT} is not "
                                             f"reachable ({exc.strerror or exc})") from None
        try:
            self.conn = pyads.Connection(self.ams_net_id, self.ams_port, self.address)
        except (ValueError, TypeError) as exc:
            raise AdsLinkError("ams_address", f"AMS net id {self.ams_net_id!r}: {exc}") from None
        try:
            self.conn.open()
            self.conn.set_timeout(self.timeout_ms)
            self.conn.read_state()
        except pyads.ADSError as exc:
            self.close()
            raise _classify(exc, "connect", self.target) from None
        lay = self.layout
        try:
            for name, sym in lay.symbols.items():
                info = pyads_ex.adsGetSymbolInfo(self.conn._port, self.conn._adr, name)
                if int(info.iGroup) != pl.INDEX_GROUP_MEMORY or int(info.size) != sym.size:
                    raise AdsLinkError("layout", f"PLC symbol {name}: group 0x{int(info.iGroup):X}, {int(info.size)} "
                                                 f"bytes; the bridge's layout has {sym.size} bytes in 0x4020 "
                                                 f"(layout version {pl.LAYOUT_VERSION})")
                self.symbols[name] = Resolved(int(info.iOffs), int(info.size))
            raw = self._sum_read([self._req("nLayoutVersion"), (pl.INDEX_GROUP_SYMBOL_VERSION, 0, 1)])
        except pyads.ADSError as exc:
            self.close()
            if getattr(exc, "err_code", None) == 1808:
                raise AdsLinkError("layout", f"the PLC at {self.target} has no bridge symbols ({exc})") from None
            raise _classify(exc, "symbol table", self.target) from None
        except AdsLinkError:
            self.close()
            raise
        version = struct.unpack_from("<I", raw, 0)[0]
        if version != pl.LAYOUT_VERSION:
            self.close()
            raise AdsLinkError("layout", f"PLC layout version {version}, the bridge's is {pl.LAYOUT_VERSION}")
        self.symbol_version = raw[4]

    def close(self) -> None:
        if self.conn is not None:
            try:
                self.conn.close()
            except Exception:  # noqa: BLE001 - best effort on the way down
                pass
        self.conn = None

    # -- helpers -------------------------------------------------------------------------------------
    def _req(self, short: str, extra_offset: int = 0, size: int | None = None) -> tuple[int, int, int]:
        s = self.symbols[f"GVL_Bridge.{short}"]
        return pl.INDEX_GROUP_MEMORY, s.offset + extra_offset, s.size if size is None else size

    def _sum_read(self, reqs: list[tuple[int, int, int]]) -> bytes:
        from pyads import pyads_ex

        raw = bytes(pyads_ex.adsSumReadBytes(self.conn._port, self.conn._adr, reqs))
        errors = struct.unpack_from(f"<{len(reqs)}I", raw, 0)
        bad = next((i for i, e in enumerate(errors) if e), None)
        if bad is not None:
            raise AdsLinkError("connection", f"sum read: sub-request {bad} (group 0x{reqs[bad][0]:X} offset "
                                             f"{reqs[bad][1]}) refused with ADS error {errors[bad]}")
        return raw[4 * len(reqs):]

    def _slot_runs(self, first: int, count: int, slots: int, item: int) -> list[tuple[int, int]]:
        """(slot index, slots) contiguous runs of ``count`` slots from tick ``first`` in a ring."""
        runs, tick = [], first
        while count > 0:
            i = tick % slots
            n = min(count, slots - i)
            runs.append((i, n))
            tick += n
            count -= n
        return runs

    # -- the cycle -------------------------------------------------------------------------------------
    def read(self, first_tick: int, count: int) -> tuple[np.void, np.ndarray]:
        """One sum read: the header and the feedback slots of ticks first_tick .. first_tick + count - 1
        (their nTick says which tick each holds). AdsLinkError on a changed symbol version."""
        import pyads

        lay = self.layout
        item = lay.feedback.itemsize
        runs = self._slot_runs(int(first_tick), int(count), pl.FEEDBACK_SLOTS, item)
        reqs = [self._req("stHeader"), (pl.INDEX_GROUP_SYMBOL_VERSION, 0, 1)]
        reqs += [self._req("aFeedback", i * item, n * item) for i, n in runs]
        try:
            raw = self._sum_read(reqs)
        except pyads.ADSError as exc:
            raise _classify(exc, "read", self.target) from None
        self.reads += 1
        hsize = lay.header.itemsize
        header = np.frombuffer(raw, dtype=lay.header, count=1)[0]
        version = raw[hsize]
        if version != self.symbol_version:
            raise AdsLinkError("symbol_version", f"PLC symbol version changed from {self.symbol_version} to {version} "
                                                 "(online change or new download): symbol offsets no longer trusted")
        fbs = np.frombuffer(raw, dtype=lay.feedback, count=int(count), offset=hsize + 1) if count else \
            np.zeros(0, dtype=lay.feedback)
        return header, fbs

    def pack_setpoints(self, setpoints: list[Setpoint]) -> np.ndarray:
        arr = np.zeros(len(setpoints), dtype=self.layout.setpoint)
        for row, sp in zip(arr, setpoints, strict=True):
            row["nTick"], row["nPathId"], row["nNextPathId"] = sp.tick, sp.path_id, sp.next_path_id
            row["fPathSample"], row["fPathRate"] = sp.path_sample, sp.path_rate
            row["aEnable"] = sp.enable
            row["aTargetPosition"], row["aVelocityOffset"] = sp.target_position, sp.velocity_offset
            row["aTorqueOffset"] = sp.torque_offset
        return arr

    def write(self, setpoints: list[Setpoint], heartbeat: int, epoch: int,
              extra: list[tuple[int, bytes]] = ()) -> None:
        """One sum write: the set-point slots of consecutive ticks, the bridge's heartbeat and epoch, and
        ``extra`` (offset in the PLC memory, bytes) pieces (a drive path being uploaded)."""
        import pyads
        from pyads import pyads_ex

        lay = self.layout
        item = lay.setpoint.itemsize
        reqs: list[tuple[int, int, int]] = []
        data: list[bytes] = []
        if setpoints:
            packed = self.pack_setpoints(setpoints).tobytes()
            first = setpoints[0].tick
            done = 0
            for i, n in self._slot_runs(first, len(setpoints), pl.RING_SLOTS, item):
                reqs.append(self._req("aSetpoint", i * item, n * item))
                data.append(packed[done * item:(done + n) * item])
                done += n
        bridge = np.zeros((), dtype=lay.bridge)
        bridge["nHeartbeat"], bridge["nEpoch"] = int(heartbeat) & 0xFFFFFFFF, int(epoch)
        reqs.append(self._req("stBridge"))
        data.append(bridge.tobytes())
        for offset, chunk in extra:
            reqs.append((pl.INDEX_GROUP_MEMORY, int(offset), len(chunk)))
            data.append(bytes(chunk))
        buf = bytearray(b"".join(struct.pack("<III", *r) for r in reqs) + b"".join(data))
        try:
            errors = pyads_ex.adsSumWriteBytes(self.conn._port, self.conn._adr, len(reqs), buf)
        except pyads.ADSError as exc:
            raise _classify(exc, "write", self.target) from None
        bad = [i for i, e in enumerate(errors) if e != "no error"]
        if bad:
            raise AdsLinkError("connection", f"sum write: sub-request {bad[0]} refused ({errors[bad[0]]})")
        self.writes += 1

    def symbol_offset(self, short: str) -> int:
        return self.symbols[f"GVL_Bridge.{short}"].offset

    def ads_state(self) -> int:
        """The PLC's ADS state (pyads.ADSSTATE_RUN = 5, STOP = 6, ...)."""
        import pyads

        try:
            return int(self.conn.read_state()[0])
        except pyads.ADSError as exc:
            raise _classify(exc, "read state", self.target) from None
