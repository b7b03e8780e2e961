"""The 1 kHz drive pair on the wire: DriveState and DriveCommand packed into and parsed from their
serialized form (CDR, little endian: what rmw_fastrtps writes and a raw subscription hands over),
with numpy and ``struct``, without a message object in between.

A typed rclpy subscription builds a Python message object per sample and a typed publish converts
one back (each field through its Python setter); at 1 kHz in both loop processes that was a large
part of their CPU per tick (docs/realtime.md, "The per-tick budget"). The nodes use raw
subscriptions and publish bytes instead; every other reader (the recorder, ``ros2 topic echo``, a
servo bridge) sees the same bytes as before. The field lists below are the .msg files' (checked
against the generated classes by the tests, as is every byte against rclpy's own serializer).

No rclpy import: the nodes, the tests and the bag tools share it.
"""

from __future__ import annotations

import struct

import numpy as np

from corhda_drive import drive_io

from .msg_conv import MessageError

#: CDR little endian, no options (the first four bytes of every serialized sample)
ENCAPSULATION = b"\x00\x01\x00\x00"
_HEAD = 4                      # the encapsulation header; CDR alignment counts from after it

# (name, dtype, per cable) in .msg order after the header
DRIVE_STATE_FIELDS: tuple[tuple[str, type, bool], ...] = (
    ("epoch", np.uint64, False), ("tick", np.uint64, False), ("num_cables", np.uint8, False),
    ("position_counts", np.int64, True), ("following_error_counts", np.int32, True),
    ("torque_nm", np.float64, True), ("velocity_counts_per_s", np.float64, True),
    ("status_word", np.uint16, True), ("command_source", np.uint8, False),
    ("command_round_trip_us", np.uint32, False), ("command_margin_us", np.int32, False),
    ("queue_depth", np.uint16, False), ("starved_ticks", np.uint32, False),
    ("late_commands", np.uint32, False), ("rejected_commands", np.uint32, False))
DRIVE_COMMAND_FIELDS: tuple[tuple[str, type, bool], ...] = (
    ("epoch", np.uint64, False), ("tick", np.uint64, False), ("source_tick", np.uint64, False),
    ("enable", np.bool_, False), ("num_cables", np.uint8, False),
    ("position_counts", np.int64, True), ("velocity_ff_counts_per_s", np.float64, True),
    ("path_id", np.uint32, False), ("path_sample", np.float64, False), ("path_rate", np.float64, False),
    ("next_path_id", np.uint32, False))

_STRUCT_CODE = {np.dtype(np.uint64): "Q", np.dtype(np.int64): "q", np.dtype(np.uint32): "I",
                np.dtype(np.int32): "i", np.dtype(np.uint16): "H", np.dtype(np.uint8): "B",
                np.dtype(np.bool_): "?", np.dtype(np.float64): "d"}


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


class WireLayout:
    """Where each field of one message type sits, for ``m`` cables and a frame_id of ``frame_len``
    bytes: offsets in the serialized sample (encapsulation header included), and ``size``."""

    def __init__(self, fields: tuple[tuple[str, type, bool], ...], m: int, frame_len: int) -> None:
        self.m, self.frame_len = int(m), int(frame_len)
        off = 12 + self.frame_len + 1          # stamp (sec, nanosec), string length, chars, NUL
        self.scalars: dict[str, tuple[int, str]] = {}
        self.arrays: dict[str, tuple[int, np.dtype]] = {}
        self.lengths: dict[str, int] = {}      # where each sequence's element count sits
        for name, dtype, per_cable in fields:
            dt = np.dtype(dtype)
            if per_cable:
                off = _align(off, 4)
                self.lengths[name] = _HEAD + off
                off = _align(off + 4, dt.itemsize)
                self.arrays[name] = (_HEAD + off, dt.newbyteorder("<"))
                off += dt.itemsize * self.m
            else:
                off = _align(off, dt.itemsize)
                self.scalars[name] = (_HEAD + off, "<" + _STRUCT_CODE[dt])
                off += dt.itemsize
        self.size = _HEAD + off
        self.array_bytes = {name: (at, dt, dt.itemsize * self.m) for name, (at, dt) in self.arrays.items()}
        # every scalar and sequence length in one unpack: "<" packs without alignment, so the gaps are pad bytes
        items = sorted([(at, code[1:], name) for name, (at, code) in self.scalars.items()]
                       + [(at, "I", f"#{name}") for name, at in self.lengths.items()])
        fmt, pos = "<", 0
        for at, code, _ in items:
            fmt += f"{at - pos}x{code}" if at > pos else code
            pos = at + struct.calcsize("<" + code)
        self.unpack = struct.Struct(fmt).unpack_from
        self.unpacked_names = tuple(name for *_, name in items)


class WireWriter:
    """One preallocated sample of a message type: set the fields, then :meth:`payload` for
    ``publisher.publish`` (bytes are published as they are). The header's frame_id is fixed."""

    def __init__(self, fields: tuple[tuple[str, type, bool], ...], m: int, frame_id: str = "") -> None:
        frame = frame_id.encode()
        self.layout = lay = WireLayout(fields, m, len(frame))
        self.buf = bytearray(lay.size)
        self.buf[:_HEAD] = ENCAPSULATION
        struct.pack_into("<I", self.buf, _HEAD + 8, len(frame) + 1)
        self.buf[_HEAD + 12:_HEAD + 12 + len(frame)] = frame
        for at in lay.lengths.values():
            struct.pack_into("<I", self.buf, at, lay.m)
        self.views = {name: np.ndarray((lay.m,), dtype=dt, buffer=self.buf, offset=at)
                      for name, (at, dt) in lay.arrays.items()}
        self._scalars = lay.scalars
        if "num_cables" in lay.scalars:
            self.set("num_cables", lay.m)

    def set_stamp(self, sec: int, nanosec: int) -> None:
        struct.pack_into("<iI", self.buf, _HEAD, int(sec), int(nanosec))

    def set(self, name: str, value) -> None:
        at, code = self._scalars[name]
        struct.pack_into(code, self.buf, at, value)

    def payload(self) -> bytes:
        return bytes(self.buf)

    def __getattr__(self, name: str):
        """A field as last filled, by its message name (arrays: views of the sample)."""
        views = self.__dict__.get("views", {})
        if name in views:
            return views[name]
        scalars = self.__dict__.get("_scalars", {})
        if name in scalars:
            at, code = scalars[name]
            return struct.unpack_from(code, self.buf, at)[0]
        raise AttributeError(name)


class DriveStateWriter(WireWriter):
    """The drive side's DriveState: the plant's or a bridge's arrays (FE clipped to int32, the status
    word to 16 bits) and the drive-side queue figures, each clipped to its field type."""

    def __init__(self, m: int, frame_id: str = "") -> None:
        super().__init__(DRIVE_STATE_FIELDS, m, frame_id)
        v = self.views
        self._pos, self._fe, self._tq = v["position_counts"], v["following_error_counts"], v["torque_nm"]
        self._vel, self._sw = v["velocity_counts_per_s"], v["status_word"]
        lay = self.layout
        self._at_ids = lay.scalars["epoch"][0]          # epoch, tick: consecutive uint64
        self._at_src = lay.scalars["command_source"][0]
        self._at_rtt = lay.scalars["command_round_trip_us"][0]   # rtt, margin, depth (+ pad), starved, late, rejected
        self._at_starved = lay.scalars["starved_ticks"][0]

    def fill(self, state: object, *, epoch: int = 0, late_commands: int = 0, command_source: int = 0,
             command_round_trip_us: int = 0, command_margin_us: int = 0, queue_depth: int = 0,
             starved_ticks: int = 0, rejected_commands: int = 0) -> None:
        buf = self.buf
        struct.pack_into("<QQ", buf, self._at_ids, int(epoch), int(state.tick))
        self._pos[:] = state.position_counts
        np.clip(state.following_error_counts, -2**31, 2**31 - 1, out=self._fe, casting="unsafe")
        self._tq[:] = state.torque_nm
        self._vel[:] = state.velocity_counts_per_s
        np.bitwise_and(state.status_word, 0xFFFF, out=self._sw, casting="unsafe")
        struct.pack_into("<B", buf, self._at_src, int(command_source))
        struct.pack_into("<IiH", buf, self._at_rtt, min(max(int(command_round_trip_us), 0), 2**32 - 1),
                         min(max(int(command_margin_us), -2**31), 2**31 - 1), min(max(int(queue_depth), 0), 2**16 - 1))
        struct.pack_into("<III", buf, self._at_starved, min(int(starved_ticks), 2**32 - 1),
                         min(int(late_commands), 2**32 - 1), min(int(rejected_commands), 2**32 - 1))


class DriveCommandWriter(WireWriter):
    """The controller's DriveCommand for drive cycle ``tick``; positions rounded to integer counts."""

    def __init__(self, m: int, frame_id: str = "") -> None:
        super().__init__(DRIVE_COMMAND_FIELDS, m, frame_id)
        lay = self.layout
        self._pos, self._ff = self.views["position_counts"], self.views["velocity_ff_counts_per_s"]
        self._at_ids = lay.scalars["epoch"][0]          # epoch, tick, source_tick, enable
        self._at_path = lay.scalars["path_id"][0]       # path_id (+ pad), path_sample, path_rate, next_path_id

    def fill(self, tick: int, enable: bool, position_counts: np.ndarray, velocity_ff_counts_per_s: np.ndarray, *,
             epoch: int = 0, source_tick: int | None = None, path_id: int = 0, path_sample: float = 0.0,
             path_rate: float = 0.0, next_path_id: int = 0) -> None:
        buf = self.buf
        struct.pack_into("<QQQ?", buf, self._at_ids, int(epoch), int(tick),
                         int(tick if source_tick is None else source_tick), bool(enable))
        np.rint(position_counts, out=self._pos, casting="unsafe")
        self._ff[:] = velocity_ff_counts_per_s
        struct.pack_into("<I4xddI", buf, self._at_path, int(path_id), float(path_sample), float(path_rate),
                         int(next_path_id))


class WireReader:
    """Parse serialized samples of one message type (any frame_id, the robot's cable count):
    :meth:`parse` gives the scalars and the per-cable arrays (copies) or raises MessageError."""

    def __init__(self, fields: tuple[tuple[str, type, bool], ...], m: int) -> None:
        self.fields, self.m = fields, int(m)
        self._layouts: dict[int, WireLayout] = {}

    def layout(self, data: bytes) -> WireLayout:
        if len(data) < _HEAD + 12 or data[:2] != ENCAPSULATION[:2]:
            raise MessageError(f"not a little-endian CDR sample ({len(data)} bytes)")
        (frame_len,) = struct.unpack_from("<I", data, _HEAD + 8)
        if frame_len < 1 or frame_len > len(data):
            raise MessageError(f"header.frame_id: length {frame_len} does not fit the sample")
        lay = self._layouts.get(frame_len - 1)
        if lay is None:
            if len(self._layouts) > 16:
                self._layouts.clear()
            lay = self._layouts[frame_len - 1] = WireLayout(self.fields, self.m, frame_len - 1)
        return lay

    def parse(self, data: bytes) -> tuple[dict[str, object], dict[str, np.ndarray]]:
        lay = self.layout(data)
        if len(data) < lay.size:
            at, code = lay.scalars["num_cables"]
            if len(data) > at and struct.unpack_from(code, data, at)[0] != self.m:
                raise MessageError(f"num_cables = {struct.unpack_from(code, data, at)[0]}, this robot has {self.m}")
            for name, at in lay.lengths.items():    # a shorter sequence than the robot has cables: say so
                if at + 4 <= len(data) and struct.unpack_from("<I", data, at)[0] != self.m:
                    raise MessageError(f"{name}: {struct.unpack_from('<I', data, at)[0]} values, expected {self.m}")
            raise MessageError(f"{len(data)} bytes, a sample of {self.m} cables has {lay.size}")
        scalars = dict(zip(lay.unpacked_names, lay.unpack(data), strict=True))
        self._check_counts(scalars)
        raw = np.frombuffer(data, dtype=np.uint8, count=lay.size).copy()       # one copy: writable arrays
        arrays = {name: raw[at:at + nbytes].view(dt) for name, (at, dt, nbytes) in lay.array_bytes.items()}
        return scalars, arrays

    def tick_of(self, data: bytes) -> int | None:
        """The tick a sample carries, where it can be read (for naming a refused one); else None."""
        try:
            at, code = self.layout(data).scalars["tick"]
            return struct.unpack_from(code, data, at)[0]
        except (MessageError, struct.error):
            return None

    def _check_counts(self, scalars: dict) -> None:
        if scalars["num_cables"] != self.m:
            raise MessageError(f"num_cables = {scalars['num_cables']}, this robot has {self.m}")
        for name, n in scalars.items():
            if name.startswith("#") and n != self.m:
                raise MessageError(f"{name[1:]}: {n} values, expected {self.m}")


def stamp_of(data: bytes) -> tuple[int, int]:
    """(sec, nanosec) of a serialized sample's header."""
    return struct.unpack_from("<iI", data, _HEAD)


class DriveStateReader(WireReader):
    def __init__(self, m: int) -> None:
        super().__init__(DRIVE_STATE_FIELDS, m)

    def state(self, data: bytes, load_cells_n: np.ndarray | None = None) -> tuple[drive_io.DriveState, dict]:
        """The drive state of a serialized DriveState (the cable count and every sequence's length
        checked, non-finite values refused: MessageError) and its scalars (epoch, the queue figures)."""
        s, a = self.parse(data)
        torque, velocity = a["torque_nm"], a["velocity_counts_per_s"]
        if not (np.isfinite(torque).all() and np.isfinite(velocity).all()):
            raise MessageError(f"{'torque_nm' if not np.isfinite(torque).all() else 'velocity_counts_per_s'}: "
                               "contains non-finite values")
        return drive_io.DriveState(
            tick=s["tick"], position_counts=a["position_counts"],
            following_error_counts=a["following_error_counts"].astype(np.int64), torque_nm=torque,
            velocity_counts_per_s=velocity, status_word=a["status_word"], load_cells_n=load_cells_n,
            late_commands=s["late_commands"]), s


class DriveCommandReader(WireReader):
    def __init__(self, m: int) -> None:
        super().__init__(DRIVE_COMMAND_FIELDS, m)

    def command(self, data: bytes) -> tuple[drive_io.DriveCommand, dict]:
        """The command of a serialized DriveCommand, checked by the drive's own rules
        (:meth:`drive_io.DriveCommand.make`: integer counts, finite feed-forward, path fields), and its
        scalars (epoch, tick, source_tick)."""
        s, a = self.parse(data)
        return drive_io.DriveCommand.make(
            a["position_counts"], a["velocity_ff_counts_per_s"], s["enable"], m=self.m, tick=s["tick"],
            path_id=s["path_id"], path_sample=s["path_sample"], path_rate=s["path_rate"],
            next_path_id=s["next_path_id"]), s
