"""Bags through real DDS on an isolated domain: record -> info -> play -> re-record round trip,
`ros2 bag record` surviving SIGINT (sqlite3), `ros2 bag play` with topic filter / start offset,
loop play into an all-topics recorder."""

from __future__ import annotations

import dataclasses
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import yaml

from corhda_bag import bag as cb
from corhda_bag.testing import bag_drive_state
from corhda_launch.launch_env import ros_env, wait_until
from corhda_ros import ros_contract as rc

pytestmark = pytest.mark.ros


# --------------------------------------------------------------------------- helpers

def _plain(obj):
    """rclpy message or rosbags dataclass -> plain python (field names from the rclpy side)."""
    if hasattr(obj, "get_fields_and_field_types"):
        return {f: _plain(getattr(obj, f)) for f in obj.get_fields_and_field_types()}
    if dataclasses.is_dataclass(obj):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, np.ndarray):
        return [_plain(v) for v in obj.tolist()]
    if isinstance(obj, (list, tuple)) or type(obj).__name__ == "array":
        return [_plain(v) for v in obj]
    if isinstance(obj, (np.integer, np.floating, np.bool_)):
        return obj.item()
    return obj


def _plain_bag(obj, like):
    """A rosbags message as plain python, keeping the fields the rclpy message `like` has."""
    if hasattr(like, "get_fields_and_field_types"):
        return {f: _plain_bag(getattr(obj, f), getattr(like, f)) for f in like.get_fields_and_field_types()}
    return _plain(obj)


def _messages(rng):
    """Known messages of several corhda types (+ geometry_msgs), per topic."""
    from corhda_msgs.msg import ControllerStatus, DriveState, LoadCells, PlanStatus, TrajectoryChunk
    from geometry_msgs.msg import PoseStamped

    out: dict[str, list] = {}
    for k in range(15):
        m = DriveState()
        m.header.stamp.sec, m.header.stamp.nanosec = 3, k * 1_000_000
        m.tick, m.num_cables, m.late_commands, m.epoch, m.starved_ticks = 100 + k, 8, k // 5, 2**63 - 5, k
        m.command_source, m.command_round_trip_us, m.command_margin_us = 1, 800 + k, -3
        m.position_counts = [int(x) for x in rng.integers(-2**40, 2**40, 8)]
        m.following_error_counts = [int(x) for x in rng.integers(-9000, 9000, 8)]
        m.torque_nm = [float(x) for x in rng.normal(size=8)]
        m.velocity_counts_per_s = [float(x) for x in rng.normal(size=8) * 1e6]
        m.status_word = [int(x) for x in rng.integers(0, 64, 8)]
        out.setdefault(rc.DRIVE_STATE.name, []).append(m)
    for k in range(5):
        lc = LoadCells()
        lc.first_tick, lc.num_ticks, lc.num_cables = 100 + 3 * k, 3, 8
        lc.tension_n = [float(x) for x in rng.uniform(20, 300, 24)]
        lc.slack = [bool(x) for x in rng.integers(0, 2, 24)]
        out.setdefault(rc.LOAD_CELLS.name, []).append(lc)
    for k in range(4):
        s = ControllerStatus()
        s.first_tick, s.num_ticks, s.lookahead_ticks = 10 * k, 2, 2
        s.controller, s.state, s.active_plan_id, s.num_cables = "hce", 3, 42, 8
        s.row_state = [3, 3]
        s.queued_plans, s.reference_pose = 1, [0.6, 1.1, 0.9, 0.0, 0.0, 0.01 * k]
        s.plan_id = [42, 2**64 - 1]
        s.plan_sample = [7, 2**32 - 1]
        s.integral_gain = [500.0, 0.0]
        s.mode = [int(x) for x in rng.integers(0, 3, 16)]
        s.blend_h = [float(x) for x in rng.uniform(0, 1, 16)]
        s.fe_set_counts = [float(x) for x in rng.normal(size=16) * 1e3]
        s.fe_actual_counts = [int(x) for x in rng.integers(-5000, 5000, 16)]
        s.desired_tension_n = [float(x) for x in rng.uniform(30, 90, 16)]
        s.faults = ["cable 3 slack"] if k == 2 else []
        out.setdefault(rc.CONTROLLER_STATUS.name, []).append(s)
    for k, status in enumerate((PlanStatus.ACCEPTED, PlanStatus.EXECUTING, PlanStatus.DONE)):
        p = PlanStatus()
        p.plan_id, p.status, p.duration_s = 42, status, 0.6
        p.reason = "" if k else "ok"
        p.pick_pose.pose.position.x = 0.25 * k
        p.pick_pose.header.frame_id = rc.FIXED_FRAME
        out.setdefault(rc.PLAN_STATUS.name, []).append(p)
    t = TrajectoryChunk()
    t.plan_id, t.num_samples, t.num_cables, t.sample_period_s = 42, 5, 8, 0.001
    t.pose = [float(x) for x in rng.normal(size=30)]
    t.cable_length_m = [float(x) for x in rng.uniform(0.5, 2, 40)]
    t.phase = [0, 1, 2, 5, 9]
    out[rc.PLAN.name] = [t]
    ps = PoseStamped()
    ps.header.frame_id = rc.FIXED_FRAME
    ps.pose.position.y, ps.pose.orientation.w = 0.95, 1.0
    out[rc.PICK_POSES.name] = [ps]
    return out


def _spin_thread(ctx, node):
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stop = threading.Event()

    def run():
        while not stop.is_set() and ctx.ok():
            ex.spin_once(timeout_sec=0.02)

    th = threading.Thread(target=run, daemon=True)
    th.start()
    return stop, th, ex


def _ros2_cmd() -> list[str]:
    exe = shutil.which("ros2")
    return [exe] if exe else [sys.executable, "-m", "corhda_ros2cli.ros2_fallback"]


def _stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout=15.0) -> tuple[int, str]:
    from corhda_testing.helpers import stop_process

    return stop_process(proc, sig, timeout)


# --------------------------------------------------------------------------- tests

def test_record_info_play_rerecord_round_trip(ros_context, tmp_path):
    import rclpy

    from corhda_ros.ros_qos import qos_for

    ctx, _ = ros_context
    sent = _messages(np.random.default_rng(1))
    node = rclpy.create_node("bag_roundtrip_pub", context=ctx)
    pubs = {t: node.create_publisher(type(msgs[0]), t, qos_for(cb.CONTRACT[t])) for t, msgs in sent.items()}
    rec_a = cb.BagRecorder(tmp_path / "a", context=ctx, node_name="rec_a").start()   # default topic set
    try:
        assert set(sent) <= set(rec_a.subscribed_topics)
        assert wait_until(lambda: rec_a.matched(list(sent)) and all(p.get_subscription_count() for p in pubs.values()),
                          10.0), "recorder never matched"
        time.sleep(cb._SETTLE_S)
        n = max(len(v) for v in sent.values())
        for k in range(n):
            for t, msgs in sent.items():
                if k < len(msgs):
                    pubs[t].publish(msgs[k])
            time.sleep(0.002)
        want = {t: len(v) for t, v in sent.items()}
        assert wait_until(lambda: all(rec_a.counts.get(t, 0) >= c for t, c in want.items()), 10.0), rec_a.counts
    finally:
        sum_a = rec_a.stop()
    node.destroy_node()
    assert {t: c for t, c in sum_a.counts.items() if c} == want
    assert cb.recording_counts(tmp_path / "a") == sum_a.counts              # its record beside the bag

    # info + the on-disk layout: rosbag2 v9, mcap, RIHS01 hashes
    bi = cb.info(tmp_path / "a")
    assert (bi.storage, bi.version, bi.message_count) == ("mcap", 9, sum(want.values()))
    by_name = {t.name: t for t in bi.topics}
    for t in sent:
        assert by_name[t].count == want[t] and by_name[t].msgtype == cb.CONTRACT[t].type_name
    meta = yaml.safe_load((tmp_path / "a" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    ds_meta = next(x for x in meta["topics_with_message_count"] if x["topic_metadata"]["name"] == rc.DRIVE_STATE.name)
    assert ds_meta["topic_metadata"]["type_description_hash"] == cb.typestore().hash_rihs01(rc.DRIVE_STATE.type_name)

    # what was recorded is what was sent, field by field, in order
    got: dict[str, list] = {}
    for topic, _, msg in cb.read_messages(tmp_path / "a"):
        got.setdefault(topic, []).append(msg)
    for t, msgs in sent.items():
        assert [_plain_bag(g, s) for g, s in zip(got[t], msgs, strict=True)] == [_plain(s) for s in msgs], t

    # play A into a second recorder B; B must hold the same messages
    rec_b = cb.BagRecorder(tmp_path / "b", list(sent), types={t: cb.CONTRACT[t].type_name for t in sent},
                           context=ctx, node_name="rec_b").start()
    try:
        ps = cb.play(tmp_path / "a", rate=2.0, context=ctx, wait_for_subscribers_s=10.0)
        assert ps.unmatched_topics == [] and ps.published == {t: want.get(t, 0) for t in ps.published}
        assert wait_until(lambda: all(rec_b.counts.get(t, 0) >= c for t, c in want.items()), 10.0), rec_b.counts
    finally:
        rec_b.stop()
    a = {}
    b = {}
    for topic, _, _ts, data in cb.read_raw(tmp_path / "a"):
        a.setdefault(topic, []).append(data)
    for topic, _, _ts, data in cb.read_raw(tmp_path / "b"):
        b.setdefault(topic, []).append(data)
    for t in sent:
        da = [_plain(m) for _, _, m in cb.read_messages(tmp_path / "a", [t])]
        db = [_plain(m) for _, _, m in cb.read_messages(tmp_path / "b", [t])]
        assert da == db, t
        assert len(a[t]) == len(b[t]) == want[t]


def test_ros2_bag_record_survives_sigint_and_cli_play_filters(ros_context, tmp_path):
    import rclpy
    from corhda_msgs.msg import DriveState, PlanStatus

    from corhda_ros.ros_qos import qos_for

    ctx, domain = ros_context
    out = tmp_path / "sig"
    proc = subprocess.Popen([*_ros2_cmd(), "bag", "record", "-o", str(out), "-s", "sqlite3",
                             rc.DRIVE_STATE.name, rc.PLAN_STATUS.name],
                            env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = rclpy.create_node("bag_sigint_pub", context=ctx)
    try:
        p_ds = node.create_publisher(DriveState, rc.DRIVE_STATE.name, qos_for(rc.DRIVE_STATE))
        p_ps = node.create_publisher(PlanStatus, rc.PLAN_STATUS.name, qos_for(rc.PLAN_STATUS))
        ok = wait_until(lambda: p_ds.get_subscription_count() > 0 and p_ps.get_subscription_count() > 0, 30.0)
        assert ok, f"recorder never subscribed: {proc.poll()}"
        time.sleep(cb._SETTLE_S)
        for k in range(30):
            m = DriveState()
            m.tick, m.num_cables, m.position_counts = k, 8, [k] * 8
            p_ds.publish(m)
            time.sleep(0.004)
        for s in (PlanStatus.ACCEPTED, PlanStatus.REJECTED):
            p = PlanStatus()
            p.status = s
            p_ps.publish(p)
        time.sleep(0.5)
    finally:
        code, log = _stop(proc, signal.SIGINT)
    assert code == 0, log
    bi = cb.info(out)                      # SIGINT left a closed, valid bag
    assert bi.storage == "sqlite3" and bi.version == 9
    assert {t.name: t.count for t in bi.topics} == {rc.DRIVE_STATE.name: 30, rc.PLAN_STATUS.name: 2}, log
    assert [m.tick for _, _, m in cb.read_messages(out, [rc.DRIVE_STATE.name])] == list(range(30))

    # `ros2 bag play` with a topic filter and a start offset: exactly the later drive states arrive
    stamps = [ts for _, _, ts, _ in cb.read_raw(out, [rc.DRIVE_STATE.name])]
    offset_s = ((stamps[9] + stamps[10]) / 2 - bi.start_ns) / 1e9
    received: list[bytes] = []
    node.create_subscription(DriveState, rc.DRIVE_STATE.name, received.append, qos_for(rc.DRIVE_STATE), raw=True)
    got_ps: list = []
    node.create_subscription(PlanStatus, rc.PLAN_STATUS.name, got_ps.append, qos_for(rc.PLAN_STATUS))
    stop, th, ex = _spin_thread(ctx, node)
    try:
        # rosbag2's play starts at once; the CORHDA option waits for this subscriber (matching, not time)
        player = subprocess.run([*_ros2_cmd(), "bag", "play", str(out), "-r", "4", "--topics", rc.DRIVE_STATE.name,
                                 "--start-offset", f"{offset_s:.6f}", "--wait-for-subscribers", "30"],
                                env=ros_env(domain), capture_output=True, text=True, timeout=60)
        assert player.returncode == 0, player.stdout + player.stderr
        assert wait_until(lambda: len(received) >= 20, 5.0)
        time.sleep(0.2)
    finally:
        stop.set()
        th.join()
        ex.shutdown()
    ticks = [cb.typestore().deserialize_cdr(d, rc.DRIVE_STATE.type_name).tick for d in received]
    assert ticks == list(range(10, 30)), player.stdout
    assert got_ps == []
    assert "published 20 messages" in player.stdout
    node.destroy_node()


def test_loop_play_into_an_all_topics_recorder(ros_context, tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    ctx, _ = ros_context
    store = cb.typestore()
    T = store.types
    src = tmp_path / "src"
    with Writer(src, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c_ds = w.add_connection(rc.DRIVE_STATE.name, rc.DRIVE_STATE.type_name, typestore=store)
        c_str = w.add_connection("/test/chatter", "std_msgs/msg/String", typestore=store)
        for k in range(10):
            m = bag_drive_state(store, k, num_cables=0, stamp_ns=0)
            w.write(c_ds, 10**9 + k * 5_000_000, store.serialize_cdr(m, rc.DRIVE_STATE.type_name))
            w.write(c_str, 10**9 + k * 5_000_000 + 1, store.serialize_cdr(T["std_msgs/msg/String"](data=f"m{k}"),
                                                                          "std_msgs/msg/String"))
    rec = cb.BagRecorder(tmp_path / "all", all_topics=True, context=ctx, node_name="rec_all",
                         discovery_period_s=0.1).start()
    stop = threading.Event()
    timer = threading.Timer(2.0, stop.set)
    try:
        timer.start()
        ps = cb.play(src, loop=True, rate=2.0, context=ctx, stop_event=stop, wait_for_subscribers_s=10.0)
        time.sleep(0.3)
    finally:
        timer.cancel()
        summary = rec.stop()
    assert ps.interrupted and ps.loops >= 2 and ps.unmatched_topics == []
    assert summary.types["/test/chatter"] == "std_msgs/msg/String"
    assert summary.types[rc.DRIVE_STATE.name] == rc.DRIVE_STATE.type_name
    assert summary.counts["/test/chatter"] == ps.published["/test/chatter"] >= 20
    strings = [m.data for _, _, m in cb.read_messages(tmp_path / "all", ["/test/chatter"])]
    assert strings[:20] == [f"m{k}" for k in range(10)] * 2


def test_a_recorder_that_fell_behind_drains_its_queues_at_stop(ros_context, tmp_path):
    """The demo stops the recorder after the nodes: what reached its queues while it lagged (seconds
    on a busy machine) is still recorded, none of it dropped at the stop."""
    import rclpy
    from corhda_msgs.msg import DriveState

    from corhda_ros.ros_qos import qos_for

    ctx, _ = ros_context
    node = rclpy.create_node("bag_drain_pub", context=ctx)
    pub = node.create_publisher(DriveState, rc.DRIVE_STATE.name, qos_for(rc.DRIVE_STATE, writer=True))
    rec = cb.BagRecorder(tmp_path / "lagging", [rc.DRIVE_STATE.name], context=ctx, node_name="rec_lag").start()
    n = 400
    try:
        assert wait_until(lambda: rec.matched() and pub.get_subscription_count(), 10.0), "recorder never matched"
        time.sleep(cb._SETTLE_S)
        write = rec._writer.write

        def slow_write(*a, **kw):          # a recorder starved of CPU: 10 ms per message
            time.sleep(0.010)
            write(*a, **kw)

        rec._writer.write = slow_write
        for k in range(n):
            m = DriveState()
            m.tick, m.num_cables = k, 8
            pub.publish(m)
        assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10.0)), "the recorder never took the burst"
        node.destroy_node()                 # the graph is gone before the recorder stops (the demo's order)
        behind = rec.counts[rc.DRIVE_STATE.name]
        assert behind < n - 50, "the recorder kept up: the test would not show a drain"
    finally:
        summary = rec.stop(drain_s=30.0)
    assert summary.counts[rc.DRIVE_STATE.name] == n, summary.counts
    assert 0 < summary.drained <= n - behind      # the rest were taken while it still ran
    ticks = [m.tick for _, _, m in cb.read_messages(tmp_path / "lagging", [rc.DRIVE_STATE.name])]
    assert ticks == list(range(n))
    with pytest.raises(cb.BagError, match="drain_s"):
        cb.BagRecorder(tmp_path / "x", [rc.DRIVE_STATE.name], context=ctx).stop(drain_s=-1.0)
