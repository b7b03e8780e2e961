"""Per-tick budget of the 1 kHz loop processes, measured in the running realtime graph.

Runs `corhda demo --mode realtime` (the demo's own harness: corhda_tools.demo.configure/run_demo,
SCHED_FIFO where the OS allows it, as the demo does) and prints per loop process the CPU time per
drive tick against the 1 ms period:

  hw_sim             /proc/<pid>/stat utime+stime over the running window / the ticks in it, the
                     loop thread's share (/proc/<pid>/task/<pid>), and the per-tick p50/p99/max of
                     the loop thread's CPU and of the cycle's busy wall time (its diagnostics)
  hybrid_controller  /proc only (its diagnostics publish no per-tick cost), per hw_sim tick;
                     its plan-preparation worker process beside it
  bridge stand-in    corhda_drive.setpoint_queue.SetpointQueue behind a DDS node, no physics: it
                     subscribes the graph's real drive commands and paths, runs its own 1 ms cycle
                     (take the arrived commands, apply the one of the tick, publish a DriveState on
                     drive_standin/state, read by this process) and reports the same diagnostics as
                     hw_sim. It runs beside the graph, normally scheduled (a FIFO stand-in starved
                     the recorder and so held hw_sim's publish); --no-bridge leaves it out

with the machine state at start (load average, CPU busy, the other processes' CPU share) and a
CPU-speed reference (corhda_tools.slow_day.cpu_reference, a fixed Python + numpy workload) timed
in this process before and after the run: `us / ref` compares days. The issue's targets are
printed beside (<= 250 us per tick incl. DDS, p99 <= 50 % of the period); nothing is asserted.
A slow day on any day: `python -m corhda_tools.slow_day --busy-ms X -- python bench/bench_tick_budget.py`.

Usage: python bench/bench_tick_budget.py [--picks 10] [--fifo P] [--mode realtime|lockstep] [--no-bridge]
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

PERIOD_US = 1000.0
TARGET_CPU_US = 250.0            # issue 22: <= 25 % of a core per loop process, DDS included
TARGET_P99_US = 0.5 * PERIOD_US  # p99 <= 50 % of the period
STANDIN_TOPIC = "drive_standin/state"
_CLK = os.sysconf("SC_CLK_TCK")


# -- /proc --------------------------------------------------------------------------------------
def _stat_fields(path: str) -> list[str] | None:
    try:
        with open(path) as f:
            s = f.read()
    except OSError:
        return None
    return s[s.rindex(")") + 2:].split()        # from field 3 (state) on; comm may hold spaces


def cpu_s(pid: int, tid: int | None = None) -> float:
    """utime + stime [s] of a process (or one of its threads); NaN once it is gone."""
    f = _stat_fields(f"/proc/{pid}/stat" if tid is None else f"/proc/{pid}/task/{tid}/stat")
    return (int(f[11]) + int(f[12])) / _CLK if f else float("nan")


def _ppid_map() -> dict[int, int]:
    out = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            f = _stat_fields(f"/proc/{d}/stat")
            if f:
                out[int(d)] = int(f[1])
    return out


def descendants(root: int) -> list[int]:
    pp = _ppid_map()
    out, todo = [], [root]
    while todo:
        p = todo.pop()
        kids = [c for c, q in pp.items() if q == p]
        out += kids
        todo += kids
    return out


def cmdline(pid: int) -> list[str]:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return [a.decode(errors="replace") for a in f.read().split(b"\0") if a]
    except OSError:
        return []


def process_name(pid: int) -> str:
    args = cmdline(pid)
    for a in args:
        if a.startswith("__node:="):
            return a.split("=", 1)[1]
    if any("--bridge-standin" in a for a in args):
        return "bridge_standin"
    if any("recorder_main" in a for a in args):
        return "recorder"
    try:
        with open(f"/proc/{pid}/comm") as f:
            return f.read().strip()
    except OSError:
        return "?"


@dataclass
class MachineState:
    load: tuple[float, float, float]
    busy_pct: float                         # all CPUs, % of one CPU each, over the sample
    others: list[tuple[str, float]]         # other processes' CPU [% of one core], busiest first
    cpus: int
    mhz: str

    def lines(self) -> list[str]:
        top = ", ".join(f"{n} {p:.0f} %" for n, p in self.others[:6]) or "none above 1 %"
        return [f"machine: {self.cpus} CPUs ({self.mhz}), load average {self.load[0]:.2f} / {self.load[1]:.2f} / "
                f"{self.load[2]:.2f}, CPU busy {self.busy_pct:.0f} % of {self.cpus} over 1 s -> "
                f"{'idle' if self.busy_pct < 15.0 and self.load[0] < 0.7 else 'LOADED'}",
                f"  other processes' CPU share (% of a core) at start: {top}"]


def _cpu_totals() -> tuple[int, int]:
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    idle = v[3] + v[4]
    return sum(v) - idle, sum(v)


def machine_state(seconds: float = 1.0) -> MachineState:
    mine = {os.getpid(), *descendants(os.getpid())}
    pids = [int(d) for d in os.listdir("/proc") if d.isdigit() and int(d) not in mine]
    before = {p: cpu_s(p) for p in pids}
    b0 = _cpu_totals()
    time.sleep(seconds)
    b1 = _cpu_totals()
    others = []
    for p, c0 in before.items():
        d = cpu_s(p) - c0
        if np.isfinite(d) and d / seconds > 0.01:
            others.append((process_name(p), 100.0 * d / seconds))
    others.sort(key=lambda x: -x[1])
    n = os.cpu_count() or 1
    busy = 100.0 * (b1[0] - b0[0]) / max(1, b1[1] - b0[1]) * n
    mhz = "?"
    try:
        with open("/proc/cpuinfo") as f:
            vals = [float(ln.split(":")[1]) for ln in f if ln.startswith("cpu MHz")]
        mhz = f"{np.mean(vals):.0f} MHz" if vals else "MHz n/a"
    except OSError:
        pass
    return MachineState(os.getloadavg(), busy, others, n, mhz)


# -- the bridge stand-in (a child process of this bench) --------------------------------------------
def standin_main(namespace: str, lookahead: int) -> int:
    """A drive side without physics: the drive-side queue behind a DDS node, paced at 1 ms (as
    hw_sim: far behind its schedule, 50 periods, it moves the schedule to now). Normally scheduled
    with a 100 us slice: under SCHED_FIFO (40, below the pair) it starved the recorder, whose late
    acknowledgments then held hw_sim's publish() for 311 ms (measured): it would disturb what it
    sits beside. Its CPU per tick is what it measures; its lateness depends on the machine."""
    import rclpy
    from corhda_msgs.msg import DriveCommand, DrivePath, DriveState
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.executors import ExternalShutdownException

    from corhda_drive import drive_io
    from corhda_drive.setpoint_queue import SetpointQueue, plausibility_limits
    from corhda_hw_sim.hw_sim_node import CycleMonitor
    from corhda_kinematics.robot import load_robot
    from corhda_ros import ros_contract as rc
    from corhda_ros.drive_wire import DriveCommandReader, DriveStateWriter
    from corhda_ros.msg_conv import MessageError, drive_path_from_msg
    from corhda_ros.ros_qos import apply_scheduling, make_executor, qos_for, single_threaded_blas

    @dataclass
    class IdealDrive:                         # what the stand-in reports: the set-point, reached
        tick: int
        position_counts: np.ndarray
        following_error_counts: np.ndarray
        torque_nm: np.ndarray
        velocity_counts_per_s: np.ndarray
        status_word: np.ndarray

    rclpy.init()
    single_threaded_blas()
    node = rclpy.create_node("bridge_standin", namespace="/" + namespace.strip("/"))
    robot = load_robot("corhda")
    m, period = robot.num_cables, 1e-3
    step, dstep, start = plausibility_limits(robot.winch, period, robot.tension.f_max_n,
                                             robot.drive.fe_per_torque_counts_per_nm)
    q = SetpointQueue(m, period, max_step_counts=step, max_step_change_counts=dstep, max_start_step_counts=start)
    mon = CycleMonitor(period)
    st = {"k": -1, "resyncs": 0, "received": 0, "epoch": 0, "anchor": None}
    drive = IdealDrive(0, np.zeros(m, np.int64), np.zeros(m, np.int64), np.zeros(m), np.zeros(m),
                       np.zeros(m, np.int64))
    msg, reader = DriveStateWriter(m), DriveCommandReader(m)    # the wire form, as hw_sim and the bridge

    def on_command(data: bytes) -> None:
        st["received"] += 1
        try:                                          # as hw_sim takes it (HwSimNode._to_arrays)
            cmd, fields = reader.command(data)
        except ValueError:
            return
        tick = fields["tick"]
        if st["k"] < 0 or q.in_quick_stop:
            # (re)align with the graph's drive cycle at the next cycle start (not inside the cycle's
            # mailbox read): the commands come `lookahead` ticks early; a stop latched here is
            # nobody's to acknowledge (the controller talks to hw_sim)
            st["anchor"] = (tick, cmd, fields["epoch"])
            return
        q.push(tick, cmd)

    def on_path(path_msg: DrivePath) -> None:
        try:
            q.add_path(drive_path_from_msg(path_msg, m))
        except (MessageError, ValueError):
            pass

    node.create_subscription(DriveCommand, rc.DRIVE_COMMAND.topic, on_command, qos_for(rc.DRIVE_COMMAND), raw=True)
    node.create_subscription(DrivePath, rc.DRIVE_PATH.topic, on_path, qos_for(rc.DRIVE_PATH))
    pub = node.create_publisher(DriveState, STANDIN_TOPIC, qos_for(rc.DRIVE_STATE))
    diag = node.create_publisher(DiagnosticArray, rc.DIAGNOSTICS.topic, qos_for(rc.DIAGNOSTICS))

    def publish_diagnostics() -> None:
        win, run = mon.take_window(), mon.run_stats()
        c = q.counters
        vals = {"tick": str(max(st["k"], 0)), "cycles": str(mon.cycles), "late_cycles": str(mon.late_cycles),
                "sim_overruns": str(mon.reanchors),
                "max_lateness_us": f"{run['max_lateness_us']:.0f}", "starved_ticks": str(c.starved),
                "commands_received": str(st["received"]), "resyncs": str(st["resyncs"])}
        vals |= {k: f"{v:.1f}" for k, v in win.items()}
        vals |= {f"run_{k}": f"{run[k]:.1f}" for k in run if k.startswith("tick_")}
        ds = DiagnosticStatus(name="bridge_standin: drives", message="bench stand-in",
                              values=[KeyValue(key=k, value=v) for k, v in vals.items()])
        arr = DiagnosticArray()
        arr.header.stamp = node.get_clock().now().to_msg()
        arr.status = [ds]
        diag.publish(arr)

    ex = make_executor()
    ex.add_node(node)
    print(f"[bridge_standin] {apply_scheduling(0, (), 100)}", flush=True)
    stop = {"now": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    next_diag = time.monotonic() + 1.0
    try:
        while not stop["now"]:
            if st["anchor"] is not None:
                tick, cmd, epoch = st["anchor"]
                st["anchor"] = None
                st["resyncs"] += st["k"] >= 0
                st["k"] = st["k0"] = tick - lookahead
                st["t0"], st["epoch"] = time.monotonic(), epoch
                q.reset(st["k"], drive_io.DriveCommand.make(cmd.position_counts, 0.0, cmd.enable, m=m))
                q.push(tick, cmd)
            if st["k"] < 0:                              # no command yet: nothing to cycle
                ex.spin_once(timeout_sec=0.05)
                continue
            now = time.monotonic()
            due = st["t0"] + (st["k"] - st["k0"]) * period
            if now < due:
                ex.spin_once(timeout_sec=due - now)
                continue
            if now >= next_diag:
                next_diag = now + 1.0
                publish_diagnostics()
            mon.start(now - due, time.thread_time_ns())
            if now - due > 50 * period:
                mon.reanchored(now - due)
                st["t0"], st["k0"] = now, st["k"]
            k = st["k"]
            drive.tick = k
            msg.fill(drive, epoch=st["epoch"], late_commands=q.counters.late, queue_depth=q.depth,
                     starved_ticks=q.counters.starved)
            pub.publish(msg.payload())
            for _ in range(q.capacity_ticks):               # the mailbox, as hw_sim reads it
                if q.has(k):
                    break
                before = st["received"]
                ex.spin_once(timeout_sec=0.0)
                if st["received"] == before:
                    break
            cmd, event = q.take(k)
            drive.position_counts = cmd.position_counts
            drive.velocity_counts_per_s = cmd.velocity_ff_counts_per_s
            drive.status_word = q.with_status(drive, event).status_word
            st["k"] = k + 1
            mon.done(time.monotonic() - now)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        r = mon.run_stats()
        print(f"[bridge_standin] summary cycles={mon.cycles} late_cycles={mon.late_cycles} "
              f"resyncs={st['resyncs']} starved_ticks={q.counters.starved} "
              + " ".join(f"{k}={v:.0f}" for k, v in r.items() if k.startswith("tick_")), flush=True)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


# -- the monitor (a thread of this bench, its own rclpy context on the graph's domain) -------------
@dataclass
class Sample:
    t: float
    tick: int
    values: dict[str, str]
    cpu: dict[int, float]                  # every process of the run: utime + stime [s]
    main: dict[int, float]                 # ... its main (loop) thread


@dataclass
class Monitor:
    domain: int
    bridge: bool
    samples: dict[str, list[Sample]] = field(default_factory=lambda: {"hw_sim": [], "bridge_standin": []})
    controller: dict[str, str] = field(default_factory=dict)
    standin_states: int = 0
    names: dict[int, str] = field(default_factory=dict)
    parents: dict[int, int] = field(default_factory=dict)
    _stop: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)

    def _snapshot(self, key: str, tick: int, values: dict[str, str]) -> None:
        pids = descendants(os.getpid())
        for p in pids:
            if p not in self.names:
                self.names[p] = process_name(p)
                st = _stat_fields(f"/proc/{p}/stat")
                self.parents[p] = int(st[1]) if st else -1
        pids.append(os.getpid())
        self.names[os.getpid()] = "bench (demo supervisor + monitor)"
        self.samples[key].append(Sample(time.monotonic(), tick, values, {p: cpu_s(p) for p in pids},
                                        {p: cpu_s(p, p) for p in pids}))

    def _run(self) -> None:
        import rclpy
        from corhda_msgs.msg import DriveState
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        from corhda_ros import ros_contract as rc
        from corhda_ros.ros_qos import qos_for

        ctx = Context()
        rclpy.init(context=ctx, domain_id=self.domain)
        node = rclpy.create_node("bench_tick_budget_monitor", context=ctx, enable_rosout=False)

        def on_diag(arr: DiagnosticArray) -> None:
            for s in arr.status:
                vals = {kv.key: kv.value for kv in s.values}
                if s.name.endswith(": drives") and "tick" in vals:
                    key = "bridge_standin" if s.name.startswith("bridge_standin") else "hw_sim"
                    self._snapshot(key, int(vals["tick"]), vals)
                elif s.name.startswith("hybrid_controller"):
                    self.controller = vals

        def on_state(_raw: bytes) -> None:
            self.standin_states += 1

        node.create_subscription(DiagnosticArray, rc.DIAGNOSTICS.topic, on_diag, qos_for(rc.DIAGNOSTICS))
        if self.bridge:
            node.create_subscription(DriveState, rc.resolve(STANDIN_TOPIC, rc.DEFAULT_NAMESPACE), on_state,
                                     qos_for(rc.DRIVE_STATE), raw=True)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            while not self._stop.is_set():
                ex.spin_once(timeout_sec=0.1)
        finally:
            ex.remove_node(node)
            node.destroy_node()
            rclpy.shutdown(context=ctx)


def running_window(samples: list[Sample]) -> tuple[Sample, Sample] | None:
    """The first and last sample of the drive cycle running (ticks advancing)."""
    run = [s for i, s in enumerate(samples) if s.tick > 0 and i > 0 and s.tick > samples[i - 1].tick]
    if len(run) < 2:
        return None
    return run[0], run[-1]


# the node's own entry script under cProfile, timed by the thread's CPU clock (wall time would put
# the loop's waiting into spin_once); the stats are written however the script ends
_PROFILE_MAIN = """
import cProfile, runpy, sys, time
out, sys.argv = sys.argv[1], sys.argv[2:]
prof = cProfile.Profile(time.thread_time)
try:
    prof.runcall(runpy.run_path, sys.argv[0], run_name="__main__")
except SystemExit:
    pass
finally:
    prof.dump_stats(out)
"""


# -- the run and the table ----------------------------------------------------------------------
class _Stop(Exception):
    pass


def _on_signal(signum: int, _frame: object) -> None:
    raise _Stop(signal.Signals(signum).name)


def f(v: object, fmt: str = ".0f") -> str:
    try:
        x = float(v)            # type: ignore[arg-type]
    except (TypeError, ValueError):
        return "-"
    return format(x, fmt) if np.isfinite(x) else "-"


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--bridge-standin":
        return standin_main(sys.argv[2], int(sys.argv[3]))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--picks", type=int, default=10)
    ap.add_argument("--rate", type=float, default=100.0, help="picks per minute")
    ap.add_argument("--fifo", type=int, default=None, help="SCHED_FIFO priority of hw_sim and the controller "
                    "(default: the demo's, 50 where the OS allows it; 0: normal scheduling)")
    ap.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime")
    ap.add_argument("--no-bridge", action="store_true", help="no bridge stand-in beside the graph")
    ap.add_argument("--profile-hw-sim", metavar="FILE", help="run hw_sim under cProfile (stats to FILE, the top "
                    "functions printed; the profiler's overhead inflates every number of that run)")
    a = ap.parse_args()

    import corhda_msgs.msg  # noqa: F401 - imported here, not by the monitor thread while the launcher forks
    import diagnostic_msgs.msg  # noqa: F401
    import rclpy  # noqa: F401
    import rclpy.executors  # noqa: F401

    from corhda_control.params import realtime_lookahead_ticks
    from corhda_launch.launch_env import reserved_domain_id
    from corhda_launch.launcher import GraphLauncher
    from corhda_launch.scenario import Scenario, load_scenario
    from corhda_ros.ros_qos import fifo_allowed
    from corhda_tools.demo import configure, default_scenario_path, run_demo
    from corhda_tools.slow_day import cpu_reference

    for sg in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sg, _on_signal)
    fifo = a.fifo if a.fifo is not None else (50 if a.mode == "realtime" and fifo_allowed() else 0)
    bridge = not a.no_bridge and a.mode == "realtime"
    ms = machine_state()
    ref0 = cpu_reference()
    sc = configure(load_scenario(default_scenario_path()), picks=a.picks, rate_per_min=a.rate, mode=a.mode,
                   sched_priority=fifo if a.mode == "realtime" else None)
    d = realtime_lookahead_ticks(fifo > 0) if a.mode == "realtime" else 0
    if a.profile_hw_sim:
        prof = os.path.abspath(a.profile_hw_sim)
        sc = replace(sc, nodes=tuple(replace(n, prefix=(sys.executable, "-c", _PROFILE_MAIN, prof))
                                     if n.name == "hw_sim" else n for n in sc.nodes))
    t_start = time.monotonic()
    res = None
    with reserved_domain_id() as dom, tempfile.TemporaryDirectory(prefix="bench_tick_budget_") as tmp:
        mon = Monitor(dom, bridge)
        # the stand-in through the project's launcher (its process handling: own group, SIGINT ->
        # SIGTERM -> SIGKILL, PR_SET_PDEATHSIG), on the graph's domain
        aux = GraphLauncher(Scenario(name="bench_tick_budget", nodes=()), domain_id=dom, echo=False)
        try:
            mon.start()
            if bridge:
                aux.spawn_aux("bridge_standin", [sys.executable, os.path.abspath(__file__), "--bridge-standin",
                                                 sc.namespace, str(d)])
            res = run_demo(sc, Path(tmp) / "bag", timeout_s=90.0 + 3.0 * a.picks * 60.0 / a.rate, report=False,
                           progress=False, domain_id=dom)
        except _Stop as stop:
            print(f"[bench] {stop}: stopping", file=sys.stderr)
            return 130
        finally:
            aux.stop()
            mon.stop()
        if res is not None and res.interrupted:
            return 130
        standin_lines = aux.child("bridge_standin").lines if bridge else []
        standin_summary = next((ln.strip() for ln in standin_lines if "summary" in ln), "")
        standin_tail = standin_lines[-15:]
    ref1 = cpu_reference()
    ref = min(ref0.cpu_us, ref1.cpu_us)          # CPU per tick is CPU time: against the reference's

    hw = running_window(mon.samples["hw_sim"])
    sched = f"SCHED_FIFO {fifo}" if fifo else "normal scheduling"
    print(f"\nper-tick budget of the 1 kHz loop processes, {a.mode} demo graph ({a.picks} picks at {a.rate:.0f}/min, "
          f"{sched}, lookahead {d}); {time.strftime('%Y-%m-%d %H:%M')}")
    for ln in ms.lines():
        print(ln)
    print(f"before the run: {ref0.line()}\nafter the run:  {ref1.line()}\n  (us/ref below: CPU per tick over the "
          f"reference's CPU time, the faster, {ref:.1f} us; where the reference's wall time is much above its CPU "
          "time, CPU is taken away from this process, e.g. by corhda_tools.slow_day's hogs, and the loops' busy "
          "times grow rather than their CPU)")
    if res is not None:
        print(f"run: {res.done}/{res.picks_requested} picks, RTF {res.real_time_factor:.2f}, "
              f"{time.monotonic() - t_start:.0f} s wall"
              + (f", controller fault: {res.controller_fault}" if res.controller_fault else "")
              + (f", {res.dead_node[0]} died" if res.dead_node else ""))
    if hw is None:
        print("hw_sim's diagnostics did not show a running drive cycle: no budget measured")
        return 1
    h0, h1 = hw
    ticks = h1.tick - h0.tick
    wall = h1.t - h0.t
    v = h1.values
    print(f"window: {ticks} drive ticks in {wall:.1f} s wall (hw_sim diagnostics; /proc sampled at each)")
    hdr = (f"{'process':22s} {'CPU/tick':>8s} {'loop thr':>8s} {'others':>7s} {'% core':>6s} "
           f"{'loop CPU p50/p99/max':>21s} {'busy p50/p99/max':>17s} {'us/ref':>6s}  "
           f"targets (<= {TARGET_CPU_US:.0f} us, p99 <= {TARGET_P99_US:.0f} us)")
    print(hdr)

    def by_name(s: Sample, name: str) -> list[int]:
        return [p for p in s.cpu if mon.names.get(p) == name]

    def row(label: str, s0: Sample, s1: Sample, pids: list[int], n_ticks: int, vals: dict[str, str] | None) -> None:
        if not pids:
            print(f"{label:22s} (process not found)")
            return
        tot = sum(s1.cpu.get(p, np.nan) - s0.cpu.get(p, np.nan) for p in pids)
        main_t = sum(s1.main.get(p, np.nan) - s0.main.get(p, np.nan) for p in pids)
        us = tot / n_ticks * 1e6
        loop_us = main_t / n_ticks * 1e6
        share = 100.0 * tot / (s1.t - s0.t)
        hist = (f"{f(vals.get('run_tick_cpu_p50_us'))}/{f(vals.get('run_tick_cpu_p99_us'))}/"
                f"{f(vals.get('run_tick_cpu_max_us'))}" if vals else "-")
        busy = (f"{f(vals.get('run_tick_busy_p50_us'))}/{f(vals.get('run_tick_busy_p99_us'))}/"
                f"{f(vals.get('run_tick_busy_max_us'))}" if vals else "-")
        ok_cpu = "ok" if us <= TARGET_CPU_US else "OVER"
        p99 = float(vals.get("run_tick_busy_p99_us", "nan")) if vals else float("nan")
        ok_p99 = "-" if not np.isfinite(p99) else ("ok" if p99 <= TARGET_P99_US else "OVER")
        print(f"{label:22s} {us:8.0f} {loop_us:8.0f} {us - loop_us:7.0f} {share:6.1f} {hist:>21s} {busy:>17s} "
              f"{us / ref:6.2f}  CPU {ok_cpu}, p99 {ok_p99}")

    row("hw_sim", h0, h1, by_name(h1, "hw_sim"), ticks, v)
    ctrl = by_name(h1, "hybrid_controller")
    row("hybrid_controller", h0, h1, ctrl, ticks, None)
    ctrl_kids = [p for p in h1.cpu if mon.parents.get(p) in ctrl]
    if ctrl_kids:
        row("  its plan worker(s)", h0, h1, ctrl_kids, ticks, None)
    if bridge:
        bw = running_window(mon.samples["bridge_standin"])
        if bw is None:
            print(f"{'bridge stand-in':22s} (no running cycle seen); its output:\n" + "".join(standin_tail))
        else:
            # per cycle run (its tick jumps when it re-aligns with the graph's drive cycle)
            cycles = int(bw[1].values.get("cycles", 0)) - int(bw[0].values.get("cycles", 0))
            row("bridge stand-in", bw[0], bw[1], by_name(bw[1], "bridge_standin"), max(cycles, 1), bw[1].values)
            print(f"  stand-in: {mon.standin_states} states received by the bench; {standin_summary}")
    print("loop CPU: the loop thread's CPU from one cycle start to the next (its diagnostics' run histogram, "
          "2 us bins); busy: wall time from the cycle start until its state is simulated; CPU/tick: the whole "
          "process (every thread, DDS included) from /proc; loop thr: its main thread")
    print(f"hw_sim's own timing: {v.get('late_cycles', '-')} of {v.get('cycles', '-')} cycles started > 1 period late, "
          f"worst {f(float(v.get('max_lateness_us', 'nan')) / 1e3, '.1f')} ms, schedule slipped "
          f"{v.get('clock_slip_ms', '-')} ms ({v.get('sim_overruns', '-')} re-anchors); starved drive ticks "
          f"{v.get('starved_ticks', '-')}; controller diagnostics: tick {mon.controller.get('tick', '-')}, "
          f"filled ticks {mon.controller.get('filled_ticks', '-')}")
    shares = []
    for p in h1.cpu:
        dcpu = h1.cpu[p] - h0.cpu.get(p, np.nan)
        if np.isfinite(dcpu):
            shares.append((mon.names.get(p, "?"), 100.0 * dcpu / wall))
    shares.sort(key=lambda x: -x[1])
    print("CPU share over the window (% of a core): " + ", ".join(f"{n} {s:.1f}" for n, s in shares if s >= 0.5))
    if a.profile_hw_sim and os.path.exists(a.profile_hw_sim):
        import pstats

        print(f"\nhw_sim under cProfile ({a.profile_hw_sim}), by own time:")
        pstats.Stats(a.profile_hw_sim).sort_stats("tottime").print_stats(25)
    return 0


if __name__ == "__main__":
    sys.exit(main())
