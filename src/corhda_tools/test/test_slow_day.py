"""The slow-day stand-in never leaves a hog running: not after its block, not after a signal to the
tool. Only correctness is checked here (what runs, what is stopped); the slowdown is the bench's."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time

import pytest

from corhda_tools.slow_day import SlowDay, busy_ms_for_slowdown, cpu_reference


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _hogs_of(parent: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{d}/cmdline", "rb") as f:
                cmd = f.read()
        except OSError:
            continue
        if ppid == parent and b"_hog_main" in cmd:
            out.append(int(d))
    return out


def _wait_gone(pids: list[int], timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if not any(_alive(p) for p in pids):
            return True
        time.sleep(0.05)
    return not any(_alive(p) for p in pids)


def test_the_hogs_run_in_the_block_one_per_cpu_and_are_gone_after_it():
    with SlowDay(0.1, 2.0, priority=0) as day:           # 5 % busy, normal scheduling: harmless
        pids = [p.pid for p in day.procs]
        assert len(pids) == len(os.sched_getaffinity(0)) and all(_alive(p) for p in pids)
    assert not any(_alive(p) for p in pids) and day.procs == []


def test_an_exception_in_the_block_stops_the_hogs():
    with pytest.raises(RuntimeError), SlowDay(0.1, 2.0, priority=0) as day:
        pids = [p.pid for p in day.procs]
        raise RuntimeError("boom")
    assert not any(_alive(p) for p in pids)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_a_signal_to_the_tool_stops_its_command_and_every_hog(sig):
    tool = subprocess.Popen([sys.executable, "-m", "corhda_tools.slow_day", "--busy-ms", "0.1", "--priority", "0",
                             "--", sys.executable, "-c", "import time; time.sleep(60)"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30.0
        hogs: list[int] = []
        while time.monotonic() < deadline and len(hogs) < len(os.sched_getaffinity(0)):
            hogs = _hogs_of(tool.pid)
            time.sleep(0.05)
        assert hogs, "the tool started no hog"
        tool.send_signal(sig)
        out, err = tool.communicate(timeout=40.0)
        assert tool.returncode in (130, 143), (tool.returncode, out, err)
        assert "hogs stopped" in err
        assert _wait_gone(hogs)
    finally:
        if tool.poll() is None:
            tool.kill()
            tool.wait()


def test_a_killed_tool_takes_its_hogs_with_it():
    tool = subprocess.Popen([sys.executable, "-m", "corhda_tools.slow_day", "--busy-ms", "0.1", "--priority", "0"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30.0
        hogs: list[int] = []
        while time.monotonic() < deadline and not hogs:
            hogs = _hogs_of(tool.pid)
            time.sleep(0.05)
        assert hogs
        tool.kill()
        tool.wait()
        assert _wait_gone(hogs)                          # PR_SET_PDEATHSIG, and the parent check
    finally:
        if tool.poll() is None:
            tool.kill()
            tool.wait()


def test_the_busy_time_model_and_the_reference_are_well_formed():
    assert busy_ms_for_slowdown(1.0, 2.0) == 0.0
    assert busy_ms_for_slowdown(2.0, 2.0) == pytest.approx(1.0)
    assert busy_ms_for_slowdown(100.0, 2.0) == pytest.approx(1.8)      # never the whole period
    with pytest.raises(ValueError):
        SlowDay(2.0, 2.0)
    ref = cpu_reference(samples=3, units=2)
    assert all(math.isfinite(v) and v > 0.0 for v in (ref.us, ref.median_us, ref.py_us, ref.np_us))
    assert ref.us <= ref.median_us and "reference" in ref.line()


def test_docs_realtime_names_the_hogs_settings_the_code_uses():
    from pathlib import Path

    from corhda_tools.slow_day import DEFAULT_PERIOD_MS, HOG_PRIORITY

    root = Path(__file__).resolve().parents[3]
    text = " ".join((root / "docs" / "realtime.md").read_text().split())
    assert f"busy X ms of every {DEFAULT_PERIOD_MS:g} ms (SCHED_FIFO {HOG_PRIORITY} where the OS allows it" in text
