"""docs/hardware.md names only commands that exist: every `corhda ...` line of its shell blocks parses with
the CLI's own argparse, every `ros2 launch` names a launch file and its declared arguments, every
`ros2 run` a console script (and, for the bridge's nodes, their options and parameters)."""

from __future__ import annotations

import ast
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
DOC = ROOT / "docs" / "hardware.md"


def _commands(text: str) -> list[list[str]]:
    out = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.splitlines():
            line = line.split("#", 1)[0].strip()
            if line and not line.startswith(". "):
                out.append(shlex.split(line))
    return out


def _console_scripts(package: str) -> set[str]:
    tree = ast.parse((ROOT / "src" / package / "setup.py").read_text())
    return {e.value.split("=")[0].strip() for node in ast.walk(tree) if isinstance(node, ast.List)
            for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str) and "=" in e.value}


def _node_parameters(source: Path) -> set[str]:
    text = source.read_text() + (ROOT / "src/corhda_ros/corhda_ros/ros_qos.py").read_text()
    return set(re.findall(r"\bd\(\"(\w+)\"", text)) | set(re.findall(r"declare_parameter\(\"(\w+)\"", text)) \
        | {"use_sim_time"}


def check_command(argv: list[str]) -> None:
    """AssertionError (or argparse's SystemExit) naming what does not exist."""
    if argv[0] == "corhda":
        from corhda_tools.cli import build_parser

        build_parser().parse_args(argv[1:])
        return
    assert argv[0] == "ros2", f"not a corhda or ros2 command: {argv}"
    verb, package, target, rest = argv[1], argv[2], argv[3], argv[4:]
    if verb == "launch":
        path = ROOT / "src" / package / "launch" / target
        assert path.is_file(), f"no launch file {package}/{target}"
        declared = set(re.findall(r"DeclareLaunchArgument\(\s*\"(\w+)\"", path.read_text()))
        if "graph(" in path.read_text():
            declared.add("namespace")                        # corhda_bringup.graph declares it
        for arg in rest:
            name = arg.split(":=", 1)[0]
            assert ":=" in arg and name in declared, f"{target}: no launch argument {name!r} ({sorted(declared)})"
        return
    assert verb == "run", f"ros2 {verb}: only run and launch are checked"
    assert target in _console_scripts(package), f"{package} has no console script {target}"
    if target == "plc_emulator":
        from corhda_bridge import plc_emulator

        opts = set(re.findall(r"add_argument\(\"(--[\w-]+)\"", Path(plc_emulator.__file__).read_text()))
        for a in rest:
            assert not a.startswith("--") or a in opts, f"plc_emulator has no option {a}"
    if target == "ads_bridge":
        params = _node_parameters(ROOT / "src/corhda_bridge/corhda_bridge/ads_bridge_node.py")
        for flag, value in zip(rest, rest[1:], strict=False):
            if flag == "-p":
                assert value.split(":=", 1)[0] in params, f"ads_bridge has no parameter {value}"


def test_the_hardware_doc_names_only_commands_that_exist():
    commands = _commands(DOC.read_text())
    assert len(commands) >= 8
    kinds = {c[0] if c[0] == "corhda" else " ".join(c[:2]) for c in commands}
    assert kinds == {"corhda", "ros2 run", "ros2 launch"}
    for argv in commands:
        try:
            check_command(argv)
        except SystemExit as exc:
            pytest.fail(f"docs/hardware.md: {shlex.join(argv)} does not parse (exit {exc.code})")


@pytest.mark.parametrize("line", [
    "corhda commission --bags B --out x.yaml",
    "corhda comission --bag B --out x.yaml",
    "ros2 launch corhda_bringup hardware.launch.py bridge:=ads plc:=1.2.3.4",
    "ros2 launch corhda_bringup nope.launch.py",
    "ros2 run corhda_bridge ads_bridge --ros-args -p plc_adress:=1.2.3.4",
    "ros2 run corhda_bridge plc_emulator --adress 127.0.0.41",
    "ros2 run corhda_bridge nope",
])
def test_the_check_refuses_what_does_not_exist(line):
    with pytest.raises((AssertionError, SystemExit)):
        check_command(shlex.split(line))
