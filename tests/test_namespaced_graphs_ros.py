"""Two robots side by side: the same graph twice on one ROS domain, in namespaces robot_a and
robot_b (lockstep hw_sim, hybrid_controller, force distribution, trajectory node). Each gets its own
pick; the test asserts that each graph's topics are its own, that each completes its pick, that
the drive states of one plant never reach the other controller, and that each end effector went
to its own pick (plant ground truth), not to the other's. Each graph's tf_publisher and
marker_publisher put its frames under its own prefix (robot_a/corhda_frame -> robot_a/ee, both
hanging off the shared world) on the one /tf, and its trajectory node refuses a pick in another
robot's frame. Each graph runs on its own sim clock (/robot_a/clock, /robot_b/clock: the launcher's
remap of /clock), started at different sim times: every controller, trajectory and marker stamp
(their nodes' now()) follows its own plant's clock, never the other's."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_kinematics.robot import load_robot
from corhda_launch.launcher import GraphLauncher
from corhda_launch.scenario import parse_scenario
from corhda_ros import ros_contract as rc
from corhda_testing.helpers import GraphProbe, PickSender

pytestmark = [pytest.mark.ros, pytest.mark.slow]
STATE_HOLD = 2
PICKS = {"robot_a": (0.45, 1.0, 0.6), "robot_b": (0.70, 0.95, 0.60)}
# each plant's sim time of tick 0: far apart, so a stamp tells whose clock a node ran on
START_S = {"robot_a": 1000.0, "robot_b": 500000.0}
SIM_SPAN_S = 10000.0          # far more sim time than the test runs, far less than the gap
PER_GRAPH_TOPICS = [rc.DRIVE_STATE, rc.DRIVE_COMMAND, rc.PLAN, rc.FORCE_PLAN, rc.PLAN_STATUS, rc.CONTROLLER_STATUS,
                    rc.PICK_POSES, rc.GROUND_TRUTH, rc.MARKERS, rc.FRAME_DESCRIPTION]


# the nodes that take their time from the graph's clock (use_sim_time): all but the plant
SIM_TIME_NODES = ("hybrid_controller", "force_distribution_node", "trajectory_node", "tf_publisher",
                  "marker_publisher")


def _scenario(namespace: str) -> dict:
    return {"name": f"graph_{namespace}", "namespace": namespace,
            "common_parameters": {"robot": "corhda", "ee": "ee1", "use_sim_time": True},
            "nodes": [
                {"name": "hw_sim", "package": "corhda_hw_sim", "executable": "hw_sim",
                 "parameters": {"use_sim_time": False, "profile": "thesis_like", "publish_clock": True,
                                "start_time_s": START_S[namespace]},
                 "wait_for": ["drive/state"]},
                {"name": "hybrid_controller", "package": "corhda_control", "executable": "hybrid_controller",
                 "wait_for": ["drive/command"]},
                {"name": "force_distribution_node", "package": "corhda_fd", "executable": "force_distribution_node"},
                {"name": "trajectory_node", "package": "corhda_trajectory", "executable": "trajectory_node",
                 "parameters": {"cycle_time_s": 1.5}, "wait_for": ["plan"]},
                {"name": "tf_publisher", "package": "corhda_viz", "executable": "tf_publisher"},
                {"name": "marker_publisher", "package": "corhda_viz", "executable": "marker_publisher",
                 "parameters": {"rate_hz": 2.0}},
            ]}


def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _off_clock(stamps: list[float], namespace: str) -> list[float]:
    """The stamps of a graph's node not on that graph's clock (0: no clock received yet, allowed)."""
    lo = START_S[namespace]
    return [t for t in stamps if t != 0.0 and not lo <= t <= lo + SIM_SPAN_S]


def test_clock_per_graph_command_lines(tmp_path):
    """/clock stays /clock in /corhda and the root; any other graph's nodes, composed or not, get the
    remap to /<ns>/clock (no ROS needed: the command lines)."""
    assert rc.clock_topic("corhda") == rc.clock_topic("/corhda") == rc.clock_topic("") == "/clock"
    assert rc.clock_topic("robot_a") == "/robot_a/clock" and rc.clock_topic("/a/b") == "/a/b/clock"
    sc = parse_scenario(_scenario("robot_a"))
    assert GraphLauncher(sc, domain_id=0, log_dir=tmp_path / "a", echo=False).clock_remap() == \
        ["-r", "/clock:=/robot_a/clock"]
    for ns in ("corhda", "/"):
        assert GraphLauncher(sc, domain_id=0, log_dir=tmp_path / "b", echo=False, namespace=ns).clock_remap() == []


def test_composed_graph_takes_its_namespace_clock(ros_domain, tmp_path):
    """A composed graph in /robot_a: the process's global remap rule reaches every composed node (its
    markers are stamped with the clock published on /robot_a/clock, /clock never read)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.time import Time
    from rosgraph_msgs.msg import Clock
    from visualization_msgs.msg import MarkerArray

    from corhda_ros.ros_qos import qos_for

    sc = parse_scenario({"name": "composed_clock", "namespace": "robot_a", "composed": True,
                         "common_parameters": {"robot": "corhda", "use_sim_time": True},
                         "nodes": [{"name": "marker_publisher", "package": "corhda_viz",
                                    "executable": "marker_publisher", "parameters": {"rate_hz": 20.0}}]})
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    stamps: list[float] = []
    try:
        node = rclpy.create_node("clock_probe", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        own = node.create_publisher(Clock, "/robot_a/clock", qos_for(rc.CLOCK))
        shared = node.create_publisher(Clock, rc.CLOCK.topic, qos_for(rc.CLOCK))
        node.create_subscription(MarkerArray, rc.MARKERS.in_namespace("robot_a"), lambda m: stamps.extend(
            _seconds(mk.header.stamp) for mk in m.markers), qos_for(rc.MARKERS))
        from corhda_launch.launch_env import wait_until

        with GraphLauncher(sc, domain_id=ros_domain, log_dir=tmp_path, echo=False) as g:
            g.wait_ready(120.0)
            t = [0.0]

            def tick() -> None:
                # two clocks: robot_a's at 7000 s and on, the shared one far off
                t[0] += 0.01
                own.publish(Clock(clock=Time(seconds=7000.0 + t[0]).to_msg()))
                shared.publish(Clock(clock=Time(seconds=90000.0 + t[0]).to_msg()))
                ex.spin_once(timeout_sec=0.01)

            assert wait_until(lambda: node.count_subscribers("/robot_a/clock") >= 1, 60.0, tick), \
                node.get_topic_names_and_types()
            assert wait_until(lambda: sum(s > 0 for s in stamps) >= 5, 120.0, tick), (stamps[-5:], g.tail("composed"))
            subs_shared = node.count_subscribers(rc.CLOCK.topic)
        nonzero = [s for s in stamps if s > 0]
        assert all(7000.0 <= s < 8000.0 for s in nonzero), nonzero[:10]
        assert subs_shared == 0, subs_shared
    finally:
        rclpy.shutdown(context=ctx)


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
        self.marker_stamps: dict[str, list[float]] = {ns: [] for ns in namespaces}

        def on_tf(msg) -> None:
            for t in msg.transforms:
                tr = t.transform.translation
                self.tf.setdefault((t.header.frame_id, t.child_frame_id), []).append((tr.x, tr.y, tr.z))

        node.create_subscription(TFMessage, rc.TF.name, on_tf, qos_for(rc.TF))
        static_qos = qos_for(rc.TF_STATIC)
        static_qos.depth = rc.TF_STATIC_READER_DEPTH          # one latched message per robot
        node.create_subscription(TFMessage, rc.TF_STATIC.name, lambda m: self.static.update(
            (t.header.frame_id, t.child_frame_id) for t in m.transforms), static_qos)
        def on_markers(msg, ns: str) -> None:
            self.marker_frames[ns].update(mk.header.frame_id for mk in msg.markers)
            self.marker_stamps[ns].extend(_seconds(mk.header.stamp) for mk in msg.markers)

        for ns in namespaces:
            node.create_subscription(MarkerArray, rc.MARKERS.in_namespace(ns), lambda m, ns=ns: on_markers(m, ns),
                                     qos_for(rc.MARKERS))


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

    # both lockstep plants publish their clocks (each graph's /clock remapped under its namespace),
    # every other node on sim time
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
            # each graph's clock: one publisher (its plant), read by its sim-time nodes; nobody on /clock
            clocks = {ns: rc.clock_topic(ns) for ns in PICKS}
            assert spin_until(lambda: all(node.count_publishers(t) == 1 and node.count_subscribers(t) >= len(
                SIM_TIME_NODES) for t in clocks.values()), 120), \
                {t: (node.count_publishers(t), node.count_subscribers(t)) for t in clocks.values()}
            clock_pubs_shared = node.count_publishers(rc.CLOCK.topic)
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
            truth_origin = {ns: p.truth_pose()[:, :3] for ns, p in probes.items()}        # O' of its truth
            gaps = {ns: int(np.count_nonzero(np.diff(np.asarray(p.truth_ticks)) != 1)) for ns, p in probes.items()}
            stray = [s.name for s in PER_GRAPH_TOPICS if node.count_publishers(s.name)]
            tf_pairs = {pair: np.asarray(rows) for pair, rows in tfp.tf.items()}
            # the nodes' now(): the controller's status, the trajectory node's and the controller's plan
            # statuses, the markers
            stamps = {ns: {"controller/status": [_seconds(m.header.stamp) for m in p.status],
                           "plan_status": [_seconds(m.header.stamp) for m in p.plan_status],
                           "markers": list(tfp.marker_stamps[ns])} for ns, p in probes.items()}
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
    # each graph on its own clock: every stamp of its nodes in its plant's sim time, and that time ran
    assert clock_pubs_shared == 0, clock_pubs_shared
    for ns, per in stamps.items():
        for what, ts in per.items():
            assert not _off_clock(ts, ns), (ns, what, _off_clock(ts, ns)[:5])
            assert any(ts), (ns, what, "no stamp from its clock")
        running = [t for t in per["controller/status"] if t]
        assert running[-1] - running[0] > 1.0, (ns, running[0], running[-1])      # its now() followed the plant
    # TF: one tree, world shared, each robot's frames under its prefix, nothing unprefixed
    assert tfp.static == {(rc.WORLD_FRAME, f"{ns}/{rc.FIXED_FRAME}") for ns in PICKS}, tfp.static
    assert set(tf_pairs) == {(f"{ns}/{rc.FIXED_FRAME}", f"{ns}/{rc.EE_FRAME}") for ns in PICKS}, set(tf_pairs)
    assert tfp.marker_frames == {ns: {f"{ns}/{rc.FIXED_FRAME}"} for ns in PICKS}, tfp.marker_frames
    from scipy.spatial import cKDTree

    offset = np.asarray(load_robot("corhda").geometry.pick_offset_m, dtype=float)
    for ns in PICKS:
        other = PICKS["robot_b" if ns == "robot_a" else "robot_a"]
        path = tf_pairs[(f"{ns}/{rc.FIXED_FRAME}", f"{ns}/{rc.EE_FRAME}")]     # O' (the picks are upright)
        # its own EE: every TF sample is a pose of its own plant's truth (which went to its own pick,
        # above), and none is near the other's pick. Not "a TF sample near its own pick": TF is a stream
        # a loaded machine may thin out around the pick's 0.1 s dwell (nearest samples 3.9-9.2 cm away)
        off_truth, _ = cKDTree(truth_origin[ns]).query(path)
        assert float(np.max(off_truth)) < 1e-3, (ns, float(np.max(off_truth)), len(path))
        assert np.min(np.linalg.norm(path + offset - np.asarray(other), axis=1)) > 0.1, ns
