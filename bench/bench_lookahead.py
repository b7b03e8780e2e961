#!/usr/bin/env python3
"""Set-point lookahead d and delay compensation (issue R1 build item 1): force tracking vs d.

Part 1, the two-winch bench probe (thesis 5.2, plant thesis_like, FE noise 20 counts, 1 m moves
up and down at 50 N): FC id2 of the lower cable for K_i = 200 and 500, d = 0..6 and 10, without delay
compensation and with the Smith-predictor form (the FC corrections still in flight counted in
the FE error); then the largest stable K_i factor per d (stability margin).

Part 2, CORHDA in the one lockstep harness with the drive-side SetpointQueue and round-trip
latencies drawn from a distribution (default: the PROVISIONAL lognormal of the platform notes,
``--latency FILE`` for measured round trips in seconds, ``--measure`` for the round trips of realtime demo
runs made by this invocation, SCHED_FIFO and normal scheduling with a busy core): the 100 picks/min benchmark cycle
(EE-1) and a slow path (test 11, EE-2), d = 0..6 and 10, with and without compensation: FC id2, the
minimum true tension, starved drive ticks. Prints tables; ``--markdown`` prints the section
of docs/controller.md, ``--write-doc docs/controller.md`` rewrites it there.

    . tools/env.sh && python bench/bench_lookahead.py [--quick] [--latency FILE | --measure] [--markdown]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from corhda_control.params import FIFO_LOOKAHEAD_TICKS, NORMAL_SCHEDULING_LOOKAHEAD_TICKS
from corhda_eval.closed_loop import BenchLoop, ClosedLoopError, LatencyModel, LockstepLoop, LoopSpec
from corhda_eval.metrics import masked_id2

#: 0..6, and 10: the realtime lookahead without SCHED_FIFO (corhda_control.params)
DS = (*range(7), NORMAL_SCHEDULING_LOOKAHEAD_TICKS)


def bench_probe(k_i: float, d: int, comp: str, durations=(0.5, 1.0, 2.0)) -> dict:
    """FC (lower cable) id2 over the Up and Dw moves of each duration; diverged when a cable slackens."""
    from corhda_eval.validation import bench_motion

    out = {"id2": [], "min_n": np.inf}
    for T in durations:
        y, yd, ydd, up, dw = bench_motion(0.8, 1.0, T, 0.3)
        bl = BenchLoop(kind="hce", profile="thesis_like", y_m=0.8, f_lower_n=50.0, truth_every_ticks=100,
                       lookahead_ticks=d, controller_overrides={"k_i_min": k_i, "k_i_max": k_i,
                                                                "delay_compensation": comp, "slack_stop": False})
        try:
            bl.tension_up()
        except RuntimeError:
            out["id2"].append(100.0)
            out["min_n"] = 0.0
            continue
        pid, status = bl.run_plan(y, yd, ydd, 50.0, plan_id=f"T{T:g}")
        rec = bl.record()
        w = rec.window(pid)
        out["id2"].append(float(masked_id2(rec.f_true[w], rec.f_des[w], np.ones_like(rec.fc[w]))[1]))
        out["min_n"] = min(out["min_n"], float(rec.f_true[w].min()))
    out["id2_max"] = max(out["id2"])
    out["diverged"] = bool(out["min_n"] < 5.0 or out["id2_max"] > 20.0)
    return out


MARGIN_FACTORS = (1.0, 2.0, 3.0, 4.0, 6.0)
MARGIN_DS = (0, 3, 6, NORMAL_SCHEDULING_LOOKAHEAD_TICKS)


def stable_factor(d: int, comp: str, base: float = 200.0, factors=MARGIN_FACTORS) -> float:
    """The largest K_i / 200 of ``factors`` that keeps the bench probe (T = 0.5 s) from diverging."""
    best = 0.0
    for f in factors:
        if bench_probe(base * f, d, comp, durations=(0.5,))["diverged"]:
            break
        best = f
    return best


def robot_case(scenario: str, d: int, comp: str, latency: LatencyModel) -> dict:
    from corhda_eval.validation import benchmark_trajectories, load_yaml, path_test_trajectory
    from corhda_kinematics.robot import load_robot

    if scenario == "benchmark":
        trajs, _ = benchmark_trajectories(load_robot("corhda"), 1.0, 2)
        ee = "ee1"
    else:
        paths, thesis = load_yaml("paths"), load_yaml("thesis_tables")
        leg = thesis["table_5_16"]["11"]
        trajs = [path_test_trajectory(paths, "1", leg["v_max_mps"], leg["a_max_mps2"], 1)]
        ee = "ee2"
    spec = LoopSpec(kind="hce", ee=ee, profile="thesis_like", slack_stop=False, truth_every_ticks=100,
                    lookahead_ticks=d, latency=latency, controller_overrides={"delay_compensation": comp})
    loop = LockstepLoop(spec, start_pose=trajs[0].poses[0])
    try:
        loop.tension_up()
    except ClosedLoopError as exc:          # e.g. d = 0 with any latency: every command is late
        rec = loop.record()
        return {"fc_id2": float("nan"), "min_n": float("nan"), "starved": rec.starved_ticks(), "ticks": rec.num_ticks,
                "late": rec.transport.get("late", 0), "quick_stops": rec.transport.get("quick_stops", 0),
                "failed": str(exc)}
    loop.run_sequence(trajs, prefix=scenario)
    loop.hold(0.05)
    rec = loop.record()
    w = rec.window("plan")
    fc = rec.fc[w]
    counted = fc.mean(axis=0) >= 0.1
    fc_id2 = masked_id2(rec.f_true[w], rec.f_des[w], fc)
    return {"fc_id2": float(np.nanmax(fc_id2[counted])), "min_n": float(rec.f_true[w].min()),
            "starved": rec.starved_ticks(), "ticks": rec.num_ticks, "late": rec.transport.get("late", 0),
            "quick_stops": rec.transport.get("quick_stops", 0), "failed": ""}


def recommend(rows: dict, label: str, starved_max: float = 0.005) -> int | None:
    """Smallest d whose benchmark run (with compensation) starves the drive on <= 0.5 % of the ticks
    (None: no d of DS does)."""
    for d in DS:
        r = rows.get((label, "benchmark", d, "smith"))
        if r and not r["failed"] and r["starved"] <= starved_max * r["ticks"]:
            return d
    return None


#: --measure: the realtime demo runs whose round trips are drawn, (label, SCHED_FIFO, busy core)
MEASURED_RUNS = (("SCHED_FIFO", True, False), ("normal scheduling, one busy core", False, True))


def measured_latencies(picks: int = 20) -> list[tuple[str, LatencyModel]]:
    """Round-trip distributions measured through ROS: the realtime demo graph (separate processes,
    recorder on, 100 picks/min) once per MEASURED_RUNS case; SCHED_FIFO only where allowed."""
    import tempfile

    from corhda_kinematics.robot import load_robot
    from corhda_launch.scenario import load_scenario
    from corhda_ros.ros_qos import DEFAULT_REALTIME_PRIORITY, fifo_allowed
    from corhda_testing.helpers import busy_loops
    from corhda_tools.demo import configure, default_scenario_path, run_demo

    m = load_robot("corhda").num_cables
    out = []
    with tempfile.TemporaryDirectory(prefix="bench_lookahead_") as tmp:
        for label, fifo, busy in MEASURED_RUNS:
            if fifo and not fifo_allowed():
                print(f"(skipped {label}: not allowed here)", flush=True)
                continue
            sc = configure(load_scenario(default_scenario_path()), picks=picks, mode="realtime",
                           sched_priority=DEFAULT_REALTIME_PRIORITY if fifo else 0)
            with busy_loops(1 if busy else 0):
                la = os.getloadavg()[0]
                res = run_demo(sc, Path(tmp) / f"run{len(out)}", progress=False, report=False)
            lat = LatencyModel.from_bag(res.bag, m, source=f"measured: realtime demo, {label} ({res.done}/{picks} "
                                                           f"picks, load average before {la:.2f})")
            out.append((label, lat))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="d = 0, 3, 6 only")
    ap.add_argument("--latency", default=None, help="measured round-trip samples [s] (.npy or text)")
    ap.add_argument("--measure", action="store_true",
                    help="draw the round trips measured by realtime demo runs of this invocation (MEASURED_RUNS)")
    ap.add_argument("--markdown", action="store_true", help="print the docs/controller.md section only")
    ap.add_argument("--write-doc", default=None, help="replace the generated section of this file (docs/controller.md)")
    args = ap.parse_args()
    ds = (0, 3, 6) if args.quick else DS
    t0 = time.perf_counter()
    if args.measure:
        latencies = measured_latencies()
    elif args.latency:
        latencies = [("file", LatencyModel.from_file(args.latency))]
    else:
        latencies = [("provisional", LatencyModel.provisional())]
    probe = {}
    for k_i in (200.0, 500.0):
        for comp in ("none", "smith"):
            for d in ds:
                probe[(k_i, comp, d)] = bench_probe(k_i, d, comp)
    mds = [d for d in MARGIN_DS if d in ds]
    margin = {(comp, d): stable_factor(d, comp) for comp in ("none", "smith") for d in mds}
    rows = {}
    for i, (label, latency) in enumerate(latencies):
        for scenario in ("benchmark", "slow"):
            for comp in ("none", "smith") if i == 0 else ("smith",):     # the comparison once
                for d in ds:
                    rows[(label, scenario, d, comp)] = robot_case(scenario, d, comp, latency)
    wall = time.perf_counter() - t0
    L = ["| K_i | compensation | " + " | ".join(f"d = {d}" for d in ds) + " |",
         "|---|---|" + "---|" * len(ds)]
    for k_i in (200.0, 500.0):
        for comp in ("none", "smith"):
            cells = []
            for d in ds:
                r = probe[(k_i, comp, d)]
                cells.append(f"{r['id2_max']:.2f}" + (" (diverged)" if r["diverged"] else ""))
            L.append(f"| {k_i:g} | {comp} | " + " | ".join(cells) + " |")
    M = ["| compensation | " + " | ".join(f"d = {d}" for d in mds) + " |", "|---|" + "---|" * len(mds)]
    for comp in ("none", "smith"):
        M.append(f"| {comp} | " + " | ".join(f"{margin[(comp, d)]:g}" for d in mds) + " |")
    text = ["Two-winch bench probe (plant thesis_like, FE noise 20 counts, 1 m up and down at 50 N in 0.5, "
            "1 and 2 s): the largest lower-cable FC id2 [%] over the moves; diverged = a cable below 5 N or "
            "id2 above 20 %.", "", *L, "",
            "Stability margin: the largest K_i / 200 (of " + ", ".join(f"{f:g}" for f in MARGIN_FACTORS)
            + ") at which the 0.5 s probe does not diverge.", "", *M, ""]
    recs = []
    for label, latency in latencies:
        q = latency.percentiles_ms()
        R = ["| scenario | compensation | d | FC id2 [%] | min true tension [N] | starved ticks | late commands |",
             "|---|---|---|---|---|---|---|"]
        for (lab, scenario, d, comp), r in rows.items():
            if lab != label:
                continue
            if r["failed"]:
                R.append(f"| {scenario} | {comp} | {d} | - | - | {r['starved']} of {r['ticks']} | {r['late']} "
                         "(never tensioned: the drive side starved) |")
                continue
            R.append(f"| {scenario} | {comp} | {d} | {r['fc_id2']:.2f} | {r['min_n']:.1f} | {r['starved']} of "
                     f"{r['ticks']} | {r['late']} |")
        d_rec = recommend(rows, label)
        recs.append(f"{label}: d = {d_rec}" if d_rec is not None else f"{label}: none of d = {ds[0]}..{ds[-1]}")
        text += [f"CORHDA, improved HC-e, plant thesis_like, round-trip latency {latency.source}: p50 "
                 f"{q['p50_ms']:.2f} ms, p99 {q['p99_ms']:.2f} ms, max {q['max_ms']:.2f} ms. Benchmark = two "
                 "0.6 s cycles (EE-1); slow = test 11 (EE-2).", "", *R, ""]
    text += [f"Smallest d whose benchmark run with compensation starves the drive on at most 0.5 % of the "
             f"ticks under each distribution: {'; '.join(recs)}. The harness draws each command's latency "
             "independently, so a heavy tail starves more ticks here than in the graph, where long delays come "
             "in runs (bench/bench_realtime.py measures the graph itself). The controller's realtime defaults: "
             f"d = {FIFO_LOOKAHEAD_TICKS} under SCHED_FIFO and d = {NORMAL_SCHEDULING_LOOKAHEAD_TICKS} without it "
             "(margin over the measured distributions for slow days; docs/realtime.md, Status)."]
    load = os.getloadavg()
    cmd = "python bench/bench_lookahead.py" + (" --quick" if args.quick else "") + (
        " --measure" if args.measure else "")
    text += ["", f"Generated by `{cmd}` in {wall / 60.0:.1f} min, load average {load[0]:.1f} / {load[1]:.1f} "
             f"(last minute / five minutes) on {os.cpu_count()} cores (the harness's numbers do not depend on the "
             "load: lockstep; a measured distribution does, its machine state is named with it)."]
    print("\n".join(text))
    if not args.markdown:
        print(f"\n(wall {wall:.0f} s)")
    if args.write_doc:
        path = Path(args.write_doc)
        doc = path.read_text()
        a, b = "<!-- bench_lookahead:begin -->", "<!-- bench_lookahead:end -->"
        if a not in doc or b not in doc:
            raise SystemExit(f"{path}: no {a} ... {b} section")
        head, rest = doc.split(a, 1)
        _, tail = rest.split(b, 1)
        path.write_text(head + a + "\n" + "\n".join(text) + "\n" + b + tail)


if __name__ == "__main__":
    main()
