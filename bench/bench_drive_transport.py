"""The drive link's transport: how long publish() blocks when readers join and die.

A "drive" process publishes DriveState every 1 ms while reader processes (an observer such as
`ros2 topic echo`, a recorder) join, are SIGKILLed and are stopped with SIGINT on a fixed
schedule. One run per variant in this invocation, each with the contract's QoS
(ros_contract.DRIVE_STATE: reliable, keep last 10) and the same with best effort:

  UDP           the project's Fast DDS profile (corhda_ros/transport.py): every reader announces
                one UDPv4 locator for user data, so no sample goes through a shared-memory port
  shared mem    Fast DDS's default under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (no profile):
                rmw_fastrtps (Jazzy) gives every participant shared memory + UDPv4, the readers
                announce both, and the writer opens a reader's shared-memory port on its
                publishing thread the first time it sends there and again after the port's owner
                died (gdb: SharedMemGlobal::open_port_internal -> Port::healthy_check, sleeping
                while a listener has not answered since the last check)

Printed: the worst publish() duration, the publishes above 2 ms and above 20 ms (a lookahead of
5 ticks plus 10 extrapolated ones covers 15 ms), where the worst ones fell in the schedule, and
the worst block of shared memory / UDP. The machine state (load average, and the busy loops this
bench starts itself with --busy N) is printed with the table. The drive process is normally
scheduled. The blocks come on some runs, not all: more often with busy cores (--busy 2).

Usage: python bench/bench_drive_transport.py [--rounds 2] [--busy 0]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np

#: (seconds after start, action): readers join, die (SIGKILL), stop (SIGINT)
SCHEDULE = ((1.0, "start"), (2.5, "start"), (4.0, "start"), (5.5, "kill"), (7.0, "start"),
            (8.5, "stop"), (10.0, "kill"), (11.0, "end"))


def drive_qos():
    """The contract's drive-state QoS; CORHDA_BENCH_BEST_EFFORT=1: the same, best effort."""
    from rclpy.qos import ReliabilityPolicy

    from corhda_ros import ros_contract as rc
    from corhda_ros.ros_qos import qos_for

    q = qos_for(rc.DRIVE_STATE)
    if os.environ.get("CORHDA_BENCH_BEST_EFFORT") == "1":
        q.reliability = ReliabilityPolicy.BEST_EFFORT
    return q


def reader() -> int:
    import rclpy
    from corhda_msgs.msg import DriveState

    from corhda_ros import ros_contract as rc
    from corhda_ros.ros_qos import make_executor, spin

    rclpy.init()
    node = rclpy.create_node(f"transport_reader_{os.getpid()}")
    node.create_subscription(DriveState, rc.DRIVE_STATE.name, lambda m: None, drive_qos())
    ex = make_executor()
    ex.add_node(node)
    spin(ex)
    return 0


def drive() -> int:
    """Publish at 1 kHz through the schedule; print the publish durations as one JSON line."""
    import rclpy
    from corhda_msgs.msg import DriveState

    from corhda_ros import ros_contract as rc
    from corhda_ros.process import die_with_parent

    rclpy.init()
    node = rclpy.create_node("transport_drive")
    pub = node.create_publisher(DriveState, rc.DRIVE_STATE.name, drive_qos())
    msg = DriveState()
    msg.num_cables = 8
    msg.position_counts = [0] * 8
    readers: list[subprocess.Popen] = []
    durations: list[float] = []
    t0 = time.monotonic()
    step = 0
    k = 0
    try:
        while step < len(SCHEDULE):
            at, action = SCHEDULE[step]
            if time.monotonic() - t0 >= at:
                step += 1
                if action == "start":
                    readers.append(subprocess.Popen([sys.executable, __file__, "--reader"],
                                                    preexec_fn=die_with_parent))
                elif action in ("kill", "stop") and readers:
                    readers.pop(0).send_signal(signal.SIGKILL if action == "kill" else signal.SIGINT)
                continue
            k += 1
            msg.tick = k
            t = time.monotonic()
            pub.publish(msg)
            durations.append(time.monotonic() - t)
            time.sleep(max(t0 + k * 1e-3 - time.monotonic(), 0.0))
    finally:
        for r in readers:
            r.kill()
        for r in readers:
            r.wait()
        node.destroy_node()
        rclpy.shutdown()
    print(json.dumps({"durations_ms": [round(d * 1e3, 4) for d in durations]}), flush=True)
    return 0


#: variant -> (best effort, Fast DDS profile file: None = the project's, "" = none)
VARIANTS = {"reliable, UDP": (False, None), "best effort, UDP": (True, None),
            "reliable, shared mem": (False, ""), "best effort, shared mem": (True, "")}


def run(domain: int, best_effort: bool, profile: str | None) -> np.ndarray:
    from corhda_launch.launch_env import ros_env
    from corhda_ros.process import die_with_parent
    from corhda_ros.transport import PROFILES_ENV

    env = ros_env(domain)                           # names the project's profile
    if profile is not None:
        env[PROFILES_ENV] = profile                 # "": Fast DDS's own defaults
    env["CORHDA_BENCH_BEST_EFFORT"] = "1" if best_effort else "0"
    done = subprocess.run([sys.executable, __file__, "--drive"], env=env, capture_output=True, text=True,
                          timeout=120, preexec_fn=die_with_parent)
    if done.returncode != 0:
        raise SystemExit(f"drive process failed ({done.returncode}): {done.stderr[-2000:]}")
    line = next(ln for ln in done.stdout.splitlines() if ln.startswith("{"))
    return np.asarray(json.loads(line)["durations_ms"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--busy", type=int, default=0, help="spin loops kept running meanwhile (a loaded machine)")
    ap.add_argument("--reader", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--drive", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.reader:
        sys.exit(reader())
    if a.drive:
        sys.exit(drive())
    if a.rounds < 1 or not 0 <= a.busy <= 8:
        sys.exit("bench_drive_transport: --rounds >= 1 and --busy 0..8")
    from corhda_launch.launch_env import reserved_domain_id
    from corhda_testing.helpers import busy_loops

    joins = sum(1 for _, act in SCHEDULE if act == "start")
    leaves = sum(1 for _, act in SCHEDULE if act in ("kill", "stop"))
    la = os.getloadavg()
    rows = {}
    with busy_loops(a.busy), reserved_domain_id() as dom:
        for _ in range(a.rounds):                 # variants interleaved: the same machine state
            for name, (be, profile) in VARIANTS.items():
                rows.setdefault(name, []).append(run(dom, be, profile))
    rows = {k: np.concatenate(v) for k, v in rows.items()}
    print(f"DriveState at 1 kHz, {a.rounds} round(s) of {joins} readers joining and {leaves} leaving each; "
          f"machine: {os.cpu_count()} CPUs, load average {la[0]:.2f} / {la[1]:.2f} (1 / 5 min) before the runs, "
          f"{a.busy} busy loop(s) during them")
    print(f"{'variant':24s} {'publishes':>9s} {'p50 us':>7s} {'worst ms':>9s} {'> 2 ms':>7s} {'> 20 ms':>8s}")
    for name, d in rows.items():
        print(f"{name:24s} {d.size:9d} {np.median(d) * 1e3:7.1f} {d.max():9.1f} {np.count_nonzero(d > 2):7d} "
              f"{np.count_nonzero(d > 20):8d}")
    for name, d in rows.items():
        n = d.size // a.rounds
        worst = np.argsort(d)[::-1][:3]
        print(f"  {name}: worst blocks at (round, s after start): "
              + ", ".join(f"({i // n}, {(i % n) * 1e-3:.2f}) {d[i]:.1f} ms" for i in worst))
    shm = max(rows["reliable, shared mem"].max(), rows["best effort, shared mem"].max())
    udp = max(rows["reliable, UDP"].max(), rows["best effort, UDP"].max())
    print(f"worst block shared memory / UDP: {shm / max(udp, 1e-3):.1f}x")


if __name__ == "__main__":
    main()
