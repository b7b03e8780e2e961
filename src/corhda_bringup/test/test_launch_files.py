"""The launch files of corhda_bringup, parsed without the `launch` package (not on PyPI here).

Each launch file runs against small stand-ins of launch/launch_ros that record the actions it
builds; the test then checks the node set, that each executable is a console script of its
package, that every params file exists and each of its parameters is declared by that node (the
real node class, constructed with those values: names and types), the namespace argument, the
lifecycle sequence of the managed nodes and each node's /clock remap rule; that every node is the
graph table's (config/graph.yaml: package, executable, managed), as the launcher's and the demo
scenario's. And that the project's launcher reads the same files and puts /clock where they do.
Where the real launch and launch_ros import (a stock Jazzy install, or their sources on PYTHONPATH),
the remap rules are also checked as launch_ros expands them into each node's command line.
"""

from __future__ import annotations

import ast
import importlib
import runpy
import sys
import types
from pathlib import Path

import pytest
import yaml

PKG = Path(__file__).resolve().parents[1]
SRC = PKG.parent
ROOT = SRC.parent
LAUNCH = PKG / "launch"

SIM = {"hw_sim", "hybrid_controller", "force_distribution_node", "trajectory_node", "tf_publisher",
       "marker_publisher"}
EXPECTED = {"demo.launch.py": SIM | {"pick_pose_publisher"}, "sim.launch.py": SIM,
            "hardware.launch.py": SIM - {"hw_sim"}}
MANAGED = {"hw_sim", "hybrid_controller"}          # of the launch files' nodes (ads_bridge too: its own test)


class Recorded:
    """Any launch action or substitution: its kind and the arguments it was built with."""

    def __init__(self, kind: str, *args, **kwargs) -> None:
        self.kind, self.args, self.kwargs = kind, args, kwargs


def _fake_launch_modules() -> dict[str, types.ModuleType]:
    def module(name: str, **classes) -> types.ModuleType:
        m = types.ModuleType(name)
        for cls_name, kind in classes.items():
            setattr(m, cls_name, lambda *a, _k=kind, **kw: Recorded(_k, *a, **kw))
        return m

    class Substitution:        # graph.ClockTopic derives from it
        def __init__(self) -> None:
            pass

    def perform_substitutions(context: dict, subs: list) -> str:
        """The stand-in's LaunchConfiguration reads the context's launch arguments, text is text."""
        return "".join(context[s.args[0]] if isinstance(s, Recorded) else s for s in subs)

    mods = {
        "launch": module("launch", LaunchDescription="LaunchDescription", LaunchContext="LaunchContext"),
        "launch.utilities": module("launch.utilities"),
        "launch.actions": module("launch.actions", DeclareLaunchArgument="DeclareLaunchArgument",
                                 EmitEvent="EmitEvent", RegisterEventHandler="RegisterEventHandler",
                                 SetEnvironmentVariable="SetEnvironmentVariable", OpaqueFunction="OpaqueFunction"),
        "launch.events": module("launch.events", matches_action="matches_action"),
        "launch.substitutions": module("launch.substitutions", LaunchConfiguration="LaunchConfiguration"),
        "launch_ros": module("launch_ros"),
        "launch_ros.actions": module("launch_ros.actions", Node="Node", LifecycleNode="LifecycleNode"),
        "launch_ros.event_handlers": module("launch_ros.event_handlers", OnStateTransition="OnStateTransition"),
        "launch_ros.events": module("launch_ros.events"),
        "launch_ros.events.lifecycle": module("launch_ros.events.lifecycle", ChangeState="ChangeState"),
    }
    mods["launch"].Substitution = Substitution
    mods["launch.utilities"].normalize_to_list_of_substitutions = lambda s: list(s) if isinstance(s, list) else [s]
    mods["launch.utilities"].perform_substitutions = perform_substitutions
    return mods


@pytest.fixture
def load_launch(monkeypatch):
    """Run a launch file against the stand-ins; its LaunchDescription's entities."""
    for name, mod in _fake_launch_modules().items():
        monkeypatch.setitem(sys.modules, name, mod)
    monkeypatch.delitem(sys.modules, "corhda_bringup.graph", raising=False)

    def load(file_name: str, **launch_args: str) -> list[Recorded]:
        """The entities, an OpaqueFunction's (and a nested LaunchDescription's) in its place, run with the
        declared arguments' defaults and ``launch_args``."""
        ns = runpy.run_path(str(LAUNCH / file_name))
        ld = ns["generate_launch_description"]()
        assert ld.kind == "LaunchDescription"
        context = {"namespace": "corhda"}
        out: list[Recorded] = []

        def visit(entities) -> None:
            for e in entities:
                if e.kind == "DeclareLaunchArgument":
                    context.setdefault(e.args[0], e.kwargs.get("default_value", ""))
                if e.kind == "LaunchDescription":
                    visit(e.args[0])
                elif e.kind == "OpaqueFunction":
                    visit(e.kwargs["function"]({**context, **launch_args}))
                else:
                    out.append(e)

        visit(ld.args[0])
        return out

    yield load
    sys.modules.pop("corhda_bringup.graph", None)


def _nodes(entities: list[Recorded]) -> dict[str, Recorded]:
    return {e.kwargs["name"]: e for e in entities if e.kind in ("Node", "LifecycleNode")}


def _console_scripts(package: str) -> set[str]:
    tree = ast.parse((SRC / package / "setup.py").read_text())
    scripts = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for k, v in zip(node.keys, node.values, strict=True):
                if isinstance(k, ast.Constant) and k.value == "console_scripts" and isinstance(v, ast.List):
                    scripts |= {e.value.split("=")[0].strip() for e in v.elts if isinstance(e, ast.Constant)}
    return scripts


def _parameters(node: Recorded) -> dict:
    """The node's parameters as launch gives them: params files, then override dicts."""
    out: dict = {}
    for p in node.kwargs["parameters"]:
        if isinstance(p, dict):
            out.update(p)
        else:
            raw = yaml.safe_load(Path(p).read_text())
            assert list(raw) == ["/**"], f"{p}: one '/**' key (the file belongs to the node that loads it)"
            out.update(raw["/**"]["ros__parameters"])
    return out


@pytest.mark.parametrize("file_name", sorted(EXPECTED))
def test_node_set_executables_and_namespace(load_launch, file_name):
    entities = load_launch(file_name)
    nodes = _nodes(entities)
    assert set(nodes) == EXPECTED[file_name]
    (arg,) = [e for e in entities if e.kind == "DeclareLaunchArgument" and e.args == ("namespace",)]
    assert arg.kwargs["default_value"] == "corhda"
    for name, node in nodes.items():
        pkg, exe = node.kwargs["package"], node.kwargs["executable"]
        assert exe in _console_scripts(pkg), f"{name}: {pkg} has no console script {exe}"
        ns = node.kwargs["namespace"]
        assert ns.kind == "LaunchConfiguration" and ns.args == ("namespace",)
        assert node.kind == ("LifecycleNode" if name in MANAGED else "Node"), name
        files = [p for p in node.kwargs["parameters"] if not isinstance(p, dict)]
        assert len(files) == 1 and Path(files[0]).is_file(), files
        assert Path(files[0]).name == f"{name}.yaml"
        if name in MANAGED:
            assert _parameters(node)["autostart"] is False     # the sequence below drives it


def _sequence(entities: list[Recorded]) -> list[tuple[str, str]]:
    """The lifecycle transitions in the order they happen: the emitted one, then each handler's
    entities once its target reached its goal state."""
    from lifecycle_msgs.msg import Transition

    names = {Transition.TRANSITION_CONFIGURE: "configure", Transition.TRANSITION_ACTIVATE: "activate"}
    goal_of = {"configure": ("configuring", "inactive"), "activate": ("activating", "active")}

    def step(emit: Recorded) -> tuple[Recorded, str]:
        event = emit.kwargs["event"]
        target = event.kwargs["lifecycle_node_matcher"].args[0]
        return target, names[event.kwargs["transition_id"]]

    handlers = [e.args[0] for e in entities if e.kind == "RegisterEventHandler"]
    (first,) = [e for e in entities if e.kind == "EmitEvent"]
    seq, current = [], step(first)
    while True:
        seq.append((current[0].kwargs["name"], current[1]))
        nxt = [h for h in handlers if h.kwargs["target_lifecycle_node"] is current[0]
               and (h.kwargs["start_state"], h.kwargs["goal_state"]) == goal_of[current[1]]]
        if not nxt:
            break
        assert len(nxt) == 1 and nxt[0].kwargs["handle_once"] is True
        handlers.remove(nxt[0])
        (current,) = [step(e) for e in nxt[0].kwargs["entities"]]
    assert not handlers, "handlers never reached"
    return seq


def test_lifecycle_sequence_is_the_launchers(load_launch):
    # configure both, then activate the drive side first (corhda_launch.launcher.wait_ready)
    for f in ("demo.launch.py", "sim.launch.py"):
        assert _sequence(load_launch(f)) == [("hw_sim", "configure"), ("hybrid_controller", "configure"),
                                             ("hw_sim", "activate"), ("hybrid_controller", "activate")]
    assert _sequence(load_launch("hardware.launch.py")) == [("hybrid_controller", "configure"),
                                                           ("hybrid_controller", "activate")]
    # bridge:=ads: the bridge is the drive side, configured and activated before the controller
    assert _sequence(load_launch("hardware.launch.py", bridge="ads")) == [
        ("ads_bridge", "configure"), ("hybrid_controller", "configure"), ("ads_bridge", "activate"),
        ("hybrid_controller", "activate")]


def test_hardware_launch_with_the_ads_bridge(load_launch):
    nodes = _nodes(load_launch("hardware.launch.py", bridge="ads", plc_address="127.0.0.41"))
    assert set(nodes) == EXPECTED["hardware.launch.py"] | {"ads_bridge"}
    bridge = nodes["ads_bridge"]
    assert bridge.kind == "LifecycleNode" and "ads_bridge" in _console_scripts("corhda_bridge")
    params = _parameters(bridge)
    assert params["autostart"] is False and params["mode"] == "realtime" and params["use_sim_time"] is False
    assert params["plc_address"] == "127.0.0.41" and params["ams_net_id"] == ""
    assert params["drain_timeout_s"] < 5.0          # its drain ends before ros2 launch's SIGTERM
    assert _parameters(nodes["hybrid_controller"])["mode"] == "realtime"     # as the bridge's: wall clock
    default = _parameters(_nodes(load_launch("hardware.launch.py", bridge="ads"))["ads_bridge"])
    assert default["plc_address"] == "127.0.0.1"      # no plc_address:=: the params file's
    with pytest.raises(ValueError, match="bridge:=sim"):
        load_launch("hardware.launch.py", bridge="sim")


@pytest.mark.ros
def test_the_ads_bridges_parameters_are_declared_by_it(load_launch, ros_context):
    from rclpy.parameter import Parameter

    from corhda_bridge.ads_bridge_node import AdsBridgeNode

    ctx, _dom = ros_context
    params = _parameters(_nodes(load_launch("hardware.launch.py", bridge="ads"))["ads_bridge"])
    inst = AdsBridgeNode(context=ctx, namespace="/corhda_params_check", enable_rosout=False,
                         parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    try:
        declared = set(inst.list_parameters([], 0).names)
        assert set(params) <= declared, sorted(set(params) - declared)
        assert all(inst.get_parameter(k).value == v for k, v in params.items())
    finally:
        inst.destroy_node()


def _node_class(package: str, executable: str):
    from corhda_launch.scenario import table_entry

    module, cls = table_entry(package, executable).composable.split(":")
    return getattr(importlib.import_module(module), cls)


@pytest.mark.ros
def test_every_parameter_is_declared_by_its_node(load_launch, ros_context):
    """Construct each node class with its launch parameters (rclpy checks each value's type) and
    compare the file's names with the parameters the node declares."""
    from rclpy.parameter import Parameter

    ctx, _dom = ros_context
    checked = set()
    for f in sorted(EXPECTED):
        for name, node in _nodes(load_launch(f)).items():
            params = _parameters(node)
            key = (node.kwargs["package"], node.kwargs["executable"], tuple(sorted(params.items(), key=str)))
            if key in checked:
                continue
            checked.add(key)
            cls = _node_class(node.kwargs["package"], node.kwargs["executable"])
            inst = cls(context=ctx, namespace="/corhda_params_check", enable_rosout=False,
                       parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
            try:
                declared = set(inst.list_parameters([], 0).names)
                assert set(params) <= declared, f"{f} {name}: undeclared {sorted(set(params) - declared)}"
                for k, v in params.items():
                    assert inst.get_parameter(k).value == v, (f, name, k)
            finally:
                inst.destroy_node()
    assert len(checked) >= 8


def test_the_launcher_reads_the_same_params_files(load_launch):
    from corhda_launch.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "demo.yaml")
    launched = _nodes(load_launch("demo.launch.py"))
    assert {n.name for n in sc.nodes} == set(launched)
    for spec in sc.nodes:
        node = launched[spec.name]
        assert (spec.package, spec.executable) == (node.kwargs["package"], node.kwargs["executable"])
        assert spec.params_file == f"corhda_bringup/config/{spec.name}.yaml"
        file_params = {k: v for k, v in _parameters(node).items() if k != "autostart"}
        assert spec.parameters == file_params, spec.name      # the demo adds nothing of its own
    assert sc.namespace == "corhda"


def test_the_launch_files_the_launcher_and_the_demo_agree_with_the_graph_table(load_launch):
    """One table: each node a launch file starts is the graph table's (package, executable, LifecycleNode
    where managed), the launcher manages the same nodes, and the demo scenario's nodes are the table's."""
    from corhda_launch.launcher import managed
    from corhda_launch.scenario import graph_table, load_scenario, parse_graph_table

    table = graph_table()
    assert dict(table) == dict(parse_graph_table(yaml.safe_load((PKG / "config" / "graph.yaml").read_text())))
    launched = {}
    for f, kw in [(f, {}) for f in sorted(EXPECTED)] + [("hardware.launch.py", {"bridge": "ads"})]:
        launched.update(_nodes(load_launch(f, **kw)))
    assert set(launched) <= set(table)
    for name, node in launched.items():
        e = table[name]
        assert (node.kwargs["package"], node.kwargs["executable"]) == (e.package, e.executable), name
        assert node.kind == ("LifecycleNode" if e.managed else "Node"), name
    assert {n for n in launched if table[n].managed} == MANAGED | {"ads_bridge"}
    sc = load_scenario(ROOT / "scenarios" / "demo.yaml")
    for spec in sc.nodes:
        e = table[spec.name]
        assert (spec.package, spec.executable, managed(spec)) == (e.package, e.executable, e.managed), spec.name


def test_config_and_scenarios_are_installed():
    setup = (PKG / "setup.py").read_text()
    for d in ("launch/*.launch.py", "config/*.yaml", "scenarios/*.yaml", "scenarios/validation/*.yaml"):
        assert f"glob('{d}')" in setup, d
    assert (ROOT / "scenarios").resolve() == (PKG / "scenarios").resolve()
    share = ROOT / "install" / "corhda_bringup" / "share" / "corhda_bringup"
    if share.is_dir():        # the workspace is built: the files are where launch looks
        for sub in ("launch/demo.launch.py", "config/hw_sim.yaml", "config/graph.yaml", "scenarios/demo.yaml"):
            assert (share / sub).exists(), sub


def test_the_stand_ins_record_what_a_launch_file_builds(load_launch, tmp_path):
    """The check can fail: a launch file with an unknown executable or a node outside the namespace."""
    bad = tmp_path / "bad.launch.py"
    bad.write_text("from launch import LaunchDescription\nfrom launch_ros.actions import Node\n"
                   "def generate_launch_description():\n"
                   "    return LaunchDescription([Node(package='corhda_fd', executable='nope', name='x',"
                   " namespace='/', parameters=[])])\n")
    ld = runpy.run_path(str(bad))["generate_launch_description"]()
    (node,) = ld.args[0]
    assert node.kwargs["executable"] not in _console_scripts("corhda_fd")
    assert getattr(node.kwargs["namespace"], "kind", None) != "LaunchConfiguration"


def test_the_graph_sends_user_data_over_udp_unless_told_otherwise(load_launch, monkeypatch):
    """Every launch file names the packaged Fast DDS profile (user data over UDPv4, never through a
    shared-memory port: corhda_ros/transport.py) unless the environment names a profile file."""
    from corhda_ros.transport import PROFILES_ENV, default_profile_path, profile_xml

    monkeypatch.delenv(PROFILES_ENV, raising=False)
    for file_name in sorted(EXPECTED):
        env = [e for e in load_launch(file_name) if e.kind == "SetEnvironmentVariable"]
        assert [e.args for e in env] == [(PROFILES_ENV, str(default_profile_path()))], file_name
    assert default_profile_path().read_text() == profile_xml()
    monkeypatch.setenv(PROFILES_ENV, "/elsewhere/profiles.xml")
    assert not [e for e in load_launch("demo.launch.py") if e.kind == "SetEnvironmentVariable"]


# namespace argument -> where the launcher puts /clock (its rule; [] keeps /clock)
NAMESPACES = ("corhda", "/corhda", "robot_b", "/robot_a", "lab/robot_c")


def _launcher_clock(namespace: str, tmp_path: Path) -> str:
    """The topic the project's launcher gives a graph's /clock in ``namespace``."""
    from corhda_launch.launcher import GraphLauncher
    from corhda_launch.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "demo.yaml")
    rule = GraphLauncher(sc, domain_id=0, log_dir=tmp_path, echo=False, namespace=namespace).clock_remap()
    if not rule:
        return "/clock"
    assert rule[0] == "-r" and rule[1].startswith("/clock:="), rule
    return rule[1].split(":=", 1)[1]


def test_every_node_remaps_clock_like_the_launcher(load_launch, tmp_path):
    """Each node of each launch file maps /clock to the graph's clock: /<ns>/clock outside the
    default namespace, /clock (an identity rule) in it, the topic the launcher gives the same graph."""
    for file_name in sorted(EXPECTED):
        for name, node in _nodes(load_launch(file_name)).items():
            ((src, dst),) = node.kwargs["remappings"]
            assert src == "/clock", (file_name, name)
            for ns in NAMESPACES:
                assert dst.perform({"namespace": ns}) == _launcher_clock(ns, tmp_path), (file_name, name, ns)
    assert _launcher_clock("robot_b", tmp_path) == "/robot_b/clock"      # the check can fail
    assert _launcher_clock("corhda", tmp_path) == "/clock"


def _real_launch():
    """The real launch and launch_ros, or a skip naming what is missing."""
    for mod in ("launch", "launch_ros.actions"):
        try:
            importlib.import_module(mod)
        except ImportError as exc:
            pytest.skip(f"the real {mod} does not import here ({exc}): a stock Jazzy install has it, or put "
                        "ros2/launch and ros2/launch_ros (jazzy) on PYTHONPATH")
    if getattr(sys.modules["launch"], "__file__", None) is None:
        pytest.skip("'launch' here is a namespace package, not ros2/launch")


def _real_entities(entities, context) -> list:
    """The entities as launch runs them: an OpaqueFunction's (with the declared defaults) and a nested
    LaunchDescription's in its place."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.utilities import perform_substitutions

    out = []
    for e in entities:
        if isinstance(e, DeclareLaunchArgument):
            context.launch_configurations.setdefault(e.name, perform_substitutions(context, e.default_value))
        if isinstance(e, LaunchDescription):
            out += _real_entities(e.entities, context)
        elif isinstance(e, OpaqueFunction):
            out += _real_entities(e.execute(context) or [], context)
        else:
            out.append(e)
    return out


def test_real_launch_ros_expands_the_clock_remap(tmp_path):
    """The launch files loaded by the real launch/launch_ros: each node's expanded remap rules and its
    command line carry ``-r /clock:=<the launcher's clock>`` for each namespace argument."""
    _real_launch()
    from launch import LaunchContext
    from launch.utilities import perform_substitutions
    from launch_ros.actions import Node

    from corhda_ros.ros_contract import node_namespace as rc_namespace

    sys.modules.pop("corhda_bringup.graph", None)      # never the stand-ins' import
    seen = 0
    for file_name in sorted(EXPECTED):
        for ns in NAMESPACES:
            ld = runpy.run_path(str(LAUNCH / file_name))["generate_launch_description"]()
            context = LaunchContext()
            context.launch_configurations["namespace"] = ns
            nodes = [e for e in _real_entities(ld.entities, context) if isinstance(e, Node)]
            for n in nodes:
                n._perform_substitutions(context)      # what Node.execute does before it starts the process
            assert {n.node_name for n in nodes} == {f"{rc_namespace(ns)}/{x}" for x in EXPECTED[file_name]}
            clock = _launcher_clock(ns, tmp_path)
            for n in nodes:
                assert n.expanded_remapping_rules == [("/clock", clock)], (file_name, ns, n.node_name)
                context.extend_locals({"ros_specific_arguments": {      # as Node.execute sets them
                    "name": f"__node:={n.node_name.rsplit('/', 1)[1]}", "ns": f"__ns:={n.expanded_node_namespace}"}})
                cmd = [perform_substitutions(context, part) for part in n.cmd]
                i = cmd.index(f"/clock:={clock}")
                assert cmd[i - 1] == "-r" and cmd.index("--ros-args") < i, cmd
                seen += 1
    assert seen == len(NAMESPACES) * sum(len(v) for v in EXPECTED.values())
