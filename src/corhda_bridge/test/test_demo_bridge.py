"""`corhda demo --bridge ads`: the demo's graph with the drive side over ADS (ads_bridge and the PLC
emulator in place of hw_sim, deterministic). The scenario it runs, the combinations it refuses with one
line, and a real run: the demo completes its picks over ADS with every cable taut in truth."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from corhda_bridge.plc_emulator import EmulatorError, free_address
from corhda_launch.scenario import ScenarioError, load_scenario
from corhda_tools.demo import configure, with_ads_bridge

ROOT = Path(__file__).resolve().parents[3]
DEMO = ROOT / "scenarios" / "demo.yaml"
ADS_DEMO = Path(__file__).resolve().parents[1] / "scenarios" / "ads_demo.yaml"
STATE_HOLD = 2


def _corhda(*args: str, env: dict | None = None, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "corhda_tools.cli", *args], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT)


def test_the_ads_demo_graph_is_the_demo_with_the_drive_side_over_ads():
    demo = configure(load_scenario(DEMO), picks=3)
    sc = with_ads_bridge(demo, "127.0.0.45")
    names = [n.name for n in sc.nodes]
    assert names[:2] == ["plc_emulator", "ads_bridge"] and "hw_sim" not in names      # the PLC stopped last
    assert set(names[2:]) == {n.name for n in demo.nodes} - {"hw_sim"}
    emu, bridge = sc.nodes[0], sc.nodes[1]
    hw = next(n for n in demo.nodes if n.name == "hw_sim")
    assert emu.parameters["address"] == bridge.parameters["plc_address"] == "127.0.0.45"
    assert emu.parameters["mode"] == bridge.parameters["mode"] == "deterministic"
    assert emu.parameters["ee"] == hw.parameters["ee"] and emu.parameters["profile"] == hw.parameters["profile"]
    assert bridge.parameters["publish_clock"] is True and bridge.parameters["use_sim_time"] is False
    assert bridge.wait_for == hw.wait_for
    # the same drive side as the scenario of docs/bridge.md
    ref = {n.name: n for n in load_scenario(ADS_DEMO).nodes}
    for node, keys in ((emu, ("mode", "ee", "profile", "axes")),
                       (bridge, ("mode", "axes", "publish_clock", "use_sim_time"))):
        for key in keys:
            assert node.parameters[key] == ref[node.name].parameters[key], (node.name, key)
    topics = sc.record["topics"]
    assert "drive/path" in topics and "drive/record" not in topics          # hw_sim's record has no publisher
    assert [t for t in topics if t not in ("drive/path",)] == [t for t in demo.record["topics"] if t != "drive/record"]
    assert sc.nodes[2:] == tuple(n for n in demo.nodes if n.name != "hw_sim")


def test_what_the_ads_drive_side_cannot_do_is_refused_with_one_line():
    with pytest.raises(ScenarioError, match=r"--mode realtime: not yet; .*bench_bridge.py"):
        with_ads_bridge(configure(load_scenario(DEMO), mode="realtime", sched_priority=0), "127.0.0.45")
    bare = load_scenario(ADS_DEMO)
    with pytest.raises(ScenarioError, match="has no hw_sim node"):
        with_ads_bridge(bare, "127.0.0.45")
    from dataclasses import replace

    demo = load_scenario(DEMO)
    odd = replace(demo, nodes=tuple(replace(n, parameters={**n.parameters, "initial_pose": [0.5] * 6})
                                    if n.name == "hw_sim" else n for n in demo.nodes))
    with pytest.raises(ScenarioError, match="hw_sim's initial_pose has no counterpart in the PLC emulator"):
        with_ads_bridge(odd, "127.0.0.45")


@pytest.mark.parametrize("args, why", [
    (["--mode", "realtime"], "--bridge ads with --mode realtime: not yet"),
    (["--composed"], "--bridge ads: the PLC emulator is an ADS server in a process of its own"),
])
@pytest.mark.slow  # a CLI process per case: ~2 s each
def test_the_cli_refuses_combinations_that_make_no_sense(tmp_path, args, why):
    r = _corhda("demo", "--bridge", "ads", *args, "--out", str(tmp_path / "bag"))
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"corhda demo: {why}"), r.stderr
    assert not (tmp_path / "bag").exists()


def test_a_free_address_is_one_the_emulator_can_take(monkeypatch):
    monkeypatch.setenv("CORHDA_ADS_HOSTS", "40-59")
    address = free_address()
    assert re.fullmatch(r"127\.0\.0\.(4\d|5\d)", address)
    monkeypatch.setenv("CORHDA_ADS_HOSTS", "7")
    with pytest.raises(EmulatorError, match="CORHDA_ADS_HOSTS='7': expected a range"):
        free_address()


@pytest.mark.ros
@pytest.mark.slow
def test_the_demo_over_ads_completes_its_picks_with_every_cable_taut(ros_domain, tmp_path):
    """Two picks at the demo's 100 picks/min (back to back: the first plan's commands name the second's
    drive path), the drives behind the emulated PLC over ADS; every cable at or above f_min in truth from
    the end of tensioning (the controller's first hold) to the end of the run."""
    from corhda_bag.bag import read_messages
    from corhda_kinematics.robot import load_robot
    from corhda_launch.launch_env import ros_env

    out = tmp_path / "bag"
    env = ros_env(ros_domain)
    env.setdefault("CORHDA_ADS_HOSTS", "40-59")
    r = _corhda("demo", "--bridge", "ads", "--picks", "2", "--start-delay", "0.5", "--no-report", "--timeout", "100",
                "--out", str(out), "--domain", str(ros_domain), env=env, timeout=150)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert "[demo] 2 picks done, 0 rejected, 0 aborted" in r.stdout, r.stdout[-2000:]
    logs = Path(re.search(r"logs in (\S+)", r.stdout).group(1))
    emulator = (logs / "plc_emulator.log").read_text()
    assert "starved_ticks=0 path_stops=0 axis_stops=0 refused_setpoints=0" in emulator, emulator
    bridge = (logs / "ads_bridge.log").read_text()
    assert "starved_ticks=0" in bridge and "path_stops=0 axis_stops=0" in bridge, bridge[-2000:]
    # no link or PLC fault, also while the demo stops the graph (the bridge's heartbeat goes on between
    # the controller's last command and the end of the stream: BridgeLoop.keepalive_s)
    assert "set-point stream ended" in bridge and "fault" not in bridge, bridge[-2000:]

    held = min(int(m.first_tick) + k for _t, _ns, m in read_messages(out, ["/corhda/controller/status"])
               for k, s in enumerate(m.row_state) if s == STATE_HOLD)
    rows = []
    for _t, _ns, m in read_messages(out, ["/corhda/sim/ground_truth"]):
        f = np.asarray(m.true_tension_n).reshape(int(m.num_ticks), int(m.num_cables))
        ticks = int(m.first_tick) + np.arange(int(m.num_ticks))
        rows.append(f[ticks >= held])
    truth = np.concatenate(rows)
    f_min = load_robot("corhda").tension.f_min_n
    assert len(truth) > 1000 and truth.min() >= f_min, (truth.min(), truth.min(axis=0))
    paths = [int(m.path_id) for _t, _ns, m in read_messages(out, ["/corhda/drive/path"])]
    nexts = {(int(m.path_id), int(m.next_path_id)) for _t, _ns, m in read_messages(out, ["/corhda/drive/command"])
             if m.next_path_id}
    assert len(paths) == 2 and (paths[0], paths[1]) in nexts, (paths, nexts)
    print(f"min true tension from hold {truth.min():.1f} N over {len(truth)} ticks; {os.getloadavg()[0]:.1f} load")
