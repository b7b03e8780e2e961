"""hybrid_controller against ads_bridge and the PLC emulator: the graph of the demo with the drive side
over real ADS traffic on loopback (deterministic: the emulated PLC waits for each set-point, as hw_sim's
lockstep). Real processes on an isolated localhost domain; waits for matching and states, never for time."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from corhda_launch.launch_env import ros_env
from corhda_launch.launcher import GraphLauncher
from corhda_launch.scenario import parse_scenario
from corhda_ros.process import die_with_parent
from corhda_testing.helpers import GraphProbe, PickSender

pytestmark = [pytest.mark.ros, pytest.mark.slow]
STATE_HOLD, STATE_FAULT = 2, 5
F_MIN_N = 20.0


def _exe(name: str) -> str:
    from corhda_launch.ament_lookup import resolve_executable

    return str(resolve_executable("corhda_bridge", name))


@contextlib.contextmanager
def emulator(domain_id: int, log_dir: Path, *args: str):
    """The PLC emulator as its own process (truth on ROS for the probe): yields (address, process).
    Stopped at the end (SIGINT, then SIGKILL), and by the kernel if this process dies."""
    log = (log_dir / "plc_emulator.log").open("w+")
    cmd = [_exe("plc_emulator"), "--truth-namespace", "corhda", "--ee", "ee1", *args]    # the controller's EE
    proc = subprocess.Popen(cmd, env=ros_env(domain_id), stdout=log, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, preexec_fn=die_with_parent)
    try:
        deadline = time.monotonic() + 60
        address = None
        while address is None and time.monotonic() < deadline and proc.poll() is None:
            log.seek(0)
            found = re.search(r"ADS on (127\.\d+\.\d+\.\d+):", log.read())
            address = found.group(1) if found else None
            time.sleep(0.05)
        assert address, f"emulator did not start: {(log_dir / 'plc_emulator.log').read_text()}"
        yield address, proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        log.close()


def _scenario(address: str, bridge: dict | None = None) -> dict:
    return {"name": "ads", "common_parameters": {"robot": "corhda", "ee": "ee1", "use_sim_time": True},
            "nodes": [
                {"name": "ads_bridge", "package": "corhda_bridge", "executable": "ads_bridge",
                 "parameters": {"use_sim_time": False, "mode": "deterministic", "plc_address": address,
                                "publish_clock": True, **(bridge or {})},
                 "wait_for": ["/corhda/drive/state"]},
                {"name": "hybrid_controller", "package": "corhda_control", "executable": "hybrid_controller",
                 "parameters": {"lockstep_liveness_s": 2.0}, "wait_for": ["/corhda/drive/command"]},
                {"name": "force_distribution_node", "package": "corhda_fd", "executable": "force_distribution_node"},
                {"name": "trajectory_node", "package": "corhda_trajectory", "executable": "trajectory_node",
                 "parameters": {"cycle_time_s": 1.5}, "wait_for": ["/corhda/plan"]},
            ]}


def _done(probe: GraphProbe) -> int:
    return sum(1 for m in probe.plan_status if m.status == 4)


def test_the_controller_picks_through_ads_bridge_and_the_emulated_plc(ros_domain, tmp_path):
    with emulator(ros_domain, tmp_path) as (address, plc):
        g = GraphLauncher(parse_scenario(_scenario(address)), domain_id=ros_domain, log_dir=tmp_path, echo=False)
        try:
            g.start()
            g.wait_ready(120.0)
            with GraphProbe(ros_domain) as probe:
                assert probe.spin_until(lambda: probe.controller_state() == STATE_HOLD, 120), \
                    (probe.controller_faults(), g.tail("ads_bridge"), g.tail("hybrid_controller"))
                held = probe.truth_rows
                picks = PickSender(probe)
                picks.send(0.70, 0.95, 0.60)
                assert probe.spin_until(lambda: _done(probe) >= 1 or probe.controller_state() == STATE_FAULT, 180), \
                    [(m.plan_id, m.status, m.reason) for m in probe.plan_status]
                assert _done(probe) == 1, (probe.controller_faults(), g.tail("ads_bridge"))
                tensions = np.asarray(probe.truth_tensions[held:])
                assert tensions.size and tensions.min() >= F_MIN_N, tensions.min()
                diag = probe.diag("ads_bridge")
                assert probe.spin_until(lambda: bool(probe.diag("ads_bridge")), 5)
                diag = probe.diag("ads_bridge")
                assert diag["link_fault"] == "" and int(diag["starved_ticks"]) == 0, diag
        finally:
            codes = g.stop()
        assert plc.poll() is None, "the emulator died"
    assert "starved_ticks=0 path_stops=0" in (tmp_path / "plc_emulator.log").read_text()
    assert codes.get("ads_bridge") == 0, g.tail("ads_bridge")
    text = (tmp_path / "ads_bridge.log").read_text()
    assert "ads_bridge: epoch=" in text and "fault=" not in text.split("ads_bridge: epoch=")[-1], text[-2000:]


def test_a_wrong_ams_address_stops_the_bridge_at_start_with_one_line(ros_domain, tmp_path):
    with emulator(ros_domain, tmp_path) as (address, _):
        r = subprocess.run([_exe("ads_bridge"), "--ros-args", "-p", f"plc_address:={address}",
                            "-p", "ams_net_id:=9.9.9.9.1.1"], env=ros_env(ros_domain), capture_output=True,
                           text=True, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    line = [ln for ln in r.stderr.splitlines() if ln.startswith("ads_bridge:")]
    assert len(line) == 1 and "9.9.9.9.1.1:851" in line[0] and "Target machine not found" in line[0], r.stderr


def _inject(address: str, what: int, argument: int = 0) -> None:
    """Fault injection in the emulator, over ADS (its emulator-only symbols)."""
    import pyads

    conn = pyads.Connection(f"{address}.1.1", 851, address)
    conn.open()
    try:
        conn.write_by_name("GVL_Emulator.nArgument", argument, pyads.PLCTYPE_UDINT)
        conn.write_by_name("GVL_Emulator.nInject", what, pyads.PLCTYPE_UDINT)
    finally:
        conn.close()


def _plc_stop(address: str) -> None:
    import pyads

    conn = pyads.Connection(f"{address}.1.1", 851, address)
    conn.open()
    try:
        conn.write_control(pyads.ADSSTATE_STOP, 0, 0, pyads.PLCTYPE_INT)
    finally:
        conn.close()


def _speed(probe: GraphProbe, rows: int = 1) -> float:
    tw = np.asarray(probe.truth_twists[-rows:]).reshape(-1, 6)
    return float(np.max(np.linalg.norm(tw[:, :3], axis=1))) if len(tw) else 0.0


@contextlib.contextmanager
def _pick_under_way(ros_domain: int, tmp_path: Path, speed_mps: float):
    """The demo's graph over ADS, holding, then a pick sent and moving faster than ``speed_mps``:
    yields (address, emulator process, launcher, probe); stops the graph after."""
    with emulator(ros_domain, tmp_path) as (address, plc):
        g = GraphLauncher(parse_scenario(_scenario(address)), domain_id=ros_domain, log_dir=tmp_path, echo=False)
        try:
            g.start()
            g.wait_ready(120.0)
            with GraphProbe(ros_domain) as probe:
                assert probe.spin_until(lambda: probe.controller_state() == STATE_HOLD, 120), probe.controller_faults()
                PickSender(probe).send(0.70, 0.95, 0.60)
                assert probe.spin_until(lambda: _speed(probe) > speed_mps, 180), "the pick never got under way"
                yield address, plc, g, probe
        finally:
            g.stop()


# Two faults through the graph: the PLC stopped from outside (TwinCAT's tools) and its cyclic task's ring
# stalled. The changed symbol version, the link cut and the hung task end in the same stop and the same
# named link fault, each tested at the link against this emulator (test_ads_link.py), whose fault kind
# this node passes on as it is (a third graph here cost make test ~27 s)
@pytest.mark.parametrize("fault,kind", [("plc_stop", "plc_stop"), ("ring_stall", "ring_")])
def test_an_ads_fault_mid_pick_ends_in_the_stop_along_the_path_and_names_it(ros_domain, tmp_path, fault, kind):
    from corhda_bridge.plc_emulator import INJECT_STALL_RING

    with _pick_under_way(ros_domain, tmp_path, 0.5) as (address, plc, g, probe):
        cut = probe.truth_rows
        {"plc_stop": lambda: _plc_stop(address),
         "ring_stall": lambda: _inject(address, INJECT_STALL_RING, 1)}[fault]()
        assert probe.spin_until(lambda: probe.diag("ads_bridge").get("link_fault_kind", "").startswith(kind),
                                60), probe.diag("ads_bridge")
        assert probe.spin_until(lambda: probe.controller_state() == STATE_FAULT, 60), probe.controller_faults()
        # the emulated PLC's own queue brings the EE to rest along its path; nothing moves after
        assert probe.spin_until(lambda: probe.truth_rows - cut > 2000 and _speed(probe, 300) < 1e-3, 120), \
            _speed(probe, 300)
        tensions = np.asarray(probe.truth_tensions[cut:])
        diag = probe.diag("ads_bridge")
        assert plc.poll() is None, "the emulator died"
    assert "path_stops=1 axis_stops=0" in (tmp_path / "plc_emulator.log").read_text()   # the PLC's own stop
    assert tensions.min() > 5.0, f"a cable went slack in the stop: {tensions.min():.1f} N"
    print(f"{fault}: {diag['message']}; min true tension from the fault on {tensions.min():.1f} N")


def test_the_plc_killed_mid_pick_is_a_named_link_fault_and_a_controller_fault(ros_domain, tmp_path):
    with _pick_under_way(ros_domain, tmp_path, 0.5) as (_, plc, _g, probe):
        plc.kill()
        plc.wait()
        assert probe.spin_until(lambda: probe.diag("ads_bridge").get("link_fault_kind") == "connection", 60), \
            probe.diag("ads_bridge")
        assert "lost" in probe.diag("ads_bridge")["message"]
        assert probe.spin_until(lambda: probe.controller_state() == STATE_FAULT, 60), probe.controller_faults()


def test_signalled_with_the_controller_the_bridge_answers_its_controlled_stop_first(ros_domain, tmp_path):
    """docs/safety.md's stop order as ros2 launch's Ctrl-C gives it (SIGINT to every node at once): the
    bridge keeps answering the controller until its controlled stop has disabled the drives, so the
    PLC's own queue never has to stop them; nothing moves after."""
    with _pick_under_way(ros_domain, tmp_path, 0.3) as (_, plc, g, probe):
        cut = probe.truth_rows
        for name in ("hybrid_controller", "ads_bridge"):
            os.killpg(g.child(name).proc.pid, signal.SIGINT)
        codes = {name: g.child(name).proc.wait(60) for name in ("hybrid_controller", "ads_bridge")}
        assert probe.spin_until(lambda: probe.truth_rows - cut > 500 and _speed(probe, 300) < 1e-3, 120), \
            _speed(probe, 300)
        tensions = np.asarray(probe.truth_tensions[cut:])
        assert plc.poll() is None, "the emulator died"
    assert codes == {"hybrid_controller": 0, "ads_bridge": 0}, codes
    bridge = (tmp_path / "ads_bridge.log").read_text()
    assert "drained: the drives are disabled (the controller's stop ended)" in bridge, bridge[-2000:]
    assert "stopped: controller disabled" in (tmp_path / "hybrid_controller.log").read_text()
    # the PLC's queue was never starved with the drives enabled: no stop of its own
    assert "path_stops=0 axis_stops=0" in (tmp_path / "plc_emulator.log").read_text()
    assert tensions.min() > F_MIN_N, f"{tensions.min():.1f} N"
