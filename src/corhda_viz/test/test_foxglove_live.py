"""The Foxglove live view (corhda_viz.foxglove_live): ros2msg schemas from the .msg files that rosbags
parses to the same types, the decimation, the layout (the generator's output, reading only topics and
fields the view serves), one-line errors and every signal stopping it. The view of a running demo:
tests/test_foxglove_demo_ros.py (it runs corhda_tools' demo)."""

from __future__ import annotations

import asyncio
import json
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from corhda_bag import bag as cb
from corhda_ros import ros_contract as rc
from corhda_viz import foxglove_live as fl
from corhda_viz.foxglove_layout import PACKAGED, layout, layout_json

# --------------------------------------------------------------------------- schemas, topics, decimation

@pytest.mark.parametrize("view", fl.view_topics(fl.DEFAULT_TOPICS, "/corhda"), ids=lambda v: v.name)
def test_ros2msg_schema_is_the_msg_files_and_parses_to_the_same_type(view):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    name = view.spec.type_name
    schema = fl.ros2msg_schema(name)
    assert schema.startswith(fl._msg_file(name).read_text())            # the installed .msg, comments and all
    headers = re.findall(r"^MSG: (\S+)$", schema, flags=re.M)
    assert len(headers) == len(set(headers)) == schema.count(fl.SEPARATOR)
    types = get_types_from_msg(schema, name)                             # an independent parser
    store, ref = get_typestore(Stores.EMPTY), cb.typestore()
    store.register(types)
    assert {n.replace("/msg/", "/") for n in types} - {name.replace("/msg/", "/")} == set(headers)
    for n in types:
        assert store.fielddefs[n] == ref.fielddefs[n], n
    assert store.hash_rihs01(name) == ref.hash_rihs01(name)


def test_view_topics_resolve_in_the_namespace_and_refuse_bad_names():
    views = {v.name: v for v in fl.view_topics(fl.DEFAULT_TOPICS, "/robot_a")}
    assert set(views) >= {"/tf", "/tf_static", "/robot_a/sim/ground_truth", "/robot_a/robot_description/frame"}
    assert views["/tf_static"].latched and views["/robot_a/robot_description/ee"].latched
    assert views["/robot_a/controller/status"].decimated and not views["/tf"].decimated
    assert not any("drive/" in n for n in views)           # the 1 kHz pair is not viewed by default
    assert fl.view_topics(["drive/state"], "/corhda")[0].decimated
    for bad, why in (("bogus", "not a CORHDA topic"), ("sim/ground truth", "not a ROS topic name"),
                     ("/corhda/nothing", "not a CORHDA topic")):
        with pytest.raises(ValueError, match=why) as exc:
            fl.view_topics([bad], "/corhda")
        assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="listed twice"):
        fl.view_topics(["markers", "/corhda/markers"], "/corhda")


def test_host_and_port_checks(monkeypatch):
    monkeypatch.delenv("CORHDA_ALLOW_SUBNET", raising=False)
    assert fl.check_host("127.0.0.1") == "127.0.0.1" and fl.check_host("::1") == "::1"
    for bad in ("0.0.0.0", "192.168.1.5", "robot-cell"):
        with pytest.raises(ValueError):
            fl.check_host(bad)
    monkeypatch.setenv("CORHDA_ALLOW_SUBNET", "1")
    assert fl.check_host("0.0.0.0") == "0.0.0.0"
    assert fl.check_port(0) == 0 and fl.check_port(8765) == 8765
    for bad in (-1, 65536, True, "8765", 1.5):
        with pytest.raises(ValueError, match="port must be"):
            fl.check_port(bad)


def test_decimator_keeps_the_rate_on_a_jittery_flow():
    rng = np.random.default_rng(1)
    d = fl.Decimator(1 / 50)
    arrivals = np.arange(1000) * 0.01 + rng.uniform(-0.002, 0.002, 1000)      # 100 Hz for 10 s
    kept = [t for t in arrivals if d.accept(float(t))]
    assert 498 <= len(kept) <= 501 and np.min(np.diff(kept)) > 0.005
    d = fl.Decimator(1 / 50)
    assert all(d.accept(t) for t in np.arange(100) / 30.0)                     # slower flows pass whole
    d = fl.Decimator(1 / 50)
    assert sum(d.accept(5.0 + k * 1e-4) for k in range(10)) == 1               # a burst: one
    assert d.accept(6.0) and not d.accept(6.001)                               # a gap restarts the grid
    assert all(fl.Decimator(0.0).accept(t) for t in (1.0, 1.0, 1.0))


# --------------------------------------------------------------------------- the layout

def _layout_paths(lay: dict) -> list[str]:
    paths = []
    for cfg in lay["configById"].values():
        paths += [p["value"] for p in cfg.get("paths", [])]
        if "topicPath" in cfg:
            paths.append(cfg["topicPath"])
    return paths


def _field_exists(type_name: str, chain: list[tuple[str, int | None]]) -> bool:
    """Whether ``field[index].field...`` names a field of ``type_name`` (an index only into an array)."""
    store = cb.typestore()
    current: str | None = type_name
    for field, index in chain:
        if current is None:                         # a primitive has no fields
            return False
        fields = dict(store.fielddefs[current][1])
        if field not in fields:
            return False
        kind, detail = fields[field]
        if index is not None:
            if kind.name not in ("SEQUENCE", "ARRAY") or (kind.name == "ARRAY" and index >= detail[1]):
                return False
            kind, detail = detail[0]
        current = detail if kind.name == "NAME" else None
    return True


def test_layout_file_is_the_generators_and_reads_only_what_the_view_serves():
    assert PACKAGED.read_text() == layout_json(), \
        "regenerate: python -m corhda_viz.foxglove_layout --out src/corhda_viz/foxglove/corhda_layout.json"
    lay = json.loads(PACKAGED.read_text())
    served = {v.name: v.spec.type_name for v in fl.view_topics(fl.DEFAULT_TOPICS, "/corhda")}
    three_d = lay["configById"]["3D!corhda"]
    assert set(three_d["topics"]) <= set(served)
    urdf = {k: v for k, v in three_d["layers"].items() if v["layerId"] == "foxglove.Urdf"}
    assert {v["topic"] for v in urdf.values()} == {rc.FRAME_DESCRIPTION.name, rc.EE_DESCRIPTION.name}
    assert all(v["sourceType"] == "topic" and v["framePrefix"] == "" for v in urdf.values())
    paths = _layout_paths(lay)
    assert len(paths) > 30
    for path in paths:
        topic, _, rest = path.partition(".")
        assert topic in served, path
        chain = [(m.group(1), int(m.group(2)) if m.group(2) else None)
                 for m in re.finditer(r"([a-z_]+)(?:\[(\d+)\])?", rest)]
        assert chain and _field_exists(served[topic], chain), path
        assert all(i is None or i < 8 for _, i in chain), path               # row 0 of a batched message
    # every panel of the mosaic is configured and every configured panel is in it
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(lay["layout"])) == sorted(lay["configById"])
    other = layout("robot_a")
    assert all(p.startswith("/robot_a/") for p in _layout_paths(other))
    assert {v["framePrefix"] for v in other["configById"]["3D!corhda"]["layers"].values()
            if v["layerId"] == "foxglove.Urdf"} == {"robot_a/"}


# --------------------------------------------------------------------------- the node as a process

def _start_node(domain: int, *ros_args: str) -> subprocess.Popen:
    from corhda_launch.launch_env import ros_env
    from corhda_ros.process import die_with_parent

    return subprocess.Popen([sys.executable, "-m", "corhda_viz.foxglove_live", "--ros-args", *ros_args],
                            env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=die_with_parent)


def _serving_port(proc: subprocess.Popen, timeout_s: float = 60.0) -> int:
    lines: queue.SimpleQueue = queue.SimpleQueue()
    threading.Thread(target=lambda: [lines.put(ln) for ln in proc.stdout], daemon=True).start()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            m = re.search(r"serving ws://127\.0\.0\.1:(\d+)", lines.get(timeout=0.5))
        except queue.Empty:
            assert proc.poll() is None, proc.stderr.read()
            continue
        if m:
            return int(m.group(1))
    raise AssertionError("the live view printed no URL")


@pytest.mark.ros
@pytest.mark.parametrize("args, why", [
    (["-p", "port:=70000"], "Parameter port out of range"),
    (["-p", "topics:=[bogus]"], "topic 'bogus': not a CORHDA topic"),
    (["-p", "host:=0.0.0.0"], "binds a loopback address"),
    (["-p", "rate_hz:=-5.0"], "rate_hz out of range"),
    (None, "Address already in use"),
])
def test_bad_input_is_one_line_and_exit_code_2(ros_domain, args, why):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        proc = _start_node(ros_domain, *(args or ["-p", f"port:={busy.getsockname()[1]}"]))
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and why in err and err.count("\n") == 1, err


def _ws_answers(port: int) -> bool:
    import websockets

    async def hello() -> str:
        async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[fl.SUBPROTOCOL]) as ws:
            return json.loads(await asyncio.wait_for(ws.recv(), 10))["op"]

    try:
        return asyncio.run(hello()) == "serverInfo"
    except OSError:
        return False


@pytest.mark.ros
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
def test_every_signal_stops_the_server(ros_domain, sig):
    proc = _start_node(ros_domain, "-p", "port:=0")
    try:
        port = _serving_port(proc)
        assert _ws_answers(port)
        proc.send_signal(sig)
        proc.wait(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, proc.stderr.read()
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", port)) != 0          # nothing listens there any more
