"""Bags on disk without DDS: rosbags-compatible layout, custom types, clear errors on bad bags."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from corhda_bag import bag as cb
from corhda_bag import cli, msg_types
from corhda_bag.testing import bag_drive_state
from corhda_ros import ros_contract as rc

MSG_TYPES = ("ControllerStatus", "DriveCommand", "DriveState", "ForcePlanChunk", "GroundTruth", "LoadCells",
             "PlanStatus", "TrajectoryChunk")


@contextlib.contextmanager
def utc():
    """Local time = UTC (rosbag2 prints local time)."""
    old = os.environ.get("TZ")
    os.environ["TZ"] = "UTC"
    time.tzset()
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("TZ", None)
        else:
            os.environ["TZ"] = old
        time.tzset()


def _corhda_bag(argv: list[str]) -> int:
    """`corhda bag ARGV...` as corhda_bag.cli registers it (the corhda CLI's wiring: corhda_tools' tests)."""
    parser = argparse.ArgumentParser(prog="corhda")
    cli.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["bag", *argv])
    return int(args.handler(args) or 0)


def _drive_states(n: int, store):
    rng = np.random.default_rng(5)
    return [bag_drive_state(store, k, stamp_ns=1_000_000_000 + k * 1000, rng=rng, epoch=3, late_commands=k)
            for k in range(n)]


def _write(path: Path, storage: StoragePlugin, n: int = 200) -> list:
    store = cb.typestore()
    msgs = _drive_states(n, store)
    with Writer(path, version=9, storage_plugin=storage) as w:
        c = w.add_connection(rc.DRIVE_STATE.name, rc.DRIVE_STATE.type_name, typestore=store)
        for k, m in enumerate(msgs):
            w.write(c, 1_000_000_000 + k * 1_000_000, store.serialize_cdr(m, rc.DRIVE_STATE.type_name))
    return msgs


@pytest.mark.parametrize("name", MSG_TYPES)
def test_registered_types_hash_like_rosidl(name):
    """The typestore's RIHS01 of every corhda_msgs type equals rosidl's generated type hash."""
    share = msg_types._package_msg_dir("corhda_msgs")
    assert share is not None
    ref = share / f"{name}.json"
    if not ref.is_file():
        pytest.skip(f"{ref} not generated (workspace not built)")
    want = json.loads(ref.read_text())["type_hashes"][0]["hash_string"]
    assert cb.typestore().hash_rihs01(f"corhda_msgs/msg/{name}") == want


@pytest.mark.parametrize("storage,name", [(StoragePlugin.MCAP, "mcap"), (StoragePlugin.SQLITE3, "sqlite3")])
def test_read_back_and_info(tmp_path, storage, name):
    msgs = _write(tmp_path / "b", storage, 50)
    bi = cb.info(tmp_path / "b")
    assert (bi.storage, bi.version, bi.message_count) == (name, 9, 50)
    assert [(t.name, t.msgtype, t.count) for t in bi.topics] == [(rc.DRIVE_STATE.name, rc.DRIVE_STATE.type_name, 50)]
    assert bi.duration_s == pytest.approx(0.049, abs=1e-6)
    got = list(cb.read_messages(tmp_path / "b"))
    assert [ts for _, ts, _ in got] == [1_000_000_000 + k * 1_000_000 for k in range(50)]
    for (_, _, m), ref in zip(got, msgs, strict=True):
        assert m.tick == ref.tick and m.late_commands == ref.late_commands
        np.testing.assert_array_equal(m.position_counts, ref.position_counts)
        np.testing.assert_array_equal(m.torque_nm, ref.torque_nm)
    size = sum(f.stat().st_size for f in (tmp_path / "b").iterdir())
    # rosbag2's layout (rosbag2_py/format_bag_metadata.cpp), in UTC; start 1.000000000 s, last 1.049 s
    want = f"""
Files:             b.{'mcap' if name == 'mcap' else 'db3'}
Bag size:          {size / 1024:.1f} KiB
Storage id:        {name}
ROS Distro:        rosbags
Duration:          0.049000000s
Start:             Jan  1 1970 00:00:01.000000000 (1.000000000)
End:               Jan  1 1970 00:00:01.049000000 (1.049000000)
Messages:          50
Topic information: Topic: {rc.DRIVE_STATE.name} | Type: {rc.DRIVE_STATE.type_name} | Count: 50 | \
Serialization Format: cdr
Service:           0
Service information: """
    with utc():
        assert cb.format_info(bi) == want
    with pytest.raises(cb.BagError, match="none of the topics"):
        list(cb.read_messages(tmp_path / "b", ["/nope"]))


def _assert_clear(capsys, path: Path, *words: str, argv_verb: str = "info") -> None:
    with pytest.raises(cb.BagError) as exc:
        cb.info(path)
    text = str(exc.value)
    assert str(path) in text, text
    for w in words:
        assert w in text, text
    with pytest.raises(cb.BagError):
        list(cb.read_messages(path))
    assert cb.ros2_bag_main([argv_verb, str(path)]) == 1
    err = capsys.readouterr().err
    assert str(path) in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_truncated_mcap(tmp_path, capsys):
    _write(tmp_path / "b", StoragePlugin.MCAP)
    f = tmp_path / "b" / "b.mcap"
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    _assert_clear(capsys, tmp_path / "b", "truncated")


def test_truncated_sqlite3(tmp_path, capsys):
    _write(tmp_path / "b", StoragePlugin.SQLITE3)
    f = tmp_path / "b" / "b.db3"
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    _assert_clear(capsys, tmp_path / "b", "sqlite3")


def test_garbage_storage_file(tmp_path, capsys):
    _write(tmp_path / "b", StoragePlugin.MCAP)
    (tmp_path / "b" / "b.mcap").write_bytes(os.urandom(4096))
    _assert_clear(capsys, tmp_path / "b", "not an MCAP file")


def test_garbage_file_and_missing_paths(tmp_path, capsys):
    junk = tmp_path / "junk.bin"
    junk.write_bytes(os.urandom(300))
    _assert_clear(capsys, junk, "not a rosbag2")
    _assert_clear(capsys, tmp_path / "nothing_here", "no such file")
    (tmp_path / "empty_dir").mkdir()
    _assert_clear(capsys, tmp_path / "empty_dir", "metadata.yaml")
    _write(tmp_path / "b", StoragePlugin.MCAP)
    (tmp_path / "b" / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    _assert_clear(capsys, tmp_path / "b", "metadata.yaml is not valid YAML")
    # `corhda bag info` (the sub-command corhda_bag.cli registers) goes through the same handler
    assert _corhda_bag(["info", str(junk)]) == 1
    assert "Traceback" not in capsys.readouterr().err


def test_bag_file_inside_directory_is_accepted(tmp_path):
    _write(tmp_path / "b", StoragePlugin.MCAP, 5)
    assert cb.info(tmp_path / "b" / "b.mcap").message_count == 5


def test_rosbags_reads_the_layout(tmp_path):
    """metadata.yaml as rosbag2 v9 writes it (rosbags' own Reader agrees)."""
    _write(tmp_path / "b", StoragePlugin.MCAP, 3)
    meta = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["topics_with_message_count"][0]["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
    with Reader(tmp_path / "b") as r:
        assert r.message_count == 3


def test_bad_arguments_are_named(tmp_path):
    with pytest.raises(cb.BagError, match="unknown storage"):
        cb.BagRecorder(tmp_path / "x", storage="rosbag1")
    with pytest.raises(cb.BagError, match="absolute"):
        cb.BagRecorder(tmp_path / "x", ["relative/topic"])
    with pytest.raises(cb.BagError, match="bad message type"):
        cb.normalize_type("Pose")
    assert cb.normalize_type("geometry_msgs/Pose") == "geometry_msgs/msg/Pose"
    with pytest.raises(cb.BagError, match="unknown"):
        cb.ensure_type("no_such_pkg/msg/Thing")
    (tmp_path / "exists").mkdir()
    with pytest.raises(cb.BagError, match="exists already"):
        cb.BagRecorder(tmp_path / "exists").start()
    with pytest.raises(cb.BagError, match="rate"):
        cb.play(tmp_path / "exists", rate=0.0)


def test_copy_of_a_bag_is_still_readable(tmp_path):
    """Bags are plain directories: a copied bag (e.g. bags/ sample) reads the same."""
    _write(tmp_path / "b", StoragePlugin.MCAP, 7)
    shutil.copytree(tmp_path / "b", tmp_path / "c")
    assert [m.tick for _, _, m in cb.read_messages(tmp_path / "c")] == list(range(7))
