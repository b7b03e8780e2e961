"""foxglove_snapshot: the window logic and the drawing on synthetic rows, one-line errors, and the tool
against a running `corhda demo --foxglove 0` (lockstep, 2 picks): the PNG is written, every row it
drew is the bag's row of the same time (decoded independently, with rosbags from the server's schema
there and the workspace's types here), the window starts before the first executing row, and a
signal to the tool stops the demo it started."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from corhda_ros import ros_contract as rc
from corhda_tools import foxglove_snapshot as fs

ROOT = Path(__file__).resolve().parents[3]
M = 8


def _stamp(t: float) -> SimpleNamespace:
    sec = int(np.floor(t))
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=int(round((t - sec) * 1e9)))))


def _gt(t: float, n: int, first_tick: int) -> SimpleNamespace:
    msg = _stamp(t)
    k = first_tick + np.arange(n)
    msg.__dict__.update(first_tick=first_tick, num_ticks=n, num_cables=M,
                        pose=np.repeat(k[:, None] * 1e-4, 6, axis=1).ravel(), twist=np.zeros(6 * n),
                        true_tension_n=(50.0 + np.add.outer(k * 0.01, np.arange(M))).ravel())
    return msg


def _cs(t: float, n: int, first_tick: int, state: int) -> SimpleNamespace:
    msg = _stamp(t)
    k = first_tick + np.arange(n)
    msg.__dict__.update(controller="hce", first_tick=first_tick, num_ticks=n, lookahead_ticks=2, num_cables=M,
                        state=state, active_plan_id=1, queued_plans=0, reference_pose=np.full(6, 0.1),
                        faults=[], row_state=np.full(n, state, np.uint8), plan_id=np.ones(n, np.uint64),
                        plan_sample=np.arange(n, dtype=np.uint32), integral_gain=np.zeros(n),
                        mode=np.tile(np.arange(M) % 3, n).astype(np.uint8), blend_h=np.zeros(n * M),
                        fe_set_counts=np.add.outer(k * 1.0, np.arange(M)).ravel(),
                        fe_actual_counts=np.add.outer(k, np.arange(M)).ravel().astype(np.int32),
                        desired_tension_n=np.zeros(n * M), estimated_tension_n=np.zeros(n * M),
                        delta_theta_counts=np.zeros(n * M))
    return msg


CONSTANTS = {"STATE_DISABLED": 0, "STATE_TENSIONING": 1, "STATE_HOLD": 2, "STATE_EXECUTING": 3,
             "STATE_STOPPING": 4, "STATE_FAULT": 5, "MODE_POSITION": 0}


def _feed(coll: fs.Collector, t_exec: float, t_end: float, drop: set[int] = frozenset()) -> None:
    """10-row batches every 10 ms from t=10 s: HOLD before ``t_exec``, EXECUTING after; ``drop``: batch indices
    the server dropped."""
    for i, t in enumerate(np.arange(10.0, t_end, 0.01)):
        if i in drop:
            continue
        tick = 10_000 + 10 * i
        coll.on_message("cs", _cs(float(t), 10, tick, 3 if t >= t_exec - 1e-9 else 2), CONSTANTS)
        coll.on_message("gt", _gt(float(t), 10, tick), CONSTANTS)
        if coll.full():
            return


def test_window_starts_lead_before_the_first_executing_row_and_fills():
    snap = fs.Snapshot(url="ws://x", namespace="corhda")
    coll = fs.Collector(snap, window_s=0.5, start="executing", lead_s=0.1)
    _feed(coll, t_exec=13.0, t_end=20.0)
    assert coll.full() and snap.start_s == pytest.approx(12.9)
    a = snap.arrays()
    assert len(a["gt_t"]) == len(a["cs_t"]) == 500                       # every 1 ms row of the window
    assert a["gt_t"][0] == pytest.approx(12.9) and a["gt_t"][-1] == pytest.approx(13.399)
    assert np.all(a["cs_state"][:100] == 2) and np.all(a["cs_state"][100:] == 3)
    assert len(snap.gt_t) < 200               # of 340 batches: those long before the start were dropped
    # a row's values stay with its time: tension of cable 3 at tick k is 50 + 0.01 k + 2
    k = np.rint(a["gt_t"] * 1000).astype(int)
    assert np.allclose(a["gt_tension"][:, 2], 50 + 0.01 * k + 2)
    assert snap.state_names[3] == "executing" and len(a["ref_t"]) == 50


def test_start_now_and_a_never_executing_run():
    snap = fs.Snapshot(url="ws://x", namespace="corhda")
    coll = fs.Collector(snap, window_s=0.2, start="now", lead_s=0.0)
    _feed(coll, t_exec=99.0, t_end=11.0)
    assert coll.full() and snap.start_s == pytest.approx(10.0)
    snap = fs.Snapshot(url="ws://x", namespace="corhda")
    coll = fs.Collector(snap, window_s=0.2, start="executing", lead_s=0.0)
    _feed(coll, t_exec=99.0, t_end=14.0)
    assert not coll.full() and snap.start_s is None and len(snap.cs_t) < 130


def test_render_draws_the_rows_and_breaks_lines_where_messages_were_dropped(tmp_path):
    snap = fs.Snapshot(url="ws://x", namespace="corhda")
    coll = fs.Collector(snap, window_s=0.5, start="executing", lead_s=0.1)
    _feed(coll, t_exec=13.0, t_end=20.0, drop={305, 306})           # 20 ms missing at t = 13.05 s
    a = snap.arrays()
    assert len(a["gt_t"]) == 480
    fig = fs.render(snap, tmp_path / "live.png")
    tensions, fe, modes, state, ee = fig.axes
    for i, line in enumerate(tensions.lines):
        y = line.get_ydata()
        assert np.isnan(y).sum() == 1 and np.array_equal(y[~np.isnan(y)], a["gt_tension"][:, i])
    assert len(fe.lines) == 2 * M and np.array_equal(np.asarray(fe.lines[1].get_ydata())[:150], a["cs_fe_act"][:150, 0])
    assert fe.lines[0].get_linestyle() == "--" and fe.lines[1].get_linestyle() == "-"
    (img,) = modes.get_images()
    raster = img.get_array()
    assert raster.shape == (M, 500) and raster.mask[:, 150:170].all() and not raster.mask[:, :150].any()
    assert np.array_equal(raster[:, 0], np.arange(M) % 3)
    assert [t.get_text() for t in state.get_yticklabels()] == ["disabled", "tensioning", "hold", "executing",
                                                               "stopping", "fault"]
    assert len(ee.lines) == 6 and "480/500" in fig._suptitle.get_text()
    import matplotlib.image

    assert matplotlib.image.imread(tmp_path / "live.png").shape[:2] == (1040, 880)


def test_channels_must_be_cdr_with_a_ros2msg_schema():
    from corhda_viz.foxglove_live import ros2msg_schema

    dec = fs.ChannelDecoder({"topic": "/corhda/controller/status", "encoding": "cdr", "schemaEncoding": "ros2msg",
                             "schemaName": fs.STATUS_TYPE, "schema": ros2msg_schema(fs.STATUS_TYPE)})
    assert dec.constants["STATE_EXECUTING"] == 3
    with pytest.raises(fs.SnapshotError, match="expected cdr/ros2msg"):
        fs.ChannelDecoder({"topic": "/t", "encoding": "json", "schemaEncoding": "jsonschema"})


@pytest.mark.parametrize("argv, code, why", [
    (["--window", "0"], 2, "--window 0: expected 0.01..60 s"),
    (["--lead", "5"], 2, "--lead 5: expected 0..--window"),
    (["--url", "ws://127.0.0.1:1", "--", "--picks", "1"], 2, "give --url or the arguments, not both"),
    (["--url", "http://x"], 2, "expected ws://HOST:PORT"),
    (None, 1, "cannot connect"),
])
def test_bad_input_is_one_line(tmp_path, capsys, argv, code, why):
    if argv is None:
        with socket.socket() as s:            # a port nothing listens on
            s.bind(("127.0.0.1", 0))
            argv = ["--url", f"ws://127.0.0.1:{s.getsockname()[1]}", "--timeout", "20"]
    assert fs.main(["--out", str(tmp_path / "x.png"), *argv]) == code
    err = capsys.readouterr().err
    assert why in err and err.count("\n") == 1, err
    assert not (tmp_path / "x.png").exists()


# --------------------------------------------------------------------------- against a running demo

def _domain_range() -> tuple[int, int]:
    """ROS domains for the demos here: CORHDA_TEST_DOMAINS=LOW-HIGH, else conftest's 1-100."""
    low, _, high = os.environ.get("CORHDA_TEST_DOMAINS", "1-100").partition("-")
    return int(low), int(high)


def _tool(tmp: Path, domain: int, *args: str) -> subprocess.Popen:
    from corhda_launch.launch_env import ros_env
    from corhda_ros.process import die_with_parent

    env = {**ros_env(domain), "CORHDA_ROOT": str(tmp)}
    return subprocess.Popen([sys.executable, "-m", "corhda_tools.foxglove_snapshot", *args, "--", "--picks", "2",
                             "--domain", str(domain), "--out", str(tmp / "bag"), "--no-report", "--timeout", "400"],
                            env=env, cwd=tmp, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=die_with_parent)


def _bag_snapshot(bag: Path, start_s: float, window_s: float) -> dict[str, np.ndarray]:
    from corhda_bag import bag as cb

    snap = fs.Snapshot(url="bag", namespace="corhda", start_s=start_s, window_s=window_s)
    for topic, _ts, msg in cb.read_messages(bag, [rc.GROUND_TRUTH.name, rc.CONTROLLER_STATUS.name]):
        (snap.add_ground_truth if topic == rc.GROUND_TRUTH.name else snap.add_status)(msg)
    return snap.arrays()


@pytest.mark.ros
@pytest.mark.slow
def test_the_snapshot_of_a_live_demo_is_the_bags_rows(tmp_path):
    from corhda_launch.launch_env import reserved_domain_id

    with reserved_domain_id(*_domain_range()) as dom:
        proc = _tool(tmp_path, dom, "--out", str(tmp_path / "live.png"), "--data", str(tmp_path / "live.npz"),
                     "--window", "1.0", "--lead", "0.2", "--timeout", "300")
        try:
            out, _ = proc.communicate(timeout=600)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert proc.returncode == 0, out
    assert re.search(r"demo serving ws://127\.0\.0\.1:\d+", out), out
    assert re.search(r"demo stopped \(exit \d+; \[demo\] bag: ", out), out           # stopped, its bag closed
    import matplotlib.image

    assert matplotlib.image.imread(tmp_path / "live.png").shape[:2] == (1040, 880)
    live = dict(np.load(tmp_path / "live.npz"))
    start, window = float(live["start_s"]), float(live["window_s"])
    bag = _bag_snapshot(tmp_path / "bag", start, window)
    assert window == 1.0 and len(bag["gt_t"]) == 1000 and len(bag["cs_t"]) >= 990    # the bag has the window
    for prefix, keys in (("gt", ("pose", "tension")), ("cs", ("state", "mode", "fe_set", "fe_act")),
                         ("ref", ("pose",))):
        t_live, t_bag = live[f"{prefix}_t"], bag[f"{prefix}_t"]
        assert len(t_live) >= 0.25 * len(t_bag), prefix          # decimated to 50 messages per wall second
        idx = np.searchsorted(t_bag, t_live)
        assert np.array_equal(t_bag[idx], t_live), prefix      # every drawn row is a row of the bag ...
        for k in keys:
            assert np.array_equal(bag[f"{prefix}_{k}"][idx], live[f"{prefix}_{k}"]), (prefix, k)    # ... equal
    # the window opens lead before the first executing row the tool received (the bag's first one, or a
    # message later where the view dropped it)
    executing = live["cs_t"][live["cs_state"] == 3]
    assert executing.size and executing[0] == pytest.approx(start + 0.2, abs=0.0005)
    first_in_bag = bag["cs_t"][bag["cs_state"] == 3][0]
    assert start + 0.2 - 0.05 < first_in_bag <= executing[0]


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM])
def test_a_signal_stops_the_demo_the_tool_started(tmp_path, sig):
    import psutil

    from corhda_launch.launch_env import reserved_domain_id

    with reserved_domain_id(*_domain_range()) as dom:
        proc = _tool(tmp_path, dom, "--out", str(tmp_path / "live.png"), "--window", "60", "--timeout", "600")
        lines: list[str] = []
        threading.Thread(target=lambda: [lines.append(ln) for ln in proc.stdout], daemon=True).start()
        try:
            deadline = time.monotonic() + 300
            while not any("demo serving" in ln for ln in lines):
                assert proc.poll() is None and time.monotonic() < deadline, "".join(lines)
                time.sleep(0.1)
            family = psutil.Process(proc.pid).children(recursive=True)
            assert any("demo" in " ".join(p.cmdline()) for p in family)
            proc.send_signal(sig)
            proc.wait(timeout=300)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert proc.returncode == 128 + sig, "".join(lines)
    assert re.search(r"demo stopped \(exit \d+; \[demo\] bag: ", "".join(lines)), lines    # its bag closed
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    _gone, alive = psutil.wait_procs(family, timeout=30)
    assert not alive, [p.cmdline() for p in alive]
    assert not (tmp_path / "live.png").exists()
