"""The node graph through real DDS on an isolated domain: launcher, lockstep pick and place.

These start real processes (`ros2 run`-equivalent executables resolved through the ament
index) and assert on what came out of the plant (load cells, plan status in the bag),
not on log lines.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from corhda_launch.launcher import GraphError, GraphLauncher
from corhda_launch.scenario import load_scenario, parse_scenario
from corhda_tools.demo import configure, run_demo

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "scenarios" / "demo.yaml"
#: sim seconds to the first pick in the lockstep demos here (the scenario's 3 s is for a user watching; the
#: trajectory node holds a pick until the controller holds, so a short delay changes nothing else)
FIRST_PICK_AFTER_S = 0.5


def _three_node_graph(extra_traj: dict | None = None) -> dict:
    return {
        "name": "three_nodes",
        "common_parameters": {"robot": "corhda", "ee": "ee1", "use_sim_time": True},
        "nodes": [
            {"name": "hw_sim", "package": "corhda_hw_sim", "executable": "hw_sim",
             "parameters": {"use_sim_time": False, "profile": "thesis_like"},
             "wait_for": ["/corhda/drive/state"]},
            {"name": "hybrid_controller", "package": "corhda_control", "executable": "hybrid_controller",
             "wait_for": ["/corhda/drive/command"]},
            {"name": "trajectory_node", "package": "corhda_trajectory", "executable": "trajectory_node",
             "parameters": dict(extra_traj or {})},
        ],
    }


def test_launcher_starts_and_stops_a_three_node_graph(ros_domain, tmp_path):
    raw = _three_node_graph()
    raw["nodes"][2]["niceness"] = 7                  # the trajectory node started lower (nice +7)
    sc = parse_scenario(raw)
    with GraphLauncher(sc, domain_id=ros_domain, log_dir=tmp_path, echo=False) as g:
        g.wait_ready(90.0)
        time.sleep(3.0)  # let the lockstep loop run
        assert g.poll() is None
        nice = {c.name: os.getpriority(os.PRIO_PROCESS, c.proc.pid) - os.nice(0) for c in g.children}
        assert nice == {"hw_sim": 0, "hybrid_controller": 0, "trajectory_node": 7}, nice
        codes = g.stop()
    assert codes == {"hw_sim": 0, "hybrid_controller": 0, "trajectory_node": 0}, codes
    assert (tmp_path / "hw_sim.log").read_text().count("lockstep plant") == 1
    # the plant advanced under the controller's commands (lockstep needs both)
    hw_log = (tmp_path / "hw_sim.log").read_text()
    ticks = int(hw_log.split("ticks=")[1].split()[0])
    assert ticks > 100, hw_log


def test_launcher_reports_a_crashed_node(ros_domain, tmp_path):
    sc = parse_scenario(_three_node_graph({"robot": str(tmp_path / "missing.yaml")}))
    g = GraphLauncher(sc, domain_id=ros_domain, log_dir=tmp_path, echo=False)
    g.start()
    try:
        with pytest.raises(GraphError, match=r"node trajectory_node exited with code [1-9]"):
            g.wait_ready(90.0)
    finally:
        codes = g.stop()
    assert codes["trajectory_node"] != 0
    assert "cannot read robot description" in (tmp_path / "trajectory_node.log").read_text()


def _picks_file(tmp_path: Path) -> Path:
    f = tmp_path / "picks.csv"
    f.write_text("x,y,z\n0.45,1.0,0.6\n0.70,0.95,0.60\n")
    return f


def _executing_tensions(summary: dict) -> list[dict]:
    return summary["tensions"]["windows"]["executing"]["per_cable"]


@pytest.mark.slow
def test_pick_and_place_through_ros_in_lockstep(tmp_path):
    """hybrid_controller against hw_sim (thesis-like mismatch), lockstep: two cycles end DONE, taut cables."""
    sc = configure(load_scenario(DEMO), picks=2, rate_per_min=40.0, cycle_time_s=1.5,
                   picks_file=str(_picks_file(tmp_path)), start_delay_s=FIRST_PICK_AFTER_S)
    res = run_demo(sc, tmp_path / "bag", timeout_s=240, progress=False)
    assert res.dead_node is None and not res.timed_out
    assert (res.done, res.rejected, res.aborted) == (2, 0, 0)
    s = res.summary
    assert s["cycles"]["done"] == 2 and s["cycles"]["accepted"] == 2
    per_cable = _executing_tensions(s)
    assert len(per_cable) == 8
    f_min = s["tensions"]["f_min_n"]
    assert all(c["min_tension_n"] >= f_min for c in per_cable), per_cable
    assert all(c["id2_pct"] < 15.0 for c in per_cable), per_cable
    assert s["ee"]["position_error_mm"]["max"] < 10.0
    assert s["drive"]["late_commands"]["total"] == 0
    assert (res.report_dir / "tensions.png").stat().st_size > 10_000
    _assert_drive_record_is_the_drive_stream(tmp_path / "bag")


def _assert_drive_record_is_the_drive_stream(bag: Path) -> None:
    """drive/record (100 Hz batches) holds per cycle what drive/state said and the set-point the
    drive applied: the command for the cycle's tick wherever one was applied."""
    import numpy as np

    from corhda_bag.bag import read_messages

    states, cmds, rec = {}, {}, {}
    for topic, _ns, m in read_messages(bag, ["/corhda/drive/state", "/corhda/drive/command", "/corhda/drive/record"]):
        if topic.endswith("state"):
            states[int(m.tick)] = m
        elif topic.endswith("command"):
            cmds.setdefault(int(m.tick), m)
        else:
            n, c = int(m.num_ticks), int(m.num_cables)
            for i in range(n):
                rec[int(m.first_tick) + i] = {f: np.asarray(getattr(m, f)).reshape(n, c)[i] for f in
                                              ("position_counts", "following_error_counts", "status_word",
                                               "setpoint_counts")} | {"source": int(m.command_source[i])}
    assert states and set(states) <= set(rec), sorted(set(states) - set(rec))[:5]
    applied = 0
    for k, st in states.items():
        r = rec[k]
        assert np.array_equal(r["position_counts"], st.position_counts), k
        assert np.array_equal(r["following_error_counts"], st.following_error_counts), k
        assert np.array_equal(r["status_word"], st.status_word) and r["source"] == st.command_source, k
        if st.command_source == 1 and k - 1 in cmds:        # DriveState.COMMAND_APPLIED: tick k-1's command
            assert np.array_equal(r["setpoint_counts"], cmds[k - 1].position_counts), k
            applied += 1
    assert applied > 0.9 * len(states), (applied, len(states))


@pytest.mark.slow
def test_realtime_demo_is_safe_whatever_the_machine_speed(tmp_path):
    """The whole demo graph in realtime mode (hw_sim paced by the wall clock, as a servo bridge is;
    separate processes, recorder on) at 100 picks/min with the demo's scheduling. What holds on any
    machine, fast day or slow: the run ends by itself, every cable stays taut in truth (when the
    link starves the drive side stops along the path), a pick not done ends on a named fault with
    its starvation counted, a round trip is measured for the applied commands. Every pick done and
    the starved share are bench/bench_realtime.py's targets (they depend on the machine's speed)."""
    from corhda_testing.helpers import realtime_run_problems

    sc = configure(load_scenario(DEMO), picks=5, mode="realtime")
    res = run_demo(sc, tmp_path / "bag", timeout_s=240, progress=False)
    assert res.dead_node is None and not res.timed_out, res
    topics = res.summary["topics"]        # the drive stream as drive/record, not the 1 kHz pair
    assert topics.get("/corhda/drive/record", 0) > 0 and "/corhda/drive/state" not in topics, topics
    assert res.rejected == 0, res
    problems = realtime_run_problems(res.summary, 5, res.done, res.controller_fault)
    assert not problems, (problems, res.controller_fault, res.summary["drive"])
    dr = res.summary["drive"]
    if dr["command_round_trip_us"]["n"]:
        assert 0 < dr["command_round_trip_us"]["p50"] <= dr["command_round_trip_us"]["max"], dr


@pytest.mark.slow
def test_composed_graph_completes_a_cycle(tmp_path):
    sc = configure(load_scenario(DEMO), picks=1, rate_per_min=40.0, cycle_time_s=1.5,
                   picks_file=str(_picks_file(tmp_path)), start_delay_s=FIRST_PICK_AFTER_S)
    res = run_demo(sc, tmp_path / "bag", composed=True, timeout_s=240, progress=False, report=False)
    assert res.exit_codes == {"composed": 0, "recorder": 0}, res.exit_codes
    assert (res.done, res.rejected, res.aborted) == (1, 0, 0)


@pytest.mark.slow
def test_the_composed_realtime_demo_is_safe(tmp_path):
    """Every node in one process, realtime (the issue's case: no command reached the drives for 10 s,
    then one 16 mm beyond the drum slackened every cable). Whatever the machine's speed: the run ends,
    every cable stays taut in truth, a pick not done is named (the drive side refuses an implausible
    set-point and stops along the path)."""
    from corhda_testing.helpers import realtime_run_problems

    sc = configure(load_scenario(DEMO), picks=1, mode="realtime")
    res = run_demo(sc, tmp_path / "bag", composed=True, timeout_s=240, progress=False)
    assert not res.timed_out and res.summary is not None, res
    problems = realtime_run_problems(res.summary, 1, res.done, res.controller_fault)
    assert not problems, (problems, res.controller_fault, res.summary["drive"])


@pytest.mark.slow
def test_infeasible_pick_is_rejected_and_causes_no_motion(tmp_path):
    """A pick outside the bins is rejected with a reason before any motion; the next one runs."""
    import numpy as np

    from corhda_bag.bag import read_messages

    picks = tmp_path / "picks.csv"
    picks.write_text("x,y,z\n0.05,1.0,0.1\n0.45,1.0,0.6\n")   # first: outside the task boxes
    sc = configure(load_scenario(DEMO), picks=2, rate_per_min=40.0, cycle_time_s=1.5, picks_file=str(picks),
                   start_delay_s=FIRST_PICK_AFTER_S)
    res = run_demo(sc, tmp_path / "bag", timeout_s=240, progress=False, report=False)
    assert (res.done, res.rejected, res.aborted) == (1, 1, 0)
    statuses = [m for _t, _ns, m in read_messages(tmp_path / "bag", ["/corhda/plan_status"])]
    rejected = [m for m in statuses if m.status == 2]
    assert len(rejected) == 1 and rejected[0].plan_id == 0 and "task" in rejected[0].reason
    # no motion between the rejection and the next accepted plan: the EE stays at the home pose
    plans = [m for _t, _ns, m in read_messages(tmp_path / "bag", ["/corhda/plan"])]
    assert len(plans) == 1 and abs(plans[0].pick_pose.position.x - 0.45) < 1e-12
    t_reject = next(ns for _t, ns, m in read_messages(tmp_path / "bag", ["/corhda/plan_status"]) if m.status == 2)
    t_accept = next(ns for _t, ns, m in read_messages(tmp_path / "bag", ["/corhda/plan_status"]) if m.status == 1)
    truth = [(ns, np.asarray(m.pose)) for _t, ns, m in read_messages(tmp_path / "bag", ["/corhda/sim/ground_truth"])
             if t_reject <= ns <= t_accept]
    assert truth, "no ground truth between the rejection and the next acceptance"
    drift = max(np.linalg.norm(p[:3] - truth[0][1][:3]) for _ns, p in truth)
    assert drift < 0.5e-3, f"EE moved {drift * 1e3:.3f} mm while the rejected pick was handled"
