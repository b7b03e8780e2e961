"""`corhda demo`: the main job. Full graph in simulation, pick poses in, MCAP bag + report out.

1. a free ROS_DOMAIN_ID (localhost only); 2. the recorder, a process of its own, on the
scenario's topics; 3. the scenario's nodes as separate processes (or composed); 4. a progress
line (picks done, sim time, real-time factor) until the requested picks are done, rejected or
aborted, the time-out, or SIGINT/SIGTERM/SIGHUP; 5. stop every node, then the recorder (the bag
is closed), write the report. Every process it starts dies with it (launcher.py).

Realtime mode (`--mode realtime`): hw_sim paced by the wall clock like a servo bridge, every node
on the wall clock (use_sim_time false, no /clock), the controller's liveness on wall time.

`--bridge ads`: the drive side over ADS (docs/bridge.md): hw_sim replaced by the PLC emulator
(hw_sim's plant and CiA 402 drive models behind pyads' ADS test server, on a free loopback address)
and ads_bridge, both deterministic (the emulated PLC waits for each set-point as hw_sim's lockstep
waits for its command), as src/corhda_bridge/scenarios/ads_demo.yaml.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from corhda_control.params import KINDS as CONTROLLER_KINDS
from corhda_launch.launch_env import reserved_domain_id
from corhda_launch.launcher import GraphError, GraphLauncher, say
from corhda_launch.scenario import Scenario, ScenarioError, load_scenario, table_node
from corhda_ros import ros_contract as rc


@dataclass
class DemoResult:
    bag: Path
    report_dir: Path | None
    picks_requested: int
    done: int = 0
    rejected: int = 0
    aborted: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    dead_node: tuple[str, int] | None = None
    timed_out: bool = False
    interrupted: str = ""                 # the signal that stopped the demo, if any
    controller_fault: str = ""            # the fault that stopped the robot and ended the demo, if any
    exit_codes: dict[str, int] = field(default_factory=dict)
    summary: dict | None = None

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else 0.0

    @property
    def ok(self) -> bool:
        return self.dead_node is None and not self.timed_out and not self.interrupted \
            and not self.controller_fault and self.done + self.rejected >= self.picks_requested and self.aborted == 0


def _set_params(sc: Scenario, name: str, **params) -> Scenario:
    nodes = []
    found = False
    for n in sc.nodes:
        if n.name == name:
            found = True
            n = replace(n, parameters={**n.parameters, **params})
        nodes.append(n)
    if not found:
        raise ScenarioError(f"scenario {sc.name}: no node named {name!r}")
    return replace(sc, nodes=tuple(nodes))


#: realtime mode without SCHED_FIFO: the EEVDF time slice of the two 1 kHz processes [us] and
#: how much lower (nice) every other node of the graph runs; neither needs a privilege
REALTIME_SLICE_US = 100
BACKGROUND_NICENESS = 10
ONE_KHZ_NODES = ("hw_sim", "hybrid_controller")


def normal_scheduling_for_realtime(sc: Scenario) -> Scenario:
    """What an unprivileged user can do for the 1 kHz pair: a short EEVDF time slice for hw_sim and
    the controller (a woken loop preempts a CPU-bound process instead of waiting for its slice),
    and the other nodes started at nice +10 (their bursts, a force plan or a trajectory, never
    take a CPU from the pair). The recorder keeps its priority (a reliable reader acknowledging
    late would hold the drive pair's writers)."""
    for name in ONE_KHZ_NODES:
        sc = _set_params(sc, name, sched_slice_us=REALTIME_SLICE_US)
    return replace(sc, nodes=tuple(n if n.name in ONE_KHZ_NODES else replace(n, niceness=BACKGROUND_NICENESS)
                                   for n in sc.nodes))


def configure(sc: Scenario, picks: int | None = None, rate_per_min: float | None = None, mode: str | None = None,
              controller: str | None = None, seed: int | None = None, cycle_time_s: float | None = None,
              picks_file: str | None = None, sched_priority: int | None = None,
              start_delay_s: float | None = None, lookahead_ticks: int | None = None) -> Scenario:
    """The scenario with the demo's options applied. ``sched_priority`` (realtime mode): SCHED_FIFO
    priority of hw_sim and the controller, 0 = normal scheduling; None = DEFAULT_REALTIME_PRIORITY
    where the OS allows it (a warning on stderr where it does not). ``lookahead_ticks``: the
    controller's d (None: its default, 0 in lockstep and the realtime default in realtime)."""
    if picks is not None and (isinstance(picks, bool) or int(picks) < 1):
        raise ScenarioError(f"picks must be >= 1, got {picks}")
    for name, v in (("rate", rate_per_min), ("cycle time", cycle_time_s)):
        if v is not None and not (math.isfinite(float(v)) and float(v) > 0.0):
            raise ScenarioError(f"{name} must be a positive number, got {v}")
    if sched_priority is not None and (isinstance(sched_priority, bool) or not 0 <= int(sched_priority) <= 98):
        raise ScenarioError(f"sched priority must be 0..98, got {sched_priority}")
    if lookahead_ticks is not None:
        if isinstance(lookahead_ticks, bool) or not isinstance(lookahead_ticks, int) or not 0 <= lookahead_ticks <= 20:
            raise ScenarioError(f"lookahead must be 0..20 ticks, got {lookahead_ticks}")
        sc = _set_params(sc, "hybrid_controller", lookahead_ticks=int(lookahead_ticks))
    if start_delay_s is not None:
        if not (math.isfinite(float(start_delay_s)) and float(start_delay_s) >= 0.0):
            raise ScenarioError(f"start delay must be a number >= 0, got {start_delay_s}")
        sc = _set_params(sc, "pick_pose_publisher", start_delay_s=float(start_delay_s))
    if picks is not None or rate_per_min is not None or seed is not None or picks_file is not None:
        p = {}
        if picks_file is not None:
            p["source"] = str(Path(picks_file).resolve())
        if picks is not None:
            p["count"] = int(picks)
        if rate_per_min is not None:
            p["rate_per_min"] = float(rate_per_min)
        if seed is not None:
            p["seed"] = int(seed)
        sc = _set_params(sc, "pick_pose_publisher", **p)
    if mode is not None:
        if mode not in rc.DRIVE_MODES:
            raise ScenarioError(f"mode must be lockstep or realtime, got {mode!r}")
        realtime = mode == "realtime"
        sc = _set_params(sc, "hw_sim", mode=mode, publish_clock=not realtime)
        sc = _set_params(sc, "hybrid_controller", mode=mode)
        if realtime and sched_priority is None:
            from corhda_ros.ros_qos import DEFAULT_REALTIME_PRIORITY, fifo_allowed

            sched_priority = DEFAULT_REALTIME_PRIORITY if fifo_allowed() else 0
            if not sched_priority:
                say("[demo] warning: realtime mode without real-time scheduling (SCHED_FIFO needs root or "
                    "RLIMIT_RTPRIO): on a busy machine the drives may starve and quick stop")
        if realtime and sched_priority:
            # SCHED_FIFO, and the two 1 kHz processes on different CPUs: two real-time processes
            # sharing one CPU would hit the kernel's real-time throttling (95 % per CPU)
            cpus = sorted(os.sched_getaffinity(0))
            sc = _set_params(sc, "hw_sim", sched_priority=int(sched_priority), cpu_affinity=[cpus[-1]])
            sc = _set_params(sc, "hybrid_controller", sched_priority=int(sched_priority), cpu_affinity=[cpus[0]])
        elif realtime:
            sc = normal_scheduling_for_realtime(sc)
        if realtime:
            sc = without_realtime_unrecorded(sc)
        sc = replace(sc, nodes=tuple(replace(n, parameters={**n.parameters, "use_sim_time": False})
                                     if realtime or n.name == "hw_sim" else n for n in sc.nodes))
    if controller is not None:
        if controller not in CONTROLLER_KINDS:
            raise ScenarioError(f"controller must be one of {', '.join(CONTROLLER_KINDS)}, got {controller!r}")
        sc = _set_params(sc, "hybrid_controller", controller=controller)
    if cycle_time_s is not None:
        sc = _set_params(sc, "trajectory_node", cycle_time_s=float(cycle_time_s))
    return sc


#: the 1 kHz drive pair a realtime recording leaves out: drive/record carries every cycle of it (state,
#: set-point, command source) at 100 Hz, and each of its two loops publishes to one reader fewer (the
#: reader's send is most of a loop's tick: docs/realtime.md)
REALTIME_UNRECORDED = ("drive/command", "drive/state")


def without_realtime_unrecorded(sc: Scenario) -> Scenario:
    """The scenario recording drive/record in place of the 1 kHz drive pair (REALTIME_UNRECORDED);
    unchanged where it does not record drive/record."""
    topics = list(sc.record.get("topics") or []) if sc.record else []
    if "drive/record" not in topics:
        return sc
    return replace(sc, record={**sc.record, "topics": [t for t in topics if t not in REALTIME_UNRECORDED]})


#: the drive side of the graph: hw_sim, or ads_bridge over ADS to the emulated PLC (with_ads_bridge)
BRIDGES = ("hw_sim", "ads")
#: hw_sim's parameters the ADS drive side takes over: the emulated PLC's plant, and the bridge's queue and clock
_EMULATOR_OF_HW_SIM = ("profile", "ee")
_BRIDGE_OF_HW_SIM = ("robot", "extrapolate_ticks", "hold_ticks", "queue_capacity_ticks", "lockstep_resend_s",
                     "start_time_s", "publish_clock", "clock_every_ticks")
ADS_NOT_REALTIME = ("--bridge ads with --mode realtime: not yet; over the emulator the bridge's cycle costs most "
                    "of the 1 ms period (bench/bench_bridge.py prints it), it falls behind and the PLC's queue "
                    "stops the drives (docs/bridge.md); use the default lockstep mode")
ADS_NOT_COMPOSED = ("--bridge ads: the PLC emulator is an ADS server in a process of its own; the graph cannot be "
                    "composed (--composed)")
#: hw_sim's parameters the emulator has no counterpart for (a scenario setting one is refused)
_NOT_EMULATED = ("initial_pose", "initial_tensions_n", "max_ticks", "truth_batch_ticks")


def with_ads_bridge(sc: Scenario, address: str | None = None) -> Scenario:
    """The scenario with its drive side over ADS: hw_sim replaced by the PLC emulator (listed first:
    stopped last) and ads_bridge on ``address`` (None: a free loopback address, CORHDA_ADS_HOSTS), both
    deterministic; the recorder takes drive/path in place of hw_sim's drive/record. Apply after
    configure(): hw_sim's lockstep becomes the emulator's deterministic mode; realtime is refused (why:
    docs/bridge.md, Lab log)."""
    hw = next((n for n in sc.nodes if n.name == "hw_sim"), None)
    if hw is None:
        raise ScenarioError(f"--bridge ads: scenario {sc.name} has no hw_sim node to put behind the emulated PLC")
    p = hw.parameters
    if p.get("mode", "lockstep") != "lockstep":
        raise ScenarioError(ADS_NOT_REALTIME)
    odd = [k for k in _NOT_EMULATED if k in p]
    if odd:
        raise ScenarioError(f"--bridge ads: hw_sim's {', '.join(odd)} has no counterpart in the PLC emulator")
    if address is None:
        # corhda_bridge is an optional run-time part of the demo, like the executables it launches from
        # it; package.xml cannot declare it (corhda_bridge's tests depend on corhda_tools: a cycle)
        try:
            emu = importlib.import_module("corhda_bridge.plc_emulator")
        except ImportError as exc:
            raise ScenarioError(f"--bridge ads: the corhda_bridge package is not importable ({exc})") from None
        try:
            address = emu.free_address()
        except emu.EmulatorError as exc:
            raise ScenarioError(f"--bridge ads: {exc}") from None
    robot = str(p.get("robot", "corhda"))
    emulator = table_node("plc_emulator", parameters={"address": address, "mode": "deterministic", "axes": robot,
                                                      **{k: p[k] for k in _EMULATOR_OF_HW_SIM if k in p}})
    bridge = table_node("ads_bridge",
                        parameters={"plc_address": address, "mode": "deterministic", "axes": robot,
                                    "publish_clock": True,        # hw_sim's default: the graph's /clock
                                    "use_sim_time": False, **{k: p[k] for k in _BRIDGE_OF_HW_SIM if k in p}},
                        wait_for=hw.wait_for)
    rest = tuple(n for n in sc.nodes if n.name not in ("hw_sim", "plc_emulator", "ads_bridge"))
    topics = [t for t in sc.record.get("topics") or [] if t != "drive/record"]
    if topics and "drive/path" not in topics:
        topics.insert(topics.index("drive/command") + 1 if "drive/command" in topics else 0, "drive/path")
    record = {**sc.record, "topics": topics} if sc.record else sc.record
    return replace(sc, nodes=(emulator, bridge, *rest), record=record,
                   description=f"{sc.description} (drives behind the emulated PLC over ADS)".strip())


def _picks_of(sc: Scenario) -> int:
    for n in sc.nodes:
        if n.name == "pick_pose_publisher":
            return int(n.parameters.get("count", 0))
    return int(sc.stop.get("picks", 0))


def without_node(sc: Scenario, name: str) -> Scenario:
    return replace(sc, nodes=tuple(n for n in sc.nodes if n.name != name))


#: the live view's node (corhda_viz.foxglove_live), added by --foxglove
FOXGLOVE_NODE = "foxglove_live"


def with_foxglove(sc: Scenario, port: int) -> Scenario:
    """The scenario with the Foxglove live view: a node of its own process, niced like the other
    non-loop nodes, on the scenario's clock (before configure(): realtime mode sets it to wall time),
    serving on 127.0.0.1:``port`` (0: a free one)."""
    from corhda_viz.foxglove_live import check_port

    try:
        check_port(port)
    except ValueError as exc:
        raise ScenarioError(f"--foxglove: {exc}") from None
    sim = next((n.parameters.get("use_sim_time", True) for n in sc.nodes if n.name == "tf_publisher"), True)
    spec = table_node(FOXGLOVE_NODE, parameters={"port": int(port), "use_sim_time": bool(sim)},
                      niceness=BACKGROUND_NICENESS)
    return replace(sc, nodes=(*without_node(sc, FOXGLOVE_NODE).nodes, spec))


def _port_free(port: int) -> str:
    """'' if 127.0.0.1:``port`` can be bound now, else why not (0: always free)."""
    import socket

    if port == 0:
        return ""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError as exc:
            return f"127.0.0.1:{port} is in use ({exc.strerror})"
    return ""


def _live_view_url(launcher: GraphLauncher, wait_s: float = 10.0) -> str | None:
    """The URL the live view printed (its first line), None if it printed none in ``wait_s``."""
    import re

    child = launcher.child(FOXGLOVE_NODE)
    deadline = time.monotonic() + wait_s
    while child is not None:
        m = next((m for m in (re.search(r"foxglove_live: serving (ws://\S+)", ln) for ln in list(child.lines)) if m),
                 None)
        if m or time.monotonic() > deadline or child.proc.poll() is not None:
            return m.group(1) if m else None
        time.sleep(0.05)
    return None


def run_demo(sc: Scenario, out: Path, composed: bool | None = None, timeout_s: float | None = None,
             report: bool = True, echo_logs: bool = False, progress: bool = True,
             domain_id: int | None = None, replay_picks: Path | None = None) -> DemoResult:
    """Run the scenario until its picks are done; ``replay_picks``: a bag whose recorded pick poses
    are played into the graph (at their recorded timing) instead of the vision stand-in."""
    import signal

    import rclpy
    from corhda_msgs.msg import ControllerStatus, PlanStatus
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from corhda_ros.ros_qos import qos_for

    if replay_picks is not None:
        from corhda_bag.bag import info as bag_info

        sc = without_node(sc, "pick_pose_publisher")
        picks = sum(t.count for t in bag_info(replay_picks).topics if t.name == rc.PICK_POSES.name)
        if picks == 0:
            raise ScenarioError(f"{replay_picks}: no {rc.PICK_POSES.name} messages to replay")
    else:
        picks = _picks_of(sc)
    timeout_s = float(timeout_s if timeout_s is not None else sc.stop.get("timeout_s", 600))
    fault_s = sc.stop.get("fault_s", 3.0)
    if isinstance(fault_s, bool) or not isinstance(fault_s, (int, float)) or not 0.0 < float(fault_s) < 1e6:
        raise ScenarioError(f"{sc.source}: stop.fault_s must be a positive number of seconds, got {fault_s!r}")
    res = DemoResult(bag=out, report_dir=None, picks_requested=picks)
    topics = [rc.resolve(t, sc.namespace) for t in sc.record.get("topics") or []]
    storage = str(sc.record.get("storage", "mcap"))
    stop = {"signal": 0}

    def on_signal(signum: int, _frame: object) -> None:
        stop["signal"] = signum

    old_handlers = {}
    if threading.current_thread() is threading.main_thread():
        old_handlers = {sg: signal.signal(sg, on_signal) for sg in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    summary = None
    with reserved_domain_id() if domain_id is None else _fixed(domain_id) as dom:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=dom, signal_handler_options=SignalHandlerOptions.NO)
        launcher = GraphLauncher(sc, domain_id=dom, composed=composed, echo=echo_logs)
        node = rclpy.create_node("corhda_demo_monitor", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        status: dict[int, int] = {}
        abort_reasons: dict[str, None] = {}     # each reason once, in order
        rejected_requests = [0]
        last_tick = [0, 0]      # first and newest command tick seen in the controller status
        # nobody clears a fault in a demo: once the controller has stayed in FAULT for fault_s (its
        # controlled stop is long over), the demo ends and says why instead of waiting for picks
        fault = {"since": None, "reasons": ()}

        def on_status(msg: PlanStatus) -> None:
            reason = msg.reason or "no reason given"
            if msg.status == PlanStatus.REJECTED:
                rejected_requests[0] += 1
                say(f"[demo] pick rejected: {reason}", sys.stdout)
            elif msg.status in (PlanStatus.DONE, PlanStatus.ABORTED) and msg.plan_id:
                if msg.status == PlanStatus.ABORTED and status.get(int(msg.plan_id)) != PlanStatus.ABORTED:
                    abort_reasons[reason] = None
                    say(f"[demo] plan {msg.plan_id} aborted: {reason}", sys.stdout)
                status[int(msg.plan_id)] = msg.status

        def on_controller(msg: ControllerStatus) -> None:
            last_tick[1] = int(msg.first_tick) + int(msg.num_ticks)
            if msg.state == ControllerStatus.STATE_FAULT:
                if fault["since"] is None:
                    fault["since"] = time.monotonic()
                fault["reasons"] = tuple(msg.faults)
            else:
                fault["since"] = None

        node.create_subscription(PlanStatus, launcher.qualified(rc.PLAN_STATUS.topic), on_status,
                                 qos_for(rc.PLAN_STATUS))
        node.create_subscription(ControllerStatus, launcher.qualified(rc.CONTROLLER_STATUS.topic), on_controller,
                                 qos_for(rc.CONTROLLER_STATUS))
        t_wall0 = time.monotonic()
        last_print = 0.0
        try:
            rec_cmd = [sys.executable, "-m", "corhda_bag.recorder_main", str(out), *topics, "--storage", storage]
            if replay_picks is not None:      # the replay's publisher appears after the announcement
                rec_cmd += ["--matched-without", rc.PICK_POSES.name]
            recorder = launcher.spawn_aux("recorder", rec_cmd)
            launcher.start()

            def recorder_matched(check_alive=None) -> None:
                # the bag must see the first pick, and discovery should be over before the drives
                # cycle: wait until the recorder matched every publisher (before activation)
                deadline = time.monotonic() + 60.0
                while not any("[recorder] matched" in ln for ln in recorder.lines) and time.monotonic() < deadline:
                    if stop["signal"] or launcher.poll():
                        break
                    ex.spin_once(timeout_sec=0.05)

            launcher.wait_ready(120.0, before_activate=recorder_matched)
            recorder_matched()
            if not any("[recorder] matched" in ln for ln in recorder.lines):
                say("[demo] warning: the recorder did not match every topic; the bag may miss messages")
            t_wall0 = time.monotonic()
            last_tick[0] = last_tick[1]
            if replay_picks is not None:
                from corhda_bag.bag import play

                threading.Thread(target=play, args=(replay_picks,), daemon=True,
                                 kwargs={"topics": [rc.PICK_POSES.name], "context": ctx}).start()
            say(f"[demo] graph ready on ROS_DOMAIN_ID={dom} ({'composed' if launcher.composed else 'processes'}),"
                f" {picks} picks requested; logs in {launcher.log_dir}", sys.stdout)
            if any(n.name == FOXGLOVE_NODE for n in sc.nodes):
                from corhda_viz.foxglove_layout import installed_layout

                url = _live_view_url(launcher)
                say(f"[demo] live view: {url} (Foxglove: Open connection -> Foxglove WebSocket; layout "
                    f"{installed_layout()})" if url else "[demo] warning: the live view printed no URL", sys.stdout)
            while True:
                ex.spin_once(timeout_sec=0.05)
                res.done = sum(1 for s in status.values() if s == PlanStatus.DONE)
                res.aborted = sum(1 for s in status.values() if s == PlanStatus.ABORTED)
                res.rejected = rejected_requests[0]
                res.sim_time_s = (last_tick[1] - last_tick[0]) * 1e-3
                res.wall_time_s = time.monotonic() - t_wall0
                if progress and res.wall_time_s - last_print >= 1.0:
                    last_print = res.wall_time_s
                    say(f"[demo] picks done {res.done}/{picks} (rejected {res.rejected}, aborted {res.aborted})"
                        f"  sim {res.sim_time_s:6.1f} s  wall {res.wall_time_s:6.1f} s"
                        f"  RTF {res.real_time_factor:4.2f}", sys.stdout)
                if picks and res.done + res.rejected + res.aborted >= picks:
                    # let the last cycle's tail (hold) and the status messages reach the bag
                    t_end = time.monotonic() + 0.5
                    while time.monotonic() < t_end:
                        ex.spin_once(timeout_sec=0.05)
                    if res.aborted:
                        # picks aborted: name why (the run ended because every pick is accounted for,
                        # not on the fault's time-out); the controller's fault if its status has come,
                        # else the plans' own abort reasons
                        res.controller_fault = "; ".join(fault["reasons"] if fault["since"] is not None
                                                         else abort_reasons) or "controller fault"
                        say(f"[demo] the controller stopped the robot: {res.controller_fault}")
                    break
                if stop["signal"]:
                    res.interrupted = signal.Signals(stop["signal"]).name
                    say(f"[demo] {res.interrupted}: stopping every node, then closing the bag")
                    break
                if fault["since"] is not None and time.monotonic() - fault["since"] > fault_s:
                    res.controller_fault = "; ".join(fault["reasons"]) or "controller fault"
                    say(f"[demo] the controller stopped the robot: {res.controller_fault}; ending the demo "
                        f"(fault for {fault_s:.0f} s, nobody clears it here)")
                    break
                dead = launcher.poll()
                if dead:
                    res.dead_node = dead
                    say(f"[demo] {dead[0]} died with exit code {dead[1]}:\n{launcher.tail(dead[0])}")
                    break
                if res.wall_time_s > timeout_s:
                    res.timed_out = True
                    say(f"[demo] time-out after {timeout_s:.0f} s")
                    break
        except GraphError as exc:
            say(f"[demo] {exc}")
            res.dead_node = ("graph", 1)
        finally:
            res.exit_codes = launcher.stop()
            ex.remove_node(node)
            node.destroy_node()
            rclpy.shutdown(context=ctx)
            for sg, h in old_handlers.items():
                signal.signal(sg, h)
        rec = launcher.child("recorder")
        line = next((ln for ln in reversed(rec.lines) if ln.startswith("[recorder] summary ")), None) if rec else None
        if line is not None:
            import json

            summary = json.loads(line[len("[recorder] summary "):])
            say(f"[demo] bag {out}: {summary['total']} messages on {len(summary['counts'])} topics", sys.stdout)
        else:
            say(f"[demo] the recorder did not finish the bag {out} (exit code "
                f"{res.exit_codes.get('recorder')}):\n{launcher.tail('recorder')}")
            res.dead_node = res.dead_node or ("recorder", res.exit_codes.get("recorder", 1))
            report = False
    if report:
        from corhda_eval.report import write_report

        rep = write_report(out, robot=_robot_of(sc))
        res.report_dir = rep.out_dir
        res.summary = rep.summary
        say(rep.markdown, sys.stdout)
    return res


def _robot_of(sc: Scenario) -> str:
    for n in sc.nodes:
        if "robot" in n.parameters:
            return str(n.parameters["robot"])
    return "corhda"


class _fixed:
    def __init__(self, dom: int) -> None:
        self.dom = dom

    def __enter__(self) -> int:
        return self.dom

    def __exit__(self, *exc: object) -> None:
        return None


def default_scenario_path() -> Path:
    """scenarios/demo.yaml of the workspace (CORHDA_ROOT, else the current directory), else the
    one corhda_bringup installs."""
    import os

    root = Path(os.environ.get("CORHDA_ROOT", Path.cwd()))
    local = root / "scenarios" / "demo.yaml"
    if local.exists():
        return local
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        return Path(get_package_share_directory("corhda_bringup")) / "scenarios" / "demo.yaml"
    except (ImportError, PackageNotFoundError):
        return local


def cmd_demo(args: argparse.Namespace) -> int:
    try:
        sc = load_scenario(args.scenario or default_scenario_path())
        if args.foxglove is not None:
            if args.composed:
                raise ScenarioError("--foxglove: the live view is a process of its own; it cannot be composed "
                                    "(--composed)")
            sc = with_foxglove(sc, args.foxglove)
            busy = _port_free(args.foxglove)
            if busy:
                raise ScenarioError(f"--foxglove {args.foxglove}: {busy}")
        if args.bridge == "ads" and args.mode == "realtime":
            raise ScenarioError(ADS_NOT_REALTIME)
        if args.bridge == "ads" and (args.composed or sc.composed):
            raise ScenarioError(ADS_NOT_COMPOSED)
        sc = configure(sc, args.picks, args.rate, args.mode, args.controller, args.seed, args.cycle_time,
                       args.picks_file, sched_priority=args.sched_priority, start_delay_s=args.start_delay,
                       lookahead_ticks=args.lookahead)
        if args.bridge == "ads":
            sc = with_ads_bridge(sc)
    except ScenarioError as exc:
        print(f"corhda demo: {exc}", file=sys.stderr)
        return 2
    if args.out:
        out = Path(args.out)
    else:
        import os

        root = Path(os.environ.get("CORHDA_ROOT", Path.cwd()))
        out = root / "bags" / f"demo_{time.strftime('%Y%m%d-%H%M%S')}"
    if out.exists():
        print(f"corhda demo: output {out} exists; choose another --out", file=sys.stderr)
        return 2
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        if args.domain is not None and not 0 <= args.domain <= 232:
            raise ScenarioError(f"--domain must be a ROS_DOMAIN_ID in 0..232, got {args.domain}")
        res = run_demo(sc, out, composed=True if args.composed else None, timeout_s=args.timeout,
                       report=not args.no_report, echo_logs=args.verbose,
                       replay_picks=Path(args.replay) if args.replay else None, domain_id=args.domain)
    except ScenarioError as exc:
        print(f"corhda demo: {exc}", file=sys.stderr)
        return 2
    late = (res.summary or {}).get("late_ticks") if isinstance(res.summary, dict) else None
    print(f"[demo] {res.done} picks done, {res.rejected} rejected, {res.aborted} aborted in "
          f"{res.sim_time_s:.1f} s sim / {res.wall_time_s:.1f} s wall (RTF {res.real_time_factor:.2f})"
          + (f"; late ticks: {late}" if late is not None else ""))
    print(f"[demo] bag: {res.bag}")
    if res.report_dir:
        print(f"[demo] report and plots: {res.report_dir}")
    return 0 if res.ok else 1


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the full graph in simulation: picks in, bag + report out")
    p.add_argument("--scenario", help="scenario YAML (default scenarios/demo.yaml)")
    p.add_argument("--picks", type=int, help="number of pick poses (default: the scenario's, 20)")
    p.add_argument("--replay", help="bag whose /corhda/pick_poses are played into the graph (no vision stand-in)")
    p.add_argument("--picks-file", help="CSV (x,y,z[,qx,qy,qz,qw]) or YAML of pick poses instead of sampling")
    p.add_argument("--rate", type=float, help="pick poses per minute (default 100)")
    p.add_argument("--cycle-time", type=float, help="planned cycle time [s] (default 0.6)")
    p.add_argument("--mode", choices=rc.DRIVE_MODES, help="plant timing (default lockstep)")
    p.add_argument("--controller", metavar="KIND",
                   help=f"controller kind: {', '.join(CONTROLLER_KINDS)} (default hce; another is refused)")
    p.add_argument("--seed", type=int, help="seed of the sampled pick poses")
    p.add_argument("--start-delay", type=float, metavar="S",
                   help="sim seconds from the graph being ready to the first pick (default: the scenario's, 3)")
    p.add_argument("--bridge", choices=BRIDGES, default="hw_sim",
                   help="the drive side: hw_sim (default) or ads (ads_bridge over ADS to the emulated PLC, "
                        "deterministic; lockstep mode only: docs/bridge.md)")
    p.add_argument("--composed", action="store_true", help="all nodes in one process")
    p.add_argument("--lookahead", type=int, metavar="D",
                   help="set-point lookahead d in ticks, 0..20 (default: 0 in lockstep, 10 in realtime); in "
                        "lockstep d > 0 lets the plant simulate d ticks ahead of the controller, which overlaps "
                        "the round trip (faster; force tracking as the realtime lookahead: docs/realtime.md)")
    p.add_argument("--domain", type=int, metavar="ID",
                   help="ROS_DOMAIN_ID of the graph (default: a free one; give one to watch it with ros2 tools)")
    p.add_argument("--sched-priority", type=int, default=None, metavar="P",
                   help="realtime mode: SCHED_FIFO priority P (1..98) for hw_sim and the controller (needs root "
                        "or RLIMIT_RTPRIO); 0: normal scheduling; default 50 where the OS allows it")
    p.add_argument("--timeout", type=float, help="wall-clock limit [s]")
    p.add_argument("--out", help="bag directory (default bags/demo_<time>)")
    p.add_argument("--no-report", action="store_true")
    p.add_argument("--verbose", action="store_true", help="forward every node's log lines")
    p.add_argument("--foxglove", type=int, nargs="?", const=8765, default=None, metavar="PORT",
                   help="serve the running graph to Foxglove (WebSocket on 127.0.0.1:PORT, default 8765; 0: a "
                        "free one): open ws://localhost:PORT in Foxglove (docs/visualisation.md)")
    p.set_defaults(handler=cmd_demo)
