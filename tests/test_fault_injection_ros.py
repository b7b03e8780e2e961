"""Fault injection against the running graph (issue R2): one test per defect class, each asserting
from the plant's ground truth that nothing moved that should not, and that the error or the stop
was reported. Real processes on an isolated localhost domain, lockstep unless said otherwise."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from corhda_launch.launch_env import ros_env, wait_until
from corhda_launch.launcher import GraphLauncher
from corhda_launch.scenario import parse_scenario
from corhda_ros import ros_contract as rc
from corhda_testing.helpers import GraphProbe, PickSender

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "bags" / "sample_cycle"
STATE_HOLD, STATE_EXECUTING, STATE_FAULT, STATE_DISABLED = 2, 3, 5, 0
STILL_MPS = 1e-3          # "nothing moved": EE speed below 1 mm/s


def _graph(hw: dict | None = None, ctl: dict | None = None, traj: dict | None = None,
           lockstep_liveness_s: float | None = 1.0) -> dict:
    """The fault graph (lockstep); lockstep_liveness_s None: the controller's own default."""
    liveness = {} if lockstep_liveness_s is None else {"lockstep_liveness_s": lockstep_liveness_s}
    return {"name": "faults", "common_parameters": {"robot": "corhda", "ee": "ee1", "use_sim_time": True},
            "nodes": [
                {"name": "hw_sim", "package": "corhda_hw_sim", "executable": "hw_sim",
                 "parameters": {"use_sim_time": False, "profile": "thesis_like", **(hw or {})},
                 "wait_for": ["/corhda/drive/state"]},
                {"name": "hybrid_controller", "package": "corhda_control", "executable": "hybrid_controller",
                 "parameters": {**liveness, **(ctl or {})}, "wait_for": ["/corhda/drive/command"]},
                {"name": "force_distribution_node", "package": "corhda_fd", "executable": "force_distribution_node"},
                {"name": "trajectory_node", "package": "corhda_trajectory", "executable": "trajectory_node",
                 "parameters": {"cycle_time_s": 1.5, **(traj or {})}, "wait_for": ["/corhda/plan"]},
            ]}


def _statuses(probe: GraphProbe, status: int) -> list:
    return [m for m in probe.plan_status if m.status == status]


def _enable_then_a_pick_runs(probe: GraphProbe, enable, picks, retry) -> int:
    """Call ``enable`` (again while it refuses with a message ``retry`` accepts, up to 60 s) until it
    succeeds, the controller holds, and the next pick completes. Returns the ground-truth row at HOLD."""
    r = enable()
    deadline = time.monotonic() + 60
    while not r.success and retry(r.message) and time.monotonic() < deadline:
        probe.spin_until(lambda: False, 0.3)
        r = enable()
    assert r.success, r.message
    assert probe.spin_until(lambda: probe.controller_state() == STATE_HOLD, 60), probe.controller_faults()
    held = probe.truth_rows
    n_done, n_aborted = len(_statuses(probe, 4)), len(_statuses(probe, 5))
    picks.send(0.70, 0.95, 0.60)
    assert probe.spin_until(lambda: len(_statuses(probe, 4)) > n_done or len(_statuses(probe, 5)) > n_aborted, 90)
    assert len(_statuses(probe, 4)) == n_done + 1, [(m.plan_id, m.status, m.reason) for m in probe.plan_status]
    return held


def _wait_active(probe: GraphProbe) -> None:
    assert probe.spin_until(lambda: probe.controller_state() == STATE_HOLD, 90), \
        f"controller never held (state {probe.controller_state()}, faults {probe.controller_faults()})"


@pytest.fixture
def graph(ros_domain, tmp_path):
    """Start a lockstep graph (parameters per test via request.param-less factory)."""
    launched = []

    def start(**kw) -> tuple[GraphLauncher, GraphProbe]:
        g = GraphLauncher(parse_scenario(_graph(**kw)), domain_id=ros_domain, log_dir=tmp_path, echo=False)
        g.start()
        launched.append(g)
        g.wait_ready(120.0)
        probe = GraphProbe(ros_domain).__enter__()
        launched.append(probe)
        return g, probe

    yield start
    for obj in reversed(launched):
        if isinstance(obj, GraphProbe):
            obj.__exit__(None, None, None)
        else:
            obj.stop()


# -- class 1: restarts ---------------------------------------------------------------------

def test_a_restarted_drive_side_is_never_driven_by_the_old_reference(graph, tmp_path):
    g, probe = graph()
    _wait_active(probe)
    # the old run's epoch as the probe sees it, before the motion (the probe's reader may match
    # the drive side later than the controller's on a busy machine)
    assert probe.spin_until(lambda: len(probe.drive_states) > 0, 30), "no drive state reached the probe"
    picks = PickSender(probe)
    picks.send()
    assert probe.spin_until(lambda: probe.controller_state() == STATE_EXECUTING, 60)
    probe.spin_until(lambda: False, 0.3)                 # well into the motion
    g.kill("hw_sim")
    g.respawn("hw_sim")
    epochs = {e for e, _ in probe.drive_states}
    assert probe.spin_until(lambda: len({e for e, _ in probe.drive_states} - epochs) == 1, 90), "no new drive run"
    new_epoch = ({e for e, _ in probe.drive_states} - epochs).pop()
    assert probe.spin_until(lambda: any("drive restarted" in f for f in probe.controller_faults()), 30), \
        probe.controller_faults()
    assert probe.controller_state() == STATE_FAULT
    # a command of the old run (e.g. still in flight) is refused by the new drive run
    from corhda_msgs.msg import DriveCommand

    from corhda_ros.drive_wire import DriveCommandWriter
    from corhda_ros.ros_qos import qos_for

    old_epoch = next(iter(epochs))
    pub = probe.node.create_publisher(DriveCommand, rc.DRIVE_COMMAND.name, qos_for(rc.DRIVE_COMMAND))
    assert probe.spin_until(lambda: pub.get_subscription_count() >= 1, 30)
    old = DriveCommandWriter(8)
    old.fill(0, True, np.zeros(8), np.zeros(8), epoch=old_epoch)
    pub.publish(old.payload())
    assert probe.spin_until(lambda: int(probe.diag("hw_sim").get("rejected_commands", "0")) > 0 and
                            probe.diag("hw_sim").get("epoch") == f"{new_epoch:#x}", 30), probe.diag("hw_sim")
    probe.spin_for(1.0)
    # the new plant was never advanced by the controller that knew the old one: it is still at tick 0
    assert {t for e, t in probe.drive_states if e == new_epoch} == {0}
    assert probe.diag("hw_sim")["tick"] == "0"
    # the way back without restarting the controller: enable adopts the new run (and says so, refusing),
    # the next enable re-homes from where the drives are and tensions; then a pick completes
    from std_srvs.srv import SetBool

    enable = probe.node.create_client(SetBool, rc.resolve(rc.ENABLE_SERVICE))
    assert enable.wait_for_service(timeout_sec=30)

    def call(req):
        fut = enable.call_async(req)
        assert probe.spin_until(fut.done, 30)
        return fut.result()

    r = call(SetBool.Request(data=True))
    assert not r.success and "adopted the restarted drive run" in r.message, r.message
    _enable_then_a_pick_runs(probe, lambda: call(SetBool.Request(data=True)), picks, retry=lambda m: True)


def test_the_controller_refuses_to_enable_when_the_ee_is_not_at_home(graph):
    # the robot is 250 mm away from the home pose the controller would assume
    g, probe = graph(hw={"initial_pose": [0.6, 0.85, 0.9, 0.0, 0.0, 0.0]})
    assert probe.spin_until(lambda: "homing refused" in probe.diag("hybrid_controller").get("message", ""), 60), \
        probe.diagnostics
    assert probe.spin_until(lambda: probe.truth_rows > 1500, 60)
    assert probe.max_speed_mps(1) < STILL_MPS and probe.controller_state() == STATE_DISABLED
    assert "not at the home pose" in probe.diag("hybrid_controller")["message"]


# -- class 2: plan authority -----------------------------------------------------------------

def test_a_replayed_bag_moves_nothing(graph, ros_domain):
    from corhda_bag import bag as cb

    g, probe = graph()
    _wait_active(probe)
    # the rows a busy test process has received may still be the end of tensioning: from rest on
    assert probe.spin_until(lambda: _settled(probe), 60), "the EE did not come to rest at hold"
    n0, s0 = probe.truth_rows, len(probe.status)
    summary = cb.play(SAMPLE, topics=[rc.PLAN.name, rc.FORCE_PLAN.name, rc.PLAN_STATUS.name], context=probe.ctx,
                      wait_for_subscribers_s=30.0)
    assert summary.total >= 3
    probe.spin_for(2.0)                 # long enough for the replayed cycle to have started and ended
    assert probe.max_speed_mps(n0) < STILL_MPS and probe.max_displacement_m(n0) < 1e-4
    # the controller never executed anything (the bag's own old statuses are on the topic, not ours)
    assert all(STATE_EXECUTING not in list(m.row_state) for m in probe.status[s0:])
    assert probe.spin_until(lambda: int(probe.diag("hybrid_controller").get("refused_plans", "0")) >= 1, 10)


# -- class 4: liveness in lockstep -------------------------------------------------------------

def test_duplicated_and_lost_states_keep_one_command_per_tick(graph):
    from corhda_msgs.msg import DriveState
    from corhda_msgs.srv import InjectFault

    from corhda_ros.ros_qos import qos_for

    # the controller's own lockstep liveness, not this file's 1 s: under load the flood from a second
    # writer stalled the loop for 1.0-1.7 s (the plant re-sent its state 7 times before the controller
    # took one; most likely, not proven: datagrams of the flood lost at the controller's reader and
    # repaired only at the quiet flooding writer's periodic heartbeat, 3 s in Fast DDS), which the 1 s
    # limit turned into a liveness fault
    g, probe = graph(lockstep_liveness_s=None)
    _wait_active(probe)
    last: list = []
    probe.node.create_subscription(DriveState, rc.DRIVE_STATE.name, last.append, qos_for(rc.DRIVE_STATE))
    pub = probe.node.create_publisher(DriveState, rc.DRIVE_STATE.name, qos_for(rc.DRIVE_STATE))
    assert probe.spin_until(lambda: last and pub.get_subscription_count() >= 2, 30)
    dup = last[-1]
    for _ in range(300):                        # the same state again and again
        pub.publish(dup)
    cli = probe.node.create_client(InjectFault, rc.resolve(rc.FAULT_SERVICE))
    assert cli.wait_for_service(timeout_sec=30)
    fut = cli.call_async(InjectFault.Request(fault=InjectFault.Request.FAULT_DROP_STATES, count=5))
    assert probe.spin_until(fut.done, 30) and fut.result().success
    assert probe.spin_until(lambda: probe.truth_rows > 0, 60), "no ground truth received"
    tick0 = probe.truth_ticks[-1]
    assert probe.spin_until(lambda: probe.truth_ticks[-1] > tick0 + 2000, 90), "the lockstep loop stalled"
    hw = probe.diag("hw_sim")
    assert probe.spin_until(lambda: int(probe.diag("hw_sim").get("dropped_states", "0")) >= 5, 10), hw
    hw = probe.diag("hw_sim")
    assert hw["rejected_commands"] == "0", hw        # never two different commands for one tick
    assert probe.controller_state() == STATE_HOLD, (probe.controller_faults(), hw, probe.diag("hybrid_controller"))
    assert probe.max_speed_mps(1) < 0.01


def test_a_forged_far_set_point_is_refused_and_nothing_moves(graph):
    """A DriveCommand with the live epoch for ticks ahead of the controller's (the first command for a
    tick wins), 100 mm of cable beyond the drive's set-point in one cycle: the drive side refuses it
    (plausibility), latches its stop and names it; the EE does not move, every cable stays taut."""
    from corhda_msgs.msg import DriveCommand, DriveState

    from corhda_kinematics.robot import load_robot
    from corhda_ros.drive_wire import DriveCommandWriter
    from corhda_ros.ros_qos import qos_for

    g, probe = graph()
    _wait_active(probe)
    last: list = []
    probe.node.create_subscription(DriveState, rc.DRIVE_STATE.name, last.append, qos_for(rc.DRIVE_STATE))
    pub = probe.node.create_publisher(DriveCommand, rc.DRIVE_COMMAND.name, qos_for(rc.DRIVE_COMMAND))
    assert probe.spin_until(lambda: last and pub.get_subscription_count() >= 1 and probe.truth_rows > 0, 30)
    s = last[-1]
    held = np.asarray(s.position_counts, float) - np.asarray(s.following_error_counts, float)
    far = held + 0.1 * load_robot("corhda").winch.counts_per_m
    n0 = probe.truth_rows
    forged = DriveCommandWriter(8)

    def forge() -> bool:
        # a few ticks ahead of the newest state seen (the probe may see it late: a span of ticks)
        t = int(last[-1].tick)
        for k in range(3, 30):
            forged.fill(t + k, True, far, np.zeros(8), epoch=int(s.epoch))
            pub.publish(forged.payload())
        return probe.spin_until(refused, 2.0)

    def refused() -> bool:        # DriveState bit 7: a set-point failed the plausibility check
        return any(np.any(np.asarray(m.status_word, np.int64) & DriveState.STATUS_SETPOINT_REFUSED) for m in last)

    assert any(forge() for _ in range(30)), probe.diag("hw_sim")
    assert probe.spin_until(lambda: probe.controller_state() == STATE_FAULT, 30), probe.controller_faults()
    assert probe.spin_until(lambda: probe.truth_rows > n0 + 500, 60)
    assert probe.max_displacement_m(n0) < 1e-3                         # nothing moved towards it
    assert np.min(np.asarray(probe.truth_tensions[n0:])) >= 20.0       # every cable taut


def test_a_dead_plant_is_a_liveness_fault_in_lockstep(graph):
    g, probe = graph()
    _wait_active(probe)
    g.kill("hw_sim")
    assert probe.spin_until(lambda: "liveness" in probe.diag("hybrid_controller").get("message", ""), 30), \
        probe.diagnostics.get("hybrid_controller: hce")


# -- class 5: recovery -----------------------------------------------------------------------

@pytest.mark.parametrize("injected", ["drive_fault", "drop_states"])
def test_after_a_fault_clear_and_enable_the_next_pick_runs_from_where_it_stopped(graph, injected):
    """drive_fault: the drive's fault bit, the controller's own stop. drop_states: 50 drive states lost
    mid-pick, the drive side's own stop latches; the controller acknowledges it once at rest
    (disabled drives) and enable re-homes from where the drives stopped."""
    from corhda_msgs.srv import InjectFault
    from std_srvs.srv import SetBool

    g, probe = graph()
    _wait_active(probe)
    # the service found before the motion starts: on a busy machine finding it took longer than
    # the rest of the pick, and a fault after the plan's end aborts nothing
    fault = probe.node.create_client(InjectFault, rc.resolve(rc.FAULT_SERVICE))
    assert fault.wait_for_service(timeout_sec=30)
    picks = PickSender(probe)
    picks.send(0.45, 1.0, 0.6)
    assert probe.spin_until(lambda: probe.controller_state() == STATE_EXECUTING, 60)
    probe.spin_until(lambda: False, 0.3)

    def call(cli, req):
        fut = cli.call_async(req)
        assert probe.spin_until(fut.done, 30)
        return fut.result()

    assert call(fault, InjectFault.Request(fault=injected, cable=1, count=50)).success
    assert probe.spin_until(lambda: _statuses(probe, 5), 30)          # ABORTED
    assert probe.spin_until(lambda: probe.controller_state() == STATE_FAULT, 30)
    assert call(fault, InjectFault.Request(fault=InjectFault.Request.FAULT_CLEAR)).success
    enable = probe.node.create_client(SetBool, rc.resolve(rc.ENABLE_SERVICE))
    assert enable.wait_for_service(timeout_sec=30)
    probe.spin_until(lambda: False, 0.5)
    # the drive side's stop clears once acknowledged at rest: enable says so until then
    _enable_then_a_pick_runs(probe, lambda: call(enable, SetBool.Request(data=True)), picks,
                             retry=lambda m: "still latched" in m)
    assert len(probe.status[-1].faults) <= 16


# -- class 6: bad input at the nodes -------------------------------------------------------------

def test_a_pick_flood_gets_one_verdict_per_request_and_an_absurd_tick_latches_nothing(graph):
    from corhda_msgs.msg import DriveState

    from corhda_ros.ros_qos import qos_for

    g, probe = graph()
    _wait_active(probe)
    picks = PickSender(probe)
    n = 300
    for k in range(n):
        picks.send(0.40 + 0.001 * (k % 50), 1.0, 0.6)
    verdicts = lambda: [m for m in probe.plan_status if m.status in (1, 2)]  # noqa: E731 ACCEPTED, REJECTED
    assert probe.spin_until(lambda: len(verdicts()) >= n, 120), f"{len(verdicts())} verdicts for {n} requests"
    assert len(verdicts()) == n
    # one drive state with an absurd tick from the drive's own epoch: ignored, nothing latches
    last: list = []
    probe.node.create_subscription(DriveState, rc.DRIVE_STATE.name, last.append, qos_for(rc.DRIVE_STATE))
    pub = probe.node.create_publisher(DriveState, rc.DRIVE_STATE.name, qos_for(rc.DRIVE_STATE))
    assert probe.spin_until(lambda: last and pub.get_subscription_count() >= 2, 30)
    bad = last[-1]
    bad.tick = int(bad.tick) + 10**9
    pub.publish(bad)
    assert probe.spin_until(lambda: int(probe.diag("hybrid_controller").get("implausible_states", "0")) >= 1, 30)
    assert probe.controller_state() in (STATE_HOLD, STATE_EXECUTING), probe.controller_faults()


def test_array_and_wrong_type_parameters(ros_domain):
    env = ros_env(ros_domain)
    ros2 = [sys.executable, "-m", "corhda_ros2cli.ros2_fallback"]
    bad = subprocess.run([*ros2, "run", "corhda_control", "hybrid_controller", "--ros-args", "-p",
                          "status_batch_ticks:=abc"], env=env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2
    lines = [ln for ln in bad.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "status_batch_ticks" in lines[0] and "Traceback" not in bad.stderr, bad.stderr
    proc = subprocess.Popen([*ros2, "run", "corhda_control", "hybrid_controller", "--ros-args", "-p",
                             "home_pose:=[0.62, 1.1, 0.9, 0.0, 0.0, 0.0]"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        seen: list[str] = []

        def read() -> bool:
            line = proc.stdout.readline()
            seen.append(line)
            return "hold at [0.62, 1.1, 0.9" in line or proc.poll() is not None

        assert wait_until(read, 60), "".join(seen)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
    assert any("hold at [0.62, 1.1, 0.9" in ln for ln in seen), "".join(seen)


def _inject(probe: GraphProbe, fault: str, cable: int = 0) -> None:
    from corhda_msgs.srv import InjectFault

    cli = probe.node.create_client(InjectFault, rc.resolve(rc.FAULT_SERVICE))
    assert cli.wait_for_service(timeout_sec=30)
    fut = cli.call_async(InjectFault.Request(fault=fault, cable=cable))
    assert probe.spin_until(fut.done, 30) and fut.result().success, fut.result()


def _settled(probe: GraphProbe, rows: int = 200) -> bool:
    return probe.truth_rows > rows and probe.max_speed_mps(probe.truth_rows - rows) < STILL_MPS


def test_a_stuck_encoder_in_motion_is_a_controlled_stop_naming_the_cable(graph):
    g, probe = graph()
    _wait_active(probe)
    picks = PickSender(probe)
    # hw_sim: cable 2's reported position freezes, at rest (nothing to judge yet), then the pick
    # moves it: injected once the motion was seen, the fault could land in the last ms of a plan
    # on a busy test process, too little travel left to judge
    _inject(probe, "stuck_encoder", 2)
    probe.spin_for(0.5)
    assert not probe.controller_faults() and probe.controller_state() == STATE_HOLD   # at rest: no fault
    picks.send()
    assert probe.spin_until(lambda: any(f.startswith("stuck encoder on cable 2") for f in probe.controller_faults()),
                            60), probe.controller_faults()
    assert probe.controller_state() == STATE_FAULT
    assert probe.spin_until(lambda: _statuses(probe, 5), 30)          # the pick ABORTED
    n = probe.truth_rows
    assert probe.spin_until(lambda: _settled(probe), 60), "the EE did not come to rest"
    v_fault = probe.max_speed_mps(n)
    assert v_fault <= probe.max_speed_mps(1) + 1e-9                   # the stop only decelerates
    assert max(np.max(t) for t in probe.truth_tensions) < 455.0       # below the motor limit throughout
    assert len(probe.controller_faults()) <= 16


def test_clear_after_a_cable_break_does_not_snap_the_ee(graph):
    g, probe = graph()
    _wait_active(probe)
    _inject(probe, "cable_break", 5)
    assert probe.spin_until(lambda: any("cable 5 slack or broken" in f for f in probe.controller_faults()), 60), \
        probe.controller_faults()
    # at rest for a whole second, counted from a second after the fault: right after the break the
    # EE may drift too slowly to count as moving before it swings onto the other cables (seen when
    # a busy probe judged the first rows after the break)
    n_fault = probe.truth_rows
    assert probe.spin_until(lambda: probe.truth_rows > n_fault + 1000 and _settled(probe, 1000), 90), \
        "the EE did not settle on the other cables"
    n0 = probe.truth_rows
    f_before = np.asarray(probe.truth_tensions[-1])
    _inject(probe, "clear")
    assert probe.spin_until(lambda: probe.truth_rows > n0 + 1500, 90)
    f = np.asarray(probe.truth_tensions[n0 - 1:])
    all_speed = np.linalg.norm(np.asarray(probe.truth_twists).reshape(-1, 6)[:, :3], axis=1)
    speed = all_speed[n0:]
    ticks = np.asarray(probe.truth_ticks[n0:])
    k = int(np.argmax(speed))
    why = (f"max EE speed {speed[k]:.4f} m/s at tick {ticks[k]} ({k} rows after the clear was sent at row {n0}, "
           f"tick {probe.truth_ticks[n0 - 1]}); speed of the 200 rows before the clear "
           f"{all_speed[n0 - 200:n0].max():.5f} m/s; "
           f"controller state {probe.controller_state()}, faults "
           f"{probe.controller_faults()}; tensions at the peak {np.round(f[k + 1], 1).tolist()}")
    assert speed[k] < 0.05 and speed[k] < STILL_MPS, why                              # no snap: still
    assert np.max(np.abs(np.diff(f, axis=0))) < 2.0                  # no tension jump on any cable
    assert f[:, 4].max() < 1.0 and np.max(np.abs(f[-1] - f_before)) < 2.0               # cable 5 slack
    # the way back without a controller restart: the replaced cable's reference is re-taken (the EE
    # located on the taut cables), enable tensions it, the next pick runs with every cable taut
    from corhda_msgs.srv import ReReferenceCable
    from std_srvs.srv import SetBool

    reref = probe.node.create_client(ReReferenceCable, rc.resolve(rc.REREFERENCE_SERVICE))
    enable = probe.node.create_client(SetBool, rc.resolve(rc.ENABLE_SERVICE))
    assert reref.wait_for_service(timeout_sec=30) and enable.wait_for_service(timeout_sec=30)

    def call(cli, req):
        fut = cli.call_async(req)
        assert probe.spin_until(fut.done, 30)
        return fut.result()

    r = call(reref, ReReferenceCable.Request(cable=9))
    assert not r.success and "1..8" in r.message, r.message
    r = call(reref, ReReferenceCable.Request(cable=5))
    assert r.success and "re-referenced at the next enable" in r.message, r.message
    held = _enable_then_a_pick_runs(probe, lambda: call(enable, SetBool.Request(data=True)), PickSender(probe),
                                    retry=lambda m: "still latched" in m)
    assert np.min(np.asarray(probe.truth_tensions[held:])) >= 20.0        # every cable taut again (f_min)


# -- class 7: managed nodes ----------------------------------------------------------------------

@contextlib.contextmanager
def _managed_pair(ros_domain: int, tmp_path: Path):
    """hw_sim and the controller, launched unconfigured (no autostart), with a probe that sees both:
    (launcher, probe, its executor)."""
    sc = _graph()
    sc["nodes"] = sc["nodes"][:2]
    g = GraphLauncher(parse_scenario(sc), domain_id=ros_domain, log_dir=tmp_path, echo=False)
    g.start()
    try:
        with GraphProbe(ros_domain) as probe:
            assert probe.spin_until(lambda: {"hw_sim", "hybrid_controller"} <= {
                n for n, _ in probe.node.get_node_names_and_namespaces()}, 60)
            yield g, probe, probe.executor
    finally:
        g.stop()


def test_lifecycle_drives_enable_only_while_the_controller_is_active(ros_domain, tmp_path):
    from corhda_launch.lifecycle import change_state, get_state

    with _managed_pair(ros_domain, tmp_path) as (g, probe, ex):
        for name in ("hw_sim", "hybrid_controller"):
            assert get_state(probe.node, ex, name) == "unconfigured"
        change_state(probe.node, ex, "hw_sim", "configure")
        change_state(probe.node, ex, "hw_sim", "activate")
        change_state(probe.node, ex, "hybrid_controller", "configure")
        probe.spin_for(1.0)
        assert not probe.status, "an inactive controller published status"
        assert probe.truth_rows <= 1, "the plant advanced without an active controller"
        change_state(probe.node, ex, "hybrid_controller", "activate")
        assert probe.spin_until(lambda: probe.controller_state() == STATE_HOLD, 90)
        change_state(probe.node, ex, "hybrid_controller", "deactivate")
        assert probe.spin_until(lambda: probe.controller_state() == STATE_DISABLED, 30)
        n = probe.truth_rows
        probe.spin_for(1.0)
        assert probe.truth_rows - n < 50, "the lockstep plant kept being commanded after deactivation"
        assert get_state(probe.node, ex, "hybrid_controller") == "inactive"


def test_an_invalid_lifecycle_transition_is_refused_and_a_finalized_node_exits(ros_domain, tmp_path):
    """cleanup to the active controller, activate to an active hw_sim, deactivate to an unconfigured
    node: refused (success false, a logged reason), nothing changes, no process dies. shutdown
    finalizes the node and its process exits; the launcher notices it."""
    from corhda_launch.lifecycle import LifecycleError, change_state, get_state

    with _managed_pair(ros_domain, tmp_path) as (g, probe, ex):
        with pytest.raises(LifecycleError, match="deactivate failed"):
            change_state(probe.node, ex, "hw_sim", "deactivate")
        assert get_state(probe.node, ex, "hw_sim") == "unconfigured"
        change_state(probe.node, ex, "hw_sim", "configure")
        change_state(probe.node, ex, "hw_sim", "activate")
        change_state(probe.node, ex, "hybrid_controller", "configure")
        change_state(probe.node, ex, "hybrid_controller", "activate")
        assert probe.spin_until(lambda: probe.controller_state() == STATE_HOLD, 90)
        with pytest.raises(LifecycleError, match="cleanup failed"):
            change_state(probe.node, ex, "hybrid_controller", "cleanup")
        with pytest.raises(LifecycleError, match="activate failed"):
            change_state(probe.node, ex, "hw_sim", "activate")
        assert get_state(probe.node, ex, "hybrid_controller") == "active"
        assert get_state(probe.node, ex, "hw_sim") == "active"
        assert g.poll() is None, "a process died on an invalid transition"
        change_state(probe.node, ex, "hybrid_controller", "deactivate")
        change_state(probe.node, ex, "hybrid_controller", "shutdown")
        exited = []
        assert wait_until(lambda: exited.append(g.poll()) or exited[-1] is not None, 30), \
            "the finalized controller's process stayed up"
        assert exited[-1] == ("hybrid_controller", 0), exited[-1]
    log = (tmp_path / "hybrid_controller.log").read_text()
    assert "not valid from state 'active'" in log, log[-2000:]


# -- class 3: stopping ---------------------------------------------------------------------------

def _processes_mentioning(text: str) -> list[str]:
    out = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in cmd:
            out.append(f"{pid}: {cmd}")
    return out


_PICKS_DONE = re.compile(r"picks done\s+(\d+)/")


def _reports_a_pick_done(line: str) -> bool:
    """A progress line with at least one pick done (the report is periodic: it may skip 1/)."""
    m = _PICKS_DONE.search(line)
    return m is not None and int(m.group(1)) >= 1


def test_the_first_pick_is_seen_from_any_progress_line() -> None:
    assert not _reports_a_pick_done("[demo] picks done 0/50 (rejected 0, aborted 0)")
    assert _reports_a_pick_done("[demo] picks done 2/50 (rejected 0, aborted 0)")
    assert _reports_a_pick_done("[demo] picks done 1/50")
    assert not _reports_a_pick_done("[demo] graph ready, logs in log/launch/demo")


def _demo_after_its_first_pick(args: list[str], env: dict[str, str]) -> tuple[subprocess.Popen, str]:
    """`corhda demo ARGS` in its own session, returned once it reported a pick done, with its log
    directory (every node's command line names its params file there)."""
    proc = subprocess.Popen([sys.executable, "-m", "corhda_tools.cli", "demo", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines: list[str] = []
    try:
        assert wait_until(lambda: (lines.append(proc.stdout.readline()) or _reports_a_pick_done(lines[-1])
                                   or proc.poll() is not None), 240), "".join(lines[-30:])
        assert proc.poll() is None, "".join(lines[-30:])
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    return proc, next(ln.split("logs in ")[1].strip() for ln in lines if "logs in " in ln)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGKILL])
def test_a_signal_to_the_demo_stops_every_process_and_the_bag_is_readable(sig, tmp_path):
    from corhda_bag.bag import info

    bag = tmp_path / "bag"
    env = ros_env(0)
    env.pop("ROS_DOMAIN_ID")
    proc, log_dir = _demo_after_its_first_pick(["--picks", "50", "--rate", "60", "--cycle-time", "1.0", "--start-delay",
                                                "0.5", "--out", str(bag), "--no-report"], env)
    try:
        os.kill(proc.pid, sig)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    # no node (named by its params file in the log directory) and no recorder (the bag path) survives
    gone = lambda: not _processes_mentioning(log_dir) and not _processes_mentioning(str(tmp_path))  # noqa: E731
    assert wait_until(gone, 30), _processes_mentioning(log_dir) + _processes_mentioning(str(tmp_path))
    if sig != signal.SIGKILL:
        assert proc.returncode == 1, out                 # stopped before the picks were done
        assert "stopping every node" in out, out[-3000:]
        bi = info(bag)                                   # closed properly: metadata.yaml written
        assert sum(t.count for t in bi.topics if t.name == rc.DRIVE_STATE.name) > 100
    else:   # SIGKILL cannot be handled: the nodes die with the demo (PDEATHSIG); the bag is recoverable
        from corhda_bag.bag_reindex import reindex

        reindex(bag)
        assert sum(t.count for t in info(bag).topics if t.name == rc.DRIVE_STATE.name) > 100


def test_sigterm_to_corhda_launch_stops_every_node(tmp_path):
    import yaml

    sc = tmp_path / "three.yaml"
    g = _graph()
    g["nodes"] = g["nodes"][:2]
    sc.write_text(yaml.safe_dump(g))
    env = ros_env(0)
    env.pop("ROS_DOMAIN_ID")
    proc = subprocess.Popen([sys.executable, "-m", "corhda_tools.cli", "launch", str(sc)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines: list[str] = []
    try:
        assert wait_until(lambda: (lines.append(proc.stdout.readline()) or "nodes ready" in lines[-1]
                                   or proc.poll() is not None), 180), "".join(lines)
        marker = next(ln.split("logs in ")[1].strip() for ln in lines if "logs in " in ln)
        assert _processes_mentioning(marker)
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert wait_until(lambda: not _processes_mentioning(marker), 30), _processes_mentioning(marker)


def test_the_demo_ends_with_the_reason_when_the_controller_stops_the_robot(tmp_path):
    """Nobody clears a fault in a demo: it ends (rc 1) naming the fault instead of waiting forever
    for picks the faulted controller will never run."""
    from corhda_msgs.srv import InjectFault

    from corhda_launch.launch_env import reserved_domain_id

    with reserved_domain_id() as dom:
        env = ros_env(dom)
        proc, _log_dir = _demo_after_its_first_pick(["--picks", "20", "--domain", str(dom), "--out",
                                                     str(tmp_path / "bag"), "--no-report"], env)
        try:
            with GraphProbe(dom) as probe:
                _inject(probe, InjectFault.Request.FAULT_DRIVE, cable=1)
            out, _ = proc.communicate(timeout=300)      # fault_s, then every node's stop and the bag's close
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 1, out[-3000:]
    assert "the controller stopped the robot: " in out and "drive fault on cable(s) 1" in out, out[-3000:]
    assert "picks done 20/20" not in out


def test_the_trajectory_node_plans_only_for_a_holding_controller_and_reports_a_lost_plan(ros_domain, tmp_path):
    """Class 2/5: a plan sent to a controller that is not holding would be lost; the trajectory node
    keeps the pick queued until the controller holds, and an accepted plan the holding controller
    never queues is reported ABORTED after lost_plan_timeout_s (planning goes on from its pose)."""
    from corhda_msgs.msg import ControllerStatus, PlanStatus, TrajectoryChunk

    from corhda_ros.ros_qos import qos_for

    sc = _graph(traj={"lost_plan_timeout_s": 1.0})
    sc["nodes"] = [n for n in sc["nodes"] if n["name"] in ("force_distribution_node", "trajectory_node")]
    g = GraphLauncher(parse_scenario(sc), domain_id=ros_domain, log_dir=tmp_path, echo=False)
    g.start()
    try:
        g.wait_ready(120.0)
        with GraphProbe(ros_domain) as probe:
            plans: list = []
            plan_sub = probe.node.create_subscription(TrajectoryChunk, rc.PLAN.name, plans.append,
                                                      qos_for(rc.PLAN))
            status_pub = probe.node.create_publisher(ControllerStatus, rc.CONTROLLER_STATUS.name,
                                                     qos_for(rc.CONTROLLER_STATUS))
            # both matched before anything is sent: a plan published before this reader matched the
            # trajectory node's writer is not delivered (failed so in a make test with a busy core)
            assert probe.spin_until(lambda: status_pub.get_subscription_count() > 0
                                    and plan_sub.get_publisher_count() > 0, 60)
            state = {"now": ControllerStatus.STATE_TENSIONING}

            def publish_status() -> None:
                msg = ControllerStatus()
                msg.controller = "hce"
                msg.state = state["now"]
                msg.reference_pose = [0.6, 1.1, 0.9, 0.0, 0.0, 0.0]
                status_pub.publish(msg)

            def spin(predicate, timeout_s: float) -> bool:
                return wait_until(predicate, timeout_s,
                                  lambda: (publish_status(), probe.executor.spin_once(timeout_sec=0.02)))

            picks = PickSender(probe)
            spin(lambda: False, 0.5)                      # the node has seen the tensioning controller
            picks.send(0.45, 1.0, 0.6)
            spin(lambda: False, 2.0)
            assert not plans and not probe.plan_status, "planned for a controller that does not hold"
            state["now"] = ControllerStatus.STATE_HOLD
            assert spin(lambda: _statuses(probe, PlanStatus.ACCEPTED), 60), [m.reason for m in probe.plan_status]
            # the plan (~150 kB, fragments) may arrive after the small ACCEPTED status: no order across topics
            assert spin(lambda: _statuses(probe, PlanStatus.ABORTED), 30), [m.reason for m in probe.plan_status]
            assert spin(lambda: len(plans) >= 1, 30) and len(plans) == 1, len(plans)
            (lost,) = _statuses(probe, PlanStatus.ABORTED)
            assert lost.plan_id == plans[0].plan_id and "plan never reached the controller" in lost.reason
    finally:
        codes = g.stop()
    assert codes.get("trajectory_node") == 0, codes
    assert "lost=1" in (tmp_path / "trajectory_node.log").read_text()


# -- class 4: the link falters in realtime ---------------------------------------------------------

def _pid_of(text: str) -> int | None:
    found = _processes_mentioning(text)
    return int(found[0].split(":", 1)[0]) if found else None


@pytest.mark.slow
def test_a_controller_stopped_mid_pick_in_realtime_leaves_every_cable_taut(tmp_path):
    """The realtime demo with its controller SIGSTOPped while a pick moves the robot: the drive side
    gets no more set-points, follows the drive path, brakes along it and holds; every cable stays
    taut in truth; once resumed, the controller sees the stop, faults and the demo ends naming it."""
    import json

    from corhda_testing.helpers import realtime_run_problems

    def attempt(k: int) -> tuple[bool, str, dict | None, int]:
        """One realtime demo, its controller SIGSTOPped once a pick executes: (reached the motion,
        output, report summary, exit code)."""
        bag = tmp_path / f"bag{k}"
        env = ros_env(0)
        env.pop("ROS_DOMAIN_ID")
        proc = subprocess.Popen([sys.executable, "-m", "corhda_tools.cli", "demo", "--mode", "realtime", "--picks",
                                 "3", "--out", str(bag), "--timeout", "240"], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
        lines: list[str] = []
        stopped = reached = False
        try:
            assert wait_until(lambda: (lines.append(proc.stdout.readline()) or "logs in " in lines[-1]
                                       or proc.poll() is not None), 120), "".join(lines[-30:])
            log_dir = Path(next(ln.split("logs in ")[1].strip() for ln in lines if "logs in " in ln))
            ctl_log = log_dir / "hybrid_controller.log"
            assert wait_until(lambda: ctl_log.exists() and " executing" in ctl_log.read_text(errors="replace")
                              or proc.poll() is not None, 180), "".join(lines[-30:])
            pid = _pid_of(str(log_dir / "hybrid_controller.params.yaml"))
            reached = proc.poll() is None and pid is not None
            if reached:
                time.sleep(0.1)                           # into the motion (the cycle moves for ~0.5 s)
                os.kill(pid, signal.SIGSTOP)
                stopped = True
                time.sleep(1.0)                           # the drive's stop and hold happen meanwhile
                os.kill(pid, signal.SIGCONT)
                stopped = False
            out, _ = proc.communicate(timeout=240)
        finally:
            if stopped:
                os.kill(pid, signal.SIGCONT)
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        f = tmp_path / f"bag{k}_report" / "summary.json"
        return reached, "".join(lines) + out, (json.loads(f.read_text()) if f.exists() else None), proc.returncode

    for k in range(3):
        reached, out, summary, code = attempt(k)
        assert summary is not None, out[-3000:]
        if reached:
            break
        # a slow machine: the run stopped on its own before the first motion; it must have been safe
        fault = "; ".join(str(r) for r in summary.get("cycles", {}).get("reject_abort_reasons", [])) or out[-500:]
        assert not realtime_run_problems(summary, 3, 0, fault or "stopped"), out[-3000:]
    else:
        pytest.skip("every realtime run stopped on its own (safely) before its first motion: this machine was "
                    "too slow to reach the moment the test stops the controller at")
    assert code == 1, out[-3000:]                          # the pick did not complete: a named fault
    # the picks were aborted naming the drive side's stop (its quick-stop bit) or the silence while stopped
    fault = "; ".join(str(r) for r in summary["cycles"]["reject_abort_reasons"])
    assert "drive fault on cable" in fault or "liveness" in fault or "watchdog" in fault, out[-3000:]
    assert not realtime_run_problems(summary, 3, 0, fault), realtime_run_problems(summary, 3, 0, fault)
    assert summary["drive"]["stopping_along_path_ticks"] > 0, summary["drive"]
