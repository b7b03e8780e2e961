"""The launcher's scenario files (corhda_launch.scenario): every shipped scenario loads, and a bad
one is refused with one line naming the file and the key path (the schema of corhda_kinematics).
And the graph table (corhda_bringup/config/graph.yaml): a scenario node takes its package and
executable from it by name, one stating others is refused, and the shipped scenarios start the
nodes they started before the table."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from corhda_launch.scenario import (
    GRAPH_TABLE,
    ScenarioError,
    graph_table,
    load_scenario,
    parse_graph_table,
    parse_scenario,
    read_params_file,
    table_entry,
    table_node,
)

SRC = Path(__file__).resolve().parents[2]
SHIPPED = sorted((SRC / "corhda_bringup" / "scenarios").glob("*.yaml")) + sorted(
    (SRC / "corhda_bridge" / "scenarios").glob("*.yaml"))
NODE = {"name": "hw_sim", "package": "corhda_hw_sim", "executable": "hw_sim"}


def test_every_shipped_scenario_loads_with_its_params_files():
    assert {p.name for p in SHIPPED} >= {"demo.yaml", "ads_demo.yaml"}
    for path in SHIPPED:
        sc = load_scenario(path)
        assert sc.nodes and sc.source == str(path), path
        raw = yaml.safe_load(path.read_text())
        assert [n.name for n in sc.nodes] == [n.get("name") or n["executable"] for n in raw["nodes"]]
        for n, rn in zip(sc.nodes, raw["nodes"], strict=True):
            if n.params_file:                                   # the params file's values, then the node's own
                assert n.parameters == {**read_params_file(n.params_file), **raw.get("common_parameters", {}),
                                        **rn.get("parameters", {})}


def test_defaults_and_the_forms_of_prefix_and_env():
    sc = parse_scenario({"name": "x", "nodes": [{"package": "p", "executable": "e", "prefix": "ip netns exec a",
                                                  "env": {"A": 1, "B": "b"}}]})
    (n,) = sc.nodes
    assert (n.name, n.prefix, n.env, n.required, n.wait_for, n.niceness) == (
        "e", ("ip", "netns", "exec", "a"), {"A": "1", "B": "b"}, True, (), 0)
    assert (sc.composed, sc.record, sc.stop, sc.description) == (False, {}, {}, "")
    assert parse_scenario({"name": "x", "nodes": [{**NODE, "prefix": ["nice", "-n", "5"]}]}).nodes[0].prefix == (
        "nice", "-n", "5")


@pytest.mark.parametrize("edit,message", [
    (lambda r: r.pop("name"), r"name: missing; expected a non-empty string"),
    (lambda r: r.update(nodes=[]), r"nodes: expected a non-empty list, got \[\]"),
    (lambda r: r.update(nodez=[]), r"nodez: unknown key; allowed here: name, "),
    (lambda r: r["nodes"][0].update(name="hw_sim_b") or r["nodes"][0].pop("package"),
     r"nodes\[0\]\.package: missing; node 'hw_sim_b' is not in the graph table \(corhda_bringup/config/graph.yaml\): "
     r"expected a non-empty string"),
    (lambda r: r["nodes"][0].update(package="corhda_sim"),
     r"nodes\[0\]\.package: 'corhda_sim' is not the graph table's 'corhda_hw_sim' for node hw_sim "),
    (lambda r: r["nodes"][0].update(executable="hw_sim2"),
     r"nodes\[0\]\.executable: 'hw_sim2' is not the graph table's 'hw_sim' for node hw_sim "),
    (lambda r: r["nodes"][0].update(name="tf_publisher"),
     r"nodes\[0\]\.package: 'corhda_hw_sim' is not the graph table's 'corhda_viz' for node tf_publisher "),
    (lambda r: r.update(nodes=[{"params_file": "x/y.yaml"}]), r"nodes\[0\]\.name: missing; expected a node of the "
     r"graph table \(hw_sim, .*\) or a node's package and executable"),
    (lambda r: r["nodes"][0].update(executable=5), r"nodes\[0\]\.executable: expected a non-empty string, got 5"),
    (lambda r: r["nodes"][0].update(niceness=20), r"nodes\[0\]\.niceness: 20 above the allowed range \(<= 19\)"),
    (lambda r: r["nodes"][0].update(required="no"), r"nodes\[0\]\.required: expected true or false, got 'no'"),
    (lambda r: r["nodes"][0].update(wait_for="drive/state"), r"nodes\[0\]\.wait_for: expected a list, got "),
    (lambda r: r["nodes"][0].update(prefix=["nice", 5]), r"nodes\[0\]\.prefix\[1\]: expected a string, got 5"),
    (lambda r: r["nodes"][0].update(env={"A": [1]}), r"nodes\[0\]\.env\.A: expected a string or a number, got \[1\]"),
    (lambda r: r["nodes"][0].update(params_file=3), r"nodes\[0\]\.params_file: expected a string \(package/path\)"),
    (lambda r: r["nodes"][0].update(parameters={"gain": {"p": 1}}),
     r"nodes\[0\]\.parameters\.gain: expected a scalar \(bool, number or string\) or a list of scalars, got "),
    (lambda r: r.update(common_parameters={"w": [1, None]}),
     r"common_parameters\.w\[1\]: expected a scalar \(bool, number or string\), got None"),
    (lambda r: r["nodes"].append(dict(NODE)), r"nodes\[1\]\.name: duplicate node name 'hw_sim'"),
    (lambda r: r.update(namespace=3), r"namespace: expected a string, got 3"),
])
def test_a_bad_scenario_is_refused_on_one_line_naming_the_key_path(edit, message):
    raw = {"name": "bad", "nodes": [dict(NODE)]}
    edit(raw)
    before = copy.deepcopy(raw)
    with pytest.raises(ScenarioError, match=rf"^bad.yaml: {message}") as e:
        parse_scenario(raw, "bad.yaml")
    assert "\n" not in str(e.value) and raw == before


def test_a_bad_params_file_or_scenario_file_names_the_file(tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"rate": {"nested": 1}}}}))
    raw = {"name": "x", "nodes": [{**NODE, "params_file": str(params)}]}
    with pytest.raises(ScenarioError, match=rf"^s.yaml: nodes\[0\]\.params_file: {params}: "
                                            r"/\*\*\.ros__parameters\.rate: expected a scalar"):
        parse_scenario(raw, "s.yaml")
    params.write_text(yaml.safe_dump({"a": {"ros__parameters": {}}, "b": {"ros__parameters": {}}}))
    with pytest.raises(ScenarioError, match=r"top level: expected one node key \(/\*\*\) with ros__parameters"):
        parse_scenario(raw, "s.yaml")
    params.write_text(yaml.safe_dump({"/**": {"parameters": {}}}))
    with pytest.raises(ScenarioError, match=r"/\*\*\.parameters: unknown key; allowed here: ros__parameters"):
        parse_scenario(raw, "s.yaml")
    with pytest.raises(ScenarioError, match=r"^s.yaml: nodes\[0\]\.params_file: cannot read params file "):
        parse_scenario({"name": "x", "nodes": [{**NODE, "params_file": str(tmp_path / "none.yaml")}]}, "s.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [\n")
    with pytest.raises(ScenarioError, match=rf"^{bad}: invalid YAML: ") as e:
        load_scenario(bad)
    assert "\n" not in str(e.value)
    with pytest.raises(ScenarioError, match="cannot read scenario"):
        load_scenario(tmp_path / "none.yaml")


#: the nodes of each shipped scenario before the graph table (name, package, executable, managed by the
#: launcher), written down from the scenarios and launcher.MANAGED as they were
BEFORE_THE_TABLE = {
    "demo.yaml": [
        ("hw_sim", "corhda_hw_sim", "hw_sim", True),
        ("hybrid_controller", "corhda_control", "hybrid_controller", True),
        ("force_distribution_node", "corhda_fd", "force_distribution_node", False),
        ("trajectory_node", "corhda_trajectory", "trajectory_node", False),
        ("pick_pose_publisher", "corhda_vision", "pick_pose_publisher", False),
        ("tf_publisher", "corhda_viz", "tf_publisher", False),
        ("marker_publisher", "corhda_viz", "marker_publisher", False),
    ],
    "ads_demo.yaml": [
        ("plc_emulator", "corhda_bridge", "plc_emulator", False),
        ("ads_bridge", "corhda_bridge", "ads_bridge", True),
        ("hybrid_controller", "corhda_control", "hybrid_controller", True),
        ("force_distribution_node", "corhda_fd", "force_distribution_node", False),
        ("trajectory_node", "corhda_trajectory", "trajectory_node", False),
        ("pick_pose_publisher", "corhda_vision", "pick_pose_publisher", False),
    ],
}


def test_the_shipped_scenarios_start_the_nodes_they_started_before_the_table():
    from corhda_launch.launcher import managed

    assert {p.name for p in SHIPPED} == set(BEFORE_THE_TABLE)
    table = graph_table()
    for path in SHIPPED:
        sc = load_scenario(path)
        got = [(n.name, n.package, n.executable, managed(n)) for n in sc.nodes]
        assert got == BEFORE_THE_TABLE[path.name], path.name
        # every node is one of the table's, as the table has it, and the file repeats none of it
        assert [(n.name, table[n.name].package, table[n.name].executable, table[n.name].managed)
                for n in sc.nodes] == got
        raw = yaml.safe_load(path.read_text())
        assert not [n["name"] for n in raw["nodes"] if "package" in n or "executable" in n], path.name


def test_the_graph_table_is_the_launchers_and_each_executable_is_a_console_script():
    import ast

    from corhda_launch.launcher import GraphLauncher, managed

    table = graph_table()
    assert GRAPH_TABLE == "corhda_bringup/config/graph.yaml"
    src_table = parse_graph_table(yaml.safe_load((SRC / "corhda_bringup" / "config" / "graph.yaml").read_text()))
    assert dict(table) == dict(src_table)          # the installed table is the source's
    assert {n for n, e in table.items() if e.managed} == {"hw_sim", "ads_bridge", "hybrid_controller"}
    assert {"plc_emulator", "foxglove_live", "tf_publisher", "marker_publisher"} <= set(table)
    for name, e in table.items():
        spec = table_node(name)
        assert (spec.package, spec.executable, managed(spec)) == (e.package, e.executable, e.managed)
        assert table_entry(e.package, e.executable) == e
        setup = ast.parse((SRC / e.package / "setup.py").read_text())
        scripts = {c.value.split("=")[0].strip() for c in ast.walk(setup)
                   if isinstance(c, ast.Constant) and isinstance(c.value, str) and "=" in c.value and ":" in c.value}
        assert e.executable in scripts, f"{name}: {e.package} has no console script {e.executable}"
        if e.composable:
            assert GraphLauncher._class_of(spec) == e.composable
            module, _, _cls = e.composable.partition(":")
            assert (SRC / e.package / (module.replace(".", "/") + ".py")).is_file(), e.composable
    # a node under another name (two robots side by side) is managed by its executable, as before
    other = parse_scenario({"name": "x", "nodes": [{"name": "hw_sim_b", "package": "corhda_hw_sim",
                                                     "executable": "hw_sim"}]}).nodes[0]
    assert managed(other)


def test_a_scenario_node_takes_package_and_executable_from_the_table():
    sc = parse_scenario({"name": "x", "nodes": [{"name": "hw_sim"}, {"executable": "trajectory_node"},
                                                 {**NODE, "name": "hw_sim_b"}, {"name": "own", "package": "p",
                                                                                 "executable": "e"}]})
    assert [(n.name, n.package, n.executable) for n in sc.nodes] == [
        ("hw_sim", "corhda_hw_sim", "hw_sim"), ("trajectory_node", "corhda_trajectory", "trajectory_node"),
        ("hw_sim_b", "corhda_hw_sim", "hw_sim"), ("own", "p", "e")]
    # a table of the caller's
    table = parse_graph_table({"nodes": {"a": {"package": "pa", "executable": "ea"}}})
    (n,) = parse_scenario({"name": "x", "nodes": [{"name": "a"}]}, table=table).nodes
    assert (n.package, n.executable) == ("pa", "ea")
    with pytest.raises(ScenarioError, match=r"node 'nope' is not in the graph table"):
        table_node("nope")


@pytest.mark.parametrize("nodes,message", [
    ({}, r"nodes: expected a non-empty mapping, got \{\}"),
    ({"a": {"package": "p"}}, r"nodes\.a\.executable: missing; expected a non-empty string"),
    ({"a": {"package": "p", "executable": "e", "managed": "yes"}}, r"nodes\.a\.managed: expected true or false"),
    ({"a": {"package": "p", "executable": "e", "lifecycle": True}}, r"nodes\.a\.lifecycle: unknown key"),
    ({"a": {"package": "p", "executable": "e", "composable": "p.mod"}},
     r"nodes\.a\.composable: expected module:Class, got 'p.mod'"),
    ({"a": {"package": "p", "executable": "e"}, "b": {"package": "p", "executable": "e"}},
     r"nodes\.b\.executable: p/e is node a's already"),
])
def test_a_bad_graph_table_is_refused_on_one_line(nodes, message):
    with pytest.raises(ScenarioError, match=rf"^graph.yaml: {message}") as e:
        parse_graph_table({"nodes": nodes}, "graph.yaml")
    assert "\n" not in str(e.value)
