"""The slow day, reproducible: a CPU-speed reference and co-scheduled load calibrated by it.

These machines vary 2-3x in speed from day to day. So that anyone can check the realtime
targets of a slow day on any day, this module

- measures a **CPU-speed reference** (:func:`cpu_reference`): a fixed pure-Python + small-array
  numpy workload, timed in the calling process (what a 1 kHz tick of this stack is made of).
  Benches print it beside their numbers (us per tick / reference us), so days compare;
- runs a **slow-day stand-in**: one duty-cycle hog per CPU, pinned, that takes ``busy_ms`` of
  every ``period_ms`` (SCHED_FIFO above the graph's loops where the OS allows it, so it slows
  every process alike, the 1 kHz pair included; else nice 0, which slows them less and less
  evenly), chosen so that the lockstep demo's real-time factor is <= the slow day's 0.6
  (``--target-rtf``), or so that the reference slows by a factor (``--slowdown``), or given
  (``--busy-ms``).

The hogs are stopped by the tool on every way out: normal exit, an exception, SIGINT, SIGTERM,
SIGHUP; a killed tool takes them with it (PR_SET_PDEATHSIG, and each hog also checks its
parent every period). Usage (docs/realtime.md, "A slow day on any day"):

    python -m corhda_tools.slow_day --target-rtf 0.6                  # calibrate, print --busy-ms
    python -m corhda_tools.slow_day --busy-ms 0.8 -- corhda demo --picks 10 --mode realtime
    python -m corhda_tools.slow_day --busy-ms 0.8                     # load until Ctrl-C
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from corhda_ros.process import die_with_parent

#: the hogs' SCHED_FIFO priority: above the graph's loops (ros_qos.DEFAULT_REALTIME_PRIORITY 50)
HOG_PRIORITY = 70
DEFAULT_PERIOD_MS = 2.0


# -- the CPU-speed reference -----------------------------------------------------------------
@dataclass(frozen=True)
class CpuReference:
    """One unit of the reference workload [us]: ``us`` is the fastest sample in wall time (the speed
    this process gets now), ``median_us`` the median (contention shows there); ``py_us``/``np_us``
    the pure-Python and the numpy part of the fastest sample; ``cpu_us`` the fastest sample in
    this thread's CPU time. A slower CPU raises both ``us`` and ``cpu_us``; CPU time taken away by
    other processes (a higher-priority hog, preemption) raises ``us`` only. Compare a process's
    CPU time per tick with ``cpu_us``, wall times with ``us``."""

    us: float
    median_us: float
    py_us: float
    np_us: float
    samples: int
    cpu_us: float

    def line(self) -> str:
        return (f"CPU-speed reference: {self.us:.1f} us per unit (Python {self.py_us:.1f} + numpy {self.np_us:.1f}; "
                f"median {self.median_us:.1f} over {self.samples} samples), CPU time {self.cpu_us:.1f} us")


def _py_unit() -> float:
    # interpreter work as a tick does it: int/float arithmetic, a dict, a list, calls
    acc = 0
    d: dict[int, int] = {}
    for i in range(1200):
        acc += (i * i) % 7
        d[i & 31] = acc
    x = 0.0
    for v in d.values():
        x += v * 0.5
    return x + sum([acc, len(d)])


def _np_unit(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> float:
    # small-array numpy calls (3 x 8, 8): per-call overhead, as in the per-tick code
    s = 0.0
    for _ in range(12):
        np.matmul(a, b, out=out)
        np.sqrt(np.abs(out, out=out), out=out)
        s += float(out.sum()) + float(np.max(out[0]))
        np.clip(out, 0.0, 10.0, out=out)
    return s


def cpu_reference(samples: int = 15, units: int = 60) -> CpuReference:
    """Time the fixed workload ``samples`` times (``units`` units each, ~10 ms per sample on
    this machine kind, so a duty-cycle hog of a few ms period is averaged within one sample)."""
    rng = np.random.default_rng(0)
    a, b, out = rng.random((3, 3)), rng.random((3, 8)), np.empty((3, 8))
    _py_unit()
    _np_unit(a, b, out)
    py, nm, tot, cpu = [], [], [], []
    for _ in range(samples):
        c0 = time.thread_time_ns()
        t0 = time.perf_counter_ns()
        for _ in range(units):
            _py_unit()
        t1 = time.perf_counter_ns()
        for _ in range(units):
            _np_unit(a, b, out)
        t2 = time.perf_counter_ns()
        cpu.append((time.thread_time_ns() - c0) / units / 1e3)
        py.append((t1 - t0) / units / 1e3)
        nm.append((t2 - t1) / units / 1e3)
        tot.append((t2 - t0) / units / 1e3)
    best = int(np.argmin(tot))
    return CpuReference(us=tot[best], median_us=float(np.median(tot)), py_us=py[best], np_us=nm[best],
                        samples=samples, cpu_us=float(min(cpu)))


# -- the hogs --------------------------------------------------------------------------------
def _fifo_allowed(priority: int) -> bool:
    import resource

    if not hasattr(os, "sched_setscheduler"):
        return False
    if os.geteuid() == 0:
        return True
    soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
    return soft == resource.RLIM_INFINITY or soft >= priority


def _hog_main(cpu: int, busy_ms: float, period_ms: float, priority: int, parent: int) -> None:
    """One hog: pinned to ``cpu``, spins ``busy_ms`` of every ``period_ms`` on an absolute
    schedule (behind it, it skips rather than catching up); exits when its parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.sched_setaffinity(0, {cpu})
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except OSError as exc:
            print(f"[slow_day] hog on CPU {cpu}: SCHED_FIFO refused ({exc}); nice 0", file=sys.stderr, flush=True)
    busy, period = busy_ms * 1e-3, period_ms * 1e-3
    nxt = time.monotonic()
    while os.getppid() == parent:
        end = nxt + busy
        while time.monotonic() < end:
            pass
        nxt += period
        now = time.monotonic()
        if nxt < now:
            nxt = now
        time.sleep(nxt - now)


class SlowDay:
    """One duty-cycle hog per CPU (``cpus``, default every CPU this process may use) for the
    with-block. ``priority``: SCHED_FIFO priority of the hogs (None: HOG_PRIORITY where the OS
    allows it, else 0 = nice 0). Stopped on leaving the block, whatever the way out."""

    def __init__(self, busy_ms: float, period_ms: float = DEFAULT_PERIOD_MS, priority: int | None = None,
                 cpus: list[int] | None = None) -> None:
        if not (0.0 <= busy_ms < period_ms) or not math.isfinite(period_ms):
            raise ValueError(f"busy_ms must be in [0, period_ms = {period_ms}), got {busy_ms}")
        self.busy_ms, self.period_ms = float(busy_ms), float(period_ms)
        self.priority = (HOG_PRIORITY if _fifo_allowed(HOG_PRIORITY) else 0) if priority is None else int(priority)
        self.cpus = sorted(os.sched_getaffinity(0)) if cpus is None else list(cpus)
        self.procs: list[subprocess.Popen] = []

    def describe(self) -> str:
        pol = f"SCHED_FIFO {self.priority}" if self.priority else "nice 0 (no SCHED_FIFO: uneven)"
        return (f"slow day: a hog on each of CPUs {self.cpus} busy {self.busy_ms:.2f} ms of every "
                f"{self.period_ms:.2f} ms ({pol})")

    def start(self) -> None:
        if self.procs or self.busy_ms <= 0.0:
            return
        try:
            for cpu in self.cpus:
                code = (f"from corhda_tools.slow_day import _hog_main; _hog_main({cpu}, {self.busy_ms!r}, "
                        f"{self.period_ms!r}, {self.priority}, {os.getpid()})")
                self.procs.append(subprocess.Popen([sys.executable, "-c", code], preexec_fn=die_with_parent,
                                                   start_new_session=True))
        except BaseException:
            self.stop()                  # a signal while starting them: none is left behind
            raise

    def stop(self) -> None:
        # a second signal must not interrupt the stop half-way: held until the hogs are gone
        held = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
        old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
        try:
            for p in self.procs:
                if p.poll() is None:
                    p.kill()
            for p in self.procs:
                p.wait()
            self.procs = []
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)

    def __enter__(self) -> SlowDay:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def busy_ms_for_slowdown(slowdown: float, period_ms: float) -> float:
    """The hog's busy time for a slowdown of a process that shares a CPU with a higher-priority hog:
    it gets (P - X) / P of the CPU, so X = P (1 - 1 / slowdown)."""
    return max(0.0, min(0.9 * period_ms, period_ms * (1.0 - 1.0 / max(slowdown, 1.0))))


class _Stop(Exception):
    pass


def _raise_stop(signum: int, _frame: object) -> None:
    raise _Stop(signal.Signals(signum).name)


# -- calibration -----------------------------------------------------------------------------
def lockstep_rtf(picks: int) -> float:
    """Real-time factor of a short lockstep demo (the whole graph, no report), run in this process
    (its nodes die with it; its own signal handling ends it cleanly)."""
    from corhda_launch.scenario import load_scenario
    from corhda_tools.demo import configure, default_scenario_path, run_demo

    sc = configure(load_scenario(default_scenario_path()), picks=picks, mode="lockstep")
    with tempfile.TemporaryDirectory(prefix="slow_day_") as tmp:
        res = run_demo(sc, Path(tmp) / "bag", timeout_s=60.0 + 4.0 * picks, report=False, progress=False)
    if res.interrupted:
        raise _Stop(res.interrupted)
    if res.done < picks:
        print(f"[slow_day] warning: lockstep demo did {res.done}/{picks} picks", file=sys.stderr, flush=True)
    return res.real_time_factor


def calibrate(target_rtf: float, period_ms: float, priority: int | None, picks: int, tries: int) -> float:
    """Search the busy time for which the lockstep demo's RTF is <= target (and not far below);
    prints every step with the CPU-speed reference under that load. Returns busy_ms."""
    load = os.getloadavg()
    if load[0] > 1.0:
        print(f"[slow_day] warning: load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}: other processes run, "
              "and their load counts as part of the slow day calibrated here", flush=True)
    ref0 = cpu_reference()
    print(f"[slow_day] without hogs: {ref0.line()}", flush=True)
    rtf0 = lockstep_rtf(picks)
    print(f"[slow_day] without hogs: lockstep demo RTF {rtf0:.2f} ({picks} picks)", flush=True)
    if rtf0 <= target_rtf:
        print(f"[slow_day] today is a slow day already (RTF {rtf0:.2f} <= {target_rtf}): no load needed", flush=True)
        return 0.0
    slowdown = rtf0 / target_rtf * 1.05
    best = None
    for i in range(tries):
        busy = busy_ms_for_slowdown(slowdown, period_ms)
        with SlowDay(busy, period_ms, priority) as day:
            ref = cpu_reference()
            rtf = lockstep_rtf(picks)
        print(f"[slow_day] try {i + 1}: {day.describe()}: reference {ref.us:.1f} us ({ref.us / ref0.us:.2f}x), "
              f"lockstep RTF {rtf:.2f}", flush=True)
        if rtf <= target_rtf and (best is None or busy < best[0]):
            best = (busy, ref.us / ref0.us, rtf)
        if target_rtf - 0.08 <= rtf <= target_rtf:
            break
        slowdown *= max(0.8, min(1.5, rtf / (target_rtf - 0.03)))
    if best is None:
        print(f"[slow_day] no try reached RTF <= {target_rtf}; use a larger --busy-ms", flush=True)
        return busy_ms_for_slowdown(slowdown, period_ms)
    print(f"[slow_day] chosen: --busy-ms {best[0]:.2f} --period-ms {period_ms:g} (reference {best[1]:.2f}x, "
          f"lockstep RTF {best[2]:.2f})", flush=True)
    return best[0]


def busy_ms_for_reference(slowdown: float, period_ms: float, priority: int | None) -> float:
    """The busy time for which the CPU-speed reference is ``slowdown`` times its idle value (quick:
    no demo; a start from the FIFO model, then two corrections)."""
    ref0 = cpu_reference()
    busy = busy_ms_for_slowdown(slowdown, period_ms)
    for _ in range(3):
        with SlowDay(busy, period_ms, priority):
            ratio = cpu_reference().us / ref0.us
        print(f"[slow_day] busy {busy:.2f} ms of {period_ms:g}: reference {ratio:.2f}x without hogs", flush=True)
        if abs(ratio - slowdown) < 0.05 * slowdown:
            break
        busy = busy_ms_for_slowdown(slowdown * slowdown / max(ratio, 1.0), period_ms) if ratio > 1.0 \
            else min(0.9 * period_ms, busy * 1.5 + 0.1)
    return busy


def _run_child(cmd: list[str]) -> int:
    """Run ``cmd`` (in this process group: a terminal's Ctrl-C reaches it as usual); a SIGTERM or
    SIGHUP to the tool is passed on, and the child gets 30 s to stop before it is killed."""
    proc = subprocess.Popen(cmd, preexec_fn=die_with_parent)
    try:
        return proc.wait()
    except _Stop as stop:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT if str(stop) == "SIGINT" else signal.SIGTERM)
            try:
                proc.wait(timeout=30.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        raise


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    cmd: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, cmd = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(prog="python -m corhda_tools.slow_day", description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--busy-ms", type=float, help="each hog's busy time per period [ms]")
    g.add_argument("--slowdown", type=float, help="choose busy-ms so the CPU-speed reference is this much slower")
    g.add_argument("--target-rtf", type=float, help="choose busy-ms so the lockstep demo's RTF is <= this "
                   "(default 0.6, the slow day of 2026-12-24, when neither --busy-ms nor --slowdown is given)")
    ap.add_argument("--period-ms", type=float, default=DEFAULT_PERIOD_MS, help="the hogs' period [ms] (default 2)")
    ap.add_argument("--priority", type=int, default=None,
                    help=f"the hogs' SCHED_FIFO priority (default {HOG_PRIORITY} where allowed; 0: nice 0)")
    ap.add_argument("--picks", type=int, default=5, help="picks per calibration demo (default 5)")
    ap.add_argument("--tries", type=int, default=4, help="calibration demos under load at most (default 4)")
    ap.add_argument("--reference", action="store_true", help="print the CPU-speed reference (idle and loaded) and exit")
    a = ap.parse_args(argv)
    for sg in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sg, _raise_stop)
    try:
        busy = a.busy_ms
        if busy is None and a.slowdown is not None:
            busy = busy_ms_for_reference(a.slowdown, a.period_ms, a.priority)
        elif busy is None:
            busy = calibrate(a.target_rtf or 0.6, a.period_ms, a.priority, a.picks, a.tries)
            if not cmd and not a.reference:
                return 0                     # calibration only: the chosen --busy-ms is printed
        day = SlowDay(busy, a.period_ms, a.priority)
        print(f"[slow_day] {day.describe()}", flush=True)
        if a.reference:
            idle = cpu_reference()
            with day:
                loaded = cpu_reference()
            print(f"[slow_day] without hogs: {idle.line()}\n[slow_day] with hogs:    {loaded.line()}\n"
                  f"[slow_day] with / without: {loaded.us / idle.us:.2f}x", flush=True)
            return 0
        with day:
            if cmd:
                return _run_child(cmd)
            while True:
                time.sleep(3600.0)
    except _Stop as stop:
        print(f"[slow_day] {stop}: hogs stopped", file=sys.stderr, flush=True)
        return 130 if str(stop) == "SIGINT" else 143


if __name__ == "__main__":
    sys.exit(main())
