"""rosbag2 record / play / info on rclpy + rosbags (rosbag2 is not on PyPI).

Messages are recorded as raw CDR (rclpy raw subscriptions, no deserialisation on the hot
path) into rosbag2 metadata version 9 bags, MCAP (default) or sqlite3, written by rosbags'
Writer. Message definitions and RIHS01 hashes come from a rosbags typestore (ROS 2 Jazzy
built-ins) with the corhda_msgs types registered from their .msg files, found through the
ament index (share/corhda_msgs/msg) or, in a source checkout, src/corhda_msgs/msg; any other
package's types are registered the same way on demand.

Library API (usable in-process by the demo and the launcher):
  BagRecorder(output, topics, ...).start() / .stop()      in-process recorder (own executor thread)
  record(output, topics, duration_s=..., stop_event=...)   blocking recorder
  play(bag, rate=..., loop=..., topics=..., start_offset_s=...)
  info(bag) -> BagInfo;  format_info(BagInfo) -> str
  read_messages(bag, topics) -> iterator of (topic, timestamp_ns, deserialised rosbags message)
  read_raw(bag, topics) -> iterator of (topic, msgtype, timestamp_ns, bytes)
  metadata_mismatches(reader, bag) -> where metadata.yaml disagrees with the storage
  bag_reindex.reindex(bag) -> rebuild metadata.yaml from the storage, salvage a killed MCAP
CLI: ros2_bag_main(argv) for `ros2 bag record|play|info|reindex` (fallback ros2cli) and
add_bag_verbs(parser) for `corhda bag ...` (same handlers).

Every problem with a bag on disk (missing, truncated, corrupt, unknown type) is raised as
BagError naming the path and what is wrong; the CLI prints it and returns 1, never a traceback.

A metadata.yaml that disagrees with the storage files (a storage file it does not list,
topics, types, QoS, message counts or first/last timestamps that differ: rosbags would then
skip messages without a word) is never trusted silently. Reading and playing REFUSE such a
bag (BagError naming the first differences and the fix, `corhda bag reindex BAG`, which
rewrites metadata.yaml from the storage); `info` TRUSTS THE STORAGE and warns: it shows the
topics, counts and times the storage files hold, prints the differences on stderr and exits 1.

Assumptions (documented here, see docs/bags_and_reports.md):
- Receive timestamps are the system clock (time.time_ns) like `ros2 bag record`; with
  use_sim_time they are the node's ROS clock (/clock).
- The default topic set is every contract topic under /corhda/ (ros_contract.ALL_TOPICS
  without /clock and /diagnostics); `-a` records every topic seen on the graph.
- Offered QoS stored in the bag is the QoS the recorder subscribed with (the contract's for
  contract topics, adapted to the publishers otherwise); play uses the contract QoS for
  contract topics and the stored QoS for others.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as _dt
import itertools
import json
import os
import queue
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from corhda_ros import ros_contract as rc
from corhda_ros.signal_flag import SignalFlag

from .msg_types import _STORE_LOCK, BagError, ensure_type, normalize_type, ros_message_class, typestore

STORAGES = ("mcap", "sqlite3")
DEFAULT_TOPICS: tuple[str, ...] = tuple(t.name for t in rc.ALL_TOPICS if t.name.startswith("/corhda/"))
CONTRACT: dict[str, rc.TopicSpec] = {t.name: t for t in (*rc.ALL_TOPICS, rc.TF, rc.TF_STATIC)}   # default namespace
_SETTLE_S = 0.5          # platform.md §3: wait ~0.5 s after matching before replaying


# --------------------------------------------------------------------------- QoS helpers

def _qos_from_spec(spec: rc.TopicSpec):
    from corhda_ros.ros_qos import qos_for

    return qos_for(spec)


def _rclpy_qos(reliable: bool, transient_local: bool, depth: int):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(1, int(depth)),
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                      else DurabilityPolicy.VOLATILE)


def _bag_time(duration) -> Any:
    """rclpy Duration -> rosbags QosTime (sec, nsec), as rmw_time_t is stored by rosbag2."""
    from rosbags.interfaces import QosTime

    ns = int(duration.nanoseconds)
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def _to_bag_qos(qos):
    """rclpy QoSProfile -> rosbags Qos, every policy by its rmw name (unknown: UNKNOWN), durations as
    sec/nsec, the way rosbag2 serialises an offered QoS (rosbag2_storage/qos.cpp, metadata v9)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability

    def policy(enum, value):
        return getattr(enum, getattr(value, "name", "UNKNOWN"), enum.UNKNOWN)

    return Qos(policy(QosHistory, qos.history), int(qos.depth), policy(QosReliability, qos.reliability),
               policy(QosDurability, qos.durability), _bag_time(qos.deadline), _bag_time(qos.lifespan),
               policy(QosLiveliness, qos.liveliness), _bag_time(qos.liveliness_lease_duration),
               bool(qos.avoid_ros_namespace_conventions))


def offered_qos_profiles(node, topic: str, fallback) -> list:
    """What rosbag2 stores as a topic's offered_qos_profiles: the QoS of every publisher on the graph
    (rosbag2_transport's recorder asks the graph); `fallback` (an rclpy QoSProfile) when none is seen."""
    infos = node.get_publishers_info_by_topic(topic)
    return [_to_bag_qos(i.qos_profile) for i in infos] or [_to_bag_qos(fallback)]


def _from_bag_qos(profiles: Sequence) -> Any:
    """The playback QoS for a topic outside the contract, from its stored offered QoS."""
    from rosbags.interfaces import QosDurability, QosReliability

    if not profiles:
        return _rclpy_qos(True, False, 10)
    q = profiles[0]
    return _rclpy_qos(q.reliability != QosReliability.BEST_EFFORT,
                      q.durability == QosDurability.TRANSIENT_LOCAL, q.depth or 10)


#: seconds of a 1 kHz topic the recorder's subscriptions hold for it (a few MB per topic)
RECORDER_QUEUE_S = 10.0


def _subscribe_qos(node, topic: str):
    """Contract QoS for contract topics; otherwise adapted to the publishers seen on the graph."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    spec = rc.spec_for(topic)
    if spec is not None:
        # the contract's reliability/durability (as rosbag2 takes the offered QoS: a best-effort
        # observer lost the samples sent before it matched the writer, measured); a queue of
        # RECORDER_QUEUE_S at 1 kHz, so a recorder that falls behind on a busy machine (seconds,
        # measured across two hosts on a slow day) drops nothing; it catches up or drains at stop
        return _rclpy_qos(spec.reliable, spec.transient_local, max(spec.depth, int(RECORDER_QUEUE_S * 1000)))
    infos = node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return _rclpy_qos(reliable or not infos, latched, 100)


# --------------------------------------------------------------------------- reading

def _bag_dir(path: str | os.PathLike) -> Path:
    p = Path(path)
    if p.is_file() and (p.parent / "metadata.yaml").is_file():
        return p.parent  # the .mcap/.db3 file inside a bag directory
    return p


_HINTS = (
    ("end magic is invalid", "the MCAP file is truncated (recording not closed, e.g. killed, or copy cut short; "
                             "`corhda bag reindex BAG` recovers its complete messages)"),
    ("seems to be empty", "the storage file is empty"),
    ("magic is invalid", "not an MCAP file (garbage or wrong format)"),
    ("malformed", "the sqlite3 database is truncated or corrupt"),
    ("not a database", "not an sqlite3 database (garbage or wrong format)"),
    ("missing tables", "the sqlite3 database is empty or not a rosbag2 database"),
    ("Could not load YAML", "metadata.yaml is not valid YAML"),
    ("Unrecognized storage", "not a rosbag2 bag directory (no metadata.yaml, unknown file type)"),
)


def _bag_error(path: Path, exc: BaseException, during: str) -> BagError:
    text = " ".join((str(exc) or type(exc).__name__).split())   # one line (YAML errors span several)
    if len(text) > 200:
        text = text[:197] + "..."
    if isinstance(exc, FileNotFoundError):
        if not path.exists():
            what = "no such file or directory"
        elif path.is_dir():
            what = ("no metadata.yaml: not a rosbag2 bag, or the recording never finished (killed before close: "
                    "`corhda bag reindex BAG` recovers it)")
        else:
            what = text
    else:
        what = next((hint for key, hint in _HINTS if key in text), None)
        what = f"{what} [{text}]" if what else text
    return BagError(f"bag '{path}': cannot {during}: {what}")


_STORAGE_SUFFIXES = (".mcap", ".db3")


def metadata_mismatches(reader, bag: Path) -> list[str]:
    """Where the open bag's metadata.yaml disagrees with its storage files ([] if it agrees).

    Checked: storage files in the directory that metadata.yaml does not list; storage topics that
    match no metadata topic under rosbags' own rule (topic, type, serialization format and QoS
    equal, hashes compatible), whose messages rosbags would skip; metadata topics the storage
    does not have; per-topic and total message counts; first and last timestamps.
    """
    directory = getattr(reader, "storage", None)
    storages = getattr(directory, "storages", None)
    if storages is None:
        return []                      # a bare storage file: there is no metadata.yaml to lie
    out: list[str] = []
    listed = {Path(str(st.path)).name for st in storages}
    if bag.is_dir():
        for f in sorted(bag.iterdir()):
            if f.is_file() and f.suffix in _STORAGE_SUFFIXES and f.name not in listed:
                out.append(f"storage file {f.name} is not listed in metadata.yaml (its messages would be skipped)")
    meta = list(directory.connections)
    held = {id(c): 0 for c in meta}
    for st in storages:
        for x in st.connections:
            y = next((c for c in meta if c.topic == x.topic and c.msgtype == x.msgtype and c.ext == x.ext
                      and (not x.digest or not c.digest or c.digest == x.digest)), None)
            if y is None:
                out.append(f"topic {x.topic} [{x.msgtype}] of {Path(str(st.path)).name} ({x.msgcount} messages) "
                           "matches no topic of metadata.yaml (name, type, format or QoS differ)")
            else:
                held[id(y)] += int(x.msgcount)
    for c in meta:
        if held[id(c)] != int(c.msgcount):
            out.append(f"topic {c.topic}: metadata.yaml says {c.msgcount} messages, the storage holds {held[id(c)]}")
    total = sum(int(st.metadata.message_count) for st in storages)
    if int(directory.metadata.message_count) != total:
        out.append(f"metadata.yaml says {directory.metadata.message_count} messages in all, the storage holds {total}")
    if total:
        first = min(int(st.metadata.start_time) for st in storages if st.metadata.message_count)
        last = max(int(st.metadata.end_time) for st in storages if st.metadata.message_count)
        if int(directory.metadata.start_time) != first:
            out.append(f"metadata.yaml starts at {directory.metadata.start_time} ns, the first message is at "
                       f"{first} ns")
        if int(directory.metadata.end_time) != last:
            out.append(f"metadata.yaml ends at {directory.metadata.end_time - 1} ns, the last message is at "
                       f"{last - 1} ns")
    return out


def _mismatch_error(bag: Path, mismatches: list[str]) -> BagError:
    more = f" (+{len(mismatches) - 2} more)" if len(mismatches) > 2 else ""
    return BagError(f"bag '{bag}': metadata.yaml disagrees with the storage: {'; '.join(mismatches[:2])}{more}; "
                    f"`corhda bag reindex {bag}` rewrites it from the storage")


@contextlib.contextmanager
def open_bag(path: str | os.PathLike, *, verify: bool = True) -> Iterator[Any]:
    """An open rosbags Reader; every rosbags/IO failure becomes BagError naming the path.

    ``verify``: refuse a bag whose metadata.yaml disagrees with its storage
    (:func:`metadata_mismatches`), which rosbags would read with messages silently skipped.
    """
    from rosbags.rosbag2 import Reader

    bag = _bag_dir(path)
    try:
        reader = Reader(bag)
        reader.open()
    except Exception as exc:  # rosbags raises ReaderError, FileNotFoundError, KeyError, struct.error...
        raise _bag_error(bag, exc, "open") from None
    try:
        if verify:
            try:
                mismatches = metadata_mismatches(reader, bag)
            except Exception as exc:  # noqa: BLE001 - a storage rosbags opened but cannot describe
                raise _bag_error(bag, exc, "check the metadata") from None
            if mismatches:
                raise _mismatch_error(bag, mismatches)
        yield reader
    finally:
        with contextlib.suppress(Exception):
            reader.close()


def _select(reader, topics: Iterable[str] | None, path: Path) -> list:
    conns = list(reader.connections)
    if topics is None:
        return conns
    want = set(topics)
    have = {c.topic for c in conns}
    missing = sorted(want - have)
    if missing and not (want & have):
        raise BagError(f"bag '{path}': none of the topics {missing} are in the bag (it has: {sorted(have)})")
    return [c for c in conns if c.topic in want]


def read_raw(path: str | os.PathLike, topics: Iterable[str] | None = None,
             start_ns: int | None = None) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, msgtype, timestamp_ns, raw CDR bytes) in timestamp order."""
    bag = _bag_dir(path)
    with open_bag(bag) as reader:
        conns = _select(reader, topics, bag)
        if not conns:
            return
        try:
            for conn, ts, data in reader.messages(connections=conns, start=start_ns):
                yield conn.topic, conn.msgtype, ts, bytes(data)
        except BagError:
            raise
        except Exception as exc:
            raise _bag_error(bag, exc, "read messages") from None


def read_messages(path: str | os.PathLike, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, int, Any]]:
    """(topic, timestamp_ns, deserialised rosbags message) in timestamp order.

    Messages are rosbags dataclasses (arrays of numbers as numpy arrays). Types not in the
    typestore are registered from their package's .msg files or from the bag's stored definition.
    """
    store = typestore()
    bag = _bag_dir(path)
    checked: set[str] = set()
    for topic, msgtype, ts, data in read_raw(bag, topics):
        if msgtype not in checked:
            _ensure_bag_type(store, msgtype, bag)
            checked.add(msgtype)
        try:
            msg = store.deserialize_cdr(data, msgtype)
        except Exception as exc:
            raise BagError(f"bag '{bag}': message at t={ts} ns on '{topic}' cannot be deserialised as "
                           f"{msgtype} ({type(exc).__name__}: {exc}); corrupt data or a different "
                           "definition of the type") from None
        yield topic, ts, msg


def _ensure_bag_type(store, msgtype: str, bag: Path) -> None:
    if msgtype in store.types:
        return
    try:
        ensure_type(msgtype, store)
        return
    except BagError:
        pass
    from rosbags.typesys import get_types_from_msg

    with open_bag(bag) as reader:
        conn = next(c for c in reader.connections if c.msgtype == msgtype)
        try:
            with _STORE_LOCK:
                store.register(get_types_from_msg(conn.msgdef.data, msgtype))
        except Exception as exc:
            raise BagError(f"bag '{bag}': type {msgtype} is unknown here and its stored definition "
                           f"cannot be parsed ({exc})") from None


# --------------------------------------------------------------------------- info

@dataclass(frozen=True)
class TopicInfo:
    name: str
    msgtype: str
    count: int
    serialization_format: str
    type_hash: str


@dataclass(frozen=True)
class BagInfo:
    """What a bag holds. With ``mismatches`` (metadata.yaml disagrees with the storage) the
    topics, counts and times are the STORAGE's, not metadata.yaml's."""

    path: str
    storage: str
    version: int
    size_bytes: int
    start_ns: int
    end_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    mismatches: tuple[str, ...] = ()
    files: tuple[str, ...] = ()          # relative_file_paths (or the storage file names)
    ros_distro: str = ""
    compression_mode: str = ""
    compression_format: str = ""

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) / 1e9

    def as_dict(self) -> dict:
        return {"path": self.path, "storage": self.storage, "version": self.version,
                "size_bytes": self.size_bytes, "duration_s": self.duration_s, "start_ns": self.start_ns,
                "end_ns": self.end_ns, "message_count": self.message_count,
                "topics": [t.__dict__ for t in self.topics], "metadata_mismatches": list(self.mismatches),
                "files": list(self.files), "ros_distro": self.ros_distro, "compression_mode": self.compression_mode,
                "compression_format": self.compression_format}


def info(path: str | os.PathLike) -> BagInfo:
    """Topics, types, counts, duration and storage of a bag (reads only the metadata/index).

    If metadata.yaml disagrees with the storage files, the storage is trusted: the result
    describes what the files hold and lists the differences in ``mismatches``.
    """
    bag = _bag_dir(path)
    with open_bag(bag, verify=False) as reader:
        try:
            files = sorted(f for f in bag.iterdir() if f.is_file()) if bag.is_dir() else [bag]
            meta = _metadata_yaml(bag)
            storage = str(meta.get("storage_identifier") or "")
            if not storage:
                storage = "mcap" if any(f.suffix == ".mcap" for f in files) else "sqlite3"
            version = int(meta.get("version") or 0)
            mismatches = tuple(metadata_mismatches(reader, bag))
            if mismatches:               # trust the storage files
                storages = reader.storage.storages
                conns = [c for st in storages for c in st.connections]
                agg: dict[tuple[str, str], list] = {}
                for c in conns:
                    agg.setdefault((c.topic, c.msgtype), [0, c])[0] += int(c.msgcount)
                topics = tuple(TopicInfo(t, ty, n, c.ext.serialization_format, c.digest or "")
                               for (t, ty), (n, c) in agg.items())
                count = sum(int(st.metadata.message_count) for st in storages)
                start = min((int(st.metadata.start_time) for st in storages if st.metadata.message_count), default=0)
                end = max((int(st.metadata.end_time) for st in storages if st.metadata.message_count), default=0)
            else:
                topics = tuple(
                    TopicInfo(c.topic, c.msgtype, int(c.msgcount), c.ext.serialization_format, c.digest or "")
                    for c in reader.connections)      # metadata order, as rosbag2 lists them
                count = int(reader.message_count)
                start = int(reader.start_time) if count else 0
                end = int(reader.end_time) if count else 0
        except Exception as exc:
            raise _bag_error(bag, exc, "read the metadata") from None
    rel = tuple(str(x) for x in (meta.get("relative_file_paths") or ())) or tuple(
        f.name for f in files if f.name.endswith((".mcap", ".db3", ".zstd")))
    return BagInfo(str(bag), storage, version, sum(f.stat().st_size for f in files), start, end, count, topics,
                   mismatches, rel, str(meta.get("ros_distro") or ""), str(meta.get("compression_mode") or ""),
                   str(meta.get("compression_format") or ""))


def _metadata_yaml(bag: Path) -> dict:
    import yaml

    meta = bag / "metadata.yaml" if bag.is_dir() else None
    if meta is None or not meta.is_file():
        return {}
    data = yaml.safe_load(meta.read_text()) or {}
    return data.get("rosbag2_bagfile_information", {}) if isinstance(data, dict) else {}


_EMPTY_BAG_START_NS = 2**63 - 1      # what rosbag2 (and rosbags) store as the start of a bag without messages


def _rosbag2_time(ns: int) -> dict[str, str]:
    """rosbag2's format_duration (rosbag2_py/format_bag_metadata.cpp): local date '%b %e %Y', time
    '%H:%M:%S.<9 digits>' and '<s>.<9 digits>', full nanosecond precision."""
    sec, frac = divmod(int(ns), 1_000_000_000)
    t = time.localtime(sec)
    return {"date": time.strftime("%b %e %Y", t), "time": time.strftime("%H:%M:%S", t) + f".{frac:09d}",
            "time_in_sec": f"{sec}.{frac:09d}"}


def _rosbag2_size(n: int) -> str:
    size, k = float(n), 0
    units = ("B", "KiB", "MiB", "GiB", "TiB")
    while size >= 1024 and k < 4:
        size /= 1024
        k += 1
    return f"{size:.{0 if k == 0 else 1}f} {units[k]}"


def format_info(bi: BagInfo) -> str:
    """`ros2 bag info` as rosbag2 (Jazzy) prints it: format_bag_meta_data in rosbag2_py, field by field
    (the 19-column indent, local time with nanoseconds, duration = last - first message)."""
    ind = " " * 19
    if bi.message_count:
        start, duration = bi.start_ns, max(0, bi.end_ns - 1 - bi.start_ns)   # rosbags' end is last + 1
    else:
        start, duration = _EMPTY_BAG_START_NS, 0

    def point(ns: int) -> str:
        f = _rosbag2_time(ns)
        return f"{f['date']} {f['time']} ({f['time_in_sec']})"

    files = list(bi.files) or [""]
    lines = ["", "Files:             " + files[0], *(ind + f for f in files[1:]),
             "Bag size:          " + _rosbag2_size(bi.size_bytes),
             "Storage id:        " + bi.storage,
             "ROS Distro:        " + (bi.ros_distro or "unknown"),
             "Duration:          " + _rosbag2_time(duration)["time_in_sec"] + "s",
             "Start:             " + point(start),
             "End:               " + point(start + duration),
             f"Messages:          {bi.message_count}"]
    rows = [f"Topic: {t.name} | Type: {t.msgtype} | Count: {t.count} | Serialization Format: "
            f"{t.serialization_format}" for t in bi.topics]
    lines.append("Topic information: " + (rows[0] if rows else ""))
    lines += [ind + r for r in rows[1:]]
    lines += ["Service:           0", "Service information: "]
    return "\n".join(lines)


# --------------------------------------------------------------------------- recording

@dataclass
class RecordSummary:
    path: str
    storage: str
    counts: dict[str, int] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    duration_s: float = 0.0
    drained: int = 0          # of those, taken from the recorder's queues after the stop request

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def as_dict(self) -> dict:
        return {"path": self.path, "storage": self.storage, "total": self.total,
                "duration_s": self.duration_s, "counts": dict(self.counts), "types": dict(self.types),
                "drained": self.drained}


#: written beside metadata.yaml by the recorder: what it received, per topic
RECORDING_FILE = "corhda_recording.json"


def recording_counts(bag: str | os.PathLike) -> dict[str, int] | None:
    """Per topic, the messages the recorder received (None: the bag has no recorder's record)."""
    f = Path(bag) / RECORDING_FILE
    if not f.is_file():
        return None
    try:
        return {str(k): int(v) for k, v in json.loads(f.read_text()).get("counts", {}).items()}
    except (ValueError, TypeError, AttributeError):
        return None


def default_output_name() -> str:
    return _dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


COMPRESSION_MODES = ("none", "file", "message")      # rosbag2 --compression-mode
COMPRESSION_FORMATS = ("zstd",)                      # the compressor rosbag2 ships (and rosbags reads)
MCAP_PRESETS = ("none", "zstd_fast", "zstd_small")   # rosbag2 MCAP --storage-preset-profile (chunk zstd)
ROS_DISTRO_DEFAULT = "jazzy"    # the distro of the rclpy wheels here, when ROS_DISTRO is not set


@dataclass(frozen=True)
class Compression:
    """How a bag is compressed, with rosbag2's options and meanings:
    mode "file" (each storage file zstd-compressed when closed, `NAME.mcap.zstd`), "message"
    (each message's CDR zstd-compressed; sqlite3 only: rosbag2's MCAP plugin refuses it) or
    "none"; ``preset`` "zstd_fast"/"zstd_small" is MCAP chunk compression (rosbag2's
    `--storage-preset-profile`, zstd at the MCAP library's Fastest/Slowest level)."""

    mode: str = "none"
    format: str = ""
    preset: str = ""

    def check(self, storage: str) -> None:
        if self.mode not in COMPRESSION_MODES:
            raise BagError(f"unknown compression mode '{self.mode}': choose one of {', '.join(COMPRESSION_MODES)}")
        if self.format and self.format not in COMPRESSION_FORMATS:
            raise BagError(f"unknown compression format '{self.format}': choose {', '.join(COMPRESSION_FORMATS)}")
        if self.format and self.mode == "none":   # rosbag2's words (ros2bag/verb/record.py)
            raise BagError("Invalid choice: Cannot specify compression format without a compression mode.")
        if self.mode != "none" and not self.format:
            raise BagError(f"compression mode '{self.mode}' needs --compression-format zstd")
        if self.mode == "message" and storage == "mcap":  # rosbag2_storage_mcap refuses it the same way
            raise BagError("MCAP storage plugin does not support message compression, consider using chunk "
                           "compression (--storage-preset-profile zstd_fast) or --compression-mode file")
        if self.preset and self.preset != "none":
            if storage != "mcap":
                raise BagError(f"storage preset profile '{self.preset}' is an MCAP one; storage is {storage}")
            if self.preset not in MCAP_PRESETS:
                raise BagError(f"unknown MCAP storage preset profile '{self.preset}': choose one of "
                               f"{', '.join(MCAP_PRESETS)}")


_PATCHED = {}


def _writer_class():
    """rosbags' Writer writing what rosbag2 writes: MCAP channels carry `topic_type_hash` beside
    `offered_qos_profiles` (rosbag2_storage_mcap create_topic), `ros_distro` is the ROS distro
    (rosbag2_cpp SequentialWriter: $ROS_DISTRO) and compression_mode is spelled FILE/MESSAGE."""
    if "writer" in _PATCHED:
        return _PATCHED["writer"]
    from io import BytesIO

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.storage_mcap import Channel, McapWriter, write_channel, write_string

    class Rosbag2McapWriter(McapWriter):
        def add_connection(self, connection, offered_qos_profiles: str) -> None:
            metadata = BytesIO()
            for key, value in (("offered_qos_profiles", offered_qos_profiles),
                               ("topic_type_hash", connection.digest or "")):
                write_string(metadata, key)
                write_string(metadata, value)
            self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                         connection.ext.serialization_format, metadata.getvalue()))
            self.channel_stats[connection.id] = 0
            write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def rosbag2_metadata(text: str) -> str:
        distro = os.environ.get("ROS_DISTRO") or ROS_DISTRO_DEFAULT
        text = re.sub(r"^(\s*)ros_distro: rosbags$", rf"\g<1>ros_distro: {distro}", text, flags=re.M)
        return re.sub(r"^(\s*)compression_mode: (file|message)$", lambda m: m.group(1) + "compression_mode: "
                      + m.group(2).upper(), text, flags=re.M)

    class Rosbag2Writer(Writer):
        STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: Rosbag2McapWriter}

        def close(self) -> None:
            storage = self.storage
            if storage is not None:
                close_storage = storage.close
                storage.close = lambda version, meta: close_storage(version, rosbag2_metadata(meta))
            super().close()
            if self.metapath.is_file():
                tmp = self.metapath.with_suffix(".yaml.tmp")
                tmp.write_text(rosbag2_metadata(self.metapath.read_text()), "utf8")
                tmp.replace(self.metapath)

    _PATCHED["writer"] = Rosbag2Writer
    return Rosbag2Writer


def open_writer(path: Path, storage: str, compression: Compression | None = None):
    """An open rosbag2 v9 writer (rosbags) for `storage` with `compression` (checked first)."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin

    compression = compression or Compression()
    compression.check(storage)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    w = _writer_class()(path, version=9, storage_plugin=plugin)
    if compression.mode != "none":
        w.set_compression(CompressionMode[compression.mode.upper()], CompressionFormat.ZSTD)
    preset = compression.preset if compression.preset not in ("", "none") else None
    if preset:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    w.open()
    if preset:
        try:
            from compression import zstd
        except ImportError:
            from backports import zstd
        lo, hi = zstd.CompressionParameter.compression_level.bounds()
        level = lo if preset == "zstd_fast" else hi       # mcap-cpp: Fastest = min level, Slowest = max
        w.storage.compressor = lambda data: zstd.compress(data, level=level)
    return w


class _WriterThread:
    """Owns the rosbags Writer in one thread (sqlite3 objects must stay in the thread that made
    them) and decouples disk I/O from the DDS callbacks: callbacks only enqueue raw bytes."""

    def __init__(self, path: Path, storage: str, compression: Compression | None = None) -> None:
        self.path, self.storage = path, storage
        self.compression = compression or Compression()
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name="corhda_bag_writer", daemon=True)
        self.error: BaseException | None = None
        self.msgtypes: dict[str, str] = {}

    def open(self) -> None:
        self._thread.start()
        self._call("open")

    def add(self, topic: str, msgtype: str, profiles: Sequence) -> None:
        """Add a connection; `profiles`: the offered QoS (rosbags Qos) to store."""
        self._call("add", topic, msgtype, tuple(profiles))
        self.msgtypes[topic] = msgtype

    def write(self, topic: str, ts: int, data: bytes) -> None:
        self._q.put((("write", topic, ts, data), None))

    def close(self) -> None:
        if self._thread.is_alive():
            self._call("close")
            self._thread.join(timeout=30.0)

    def _call(self, *cmd):
        reply: queue.SimpleQueue = queue.SimpleQueue()
        self._q.put((cmd, reply))
        ok, value = reply.get(timeout=60.0)
        if not ok:
            raise value
        return value

    def _run(self) -> None:
        writer = None
        conns: dict[str, Any] = {}
        while True:
            cmd, reply = self._q.get()
            try:
                if cmd[0] == "write":
                    if writer is not None and self.error is None:
                        writer.write(conns[cmd[1]], cmd[2], cmd[3])
                    continue
                if cmd[0] == "open":
                    writer = open_writer(self.path, self.storage, self.compression)
                elif cmd[0] == "add":
                    _, topic, msgtype, profiles = cmd
                    conns[topic] = writer.add_connection(topic, msgtype, typestore=typestore(),
                                                         offered_qos_profiles=list(profiles))
                elif cmd[0] == "close":
                    if writer is not None:
                        writer.close()
                    reply.put((True, None))
                    return
                reply.put((True, None))
            except Exception as exc:  # noqa: BLE001 - handed to the caller / stop()
                if reply is None:
                    self.error = self.error or exc
                else:
                    reply.put((False, exc))
                    if cmd[0] == "close":
                        return


class BagRecorder:
    """In-process recorder: raw CDR subscriptions on its own node + executor thread.

    recorder = BagRecorder("bags/run1", topics=None)   # None: the /corhda/ contract topics
    recorder.start(); ...; summary = recorder.stop()    # or `with BagRecorder(...) as rec:`

    Topics whose type is not given and not in the contract are subscribed once a publisher
    appears on the graph (polled every `discovery_period_s`); with all_topics=True every graph
    topic is recorded. The bag is always closed (metadata.yaml written) by stop().
    """

    def __init__(self, output: str | os.PathLike, topics: Sequence[str] | None = None, *,
                 all_topics: bool = False, types: Mapping[str, str] | None = None, storage: str = "mcap",
                 context=None, node_name: str = "corhda_bag_recorder", use_sim_time: bool = False,
                 discovery_period_s: float = 0.5, exclude: Sequence[str] = (),
                 compression: Compression | None = None) -> None:
        if storage not in STORAGES:
            raise BagError(f"unknown storage '{storage}': choose one of {', '.join(STORAGES)}")
        self.compression = compression or Compression()
        self.compression.check(storage)
        if discovery_period_s <= 0:
            raise BagError(f"discovery_period_s must be > 0, got {discovery_period_s}")
        self.path = Path(output)
        self.storage = storage
        self.all_topics = bool(all_topics)
        self._wanted = list(dict.fromkeys(topics if topics is not None else
                                          ([] if all_topics else DEFAULT_TOPICS)))
        for t in self._wanted:
            if not t.startswith("/"):
                raise BagError(f"topic '{t}' must be an absolute name starting with '/'")
        self._types = {t: normalize_type(v) for t, v in (types or {}).items()}
        self._exclude = set(exclude)
        self._context = context
        self._node_name = node_name
        self._use_sim_time = bool(use_sim_time)
        self._discovery_s = float(discovery_period_s)
        self._writer = None
        self._node = None
        self._executor = None
        self._thread: threading.Thread | None = None
        self._running = threading.Event()
        self._lock = threading.Lock()
        self._subs: dict[str, Any] = {}
        self._pending: dict[str, tuple[str, Any]] = {}    # subscribed, not yet in the bag: (type, fallback QoS)
        self._counts: dict[str, int] = {}
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self._error: BaseException | None = None
        self._summary: RecordSummary | None = None
        self._drain_s, self._quiet_s = 0.0, 0.3
        self._last_rx = time.monotonic()    # when the newest message reached a callback
        self.drained = 0                    # messages taken after the stop request (stop(drain_s=...))

    # -- lifecycle
    def start(self) -> BagRecorder:
        if self._writer is not None:
            raise BagError("recorder already started")
        import rclpy
        from rclpy.parameter import Parameter

        typestore()  # fail early if corhda_msgs cannot be found
        if self.path.exists():
            raise BagError(f"bag '{self.path}': output exists already, not overwriting")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        writer = _WriterThread(self.path, self.storage, self.compression)
        try:
            writer.open()
        except Exception as exc:
            writer.close()
            raise BagError(f"bag '{self.path}': cannot create ({exc})") from None
        self._writer = writer
        try:
            overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if self._use_sim_time else []
            self._node = rclpy.create_node(self._node_name, context=self._context,
                                           parameter_overrides=overrides,
                                           start_parameter_services=False, enable_rosout=False)
            self._executor = _make_executor(self._context)
            self._executor.add_node(self._node)
            for topic in self._wanted:
                msgtype = self._types.get(topic) or (rc.spec_for(topic).type_name if rc.spec_for(topic) else None)
                if msgtype:
                    self._subscribe(topic, msgtype)
            self._discover()
        except BaseException:
            self._teardown()
            raise
        self._running.set()
        self._thread = threading.Thread(target=self._spin, name=f"{self._node_name}_spin", daemon=True)
        self._thread.start()
        return self

    def stop(self, drain_s: float = 0.0, quiet_s: float = 0.3) -> RecordSummary:
        """Stop spinning, close the bag (writes metadata.yaml) and return what was recorded.

        drain_s > 0: first take what already reached the recorder's queues (a recorder that fell
        behind on a busy machine holds seconds of messages there), until no message came for quiet_s
        or drain_s passed. For a recorder stopped after the publishers (the demo's), so nothing that
        was published is left out; against a live graph it records up to drain_s longer."""
        if self._summary is not None:
            return self._summary
        if drain_s < 0 or quiet_s <= 0:
            raise BagError(f"drain_s must be >= 0 and quiet_s > 0, got {drain_s}, {quiet_s}")
        self._drain_s, self._quiet_s = float(drain_s), float(quiet_s)
        self._running.clear()
        if self._thread is not None:
            self._thread.join(timeout=10.0 + self._drain_s)
        self._teardown()
        if self._error is not None:
            raise BagError(f"bag '{self.path}': recording failed: {self._error}") from self._error
        assert self._summary is not None
        return self._summary

    def __enter__(self) -> BagRecorder:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- status
    @property
    def counts(self) -> dict[str, int]:
        with self._lock:
            return dict(self._counts)

    @property
    def subscribed_topics(self) -> list[str]:
        with self._lock:
            return sorted(self._subs)

    @property
    def recorded_topics(self) -> list[str]:
        """The topics asked for and those subscribed so far."""
        with self._lock:
            return list(dict.fromkeys([*self._wanted, *self._subs]))

    def matched(self, topics: Iterable[str] | None = None) -> bool:
        """True when every (given) subscribed topic has at least one matched publisher."""
        with self._lock:
            subs = dict(self._subs)
        names = list(topics) if topics is not None else self.recorded_topics
        return all(t in subs and subs[t].get_publisher_count() > 0 for t in names)

    # -- internals
    def _subscribe(self, topic: str, msgtype: str) -> None:
        if topic in self._subs or topic in self._exclude:
            return
        msgtype = ensure_type(msgtype)
        cls = ros_message_class(msgtype)
        qos = _subscribe_qos(self._node, topic)
        spec = rc.spec_for(topic)
        self._pending[topic] = (msgtype, _qos_from_spec(spec) if spec is not None else qos)
        with self._lock:
            self._counts[topic] = 0
        clock = self._node.get_clock() if self._use_sim_time else None
        writer = self._writer

        def callback(data: bytes, topic=topic) -> None:
            self._last_rx = time.monotonic()
            if not self._running.is_set():
                self.drained += 1
            ts = clock.now().nanoseconds if clock is not None else time.time_ns()
            if clock is not None and ts == 0:
                return                   # rosbag2 --use-sim-time: nothing is written before the first /clock
            if topic in self._pending and not self._add_connection(topic):
                return
            writer.write(topic, ts, data)
            with self._lock:
                self._counts[topic] += 1
                if self._first_ns is None:
                    self._first_ns = ts
                self._last_ns = ts

        # no message_lost event handler: with rclpy's EventsExecutor it hung the recorder of a realtime
        # graph (nothing written, SIGKILLed at stop); the report names a loss from the tick numbers
        sub = self._node.create_subscription(cls, topic, callback, qos, raw=True)
        with self._lock:
            self._subs[topic] = sub

    def _add_connection(self, topic: str) -> bool:
        """Add the topic to the bag with its publishers' offered QoS (as rosbag2 does): at its first
        message, or at stop for a topic that got none (the contract's QoS if no publisher is seen)."""
        msgtype, fallback_qos = self._pending.pop(topic)
        try:
            profiles = offered_qos_profiles(self._node, topic, fallback_qos) if self._node is not None \
                else [_to_bag_qos(fallback_qos)]
            self._writer.add(topic, msgtype, profiles)
        except Exception as exc:  # noqa: BLE001 - reported by stop()
            self._exclude.add(topic)
            self._error = self._error or BagError(f"bag '{self.path}': cannot add topic {topic} [{msgtype}]: {exc}")
            return False
        return True

    def _discover(self) -> None:
        pending = [t for t in self._wanted if t not in self._subs]
        if not pending and not self.all_topics:
            return
        graph = dict(self._node.get_topic_names_and_types())
        names = list(graph) if self.all_topics else pending
        for topic in names:
            if topic in self._subs or topic in self._exclude or topic not in graph:
                continue
            msgtype = self._types.get(topic) or (graph[topic][0] if graph[topic] else None)
            if msgtype:
                try:
                    self._subscribe(topic, msgtype)
                except BagError as exc:
                    self._exclude.add(topic)
                    self._node.get_logger().warning(f"not recording {topic}: {exc}")

    def _spin(self) -> None:
        next_discovery = time.monotonic() + self._discovery_s
        try:
            while self._running.is_set() and self._context_ok():
                self._executor.spin_once(timeout_sec=0.05)
                now = time.monotonic()
                if now >= next_discovery:
                    next_discovery = now + self._discovery_s
                    self._discover()
            deadline = time.monotonic() + self._drain_s
            while self._drain_s and self._context_ok() and time.monotonic() < deadline \
                    and time.monotonic() - self._last_rx < self._quiet_s:
                self._executor.spin_once(timeout_sec=0.05)
        except Exception as exc:  # noqa: BLE001 - reported by stop()
            if self._context_ok():
                self._error = exc

    def _context_ok(self) -> bool:
        ctx = self._context
        if ctx is None:
            from rclpy.utilities import get_default_context

            ctx = get_default_context()
        return ctx.ok()

    def _teardown(self) -> None:
        if self._writer is not None:
            for topic in list(self._pending):    # subscribed but silent: in the bag with 0 messages
                self._add_connection(topic)
        if self._executor is not None:
            with contextlib.suppress(Exception):
                self._executor.shutdown(timeout_sec=1.0)
            self._executor = None
        if self._node is not None:
            with contextlib.suppress(Exception):
                self._node.destroy_node()
            self._node = None
        writer, self._writer = self._writer, None
        with self._lock:
            self._summary = RecordSummary(str(self.path), self.storage, dict(self._counts),
                                          dict(writer.msgtypes) if writer else {},
                                          ((self._last_ns or 0) - (self._first_ns or 0)) / 1e9, self.drained)
        if writer is not None:
            try:
                writer.close()   # drains the queue, writes metadata.yaml
            except Exception as exc:
                raise BagError(f"bag '{self.path}': closing failed: {exc}") from None
            with contextlib.suppress(OSError):
                (self.path / RECORDING_FILE).write_text(json.dumps(
                    {"counts": self._summary.counts}, indent=1, sort_keys=True))
            if writer.error is not None and self._error is None:
                self._error = writer.error


def _make_executor(context):
    """EventsExecutor (about a third of the CPU per callback, platform.md §5) where available."""
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    except Exception:  # noqa: BLE001 - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)


@contextlib.contextmanager
def _own_context(context):
    """Use the given rclpy context, or initialise a private one (no rclpy signal handlers)."""
    if context is not None:
        yield context
        return
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield ctx
    finally:
        with contextlib.suppress(Exception):
            rclpy.shutdown(context=ctx)


def record(output: str | os.PathLike, topics: Sequence[str] | None = None, *, duration_s: float | None = None,
           stop_event: threading.Event | SignalFlag | None = None, all_topics: bool = False,
           types: Mapping[str, str] | None = None, storage: str = "mcap", context=None,
           use_sim_time: bool = False, on_progress: Callable[[BagRecorder], None] | None = None,
           progress_period_s: float = 1.0, compression: Compression | None = None,
           drain_s: float = 0.0) -> RecordSummary:
    """Record until `stop_event` is set or `duration_s` elapses (blocking); the bag is always closed.
    drain_s: see BagRecorder.stop."""
    if duration_s is not None and duration_s <= 0:
        raise BagError(f"duration must be > 0 s, got {duration_s}")
    stop_event = stop_event or threading.Event()
    with _own_context(context) as ctx:
        rec = BagRecorder(output, topics, all_topics=all_topics, types=types, storage=storage, context=ctx,
                          use_sim_time=use_sim_time, compression=compression)
        rec.start()
        try:
            t_end = None if duration_s is None else time.monotonic() + duration_s
            next_progress = time.monotonic() + progress_period_s
            while not stop_event.is_set() and ctx.ok():
                now = time.monotonic()
                if t_end is not None and now >= t_end:
                    break
                if on_progress is not None and now >= next_progress:
                    next_progress = now + progress_period_s
                    on_progress(rec)
                stop_event.wait(0.05 if t_end is None else max(0.0, min(0.05, t_end - now)))
        finally:
            summary = rec.stop(drain_s=drain_s)
    return summary


# --------------------------------------------------------------------------- playing

@dataclass
class PlaySummary:
    path: str
    published: dict[str, int] = field(default_factory=dict)
    loops: int = 0
    unmatched_topics: list[str] = field(default_factory=list)
    late_p99_ms: float = 0.0
    late_max_ms: float = 0.0
    interrupted: bool = False

    @property
    def total(self) -> int:
        return sum(self.published.values())

    def as_dict(self) -> dict:
        return {"path": self.path, "total": self.total, "published": dict(self.published), "loops": self.loops,
                "unmatched_topics": list(self.unmatched_topics), "late_p99_ms": self.late_p99_ms,
                "late_max_ms": self.late_max_ms, "interrupted": self.interrupted}


def play(path: str | os.PathLike, *, rate: float = 1.0, loop: bool = False, topics: Sequence[str] | None = None,
         start_offset_s: float = 0.0, stop_event: threading.Event | SignalFlag | None = None, context=None,
         wait_for_subscribers_s: float = 5.0, settle_s: float = _SETTLE_S,
         node_name: str = "corhda_bag_player", clock_hz: float = 0.0, delay_s: float = 0.0) -> PlaySummary:
    """Publish the bag's raw messages at their recorded timing / rate (blocking).

    Before the first message it waits up to `wait_for_subscribers_s` until every publisher has
    a matched subscriber, then `settle_s` more (the reliable-resend delay after discovery, platform.md
    §3). Topics still unmatched are reported in the summary (and still played).

    Refused (BagError, nothing published): a bag whose metadata.yaml disagrees with its storage,
    topics not in the bag, a start offset at or beyond the bag's last message, non-finite or
    non-positive rate, negative or non-finite waits.
    """
    import math

    if not (math.isfinite(rate) and rate > 0):
        raise BagError(f"rate must be finite and > 0, got {rate}")
    if not (math.isfinite(start_offset_s) and start_offset_s >= 0):
        raise BagError(f"start offset must be finite and >= 0 s, got {start_offset_s}")
    if not (math.isfinite(clock_hz) and clock_hz >= 0):
        raise BagError(f"clock rate must be finite and >= 0 Hz, got {clock_hz}")
    for name, val in (("wait for subscribers", wait_for_subscribers_s), ("settle time", settle_s),
                      ("delay", delay_s)):
        if not (math.isfinite(val) and val >= 0):
            raise BagError(f"{name} must be finite and >= 0 s, got {val}")
    bag = _bag_dir(path)
    bi = info(bag)
    if bi.mismatches:
        raise _mismatch_error(bag, list(bi.mismatches))
    selected = {t.name: t for t in bi.topics if topics is None or t.name in set(topics)}
    conns = {n: t for n, t in selected.items() if t.count > 0}   # nothing to publish on empty topics
    missing = sorted(set(topics or ()) - set(selected))
    if missing:
        raise BagError(f"bag '{bag}': requested topics not in the bag: {missing} (it has: "
                       f"{[t.name for t in bi.topics]})")
    if bi.message_count and start_offset_s * 1e9 >= bi.end_ns - bi.start_ns:
        raise BagError(f"bag '{bag}': start offset {start_offset_s:g} s is at or beyond its last message "
                       f"({(bi.end_ns - 1 - bi.start_ns) / 1e9:.3f} s after the first)")
    with open_bag(bag) as reader:
        stored_qos = {c.topic: list(c.ext.offered_qos_profiles) for c in reader.connections}
    stop_event = stop_event or threading.Event()
    summary = PlaySummary(str(bag), {t: 0 for t in conns})
    start_ns = bi.start_ns + int(round(start_offset_s * 1e9))
    late: list[float] = []
    import rclpy

    with _own_context(context) as ctx:
        node = rclpy.create_node(node_name, context=ctx, start_parameter_services=False, enable_rosout=False)
        try:
            pubs = {}
            for t in conns.values():
                cls = ros_message_class(t.msgtype)
                spec = rc.spec_for(t.name)
                qos = _qos_from_spec(spec) if spec is not None else _from_bag_qos(stored_qos.get(t.name, ()))
                pubs[t.name] = node.create_publisher(cls, t.name, qos)
            deadline = time.monotonic() + max(0.0, wait_for_subscribers_s)
            while time.monotonic() < deadline and not stop_event.is_set() and ctx.ok():
                if all(p.get_subscription_count() > 0 for p in pubs.values()):
                    break
                time.sleep(0.02)
            summary.unmatched_topics = sorted(t for t, p in pubs.items() if p.get_subscription_count() == 0)
            if len(summary.unmatched_topics) < len(pubs):
                stop_event.wait(settle_s)
            clock = _BagClock(node, start_ns, rate, clock_hz, stop_event) if clock_hz > 0 else None
            try:
                while not stop_event.is_set() and ctx.ok():
                    if delay_s > 0 and stop_event.wait(delay_s):
                        break
                    it = read_raw(bag, list(conns), start_ns=start_ns)
                    first = next(it, None)  # open the storage before the clock starts
                    if first is None:
                        break
                    wall0 = time.monotonic()
                    if clock is not None:
                        clock.run_from(wall0)
                    for topic, _msgtype, ts, data in itertools.chain((first,), it):
                        target = wall0 + (ts - start_ns) / 1e9 / rate
                        if _sleep_until(target, stop_event):
                            break
                        late.append(time.monotonic() - target)
                        pubs[topic].publish(data)
                        summary.published[topic] += 1
                    if clock is not None:
                        clock.hold()
                    if stop_event.is_set():
                        break
                    summary.loops += 1
                    if not loop:
                        break
            finally:
                if clock is not None:
                    clock.close()
            summary.interrupted = stop_event.is_set() or not ctx.ok()
            time.sleep(0.05)  # let reliable writers hand out the last samples before the node goes
        finally:
            with contextlib.suppress(Exception):
                node.destroy_node()
    if late:
        import numpy as np

        arr = np.asarray(late) * 1e3
        summary.late_p99_ms = float(np.percentile(arr, 99))
        summary.late_max_ms = float(arr.max())
    return summary


class _BagClock:
    """/clock of `ros2 bag play --clock HZ`: the bag time of the player, published from a thread at HZ."""

    def __init__(self, node, start_ns: int, rate: float, hz: float, stop_event: threading.Event | SignalFlag) -> None:
        from rosgraph_msgs.msg import Clock

        from corhda_ros.ros_qos import qos_for

        self._msg_cls, self._start_ns, self._rate, self._period = Clock, int(start_ns), float(rate), 1.0 / hz
        self._pub = node.create_publisher(Clock, rc.CLOCK.name, qos_for(rc.CLOCK))
        self._lock = threading.Lock()
        self._wall0: float | None = None     # None: held at self._held_ns
        self._held_ns = self._start_ns
        self._done = threading.Event()
        self._stop = stop_event
        self._thread = threading.Thread(target=self._run, name="corhda_bag_clock", daemon=True)
        self._thread.start()

    def now_ns(self) -> int:
        with self._lock:
            if self._wall0 is None:
                return self._held_ns
            return self._start_ns + int((time.monotonic() - self._wall0) * self._rate * 1e9)

    def run_from(self, wall0: float) -> None:
        with self._lock:
            self._wall0 = wall0

    def hold(self) -> None:
        now = self.now_ns()
        with self._lock:
            self._wall0, self._held_ns = None, now

    def close(self) -> None:
        self._done.set()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        while not self._done.is_set() and not self._stop.is_set():
            ns = self.now_ns()
            msg = self._msg_cls()
            msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
            with contextlib.suppress(Exception):
                self._pub.publish(msg)
            self._done.wait(self._period)


def _sleep_until(target: float, stop_event: threading.Event | SignalFlag) -> bool:
    """Sleep to `target` (monotonic s), busy-waiting the last ms; True if stopped meanwhile."""
    while True:
        dt = target - time.monotonic()
        if dt <= 0:
            return stop_event.is_set()
        if dt > 0.002:
            if stop_event.wait(min(dt - 0.001, 0.1)):
                return True
        else:
            time.sleep(0)


# --------------------------------------------------------------------------- CLI

def unsupported(flag: str) -> str:
    return f"{flag} is not supported by the CORHDA fallback"


class _Refuse(argparse.Action):
    """Parses a real ros2cli flag only to refuse it by name (never silently ignored): one line on
    stderr naming the flag, exit code 2."""

    def __init__(self, option_strings, dest, nargs=None, **kwargs) -> None:
        kwargs.pop("default", None)
        super().__init__(option_strings, dest, nargs=nargs, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        parser.exit(2, f"{parser.prog}: {unsupported(option_string or self.dest)}\n")


def refuse_flags(parser: argparse.ArgumentParser, flags: Sequence[tuple[tuple[str, ...], bool]],
                 why: str = "") -> None:
    """Declare real ros2cli flags this fallback refuses: ((names...), takes_value)."""
    for names, takes_value in flags:
        parser.add_argument(*names, action=_Refuse, nargs="*" if takes_value else 0,
                            help=f"(not supported by the CORHDA fallback{': ' + why if why else ''})")


def add_compression_arguments(parser: argparse.ArgumentParser) -> None:
    """rosbag2's compression options (ros2bag/verb/record.py and its MCAP plugin's presets)."""
    parser.add_argument("--compression-mode", choices=COMPRESSION_MODES, default="none",
                        help="Choose mode of compression for the storage. Default: %(default)s.")
    parser.add_argument("--compression-format", choices=COMPRESSION_FORMATS, default="",
                        help="Choose the compression format/algorithm. Has no effect if no compression mode is "
                             "chosen. Default: %(default)s.")
    parser.add_argument("--storage-preset-profile", choices=MCAP_PRESETS, default="",
                        help="MCAP: zstd_fast / zstd_small compress every chunk (rosbag2's MCAP presets).")


def compression_from_args(args: argparse.Namespace) -> Compression:
    return Compression(args.compression_mode, args.compression_format, args.storage_preset_profile)


# rosbag2 (Jazzy) `ros2 bag record` flags this fallback does not implement: refused by name
_RECORD_REFUSED = (
    (("-d", "--max-bag-duration"), True),    # rosbag2: SPLIT the bag every S seconds (no splitting here)
    (("-b", "--max-bag-size"), True),
    (("--services",), True), (("--all-services",), False), (("--topic-types",), True),
    (("-e", "--regex"), True), (("--exclude-regex",), True), (("--exclude-topic-types",), True),
    (("--exclude-topics",), True), (("--exclude-services",), True), (("--include-unpublished-topics",), False),
    (("--include-hidden-topics",), False), (("--no-discovery",), False), (("--ignore-leaf-topics",), False),
    (("--qos-profile-overrides-path",), True), (("-f", "--serialization-format"), True),
    (("--max-cache-size",), True), (("--start-paused",), False), (("--custom-data",), True),
    (("--snapshot-mode",), False), (("--log-level",), True), (("--storage-config-file",), True),
    (("--compression-queue-size",), True), (("--compression-threads",), True),
    (("--compression-threads-priority",), True),
)
_PLAY_REFUSED = (
    (("--read-ahead-queue-size",), True), (("--services",), True), (("--exclude-services",), True),
    (("--qos-profile-overrides-path",), True), (("--remap", "-m"), True), (("--storage-config-file",), True),
    (("--clock-topics",), True), (("--clock-topics-all",), False), (("--playback-duration",), True),
    (("--playback-until-sec",), True), (("--playback-until-nsec",), True), (("-p", "--start-paused"), False),
    (("--wait-for-all-acked",), True), (("--publish-service-requests",), False),
    (("--service-requests-source",), True), (("--log-level",), True),
)


def _positive_int(text: str) -> int:
    v = int(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {v}")
    return v


def _float_at_least(lo: float, strict: bool):
    def parse(text: str) -> float:
        import math

        v = float(text)
        if not math.isfinite(v) or v < lo or (strict and v == lo):
            raise argparse.ArgumentTypeError(f"must be {'>' if strict else '>='} {lo:g}, got {text}")
        return v

    return parse


@contextlib.contextmanager
def _stop_on_signals(flag: SignalFlag):
    """SIGINT/SIGTERM set `flag` (so the bag is closed properly) instead of raising."""
    old = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, flag.set)
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _cmd_record(args: argparse.Namespace) -> int:
    out = args.output or default_output_name()
    topics = list(args.topics or args.topics_positional or [])
    every = args.all or args.all_topics
    if every and topics:                    # rosbag2's warning, then every topic
        print("[WARN] [ros2bag]: --all or --all-topics will override --topics", file=sys.stderr)
        topics = []
    if os.path.isdir(out):
        print(f"[ERROR] [ros2bag]: Output folder '{out}' already exists.", file=sys.stderr)
        return 1
    stop = SignalFlag()
    try:
        compression = compression_from_args(args)
        compression.check(args.storage)
        with _stop_on_signals(stop):
            what = "all topics" if every else ", ".join(topics or DEFAULT_TOPICS)
            print(f"[bag record] recording {what} to {out} ({args.storage}); Ctrl-C to stop", flush=True)

            def progress(rec: BagRecorder) -> None:
                if args.verbose:
                    print(f"[bag record] {sum(rec.counts.values())} messages", flush=True)

            with _own_context(None) as ctx:
                rec = BagRecorder(out, topics or None, all_topics=every, storage=args.storage, context=ctx,
                                  node_name=args.node_name, use_sim_time=args.use_sim_time,
                                  discovery_period_s=args.polling_interval / 1000.0, compression=compression)
                rec.start()
                try:
                    t_end = None if args.stop_after is None else time.monotonic() + args.stop_after
                    next_progress = time.monotonic() + 1.0
                    while not stop.is_set() and ctx.ok() and (t_end is None or time.monotonic() < t_end):
                        if time.monotonic() >= next_progress:
                            next_progress += 1.0
                            progress(rec)
                        stop.wait(0.05)
                finally:
                    summary = rec.stop()
    except BagError as exc:
        print(f"bag record: {exc}", file=sys.stderr)
        return 1
    print(f"[bag record] wrote {summary.total} messages in {summary.duration_s:.3f} s to {summary.path}",
          flush=True)
    for topic, n in sorted(summary.counts.items()):
        print(f"  {topic}: {n}")
    return 0


def _play_selection(bag: str, args: argparse.Namespace) -> list[str] | None:
    """rosbag2's topic filter: --topics or --regex (union), minus --exclude-topics / --exclude-regex."""
    if not (args.topics or args.regex or args.exclude_topics or args.exclude_regex):
        return None
    names = [t.name for t in info(bag).topics]
    missing = sorted(set(args.topics or ()) - set(names))
    if missing:
        raise BagError(f"bag '{bag}': requested topics not in the bag: {missing} (it has: {names})")
    keep = [n for n in names if (not (args.topics or args.regex)) or n in (args.topics or ())
            or (args.regex and re.search(args.regex, n))]
    keep = [n for n in keep if n not in (args.exclude_topics or ())
            and not (args.exclude_regex and re.search(args.exclude_regex, n))]
    if not keep:
        raise BagError(f"bag '{bag}': the topic filters select no topic (it has: {names})")
    return keep


def _check_storage(bag: str, storage: str | None) -> None:
    """`-s/--storage` of play/info: the bag must be of that storage (it is detected from the files)."""
    if storage:
        found = info(bag).storage
        if found != storage:
            raise BagError(f"bag '{bag}' is stored as {found}, not {storage}")


def _cmd_play(args: argparse.Namespace) -> int:
    stop = SignalFlag()
    try:
        _check_storage(args.bag, args.storage)
        for pattern in (args.regex, args.exclude_regex):
            if pattern:
                try:
                    re.compile(pattern)
                except re.error as exc:
                    raise BagError(f"bad regular expression '{pattern}': {exc}") from None
        selection = _play_selection(args.bag, args)
        with _stop_on_signals(stop):
            s = play(args.bag, rate=args.rate, loop=args.loop, topics=selection,
                     start_offset_s=args.start_offset, stop_event=stop,
                     wait_for_subscribers_s=args.wait_for_subscribers, clock_hz=args.clock, delay_s=args.delay)
    except BagError as exc:
        print(f"bag play: {exc}", file=sys.stderr)
        return 1
    if s.unmatched_topics:
        print(f"[bag play] no subscriber matched on: {', '.join(s.unmatched_topics)}")
    state = "interrupted" if s.interrupted else "done"
    print(f"[bag play] {state}: published {s.total} messages ({s.loops} full pass(es)), "
          f"lateness p99 {s.late_p99_ms:.2f} ms, max {s.late_max_ms:.2f} ms", flush=True)
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    try:
        bi = info(args.bag)
        _check_storage(args.bag, args.storage)
    except BagError as exc:
        print(f"bag info: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(bi.as_dict(), indent=2))
    elif args.topic_name:
        for t in bi.topics:
            print(t.name)
    else:
        print(format_info(bi))
    if bi.mismatches:                # the storage's contents were shown: say so, and fail
        print(f"bag info: warning: {_mismatch_error(Path(bi.path), list(bi.mismatches))}; shown: what the storage "
              "holds", file=sys.stderr)
        return 1
    return 0


def _cmd_reindex(args: argparse.Namespace) -> int:
    from .bag_reindex import reindex

    try:
        summary = reindex(args.bag, storage=args.storage)
    except BagError as exc:
        print(f"bag reindex: {exc}", file=sys.stderr)
        return 1
    print(f"[bag reindex] {summary.path}: metadata.yaml written ({summary.storage}, {summary.total} messages)")
    for line in summary.lines():
        print(f"  {line}")
    for topic, n in sorted(summary.counts.items()):
        print(f"  {topic}: {n}")
    return 0


_EXT = "(CORHDA extension, not in rosbag2)"


def add_bag_verbs(parser: argparse.ArgumentParser) -> None:
    """record / play / info / reindex sub-commands on `parser` (shared by `ros2 bag` and `corhda bag`).

    The flags keep rosbag2 Jazzy's names and meanings (ros2bag/verb/*.py); rosbag2 flags that are
    not implemented here are refused by name; CORHDA additions say so in their help."""
    verbs = parser.add_subparsers(dest="bag_verb", metavar="{record,play,info,reindex}")
    verbs.required = True
    r = verbs.add_parser("record", help="record topics (raw CDR) into a rosbag2 bag")
    r.add_argument("-o", "--output", help="Destination of the bagfile to create, defaults to a timestamped "
                                          "folder in the current directory.")
    r.add_argument("-s", "--storage", choices=STORAGES, default="mcap",
                   help="Storage identifier to be used, defaults to '%(default)s'.")
    group = r.add_mutually_exclusive_group()
    group.add_argument("topics_positional", nargs="*", default=[], metavar="[Topic ...]",
                       help="Space-delimited list of topics to record. (deprecated)")
    group.add_argument("--topics", nargs="+", default=[], metavar="Topic",
                       help="Space-delimited list of topics to record (default here: the contract topics "
                            f"{' '.join(DEFAULT_TOPICS)}).")
    r.add_argument("-a", "--all", action="store_true", help="Record all topics (this fallback records no services).")
    r.add_argument("--all-topics", action="store_true", help="Record all topics.")
    r.add_argument("-p", "--polling-interval", type=_positive_int, default=100,
                   help="Time in ms to wait between querying available topics for recording.")
    r.add_argument("--use-sim-time", action="store_true",
                   help="Use simulation time for message timestamps by subscribing to the /clock topic. Until "
                        "first /clock message is received, no messages will be written to bag.")
    r.add_argument("--node-name", default="rosbag2_recorder", help="Specify the recorder node name.")
    r.add_argument("--disable-keyboard-controls", action="store_true",
                   help="disables keyboard controls for recorder (this fallback has none)")
    add_compression_arguments(r)
    r.add_argument("--stop-after", type=_float_at_least(0.0, True), default=None, metavar="S",
                   help="stop recording after S wall seconds " + _EXT + "; rosbag2 stops on Ctrl-C only")
    r.add_argument("-v", "--verbose", action="store_true", help="print message counts every second " + _EXT)
    refuse_flags(r, _RECORD_REFUSED)
    r.set_defaults(handler=_cmd_record)
    p = verbs.add_parser("play", help="publish a bag at its recorded timing")
    p.add_argument("bag", help="Bag to open")
    p.add_argument("-s", "--storage", choices=STORAGES, default=None,
                   help="Storage implementation of bag (detected from the files).")
    p.add_argument("-r", "--rate", type=float, default=1.0,
                   help="rate at which to play back messages. Valid range > 0.0.")
    p.add_argument("--topics", nargs="+", default=[], metavar="topic", help="Space-delimited list of topics to play.")
    p.add_argument("-e", "--regex", default="", help="Play only topics matches with regular expression.")
    p.add_argument("-x", "--exclude-regex", default="", help="regular expressions to exclude topics from replay.")
    p.add_argument("--exclude-topics", nargs="+", default=[], metavar="topic",
                   help="Space-delimited list of topics not to play.")
    p.add_argument("-l", "--loop", action="store_true", help="enables loop playback")
    p.add_argument("--clock", type=float, nargs="?", const=40.0, default=0.0, metavar="HZ",
                   help="Publish to /clock at a specific frequency in Hz (default 40 when given without a value), "
                        "to act as a ROS Time Source. Defaults to not publishing.")
    p.add_argument("-d", "--delay", type=float, default=0.0,
                   help="Sleep duration before play (each loop), in seconds. Negative durations invalid.")
    p.add_argument("--start-offset", type=float, default=0.0,
                   help="Start the playback player this many seconds into the bag file.")
    p.add_argument("--disable-keyboard-controls", action="store_true",
                   help="disables keyboard controls for playback (this fallback has none)")
    p.add_argument("--disable-loan-message", action="store_true",
                   help="Disable to publish as loaned message (this fallback never loans)")
    p.add_argument("--wait-for-subscribers", type=float, default=5.0, metavar="S",
                   help="wait up to S seconds for every topic to have a subscriber " + _EXT)
    refuse_flags(p, _PLAY_REFUSED)
    p.set_defaults(handler=_cmd_play)
    i = verbs.add_parser("info", help="Print information about a bag to the screen.")
    i.add_argument("bag", help="Bag to open")
    i.add_argument("-s", "--storage", choices=STORAGES, default=None,
                   help="Storage implementation of bag (detected from the files).")
    i.add_argument("-t", "--topic-name", action="store_true", help="Only display topic names.")
    i.add_argument("--json", action="store_true", help="machine-readable output " + _EXT)
    refuse_flags(i, ((("-v", "--verbose"), False),), "no service events are recorded here")
    i.set_defaults(handler=_cmd_info)
    x = verbs.add_parser("reindex", help="rebuild metadata.yaml from the storage files (salvages a killed MCAP)",
                         description="Reconstruct metadata.yaml of a bag directory from its storage files, like "
                                     "rosbag2's reindex; an MCAP without summary/footer (recorder killed) or with "
                                     "garbage at its end is first rewritten with every complete message, the "
                                     "damaged original kept as NAME.orig.")
    x.add_argument("bag", help="bag directory")
    x.add_argument("-s", "--storage", choices=STORAGES, default=None,
                   help="storage of the bag (default: detected from the files)")
    x.set_defaults(handler=_cmd_reindex)


_ROSBAG2_VERBS_NOT_HERE = ("burst", "convert", "list")


def ros2_bag_main(argv: Sequence[str]) -> int:
    """`ros2 bag record|play|info|reindex ...` of the ros2cli fallback."""
    argv = list(argv)
    if argv and argv[0] in _ROSBAG2_VERBS_NOT_HERE:
        print(f"ros2 bag: {unsupported(repr('ros2 bag ' + argv[0]))}", file=sys.stderr)
        return 2
    parser = argparse.ArgumentParser(prog="ros2 bag", description="rosbag2 verbs (CORHDA fallback on rosbags)")
    add_bag_verbs(parser)
    return run_parser(parser, argv)


def run_parser(parser: argparse.ArgumentParser, argv: Sequence[str]) -> int:
    """Parse and run `args.handler` (argparse errors and refused flags: their rc, no traceback)."""
    try:
        args = parser.parse_args(list(argv))
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        return 130
