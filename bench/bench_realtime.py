"""Realtime vs lockstep through the whole demo graph, in one run, side by side.

Every case runs the full `corhda demo` graph (hw_sim, hybrid_controller, FD node, trajectory node,
vision stand-in, the recorder in its own process) on an isolated localhost domain with the same
picks (seed), then reads the bag's report:

  lockstep, separate processes        the reference for force tracking; real-time factor
  lockstep, lookahead d               the same with each realtime default lookahead d (SCHED_FIFO,
                                      normal scheduling): what the lookahead itself costs, apart
                                      from the transport
  lockstep, composed                  one process: RTF beside the separate one
  realtime, separate processes        picks done, starved drive ticks, round-trip percentiles,
                                      min true tension and FC id2 relative to lockstep
  realtime + one busy core            the same with a load generator spinning on one core
  realtime + SCHED_FIFO (optional)    --fifo P: hw_sim and controller at SCHED_FIFO P, pinned apart

Per case also what the bag lost: the ticks missing from the drive record (or the drive states),
the ground truth, the load cells and the controller status (the report's recording section: the
status ticks the controller never published, its filled ticks, are named apart, not as a loss).

The machine state matters (2-3x day to day): the script prints the load average before each case.
Usage: python bench/bench_realtime.py [--picks 20] [--rate 100] [--fifo 50] [--skip-composed]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from corhda_control.params import realtime_lookahead_ticks
from corhda_launch.scenario import load_scenario
from corhda_testing.helpers import busy_loops
from corhda_tools.demo import configure, default_scenario_path, run_demo


def fc_id2(summary: dict) -> float:
    """Mean id2 [%] over the force-controlled cables, executing window (NaN if unavailable)."""
    fc = summary.get("fe_tracking", {}).get("force_controlled_cables") or []
    per = summary["tensions"]["windows"].get("executing", {}).get("per_cable") or []
    vals = [c["id2_pct"] for c in per if c["cable"] in fc and c.get("id2_pct") is not None]
    return float(np.mean(vals)) if vals else float("nan")


def true_min(summary: dict) -> float:
    vals = summary.get("ee", {}).get("true_tension_min_n", {}).get("executing")
    return float(min(vals)) if vals else float("nan")


def run_case(name: str, out: Path, picks: int, rate: float, mode: str, composed: bool, fifo: int,
             busy: bool, lookahead: int | None = None) -> dict:
    sc = configure(load_scenario(default_scenario_path()), picks=picks, rate_per_min=rate, mode=mode,
                   sched_priority=fifo, lookahead_ticks=lookahead)
    with busy_loops(1 if busy else 0):       # one core kept busy for the whole case
        la = os.getloadavg()[0]
        t0 = time.monotonic()
        res = run_demo(sc, out / name.replace(" ", "_").replace(",", ""), composed=composed,
                       timeout_s=60.0 + 3.0 * picks * 60.0 / rate, progress=False, report=True)
    s = res.summary or {}
    dr = s.get("drive", {})
    # starved share of the drive ticks the recording spans (the report's field): the drive states in
    # the bag (n_samples) undercount them when the recorder dropped states
    starved_pct = dr.get("starved_pct_during_recording")
    starved_pct = float("nan") if starved_pct is None else float(starved_pct)
    rt = dr.get("command_round_trip_us", {})
    rec = s.get("recording") or {}
    lost = {k: int(v["ticks_missing"]) - int(v.get("not_published", 0)) for k, v in rec.items()}
    unpublished = int((rec.get("status") or {}).get("not_published", 0))
    return {"lost": lost, "unpublished": unpublished,
            "name": name, "load": la, "done": res.done, "aborted": res.aborted, "picks": picks,
            "wall": time.monotonic() - t0, "rtf": res.real_time_factor, "starved_pct": starved_pct,
            "rt_p50": rt.get("p50"), "rt_p99": rt.get("p99"), "rt_max": rt.get("max"),
            "true_min": true_min(s) if s else float("nan"), "fc_id2": fc_id2(s) if s else float("nan")}


def _lost(r: dict) -> str:
    """Ticks the bag lost per stream (drive record or states / truth / load cells / status), and the
    status ticks the controller filled without a row (not a loss: never published)."""
    lost = r["lost"]
    drive = lost.get("drive_record", lost.get("drive_state"))
    parts = [("-" if v is None else str(v)) for v in (drive, lost.get("ground_truth"), lost.get("load_cells"),
                                                     lost.get("status"))]
    return "/".join(parts) + (f" ({r['unpublished']} filled)" if r["unpublished"] else "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--picks", type=int, default=20)
    ap.add_argument("--rate", type=float, default=100.0, help="picks per minute")
    ap.add_argument("--fifo", type=int, default=0, help="also run realtime with SCHED_FIFO at this priority")
    ap.add_argument("--skip-composed", action="store_true")
    a = ap.parse_args()
    d_normal, d_fifo = realtime_lookahead_ticks(False), realtime_lookahead_ticks(True)
    cases = [("lockstep, separate", "lockstep", False, 0, False, None),
             (f"lockstep, lookahead {d_normal}", "lockstep", False, 0, False, d_normal)]
    if a.fifo and d_fifo != d_normal:       # the same case twice would write into the same bag directory
        cases.append((f"lockstep, lookahead {d_fifo}", "lockstep", False, 0, False, d_fifo))
    if not a.skip_composed:
        cases.append(("lockstep, composed", "lockstep", True, 0, False, None))
    cases += [("realtime, separate", "realtime", False, 0, False, None),
              ("realtime, one busy core", "realtime", False, 0, True, None)]
    if a.fifo:
        cases += [(f"realtime, FIFO {a.fifo}", "realtime", False, a.fifo, False, None),
                  (f"realtime, FIFO {a.fifo}, busy core", "realtime", False, a.fifo, True, None)]
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_realtime_") as tmp:
        for name, mode, composed, fifo, busy, lookahead in cases:
            rows.append(run_case(name, Path(tmp), a.picks, a.rate, mode, composed, fifo, busy, lookahead))
            r = rows[-1]
            print(f"  done: {r['name']} ({r['wall']:.0f} s wall, load average before {r['load']:.2f})", flush=True)
    ref = rows[0]
    print(f"\n{a.picks} picks at {a.rate:.0f}/min, full demo graph with the recorder; machine: "
          f"{os.cpu_count()} CPUs, load average before each case in the first column")
    print(f"{'case':34s} {'load':>5s} {'done':>6s} {'RTF':>5s} {'starved %':>9s} {'RT p50/p99/max us':>19s} "
          f"{'min f N':>7s} {'vs lock':>7s} {'FC id2 %':>8s} {'vs lock':>7s}  bag lost: drive/truth/cells/status ticks")
    def f(v, fmt):
        return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)

    def ratio(x, y):
        return x / y if y and np.isfinite(y) else float("nan")

    def same_d(r: dict) -> dict:
        d = realtime_lookahead_ticks(" FIFO " in f" {r['name']}")
        return next(x for x in rows if x["name"] == f"lockstep, lookahead {d}")
    for r in rows:
        rt = f"{f(r['rt_p50'], '.0f')}/{f(r['rt_p99'], '.0f')}/{f(r['rt_max'], '.0f')}"
        print(f"{r['name']:34s} {r['load']:5.2f} {r['done']:3d}/{r['picks']:<2d} {r['rtf']:5.2f} "
              f"{f(r['starved_pct'], '9.3f')} {rt:>19s} {f(r['true_min'], '7.1f')} "
              f"{f(ratio(r['true_min'], ref['true_min']), '7.2f')} {f(r['fc_id2'], '8.2f')} "
              f"{f(ratio(r['fc_id2'], ref['fc_id2']), '7.2f')}  {_lost(r)}")

    print(f"realtime against lockstep with the same lookahead ({d_normal} ticks with normal scheduling, "
          f"{d_fifo} with SCHED_FIFO): "
          + "; ".join(f"{r['name']}: min f {f(ratio(r['true_min'], same_d(r)['true_min']), '.2f')}x, "
                      f"FC id2 {f(ratio(r['fc_id2'], same_d(r)['fc_id2']), '.2f')}x"
                      for r in rows if r["name"].startswith("realtime") and r["done"] == r["picks"]))


if __name__ == "__main__":
    main()
