"""Plans over UDP: how long a reliable plan takes to arrive when the reader's socket overflowed.

A plan (corhda_msgs/TrajectoryChunk, ~150 kB: fragmented on UDP) goes to the controller over the
project's transport profile (corhda_ros/transport.py: user data on UDPv4). A receive buffer that
overflows (the reader's process descheduled while a burst arrives) drops datagrams; this machine's
UDP counters (/proc/net/snmp RcvbufErrors) show such drops during test runs. Reliable delivery
repairs them by heartbeat and ACKNACK; Fast DDS's periodic writer heartbeat is 3 s by default, so
a repair that waited for it would take seconds.

One reader process, the contract's plan QoS (ros_contract.PLAN). Per round, in this invocation:

  baseline   the reader runs; a burst of plans is published; time from the last publish until the
             reader has every plan of the burst
  stopped    the reader is SIGSTOPped, the same burst is published, the reader resumes after
             --stopped-ms; time from the resume until it has every plan of the burst

Printed: per variant the median and worst delivery time, the plans lost (never delivered), the
RcvbufErrors the variant caused, and the ratio stopped / baseline; the load average before.

Usage: python bench/bench_plan_repair.py [--rounds 10] [--burst 4] [--samples 450]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np


def rcvbuf_errors() -> int:
    """This network namespace's UDP receive-buffer drops (RcvbufErrors of /proc/net/snmp)."""
    rows = [ln.split() for ln in open("/proc/net/snmp") if ln.startswith("Udp:")]
    return int(rows[1][rows[0].index("RcvbufErrors")])


def plan_qos():
    from corhda_ros import ros_contract as rc
    from corhda_ros.ros_qos import qos_for

    return qos_for(rc.PLAN)


def reader() -> int:
    import rclpy
    from corhda_msgs.msg import TrajectoryChunk

    from corhda_ros import ros_contract as rc

    rclpy.init()
    node = rclpy.create_node("bench_plan_reader")
    node.create_subscription(TrajectoryChunk, rc.PLAN.topic,
                             lambda m: print(f"got {m.plan_id} {time.monotonic():.6f}", flush=True), plan_qos())
    print("ready", flush=True)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    return 0


def plan(plan_id: int, samples: int, cables: int = 8):
    from corhda_msgs.msg import TrajectoryChunk

    m = TrajectoryChunk()
    m.plan_id, m.last_chunk, m.sample_period_s = plan_id, True, 1e-3
    m.num_samples, m.num_cables = samples, cables
    six, per_cable = np.zeros(samples * 6), np.zeros(samples * cables)
    m.pose, m.twist, m.accel = six, six, six
    m.cable_length_m, m.cable_velocity_mps, m.cable_accel_mps2 = per_cable, per_cable, per_cable
    m.phase = bytes(samples)
    return m


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--burst", type=int, default=4, help="plans per burst, 20 ms apart")
    ap.add_argument("--samples", type=int, default=450, help="samples per plan (450: ~150 kB)")
    ap.add_argument("--stopped-ms", type=float, default=100.0)
    ap.add_argument("--timeout-s", type=float, default=15.0)
    args = ap.parse_args()
    import rclpy
    from corhda_msgs.msg import TrajectoryChunk
    from rclpy.serialization import serialize_message

    from corhda_launch.launch_env import reserved_domain_id, ros_env
    from corhda_ros import ros_contract as rc
    from corhda_ros.process import die_with_parent

    def interrupted(signum, _frame) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    # SIGTERM/SIGHUP end the bench through its finally (the reader resumed, then stopped); the
    # reader's PDEATHSIG covers a SIGKILL of the bench
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, interrupted)
    with reserved_domain_id() as dom:
        env = ros_env(dom)
        os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                                               "FASTRTPS_DEFAULT_PROFILES_FILE", "ROS_LOG_DIR")})
        rclpy.init()
        node = rclpy.create_node("bench_plan_writer")
        pub = node.create_publisher(TrajectoryChunk, rc.PLAN.topic, plan_qos())
        child = subprocess.Popen([sys.executable, __file__, "--reader"], env=env, stdout=subprocess.PIPE, text=True,
                                 preexec_fn=die_with_parent)
        got: dict[int, float] = {}
        try:
            assert child.stdout is not None and child.stdout.readline().strip() == "ready"

            def pump() -> None:
                for ln in child.stdout:
                    _, pid, t = ln.split()
                    got[int(pid)] = float(t)

            threading.Thread(target=pump, daemon=True).start()
            deadline = time.monotonic() + 30
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                time.sleep(0.01)
            if pub.get_subscription_count() < 1:
                print("the reader never matched")
                return 1
            size = len(serialize_message(plan(0, args.samples)))
            print(f"plan of {args.samples} samples: {size} bytes serialised; load average before "
                  f"{os.getloadavg()[0]:.2f}")
            results: dict[str, list[float]] = {"baseline": [], "stopped": []}
            lost = {"baseline": 0, "stopped": 0}
            drops = {"baseline": 0, "stopped": 0}
            next_id = 1
            for _ in range(args.rounds):
                for variant in ("baseline", "stopped"):
                    ids = list(range(next_id, next_id + args.burst))
                    next_id += args.burst
                    e0 = rcvbuf_errors()
                    if variant == "stopped":
                        os.kill(child.pid, signal.SIGSTOP)
                    for n, i in enumerate(ids):
                        if n:
                            time.sleep(0.02)
                        pub.publish(plan(i, args.samples))
                    t0 = time.monotonic()
                    if variant == "stopped":
                        time.sleep(args.stopped_ms * 1e-3)
                        t0 = time.monotonic()
                        os.kill(child.pid, signal.SIGCONT)
                    while not all(i in got for i in ids) and time.monotonic() - t0 < args.timeout_s:
                        time.sleep(0.002)
                    arrived = [got[i] for i in ids if i in got]
                    lost[variant] += len(ids) - len(arrived)
                    if arrived:
                        results[variant].append(max(arrived) - t0)
                    drops[variant] += rcvbuf_errors() - e0
                    time.sleep(0.3)
        finally:
            if child.poll() is None:
                os.kill(child.pid, signal.SIGCONT)
                child.send_signal(signal.SIGINT)
                try:
                    child.wait(10)
                except subprocess.TimeoutExpired:
                    child.kill()
            node.destroy_node()
            rclpy.try_shutdown()        # a SIGTERM may have shut the context down (rclpy handles it)
    med = {v: float(np.median(r)) * 1e3 if r else float("nan") for v, r in results.items()}
    worst = {v: max(r) * 1e3 if r else float("nan") for v, r in results.items()}
    print(f"{'variant':10s} {'rounds':>6s} {'median ms':>10s} {'worst ms':>9s} {'lost':>5s} {'RcvbufErrors':>13s}")
    for v in results:
        print(f"{v:10s} {len(results[v]):6d} {med[v]:10.1f} {worst[v]:9.1f} {lost[v]:5d} {drops[v]:13d}")
    print(f"stopped / baseline: median {med['stopped'] / med['baseline']:.1f}x, worst "
          f"{worst['stopped'] / worst['baseline']:.1f}x (a repair waiting for the 3 s default heartbeat "
          f"would show as a worst of ~3000 ms)")
    return 0


if __name__ == "__main__":
    if sys.argv[1:] == ["--reader"]:
        sys.exit(reader())
    try:
        sys.exit(main())
    except KeyboardInterrupt as exc:
        print(f"interrupted ({exc or 'SIGINT'}); the reader is stopped", file=sys.stderr)
        sys.exit(130)
