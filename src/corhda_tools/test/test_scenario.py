"""The launcher's scenario files (corhda_tools.scenario): every shipped scenario loads, and a bad
one is refused with one line naming the file and the key path (the schema of corhda_kinematics)."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from corhda_tools.scenario import ScenarioError, load_scenario, parse_scenario, read_params_file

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
        assert [n.name for n in sc.nodes] == [n.get("name", n["executable"]) for n in raw["nodes"]]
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
    (lambda r: r["nodes"][0].pop("package"), r"nodes\[0\]\.package: missing; expected a non-empty string"),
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
