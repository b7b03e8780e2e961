"""`bag reindex` offline: MCAP files cut at every kind of offset or ending in garbage give back
exactly their complete messages (checked against rosbags' own index of the intact file), the
rewritten bag is valid for two readers, nothing changes on failure; metadata that lies is
rewritten from the storage."""

from __future__ import annotations

import hashlib
import os
import shutil
import sqlite3
import struct
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapReader

from corhda_bag import bag as cb
from corhda_bag.bag_reindex import MCAP_CHUNK_BYTES, complete_messages, reindex
from corhda_bag.testing import bag_drive_state
from corhda_ros import ros_contract as rc

N_MSGS = 9000          # ~3 MB of DriveState: three chunks of 1 MiB and a short last one


def _drive_state_bytes(n: int) -> list[bytes]:
    store = cb.typestore()
    rng = np.random.default_rng(7)
    out = []
    for k in range(n):
        m = bag_drive_state(store, k, stamp_ns=2_000_000_000 + k, rng=rng)
        out.append(store.serialize_cdr(m, rc.DRIVE_STATE.type_name))
    return out


@pytest.fixture(scope="module")
def intact(tmp_path_factory) -> tuple[Path, list[bytes], list[int]]:
    """A closed MCAP bag, its messages and, from rosbags' index, the file offset at which each
    message record ends (chunks are uncompressed: in-chunk offsets map to file offsets)."""
    path = tmp_path_factory.mktemp("reindex") / "b"
    data = _drive_state_bytes(N_MSGS)
    store = cb.typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection(rc.DRIVE_STATE.name, rc.DRIVE_STATE.type_name, typestore=store)
        w.add_connection(rc.PICK_POSES.name, "geometry_msgs/msg/PoseStamped", typestore=store)   # no messages
        for k, d in enumerate(data):
            w.write(c, 1_000_000_000 + k * 1_000_000, d)
    reader = McapReader(path / "b.mcap")
    reader.open()
    ends = []
    with (path / "b.mcap").open("rb") as f:
        for ch in sorted(reader.chunks, key=lambda c: c.chunk_start_offset):
            # chunk record: op 1 + len 8, start 8 + end 8 + size 8 + crc 4, compression 4 + len, records length 8
            assert ch.compression == ""
            base = ch.chunk_start_offset + 9 + 28 + 4 + 8
            offs = sorted(o for idx in ch.message_index_offsets for o in _index_offsets(f, ch, idx))
            for o in offs:
                f.seek(base + o + 1)
                (n,) = struct.unpack("<Q", f.read(8))
                ends.append(base + o + 9 + n)
    n_chunks = len(reader.chunks)
    reader.close()
    assert len(ends) == N_MSGS and n_chunks >= 3 and ends == sorted(ends)
    return path, data, ends


def _index_offsets(f, chunk, channel_id) -> list[int]:
    """In-chunk offsets of one channel's messages from its MessageIndex record."""
    f.seek(chunk.message_index_offsets[channel_id])
    op = f.read(1)[0]
    (n,) = struct.unpack("<Q", f.read(8))
    body = f.read(n)
    assert op == 0x07
    (count_bytes,) = struct.unpack_from("<I", body, 2)
    return [struct.unpack_from("<Q", body, 6 + 16 * k + 8)[0] for k in range(count_bytes // 16)]


def _tree(path: Path) -> dict[str, str]:
    return {str(p.relative_to(path)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(path.rglob("*")) if p.is_file()}


def _damaged(intact, tmp_path: Path, cut: int, tail: bytes = b"") -> Path:
    src, _, _ = intact
    bag = tmp_path / "b"
    shutil.copytree(src, bag)
    (bag / "metadata.yaml").unlink()                # a killed recorder writes none
    f = bag / "b.mcap"
    f.write_bytes(f.read_bytes()[:cut] + tail)
    return bag


def _check_recovered(bag: Path, data: list[bytes], expected: int) -> None:
    """Both readers see exactly the first `expected` messages, byte for byte, and nothing lies."""
    got = [(t, raw) for t, _, _, raw in cb.read_raw(bag)]
    assert [raw for _, raw in got] == data[:expected]
    with Reader(bag) as r:                          # rosbags directly, a second reader
        assert r.message_count == expected
        assert [bytes(raw) for _, _, raw in r.messages()] == data[:expected]
    bi = cb.info(bag)
    assert bi.mismatches == () and bi.message_count == expected
    assert {t.name: t.count for t in bi.topics} == {rc.DRIVE_STATE.name: expected, rc.PICK_POSES.name: 0}
    assert [m.tick for _, _, m in cb.read_messages(bag)][-1:] == [expected - 1]


@pytest.mark.parametrize("where", ["in the 2nd chunk", "at a chunk end", "one byte short of a record",
                                   "in the last chunk", "before the summary", "random"])
def test_truncated_mcap_gives_back_every_complete_message(intact, tmp_path, where):
    src, data, ends = intact
    size = (src / "b.mcap").stat().st_size
    rng = np.random.default_rng(abs(hash(where)) % 2**32)
    chunk_ends = [ends[k] for k in range(1, N_MSGS) if ends[k] - ends[k - 1] > 1000]  # gaps: chunk boundaries
    cut = {
        "in the 2nd chunk": (chunk_ends[0] + chunk_ends[1]) // 2,
        "at a chunk end": chunk_ends[1] + 2,
        "one byte short of a record": ends[5000] - 1,
        "in the last chunk": ends[-3] + 7,
        "before the summary": ends[-1] + 5,
        "random": int(rng.integers(ends[0], size - 40)),
    }[where]
    expected = sum(e <= cut for e in ends)          # messages whose record ends before the cut
    bag = _damaged(intact, tmp_path, cut)
    with pytest.raises(cb.BagError, match="no metadata.yaml.*reindex"):
        cb.info(bag)
    summary = reindex(bag)
    (rep,) = summary.files
    assert rep.status == "salvaged" and rep.messages == expected and summary.total == expected
    assert rep.size_bytes == cut and rep.valid_bytes <= cut
    assert (bag / rep.backup).read_bytes() == (src / "b.mcap").read_bytes()[:cut]     # the original is kept
    _check_recovered(bag, data, expected)
    # a second reindex finds an intact bag and changes nothing but metadata.yaml (same content)
    before = _tree(bag)
    again = reindex(bag)
    assert [f.status for f in again.files] == ["intact"] and again.total == expected
    assert _tree(bag) == before


@pytest.mark.parametrize("cut_at,tail", [("a record end", "random"), ("mid record", "random"),
                                         ("mid record", "zeros"), ("intact file", "random"),
                                         ("a chunk end", "random"), ("mid record", "a chunk's worth")])
def test_garbage_after_the_last_record_is_discarded(intact, tmp_path, cut_at, tail):
    """Never a byte of garbage in a recovered message. In a chunk cut short, a message is kept
    when what follows it looks like a record boundary; so the one right before garbage that
    starts exactly at its end is dropped as well (it cannot be told from a cut one)."""
    src, data, ends = intact
    size = (src / "b.mcap").stat().st_size
    gaps = [k for k in range(1, N_MSGS) if ends[k] - ends[k - 1] > 1000]      # first message of a chunk
    cut = {"a record end": ends[4000], "mid record": ends[4000] + 100, "intact file": size,
           "a chunk end": ends[gaps[1] - 1] + 2}[cut_at]
    n_tail = {"random": 5000, "zeros": 5000, "a chunk's worth": 2 * MCAP_CHUNK_BYTES}[tail]
    garbage = (bytes(n_tail) if tail == "zeros"
               else np.random.default_rng(3).integers(0, 256, n_tail, dtype=np.uint8).tobytes())
    bag = _damaged(intact, tmp_path, cut, garbage)
    expected = sum(e <= cut for e in ends)
    summary = reindex(bag)
    assert summary.files[0].status == "salvaged" and summary.files[0].valid_bytes <= cut
    exact = cut_at in ("mid record", "intact file", "a chunk end")
    assert summary.total == expected if exact else expected - 1 <= summary.total <= expected
    _check_recovered(bag, data, summary.total)


def test_nothing_recoverable_changes_nothing(intact, tmp_path, capsys):
    _, _, ends = intact
    bag = _damaged(intact, tmp_path, 40)            # inside the first chunk's header
    before = _tree(bag)
    with pytest.raises(cb.BagError, match="no complete message to recover"):
        reindex(bag)
    assert _tree(bag) == before and not (bag / "metadata.yaml").exists()
    assert cb.ros2_bag_main(["reindex", str(bag)]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err and str(bag) in err
    assert _tree(bag) == before
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "junk.mcap").write_bytes(os.urandom(3000))
    with pytest.raises(cb.BagError, match="not an MCAP file"):
        reindex(junk)
    with pytest.raises(cb.BagError, match="needs the bag directory"):
        reindex(junk / "junk.mcap")
    (tmp_path / "empty").mkdir()
    with pytest.raises(cb.BagError, match="no storage file"):
        reindex(tmp_path / "empty")


def _lie(bag: Path, edit) -> None:
    meta = bag / "metadata.yaml"
    d = yaml.safe_load(meta.read_text())
    edit(d["rosbag2_bagfile_information"])
    meta.write_text(yaml.safe_dump(d))


LIES = {
    "count": lambda m: m["topics_with_message_count"][0].update(message_count=10),
    "total": lambda m: m.update(message_count=10),
    "start": lambda m: m["starting_time"].update(nanoseconds_since_epoch=m["starting_time"]["nanoseconds_since_epoch"]
                                                 + 2_000_000_000),
    "duration": lambda m: m["duration"].update(nanoseconds=5),
    "topic": lambda m: m["topics_with_message_count"][0]["topic_metadata"].update(name="/corhda/other"),
    "type": lambda m: m["topics_with_message_count"][0]["topic_metadata"].update(type="std_msgs/msg/String"),
    "missing topic": lambda m: m["topics_with_message_count"].pop(0),
}


@pytest.mark.parametrize("lie", list(LIES))
def test_lying_metadata_is_refused_then_reindexed(intact, tmp_path, lie, capsys):
    src, data, _ = intact
    bag = tmp_path / "b"
    shutil.copytree(src, bag)
    _lie(bag, LIES[lie])
    with pytest.raises(cb.BagError, match="metadata.yaml disagrees with the storage.*reindex"):
        list(cb.read_raw(bag))
    with pytest.raises(cb.BagError, match="disagrees"):
        cb.play(bag, wait_for_subscribers_s=0.0)
    bi = cb.info(bag)                               # info trusts the storage and says so
    assert bi.mismatches and bi.message_count == N_MSGS
    assert {t.name: t.count for t in bi.topics}[rc.DRIVE_STATE.name] == N_MSGS
    assert cb.ros2_bag_main(["info", str(bag)]) == 1
    out = capsys.readouterr()
    assert f"Count: {N_MSGS} |" in out.out and len(out.err.strip().splitlines()) == 1 and "disagrees" in out.err
    assert cb.ros2_bag_main(["play", str(bag), "--wait-for-subscribers", "0"]) == 1
    assert "disagrees" in capsys.readouterr().err
    mcap_before = (bag / "b.mcap").read_bytes()
    summary = reindex(bag)
    assert [f.status for f in summary.files] == ["intact"] and (bag / "b.mcap").read_bytes() == mcap_before
    _check_recovered(bag, data, N_MSGS)


def test_unlisted_storage_file_is_a_mismatch(intact, tmp_path):
    src, _, _ = intact
    bag = tmp_path / "b"
    shutil.copytree(src, bag)
    shutil.copy(bag / "b.mcap", bag / "b_1.mcap")
    assert any("b_1.mcap is not listed" in m for m in cb.info(bag).mismatches)
    with pytest.raises(cb.BagError, match="both|not listed"):
        list(cb.read_raw(bag))


def test_sqlite3_hot_journal_is_rolled_back(tmp_path):
    """What a SIGKILL leaves of rosbags' sqlite3 writer (one open transaction, pages already spilled
    into the database, a hot journal): reindex lets sqlite roll it back, nothing of it survives."""
    bag = tmp_path / "live"
    store = cb.typestore()
    w = Writer(bag, version=9, storage_plugin=StoragePlugin.SQLITE3)
    w.open()
    c = w.add_connection("/x", "std_msgs/msg/String", typestore=store)
    data = bytes(store.serialize_cdr(store.types["std_msgs/msg/String"](data="x" * 1000), "std_msgs/msg/String"))
    for k in range(5000):                           # 5 MB: more than sqlite's page cache, so pages spill
        w.write(c, k, data)
    killed = tmp_path / "killed"
    killed.mkdir()
    for name in ("live.db3", "live.db3-journal"):   # the files as they are on disk at this moment
        shutil.copy(bag / name, killed / name.replace("live", "killed"))
    w.abort()
    assert (killed / "killed.db3").stat().st_size > 1e6 and (killed / "killed.db3-journal").exists()
    summary = reindex(killed)
    assert summary.storage == "sqlite3" and summary.total == 0
    assert summary.files[0].status == "rolled back" and "commits only at close" in summary.files[0].stop_reason
    assert not (killed / "killed.db3-journal").exists()
    with sqlite3.connect(killed / "killed.db3") as con:
        assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert con.execute("SELECT count(*) FROM messages").fetchone()[0] == 0
    bi = cb.info(killed)
    assert bi.mismatches == () and bi.message_count == 0 and bi.storage == "sqlite3"


def test_reindex_verb_in_both_clis(intact, tmp_path, capsys):
    """`corhda bag reindex` (corhda_bag.cli's sub-command) and `ros2 bag reindex` (ros2_bag_main, what the
    fallback ros2 runs for it); that both CLIs reach these is corhda_tools' test_bag_cli.py."""
    import argparse

    from corhda_bag import cli

    _, _, ends = intact
    bag = _damaged(intact, tmp_path, ends[3000] + 11)
    parser = argparse.ArgumentParser(prog="corhda")
    cli.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["bag", "reindex", str(bag)])
    assert args.handler(args) == 0
    out = capsys.readouterr().out
    assert "salvaged" in out and f"{rc.DRIVE_STATE.name}: 3001" in out and "b.mcap.orig" in out
    assert cb.ros2_bag_main(["reindex", str(bag), "-s", "mcap"]) == 0
    assert "intact" in capsys.readouterr().out
    assert cb.ros2_bag_main(["reindex", str(bag), "-s", "sqlite3"]) == 1
    assert "no storage file (.db3)" in capsys.readouterr().err
    assert MCAP_CHUNK_BYTES == 2**20 and complete_messages(bag / "b.mcap") == 3001
