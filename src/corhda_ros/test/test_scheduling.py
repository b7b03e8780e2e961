"""Unprivileged scheduling help for the 1 kHz processes: the EEVDF time slice every thread asks
for (ros_qos.set_time_slice, apply_scheduling), and the worker process beside a loop
(process.worker_process_pool): lower priority, no SIGINT, gone with its parent. Each case runs
in a child process, so this test process keeps its own scheduling."""

from __future__ import annotations

import os
import platform
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from corhda_ros.ros_qos import _SCHED_ATTR_SYSCALLS

needs_sched_attr = pytest.mark.skipif(
    not sys.platform.startswith("linux") or platform.machine() not in _SCHED_ATTR_SYSCALLS,
    reason="sched_setattr is called by number on Linux x86_64/aarch64/riscv64 only")


def _python(code: str, timeout: float = 120.0, env: dict | None = None) -> str:
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                         timeout=timeout, env=env)
    assert out.returncode == 0, out.stderr
    return out.stdout


@needs_sched_attr
def test_a_time_slice_set_for_every_thread_reads_back():
    out = _python("""
        import threading
        from corhda_ros.ros_qos import apply_scheduling, time_slice_us, _live_tids
        stop = threading.Event()
        t = threading.Thread(target=stop.wait); t.start()
        before = time_slice_us(0)
        print(apply_scheduling(0, (), 200))
        print(before, sorted({time_slice_us(tid) for tid in _live_tids()}))
        stop.set(); t.join()
    """)
    line, values = out.splitlines()
    assert line == "normal scheduling, time slice 200 us"
    before, after = values.split(" ", 1)
    if int(before) == 0:
        pytest.skip("this kernel reports no EEVDF time slice (Linux < 6.12)")
    assert after == "[200]"                              # both threads


@needs_sched_attr
def test_no_slice_asked_leaves_the_kernels_default():
    out = _python("""
        from corhda_ros.ros_qos import apply_scheduling, time_slice_us
        before = time_slice_us(0)
        print(apply_scheduling(0, (), 0), before == time_slice_us(0))
    """)
    assert out.split() == ["normal", "scheduling", "True"]


def test_the_worker_process_runs_lower_ignores_sigint_and_has_imported_its_modules(tmp_path):
    (tmp_path / "worker_probe.py").write_text(textwrap.dedent("""
        import os, signal, sys

        def probe():
            return os.nice(0), signal.getsignal(signal.SIGINT) == signal.SIG_IGN, "json" in sys.modules, os.getppid()
    """))
    out = _python("""
        import os
        from corhda_ros.process import worker_process_pool
        from worker_probe import probe
        pool = worker_process_pool(niceness=3, modules=("json",))
        nice, ignores, imported, parent = pool.submit(probe).result(timeout=60)
        print(nice - os.nice(0), ignores, imported, parent == os.getpid())
        pool.shutdown()
    """, env={**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"})
    assert out.split() == ["3", "True", "True", "True"]


def test_the_worker_process_dies_with_its_parent():
    parent = subprocess.Popen([sys.executable, "-c", textwrap.dedent("""
        import os, sys, time
        from corhda_ros.process import worker_process_pool
        pool = worker_process_pool()
        print(pool.submit(os.getpid).result(timeout=60), flush=True)
        time.sleep(600)
    """)], stdout=subprocess.PIPE, text=True)
    try:
        worker = int(parent.stdout.readline())
        assert os.path.exists(f"/proc/{worker}")
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=30)
    deadline = time.monotonic() + 30.0                  # the kernel's SIGTERM, then its exit
    while os.path.exists(f"/proc/{worker}") and _state(worker) != "Z" and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not os.path.exists(f"/proc/{worker}") or _state(worker) == "Z"


def _state(pid: int) -> str:
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


def test_a_killed_worker_makes_the_next_submit_fail_with_a_runtime_error():
    """What the controller relies on to refuse a plan it cannot prepare (instead of waiting)."""
    from concurrent.futures.process import BrokenProcessPool

    from corhda_ros.process import worker_process_pool

    pool = worker_process_pool()
    try:
        worker = pool.submit(os.getpid).result(timeout=60)
        os.kill(worker, signal.SIGKILL)
        with pytest.raises(BrokenProcessPool):
            pool.submit(os.getpid).result(timeout=60)      # the pool notices the death
        with pytest.raises(RuntimeError):
            pool.submit(os.getpid)
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
