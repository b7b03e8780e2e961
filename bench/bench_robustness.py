#!/usr/bin/env python3
"""Plant-population sweep throughput: plants per minute of `corhda robustness` on a 2-worker Dask
LocalCluster against a serial loop in this process, the same plants, scenarios and kinds in the
same run (both through corhda_eval.robustness.run_sweep; the results must be identical), and
the peak resident memory of the sweep (client + workers). Prints numbers; asserts nothing about
speed. ``--memory-of DIR`` also prints the peak memory a finished sweep recorded (e.g. the
200-plant sweep of docs/robustness.md).

    . tools/env.sh && python bench/bench_robustness.py [--plants 16] [--memory-of DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from corhda_eval import robustness as rb


def _timed_plant(task: dict, barrier, results) -> None:
    """In a child process: one warm-up run of ``task``, then (after the barrier) a timed one."""
    rb.run_plant(task)
    barrier.wait()
    t0 = time.perf_counter()
    rb.run_plant(task)
    results.put(time.perf_counter() - t0)


def parallel_ceiling(cfg: dict, scenarios: list[str], kinds: list[str]) -> float:
    """What two processes gain on this machine for this very work: one plant of the sweep (the
    same scenarios and kinds) run alone in one process, then at once in two, each after a warm-up
    run; 2 x alone / together. Two vCPUs that share a physical core, caches or memory bandwidth
    do not give 2x, and no scheduler of the sweep beats that."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    task = {"plant": rb.sample_population(cfg, 1, 11)[0], "cfg": cfg, "scenarios": scenarios, "kinds": kinds}
    walls = {}
    for n in (1, 2):
        barrier, results = ctx.Barrier(n), ctx.Queue()
        procs = [ctx.Process(target=_timed_plant, args=(task, barrier, results)) for _ in range(n)]
        for pr in procs:
            pr.start()
        walls[n] = max(results.get(timeout=600) for _ in range(n))
        for pr in procs:
            pr.join()
    return 2.0 * walls[1] / walls[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--plants", type=int, default=16)
    # default: the workload of one plant of the docs/robustness.md sweep (commissioning, every
    # scenario and kind), so the cluster's start-up is weighed against a sweep's real work
    ap.add_argument("--kinds", default="hce_commissioned,hce,hce_thesis,ikc")
    ap.add_argument("--scenarios", default="benchmark,paths,max_dynamics")
    ap.add_argument("--memory-of", default=None, help="a finished sweep directory: print its recorded peak memory")
    args = ap.parse_args()
    kinds = args.kinds.split(",")
    scenarios = args.scenarios.split(",")
    cfg = rb.load_config()
    load = os.getloadavg()
    print(f"sweep throughput: {args.plants} plants, scenarios {scenarios}, kinds {kinds}; machine load average "
          f"{load[0]:.1f} / {load[1]:.1f} (1 / 5 min) on {os.cpu_count()} cores before the run")
    rb.warm_kernels()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, workers in (("serial loop", 0), ("LocalCluster, 2 workers", 2)):
            d = Path(tmp) / name.split()[0]
            t0 = time.perf_counter()
            timing = rb.run_sweep(d, args.plants, 11, scenarios, kinds, workers=workers, cfg=cfg, stream=None)
            wall = time.perf_counter() - t0
            if workers:
                start = wall - sum(timing["plant_wall_s"]) / workers
                print(f"  (cluster start + scheduling overhead about {max(start, 0.0):.1f} s of the wall time)")
            rows, _ = rb.read_results(d)
            key = sorted((r["plant"], r["scenario"], r["kind"], round(r["min_true_n"], 9), round(r["fc_id2_pct"], 9))
                         for r in rows)
            out[name] = (wall, timing["peak_rss_bytes"], key)
            print(f"  {name:26s}: {wall:6.1f} s, {args.plants / wall * 60.0:6.2f} plants/min, "
                  f"peak memory {timing['peak_rss_bytes'] / 2**30:.2f} GiB")
    (ws, _, ks), (wp, _, kp) = out["serial loop"], out["LocalCluster, 2 workers"]
    print(f"  speed-up (plants/min, cluster / serial): {ws / wp:.2f} x  (wall includes the cluster start)")
    print(f"  same results on both: {ks == kp}")
    print(f"  parallel ceiling of this machine for this work (one plant run alone vs two at once, "
          f"2 x alone / together): {parallel_ceiling(cfg, scenarios, kinds):.2f} x")
    if args.memory_of:
        t = json.loads((Path(args.memory_of) / "timing.json").read_text())
        print(f"  recorded sweep {args.memory_of}: {t['plants_run']} plants on {t['workers']} workers in "
              f"{t['wall_s'] / 60.0:.1f} min, peak memory {t['peak_rss_bytes'] / 2**30:.2f} GiB")
    if ks != kp:
        raise SystemExit("the serial loop and the cluster computed different results")


if __name__ == "__main__":
    main()
