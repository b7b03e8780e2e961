"""The ADS bridge's cost beside hw_sim's: CPU per drive tick and the round trip it adds.

Three drive sides, one tick at a time, each fed the same hold command stream (the drives enabled at
rest, thesis-like plant, EE-1), all in this process except the PLC:

  hw_sim (baseline)  the drive side hw_sim runs per tick without DDS: SetpointQueue push + take
                     (drive_limits of the plant), Plant.step, with_status
  bridge core        corhda_bridge.core.BridgeCore push + take (the CSP set-points per axis) and the
                     DriveState of a feedback row: the bridge's logic without the link
  bridge over ADS    BridgeLoop against the PLC emulator in its own process (deterministic, on a
                     loopback address 127.0.0.40-59): push the tick's command, pump (one sum write),
                     poll (sum reads) until the state of the next tick is back

Per side: this thread's CPU per tick (mean, p50, p99) and the wall time from the command to the
state it answers (the emulator's cycle includes its own plant step, as hw_sim's tick does; the
difference to hw_sim's is the round trip the bridge adds: two ADS requests, the emulator's PLC
program and its wake-ups). Ratios are against the hw_sim baseline measured in the same run, and
against a CPU-speed reference (corhda_tools.slow_day.cpu_reference, timed before and after), with
the machine state at start (bench_tick_budget.machine_state). Nothing is asserted: a bench.

Usage: nice -n 19 python bench/bench_bridge.py [--ticks 2000]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_tick_budget import machine_state  # noqa: E402

from corhda_tools.slow_day import cpu_reference  # noqa: E402

HOSTS = range(40, 60)                  # this bench's loopback addresses 127.0.0.40-59


def _stats(cpu_ns: list[int], wall_ns: list[int]) -> dict[str, float]:
    c, w = np.asarray(cpu_ns) / 1e3, np.asarray(wall_ns) / 1e3
    return {"cpu_mean": float(c.mean()), "cpu_p50": float(np.percentile(c, 50)), "cpu_p99": float(np.percentile(c, 99)),
            "wall_p50": float(np.percentile(w, 50)), "wall_p99": float(np.percentile(w, 99))}


def bench_hw_sim(ticks: int) -> dict[str, float]:
    from corhda_drive.setpoint_queue import SetpointQueue, drive_limits
    from corhda_hw_sim.openloop import static_tensions
    from corhda_hw_sim.plant import Plant

    plant = Plant("thesis_like", ee="ee1")
    pose = np.asarray(plant.profile.encoder.home_pose, dtype=float)
    plant.reset(pose, static_tensions(plant.robot, plant.body, pose), enable=True)
    period = float(plant.profile.period_s)
    q = SetpointQueue(plant.m, period, **drive_limits(plant.robot, period))
    hold = plant.hold_command()
    q.reset(0, hold)
    cpu, wall = [], []
    for k in range(ticks):
        c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
        q.push(k, hold)
        cmd, event = q.take(k)
        q.with_status(plant.step(cmd), event)
        cpu.append(time.thread_time_ns() - c0)
        wall.append(time.perf_counter_ns() - t0)
    return _stats(cpu[ticks // 10:], wall[ticks // 10:])


def _start_emulator(log: Path) -> tuple[subprocess.Popen, str]:
    """The PLC emulator (deterministic, drives enabled at start) on a free address of HOSTS."""
    for host in HOSTS:
        address = f"127.0.0.{host}"
        out = log.open("w")
        proc = subprocess.Popen([sys.executable, "-m", "corhda_bridge.plc_emulator", "--address", address,
                                 "--mode", "deterministic", "--start-enabled", "--ee", "ee1"],
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if "ADS on" in log.read_text():
                return proc, address
            time.sleep(0.05)
        _stop(proc)
    raise SystemExit(f"bench_bridge: no emulator could start on 127.0.0.{HOSTS[0]}-{HOSTS[-1]}: {log.read_text()}")


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def bench_bridge(ticks: int, log: Path) -> tuple[dict[str, float], dict[str, float], str]:
    from corhda_bridge import cia402
    from corhda_bridge.ads_transport import AdsLink
    from corhda_bridge.bridge_loop import BridgeLoop, feedback_of
    from corhda_bridge.core import BridgeCore
    from corhda_kinematics.robot import load_robot

    robot = load_robot("corhda")
    mapping = cia402.load_axis_mapping("corhda", robot.num_cables)
    proc, address = _start_emulator(log)
    try:
        link = AdsLink(address, num_axes=robot.num_cables)
        link.connect()
        loop = BridgeLoop(BridgeCore(mapping, robot, robot.period_s), link, mode="deterministic",
                          period_s=robot.period_s)
        loop.start(0x5EED | 1)
        _, rows = link.read(loop.next_state, 1)
        fb = feedback_of(rows[0])
        hold = loop.core.hold_of(fb)
        # the bridge core alone (its own queue, no link): push + take + the DriveState of a feedback row
        core = BridgeCore(mapping, robot, robot.period_s)
        core.reset(0, fb)
        cpu, wall = [], []
        for k in range(ticks):
            c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
            core.push(k, hold)
            core.take(k)
            core.state(fb)
            cpu.append(time.thread_time_ns() - c0)
            wall.append(time.perf_counter_ns() - t0)
        core_stats = _stats(cpu[ticks // 10:], wall[ticks // 10:])
        # over ADS: the command of tick k in, the state of tick k + 1 back
        cpu, wall = [], []
        for _ in range(ticks):
            k = loop.next_write
            c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
            loop.push(k, hold, k, time.monotonic())
            loop.pump()
            got = False
            while not got and not loop.fault:
                got = any(s.state.tick >= k + 1 for s in loop.poll())
            cpu.append(time.thread_time_ns() - c0)
            wall.append(time.perf_counter_ns() - t0)
            if loop.fault:
                raise SystemExit(f"bench_bridge: the link faulted: {loop.fault}")
        link.close()
    finally:
        _stop(proc)
    return core_stats, _stats(cpu[ticks // 10:], wall[ticks // 10:]), address


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=2000, help="ticks per drive side (the first 10 %% not counted)")
    ap.add_argument("--log", default=str(REPO / "log" / "bench" / "bench_bridge_plc_emulator.log"),
                    help="the emulator's output (default: log/bench/ in the repository)")
    args = ap.parse_args(argv)
    if args.ticks < 100:
        ap.error("--ticks: at least 100")
    state = machine_state()
    ref0 = cpu_reference()
    hw = bench_hw_sim(args.ticks)
    Path(args.log).parent.mkdir(parents=True, exist_ok=True)
    core, ads, address = bench_bridge(args.ticks, Path(args.log))
    ref1 = cpu_reference()
    ref = min(ref0.us, ref1.us)
    print("bench_bridge: CPU per drive tick and round trip, the ADS bridge beside hw_sim (same run)")
    for line in state.lines():
        print(line)
    print(f"CPU reference: {ref0.us:.1f} us before, {ref1.us:.1f} us after (best of {ref0.samples}; ratios use "
          f"{ref:.1f} us); nice {os.nice(0)}; emulator on {address}, {args.ticks} ticks each")
    print(f"{'drive side':<18} {'CPU mean':>9} {'p50':>7} {'p99':>7} {'/ref':>6} {'x hw_sim':>9} "
          f"{'cmd->state p50':>15} {'p99':>8}")
    for name, s in (("hw_sim (baseline)", hw), ("bridge core", core), ("bridge over ADS", ads)):
        print(f"{name:<18} {s['cpu_mean']:>7.1f}us {s['cpu_p50']:>5.1f}us {s['cpu_p99']:>5.1f}us "
              f"{s['cpu_mean'] / ref:>6.2f} {s['cpu_mean'] / hw['cpu_mean']:>9.2f} "
              f"{s['wall_p50']:>13.1f}us {s['wall_p99']:>6.1f}us")
    print(f"round trip the bridge adds over hw_sim's tick (p50): {ads['wall_p50'] - hw['wall_p50']:.0f} us "
          f"({ads['wall_p50'] / hw['wall_p50']:.1f}x); the bridge's CPU per tick (over ADS, without the PLC): "
          f"{ads['cpu_mean']:.0f} us = {ads['cpu_mean'] / 1000.0:.0%} of the 1 ms period")
    return 0


if __name__ == "__main__":
    sys.exit(main())
