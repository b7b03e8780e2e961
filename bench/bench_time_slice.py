"""A 1 kHz loop beside a CPU-bound process on the same CPU: how late it wakes with the kernel's
default EEVDF time slice and with a short one asked for (ros_qos.set_time_slice), in one run.

Each case runs in a child process pinned to one CPU with a spin loop pinned there too (a fresh
one per case): 2000 cycles of 0.25 ms of work then a sleep to the next 1 ms mark; the two cases
alternate for ``--rounds`` rounds (a single round varies a lot: how long the spin loop may run
depends on the scheduler's state when the loop wakes). Printed per case and round: wake-up
lateness p50, p99, max and the cycles woken more than 2 ms late; then, over all rounds, the
cycles more than 2 ms late of each case and their ratio.
Needs Linux >= 6.12 (older kernels ignore the slice: both rows then look alike). The machine
state matters: the load average is printed before each case.

    . tools/env.sh && python bench/bench_time_slice.py [--slice-us 100] [--cpu 0]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from corhda_ros.process import die_with_parent

CASE = r"""
import json, os, sys, time
from corhda_ros.ros_qos import set_time_slice, time_slice_us
os.sched_setaffinity(0, {int(sys.argv[1])})
if int(sys.argv[2]) > 0:
    set_time_slice(0, int(sys.argv[2]))
late = []
t_next = time.monotonic()
for _ in range(2000):
    t_next += 0.001
    busy_until = time.monotonic() + 0.00025
    while time.monotonic() < busy_until:
        pass
    d = t_next - time.monotonic()
    if d > 0:
        time.sleep(d)
    late.append((time.monotonic() - t_next) * 1e3)
late.sort()
print(json.dumps({"slice_us": time_slice_us(0), "p50": late[len(late) // 2], "p99": late[int(len(late) * 0.99)],
                  "max": late[-1], "over_2ms": sum(x > 2.0 for x in late)}))
"""


def run_case(cpu: int, slice_us: int) -> dict:
    def pinned() -> None:
        die_with_parent()
        os.sched_setaffinity(0, {cpu})

    spin = subprocess.Popen([sys.executable, "-c", "while True: pass"], preexec_fn=pinned)
    try:
        out = subprocess.run([sys.executable, "-c", CASE, str(cpu), str(slice_us)], capture_output=True,
                             text=True, timeout=120, check=True, preexec_fn=die_with_parent)
    finally:
        spin.kill()
        spin.wait()
    return json.loads(out.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--slice-us", type=int, default=100, help="the short slice asked for [us]")
    ap.add_argument("--cpu", type=int, default=0, help="the CPU both processes share")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    cases = (("kernel default slice", 0), (f"slice {a.slice_us} us", a.slice_us))
    late = {name: 0 for name, _ in cases}
    for k in range(a.rounds):
        for name, s in cases:
            load = os.getloadavg()[0]
            r = run_case(a.cpu, s)
            late[name] += r["over_2ms"]
            print(f"round {k + 1} {name:22s} load {load:4.2f}  slice {r['slice_us']:5d} us  wake-up late p50 "
                  f"{r['p50']:.3f} p99 {r['p99']:.3f} max {r['max']:.3f} ms, {r['over_2ms']} of 2000 > 2 ms",
                  flush=True)
    (n0, c0), (n1, c1) = ((n, late[n]) for n, _ in cases)
    print(f"cycles woken > 2 ms late over {a.rounds} rounds: {n0} {c0}, {n1} {c1} "
          f"(ratio {c0 / max(c1, 1):.1f}x, the short slice's count taken as 1 when 0)")


if __name__ == "__main__":
    main()
