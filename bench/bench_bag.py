"""Bag throughput for DriveState-like traffic (8 cables, 1 kHz per topic).

Offline (no DDS): serialise (rosbags vs rclpy, the baseline), write raw CDR (mcap vs sqlite3),
read raw, read + deserialise, in messages/s.
Live (DDS, isolated domain): a publisher process sends DriveState, DriveCommand, LoadCells and
GroundTruth at 1 kHz each (4 kHz aggregate; the demo graph batches LoadCells and GroundTruth
10 ticks per message, so it sends fewer messages); this process records
them with BagRecorder, and - as the baseline - with bare raw subscriptions that only count.
Reports received/sent and the CPU of this process per second of traffic.

  . tools/env.sh && python bench/bench_bag.py [--seconds 3] [--no-live]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from corhda_ros import ros_contract as rc

LIVE_TOPICS = (rc.DRIVE_STATE, rc.DRIVE_COMMAND, rc.LOAD_CELLS, rc.GROUND_TRUTH)


# DriveState's scalar fields besides the header, tick and arrays (message contract): one drive
# run, commands applied, values like the demo's; both serialisers get the same
DRIVE_COUNTERS = dict(epoch=1, command_source=1, command_round_trip_us=700, command_margin_us=300, queue_depth=1,
                      starved_ticks=0, late_commands=0, rejected_commands=0)


def _rosbags_drive_states(n: int, store):
    T = store.types
    rng = np.random.default_rng(0)
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    return [T[rc.DRIVE_STATE.type_name](
        header=Header(stamp=Time(sec=k // 1000, nanosec=(k % 1000) * 1_000_000), frame_id=""), tick=k, num_cables=8,
        position_counts=rng.integers(-2**40, 2**40, 8),
        following_error_counts=rng.integers(-9000, 9000, 8).astype(np.int32),
        torque_nm=rng.normal(size=8), velocity_counts_per_s=rng.normal(size=8), status_word=np.zeros(8, np.uint16),
        **DRIVE_COUNTERS) for k in range(n)]



def _rate(n: int, dt: float) -> str:
    return f"{n / dt:>10,.0f} msg/s"


def offline(n: int, tmp: Path) -> None:
    from corhda_msgs.msg import DriveState
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer

    from corhda_bag import bag as cb

    store = cb.typestore()
    msgs = _rosbags_drive_states(n, store)
    typ = rc.DRIVE_STATE.type_name
    t = time.perf_counter()
    blobs = [bytes(store.serialize_cdr(m, typ)) for m in msgs]
    dt_rb = time.perf_counter() - t
    ros = []
    for m in msgs[: n // 4]:
        r = DriveState()
        r.tick, r.num_cables = int(m.tick), 8
        r.position_counts = m.position_counts.tolist()
        r.following_error_counts = m.following_error_counts.tolist()
        r.torque_nm, r.velocity_counts_per_s = m.torque_nm.tolist(), m.velocity_counts_per_s.tolist()
        r.status_word = m.status_word.tolist()
        for f in DRIVE_COUNTERS:
            setattr(r, f, int(getattr(m, f)))
        ros.append(r)
    t = time.perf_counter()
    for r in ros:
        serialize_message(r)
    dt_ros = time.perf_counter() - t
    print(f"DriveState CDR {len(blobs[0])} B; {n} messages")
    print(f"  serialise rclpy (baseline)  {_rate(len(ros), dt_ros)}")
    print(f"  serialise rosbags           {_rate(n, dt_rb)}   ({(n / dt_rb) / (len(ros) / dt_ros):.2f} x rclpy)")
    for plugin, name in ((StoragePlugin.MCAP, "mcap"), (StoragePlugin.SQLITE3, "sqlite3")):
        path = tmp / f"b_{name}"
        t = time.perf_counter()
        with Writer(path, version=9, storage_plugin=plugin) as w:
            c = w.add_connection(rc.DRIVE_STATE.name, typ, typestore=store)
            for k, b in enumerate(blobs):
                w.write(c, 1_000_000 * k, b)
        dt_w = time.perf_counter() - t
        t = time.perf_counter()
        k = sum(1 for _ in cb.read_raw(path))
        dt_r = time.perf_counter() - t
        t = time.perf_counter()
        k2 = sum(1 for _ in cb.read_messages(path))
        dt_d = time.perf_counter() - t
        assert k == k2 == n
        print(f"  {name:<8} write {_rate(n, dt_w)}   read raw {_rate(n, dt_r)}   read+deserialise {_rate(n, dt_d)}"
              f"   ({n / 1000 / dt_w:.0f} s of 1 kHz traffic written per s)")


def publisher(seconds: float) -> int:
    """Child process: wait for subscribers, then publish the LIVE_TOPICS at 1 kHz (sleep loop)."""
    import rclpy
    from corhda_msgs.msg import DriveCommand, DriveState, GroundTruth, LoadCells

    from corhda_ros.ros_qos import qos_for

    rclpy.init()
    node = rclpy.create_node("bench_bag_pub")
    classes = {rc.DRIVE_STATE: DriveState, rc.DRIVE_COMMAND: DriveCommand, rc.LOAD_CELLS: LoadCells,
               rc.GROUND_TRUTH: GroundTruth}
    pubs = {s: node.create_publisher(classes[s], s.name, qos_for(s)) for s in LIVE_TOPICS}
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not all(p.get_subscription_count() for p in pubs.values()):
        time.sleep(0.01)
    time.sleep(0.5)
    ds, dc, lc, gt = DriveState(), DriveCommand(), LoadCells(), GroundTruth()
    ds.num_cables = dc.num_cables = lc.num_cables = 8
    ds.position_counts, ds.following_error_counts = [1 << 30] * 8, [1234] * 8
    ds.torque_nm, ds.velocity_counts_per_s, ds.status_word = [0.5] * 8, [1e5] * 8, [0] * 8
    dc.position_counts, dc.velocity_ff_counts_per_s = [1 << 30] * 8, [1e5] * 8
    # one tick per LoadCells / GroundTruth message, each topic at 1 kHz (hw_sim batches these two,
    # truth_batch_ticks = 10 by default: this traffic has more messages than the demo's)
    lc.num_ticks = gt.num_ticks = 1
    lc.tension_n, lc.slack = [50.0] * 8, [False] * 8
    gt.true_tension_n = [50.0] * 8
    n = int(seconds * 1000)
    t0 = time.monotonic()
    for k in range(n):
        target = t0 + k * 1e-3
        while (d := target - time.monotonic()) > 0:
            time.sleep(d if d > 3e-4 else 0)
        ds.tick = dc.tick = k
        lc.first_tick = gt.first_tick = k
        pubs[rc.DRIVE_STATE].publish(ds)
        pubs[rc.DRIVE_COMMAND].publish(dc)
        pubs[rc.LOAD_CELLS].publish(lc)
        pubs[rc.GROUND_TRUTH].publish(gt)
    elapsed = time.monotonic() - t0
    time.sleep(0.5)
    print(f"sent {n} per topic in {elapsed:.2f} s", flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def live(seconds: float, tmp: Path, mode: str) -> None:
    import rclpy
    from rclpy.context import Context

    from corhda_bag import bag as cb
    from corhda_launch.launch_env import reserved_domain_id, ros_env

    with reserved_domain_id() as dom:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=dom)
        counts = {s.name: 0 for s in LIVE_TOPICS}
        stop = threading.Event()
        rec = node = None
        if mode == "record":
            rec = cb.BagRecorder(tmp / "live", [s.name for s in LIVE_TOPICS], context=ctx).start()
        else:  # baseline: raw subscriptions that only count, same executor type
            node = rclpy.create_node("bench_count", context=ctx)
            for s in LIVE_TOPICS:
                node.create_subscription(cb.ros_message_class(s.type_name), s.name,
                                         lambda _d, t=s.name: counts.__setitem__(t, counts[t] + 1),
                                         cb._rclpy_qos(True, False, 100), raw=True)
            ex = cb._make_executor(ctx)
            ex.add_node(node)
            th = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)],
                                  daemon=True)
            th.start()
        proc = subprocess.Popen([sys.executable, __file__, "--publisher", str(seconds)], env=ros_env(dom),
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        # CPU of this process during the traffic only (the publisher waits ~0.5 s after matching)
        time.sleep(0.5)
        c0, w0 = time.process_time(), time.monotonic()
        out, _ = proc.communicate(timeout=seconds + 60)
        c1, w1 = time.process_time(), time.monotonic()
        if rec is not None:
            summary = rec.stop()
            got = summary.counts
            size = sum(f.stat().st_size for f in (tmp / "live").iterdir())
            extra = f", bag {size / 1e6:.1f} MB"
        else:
            stop.set()
            th.join()
            ex.shutdown()
            node.destroy_node()
            got, extra = counts, ""
        rclpy.shutdown(context=ctx)
    sent = int(seconds * 1000)
    total = sum(got.values())
    print(f"  {mode:<9} received {total}/{4 * sent} ({100 * total / (4 * sent):.1f} %), "
          f"CPU {100 * (c1 - c0) / (w1 - w0):.0f} % of a core over {w1 - w0:.1f} s{extra}   [{out.strip()}]")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--messages", type=int, default=20000)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--no-live", action="store_true")
    ap.add_argument("--publisher", type=float, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.publisher is not None:
        return publisher(args.publisher)
    tmp = Path(tempfile.mkdtemp(prefix="bench_bag_"))
    try:
        offline(args.messages, tmp)
        if not args.no_live:
            print(f"live, {len(LIVE_TOPICS)} topics x 1 kHz for {args.seconds:g} s (cpu count {os.cpu_count()}):")
            live(args.seconds, tmp, "count")
            live(args.seconds, tmp, "record")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
