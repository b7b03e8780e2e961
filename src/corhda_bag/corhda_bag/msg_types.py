"""BagError and the rosbags typestore every bag module shares (no other corhda_bag import here).

The typestore holds the ROS 2 Jazzy built-ins with the corhda_msgs types registered from their .msg
files, found through the ament index (share/corhda_msgs/msg) or, in a source checkout,
src/corhda_msgs/msg; any other package's types are registered the same way on demand
(ensure_type). bag.py (reader, writer, recorder, player) and bag_reindex.py both import from here,
so neither imports the other for these.
"""

from __future__ import annotations

import importlib
import re
import threading
from pathlib import Path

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
