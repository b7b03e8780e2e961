"""Scenario YAML -> a Scenario: nodes, their parameters (params file, common, own), prefix, env,
niceness, namespace. Reads files only; starts nothing (the launcher runs a Scenario).

No rclpy, and no import of the launcher or the ros2 fallback (corhda_tools.launcher re-exports
these names).
"""

from __future__ import annotations

import os
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from corhda_ros import ros_contract as rc


class ScenarioError(ValueError):
    """A scenario or params file that cannot be used (one line: file, node, what is wrong)."""


@dataclass(frozen=True)
class NodeSpec:
    name: str
    package: str
    executable: str
    parameters: dict[str, Any] = field(default_factory=dict)
    wait_for: tuple[str, ...] = ()
    required: bool = True          # its death stops the graph
    prefix: tuple[str, ...] = ()   # command prefix (e.g. ip netns exec ns_a), like launch_ros's `prefix`
    env: dict[str, str] = field(default_factory=dict)   # extra environment of this node's process
    params_file: str = ""          # the bringup params file its base parameters came from
    niceness: int = 0              # started this much lower (nice, 0..19; no privilege); not when composed


@dataclass(frozen=True)
class Scenario:
    name: str
    nodes: tuple[NodeSpec, ...]
    composed: bool = False
    record: dict[str, Any] = field(default_factory=dict)
    stop: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    source: str = ""
    namespace: str = rc.DEFAULT_NAMESPACE
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


def _scalar_ok(v: Any) -> bool:
    if isinstance(v, (bool, int, float, str)):
        return True
    if isinstance(v, list):
        return all(isinstance(x, (bool, int, float, str)) for x in v)
    return False


def parse_scenario(raw: dict[str, Any], source: str = "<dict>") -> Scenario:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{source}: a scenario must be a mapping")
    name = raw.get("name")
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"{source}: 'name' missing")
    common = raw.get("common_parameters") or {}
    if not isinstance(common, dict):
        raise ScenarioError(f"{source}: common_parameters must be a mapping")
    nodes_raw = raw.get("nodes")
    if not isinstance(nodes_raw, list) or not nodes_raw:
        raise ScenarioError(f"{source}: 'nodes' must be a non-empty list")
    nodes, seen = [], set()
    for i, n in enumerate(nodes_raw):
        where = f"{source}: nodes[{i}]"
        if not isinstance(n, dict):
            raise ScenarioError(f"{where}: must be a mapping")
        for key in ("package", "executable"):
            if not isinstance(n.get(key), str):
                raise ScenarioError(f"{where}: '{key}' missing")
        nname = n.get("name", n["executable"])
        if nname in seen:
            raise ScenarioError(f"{where}: duplicate node name {nname!r}")
        seen.add(nname)
        params_file = n.get("params_file") or ""
        if not isinstance(params_file, str):
            raise ScenarioError(f"{where}: params_file must be a string (package/path)")
        params = dict(read_params_file(params_file, where)) if params_file else {}
        params.update(common)
        params.update(n.get("parameters") or {})
        for k, v in params.items():
            if not _scalar_ok(v):
                raise ScenarioError(f"{where}: parameter {k!r} must be a scalar or a list of scalars")
        prefix = n.get("prefix") or ()
        if isinstance(prefix, str):
            prefix = shlex.split(prefix)
        if not isinstance(prefix, (list, tuple)) or not all(isinstance(x, str) for x in prefix):
            raise ScenarioError(f"{where}: prefix must be a string or a list of strings")
        env = n.get("env") or {}
        if not isinstance(env, dict) or not all(isinstance(k, str) and isinstance(v, (str, int, float))
                                                for k, v in env.items()):
            raise ScenarioError(f"{where}: env must map names to strings")
        niceness = n.get("niceness", 0)
        if isinstance(niceness, bool) or not isinstance(niceness, int) or not 0 <= niceness <= 19:
            raise ScenarioError(f"{where}: niceness must be an integer 0..19, got {niceness!r}")
        nodes.append(NodeSpec(name=nname, package=n["package"], executable=n["executable"], parameters=params,
                              wait_for=tuple(n.get("wait_for") or ()), required=bool(n.get("required", True)),
                              prefix=tuple(prefix), env={k: str(v) for k, v in env.items()},
                              params_file=params_file, niceness=niceness))
    namespace = raw.get("namespace", rc.DEFAULT_NAMESPACE)
    if not isinstance(namespace, str):
        raise ScenarioError(f"{source}: namespace must be a string")
    return Scenario(name=name, nodes=tuple(nodes), composed=bool(raw.get("composed", False)), namespace=namespace,
                    record=dict(raw.get("record") or {}), stop=dict(raw.get("stop") or {}),
                    description=str(raw.get("description", "")), source=source, raw=raw)


def resolve_params_file(ref: str) -> Path:
    """``package/relative/path`` -> that file in the package's share directory (like launch's
    FindPackageShare); an absolute path stays."""
    if os.path.isabs(ref):
        return Path(ref)
    package, _, rel = ref.partition("/")
    if not package or not rel:
        raise ScenarioError(f"params file {ref!r}: expected package/path/in/its/share")
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError as exc:       # pragma: no cover - ament_index_python is a declared dependency
        raise ScenarioError(f"params file {ref!r}: {exc}") from exc
    try:
        return Path(get_package_share_directory(package)) / rel
    except PackageNotFoundError:
        raise ScenarioError(f"params file {ref!r}: package {package!r} not found (is the workspace built "
                            "and sourced?)") from None


def _read_yaml(path: Path, unreadable: str, where: str) -> Any:
    """YAML of ``path``; a one-line ScenarioError (``unreadable: ...`` / ``where: invalid YAML: ...``)."""
    try:
        return yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ScenarioError(f"{unreadable}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{where}: invalid YAML: {exc}") from exc


def read_params_file(ref: str, where: str = "") -> dict[str, Any]:
    """The ``ros__parameters`` of a one-node params file (key ``/**`` or the node's name)."""
    path = resolve_params_file(ref)
    raw = _read_yaml(path, f"{where}: cannot read params file {path}", f"{where}: params file {path}")
    if not isinstance(raw, dict) or len(raw) != 1:
        raise ScenarioError(f"{where}: params file {path}: expected one node key (/**) with ros__parameters")
    (body,) = raw.values()
    params = body.get("ros__parameters") if isinstance(body, dict) else None
    if not isinstance(params, dict):
        raise ScenarioError(f"{where}: params file {path}: no ros__parameters mapping")
    return params


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    p = Path(path)
    return parse_scenario(_read_yaml(p, f"cannot read scenario {p}", str(p)), str(p))
