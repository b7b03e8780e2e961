#!/usr/bin/env python3
"""Wall time of the validation suite (corhda validate) and the real-time factor per scenario.

Runs the suite (``--quick`` for the CI subset, ``--only`` sections) in one process, or reads
the results a previous ``corhda validate --save-results FILE`` pickled (``--from-results``),
and prints per scenario: simulated time (homing, tensioning, plans, holds), wall time
(including set-up: plant construction, FD along the plans, recording) and RTF = sim / wall.

Baseline measured in the same run: the bare lockstep tick (ControllerCore.tick + Plant.step
at a hold, no recording, no set-up), whose RTF is the ceiling of any scenario; the printed
"overhead" is that ceiling divided by the scenario's RTF. Prints numbers, asserts nothing.

    . tools/env.sh && python bench/bench_validation.py [--quick] [--only paths ...] [--from-results FILE]
"""

from __future__ import annotations

import argparse
import pickle
import time

import numpy as np

from corhda_drive.drive_io import DriveCommand, DriveState
from corhda_eval.closed_loop import LockstepLoop, LoopSpec
from corhda_eval.validation import SECTIONS, Log, SuiteOptions, run_suite


def bare_tick_rtf(ticks: int = 3000) -> tuple[float, float, float]:
    """(us per tick of core+plant, us of the plant alone, RTF) at a hold after tensioning."""
    loop = LockstepLoop(LoopSpec(kind="hce"))
    loop.tension_up(settle_s=0.1)
    core, plant, m = loop.core, loop.plant, loop.m
    state = loop._state
    t0 = time.perf_counter()
    for _ in range(ticks):
        cmd = core.tick(state)
        s = plant.step(DriveCommand(np.rint(cmd.position_counts).astype(np.int64),
                                          np.asarray(cmd.velocity_ff_counts_per_s, float), np.full(m, True)))
        state = DriveState.of(s)           # what the loop hands HC-e (no load cells)
    both = (time.perf_counter() - t0) / ticks
    hold = plant.hold_command()
    t0 = time.perf_counter()
    for _ in range(ticks):
        plant.step(hold)
    alone = (time.perf_counter() - t0) / ticks
    return both * 1e6, alone * 1e6, loop.period / both


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", nargs="+", choices=SECTIONS)
    ap.add_argument("--from-results", default=None)
    args = ap.parse_args()
    us_tick, us_plant, rtf_ceiling = bare_tick_rtf()
    print(f"baseline: lockstep tick {us_tick:.0f} us (plant alone {us_plant:.0f} us) -> RTF ceiling "
          f"{rtf_ceiling:.1f}")
    if args.from_results:
        with open(args.from_results, "rb") as fh:
            result = pickle.load(fh)
    else:
        opts = SuiteOptions(quick=args.quick, only=tuple(args.only) if args.only else SECTIONS, verbose=False)
        result = run_suite(opts, Log(verbose=False))
    print(f"suite ({'quick' if result.options.quick else 'full'}): {result.wall_s:.1f} s wall "
          f"({result.wall_s / 60:.1f} min), {len(result.timings)} scenarios")
    print(f"{'section':14s} {'scenario':34s} {'sim s':>8s} {'wall s':>8s} {'RTF':>6s} {'overhead':>9s}")
    per: dict[str, list[float]] = {}
    for sec, name, sim, wall in result.timings:
        rtf = sim / wall if wall > 0 else float("nan")
        print(f"{sec:14s} {name[:34]:34s} {sim:8.2f} {wall:8.2f} {rtf:6.1f} {rtf_ceiling / rtf:8.1f}x")
        a = per.setdefault(sec, [0.0, 0.0])
        a[0] += sim
        a[1] += wall
    print("per section:")
    for sec, (sim, wall) in per.items():
        print(f"  {sec:14s} sim {sim:8.1f} s wall {wall:7.1f} s RTF {sim / wall:5.1f}")
    sim = sum(v[0] for v in per.values())
    wall = sum(v[1] for v in per.values())
    print(f"  {'total':14s} sim {sim:8.1f} s wall {wall:7.1f} s RTF {sim / wall:5.1f} "
          f"(ceiling {rtf_ceiling:.1f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
