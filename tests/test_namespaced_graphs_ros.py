"""Two robots side by side: the same graph twice on one ROS domain, in namespaces robot_a and
robot_b (lockstep hw_sim, hybrid_controller, force distribution, trajectory node). Each gets its own
pick; the test asserts that each graph's topics are its own, that each completes its pick, that
the drive states of one plant never reach the other controller, and that each end effector went
to its own pick (plant ground truth), not to the other's. Each graph's tf_publisher and
marker_publisher put its frames under its own prefix (robot_a/corhda_frame -> robot_a/ee, both
hanging off the shared world) on the one /tf, and its trajectory node refuses a pick in another
robot's frame."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_kinematics.robot import load_robot
from corhda_ros import ros_contract as rc
from corhda_tools.launcher import GraphLauncher, parse_scenario
from corhda_tools.testing import GraphProbe, PickSender

pytestmark = [pytest.mark.ros, pytest.mark.slow]
STATE_HOLD = 2
PICKS = {"robot_a": (0.45, 1.0, 0.6), "robot_b": (0.70, 0.95, 0.60)}
PER_GRAPH_TOPICS = [rc.DRIVE_STATE, rc.DRIVE_COMMAND, rc.PLAN, rc.FORCE_PLAN, rc.PLAN_STATUS, rc.CONTROLLER_STATUS,
                    rc.PICK_POSES, rc.GROUND_TRUTH, rc.MARKERS, rc.FRAME_DESCRIPTION]


def _scenario(namespace: str) -> dict:
    return {"name": f"graph_{namespace}", "namespace": namespace,
            "common_parameters": {"robot": "corhda", "ee": "ee1", "use_sim_time": True},
            "nodes": [
                {"name": "hw_sim", "package": "corhda_hw_sim", "executable": "hw_sim",
                 "parameters": {"use_sim_time": False, "profile": "thesis_like", "publish_clock": False},
                 "wait_for": ["drive/state"]},
                {"name": "hybrid_controller", "package": "corhda_control", "executable": "hybrid_controller",
                 "parameters": {"use_sim_time": False}, "wait_for": ["drive/command"]},
                {"name": "force_distribution_node", "package": "corhda_fd", "executable": "force_distribution_node",
                 "parameters": {"use_sim_time": False}},
                {"name": "trajectory_node", "package": "corhda_trajectory", "executable": "trajectory_node",
                 "parameters": {"cycle_time_s": 1.5, "use_sim_time": False}, "wait_for": ["plan"]},
                {"name": "tf_publisher", "package": "corhda_tools", "executable": "tf_publisher",
                 "parameters": {"use_sim_time": False}},
                {"name": "marker_publisher", "package": "corhda_tools", "executable": "marker_publisher",
                 "parameters": {"use_sim_time": False, "rate_hz": 2.0}},
            ]}


class TfProbe:
    """/tf, /tf_static and each graph's markers, recorded by the probe's node: (parent, child) ->
    translations, static (parent, child) pairs, the markers' frame ids per namespace."""

    def __init__(self, node, namespaces) -> None:
        from visualization_msgs.msg import MarkerArray

        from corhda_ros.ros_qos import qos_for
        from tf2_msgs.msg import TFMessage

        self.tf: dict[tuple[str, str], list] = {}
        self.static: set[tuple[str, str]] = set()
        self.marker_frames: dict[str, set[str]] = {ns: set() for ns in namespaces}

        def on_tf(msg) -> None:
            for t in msg.transforms:
                tr = t.transform.translation
                self.tf.setdefault((t.header.frame_id, t.child_frame_id), []).append((tr.x, tr.y, tr.z))

        node.create_subscription(TFMessage, rc.TF.name, on_tf, qos_for(rc.TF))
        static_qos = qos_for(rc.TF_STATIC)
        static_qos.depth = rc.TF_STATIC_READER_DEPTH          # one latched message per robot
        node.create_subscription(TFMessage, rc.TF_STATIC.name, lambda m: self.static.update(
            (t.header.frame_id, t.child_frame_id) for t in m.transforms), static_qos)
        for ns in namespaces:
            node.create_subscription(MarkerArray, rc.MARKERS.in_namespace(ns), lambda m, ns=ns: self.marker_frames[
                ns].update(mk.header.frame_id for mk in m.markers), qos_for(rc.MARKERS))


def _done(probe: GraphProbe) -> list:
    from corhda_msgs.msg import PlanStatus

    return [m for m in probe.plan_status if m.status == PlanStatus.DONE and m.plan_id]


def _truth_covers_done_plans(probe: GraphProbe) -> bool:
    """The probe's ground truth reaches past the last tick of every DONE plan (a busy test process
    takes the 100 Hz truth batches later than the plan's DONE: the path would miss its end)."""
    done = {int(m.plan_id) for m in _done(probe)}        # 64-bit ids: compared as Python ints
    last_in, after = None, None
    for st in probe.status:
        for k, pid in enumerate(st.plan_id):
            tick = int(st.first_tick) + k
            if int(pid) in done:
                last_in, after = tick, None
            elif last_in is not None and after is None and tick > last_in:
                after = tick
    return after is not None and bool(probe.truth_ticks) and probe.truth_ticks[-1] >= after


def _pick_point_path(pose: np.ndarray) -> np.ndarray:
    """Where the pick point P = O' + R P' of the end effector went (ground-truth poses of O')."""
    from corhda_kinematics.robot import load_robot
    from corhda_kinematics.rotation import rotation_matrix

    offset = np.asarray(load_robot("corhda").geometry.pick_offset_m, dtype=float)
    return np.array([row[:3] + rotation_matrix(row[3:]) @ offset for row in pose])


def test_two_namespaced_graphs_run_side_by_side(ros_domain, tmp_path):
    from corhda_msgs.msg import PlanStatus

    # one /clock for two lockstep plants would mix their times: both graphs run on the plants'
    # wall clock here (use_sim_time false everywhere, no /clock), still lockstep-paced
    launchers = {ns: GraphLauncher(parse_scenario(_scenario(ns)), domain_id=ros_domain, log_dir=tmp_path / ns,
                                   echo=False) for ns in PICKS}
    try:
        for g in launchers.values():
            g.start()
        for g in launchers.values():
            g.wait_ready(180.0)
        with GraphProbe(ros_domain, namespace="robot_a") as pa, GraphProbe(ros_domain, namespace="robot_b") as pb:
            probes = {"robot_a": pa, "robot_b": pb}
            both = lambda cond: all(cond(p) for p in probes.values())  # noqa: E731

            def spin_until(cond, timeout_s: float) -> bool:
                def step() -> bool:
                    for p in probes.values():
                        p.executor.spin_once(timeout_sec=0.01)
                    return cond()
                return pa.spin_until(step, timeout_s)

            assert spin_until(lambda: both(lambda p: p.controller_state() == STATE_HOLD), 180), \
                {ns: (p.controller_state(), p.controller_faults()) for ns, p in probes.items()}
            # each graph's topics are its own: one publisher per namespace (waiting for discovery)
            node = pa.node
            own = [spec.in_namespace(ns) for spec in (rc.DRIVE_STATE, rc.DRIVE_COMMAND, rc.PLAN, rc.CONTROLLER_STATUS)
                   for ns in PICKS]
            assert spin_until(lambda: all(node.count_publishers(t) == 1 for t in own), 120), \
                {t: node.count_publishers(t) for t in own}
            # nothing of either graph in the default namespace (counted by publishers: a stray process
            # of another run on this domain may still subscribe there)
            assert not [s.name for s in PER_GRAPH_TOPICS if node.count_publishers(s.name)], \
                sorted(n for n, _t in node.get_topic_names_and_types())
            tfp = TfProbe(node, PICKS)
            assert spin_until(lambda: len(tfp.static) == 2 and all(tfp.marker_frames.values()), 120), \
                (tfp.static, tfp.marker_frames)
            senders = {ns: PickSender(p) for ns, p in probes.items()}
            # a pick in the default robot's frame is not robot_a's: refused by name
            senders["robot_a"].send(*PICKS["robot_a"])
            assert spin_until(lambda: any(m.status == PlanStatus.REJECTED for m in pa.plan_status), 120), \
                [(m.status, m.reason) for m in pa.plan_status]
            rejected = [m.reason for m in pa.plan_status if m.status == PlanStatus.REJECTED]
            assert "expected 'robot_a/corhda_frame'" in rejected[0], rejected
            for ns, s in senders.items():
                s.frame = rc.frame_name(rc.FIXED_FRAME, rc.default_frame_prefix(ns))
                s.send(*PICKS[ns])
            assert spin_until(lambda: both(lambda p: len(_done(p)) >= 1), 600), \
                {ns: [(m.status, m.plan_id) for m in p.plan_status] for ns, p in probes.items()}
            assert spin_until(lambda: both(_truth_covers_done_plans), 120), \
                {ns: (p.truth_ticks[-1:], len(p.status)) for ns, p in probes.items()}
            truth_rows = {ns: p.truth_rows for ns, p in probes.items()}
            epochs = {ns: {e for e, _t in p.drive_states} for ns, p in probes.items()}
            paths = {ns: _pick_point_path(p.truth_pose()) for ns, p in probes.items()}
            gaps = {ns: int(np.count_nonzero(np.diff(np.asarray(p.truth_ticks)) != 1)) for ns, p in probes.items()}
            stray = [s.name for s in PER_GRAPH_TOPICS if node.count_publishers(s.name)]
            tf_pairs = {pair: np.asarray(rows) for pair, rows in tfp.tf.items()}
    finally:
        # generous: each controller makes its controlled stop against its running plant, two graphs on
        # a loaded machine
        codes = {ns: g.stop(timeout_s=120.0) for ns, g in launchers.items()}
    assert all(c == 0 for per in codes.values() for c in per.values()), codes
    # every graph: one drive epoch (its own plant), never the other's
    assert all(len(e) == 1 for e in epochs.values()), epochs
    assert epochs["robot_a"] != epochs["robot_b"], epochs
    for ns, pick in PICKS.items():
        other = PICKS["robot_b" if ns == "robot_a" else "robot_a"]
        assert truth_rows[ns] > 1000, truth_rows
        d_own = np.min(np.linalg.norm(paths[ns] - np.asarray(pick), axis=1))
        d_other = np.min(np.linalg.norm(paths[ns] - np.asarray(other), axis=1))
        assert d_own < 0.02, (ns, d_own, "truth rows not contiguous at", gaps)   # it went to its own pick
        assert d_other > 0.1, (ns, d_other)       # and never to the other robot's
    assert not stray, stray
    # TF: one tree, world shared, each robot's frames under its prefix, nothing unprefixed
    assert tfp.static == {(rc.WORLD_FRAME, f"{ns}/{rc.FIXED_FRAME}") for ns in PICKS}, tfp.static
    assert set(tf_pairs) == {(f"{ns}/{rc.FIXED_FRAME}", f"{ns}/{rc.EE_FRAME}") for ns in PICKS}, set(tf_pairs)
    assert tfp.marker_frames == {ns: {f"{ns}/{rc.FIXED_FRAME}"} for ns in PICKS}, tfp.marker_frames
    offset = np.asarray(load_robot("corhda").geometry.pick_offset_m, dtype=float)
    for ns, pick in PICKS.items():
        other = PICKS["robot_b" if ns == "robot_a" else "robot_a"]
        path = tf_pairs[(f"{ns}/{rc.FIXED_FRAME}", f"{ns}/{rc.EE_FRAME}")]     # O' (the picks are upright)
        assert np.min(np.linalg.norm(path + offset - np.asarray(pick), axis=1)) < 0.02, ns   # its own EE
        assert np.min(np.linalg.norm(path + offset - np.asarray(other), axis=1)) > 0.1, ns
