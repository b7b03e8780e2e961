"""The ADS demo scenario: the launcher takes it, every executable resolves, the emulator reads its
settings from a launcher's ROS arguments (the graph's other parameters ignored)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from corhda_bridge.plc_emulator import EmulatorError, _ros_parameters
from corhda_launch.scenario import load_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "ads_demo.yaml"


def test_the_ads_demo_scenario_loads_and_its_executables_resolve():
    from corhda_launch.ament_lookup import resolve_executable

    sc = load_scenario(SCENARIO)
    names = [n.name for n in sc.nodes]
    assert names[:2] == ["plc_emulator", "ads_bridge"]          # the PLC first: stopped last
    assert "hw_sim" not in names
    for n in sc.nodes:
        assert resolve_executable(n.package, n.executable).is_file()
    emu, bridge = sc.nodes[0], sc.nodes[1]
    assert emu.parameters["address"] == bridge.parameters["plc_address"]
    assert bridge.parameters["mode"] == emu.parameters["mode"] == "deterministic"
    assert emu.parameters["ee"] == bridge.parameters["ee"] == "ee1"       # the controller's EE


def test_the_emulator_takes_its_settings_from_a_launchers_ros_arguments(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"address": "127.0.0.9", "mode": "realtime",
                                                             "robot": "corhda", "use_sim_time": True}}}))
    got = _ros_parameters(["--ros-args", "-r", "__node:=plc_emulator", "--params-file", str(f), "-p", "wait_s:=0.5"])
    assert got == {"address": "127.0.0.9", "mode": "realtime", "wait_s": 0.5}
    with pytest.raises(EmulatorError, match="params file"):
        _ros_parameters(["--ros-args", "--params-file", str(tmp_path / "none.yaml")])
