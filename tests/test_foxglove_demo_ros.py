"""The Foxglove live view in the demo (corhda_tools.demo --foxglove): the demo adds it as a niced process,
and a running demo is served over Foxglove's WebSocket protocol to an independent client (the
`websockets` package, the protocol's subscribe flow written here) whose messages, decoded with rosbags,
are the bag's. The view's own tests: src/corhda_viz/test/test_foxglove_live.py."""

from __future__ import annotations

import asyncio
import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from corhda_bag import bag as cb
from corhda_ros import ros_contract as rc
from corhda_viz import foxglove_live as fl

ROOT = Path(__file__).resolve().parents[1]

#: how much a loaded machine may bunch the client's arrivals of the live view [s]
BUNCHING_S = 0.25


# --------------------------------------------------------------------------- the demo's switch

def test_demo_adds_the_view_as_a_niced_process_and_refuses_bad_ports(capsys):
    from corhda_launch.scenario import ScenarioError, load_scenario
    from corhda_tools.cli import main
    from corhda_tools.demo import BACKGROUND_NICENESS, FOXGLOVE_NODE, configure, with_foxglove

    sc = with_foxglove(load_scenario(ROOT / "scenarios" / "demo.yaml"), 0)
    (node,) = [n for n in sc.nodes if n.name == FOXGLOVE_NODE]
    assert (node.package, node.executable, node.niceness) == ("corhda_viz", "foxglove_live", BACKGROUND_NICENESS)
    assert node.parameters == {"port": 0, "use_sim_time": True}
    rt = configure(sc, mode="realtime", sched_priority=0)
    assert next(n for n in rt.nodes if n.name == FOXGLOVE_NODE).parameters["use_sim_time"] is False
    with pytest.raises(ScenarioError, match="port must be 0..65535"):
        with_foxglove(sc, 70000)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        for argv, why in ((["--foxglove", "70000"], "port must be 0..65535"),
                          (["--foxglove", str(port)], f"127.0.0.1:{port} is in use"),
                          (["--foxglove", "--composed"], "cannot be composed")):
            assert main(["demo", *argv]) == 2
            err = capsys.readouterr().err
            assert why in err and err.count("\n") == 1 and err.startswith("corhda demo: --foxglove"), err


# --------------------------------------------------------------------------- the running demo, live

class FoxgloveSession:
    """Client side of Foxglove's WebSocket protocol: serverInfo, advertise, subscribe to every channel,
    messageData (opcode 1: u32 subscription, u64 log time, CDR) and time (opcode 2: u64)."""

    def __init__(self) -> None:
        self.info: dict = {}
        self.channels: dict[int, dict] = {}         # channel id -> advertised channel
        self.messages: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
        self.arrivals: dict[str, list[float]] = defaultdict(list)     # monotonic receive times
        self.times: list[int] = []

    async def run(self, url: str, done: Callable[[FoxgloveSession], bool], timeout_s: float,
                  during: Callable[[], None] | None = None) -> None:
        import websockets

        topic_of: dict[int, str] = {}
        async with websockets.connect(url, subprotocols=[fl.SUBPROTOCOL], max_size=None) as ws:
            assert ws.subprotocol == fl.SUBPROTOCOL
            deadline = time.monotonic() + timeout_s
            while not done(self):
                left = deadline - time.monotonic()
                assert left > 0, f"timed out; got {({t: len(m) for t, m in self.messages.items()})}"
                msg = await asyncio.wait_for(ws.recv(), left)
                if isinstance(msg, str):
                    j = json.loads(msg)
                    if j["op"] == "serverInfo":
                        self.info = j
                    elif j["op"] == "advertise":
                        subs = []
                        for ch in j["channels"]:
                            self.channels[ch["id"]] = ch
                            topic_of[len(topic_of) + 1] = ch["topic"]
                            subs.append({"id": len(topic_of), "channelId": ch["id"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif msg[0] == 1:
                    sub, log_time = struct.unpack_from("<IQ", msg, 1)
                    self.messages[topic_of[sub]].append((log_time, bytes(msg[13:])))
                    self.arrivals[topic_of[sub]].append(time.monotonic())
                elif msg[0] == 2:
                    self.times.append(struct.unpack_from("<Q", msg, 1)[0])
                if during is not None:
                    during()


@pytest.fixture(scope="module")
def live_demo(tmp_path_factory):
    """`corhda demo --foxglove 0` (1 pick) watched by a FoxgloveSession until it has seen every kind of
    message, then SIGINT: the demo stops every node and closes the bag."""
    import psutil

    from corhda_ros.process import die_with_parent

    tmp = tmp_path_factory.mktemp("foxglove")
    out = tmp / "bag"
    env = {**os.environ, "CORHDA_ROOT": str(tmp), "PYTHONUNBUFFERED": "1"}
    demo = subprocess.Popen([sys.executable, "-m", "corhda_tools.cli", "demo", "--scenario",
                             str(ROOT / "scenarios" / "demo.yaml"), "--picks", "1", "--rate", "40",
                             "--cycle-time", "1.0", "--foxglove", "0", "--out", str(out), "--no-report",
                             "--timeout", "400"], env=env, cwd=tmp, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=die_with_parent)
    lines: list[str] = []
    threading.Thread(target=lambda: [lines.append(ln) for ln in demo.stdout], daemon=True).start()

    def line(pattern: str, timeout_s: float) -> re.Match:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = next((m for m in (re.search(pattern, ln) for ln in list(lines)) if m), None)
            if m:
                return m
            assert demo.poll() is None, "".join(lines)
            time.sleep(0.1)
        raise AssertionError(f"no {pattern!r} in:\n{''.join(lines)}")

    try:
        domain = int(line(r"graph ready on ROS_DOMAIN_ID=(\d+)", 240).group(1))
        url = line(r"\[demo\] live view: (ws://127\.0\.0\.1:\d+) ", 30).group(1)
        viewer = next(p for p in psutil.Process(demo.pid).children(recursive=True)
                      if any("foxglove_live" in a for a in p.cmdline()))
        listening: list = []

        def enough(s: FoxgloveSession) -> bool:
            n = {t: len(m) for t, m in s.messages.items()}
            return (n.get(rc.GROUND_TRUTH.name, 0) >= 30 and n.get(rc.CONTROLLER_STATUS.name, 0) >= 10
                    and n.get(rc.TF.name, 0) >= 10 and n.get(rc.MARKERS.name, 0) >= 2
                    and all(n.get(t, 0) >= 1 for t in (rc.TF_STATIC.name, rc.FRAME_DESCRIPTION.name,
                                                       rc.EE_DESCRIPTION.name)))

        def sockets() -> None:
            if not listening:
                listening.extend(c for c in viewer.net_connections("tcp") if c.status == psutil.CONN_LISTEN)

        session = FoxgloveSession()
        asyncio.run(session.run(url, enough, 300, during=sockets))
        qos = _viewer_qos(domain)
        nice = viewer.nice()
        demo.send_signal(signal.SIGINT)
        demo.wait(timeout=300)
        yield {"session": session, "bag": out, "lines": lines, "listening": listening, "qos": qos,
               "nice": nice, "viewer": viewer, "url": url, "log_dir": line(r"logs in (\S+)", 1).group(1)}
    finally:
        if demo.poll() is None:
            demo.kill()
            demo.wait()


def _viewer_qos(domain: int) -> dict[str, list[str]]:
    """Reliability of the view's readers per topic, seen from the graph (the demo's domain)."""
    import rclpy
    from rclpy.context import Context

    from corhda_launch.launch_env import wait_until

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node("qos_probe", context=ctx)
        topics = (rc.GROUND_TRUTH.name, rc.CONTROLLER_STATUS.name, rc.TF_STATIC.name, rc.DRIVE_STATE.name)

        def readers() -> dict[str, list[str]]:
            return {t: [i.qos_profile.reliability.name for i in node.get_subscriptions_info_by_topic(t)
                        if i.node_name == "foxglove_live"] for t in topics}

        wait_until(lambda: all(readers()[t] for t in topics[:3]), 30)
        out = readers()
        node.destroy_node()
        return out
    finally:
        rclpy.shutdown(context=ctx)


@pytest.mark.ros
@pytest.mark.slow
def test_live_view_messages_are_the_bags(live_demo):
    s: FoxgloveSession = live_demo["session"]
    store = cb.typestore()
    assert s.info["capabilities"] == ["time"]                       # lockstep: the server sends sim time
    advertised = {ch["topic"]: ch for ch in s.channels.values()}
    assert set(advertised) == {v.name for v in fl.view_topics(fl.DEFAULT_TOPICS, "/corhda")}
    for topic, ch in advertised.items():
        assert (ch["encoding"], ch["schemaEncoding"]) == ("cdr", "ros2msg")
        assert ch["schema"] == fl.ros2msg_schema(ch["schemaName"]), topic

    bag: dict[str, list[bytes]] = defaultdict(list)
    for topic, _, _, data in cb.read_raw(live_demo["bag"]):
        bag[topic].append(data)
    for topic in (rc.GROUND_TRUTH.name, rc.CONTROLLER_STATUS.name, rc.TF.name, rc.TF_STATIC.name, rc.MARKERS.name):
        got = [data for _, data in s.messages[topic]]
        recorded = set(bag[topic])
        assert got and all(d in recorded for d in got), topic           # byte for byte the bag's CDR
    # decoded with rosbags: ground truth ticks strictly increasing (decimated: whole messages dropped)
    gt = [store.deserialize_cdr(d, rc.GROUND_TRUTH.type_name) for _, d in s.messages[rc.GROUND_TRUTH.name]]
    ticks = [int(m.first_tick) for m in gt]
    assert np.all(np.diff(ticks) > 0)
    assert all(m.num_ticks >= 1 and len(m.true_tension_n) == 8 * m.num_ticks for m in gt)
    # decimated to <= 50 per wall second of the server's arrivals (the rule: test_decimator_keeps_the_rate_on_a_
    # jittery_flow). Seen here at the client, whose arrivals a loaded machine bunches: the WebSocket frames
    # of a short session came in bursts (CI, slow day: 31 in 0.55 s), hence an allowance of BUNCHING_S
    for topic in (rc.GROUND_TRUTH.name, rc.CONTROLLER_STATUS.name):
        t = s.arrivals[topic]
        assert len(t) <= fl.DEFAULT_RATE_HZ * (t[-1] - t[0] + BUNCHING_S) + 1, (topic, len(t), t[-1] - t[0])
    # log times are the ROS (sim) time at arrival, within the run's sim time
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in gt]
    logs = [t for t, _ in s.messages[rc.GROUND_TRUTH.name]]
    assert all(abs(lg - st) < 5 * 10**9 for lg, st in zip(logs, stamps, strict=True))
    assert s.times and np.all(np.diff(s.times) >= 0)
    # the latched ones came to a client that connected long after they were published
    (static,) = {d for _, d in s.messages[rc.TF_STATIC.name]}
    (tf_static,) = [t for t in store.deserialize_cdr(static, rc.TF_STATIC.type_name).transforms]
    assert (tf_static.header.frame_id, tf_static.child_frame_id) == (rc.WORLD_FRAME, rc.FIXED_FRAME)
    from corhda_kinematics.robot import load_robot
    from corhda_viz.robot_urdf import ee_urdf, frame_urdf

    robot = load_robot("corhda")
    for topic, text in ((rc.FRAME_DESCRIPTION.name, frame_urdf(robot)), (rc.EE_DESCRIPTION.name, ee_urdf(robot))):
        assert {store.deserialize_cdr(d, "std_msgs/msg/String").data for _, d in s.messages[topic]} == {text}


@pytest.mark.ros
@pytest.mark.slow
def test_live_view_is_off_the_loops_budget_and_bound_to_loopback(live_demo):
    qos = live_demo["qos"]
    assert qos[rc.GROUND_TRUTH.name] == ["BEST_EFFORT"] and qos[rc.CONTROLLER_STATUS.name] == ["BEST_EFFORT"]
    assert qos[rc.TF_STATIC.name] == ["RELIABLE"] and qos[rc.DRIVE_STATE.name] == []    # 1 kHz: not read
    assert live_demo["nice"] >= 10
    assert live_demo["listening"] and all(c.laddr.ip == "127.0.0.1" for c in live_demo["listening"])
    # SIGINT to the demo stopped the view with the graph, and its summary counts what it forwarded (how
    # many it dropped depends on the run's real-time factor: the rate bound is checked at the client)
    assert not live_demo["viewer"].is_running()
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", int(live_demo["url"].rsplit(":", 1)[1]))) != 0
    log = (Path(live_demo["log_dir"]) / "foxglove_live.log").read_text()
    m = re.search(rf"{re.escape(rc.GROUND_TRUTH.name)} (\d+)/(\d+)", log)
    assert m and 0 < int(m.group(1)) <= int(m.group(2)), log[-2000:]
