"""Bags as rosbag2 (Jazzy) writes them, checked with readers this project did not write.

rosbag2's own recordings (rosbag2_cpp/test/.../only_topics.mcap, rosbag2_tests/resources) carry, in
every MCAP channel record, the map {offered_qos_profiles: <YAML list>, topic_type_hash: RIHS01_...};
the offered QoS is what the graph reports for each publisher (history unknown, depth 0, infinite
durations as sec 9223372036 / nsec 854775807); metadata says the ROS distro; compression_mode is
FILE / MESSAGE. The raw MCAP records are parsed here by hand (the `mcap` library is not in the venv),
the bag is read back with rosbags and with corhda_bag.bag.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader

from corhda_bag import bag as cb
from corhda_bag.testing import bag_drive_state
from corhda_ros import ros_contract as rc

try:
    from compression import zstd
except ImportError:
    from backports import zstd

INFINITE = {"sec": 9223372036, "nsec": 854775807}     # RMW_DURATION_INFINITE as rosbag2 stores it


def _eventually(predicate: Callable[[], bool], timeout_s: float) -> bool:
    """Poll until true or timeout (the recorder spins its own executor thread)."""
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.02)
    return predicate()


def _string(buf: bytes, o: int) -> tuple[str, int]:
    n = struct.unpack_from("<I", buf, o)[0]
    return buf[o + 4:o + 4 + n].decode(), o + 4 + n


def mcap_records(data: bytes) -> list[tuple[int, bytes]]:
    """Top-level (opcode, body) records of an MCAP file (chunks not opened)."""
    assert data[:8] == b"\x89MCAP0\r\n" and data[-8:] == b"\x89MCAP0\r\n"
    out, pos = [], 8
    while pos < len(data) - 8:
        op, n = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        out.append((op, data[pos + 9:pos + 9 + n]))
        pos += 9 + n
    return out


def mcap_channels(data: bytes) -> dict[str, dict[str, str]]:
    """topic -> channel metadata map, from the Channel records (opcode 0x04) of the summary."""
    out = {}
    for op, body in mcap_records(data):
        if op != 0x04:
            continue
        topic, o = _string(body, 4)
        _encoding, o = _string(body, o)
        end = o + 4 + struct.unpack_from("<I", body, o)[0]
        o += 4
        meta = {}
        while o < end:
            k, o = _string(body, o)
            meta[k], o = _string(body, o)
        out[topic] = meta
    return out


def _write_bag(path: Path, storage: str, compression: cb.Compression, n: int = 40) -> list:
    store = cb.typestore()
    msgs = [bag_drive_state(store, k, stamp_ns=10**9 + k * 10**6, rng=np.random.default_rng(k)) for k in range(n)]
    w = cb.open_writer(path, storage, compression)
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(INFINITE["sec"], INFINITE["nsec"])
    offered = Qos(QosHistory.UNKNOWN, 0, QosReliability.RELIABLE, QosDurability.VOLATILE, inf, inf,
                  QosLiveliness.AUTOMATIC, inf, False)
    c = w.add_connection(rc.DRIVE_STATE.name, rc.DRIVE_STATE.type_name, typestore=store, offered_qos_profiles=[offered])
    for k, m in enumerate(msgs):
        w.write(c, 10**9 + k * 10**6, store.serialize_cdr(m, rc.DRIVE_STATE.type_name))
    w.close()
    return msgs


CASES = {
    "plain mcap": ("mcap", cb.Compression(), "drive.mcap", "", ""),
    "mcap zstd chunks": ("mcap", cb.Compression(preset="zstd_fast"), "drive.mcap", "", ""),
    "mcap zstd file": ("mcap", cb.Compression("file", "zstd"), "drive.mcap.zstd", "FILE", "zstd"),
    "sqlite3 zstd file": ("sqlite3", cb.Compression("file", "zstd"), "drive.db3.zstd", "FILE", "zstd"),
    "sqlite3 zstd message": ("sqlite3", cb.Compression("message", "zstd"), "drive.db3", "MESSAGE", "zstd"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_written_like_rosbag2_and_read_back(tmp_path, case):
    storage, compression, fname, mode, fmt = CASES[case]
    bag = tmp_path / "drive"
    msgs = _write_bag(bag, storage, compression)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["ros_distro"] == "jazzy" and meta["version"] == 9
    assert (meta["compression_mode"], meta["compression_format"], meta["relative_file_paths"]) == (mode, fmt, [fname])
    digest = cb.typestore().hash_rihs01(rc.DRIVE_STATE.type_name)
    tm = meta["topics_with_message_count"][0]["topic_metadata"]
    assert tm["type_description_hash"] == digest
    q0 = tm["offered_qos_profiles"][0]
    assert q0["deadline"] == INFINITE and q0["history"] == "unknown"

    raw = (bag / fname).read_bytes()
    if fname.endswith(".zstd"):
        raw = zstd.decompress(raw)
    if storage == "mcap":
        ch = mcap_channels(raw)[rc.DRIVE_STATE.name]
        assert list(ch) == ["offered_qos_profiles", "topic_type_hash"] and ch["topic_type_hash"] == digest
        assert yaml.safe_load(ch["offered_qos_profiles"]) == tm["offered_qos_profiles"]
        embedded = next(body for op, body in mcap_records(raw) if op == 0x0C)    # the 'rosbag2' Metadata record
        assert b"ros_distro: jazzy" in embedded
        chunks = [body for op, body in mcap_records(raw) if op == 0x06]
        comp = {_string(c, 28)[0] for c in chunks}                              # Chunk.compression
        assert comp == ({"zstd"} if compression.preset else {""})

    with Reader(bag) as reader:                       # rosbags' own reader
        assert reader.message_count == len(msgs)
        ticks = [cb.typestore().deserialize_cdr(d, c.msgtype).tick for c, _, d in reader.messages()]
    assert ticks == list(range(len(msgs)))
    got = [m for _, _, m in cb.read_messages(bag)]
    assert [m.tick for m in got] == ticks
    np.testing.assert_array_equal(got[-1].position_counts, msgs[-1].position_counts)
    bi = cb.info(bag)
    assert bi.mismatches == () and bi.message_count == len(msgs) and bi.files == (fname,)
    text = cb.format_info(bi)
    assert f"Files:             {fname}\n" in text and "ROS Distro:        jazzy\n" in text


def test_compression_choices_are_rosbag2s(tmp_path):
    with pytest.raises(cb.BagError, match="MCAP storage plugin does not support message compression"):
        cb.open_writer(tmp_path / "a", "mcap", cb.Compression("message", "zstd"))
    with pytest.raises(cb.BagError, match="Cannot specify compression format without a compression mode"):
        cb.open_writer(tmp_path / "b", "mcap", cb.Compression("none", "zstd"))
    with pytest.raises(cb.BagError, match="needs --compression-format zstd"):
        cb.open_writer(tmp_path / "c", "mcap", cb.Compression("file", ""))
    with pytest.raises(cb.BagError, match="MCAP one"):
        cb.open_writer(tmp_path / "d", "sqlite3", cb.Compression(preset="zstd_fast"))
    assert not any(tmp_path.iterdir())               # nothing was created


@pytest.mark.ros
def test_recorder_stores_the_publishers_offered_qos(ros_context, tmp_path):
    """A live recording: offered QoS = the publishers' QoS as the graph reports them (two publishers:
    two profiles), a contract topic without publisher stored with the contract's QoS, zstd file mode."""
    import rclpy
    from corhda_msgs.msg import DriveState

    from corhda_ros.ros_qos import qos_for

    ctx, _ = ros_context
    node = rclpy.create_node("qos_pubs", context=ctx)
    pubs = [node.create_publisher(DriveState, rc.DRIVE_STATE.name, qos_for(rc.DRIVE_STATE)) for _ in range(2)]
    rec = cb.BagRecorder(tmp_path / "q", [rc.DRIVE_STATE.name, rc.PLAN_STATUS.name], context=ctx,
                         compression=cb.Compression("file", "zstd")).start()
    try:
        assert _eventually(lambda: rec.matched([rc.DRIVE_STATE.name]) and all(p.get_subscription_count() for p in pubs)
                          and len(node.get_publishers_info_by_topic(rc.DRIVE_STATE.name)) == 2, 20.0)
        time.sleep(cb._SETTLE_S)
        for k in range(5):
            m = DriveState()
            m.tick = k
            pubs[k % 2].publish(m)
        assert _eventually(lambda: rec.counts.get(rc.DRIVE_STATE.name, 0) >= 5, 10.0), rec.counts
    finally:
        rec.stop()
        node.destroy_node()
    meta = yaml.safe_load((tmp_path / "q" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == ["q.mcap.zstd"] and meta["compression_mode"] == "FILE"
    by = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    profiles = by[rc.DRIVE_STATE.name]["topic_metadata"]["offered_qos_profiles"]
    assert len(profiles) == 2
    for q in profiles:
        assert {k: q[k] for k in ("history", "depth", "reliability", "durability", "liveliness")} == \
            {"history": "unknown", "depth": 0, "reliability": "reliable", "durability": "volatile",
             "liveliness": "automatic"}
        assert q["deadline"] == q["lifespan"] == q["liveliness_lease_duration"] == INFINITE
    silent = by[rc.PLAN_STATUS.name]
    assert silent["message_count"] == 0
    assert silent["topic_metadata"]["offered_qos_profiles"][0]["history"] == "keep_all"   # the contract's
    ch = mcap_channels(zstd.decompress((tmp_path / "q" / "q.mcap.zstd").read_bytes()))
    assert ch[rc.DRIVE_STATE.name]["topic_type_hash"] == cb.typestore().hash_rihs01(rc.DRIVE_STATE.type_name)
    assert [m.tick for _, _, m in cb.read_messages(tmp_path / "q", [rc.DRIVE_STATE.name])] == list(range(5))
