"""Scenario YAML -> a Scenario: nodes, their parameters (params file, common, own), prefix, env,
niceness, namespace. Reads files only; starts nothing (the launcher runs a Scenario).

The graph table (corhda_bringup's ``config/graph.yaml``, :func:`graph_table`) names every node the
graph starts with its package, executable, lifecycle (managed) and composable class: the launch files
(corhda_bringup.graph), the launcher and ``corhda demo`` read it here. A scenario's node of a name
in the table may leave out ``package`` and ``executable`` (the table's); stating others is refused.

Both files (the scenario and the params files its nodes name) are checked by a schema tree
(:mod:`corhda_kinematics.schema`): a bad one raises a one-line ScenarioError naming the file,
the key path and what was expected.

No rclpy, and no import of the launcher or the ros2 fallback (they import this module).
"""

from __future__ import annotations

import functools
import os
import shlex
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from corhda_kinematics import schema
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


#: a ROS parameter's value: a scalar or a list of scalars (as the params files and ``-p`` take them)
_SCALAR = schema.Instance(bool, int, float, str, expected="a scalar (bool, number or string)")
PARAMETER = schema.AnyOf(_SCALAR, schema.ListOf(_SCALAR, expected="a list of scalars"))
PARAMETERS = schema.Map(other=PARAMETER, default={})

NODE = schema.Map({
    "name": schema.Str(nonempty=True, default=None),        # default: the executable's name
    "package": schema.Str(nonempty=True, default=None),     # default: the graph table's (by name)
    "executable": schema.Str(nonempty=True, default=None),
    "params_file": schema.Str(default="", expected="a string (package/path)"),
    "parameters": PARAMETERS,
    "wait_for": schema.ListOf(schema.Str(nonempty=True), default=[]),
    "required": schema.Bool(default=True),
    "prefix": schema.AnyOf(schema.Str(), schema.ListOf(schema.Str()), default=[]),
    "env": schema.Map(other=schema.Instance(str, int, float, expected="a string or a number"), default={}),
    "niceness": schema.Int(0, 19, default=0),
})

#: a scenario file (``record`` and ``stop`` are the launcher's and ``corhda demo``'s, checked there)
SCENARIO = schema.Map({
    "name": schema.Str(nonempty=True),
    "description": schema.Str(default=""),
    "composed": schema.Bool(default=False),
    "namespace": schema.Str(default=rc.DEFAULT_NAMESPACE),
    "common_parameters": PARAMETERS,
    "nodes": schema.ListOf(NODE, nonempty=True),
    "record": schema.Map(other=schema.Value(), default={}),
    "stop": schema.Map(other=schema.Value(), default={}),
})

#: a one-node params file: ``/**`` (or the node's name) -> ``ros__parameters``
PARAMS_FILE = schema.Map(other=schema.Map({"ros__parameters": schema.Map(other=PARAMETER)}))

#: the graph table: ``package/path`` in that package's share directory
GRAPH_TABLE = "corhda_bringup/config/graph.yaml"


@dataclass(frozen=True)
class GraphNode:
    """One node of the graph table."""

    name: str
    package: str
    executable: str
    managed: bool = False      # a lifecycle node: autostart false, configured and activated by its launcher
    composable: str = ""       # module:Class for composed mode ('': a process of its own only)


GRAPH_FILE = schema.Map({"nodes": schema.Map(other=schema.Map({
    "package": schema.Str(nonempty=True),
    "executable": schema.Str(nonempty=True),
    "managed": schema.Bool(default=False),
    "composable": schema.Str(default="", expected="a string (module:Class)"),
}), nonempty=True)})


def parse_graph_table(raw: Any, source: str = "<dict>") -> Mapping[str, GraphNode]:
    """The graph table from a parsed graph file: node name -> GraphNode; one-line ScenarioError naming
    the key path (an executable in two entries, a composable class not written module:Class)."""
    body = schema.check(GRAPH_FILE, raw, ScenarioError, source)
    at = schema.Where(ScenarioError, source).key("nodes")
    table, owner = {}, {}
    for name, e in body["nodes"].items():
        key = (e["package"], e["executable"])
        if key in owner:
            at.key(name).key("executable").fail(f"{e['package']}/{e['executable']} is node {owner[key]}'s already "
                                                "(one entry per executable)")
        owner[key] = name
        module, colon, cls = e["composable"].partition(":")
        if e["composable"] and not (module and colon and cls):
            at.key(name).key("composable").fail(f"expected module:Class, got {e['composable']!r}")
        table[str(name)] = GraphNode(name=str(name), **e)
    return MappingProxyType(table)


@functools.cache
def graph_table(ref: str = GRAPH_TABLE) -> Mapping[str, GraphNode]:
    """The graph table (``ref``: package/path in its share directory, or an absolute path), read once."""
    path = _share_file(ref, "graph table")
    return parse_graph_table(schema.read_yaml(path, "graph table", ScenarioError), str(path))


def table_entry(package: str, executable: str, table: Mapping[str, GraphNode] | None = None) -> GraphNode | None:
    """The graph table's entry of ``package``/``executable`` (whatever the node is called), None if none."""
    table = graph_table() if table is None else table
    return next((e for e in table.values() if (e.package, e.executable) == (package, executable)), None)


def table_node(name: str, table: Mapping[str, GraphNode] | None = None, **fields: Any) -> NodeSpec:
    """A NodeSpec of the graph table's node ``name`` (its package and executable) with ``fields``."""
    table = graph_table() if table is None else table
    if name not in table:
        raise ScenarioError(f"node {name!r} is not in the graph table ({GRAPH_TABLE})")
    return NodeSpec(name=name, package=table[name].package, executable=table[name].executable, **fields)


def _node_executable(n: dict[str, Any], name: str | None, where: schema.Where,
                     table: Mapping[str, GraphNode]) -> tuple[str, str, str]:
    """(name, package, executable) of a scenario node: the graph table's where the node is one of it
    (a package or executable stated otherwise is refused), else the node's own (both required)."""
    if name is None:
        where.key("name").fail(f"missing; expected a node of the graph table ({', '.join(table)}) "
                               "or a node's package and executable")
    entry = table.get(name)
    if entry is None:
        for key in ("package", "executable"):
            if n[key] is None:
                where.key(key).fail(f"missing; node {name!r} is not in the graph table ({GRAPH_TABLE}): "
                                    "expected a non-empty string")
        return name, n["package"], n["executable"]
    for key in ("package", "executable"):
        if n[key] is not None and n[key] != getattr(entry, key):
            where.key(key).fail(f"{n[key]!r} is not the graph table's {getattr(entry, key)!r} for node {name} "
                                f"({GRAPH_TABLE}): leave it out, or give the node another name")
    return name, entry.package, entry.executable


def parse_scenario(raw: dict[str, Any], source: str = "<dict>",
                   table: Mapping[str, GraphNode] | None = None) -> Scenario:
    """A Scenario from a parsed scenario file; a bad one raises a one-line ScenarioError naming the
    file and the key path. A node's package and executable are the graph table's (``table``, default
    :func:`graph_table`) where its name is in it. The nodes' parameters are their params file's, then
    ``common_parameters``, then their own."""
    sc = schema.check(SCENARIO, raw, ScenarioError, source)
    table = graph_table() if table is None else table
    at = schema.Where(ScenarioError, source)
    nodes, seen = [], set()
    for i, n in enumerate(sc["nodes"]):
        where = at.key("nodes").index(i)
        nname, package, executable = _node_executable(n, n["name"] or n["executable"], where, table)
        if nname in seen:
            where.key("name").fail(f"duplicate node name {nname!r}")
        seen.add(nname)
        params_file = n["params_file"]
        params = dict(read_params_file(params_file, f"{source}: nodes[{i}].params_file")) if params_file else {}
        params.update(sc["common_parameters"])
        params.update(n["parameters"])
        prefix = shlex.split(n["prefix"]) if isinstance(n["prefix"], str) else n["prefix"]
        nodes.append(NodeSpec(name=nname, package=package, executable=executable, parameters=params,
                              wait_for=tuple(n["wait_for"]), required=n["required"], prefix=tuple(prefix),
                              env={str(k): str(v) for k, v in n["env"].items()}, params_file=params_file,
                              niceness=n["niceness"]))
    return Scenario(name=sc["name"], nodes=tuple(nodes), composed=sc["composed"], namespace=sc["namespace"],
                    record=sc["record"], stop=sc["stop"], description=sc["description"], source=source, raw=raw)


def resolve_params_file(ref: str) -> Path:
    """``package/relative/path`` -> that file in the package's share directory (like launch's
    FindPackageShare); an absolute path stays."""
    return _share_file(ref, "params file")


def _share_file(ref: str, what: str) -> Path:
    if os.path.isabs(ref):
        return Path(ref)
    package, _, rel = ref.partition("/")
    if not package or not rel:
        raise ScenarioError(f"{what} {ref!r}: expected package/path/in/its/share")
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError as exc:       # pragma: no cover - ament_index_python is a declared dependency
        raise ScenarioError(f"{what} {ref!r}: {exc}") from exc
    try:
        return Path(get_package_share_directory(package)) / rel
    except PackageNotFoundError:
        raise ScenarioError(f"{what} {ref!r}: package {package!r} not found (is the workspace built "
                            "and sourced?)") from None


def read_params_file(ref: str, where: str = "") -> dict[str, Any]:
    """The ``ros__parameters`` of a one-node params file (key ``/**`` or the node's name);
    ``where`` (the scenario key that names the file) prefixes its errors."""
    path = resolve_params_file(ref)
    prefix = f"{where}: " if where else ""
    try:
        raw = schema.read_yaml(path, "params file", ScenarioError)
    except ScenarioError as exc:
        raise ScenarioError(f"{prefix}{exc}") from None
    source = f"{prefix}{path}"
    if not isinstance(raw, dict) or len(raw) != 1:
        schema.Where(ScenarioError, source).fail(
            f"expected one node key (/**) with ros__parameters, got {schema.show(raw)}")
    (body,) = schema.check(PARAMS_FILE, raw, ScenarioError, source).values()
    return body["ros__parameters"]


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    p = Path(path)
    return parse_scenario(schema.read_yaml(p, "scenario", ScenarioError), str(p))
