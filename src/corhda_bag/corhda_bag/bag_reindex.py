"""`bag reindex BAG`: rebuild a bag's metadata.yaml from its storage files, salvaging damaged MCAP.

rosbag2's `ros2 bag reindex BAG [-s STORAGE]` "reconstructs the metadata file for a bag": BAG
is a bag DIRECTORY, every storage file in it (.mcap or .db3; only those of STORAGE with -s)
is opened and metadata.yaml is written from what the files hold (topics, types, QoS, type
hashes, message counts, start and duration), replacing any metadata.yaml there. That is kept
here, with one addition: a storage file that cannot be read as it is, is salvaged first.

* MCAP without summary/footer (recorder killed by SIGKILL or a power loss) or with garbage
  after its last complete record: the file is scanned record by record from its start; every
  complete message is recovered (those of complete chunks, and of an uncompressed chunk cut
  short the messages before the cut) and rewritten into a valid MCAP of the same name; the
  damaged original is kept beside it as NAME.orig (NAME.orig.1, ...: never overwritten). The
  scan stops at the first incomplete or invalid record; what follows is reported in bytes.
* sqlite3: opening the database lets sqlite roll back the hot journal a killed writer left
  (the committed state is kept, as any sqlite reader would); a corrupt database is an error
  (no row-level salvage).

What a SIGKILLed recorder loses (rosbags 0.11 writers behind BagRecorder's writer thread):
MCAP - the messages still queued for the writer thread and those of rosbags' pending chunk,
which is written when its records exceed ``MCAP_CHUNK_BYTES`` = 1 MiB (a message record is
its CDR size + 31 bytes): at most one chunk of the newest messages once the queue is drained;
every earlier message is recovered. A recorder killed before its first chunk was written
leaves no schema or channel on disk: nothing is recoverable (an error; nothing changed).
sqlite3 - every message: rosbags' sqlite3 writer commits once, at close.

Nothing in the bag changes unless reindex succeeds: new files are written under temporary
names inside the bag directory and swapped in at the end. Failures raise
:class:`corhda_bag.msg_types.BagError` (also `corhda_bag.bag.BagError`) naming the bag and the file.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import sqlite3
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .msg_types import BagError, ensure_type, typestore

MCAP_MAGIC = b"\x89MCAP0\r\n"
#: rosbags' McapWriter closes a chunk once its records exceed this many bytes
MCAP_CHUNK_BYTES = 2**20
#: bytes of a message record besides its data: opcode 1, length 8, channel 2, sequence 4, times 16
MCAP_MESSAGE_OVERHEAD = 31
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_DATA_END = 1, 2, 3, 4, 5, 6, 0x0F
_KNOWN_OPS = frozenset(range(0x01, 0x10))      # MCAP v0 opcodes; 0x00 and 0x10.. are never written
_SUFFIX = {"mcap": ".mcap", "sqlite3": ".db3"}
_TMP = ".reindex_tmp"


@dataclass
class FileReport:
    """What reindex found in one storage file."""

    name: str
    status: str                      # "intact" | "salvaged" | "rolled back"
    messages: int = 0
    size_bytes: int = 0
    valid_bytes: int = 0             # bytes up to the end of the last complete record used
    stop_reason: str = ""
    backup: str = ""                 # name of the kept damaged original


@dataclass
class ReindexSummary:
    path: str
    storage: str
    files: list[FileReport] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def lines(self) -> list[str]:
        out = []
        for f in self.files:
            text = f"{f.name}: {f.status}, {f.messages} messages"
            if f.status == "salvaged":
                text += (f"; scan stopped at byte {f.valid_bytes} of {f.size_bytes} ({f.stop_reason}, "
                         f"{f.size_bytes - f.valid_bytes} bytes discarded); damaged original kept as {f.backup}")
            elif f.stop_reason:
                text += f" ({f.stop_reason})"
            out.append(text)
        return out


class _Invalid(Exception):
    """An MCAP record that cannot be parsed: the scan stops before it."""


def _u16(b: bytes, o: int) -> tuple[int, int]:
    return struct.unpack_from("<H", b, o)[0], o + 2


def _u32(b: bytes, o: int) -> tuple[int, int]:
    return struct.unpack_from("<I", b, o)[0], o + 4


def _u64(b: bytes, o: int) -> tuple[int, int]:
    return struct.unpack_from("<Q", b, o)[0], o + 8


def _str(b: bytes, o: int) -> tuple[str, int]:
    n, o = _u32(b, o)
    if o + n > len(b):
        raise _Invalid("string runs past its record")
    return b[o:o + n].decode("utf-8"), o + n


def _parse_inner(op: int, body: bytes, schemas: dict, channels: dict) -> tuple | None:
    """One schema / channel / message record -> an event tuple (validated against the ids seen)."""
    try:
        if op == _OP_SCHEMA:
            sid, o = _u16(body, 0)
            name, o = _str(body, o)
            encoding, o = _str(body, o)
            n, o = _u32(body, o)
            if o + n != len(body) or sid == 0:
                raise _Invalid("bad schema record")
            schemas[sid] = (name, encoding, body[o:o + n].decode("utf-8"))
            return None
        if op == _OP_CHANNEL:
            cid, o = _u16(body, 0)
            sid, o = _u16(body, o)
            topic, o = _str(body, o)
            encoding, o = _str(body, o)
            n, o = _u32(body, o)
            if o + n != len(body) or (sid and sid not in schemas):
                raise _Invalid("bad channel record")
            channels[cid] = (sid, topic, encoding, body[o:o + n])
            return ("channel", cid)
        if op == _OP_MESSAGE:
            if len(body) < 22:
                raise _Invalid("message record too short")
            cid, _ = _u16(body, 0)
            if cid not in channels:
                raise _Invalid(f"message on unknown channel {cid}")
            log_time, _ = _u64(body, 6)
            return ("message", cid, log_time, body[22:])
    except (struct.error, UnicodeDecodeError) as exc:
        raise _Invalid(str(exc)) from None
    raise _Invalid(f"record 0x{op:02x} inside a chunk")


def _plausible_header(buf: bytes, o: int, limit: int) -> bool:
    """Bytes at ``o`` start a chunk record (schema, channel, message) of at most ``limit`` bytes,
    or end exactly there: how a real record boundary looks, and what random bytes almost never do."""
    if o == len(buf):
        return True
    if buf[o] not in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE):
        return False
    if o + 9 > len(buf):
        return True                              # a header cut by the end of the file
    return struct.unpack_from("<Q", buf, o + 1)[0] <= limit


def _parse_records(buf: bytes, schemas: dict, channels: dict, partial: bool,
                   limit: int = 2**62) -> tuple[list[tuple], int]:
    """(events, bytes used) of a chunk's records. A complete chunk must parse exactly. A cut or
    damaged one is read up to its last complete record; then the record right before the first
    unrecognisable bytes is dropped too unless what follows it looks like a record boundary
    (:func:`_plausible_header`): its length header was real but its body may hold some of them."""
    events, ends, o = [], [], 0
    while o < len(buf):
        try:
            if o + 9 > len(buf):
                raise _Invalid("chunk records end inside a record header")
            op = buf[o]
            (n,) = struct.unpack_from("<Q", buf, o + 1)
            if o + 9 + n > len(buf):
                raise _Invalid("chunk record runs past the chunk")
            ev = _parse_inner(op, bytes(buf[o + 9:o + 9 + n]), schemas, channels)
        except _Invalid:
            if not partial:
                raise
            break
        if ev is not None:
            events.append(ev)
            ends.append(o + 9 + n)
        o += 9 + n
    if partial and events and ends[-1] == o and not _plausible_header(buf, o, limit):
        events.pop()
        ends.pop()
        o = ends[-1] if ends else 0
    return events, o


def _chunk_events(body: bytes, schemas: dict, channels: dict, complete: bool) -> tuple[list[tuple], int, bool]:
    """(events, bytes of ``body`` up to the end of its last complete record, whether the chunk
    was whole and sound)."""
    from rosbags.rosbag2.storage_mcap import decompress

    try:
        _start, o = _u64(body, 0)
        _end, o = _u64(body, o)
        usize, o = _u64(body, o)
        crc, o = _u32(body, o)
        compression, o = _str(body, o)
        n, o = _u64(body, o)
    except struct.error:
        raise _Invalid("chunk header cut short") from None
    records = body[o:o + n]
    if complete and o + n == len(body):
        try:
            raw = decompress(records, compression, usize, crc)
            new_schemas, new_channels = dict(schemas), dict(channels)
            events = _parse_records(raw, new_schemas, new_channels, partial=False)[0]
            schemas.update(new_schemas)
            channels.update(new_channels)
            return events, len(body), True
        except _Invalid:
            pass                       # damaged inside: read what precedes the damage (below)
        except Exception as exc:  # noqa: BLE001 - rosbags ReaderError, lz4/zstd errors
            if compression:
                raise _Invalid(f"chunk cannot be decompressed: {exc}") from None
    if compression:
        raise _Invalid(f"{compression} chunk cut short or damaged")
    events, used = _parse_records(records, schemas, channels, partial=True, limit=usize)
    if not events:
        raise _Invalid("no complete record in a chunk cut short or damaged")
    return events, o + used, False


class _McapScan:
    """Record-by-record scan of an MCAP file that tolerates a missing summary, a cut and garbage."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.size = path.stat().st_size
        self.schemas: dict[int, tuple[str, str, str]] = {}
        self.channels: dict[int, tuple[int, str, str, bytes]] = {}
        self.valid_bytes = 0
        self.stop_reason = ""

    def events(self) -> Iterator[tuple]:
        with self.path.open("rb") as f:
            if f.read(8) != MCAP_MAGIC:
                raise BagError(f"'{self.path}': not an MCAP file (bad magic): nothing to salvage")
            pos = self.valid_bytes = 8
            while True:
                head = f.read(9)
                if not head:
                    self.stop_reason = "end of file: no summary or footer"
                    return
                if len(head) < 9:
                    self.stop_reason = "record header cut short"
                    return
                op = head[0]
                (n,) = struct.unpack_from("<Q", head, 1)
                if op not in _KNOWN_OPS:
                    self.stop_reason = f"invalid record opcode 0x{op:02x}"
                    return
                complete = pos + 9 + n <= self.size
                if not complete and op != _OP_CHUNK:
                    self.stop_reason = f"record 0x{op:02x} cut short"
                    return
                body = f.read(n if complete else self.size - pos - 9)
                if op in (_OP_DATA_END, _OP_FOOTER):
                    self.valid_bytes = pos
                    self.stop_reason = "end of the data section"
                    return
                try:
                    sound = True
                    if op == _OP_CHUNK:
                        events, used, sound = _chunk_events(body, self.schemas, self.channels, complete)
                    elif op in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE):
                        ev = _parse_inner(op, body, self.schemas, self.channels)
                        events = [] if ev is None else [ev]
                    elif op == _OP_HEADER and pos != 8:
                        raise _Invalid("second header record")
                    else:
                        events = []             # header, indexes, attachments, metadata, statistics
                except _Invalid as exc:
                    self.stop_reason = f"invalid record 0x{op:02x}: {exc}"
                    return
                yield from events
                if not sound:                   # the complete messages of a cut or damaged chunk
                    self.stop_reason = "chunk cut short" if not complete else "chunk damaged inside"
                    self.valid_bytes = pos + 9 + used
                    return
                pos += 9 + n
                self.valid_bytes = pos



def _type_hash(msgtype: str, msgdef: str) -> str:
    """RIHS01 of the type as stored in the bag: ours if our definition is the same, else from its text."""
    store = typestore()
    try:
        ensure_type(msgtype, store)
        if store.generate_msgdef(msgtype, ros_version=2)[0] == msgdef:
            return store.hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - unknown here, or a different definition: use the bag's own
        pass
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    try:
        own = get_typestore(Stores.EMPTY)
        own.register(get_types_from_msg(msgdef, msgtype))
        return own.hash_rihs01(msgtype)
    except Exception as exc:  # noqa: BLE001
        raise BagError(f"type {msgtype}: its stored definition cannot be parsed to hash it ({exc})") from None


def _salvage_mcap(src: Path, tmp_dir: Path) -> tuple[Path, FileReport]:
    """Rewrite the complete messages of ``src`` into ``tmp_dir/<stem>/<stem>.mcap``."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.storage_mcap import get_qos

    scan = _McapScan(src)
    out_dir = tmp_dir / src.stem
    writer = Writer(out_dir, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns: dict[int, Any] = {}
    count = 0
    try:
        for ev in scan.events():
            if ev[0] == "channel":
                sid, topic, encoding, meta = scan.channels[ev[1]]
                if not sid:
                    raise BagError(f"'{src}': channel {topic} has no schema (schemaless channels are not rosbag2)")
                msgtype, _enc, msgdef = scan.schemas[sid]
                same = [c for c in writer.connections if c.topic == topic and c.msgtype == msgtype]
                conns[ev[1]] = same[0] if same else writer.add_connection(
                    topic, msgtype, msgdef=msgdef, rihs01=_type_hash(msgtype, msgdef),
                    serialization_format=encoding, offered_qos_profiles=get_qos(meta))
            else:
                writer.write(conns[ev[1]], ev[2], ev[3])
                count += 1
    finally:
        writer.close()
    if count == 0:
        raise BagError(f"'{src}': no complete message to recover ({scan.stop_reason} at byte {scan.valid_bytes} of "
                       f"{scan.size}; a recorder killed before its first {MCAP_CHUNK_BYTES}-byte chunk leaves none)")
    report = FileReport(src.name, "salvaged", count, scan.size, scan.valid_bytes, scan.stop_reason)
    return out_dir / f"{src.stem}.mcap", report


def _mcap_readable(path: Path) -> str:
    """'' if rosbags reads the MCAP as it is (summary and footer valid), else why not."""
    from rosbags.rosbag2.storage_mcap import McapReader

    reader = McapReader(path)
    try:
        reader.open()
        for _ in reader.messages(reader.connections):   # the index must also lead to every message
            pass
    except Exception as exc:  # noqa: BLE001 - ReaderError, struct.error, ...
        return str(exc) or type(exc).__name__
    finally:
        with contextlib.suppress(Exception):
            reader.close()
    return ""


def _recover_sqlite(path: Path) -> FileReport:
    journal = path.with_name(path.name + "-journal")
    killed = journal.exists() and journal.stat().st_size > 0
    try:
        con = sqlite3.connect(path)        # read-write: a hot journal is rolled back here
        try:
            verdict = con.execute("PRAGMA integrity_check").fetchone()[0]
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        finally:
            con.close()
    except sqlite3.DatabaseError as exc:
        raise BagError(f"'{path}': sqlite3 database is corrupt ({exc}); only MCAP is salvaged record by record") \
            from None
    if verdict != "ok":
        raise BagError(f"'{path}': sqlite3 integrity check failed ({verdict}); only MCAP is salvaged record by record")
    if not {"topics", "messages"} <= tables:
        raise BagError(f"'{path}': not a rosbag2 sqlite3 database (tables {sorted(tables)})")
    why = ("the uncommitted transaction of a killed writer was rolled back (rosbags' sqlite3 writer commits only at "
           "close)") if killed else ""
    return FileReport(path.name, "rolled back" if killed else "intact", 0, path.stat().st_size,
                      path.stat().st_size, why)


def _storage_files(bag: Path, storage: str | None) -> tuple[str, list[Path]]:
    kinds = [storage] if storage else list(_SUFFIX)
    found = {k: [f for f in bag.iterdir() if f.is_file() and f.suffix == _SUFFIX[k]] for k in kinds}
    present = [k for k in kinds if found[k]]
    if not present:
        want = " or ".join(_SUFFIX[k] for k in kinds)
        raise BagError(f"bag '{bag}': no storage file ({want}) to reindex")
    if len(present) > 1:
        raise BagError(f"bag '{bag}': holds both .mcap and .db3 files; choose one with -s/--storage")

    def order(p: Path) -> tuple:        # rosbag2 splits: NAME_0, NAME_1, ... in numeric order
        m = re.search(r"_(\d+)$", p.stem)
        return (int(m.group(1)) if m else -1, p.name)

    return present[0], sorted(found[present[0]], key=order)


def _free_backup(path: Path) -> Path:
    cand = path.with_name(path.name + ".orig")
    k = 1
    while cand.exists():
        cand = path.with_name(f"{path.name}.orig.{k}")
        k += 1
    return cand


def _metadata(storage: str, files: list[Path]) -> tuple[dict, dict[str, int]]:
    """rosbag2 v9 metadata (as rosbags' Writer writes it) aggregated over the storage files."""
    from rosbags.rosbag2.metadata import dump_qos_v9
    from rosbags.rosbag2.storage_mcap import McapReader
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

    topics: dict[tuple[str, str], dict] = {}
    per_file, start, end = [], 2**63 - 1, 0
    for path in files:
        reader = (McapReader if storage == "mcap" else Sqlite3Reader)(path)
        reader.open()
        try:
            meta = reader.metadata
            n = int(meta.message_count)
            f_start = int(meta.start_time) if n else 2**63 - 1
            f_end = int(meta.end_time) - 1 if n else 0
            per_file.append({"path": path.name, "starting_time": {"nanoseconds_since_epoch": f_start},
                             "duration": {"nanoseconds": max(0, f_end - f_start)}, "message_count": n})
            if n:
                start, end = min(start, f_start), max(end, f_end)
            for c in reader.connections:
                key = (c.topic, c.msgtype)
                entry = topics.get(key)
                if entry is None:
                    digest = c.digest or _type_hash(c.msgtype, c.msgdef.data)
                    entry = topics[key] = {"topic_metadata": {
                        "name": c.topic, "type": c.msgtype, "serialization_format": c.ext.serialization_format,
                        "offered_qos_profiles": dump_qos_v9(list(c.ext.offered_qos_profiles)),
                        "type_description_hash": digest}, "message_count": 0}
                entry["message_count"] += int(c.msgcount)
        finally:
            reader.close()
    count = sum(t["message_count"] for t in topics.values())
    info = {
        "version": 9, "storage_identifier": storage, "relative_file_paths": [p.name for p in files],
        "duration": {"nanoseconds": max(0, end - start)}, "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count, "topics_with_message_count": list(topics.values()),
        "compression_format": "", "compression_mode": "", "files": per_file, "custom_data": None,
        "ros_distro": "rosbags",
    }
    return {"rosbag2_bagfile_information": info}, {t["topic_metadata"]["name"]: t["message_count"]
                                                   for t in topics.values()}


def reindex(path: str | os.PathLike, storage: str | None = None) -> ReindexSummary:
    """Rebuild ``path``/metadata.yaml from its storage files (module docstring); salvage damaged MCAP."""
    from ruamel.yaml import YAML

    bag = Path(path)
    if storage is not None and storage not in _SUFFIX:
        raise BagError(f"unknown storage '{storage}': choose one of {', '.join(_SUFFIX)}")
    if not bag.exists():
        raise BagError(f"bag '{bag}': no such directory")
    if not bag.is_dir():
        raise BagError(f"bag '{bag}': reindex needs the bag directory (the one holding the .mcap/.db3 files)")
    tmp = bag / _TMP
    shutil.rmtree(tmp, ignore_errors=True)         # left by a reindex killed midway
    kind, files = _storage_files(bag, storage)
    summary = ReindexSummary(str(bag), kind)
    swaps: list[tuple[Path, Path, FileReport]] = []      # (new file, storage file it replaces, report)
    try:
        tmp.mkdir()
        for f in files:
            if kind == "sqlite3":
                summary.files.append(_recover_sqlite(f))
                continue
            if not _mcap_readable(f):
                size = f.stat().st_size
                summary.files.append(FileReport(f.name, "intact", size_bytes=size, valid_bytes=size))
                continue
            new, report = _salvage_mcap(f, tmp)
            summary.files.append(report)
            swaps.append((new, f, report))
        staged = {old: new for new, old, _ in swaps}
        meta, summary.counts = _metadata(kind, [staged.get(f, f) for f in files])
        info = meta["rosbag2_bagfile_information"]
        info["relative_file_paths"] = [f.name for f in files]
        for entry, f, report in zip(info["files"], files, summary.files, strict=True):
            entry["path"] = f.name
            report.messages = entry["message_count"]
        yaml = YAML(typ="safe")
        yaml.default_flow_style = False
        with (tmp / "metadata.yaml").open("w") as fh:
            yaml.dump(meta, fh)
        # swap in; nothing above touched the bag's own files
        for new, old, report in swaps:
            backup = _free_backup(old)
            os.rename(old, backup)
            os.replace(new, old)
            report.backup = backup.name
        os.replace(tmp / "metadata.yaml", bag / "metadata.yaml")
    except BagError as exc:
        raise BagError(f"bag '{bag}': cannot reindex: {exc}") from None
    except OSError as exc:
        raise BagError(f"bag '{bag}': cannot reindex: {exc}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return summary


def complete_messages(path: str | os.PathLike) -> int:
    """How many complete messages a scan of the MCAP file finds (read-only; e.g. to watch a
    recording reach the disk)."""
    return sum(ev[0] == "message" for ev in _McapScan(Path(path)).events())
