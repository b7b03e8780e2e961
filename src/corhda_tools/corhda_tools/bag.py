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
import importlib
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

from corhda_kinematics import ros_contract as rc

STORAGES = ("mcap", "sqlite3")
DEFAULT_TOPICS: tuple[str, ...] = tuple(t.name for t in rc.ALL_TOPICS if t.name.startswith("/corhda/"))
CONTRACT: dict[str, rc.TopicSpec] = {t.name: t for t in rc.ALL_TOPICS}
_SETTLE_S = 0.5          # platform.md §3: wait ~0.5 s after matching before replaying
_SRC_MSG_DIR = Path(__file__).resolve().parents[2] / "corhda_msgs" / "msg"


class BagError(RuntimeError):
    """A bag cannot be written, read or played; the message names the path and the problem."""


# --------------------------------------------------------------------------- type store

def _package_msg_dir(package: str) -> Path | None:
    """share/<package>/msg through the ament index; the source tree for corhda_msgs."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            d = Path(get_package_share_directory(package)) / "msg"
            if d.is_dir():
                return d
        except (PackageNotFoundError, ValueError, LookupError):
            pass
    except ImportError:  # pragma: no cover - ament_index_python ships with the ROS wheels
        pass
    if package == "corhda_msgs" and _SRC_MSG_DIR.is_dir():
        return _SRC_MSG_DIR
    return None


_FIELD_TYPE = re.compile(r"^\s*([A-Za-z_][\w]*/(?:msg/)?[A-Za-z_]\w*)")


def _register_package(store, package: str, seen: set[str] | None = None) -> bool:
    """Register every .msg of `package` (and the packages its fields reference) in `store`."""
    from rosbags.typesys import get_types_from_msg

    seen = set() if seen is None else seen
    if package in seen:
        return True
    seen.add(package)
    msg_dir = _package_msg_dir(package)
    if msg_dir is None:
        return False
    types: dict = {}
    deps: set[str] = set()
    for f in sorted(msg_dir.glob("*.msg")):
        text = f.read_text()
        types.update(get_types_from_msg(text, f"{package}/msg/{f.stem}"))
        for line in text.splitlines():
            m = _FIELD_TYPE.match(line.split("#", 1)[0])
            if m:
                deps.add(m.group(1).split("/", 1)[0])
    for dep in sorted(deps - {package}):
        if not any(name.startswith(dep + "/") for name in store.types):
            _register_package(store, dep, seen)
    new = {k: v for k, v in types.items() if k not in store.types}
    if new:
        store.register(new)
    return True


_STORE = None
_STORE_LOCK = threading.Lock()


def typestore():
    """The shared rosbags typestore: ROS 2 Jazzy built-ins + corhda_msgs (registered once)."""
    global _STORE
    with _STORE_LOCK:
        if _STORE is None:
            from rosbags.typesys import Stores, get_typestore

            store = get_typestore(Stores.ROS2_JAZZY)
            if not _register_package(store, "corhda_msgs"):
                raise BagError("corhda_msgs .msg files not found (neither share/corhda_msgs/msg through the "
                               f"ament index nor {_SRC_MSG_DIR}); source the workspace (tools/env.sh)")
            _STORE = store
        return _STORE


def normalize_type(msgtype: str) -> str:
    """'pkg/Name' or 'pkg/msg/Name' -> 'pkg/msg/Name'."""
    parts = msgtype.strip().split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and all(parts) and parts[1] == "msg":
        return msgtype.strip()
    raise BagError(f"bad message type '{msgtype}': expected 'package/msg/Name' or 'package/Name'")


def ensure_type(msgtype: str, store=None) -> str:
    """Make sure `msgtype` is in the typestore (registering its package's .msg files)."""
    store = typestore() if store is None else store
    msgtype = normalize_type(msgtype)
    if msgtype not in store.types:
        with _STORE_LOCK:
            _register_package(store, msgtype.split("/", 1)[0])
        if msgtype not in store.types:
            raise BagError(f"message type '{msgtype}' is unknown: no .msg definition found through the ament "
                           "index (is its package built and sourced?)")
    return msgtype


def ros_message_class(msgtype: str):
    """The rclpy (rosidl-generated) Python class of 'pkg/msg/Name'."""
    pkg, _, name = normalize_type(msgtype).split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError) as exc:
        raise BagError(f"message type '{msgtype}' has no Python bindings here ({exc}); "
                       "build and source the workspace (tools/env.sh)") from exc


# --------------------------------------------------------------------------- QoS helpers

def _qos_from_spec(spec: rc.TopicSpec):
    from corhda_kinematics.ros_qos import qos_for

    return qos_for(spec)


def _rclpy_qos(reliable: bool, transient_local: bool, depth: int):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(1, int(depth)),
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                      else DurabilityPolicy.VOLATILE)


def _to_bag_qos(qos):
    """rclpy QoSProfile -> rosbags Qos (zero durations = rmw default, as rosbag2 reads them)."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, int(qos.depth),
               QosReliability.RELIABLE if qos.reliability == ReliabilityPolicy.RELIABLE
               else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
               else QosDurability.VOLATILE,
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)


def _from_bag_qos(profiles: Sequence) -> Any:
    """The playback QoS for a topic outside the contract, from its stored offered QoS."""
    from rosbags.interfaces import QosDurability, QosReliability

    if not profiles:
        return _rclpy_qos(True, False, 10)
    q = profiles[0]
    return _rclpy_qos(q.reliability != QosReliability.BEST_EFFORT,
                      q.durability == QosDurability.TRANSIENT_LOCAL, q.depth or 10)


def _subscribe_qos(node, topic: str):
    """Contract QoS for contract topics; otherwise adapted to the publishers seen on the graph."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    spec = CONTRACT.get(topic)
    if spec is not None:
        # the contract's reliability/durability; a deeper queue so bursts are not dropped
        return _rclpy_qos(spec.reliable, spec.transient_local, max(spec.depth, 2000))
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

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) / 1e9

    def as_dict(self) -> dict:
        return {"path": self.path, "storage": self.storage, "version": self.version,
                "size_bytes": self.size_bytes, "duration_s": self.duration_s, "start_ns": self.start_ns,
                "end_ns": self.end_ns, "message_count": self.message_count,
                "topics": [t.__dict__ for t in self.topics], "metadata_mismatches": list(self.mismatches)}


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
                               for (t, ty), (n, c) in sorted(agg.items()))
                count = sum(int(st.metadata.message_count) for st in storages)
                start = min((int(st.metadata.start_time) for st in storages if st.metadata.message_count), default=0)
                end = max((int(st.metadata.end_time) for st in storages if st.metadata.message_count), default=0)
            else:
                topics = tuple(
                    TopicInfo(c.topic, c.msgtype, int(c.msgcount), c.ext.serialization_format, c.digest or "")
                    for c in sorted(reader.connections, key=lambda c: c.topic))
                count = int(reader.message_count)
                start = int(reader.start_time) if count else 0
                end = int(reader.end_time) if count else 0
        except Exception as exc:
            raise _bag_error(bag, exc, "read the metadata") from None
    return BagInfo(str(bag), storage, version, sum(f.stat().st_size for f in files), start, end, count, topics,
                   mismatches)


def _metadata_yaml(bag: Path) -> dict:
    import yaml

    meta = bag / "metadata.yaml" if bag.is_dir() else None
    if meta is None or not meta.is_file():
        return {}
    data = yaml.safe_load(meta.read_text()) or {}
    return data.get("rosbag2_bagfile_information", {}) if isinstance(data, dict) else {}


def format_info(bi: BagInfo) -> str:
    def stamp(ns: int) -> str:
        if not ns:
            return "-"
        return _dt.datetime.fromtimestamp(ns / 1e9).strftime("%b %d %Y %H:%M:%S.%f")[:-3] + f" ({ns / 1e9:.9f})"

    w = max([len(t.name) for t in bi.topics] + [5])
    tw = max([len(t.msgtype) for t in bi.topics] + [4])
    lines = [
        f"Files:             {bi.path}",
        f"Bag size:          {bi.size_bytes / 1024:.1f} KiB",
        f"Storage id:        {bi.storage} (rosbag2 metadata version {bi.version})",
        f"Duration:          {bi.duration_s:.3f}s",
        f"Start:             {stamp(bi.start_ns)}",
        f"End:               {stamp(bi.end_ns)}",
        f"Messages:          {bi.message_count}",
        "Topic information:" + ("" if bi.topics else " (none)"),
    ]
    for t in bi.topics:
        lines.append(f"  {t.name:<{w}}  {t.msgtype:<{tw}}  {t.count:>9d} msgs  {t.serialization_format}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- recording

@dataclass
class RecordSummary:
    path: str
    storage: str
    counts: dict[str, int] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    duration_s: float = 0.0

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def as_dict(self) -> dict:
        return {"path": self.path, "storage": self.storage, "total": self.total,
                "duration_s": self.duration_s, "counts": dict(self.counts), "types": dict(self.types)}


def default_output_name() -> str:
    return _dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


class _WriterThread:
    """Owns the rosbags Writer in one thread (sqlite3 objects must stay in the thread that made
    them) and decouples disk I/O from the DDS callbacks: callbacks only enqueue raw bytes."""

    def __init__(self, path: Path, storage: str) -> None:
        self.path, self.storage = path, storage
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name="corhda_bag_writer", daemon=True)
        self.error: BaseException | None = None
        self.msgtypes: dict[str, str] = {}

    def open(self) -> None:
        self._thread.start()
        self._call("open")

    def add(self, topic: str, msgtype: str, qos) -> None:
        self._call("add", topic, msgtype, qos)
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
        from rosbags.rosbag2 import StoragePlugin, Writer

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
                    plugin = StoragePlugin.MCAP if self.storage == "mcap" else StoragePlugin.SQLITE3
                    w = Writer(self.path, version=9, storage_plugin=plugin)
                    w.open()
                    writer = w
                elif cmd[0] == "add":
                    _, topic, msgtype, qos = cmd
                    conns[topic] = writer.add_connection(topic, msgtype, typestore=typestore(),
                                                         offered_qos_profiles=[_to_bag_qos(qos)])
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
                 discovery_period_s: float = 0.5, exclude: Sequence[str] = ()) -> None:
        if storage not in STORAGES:
            raise BagError(f"unknown storage '{storage}': choose one of {', '.join(STORAGES)}")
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
        self._counts: dict[str, int] = {}
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self._error: BaseException | None = None
        self._summary: RecordSummary | None = None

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
        writer = _WriterThread(self.path, self.storage)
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
                msgtype = self._types.get(topic) or (CONTRACT[topic].type_name if topic in CONTRACT else None)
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

    def stop(self) -> RecordSummary:
        """Stop spinning, close the bag (writes metadata.yaml) and return what was recorded."""
        if self._summary is not None:
            return self._summary
        self._running.clear()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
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

    def matched(self, topics: Iterable[str] | None = None) -> bool:
        """True when every (given) subscribed topic has at least one matched publisher."""
        with self._lock:
            subs = dict(self._subs)
        names = list(topics) if topics is not None else list(dict.fromkeys([*self._wanted, *subs]))
        return all(t in subs and subs[t].get_publisher_count() > 0 for t in names)

    # -- internals
    def _subscribe(self, topic: str, msgtype: str) -> None:
        if topic in self._subs or topic in self._exclude:
            return
        msgtype = ensure_type(msgtype)
        cls = ros_message_class(msgtype)
        qos = _subscribe_qos(self._node, topic)
        writer = self._writer
        try:
            writer.add(topic, msgtype, qos)
        except Exception as exc:
            raise BagError(f"bag '{self.path}': cannot add topic {topic} [{msgtype}]: {exc}") from None
        with self._lock:
            self._counts[topic] = 0
        clock = self._node.get_clock() if self._use_sim_time else None

        def callback(data: bytes, topic=topic) -> None:
            ts = clock.now().nanoseconds if clock is not None else time.time_ns()
            writer.write(topic, ts, data)
            with self._lock:
                self._counts[topic] += 1
                if self._first_ns is None:
                    self._first_ns = ts
                self._last_ns = ts

        sub = self._node.create_subscription(cls, topic, callback, qos, raw=True)
        with self._lock:
            self._subs[topic] = sub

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
                                          ((self._last_ns or 0) - (self._first_ns or 0)) / 1e9)
        if writer is not None:
            try:
                writer.close()   # drains the queue, writes metadata.yaml
            except Exception as exc:
                raise BagError(f"bag '{self.path}': closing failed: {exc}") from None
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
           stop_event: threading.Event | None = None, all_topics: bool = False,
           types: Mapping[str, str] | None = None, storage: str = "mcap", context=None,
           use_sim_time: bool = False, on_progress: Callable[[BagRecorder], None] | None = None,
           progress_period_s: float = 1.0) -> RecordSummary:
    """Record until `stop_event` is set or `duration_s` elapses (blocking); the bag is always closed."""
    if duration_s is not None and duration_s <= 0:
        raise BagError(f"duration must be > 0 s, got {duration_s}")
    stop_event = stop_event or threading.Event()
    with _own_context(context) as ctx:
        rec = BagRecorder(output, topics, all_topics=all_topics, types=types, storage=storage, context=ctx,
                          use_sim_time=use_sim_time)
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
            summary = rec.stop()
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
         start_offset_s: float = 0.0, stop_event: threading.Event | None = None, context=None,
         wait_for_subscribers_s: float = 5.0, settle_s: float = _SETTLE_S,
         node_name: str = "corhda_bag_player") -> PlaySummary:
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
    for name, val in (("wait for subscribers", wait_for_subscribers_s), ("settle time", settle_s)):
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
                spec = CONTRACT.get(t.name)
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
            while not stop_event.is_set() and ctx.ok():
                it = read_raw(bag, list(conns), start_ns=start_ns)
                first = next(it, None)  # open the storage before the clock starts
                if first is None:
                    break
                wall0 = time.monotonic()
                for topic, _msgtype, ts, data in itertools.chain((first,), it):
                    target = wall0 + (ts - start_ns) / 1e9 / rate
                    if _sleep_until(target, stop_event):
                        break
                    late.append(time.monotonic() - target)
                    pubs[topic].publish(data)
                    summary.published[topic] += 1
                if stop_event.is_set():
                    break
                summary.loops += 1
                if not loop:
                    break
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


def _sleep_until(target: float, stop_event: threading.Event) -> bool:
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

def _parse_types(items: Sequence[str]) -> dict[str, str]:
    out = {}
    for item in items or ():
        topic, sep, msgtype = item.partition(":=")
        if not sep:
            topic, sep, msgtype = item.partition("=")
        if not sep or not topic or not msgtype:
            raise BagError(f"bad --type '{item}': expected TOPIC:=package/msg/Type")
        out[topic] = normalize_type(msgtype)
    return out


@contextlib.contextmanager
def _stop_on_signals(event: threading.Event):
    """SIGINT/SIGTERM set `event` (so the bag is closed properly) instead of raising."""
    old = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, lambda *_: event.set())
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _cmd_record(args: argparse.Namespace) -> int:
    out = args.output or default_output_name()
    topics = list(args.topics) or None
    if args.all and topics:
        print("bag record: give topics or -a/--all, not both", file=sys.stderr)
        return 2
    stop = threading.Event()
    try:
        types = _parse_types(args.type)
        with _stop_on_signals(stop):
            what = "all topics" if args.all else ", ".join(topics or DEFAULT_TOPICS)
            print(f"[bag record] recording {what} to {out} ({args.storage}); Ctrl-C to stop", flush=True)

            def progress(rec: BagRecorder) -> None:
                if args.verbose:
                    print(f"[bag record] {sum(rec.counts.values())} messages", flush=True)

            summary = record(out, topics, duration_s=args.duration, stop_event=stop, all_topics=args.all,
                             types=types, storage=args.storage, use_sim_time=args.use_sim_time,
                             on_progress=progress)
    except BagError as exc:
        print(f"bag record: {exc}", file=sys.stderr)
        return 1
    print(f"[bag record] wrote {summary.total} messages in {summary.duration_s:.3f} s to {summary.path}",
          flush=True)
    for topic, n in sorted(summary.counts.items()):
        print(f"  {topic}: {n}")
    return 0


def _cmd_play(args: argparse.Namespace) -> int:
    stop = threading.Event()
    try:
        with _stop_on_signals(stop):
            s = play(args.bag, rate=args.rate, loop=args.loop, topics=args.topics or None,
                     start_offset_s=args.start_offset, stop_event=stop,
                     wait_for_subscribers_s=args.wait_for_subscribers)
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
    except BagError as exc:
        print(f"bag info: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(bi.as_dict(), indent=2) if args.json else format_info(bi))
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


def add_bag_verbs(parser: argparse.ArgumentParser) -> None:
    """record / play / info sub-commands on `parser` (shared by `ros2 bag` and `corhda bag`)."""
    verbs = parser.add_subparsers(dest="bag_verb", metavar="{record,play,info,reindex}")
    verbs.required = True
    r = verbs.add_parser("record", help="record topics (raw CDR) into a rosbag2 bag")
    r.add_argument("topics", nargs="*", help=f"topics (default: {' '.join(DEFAULT_TOPICS)})")
    r.add_argument("-a", "--all", action="store_true", help="record every topic on the graph")
    r.add_argument("-o", "--output", help="bag directory to create (default rosbag2_<date>-<time>)")
    r.add_argument("-s", "--storage", choices=STORAGES, default="mcap")
    r.add_argument("--duration", "-d", type=float, default=None, help="stop after S seconds")
    r.add_argument("--type", action="append", default=[], metavar="TOPIC:=TYPE",
                   help="type of a topic not in the contract (else taken from the graph)")
    r.add_argument("--use-sim-time", action="store_true", help="timestamps from /clock")
    r.add_argument("-v", "--verbose", action="store_true", help="print message counts every second")
    r.set_defaults(handler=_cmd_record)
    p = verbs.add_parser("play", help="publish a bag at its recorded timing")
    p.add_argument("bag")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="rate factor (2 = twice as fast)")
    p.add_argument("-l", "--loop", action="store_true")
    p.add_argument("--topics", nargs="+", default=None, help="only these topics")
    p.add_argument("--start-offset", type=float, default=0.0, help="skip the first S seconds")
    p.add_argument("--wait-for-subscribers", type=float, default=5.0, metavar="S",
                   help="wait up to S seconds for every topic to have a subscriber")
    p.set_defaults(handler=_cmd_play)
    i = verbs.add_parser("info", help="topics, types, counts, duration, storage")
    i.add_argument("bag")
    i.add_argument("--json", action="store_true")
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


def ros2_bag_main(argv: Sequence[str]) -> int:
    """`ros2 bag record|play|info|reindex ...` of the ros2cli fallback."""
    parser = argparse.ArgumentParser(prog="ros2 bag", description="rosbag2 verbs (CORHDA fallback on rosbags)")
    add_bag_verbs(parser)
    try:
        args = parser.parse_args(list(argv))
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        return 130
