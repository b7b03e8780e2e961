"""The drive pair's wire form (corhda_ros/drive_wire.py), the one conversion of the 1 kHz pair,
against rclpy's own serializer: every field both ways, for several cable counts and frame_ids, the
field lists against the generated classes, the clipping to the field types, and malformed samples
refused by name. No DDS participant."""

from __future__ import annotations

import numpy as np
import pytest
from corhda_msgs.msg import DriveCommand, DriveState
from rclpy.serialization import deserialize_message, serialize_message

from corhda_drive import drive_io
from corhda_ros import drive_wire as dw
from corhda_ros.msg_conv import MessageError

MSG_TYPE = {np.dtype(np.uint64): "uint64", np.dtype(np.int64): "int64", np.dtype(np.uint32): "uint32",
            np.dtype(np.int32): "int32", np.dtype(np.uint16): "uint16", np.dtype(np.uint8): "uint8",
            np.dtype(np.bool_): "boolean", np.dtype(np.float64): "double"}
FRAMES = ["", "a", "abc", "abcd", "drive_frame_0123"]


@pytest.mark.parametrize("cls,fields", [(DriveState, dw.DRIVE_STATE_FIELDS), (DriveCommand, dw.DRIVE_COMMAND_FIELDS)])
def test_the_field_lists_are_the_messages(cls, fields):
    expected = dict(cls.get_fields_and_field_types())
    assert expected.pop("header") == "std_msgs/Header"
    ours = {name: (f"sequence<{MSG_TYPE[np.dtype(dt)]}>" if seq else MSG_TYPE[np.dtype(dt)])
            for name, dt, seq in fields}
    assert list(ours) == list(expected) and ours == expected


class _State:
    def __init__(self, rng, m: int) -> None:
        self.tick = int(rng.integers(0, 2**40))
        self.position_counts = rng.integers(-2**40, 2**40, m)
        self.following_error_counts = rng.integers(-2**33, 2**33, m)      # some beyond int32: clipped
        self.torque_nm = rng.normal(0, 3, m)
        self.velocity_counts_per_s = rng.normal(0, 1e5, m)
        self.status_word = rng.integers(0, 2**17, m)                     # some beyond uint16: masked


def _queue_figures(rng) -> dict:
    return dict(epoch=int(rng.integers(0, 2**63)), late_commands=int(rng.integers(0, 2**33)),
                command_source=int(rng.integers(0, 6)), command_round_trip_us=int(rng.integers(-5, 2**33)),
                command_margin_us=int(rng.integers(-2**32, 2**32)), queue_depth=int(rng.integers(-3, 2**17)),
                starved_ticks=int(rng.integers(0, 2**33)), rejected_commands=int(rng.integers(0, 2**33)))


def _clip(v: int, lo: int, hi: int) -> int:
    return min(max(int(v), lo), hi)


@pytest.mark.parametrize("m", [1, 3, 8, 12])
@pytest.mark.parametrize("frame", FRAMES)
def test_a_written_drive_state_deserializes_to_its_fields_clipped_to_their_types(m, frame):
    rng = np.random.default_rng(m * 31 + len(frame))
    w = dw.DriveStateWriter(m, frame)
    for _ in range(5):
        st, q = _State(rng, m), _queue_figures(rng)
        sec, ns = int(rng.integers(0, 2**31)), int(rng.integers(0, 10**9))
        w.fill(st, **q)
        w.set_stamp(sec, ns)
        data = w.payload()
        got = deserialize_message(data, DriveState)
        assert (got.header.stamp.sec, got.header.stamp.nanosec, got.header.frame_id) == (sec, ns, frame)
        assert (got.epoch, got.tick, got.num_cables, got.command_source) == (q["epoch"], st.tick, m,
                                                                               q["command_source"])
        np.testing.assert_array_equal(got.position_counts, st.position_counts)
        np.testing.assert_array_equal(got.following_error_counts, np.clip(st.following_error_counts,
                                                                          -2**31, 2**31 - 1))
        np.testing.assert_array_equal(got.torque_nm, st.torque_nm)
        np.testing.assert_array_equal(got.velocity_counts_per_s, st.velocity_counts_per_s)
        np.testing.assert_array_equal(got.status_word, st.status_word & 0xFFFF)
        assert got.command_round_trip_us == _clip(q["command_round_trip_us"], 0, 2**32 - 1)
        assert got.command_margin_us == _clip(q["command_margin_us"], -2**31, 2**31 - 1)
        assert got.queue_depth == _clip(q["queue_depth"], 0, 2**16 - 1)
        for f in ("starved_ticks", "late_commands", "rejected_commands"):
            assert getattr(got, f) == _clip(q[f], 0, 2**32 - 1), f
        assert len(data) == len(serialize_message(got)) and dw.stamp_of(data) == (sec, ns)
        assert np.array_equal(w.status_word, got.status_word) and w.starved_ticks == got.starved_ticks


def _typed_state(rng, m: int, frame: str = "") -> DriveState:
    """A DriveState built by rclpy's own message class, every field in its type's range."""
    msg = DriveState()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(rng.integers(0, 2**31)), int(rng.integers(0, 10**9))
    msg.epoch, msg.tick, msg.num_cables = int(rng.integers(0, 2**63)), int(rng.integers(0, 2**40)), m
    msg.position_counts = rng.integers(-2**40, 2**40, m).tolist()
    msg.following_error_counts = rng.integers(-2**31, 2**31, m).tolist()
    msg.torque_nm, msg.velocity_counts_per_s = rng.normal(0, 3, m).tolist(), rng.normal(0, 1e5, m).tolist()
    msg.status_word = rng.integers(0, 2**16, m).tolist()
    msg.command_source, msg.queue_depth = int(rng.integers(0, 6)), int(rng.integers(0, 2**16))
    msg.command_round_trip_us, msg.command_margin_us = int(rng.integers(0, 2**32)), int(rng.integers(-2**31, 2**31))
    msg.starved_ticks, msg.late_commands = int(rng.integers(0, 2**32)), int(rng.integers(0, 2**32))
    msg.rejected_commands = int(rng.integers(0, 2**32))
    return msg


@pytest.mark.parametrize("m", [1, 8, 12])
@pytest.mark.parametrize("frame", FRAMES)
def test_a_read_drive_state_has_every_field_of_the_sample(m, frame):
    rng = np.random.default_rng(m + 7 * len(frame))
    reader = dw.DriveStateReader(m)
    for _ in range(5):
        typed = _typed_state(rng, m, frame)
        cells = rng.normal(100, 5, m)
        ours, scalars = reader.state(serialize_message(typed), load_cells_n=cells)
        assert (ours.tick, ours.late_commands) == (typed.tick, typed.late_commands)
        for f, dt in (("position_counts", np.int64), ("following_error_counts", np.int64), ("torque_nm", np.float64),
                      ("velocity_counts_per_s", np.float64), ("status_word", np.uint16)):
            a = getattr(ours, f)
            assert a.dtype == dt and np.array_equal(a, np.asarray(getattr(typed, f))), f
            assert a.flags.writeable
        assert ours.load_cells_n is cells
        for f in ("epoch", "queue_depth", "command_source", "command_margin_us", "starved_ticks"):
            assert scalars[f] == getattr(typed, f), f


@pytest.mark.parametrize("m", [1, 8, 12])
@pytest.mark.parametrize("frame", FRAMES)
def test_a_drive_command_both_ways(m, frame):
    rng = np.random.default_rng(100 + m + len(frame))
    w, reader = dw.DriveCommandWriter(m, frame), dw.DriveCommandReader(m)
    for _ in range(5):
        tick = int(rng.integers(0, 2**40))
        enable, pos, ff = bool(rng.integers(0, 2)), rng.normal(0, 1e6, m), rng.normal(0, 1e4, m)
        path_id = int(rng.integers(1, 2**31))
        kw = dict(epoch=int(rng.integers(0, 2**63)), source_tick=tick - 10, path_id=path_id,
                  path_sample=float(rng.normal()), path_rate=float(rng.random()), next_path_id=path_id + 1)
        w.fill(tick, enable, pos, ff, **kw)
        w.set_stamp(12, 34)
        data = w.payload()
        got = deserialize_message(data, DriveCommand)
        assert (got.header.stamp.sec, got.header.stamp.nanosec, got.header.frame_id) == (12, 34, frame)
        assert (got.tick, got.enable, got.num_cables) == (tick, enable, m)
        for f in ("epoch", "source_tick", "path_id", "path_sample", "path_rate", "next_path_id"):
            assert getattr(got, f) == kw[f], f
        np.testing.assert_array_equal(got.position_counts, np.rint(pos).astype(np.int64))
        np.testing.assert_array_equal(got.velocity_ff_counts_per_s, ff)
        assert len(data) == len(serialize_message(got))
        # and back: what the drive side takes is DriveCommand.make of the sample's fields
        ours, scalars = reader.command(serialize_message(got))
        ref = drive_io.DriveCommand.make(np.rint(pos).astype(np.int64), ff, enable, m=m, tick=tick,
                                         path_id=path_id, path_sample=kw["path_sample"],
                                         path_rate=kw["path_rate"], next_path_id=path_id + 1)
        for f in ref.__dataclass_fields__:
            a, b = np.asarray(getattr(ours, f)), np.asarray(getattr(ref, f))
            assert a.dtype == b.dtype and np.array_equal(a, b), f
        assert (scalars["epoch"], scalars["tick"], scalars["source_tick"]) == (kw["epoch"], tick, tick - 10)


def _state_bytes(m: int = 8, **fields) -> bytes:
    msg = _typed_state(np.random.default_rng(0), m)
    for k, v in fields.items():
        setattr(msg, k, v)
    return serialize_message(msg)


@pytest.mark.parametrize("data,match", [
    (b"", "not a little-endian CDR sample"),
    (b"\x00\x00\x00\x00" + bytes(40), "not a little-endian CDR sample"),
    (_state_bytes(7), "num_cables = 7, this robot has 8"),
    (_state_bytes()[:120], "bytes, a sample of 8 cables has"),
    (_state_bytes()[:30], "30 bytes, a sample of 8 cables has"),
    (_state_bytes(torque_nm=[float("nan")] + [0.0] * 7), "torque_nm: contains non-finite values"),
    (_state_bytes(status_word=[1, 2, 3]), "status_word: 3 values, expected 8"),
])
def test_a_malformed_drive_state_is_refused_by_name(data, match):
    with pytest.raises(MessageError, match=match):
        dw.DriveStateReader(8).state(data)


def test_a_command_the_drive_rules_refuse_raises_their_error():
    typed = DriveCommand(tick=5, enable=True, num_cables=8, position_counts=[0] * 8,
                         velocity_ff_counts_per_s=[float("inf")] * 8)
    with pytest.raises(drive_io.DriveCommandError, match="velocity_ff_counts_per_s: not finite"):
        dw.DriveCommandReader(8).command(serialize_message(typed))
