"""The bridge's cycle over its PLC link (pure: no rclpy). The node is its adapter.

Per cycle the node calls :meth:`BridgeLoop.poll` (one sum read: the PLC header and a batch of
feedback; new drive states out, in tick order) and :meth:`BridgeLoop.pump` (one sum write: the
set-points of the ticks that can be written, the heartbeat, a piece of a drive path being
uploaded). The set-points come from the bridge core's SetpointQueue:

* a tick is written as soon as the controller's command for it is queued (ahead, in chunks, up
  to the ring's size; never over a slot the PLC has not taken);
* realtime: a tick that is ``lead_ticks`` or less ahead of the PLC's next tick and still has no
  command is taken without one (the queue's extrapolation and stop along the path) and written;
  the PLC's own queue covers a bridge that is later still;
* deterministic (the PLC waits for its set-point, as hw_sim's lockstep): only commanded ticks,
  and the ticks the PLC ran without (it stops waiting after its ``wait_s``) are taken as starved;
  with nothing to write (no command: the controller stopped, its drives disabled) the heartbeat
  alone is written every ``keepalive_s``, so that a PLC that ran on after its wait does not take a
  live bridge for a dead one (its queue still starves without set-points: the stop along the path).

Faults (each latches, names itself in :attr:`fault`, and stops the writing, so the PLC's queue
runs dry and stops along the drive path it holds): the link lost, a wrong AMS address, the PLC in
STOP, its heartbeat lost, a changed symbol version, the ring stalled (the PLC takes no set-point
while it cycles) or overrun (a command beyond the slots the PLC has not taken), a PLC-side fault.
After the link faults that leave the PLC readable (ring, PLC fault) the drive states go on being
read and published.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from corhda_drive.drive_io import DriveCommand, DrivePath, DriveState
from corhda_drive.setpoint_queue import QUEUED

from . import plc_layout as pl
from .ads_transport import AdsLinkError
from .core import BridgeCore, BridgeError, Feedback

ADSSTATE_RUN, ADSSTATE_STOP = 5, 6
ADS_STATES = {0: "INVALID", 1: "IDLE", 2: "RESET", 3: "INIT", 4: "START", 5: "RUN", 6: "STOP", 7: "SAVECFG",
              8: "LOADCFG", 9: "POWERFAILURE", 10: "POWERGOOD", 11: "ERROR", 12: "SHUTDOWN", 13: "SUSPEND",
              14: "RESUME", 15: "CONFIG", 16: "RECONFIG"}
#: link faults after which the PLC is still read (its states are real): the others stop reading too
READABLE_FAULTS = frozenset({"ring_stalled", "ring_overrun", "plc_fault", "setpoint"})
PATH_CHUNK_BYTES = 8192
_KEPT = 4096


@dataclass(frozen=True)
class BridgeState:
    """A drive state ready for DriveState.msg (the contract's fields beside the arrays)."""

    state: DriveState
    command_source: int
    command_round_trip_us: int
    command_margin_us: int
    queue_depth: int
    starved_ticks: int
    late_commands: int
    rejected_commands: int


def feedback_of(row: np.void) -> Feedback:
    return Feedback(int(row["nTick"]), row["aStatusword"].copy(), row["aPositionActual"].copy(),
                    row["aVelocityActual"].copy(), row["aTorqueActual"].copy(), row["aFollowingError"].copy(),
                    row["aErrorCode"].copy(), row["aQueueBits"].copy(), int(row["nQueueSource"]),
                    int(row["nPlcStarved"]))


class BridgeLoop:
    """See the module docstring. ``clock``: monotonic seconds (tests inject one)."""

    def __init__(self, core: BridgeCore, link, *, mode: str = "realtime", period_s: float = 0.001,
                 lead_ticks: int = 2, plc_timeout_s: float = 0.05, deterministic_timeout_s: float = 2.0,
                 stall_ticks: int = 20, state_check_s: float = 0.1, feedback_batch: int = 4,
                 keepalive_s: float = 0.01, clock: Callable[[], float] = time.monotonic) -> None:
        if mode not in ("realtime", "deterministic"):
            raise ValueError(f"mode {mode!r}: expected 'realtime' or 'deterministic'")
        self.core, self.link, self.mode = core, link, mode
        self.period_s = float(period_s)
        self.lead_ticks = int(lead_ticks)
        self.plc_timeout_s = float(plc_timeout_s)
        self.deterministic_timeout_s = float(deterministic_timeout_s)
        self.stall_ticks = int(stall_ticks)
        self.state_check_s = float(state_check_s)
        self.batch = int(feedback_batch)
        self.keepalive_s = float(keepalive_s)
        self.clock = clock
        self.fault = ""
        self.fault_kind = ""
        self.epoch = 0
        self.header: np.void | None = None
        self.next_state = 0           # the tick of the next feedback to publish
        self.next_write = 0           # the next tick to take from the queue and write
        self.heartbeat = 0
        self.lost_states = 0          # feedback overwritten before it was read (the bridge fell behind)
        self.starved_writes = 0       # ticks taken without their command (realtime margin, or the PLC ran on)
        self.rejected = 0             # commands refused before the queue (epoch, malformed: the node counts)
        self.path_refused = 0
        self.path_fault = ""
        self._uploads: list[tuple[int, bytes]] = []
        self._path_slot = 0
        self._hb_seen = (-1, 0.0)          # (PLC heartbeat, when it last changed)
        self._read_seen = (-1, -1)         # (PLC read tick, its cycle then)
        self._state_checked = 0.0
        self._seen_wall: OrderedDict[int, float] = OrderedDict()     # tick -> when its state was read
        self._published: OrderedDict[int, float] = OrderedDict()     # tick -> when its state was published
        self._arrival: dict[int, tuple[float, int]] = {}            # tick -> (arrival, round trip us)
        self._hb_at_start = -1
        self._written = 0.0                # when the last write went out

    # -- faults -------------------------------------------------------------------------------------
    def _latch(self, kind: str, message: str) -> None:
        if not self.fault:
            self.fault, self.fault_kind = message, kind

    @property
    def reading(self) -> bool:
        return not self.fault or self.fault_kind in READABLE_FAULTS

    # -- start --------------------------------------------------------------------------------------
    def start(self, epoch: int) -> None:
        """A new drive run: (re)connect, take the PLC's present tick and drives as the queue's start."""
        stale = bool(self.fault)            # after a fault the link is opened again (symbols, version)
        self.fault = self.fault_kind = ""
        self.epoch = int(epoch)
        try:
            if self.link.conn is None or stale:
                self.link.connect()
            header, _ = self.link.read(0, 0)
            tick = int(header["nCycle"])
            _, rows = self.link.read(tick, 1)
        except AdsLinkError as exc:
            self._latch(exc.kind, str(exc))
            raise
        fb = feedback_of(rows[0]) if int(rows[0]["nTick"]) == tick else None
        self.next_state = tick
        self.next_write = int(header["nReadTick"])
        self.core.reset(self.next_write, fb)            # the queue's first tick is the PLC's next
        self.header = header
        self._hb_at_start = int(header["nBridgeHeartbeat"])
        self._uploads.clear()
        now = self.clock()
        self._hb_seen = (int(header["nHeartbeat"]), now)
        self._read_seen = (int(header["nReadTick"]), int(header["nCycle"]))
        self._state_checked = now
        self._seen_wall.clear()
        self._published.clear()
        self._arrival.clear()
        self.heartbeat += 1
        self.link.write([], self.heartbeat, self.epoch)

    # -- the contract in -------------------------------------------------------------------------------
    def push(self, tick: int, cmd: DriveCommand, source_tick: int, now: float) -> str:
        """A command from the controller, received at ``now``."""
        result = self.core.push(tick, cmd)
        if result == QUEUED:
            sent = self._published.get(int(source_tick))
            rtt = int(max((now - sent) * 1e6, 0.0)) if sent is not None else 0
            self._arrival[int(tick)] = (now, rtt)
        return result

    def add_path(self, path: DrivePath) -> None:
        """Keep a drive path (the bridge's queue) and upload it to the PLC in pieces (its own stop)."""
        try:
            drive = self.core.add_path(path)
        except BridgeError as exc:
            self.path_refused += 1
            self.path_fault = str(exc)
            return
        if drive.num_samples > pl.PATH_MAX_SAMPLES:
            self.path_refused += 1
            self.path_fault = (f"drive path {path.path_id}: {drive.num_samples} samples, the PLC holds "
                               f"{pl.PATH_MAX_SAMPLES}: it stops per axis on that one")
            return
        lay, link, j = self.link.layout, self.link, self._path_slot
        self._path_slot = (j + 1) % pl.MAX_PATHS
        hsize = lay.path_header.itemsize
        hoff = link.symbol_offset("aPathHeader") + j * hsize
        header = np.zeros((), dtype=lay.path_header)
        self._uploads.append((hoff, header.tobytes()))                 # invalid while its arrays change
        for name, arr in (("aPathPosition", drive.position_counts), ("aPathStatic", drive.static_position_counts),
                          ("aPathVelocity", np.rint(drive.velocity_ff_counts_per_s))):
            data = np.ascontiguousarray(arr, dtype="<i4").tobytes()
            base = link.symbol_offset(name) + j * pl.PATH_MAX_SAMPLES * lay.m * 4
            for off in range(0, len(data), PATH_CHUNK_BYTES):
                self._uploads.append((base + off, data[off:off + PATH_CHUNK_BYTES]))
        header["nPathId"], header["nSamples"] = drive.path_id, drive.num_samples
        header["fStopTime"], header["nFadeTicks"], header["bValid"] = drive.stop_time_s, drive.correction_fade_ticks, 1
        self._uploads.append((hoff, header.tobytes()))

    @property
    def uploading(self) -> bool:
        return bool(self._uploads)

    def note_published(self, tick: int, now: float) -> None:
        self._published[int(tick)] = now
        while len(self._published) > _KEPT:
            self._published.popitem(last=False)

    # -- reading ----------------------------------------------------------------------------------------
    def poll(self, now: float | None = None) -> list[BridgeState]:
        """Read the PLC once (more if it has more states waiting); the new drive states in tick order."""
        now = self.clock() if now is None else now
        out: list[BridgeState] = []
        if not self.reading:
            return out
        for _ in range(pl.FEEDBACK_SLOTS // max(self.batch, 1) + 1):
            try:
                header, rows = self.link.read(self.next_state, self.batch)
            except AdsLinkError as exc:
                self._latch(exc.kind, str(exc))
                return out
            self.header = header
            newest = int(header["nCycle"])
            if newest - self.next_state >= pl.FEEDBACK_SLOTS:        # fell behind the feedback ring
                skip = newest - pl.FEEDBACK_SLOTS // 2
                self.lost_states += skip - self.next_state
                self.next_state = skip
                continue
            for row in rows:
                if int(row["nTick"]) != self.next_state:
                    break
                out.append(self._state(feedback_of(row), now))
                self.next_state += 1
            if self.next_state > newest or len(out) == 0:
                break
        self._judge(now)
        return out

    def _state(self, fb: Feedback, now: float) -> BridgeState:
        self._seen_wall[fb.tick] = now
        while len(self._seen_wall) > _KEPT:
            self._seen_wall.popitem(last=False)
        st, source = self.core.state(fb)
        q = self.core.queue
        c = q.counters
        applied = self._arrival.pop(fb.tick - 1, None)
        if len(self._arrival) > _KEPT:          # commands whose states never came (lost): forget them
            for k in [k for k in self._arrival if k < fb.tick]:
                del self._arrival[k]
        rtt = margin = 0
        if applied is not None:
            rtt = applied[1]
            start = self._seen_wall.get(fb.tick - 1)
            margin = int((start - applied[0]) * 1e6) if start is not None else 0
        ahead = max(self.next_write - (int(self.header["nReadTick"]) if self.header is not None else 0), 0)
        return BridgeState(st, source, rtt, margin, q.depth + ahead, c.starved + fb.plc_starved, c.late,
                           self.rejected + c.conflicts + c.too_early + c.ignored_in_stop)

    def _judge(self, now: float) -> None:
        """The PLC's heartbeat, its read tick, its fault, its ADS state."""
        h = self.header
        hb = int(h["nHeartbeat"])
        if hb != self._hb_seen[0]:
            self._hb_seen = (hb, now)
        waiting = self.mode == "deterministic" and self.next_write <= int(h["nReadTick"])
        if waiting:                       # deterministic: the PLC waits for our set-point, not stalled
            self._hb_seen = (hb, now)
        limit = self.deterministic_timeout_s if self.mode == "deterministic" else self.plc_timeout_s
        if now - self._hb_seen[1] > limit:
            state = self._ads_state()
            if state is not None and state != ADSSTATE_RUN:
                self._latch("plc_stop", f"PLC in {ADS_STATES.get(state, state)} (ADS state {state}) at tick "
                                        f"{int(h['nCycle'])}")
            elif state is not None:
                self._latch("plc_heartbeat", f"PLC heartbeat lost: cycle counter at tick {int(h['nCycle'])} for "
                                             f"{(now - self._hb_seen[1]) * 1e3:.0f} ms (ADS state RUN)")
        read, cycle = int(h["nReadTick"]), int(h["nCycle"])
        if read != self._read_seen[0]:
            self._read_seen = (read, cycle)
        elif cycle - self._read_seen[1] > self.stall_ticks and self.mode == "realtime":
            self._latch("ring_stalled", f"ring buffer stalled: the PLC took no set-point since tick {read} while it "
                                        f"ran {cycle - self._read_seen[1]} cycles")
        # a PLC fault counts once the PLC has seen this run (it clears an earlier run's at our first write)
        if int(h["nFaultCode"]) != pl.PLC_FAULT_NONE and int(h["nBridgeHeartbeat"]) != self._hb_at_start:
            text = bytes(h["sFault"]).split(b"\0", 1)[0].decode(errors="replace")
            self._latch("plc_fault", f"PLC fault {int(h['nFaultCode'])}: {text}")
        if now - self._state_checked >= self.state_check_s:
            self._state_checked = now
            state = self._ads_state()
            if state is not None and state != ADSSTATE_RUN:
                self._latch("plc_stop", f"PLC in {ADS_STATES.get(state, state)} (ADS state {state}) at tick "
                                        f"{int(h['nCycle'])}")

    def _ads_state(self) -> int | None:
        try:
            return self.link.ads_state()
        except AdsLinkError as exc:
            self._latch(exc.kind, str(exc))
            return None

    # -- writing --------------------------------------------------------------------------------------
    def pump(self, now: float | None = None) -> int:
        """Take and write what can be written (module docstring); the ticks written."""
        if self.fault or self.header is None:
            return 0
        now = self.clock() if now is None else now
        q = self.core.queue
        plc_read = int(self.header["nReadTick"])
        limit = plc_read + pl.RING_SLOTS - 1            # never over a slot the PLC has not taken
        if self.next_write < plc_read:                   # the PLC ran on without our set-points
            gap = plc_read - self.next_write
            self.starved_writes += gap
            for _ in range(gap):
                try:
                    self.core.take(self.next_write)
                except BridgeError:
                    pass
                self.next_write += 1
        setpoints = []
        try:
            while self.next_write < limit and q.has(self.next_write):
                setpoints.append(self.core.take(self.next_write))
                self.next_write += 1
            if self.mode == "realtime":
                while self.next_write <= plc_read + self.lead_ticks and self.next_write < limit:
                    setpoints.append(self.core.take(self.next_write))
                    self.starved_writes += 1
                    self.next_write += 1
        except BridgeError as exc:
            self._latch("setpoint", str(exc))
            return 0
        if q.lead_ticks() >= 0 and q.tick + q.lead_ticks() >= limit:
            self._latch("ring_overrun", f"ring buffer overrun: the PLC has taken no set-point since tick {plc_read} "
                                        f"and its {pl.RING_SLOTS} slots are full (commands queued to tick "
                                        f"{q.tick + q.lead_ticks()})")
            return 0
        if (not setpoints and self.mode == "deterministic" and not self._uploads
                and now - self._written < self.keepalive_s):
            return 0
        extra = []
        if self._uploads:
            extra.append(self._uploads.pop(0))
        self.heartbeat += 1
        try:
            self.link.write(setpoints, self.heartbeat, self.epoch, extra)
        except AdsLinkError as exc:
            self._latch(exc.kind, str(exc))
            return 0
        self._written = now
        return len(setpoints)

    def summary(self) -> str:
        c = self.core.queue.counters
        return (f"next_state={self.next_state} next_write={self.next_write} starved_ticks={c.starved} "
                f"starved_writes={self.starved_writes} late_commands={c.late} lost_states={self.lost_states} "
                f"path_stops={c.path_stops} axis_stops={c.axis_stops} paths_refused={self.path_refused} "
                f"reads={self.link.reads} writes={self.link.writes}" + (f" fault={self.fault!r}" if self.fault else ""))
