"""The drive pair's wire form (corhda_ros/drive_wire.py) against rclpy's own serializer: every field
both ways, for several cable counts and frame_ids, the field lists against the generated classes,
the clipping of the typed fill, and malformed samples refused by name. No DDS participant."""

from __future__ import annotations

import numpy as np
import pytest
from corhda_msgs.msg import DriveCommand, DriveState
from rclpy.serialization import deserialize_message, serialize_message

from corhda_drive import drive_io
from corhda_ros import drive_wire as dw
from corhda_ros.msg_conv import (
    MessageError,
    drive_command_from_msg,
    drive_state_from_msg,
    fill_drive_command_msg,
    fill_drive_state_msg,
)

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


def _assert_same(a, b, cls) -> None:
    for name in cls.get_fields_and_field_types():
        if name != "header":
            assert np.array_equal(np.asarray(getattr(a, name)), np.asarray(getattr(b, name))), name
    assert (a.header.stamp.sec, a.header.stamp.nanosec, a.header.frame_id) == \
        (b.header.stamp.sec, b.header.stamp.nanosec, b.header.frame_id)


@pytest.mark.parametrize("m", [1, 3, 8, 12])
@pytest.mark.parametrize("frame", FRAMES)
def test_a_written_drive_state_is_the_typed_fill_serialized(m, frame):
    rng = np.random.default_rng(m * 31 + len(frame))
    w = dw.DriveStateWriter(m, frame)
    for _ in range(5):
        st, q = _State(rng, m), _queue_figures(rng)
        sec, ns = int(rng.integers(0, 2**31)), int(rng.integers(0, 10**9))
        w.fill(st, **q)
        w.set_stamp(sec, ns)
        data = w.payload()
        typed = fill_drive_state_msg(DriveState(), st, **q)
        typed.header.stamp.sec, typed.header.stamp.nanosec, typed.header.frame_id = sec, ns, frame
        ref = serialize_message(typed)
        assert len(data) == len(ref) and data[:4] == ref[:4]
        _assert_same(deserialize_message(data, DriveState), typed, DriveState)
        assert dw.stamp_of(data) == (sec, ns)


@pytest.mark.parametrize("m", [1, 8, 12])
@pytest.mark.parametrize("frame", FRAMES)
def test_a_read_drive_state_is_drive_state_from_msg(m, frame):
    rng = np.random.default_rng(m + 7 * len(frame))
    reader = dw.DriveStateReader(m)
    for _ in range(5):
        typed = fill_drive_state_msg(DriveState(), _State(rng, m), **_queue_figures(rng))
        typed.header.frame_id = frame
        cells = rng.normal(100, 5, m)
        ours, scalars = reader.state(serialize_message(typed), load_cells_n=cells)
        ref = drive_state_from_msg(typed, m, load_cells_n=cells)
        for f in ("tick", "late_commands"):
            assert getattr(ours, f) == getattr(ref, f)
        for f in ("position_counts", "following_error_counts", "torque_nm", "velocity_counts_per_s", "status_word"):
            a, b = getattr(ours, f), getattr(ref, f)
            assert a.dtype == b.dtype and np.array_equal(a, b), f
        assert ours.load_cells_n is cells
        assert scalars["epoch"] == typed.epoch and scalars["queue_depth"] == typed.queue_depth


@pytest.mark.parametrize("m", [1, 8, 12])
@pytest.mark.parametrize("frame", FRAMES)
def test_a_drive_command_both_ways(m, frame):
    rng = np.random.default_rng(100 + m + len(frame))
    w, reader = dw.DriveCommandWriter(m, frame), dw.DriveCommandReader(m)
    for _ in range(5):
        tick = int(rng.integers(0, 2**40))
        args = (tick, bool(rng.integers(0, 2)), rng.normal(0, 1e6, m), rng.normal(0, 1e4, m))
        kw = dict(epoch=int(rng.integers(0, 2**63)), source_tick=tick - 10, path_id=int(rng.integers(0, 2**32)),
                  path_sample=float(rng.normal()), path_rate=float(rng.random()),
                  next_path_id=int(rng.integers(0, 2**32)))
        w.fill(*args, **kw)
        w.set_stamp(12, 34)
        typed = fill_drive_command_msg(DriveCommand(), *args, **kw)
        typed.header.stamp.sec, typed.header.stamp.nanosec, typed.header.frame_id = 12, 34, frame
        data = w.payload()
        assert len(data) == len(serialize_message(typed))
        _assert_same(deserialize_message(data, DriveCommand), typed, DriveCommand)
        ours, scalars = reader.command(serialize_message(typed))
        ref = drive_command_from_msg(typed, m)
        for f in ref.__dataclass_fields__:
            a, b = np.asarray(getattr(ours, f)), np.asarray(getattr(ref, f))
            assert a.dtype == b.dtype and np.array_equal(a, b), f
        assert (scalars["epoch"], scalars["tick"], scalars["source_tick"]) == (kw["epoch"], tick, tick - 10)


def _state_bytes(m: int = 8, **fields) -> bytes:
    msg = fill_drive_state_msg(DriveState(), _State(np.random.default_rng(0), m))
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
    typed = fill_drive_command_msg(DriveCommand(), 5, True, np.zeros(8), np.full(8, np.inf))
    with pytest.raises(drive_io.DriveCommandError):
        dw.DriveCommandReader(8).command(serialize_message(typed))
