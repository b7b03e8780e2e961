"""The drive pair's transport: state -> command round trip through DDS per QoS and executor, one run.

A "drive" loop (this process, paced by the wall clock like hw_sim's realtime loop) publishes a
DriveState every 1 ms and records when the DriveCommand answering it arrives; an "echo
controller" (a separate process) answers every state at once with a command for the same tick.
Variants: reliability (reliable / best effort) x keep-last depth (1 / 10) x the echo side's
executor (EventsExecutor / SingleThreadedExecutor). Printed per variant: round trip p50 / p99 /
p99.9 / max [us], commands lost, and the share of round trips above 2 ms (what a lookahead of 2
ticks would miss). The machine state (load average) is printed with the table.

Usage: python bench/bench_drive_qos.py [--seconds 8]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np


def qos(reliable: bool, depth: int):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def echo(reliable: bool, depth: int, executor: str) -> int:
    """The echo controller: every DriveState is answered with a DriveCommand for its tick."""
    import rclpy
    from corhda_msgs.msg import DriveCommand, DriveState

    from corhda_ros import ros_contract as rc
    from corhda_ros.drive_wire import DriveCommandWriter, DriveStateReader
    from corhda_ros.ros_qos import spin

    rclpy.init()
    node = rclpy.create_node("qos_echo")
    out, reader = DriveCommandWriter(8), DriveStateReader(8)      # the wire form the graph's nodes use
    pub = node.create_publisher(DriveCommand, rc.DRIVE_COMMAND.name, qos(reliable, depth))
    zeros = np.zeros(8)

    def on_state(data: bytes) -> None:
        state, fields = reader.state(data)
        out.fill(state.tick, True, state.position_counts, zeros, epoch=fields["epoch"], source_tick=state.tick)
        pub.publish(out.payload())

    node.create_subscription(DriveState, rc.DRIVE_STATE.name, on_state, qos(reliable, depth), raw=True)
    if executor == "events":
        from rclpy.experimental import EventsExecutor

        ex = EventsExecutor()
    else:
        from rclpy.executors import SingleThreadedExecutor

        ex = SingleThreadedExecutor()
    ex.add_node(node)
    print("echo ready", flush=True)
    spin(ex)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def drive(reliable: bool, depth: int, executor: str, seconds: float, domain: int) -> dict:
    import rclpy
    from corhda_msgs.msg import DriveCommand, DriveState
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    from corhda_launch.launch_env import ros_env, wait_until
    from corhda_ros import ros_contract as rc
    from corhda_ros.drive_wire import DriveStateWriter

    env = ros_env(domain)
    peer = subprocess.Popen([sys.executable, __file__, "--echo", str(int(reliable)), str(depth), executor],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("qos_drive", context=ctx)
    n = int(seconds * 1000)
    sent = np.full(n, np.nan)
    got = np.full(n, np.nan)

    def on_cmd(msg: DriveCommand) -> None:
        k = int(msg.tick)
        if 0 <= k < n and np.isnan(got[k]):
            got[k] = time.monotonic()

    pub = node.create_publisher(DriveState, rc.DRIVE_STATE.name, qos(reliable, depth))
    node.create_subscription(DriveCommand, rc.DRIVE_COMMAND.name, on_cmd, qos(reliable, depth))
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)

    class _S:   # a DriveState-like sample (8 drives)
        position_counts = np.arange(8, dtype=np.int64)
        following_error_counts = np.zeros(8, np.int64)
        torque_nm = np.zeros(8)
        velocity_counts_per_s = np.zeros(8)
        status_word = np.ones(8, np.int64)
        tick = 0

    s, msg = _S(), DriveStateWriter(8)
    echo_out = ""
    try:
        assert wait_until(lambda: pub.get_subscription_count() > 0, 60, lambda: ex.spin_once(timeout_sec=0.02))
        wait_until(lambda: False, 0.5, lambda: ex.spin_once(timeout_sec=0.02))   # discovery settles
        t0 = time.monotonic()
        for k in range(n):
            due = t0 + k * 1e-3
            while (now := time.monotonic()) < due:
                ex.spin_once(timeout_sec=due - now)
            s.tick = k
            msg.fill(s, epoch=1)
            sent[k] = time.monotonic()
            pub.publish(msg.payload())
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.01)
    finally:
        peer.send_signal(2)
        echo_out, _ = peer.communicate(timeout=30)
        ex.remove_node(node)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    rtt = (got - sent)[1000:] * 1e6               # the first second is discovery and warm-up
    ok = rtt[np.isfinite(rtt)]
    if ok.size == 0:            # every command lost: no percentiles; the echo's output says why
        p50 = p99 = p999 = mx = float("nan")
    else:
        p50, p99, p999 = np.percentile(ok, [50, 99, 99.9])
        mx = ok.max()
    return {"p50": p50, "p99": p99, "p999": p999, "max": mx, "lost": int(np.count_nonzero(~np.isfinite(rtt))),
            "n": rtt.size, "over2ms": 100.0 * np.count_nonzero(ok > 2000) / rtt.size,
            "echo_output": echo_out if ok.size == 0 else ""}


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--echo":
        sys.exit(echo(bool(int(sys.argv[2])), int(sys.argv[3]), sys.argv[4]))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=8.0)
    a = ap.parse_args()
    from corhda_launch.launch_env import reserved_domain_id

    rows = []
    for executor in ("events", "single"):
        for reliable in (True, False):
            for depth in (10, 1):
                la = os.getloadavg()[0]
                with reserved_domain_id() as dom:
                    r = drive(reliable, depth, executor, a.seconds, dom)
                rows.append((executor, reliable, depth, la, r))
                print(f"  done: {executor} {'reliable' if reliable else 'best effort'} depth {depth}", flush=True)
    print(f"\nstate -> command round trip, 1 kHz, {a.seconds:.0f} s per case, echo controller in its own process; "
          f"{os.cpu_count()} CPUs, load average before each case in 'load'")
    print(f"{'echo executor':14s} {'reliability':12s} {'depth':>5s} {'load':>5s} {'p50 us':>7s} {'p99 us':>7s} "
          f"{'p99.9 us':>8s} {'max us':>7s} {'lost':>5s} {'> 2 ms %':>8s}")
    for executor, reliable, depth, la, r in rows:
        print(f"{executor:14s} {'reliable' if reliable else 'best effort':12s} {depth:5d} {la:5.2f} {r['p50']:7.0f} "
              f"{r['p99']:7.0f} {r['p999']:8.0f} {r['max']:7.0f} {r['lost']:5d} {r['over2ms']:8.3f}")
    for executor, reliable, depth, _, r in rows:
        if r["echo_output"]:
            print(f"{executor} {'reliable' if reliable else 'best effort'} depth {depth}: no command came back; "
                  f"the echo printed:\n{r['echo_output'].strip()[-1500:]}")


if __name__ == "__main__":
    main()
