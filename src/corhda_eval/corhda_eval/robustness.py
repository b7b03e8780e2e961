"""Plant population sweep: does the controller survive the plants it does not know? (issue R3)

``corhda robustness --plants N --seed S --scenarios benchmark,paths,max_dynamics [--commission]
[--scheduler ADDRESS] --out DIR [--doc docs/robustness.md]`` samples N truth plants from the
documented distribution of ``scenarios/validation/robustness.yaml``, runs every scenario per
controller kind in the in-process lockstep harness (corhda_eval.closed_loop), and writes

- ``DIR/plants/plant_NNNN.csv``: one row per plant x scenario x kind, written as each plant
  finishes (a rerun with the same options skips the plants already there: resume);
- ``DIR/results.csv``: all rows; ``DIR/summary.json``: pass rates and distributions;
- ``DIR/*.png`` and the report (``DIR/robustness.md``, or ``--doc``): generated, nothing typed.

Robustness II (issue U4): the population draws a random disturbance wrench on the EE (sigma and
correlation time, their own random stream); ``--hard-corner`` runs the population's hard corner
instead (the worst ``hard_corner.share`` of the plants by a composite score of the corner's
parameters, weighted by the rank correlations a normal sweep computed, read from its summary,
``--corner-weights``); ``--calibrate`` adds the kind ``hce_calibrated`` (corhda calibrate over
the commissioning); every row carries the run's cost (peak and RMS motor torque, peak tension).

It runs on Dask distributed: an embedded LocalCluster on the machine's cores by default,
``--scheduler tcp://HOST:8786`` for an existing cluster (for SLURM: start one with
dask-jobqueue, e.g. ``SLURMCluster(cores=1, memory="2GB").scale(jobs=50)``, and pass its
``scheduler_address``), ``--workers 0`` for a serial loop in this process. The numba plant
kernel is compiled and cached (``cache=True``) by the client before the workers start, so
each worker loads it instead of recompiling.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from corhda_eval.parallel import map_tasks, warm_kernels
from corhda_eval.population import (
    PARAM_COLUMNS,
    RobustnessError,
    corner_score,
    flat_values,
    hard_corner_population,
    load_config,
    load_weights,
    plant_profile,
    sample_population,
)

SCENARIOS = ("benchmark", "paths", "max_dynamics")
KINDS = ("hce_calibrated", "hce_commissioned", "hce_commissioned_floor0", "hce", "hce_thesis", "ikc")
CONTROLLER_KIND = {"hce_calibrated": "hce", "hce_commissioned": "hce", "hce_commissioned_floor0": "hce", "hce": "hce",
                   "hce_thesis": "hce_thesis", "ikc": "ikc"}
#: the model each kind's controller runs: nominal (corhda.yaml), commissioned, or commissioned + self-calibrated
KIND_MODEL = {"hce_calibrated": "calibrated", "hce_commissioned": "commissioned",
              "hce_commissioned_floor0": "commissioned"}
#: controller parameters a kind changes (docs/controller.md "Pretension scheduling": the floor's cost)
KIND_OVERRIDES: dict[str, dict[str, Any]] = {"hce_commissioned_floor0": {"pretension_floor_n": 0.0}}
#: the kinds run by default (the others on request, --kinds)
DEFAULT_KINDS = ("hce_commissioned", "hce", "hce_thesis", "ikc")
POPULATIONS = ("normal", "hard-corner")
#: the cost of a run (cost_metrics): peak and RMS motor torque, peak true tension, over its plan rows
COST_COLUMNS = ("peak_torque_nm", "rms_torque_nm", "peak_tension_n")
RESULT_COLUMNS = ("plant", "scenario", "kind", "status", "passed", "min_true_n", "fc_id2_pct", "fc_id2_any_pct",
                  "pc_id2_pct",
                  "below_fmin_ms", "armed_stop_would_trip", "starved_ticks", *COST_COLUMNS, "corner_score", "wall_s")


# ----------------------------------------------------------------------------------------
# one plant


def _scenario_runs(name: str, cfg: Mapping[str, Any]):
    """(label, trajectories, ee) of a scenario."""
    from corhda_eval.validation.scenarios import load_yaml
    from corhda_eval.validation.trajectories import benchmark_trajectories, line_trajectory, path_test_trajectory
    from corhda_kinematics.robot import load_robot

    sc = cfg["scenarios"][name]
    if name == "benchmark":
        trajs, _ = benchmark_trajectories(load_robot("corhda"), 1.0, int(sc["cycles"]))
        return [("benchmark", trajs, sc["ee"])]
    if name == "paths":
        paths = load_yaml("paths")
        thesis = load_yaml("thesis_tables")
        tests = {t: pid for pid, p in paths["paths"].items() for t in p["tests"]}
        out = []
        for t in sc["tests"]:
            leg = thesis["table_5_16"][t]
            tr = path_test_trajectory(paths, tests[t], leg["v_max_mps"], leg["a_max_mps2"], int(sc["cycles"]))
            out.append((f"test{t}", [tr], sc["ee"]))
        return out
    if name == "max_dynamics":
        md = load_yaml("max_dynamics")
        v, a = sc["run"]
        tr = line_trajectory(md["start"], md["end"], float(v), float(a), int(sc["cycles"]), float(md["jerk_fraction"]))
        return [(f"max_dynamics_{v:g}", [tr], sc["ee"])]
    raise RobustnessError(f"scenario {name!r}: expected one of {SCENARIOS}")


def cost_metrics(torque_nm: np.ndarray, tension_n: np.ndarray) -> dict[str, float]:
    """The cost of a run from its rows (K, m): the peak |motor torque| of any motor, the RMS torque of
    the hottest motor (the thermal load against the rating), the peak cable tension [N m, N m, N]."""
    tau = np.asarray(torque_nm, dtype=float)
    f = np.asarray(tension_n, dtype=float)
    if tau.size == 0 or f.size == 0:
        return {"peak_torque_nm": float("nan"), "rms_torque_nm": float("nan"), "peak_tension_n": float("nan")}
    return {"peak_torque_nm": float(np.max(np.abs(tau))),
            "rms_torque_nm": float(np.sqrt(np.mean(tau * tau, axis=0)).max()), "peak_tension_n": float(np.max(f))}


def run_metrics(rec, pass_cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Pass/fail, the indices and the cost of one run over its plan rows (the cost from the plant's
    noise-free motor torque at the record's truth rows, LoopRecord.motor_torque_nm)."""
    from corhda_eval.metrics import masked_id2

    w = rec.window("plan")
    ft, fd, fc = rec.f_true[w], rec.f_des[w], rec.fc[w]
    fc_id2 = masked_id2(ft, fd, fc)
    pc_id2 = masked_id2(ft, fd, ~fc)
    min_true = float(ft.min()) if ft.size else float("nan")
    # the FC cables of the run: force-controlled for at least fc_min_share of its samples
    share = fc.mean(axis=0) if fc.size else np.zeros(fc.shape[1])
    counted = share >= float(pass_cfg["fc_min_share"])
    fc_max = float(np.nanmax(fc_id2[counted])) if np.any(np.isfinite(fc_id2[counted])) else float("nan")
    fc_all = float(np.nanmax(fc_id2)) if np.any(np.isfinite(fc_id2)) else float("nan")
    below = float(((ft < float(pass_cfg["f_min_n"])).any(axis=1)).sum() * rec.period_s * 1e3)
    cost = cost_metrics(rec.motor_torque_nm[rec.truth_rows(w)], ft)
    return {**cost, "min_true_n": min_true, "fc_id2_pct": fc_max, "fc_id2_any_pct": fc_all,
            "pc_id2_pct": float(np.nanmax(pc_id2)) if np.any(np.isfinite(pc_id2)) else float("nan"),
            "below_fmin_ms": below, "armed_stop_would_trip": rec.estimate_stop_row(mask=w) is not None,
            "starved_ticks": rec.starved_ticks(w),
            "passed": bool(min_true >= float(pass_cfg["f_min_n"]) and fc_max <= float(pass_cfg["fc_id2_max_pct"]))}


def commissioned_model(prof, model, ee: str, directory: Path | None = None, base: str = "corhda"
                       ) -> tuple[Any, dict[str, Any]]:
    """The controller's model of a plant as deployed: ``corhda commission`` on the simulated plant
    ``prof`` (drive signals only) over ``model`` (the packaged description ``base``), its overlay
    loaded back; written to ``directory/commissioned.yaml`` when given (for what builds on it: the
    calibration), else to a temporary directory. Returns the commissioned RobotDescription and plain
    data: the commissioning's wall time and each identified value's relative error against the
    plant's truth (read after the fact; the commissioning sees only drive signals)."""
    from corhda_eval.commission import commission_profile, overlay
    from corhda_kinematics.robot import load_robot

    t0 = time.perf_counter()
    result, _ = commission_profile(prof, model, ee=ee)
    wall = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(directory if directory is not None else tmp) / "commissioned.yaml"
        path.write_text(yaml.safe_dump(overlay(result, base), sort_keys=False))
        robot = load_robot(path)
    truth = {"drive.fe_per_torque_counts_per_nm": prof.drive.fe_per_torque_counts_per_nm,
             "drive.position_gain_per_s": prof.drive.position_gain_per_s,
             "winch.inertia_kgm2": prof.robot.winch.inertia_kgm2,
             "cable.axial_stiffness_n": prof.robot.cable.axial_stiffness_n,
             f"end_effectors.{ee}.mass_kg": prof.robot.ee(ee).mass_kg}
    return robot, {"wall_s": wall, "relative_error": {k: (result.get(k).value - v) / v for k, v in truth.items()}}


def run_plant(task: Mapping[str, Any]) -> dict[str, Any]:
    """All scenarios x kinds of one plant (a Dask task: plain data in, plain data out)."""
    from corhda_eval.closed_loop import ClosedLoopError, LockstepLoop, LoopSpec
    from corhda_kinematics.robot import load_robot

    t_plant = time.perf_counter()
    cfg = task["cfg"]
    plant = task["plant"]
    model = load_robot("corhda")
    prof = plant_profile(plant, cfg, model)
    kinds = list(task["kinds"])
    models = {"nominal": model}
    comm: dict[str, Any] = {}
    cal_info: dict[str, Any] = {}
    if any(KIND_MODEL.get(k) for k in kinds):
        with tempfile.TemporaryDirectory() as tmp:
            models["commissioned"], comm = commissioned_model(prof, model, cfg["scenarios"]["benchmark"]["ee"],
                                                              Path(tmp))
            if any(KIND_MODEL.get(k) == "calibrated" for k in kinds):
                cal_info = _calibrate(prof, models, Path(tmp) / "commissioned.yaml", task,
                                      f"population_{plant['index']:04d}")
    rows = []
    for scenario in task["scenarios"]:
        for label, trajs, ee in _scenario_runs(scenario, cfg):
            for kind in kinds:
                t0 = time.perf_counter()
                # truth every tick: the cost columns' motor torque (noise-free) at every period
                spec = LoopSpec(kind=CONTROLLER_KIND[kind], ee=ee, profile=prof,
                                robot=models[KIND_MODEL.get(kind, "nominal")], slack_stop=False, truth_every_ticks=1,
                                controller_overrides=KIND_OVERRIDES.get(kind, {}))
                row = {"plant": plant["index"], "scenario": label, "kind": kind,
                       "corner_score": plant.get("corner_score", float("nan"))}
                try:
                    loop = LockstepLoop(spec, start_pose=trajs[0].poses[0])
                    loop.tension_up()
                    res = loop.run_sequence(trajs, prefix=label)
                    loop.hold(0.05)
                    row["status"] = ",".join(sorted({v[0] for v in res.values()}))
                    row.update(run_metrics(loop.record(), cfg["pass"]))
                    if row["status"] != "finished":
                        row["passed"] = False
                except (ClosedLoopError, RuntimeError, ValueError) as exc:
                    row.update(status=f"error: {exc}"[:120], passed=False, min_true_n=float("nan"),
                               fc_id2_pct=float("nan"), fc_id2_any_pct=float("nan"), pc_id2_pct=float("nan"),
                               below_fmin_ms=float("nan"), armed_stop_would_trip=False, starved_ticks=0,
                               **dict.fromkeys(COST_COLUMNS, float("nan")))
                row["wall_s"] = time.perf_counter() - t0
                row.update(flat_values(plant))
                rows.append(row)
    return {"index": plant["index"], "rows": rows, "commissioning": comm, "calibration": cal_info,
            "wall_s": time.perf_counter() - t_plant, "pid": os.getpid()}


def _calibrate(prof, models: dict[str, Any], commissioned: Path, task: Mapping[str, Any], label: str
               ) -> dict[str, Any]:
    """``corhda calibrate`` on the plant over its commissioning (self-calibration: encoders at the held
    poses + the homing pose, corhda_eval.calibrate); adds ``models["calibrated"]``. A failed calibration
    leaves the kind on the commissioned model and says so (``error``)."""
    from corhda_eval import calibrate as calib

    t0 = time.perf_counter()
    ee = task["calibration"]["ee"]
    poses = np.asarray(task["calibration"]["poses"], dtype=float)
    try:
        runs = calib.collect_profile(prof, models["commissioned"], ee, poses)
        obs = calib.observations(models["commissioned"], runs, ee)
        res = calib.fit(models["commissioned"], obs)
        models["calibrated"] = calib.write_overlay(res, models["commissioned"], str(commissioned), label,
                                                   commissioned.parent / "calibrated.yaml")
    except (calib.CalibrateError, RuntimeError, ValueError) as exc:
        models["calibrated"] = models["commissioned"]
        return {"wall_s": time.perf_counter() - t0, "error": str(exc).splitlines()[0][:200]}
    geo = {}
    for m in ("commissioned", "calibrated"):
        e = calib.geometry_errors(models[m].geometry, prof.robot.geometry)
        geo[m] = {k: float(np.sqrt(np.mean(np.square(e[k])))) * 1e3 for k in ("frame", "frame_free", "radius")}
    return {"wall_s": time.perf_counter() - t0, "holds": len(runs.holds), "skipped": len(runs.skipped),
            "residual_rms_um": res.residual_rms_m * 1e6, "geometry_rms_mm": geo}


# ----------------------------------------------------------------------------------------
# the sweep


def _manifest(options: Mapping[str, Any], cfg: Mapping[str, Any]) -> dict[str, Any]:
    digest = hashlib.sha256(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest()[:16]
    man = {"plants": int(options["plants"]), "seed": int(options["seed"]),
           "scenarios": list(options["scenarios"]), "kinds": list(options["kinds"]), "population_sha": digest,
           "population": options.get("population", "normal")}
    if options.get("weights"):
        man["corner_weights"] = dict(options["weights"])
    return man


def _plant_file(out: Path, index: int) -> Path:
    return out / "plants" / f"plant_{index:04d}.csv"


def _write_plant(out: Path, result: Mapping[str, Any]) -> None:
    path = _plant_file(out, result["index"])
    tmp = path.with_suffix(".tmp")
    cols = list(RESULT_COLUMNS) + list(PARAM_COLUMNS)
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in result["rows"]:
            w.writerow(r)
    (out / "plants" / f"plant_{result['index']:04d}.json").write_text(json.dumps(
        {"commissioning": result["commissioning"], "calibration": result.get("calibration") or {},
         "wall_s": result["wall_s"], "pid": result["pid"]}))
    tmp.replace(path)                    # atomic: a plant file is complete or absent


def read_results(out: Path) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    rows, extra = [], []
    for path in sorted((out / "plants").glob("plant_*.csv")):
        with path.open() as fh:
            for r in csv.DictReader(fh):
                for k, v in r.items():
                    if k in ("plant", "starved_ticks"):
                        r[k] = int(v)
                    elif k in ("passed", "armed_stop_would_trip"):
                        r[k] = v == "True"
                    elif k not in ("scenario", "kind", "status"):
                        r[k] = float(v) if v not in ("", "nan") else float("nan")
                rows.append(r)
        side = path.with_suffix(".json")
        if side.exists():
            extra.append(json.loads(side.read_text()))
    return rows, extra


def tree_rss_bytes() -> int:
    """Resident memory of this process and all its descendants (the LocalCluster's workers)."""
    import psutil

    me = psutil.Process(os.getpid())
    total = 0
    for p in [me, *me.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.Error:
            pass
    return total


def _progress(done: int, total: int, t0: float, stream) -> None:
    width = 30
    el = time.perf_counter() - t0
    rate = done / el * 60.0 if el > 0 else 0.0
    eta = (total - done) / (rate / 60.0) if rate > 0 else float("nan")
    bar = "#" * int(width * done / max(total, 1))
    stream.write(f"\r[{bar:<{width}}] {done}/{total} plants  {rate:5.2f} plants/min  ETA {eta / 60.0:5.1f} min ")
    stream.flush()


def run_sweep(out: Path, plants: int, seed: int, scenarios: Sequence[str], kinds: Sequence[str],
              workers: int = 2, scheduler: str | None = None, cfg: Mapping[str, Any] | None = None,
              stream=sys.stderr, on_result: Callable[[dict], None] | None = None, population: str = "normal",
              weights: Mapping[str, float] | None = None) -> dict[str, Any]:
    """Run (or resume) a sweep into ``out``; returns timing of this invocation. ``population``
    "hard-corner" runs the hard corner (hard_corner_population) with the rank-correlation ``weights``."""
    cfg = dict(cfg or load_config())
    if population not in POPULATIONS:
        raise RobustnessError(f"population {population!r} is not one of {', '.join(POPULATIONS)}")
    if population == "hard-corner" and not weights:
        raise RobustnessError("the hard corner needs the rank-correlation weights of a normal sweep")
    for s in scenarios:
        if s not in SCENARIOS:
            raise RobustnessError(f"--scenarios: {s!r} is not one of {', '.join(SCENARIOS)}")
    for k in kinds:
        if k not in KINDS:
            raise RobustnessError(f"kind {k!r} is not one of {', '.join(KINDS)}")
    if plants < 1:
        raise RobustnessError("--plants: must be >= 1")
    out = Path(out)
    man = _manifest({"plants": plants, "seed": seed, "scenarios": scenarios, "kinds": kinds, "population": population,
                     "weights": weights if population == "hard-corner" else None}, cfg)
    mpath = out / "manifest.json"
    if mpath.exists():
        old = json.loads(mpath.read_text())
        if old != man:
            raise RobustnessError(f"--out {out}: holds a sweep with other options ({old}); use another directory")
    (out / "plants").mkdir(parents=True, exist_ok=True)
    mpath.write_text(json.dumps(man, indent=1))
    drawn = sample_population(cfg, plants, seed) if population == "normal" else \
        hard_corner_population(cfg, plants, seed, weights or {})
    todo = [p for p in drawn if not _plant_file(out, p["index"]).exists()]
    base: dict[str, Any] = {"cfg": cfg, "scenarios": list(scenarios), "kinds": list(kinds)}
    if todo and any(KIND_MODEL.get(k) == "calibrated" for k in kinds):
        from corhda_eval.calibrate import plan_poses
        from corhda_kinematics.robot import load_robot

        cc = cfg.get("calibration") or {}
        ee = str(cc.get("ee", "ee1"))
        poses = plan_poses(load_robot("corhda"), ee, int(cc.get("poses", 60)))
        base["calibration"] = {"ee": ee, "poses": poses.tolist()}
    tasks = [dict(base, plant=p) for p in todo]
    t0 = time.perf_counter()
    done = plants - len(todo)
    if stream is not None:
        stream.write(f"robustness: {plants} plants, {done} already done, {len(tasks)} to run "
                     f"({'serial' if workers == 0 and scheduler is None else scheduler or f'{workers} workers'})\n")
    warm_kernels()
    walls = []
    peak = [tree_rss_bytes()]
    load = [os.getloadavg()[0]]          # the machine's state beside the timing (1-min load average)

    def finish(res: dict) -> None:
        nonlocal done
        _write_plant(out, res)
        walls.append(res["wall_s"])
        peak[0] = max(peak[0], tree_rss_bytes())
        load[0] = max(load[0], os.getloadavg()[0])
        done += 1
        (out / "timing.json").write_text(json.dumps(      # kept current: an interrupted sweep still has it
            {"wall_s": time.perf_counter() - t0, "plants_run": len(walls), "plant_wall_s": walls,
             "peak_rss_bytes": int(peak[0]), "load_avg_max": load[0], "cpus": os.cpu_count(), "nice": os.nice(0),
             "workers": "serial" if workers == 0 and scheduler is None
             else (scheduler or int(workers)), "interrupted": True}))
        if on_result is not None:
            on_result(res)
        if stream is not None:
            _progress(done, plants, t0, stream)

    if tasks and workers == 0 and scheduler is None:
        for t in tasks:
            finish(run_plant(t))
    elif tasks:
        for res in map_tasks(run_plant, tasks, workers, scheduler,
                             on_submit=lambda: peak.__setitem__(0, max(peak[0], tree_rss_bytes()))):
            finish(res)
    if stream is not None:
        stream.write("\n")
    timing = {"wall_s": time.perf_counter() - t0, "plants_run": len(tasks), "plant_wall_s": walls,
              "peak_rss_bytes": int(peak[0]), "load_avg_max": load[0], "cpus": os.cpu_count(), "nice": os.nice(0),
              "workers": "serial" if workers == 0 and scheduler is None else (scheduler or int(workers))}
    if tasks:
        timing["interrupted"] = False
        (out / "timing.json").write_text(json.dumps(timing))
    elif (out / "timing.json").exists():
        timing = json.loads((out / "timing.json").read_text())
    return timing


# ----------------------------------------------------------------------------------------
# summary, plots, report


def summarize(rows: Sequence[Mapping[str, Any]], cfg: Mapping[str, Any],
              extra: Sequence[Mapping[str, Any]] = ()) -> dict[str, Any]:
    out: dict[str, Any] = {"by": {}, "plants": len({r["plant"] for r in rows})}
    groups: dict[tuple[str, str], list] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["kind"]), []).append(r)
    for (sc, kind), rs in sorted(groups.items()):
        mins = np.array([r["min_true_n"] for r in rs], dtype=float)
        ids = np.array([r["fc_id2_pct"] for r in rs], dtype=float)
        ids_any = np.array([r["fc_id2_any_pct"] for r in rs], dtype=float)
        out["by"][f"{sc}/{kind}"] = {
            "scenario": sc, "kind": kind, "runs": len(rs), "passed": int(sum(r["passed"] for r in rs)),
            "pass_rate": float(np.mean([r["passed"] for r in rs])),
            "min_true_p05_n": float(np.nanpercentile(mins, 5)), "min_true_p50_n": float(np.nanpercentile(mins, 50)),
            "min_true_worst_n": float(np.nanmin(mins)),
            "fc_id2_p50_pct": float(np.nanpercentile(ids, 50)), "fc_id2_p95_pct": float(np.nanpercentile(ids, 95)),
            "fail_min_tension": int(np.sum(mins < float(cfg["pass"]["f_min_n"]))),
            "fail_fc_id2": int(np.sum(ids > float(cfg["pass"]["fc_id2_max_pct"]))),
            "fc_id2_any_p95_pct": float(np.nanpercentile(ids_any, 95)),
            "pass_rate_any_fc": float(np.mean([r["min_true_n"] >= float(cfg["pass"]["f_min_n"])
                                               and r["fc_id2_any_pct"] <= float(cfg["pass"]["fc_id2_max_pct"])
                                               and r["status"] == "finished" for r in rs])),
            "armed_stop_would_trip": int(sum(r["armed_stop_would_trip"] for r in rs)),
            "errors": int(sum(str(r["status"]).startswith("error") for r in rs)),
            **_cost_stats(rs),
        }
    tg = cfg["targets"]
    key = f"{tg['scenario']}/{tg['kind']}"
    for name, k in (("target", key), ("target_calibrated", f"{tg['scenario']}/hce_calibrated")):
        if k in out["by"]:
            rate = out["by"][k]["pass_rate"]
            out[name] = {"key": k, "pass_rate": rate, "required": float(tg["pass_rate_min"]),
                         "met": bool(rate >= float(tg["pass_rate_min"])), "plants": out["by"][k]["runs"]}
    from corhda_kinematics.robot import load_robot

    model = load_robot("corhda")
    out["cost_limits"] = {"torque_nominal_nm": float(model.winch.torque_nominal_nm),
                          "torque_max_nm": float(model.winch.torque_max_nm), "f_max_n": float(model.tension.f_max_n)}
    cals = [e["calibration"] for e in extra if e.get("calibration")]
    if cals:
        ok = [c for c in cals if "error" not in c]
        out["calibration"] = {"plants": len(cals), "failed": len(cals) - len(ok),
                              "wall_s_p50": float(np.median([c["wall_s"] for c in cals]))}
        for m in ("commissioned", "calibrated"):
            for g in ("frame", "frame_free", "radius"):
                v = [c["geometry_rms_mm"][m][g] for c in ok]
                if v:
                    out["calibration"][f"{m}_{g}_rms_mm_p50"] = float(np.median(v))
                    out["calibration"][f"{m}_{g}_rms_mm_p95"] = float(np.percentile(v, 95))
    errs = [e["commissioning"]["relative_error"] for e in extra if e.get("commissioning")]
    if errs:
        keys = sorted(errs[0])
        out["commissioning"] = {k: {"p50_abs_pct": float(np.percentile([abs(e[k]) * 100 for e in errs], 50)),
                                    "p95_abs_pct": float(np.percentile([abs(e[k]) * 100 for e in errs], 95)),
                                    "max_abs_pct": float(np.max([abs(e[k]) * 100 for e in errs]))} for k in keys}
        out["commissioning_wall_s_p50"] = float(np.median([e["commissioning"]["wall_s"] for e in extra
                                                           if e.get("commissioning")]))
    walls = [e["wall_s"] for e in extra]
    if walls:
        out["plant_wall_s_p50"] = float(np.median(walls))
    # which sampled parameter separates the failures of the target kind (rank correlation with min tension)
    tk = [r for r in rows if f"{r['scenario']}/{r['kind']}" == key]
    if len(tk) >= 4:
        mins = np.array([r["min_true_n"] for r in tk], dtype=float)
        corr = {}
        for p in PARAM_COLUMNS:
            x = np.array([r[p] for r in tk], dtype=float)
            ok = np.isfinite(x) & np.isfinite(mins)
            if ok.sum() >= 4 and np.ptp(x[ok]) > 0:
                rx, ry = np.argsort(np.argsort(x[ok])), np.argsort(np.argsort(mins[ok]))
                corr[p] = float(np.corrcoef(rx, ry)[0, 1])
        out["rank_correlation_min_tension"] = dict(sorted(corr.items(), key=lambda kv: -abs(kv[1])))
    return out


def _cost_stats(rs: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """p50 / p95 / max over the runs of each cost column (nan when no run has it)."""
    out = {}
    for c in COST_COLUMNS:
        v = np.array([r.get(c, float("nan")) for r in rs], dtype=float)
        v = v[np.isfinite(v)]
        for q, name in ((50, "p50"), (95, "p95"), (100, "max")):
            out[f"{c}_{name}"] = float(np.percentile(v, q)) if v.size else float("nan")
    return out


def plot(rows: Sequence[Mapping[str, Any]], cfg: Mapping[str, Any], out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    tg = cfg["targets"]
    kinds = [k for k in KINDS if any(r["kind"] == k for r in rows)]
    scen = [s for s in dict.fromkeys(r["scenario"] for r in rows)]
    # distributions of the minimum true tension and of FC id2, per kind, per scenario
    fig, axes = plt.subplots(len(scen), 2, figsize=(11, 3.2 * len(scen)), squeeze=False)
    for i, sc in enumerate(scen):
        for j, (col, lim, unit) in enumerate((("min_true_n", cfg["pass"]["f_min_n"], "N"),
                                              ("fc_id2_pct", cfg["pass"]["fc_id2_max_pct"], "%"))):
            ax = axes[i, j]
            for k in kinds:
                v = np.array([r[col] for r in rows if r["scenario"] == sc and r["kind"] == k], dtype=float)
                v = v[np.isfinite(v)]
                if v.size:
                    ax.hist(v, bins=20, histtype="step", label=k)
            ax.axvline(float(lim), color="k", ls="--", lw=1)
            ax.set_title(f"{sc}: {col} [{unit}]", fontsize=9)
            ax.legend(fontsize=7)
    fig.tight_layout()
    p = out_dir / "distributions.png"
    fig.savefig(p, dpi=80)
    plt.close(fig)
    paths.append(p)
    # pass/fail of the target kind over each parameter axis
    tk = [r for r in rows if r["scenario"] == tg["scenario"] and r["kind"] == tg["kind"]]
    if tk:
        n = len(PARAM_COLUMNS)
        cols = 4
        fig, axes = plt.subplots(math.ceil(n / cols), cols, figsize=(13, 2.6 * math.ceil(n / cols)), squeeze=False)
        mins = np.array([r["min_true_n"] for r in tk], dtype=float)
        ok = np.array([r["passed"] for r in tk])
        for i, pcol in enumerate(PARAM_COLUMNS):
            ax = axes[i // cols, i % cols]
            x = np.array([r[pcol] for r in tk], dtype=float)
            ax.scatter(x[ok], mins[ok], s=8, c="tab:green", label="pass")
            ax.scatter(x[~ok], mins[~ok], s=10, c="tab:red", marker="x", label="fail")
            ax.axhline(float(cfg["pass"]["f_min_n"]), color="k", ls="--", lw=1)
            ax.set_xlabel(pcol, fontsize=8)
            ax.set_ylabel("min true tension [N]", fontsize=7)
            ax.tick_params(labelsize=7)
        for j in range(n, axes.size):
            axes.flat[j].axis("off")
        axes[0, 0].legend(fontsize=7)
        fig.suptitle(f"{tg['kind']} on {tg['scenario']}: pass / fail over the sampled parameters", fontsize=10)
        fig.tight_layout()
        p = out_dir / "parameter_axes.png"
        fig.savefig(p, dpi=80)
        plt.close(fig)
        paths.append(p)
    return paths


def _pct(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{100.0 * x:.1f} %"


def _f(x: float, nd: int = 1) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.{nd}f}"


def write_report(summary: Mapping[str, Any], cfg: Mapping[str, Any], plots: Sequence[Path], path: Path,
                 timing: Mapping[str, Any] | None = None, command: str = "") -> Path:
    """docs/robustness.md: every number from the sweep's results or the population file."""
    rel = [os.path.relpath(p, path.parent) for p in plots]
    L = ["# Robustness: the controller on plants it does not know", "",
         f"Generated by `{command or 'corhda robustness'}` (corhda_eval/robustness.py) from the sweep's "
         "results; do not edit by hand. The population, the scenarios, the pass rule and the target are "
         "`scenarios/validation/robustness.yaml`.", ""]
    planned = summary.get("planned_plants", summary["plants"])
    partial = ([f"The sweep holds {summary['plants']} of the {planned} sampled plants: it was stopped before the "
                "rest finished (rerunning the same command resumes it); the plants it holds are the first ones "
                "to finish, not a selection by result.", ""] if summary["plants"] < planned else [])
    L += ["## Population", "", *partial,
          f"{summary['plants']} truth plants, each the base profile `{cfg.get('base_profile', 'nominal')}` "
          "(truth = model) with these independent draws (the controller's model is `corhda.yaml` unless "
          "commissioned):", "", "| parameter | distribution | profile key | why |", "|---|---|---|---|"]
    for name, spec in cfg["population"].items():
        d = spec["dist"]
        if d in ("uniform", "loguniform"):
            dist = f"{d} [{spec['low']:g}, {spec['high']:g}]"
        else:
            dist = f"normal, sigma {spec['value']:g}"
        if spec.get("per_cable"):
            dist += ", per cable"
        L.append(f"| `{name}` | {dist} | `{spec['key']}` | {spec['reason']} |")
    streams = [n for n, spec in cfg["population"].items() if spec.get("stream")]
    L += ["", "Fixed: " + ", ".join(f"`{k}` = {v}" for k, v in (cfg.get("fixed") or {}).items()) + ". "
          "Each plant has its own noise seed."
          + (f" {', '.join(f'`{n}`' for n in streams)} come from their own random stream per plant, so that "
             "every other draw of a plant is the one it had before they were added." if streams else ""), ""]
    corner = summary.get("corner")
    if not corner and (cfg.get("hard_corner") or {}).get("parameters"):
        L += [f"Its hard corner (the worst {_pct(float(cfg['hard_corner'].get('share', 0.1)))} by a composite score "
              f"of {', '.join(f'`{n}`' for n in cfg['hard_corner']['parameters'])}, weighted by this sweep's rank "
              "correlations) is `corhda robustness --hard-corner`, reported in the same format "
              "(docs/robustness/hard_corner*.md).", ""]
    if corner:
        L += ["### The hard corner", "",
              f"These {summary['plants']} plants are the population's hard corner: of the first {corner['pool']} "
              f"plants of the population above (seed {corner['seed']}, the plants a normal sweep of that size runs, "
              f"each keeping its index), the {_pct(corner['share'])} with the highest composite score "
              "-sum_p rho_p (q_p - 1/2), q_p the plant's quantile of parameter p in its distribution (its expected "
              "rank) and rho_p the Spearman rank correlation of the minimum true tension with p that the normal "
              f"sweep computed (target kind, `{corner['weights_source']}`; the tool reads it, nothing is typed): "
              "a parameter that correlates positively with the minimum tension scores where it is low. Selected: "
              f"score >= {corner['score_min']:.3f} (pool median {corner['pool_score_p50']:.3f}).", "",
              "| parameter | rho (normal sweep) | the corner's side | corner: min / p50 / max | population range |",
              "|---|---|---|---|---|"]
        for n, w in corner["weights"].items():
            spec = cfg["population"][n]
            r = corner["ranges"][n]
            L.append(f"| `{n}` | {w:+.2f} | {'low' if w > 0 else 'high'} | {r[0]:.4g} / {r[1]:.4g} / {r[2]:.4g} | "
                     f"{spec['low']:g} - {spec['high']:g} |")
        L.append("")
    L += ["## Pass rule and kinds", "",
          f"A run passes when every true tension of its plan stays at or above {cfg['pass']['f_min_n']:g} N "
          f"and the FC id2 (Eq. 5.2 per cable over the samples where that cable is force-controlled, the "
          f"largest over the FC cables of the run, i.e. those force-controlled for at least "
          f"{100 * cfg['pass']['fc_min_share']:g} % of its samples) is at most "
          f"{cfg['pass']['fc_id2_max_pct']:g} %, and the plan finished. {cfg['pass']['fc_min_share_reason']} "
          "The column \"pass rate, every FC cable\" counts instead every cable that was force-controlled at "
          "any sample.", ""]
    ran = {b["kind"] for b in summary["by"].values()}
    L += [f"- `{k}`: {v}" for k, v in cfg["kinds"].items() if k in ran]
    lim = summary.get("cost_limits") or {}
    L += ["", "## Pass rates and cost", "",
          "Cost columns, over the plan's rows, from the plant's noise-free motor torque at every period: the peak "
          "|torque| of any motor and the RMS torque of the hottest motor (its thermal load), against the rated "
          f"{_f(lim.get('torque_nominal_nm'), 1)} N m (peak {_f(lim.get('torque_max_nm'), 1)} N m); the peak true "
          f"tension against f_max = {_f(lim.get('f_max_n'), 0)} N. p50 / max over the plants.", "",
          "| scenario | kind | plants | pass rate | pass rate, every FC cable | "
          "min tension p05 / p50 / worst [N] | FC id2 p50 / p95 [%] | fails on tension / on id2 | "
          "armed stop would trip | peak torque [N m] | RMS torque [N m] | peak tension [N] |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for _, b in summary["by"].items():
        L.append(f"| {b['scenario']} | `{b['kind']}` | {b['runs']} | {_pct(b['pass_rate'])} | "
                 f"{_pct(b['pass_rate_any_fc'])} | "
                 f"{_f(b['min_true_p05_n'])} / {_f(b['min_true_p50_n'])} / {_f(b['min_true_worst_n'])} | "
                 f"{_f(b['fc_id2_p50_pct'])} / {_f(b['fc_id2_p95_pct'])} | {b['fail_min_tension']} / "
                 f"{b['fail_fc_id2']} | {b['armed_stop_would_trip']} | "
                 f"{_f(b.get('peak_torque_nm_p50'), 2)} / {_f(b.get('peak_torque_nm_max'), 2)} | "
                 f"{_f(b.get('rms_torque_nm_p50'), 2)} / {_f(b.get('rms_torque_nm_max'), 2)} | "
                 f"{_f(b.get('peak_tension_n_p50'), 0)} / {_f(b.get('peak_tension_n_max'), 0)} |")
    L.append("")
    for name in ("target", "target_calibrated"):
        tg = summary.get(name)
        if tg:
            L += [f"Target (issues R3, U4): `{tg['key']}` passes at least {_pct(tg['required'])} of the "
                  f"{'hard corner' if corner else 'population'}. Measured on {tg['plants']} plants: "
                  f"{_pct(tg['pass_rate'])}, target {'met' if tg['met'] else 'NOT met'}.", ""]
    rc = summary.get("rank_correlation_min_tension")
    if rc:
        L += ["Spearman rank correlation of the target kind's minimum true tension with each sampled parameter "
              "(the strongest first):", "", "| parameter | rank correlation |", "|---|---|"]
        L += [f"| `{k}` | {v:+.2f} |" for k, v in rc.items()]
        L.append("")
    ca = summary.get("calibration")
    if ca:
        L += ["## Self-calibration over the population", "",
              f"`hce_calibrated` runs on the commissioning overlay self-calibrated on the plant (`corhda calibrate`: "
              f"{ca.get('poses', '?')} held poses, encoders + the homing pose, no external instrument; "
              f"docs/calibration.md): {ca['plants']} plants, {ca['failed']} failed (those run on the commissioned "
              f"model), median {_f(ca['wall_s_p50'], 0)} s per plant. Geometry error against the plant's truth, rms "
              "over the cables, p50 / p95:", "",
              "| model | frame anchors, world [mm] | frame anchors, gauge-free [mm] | pulley radii [mm] |",
              "|---|---|---|---|"]
        for m in ("commissioned", "calibrated"):
            L.append(f"| {m} | " + " | ".join(
                f"{_f(ca.get(f'{m}_{g}_rms_mm_p50'), 3)} / {_f(ca.get(f'{m}_{g}_rms_mm_p95'), 3)}"
                for g in ("frame", "frame_free", "radius")) + " |")
        L.append("")
    if summary.get("commissioning"):
        L += ["## Commissioning accuracy over the population", "",
              "Identified value against the plant's truth (read by the evaluation after the fact; the "
              "commissioning sees only drive signals), |relative error|:", "",
              "| parameter | p50 | p95 | max |", "|---|---|---|---|"]
        for k, v in summary["commissioning"].items():
            L.append(f"| `{k}` | {_f(v['p50_abs_pct'], 2)} % | {_f(v['p95_abs_pct'], 2)} % | "
                     f"{_f(v['max_abs_pct'], 2)} % |")
        L.append("")
    L += ["## Plots", ""] + [f"![{Path(p).stem}]({p})" for p in rel] + [""]
    L += ["## Run", "",
          "`corhda robustness --plants N --seed S --scenarios benchmark,paths,max_dynamics --commission [--calibrate] "
          "[--hard-corner [--corner-weights SUMMARY]] --out DIR [--doc docs/robustness.md]` runs on an embedded Dask "
          "LocalCluster (`--workers`, one thread per worker "
          "process; `--workers 0`: a serial loop). For an existing cluster pass `--scheduler tcp://HOST:8786`. On "
          "SLURM start the workers with dask-jobqueue (`pip install dask-jobqueue`, not a dependency of the "
          "project): `cluster = SLURMCluster(cores=1, processes=1, memory=...); cluster.scale(jobs=...)`, then "
          "`--scheduler cluster.scheduler_address`; every worker needs this workspace (`. tools/env.sh`). Each "
          "plant's rows are written to `DIR/plants/` when it finishes; rerunning the same command resumes. The "
          "numba plant kernel is compiled once by the client and loaded from its cache by the workers.", ""]
    if summary.get("plant_wall_s_p50") is not None:
        L.append(f"- wall time per plant (median, one worker, all scenarios and kinds): "
                 f"{_f(summary['plant_wall_s_p50'])} s"
                 + (f", of which commissioning {_f(summary['commissioning_wall_s_p50'])} s"
                    if summary.get("commissioning_wall_s_p50") is not None else ""))
    if timing:
        peak = timing.get("peak_rss_bytes")
        L.append(f"- sweep: {timing['plants_run']} plants in {_f(timing['wall_s'] / 60.0)} min on "
                 f"{timing['workers']} {'worker(s) of a LocalCluster' if isinstance(timing['workers'], int) else ''}"
                 + (f", peak resident memory of the client and its workers {_f(peak / 2**30, 2)} GiB" if peak
                    else ", peak memory not recorded by this sweep (bench/bench_robustness.py measures it)")
                 + (f"; machine load average (1 min) at most {_f(timing['load_avg_max'], 2)} on "
                    f"{timing.get('cpus')} cores during the sweep" if timing.get("load_avg_max") is not None else "")
                 + (f" (a shared machine; the sweep at nice {timing['nice']})" if timing.get("nice") is not None
                    else "")
                 + (f"; {timing['note']}" if timing.get("note") else ""))
    L.append("")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(L))
    return path


def corner_summary(rows: Sequence[Mapping[str, Any]], cfg: Mapping[str, Any], plants: int, seed: int,
                   weights: Mapping[str, float], source: str) -> dict[str, Any]:
    """How the hard corner was selected, and where its plants lie on the corner's axes."""
    share = float((cfg.get("hard_corner") or {}).get("share", 0.1))
    pool = sample_population(cfg, int(math.ceil(plants / share - 1e-9)), seed)
    scores = np.array([corner_score(p, cfg, weights) for p in pool])
    chosen = {int(r["plant"]): r for r in rows}
    ranges = {}
    for n in weights:
        v = np.array([r[n] for r in chosen.values()], dtype=float)
        ranges[n] = [float(v.min()), float(np.median(v)), float(v.max())]
    sel = np.array([r["corner_score"] for r in chosen.values()], dtype=float)
    return {"weights": dict(weights), "weights_source": source, "share": share, "pool": len(pool), "seed": int(seed),
            "score_min": float(np.nanmin(sel)), "pool_score_p50": float(np.median(scores)), "ranges": ranges}


def finalize(out: Path, cfg: Mapping[str, Any], doc: Path | None, timing=None, command: str = "",
             weights_source: str = "") -> dict:
    rows, extra = read_results(out)
    if not rows:
        raise RobustnessError(f"{out}: no results")
    cols = list(RESULT_COLUMNS) + list(PARAM_COLUMNS)
    with (out / "results.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in sorted(rows, key=lambda r: (r["plant"], r["scenario"], r["kind"])):
            w.writerow(r)
    summary = summarize(rows, cfg, extra)
    man = out / "manifest.json"
    summary["population"] = "normal"
    if man.exists():
        mf = json.loads(man.read_text())
        summary["planned_plants"] = int(mf["plants"])
        summary["population"] = mf.get("population", "normal")
        if summary["population"] == "hard-corner":
            summary["corner"] = corner_summary(rows, cfg, int(mf["plants"]), int(mf["seed"]), mf["corner_weights"],
                                               weights_source or "a normal sweep's summary.json")
    if summary.get("calibration"):
        summary["calibration"]["poses"] = int((cfg.get("calibration") or {}).get("poses", 60))
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    report = doc or (out / "robustness.md")
    plots_dir = report.parent / (report.stem if doc else "plots")
    if doc:                                  # beside the document: the hard corner's weights come from here
        plots_dir.mkdir(parents=True, exist_ok=True)
        (plots_dir / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True))
    plots = plot(rows, cfg, plots_dir)
    write_report(summary, cfg, plots, report, timing, command)
    return summary


def _command(args: argparse.Namespace) -> str:
    """The command line of the sweep as the report quotes it: the options that decide its results,
    the output directory as DIR (a scratch place of whoever ran it) and the document relative to
    the working directory when it lies below it."""
    parts = ["corhda robustness", f"--plants {args.plants}", f"--seed {args.seed}"]
    parts.append("--scheduler ADDRESS" if args.scheduler else f"--workers {args.workers}")
    if args.commission:
        parts.append("--commission")
    if getattr(args, "calibrate", False):
        parts.append("--calibrate")
    if getattr(args, "hard_corner", False):
        parts.append("--hard-corner")
        if getattr(args, "corner_weights", None):
            parts.append("--corner-weights " + _relative(args.corner_weights))
    parts.append(f"--scenarios {args.scenarios}")
    if args.kinds:
        parts.append(f"--kinds {args.kinds}")
    if args.population:
        parts.append("--population FILE")
    parts.append("--out DIR")
    if args.doc:
        parts.append(f"--doc {_relative(args.doc)}")
    return " ".join(parts)


def _relative(path: str | Path) -> str:
    """A path as the report quotes it: relative to the working directory when below it, else FILE."""
    p = Path(path).resolve()
    try:
        return p.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return "FILE"


def _cmd(args: argparse.Namespace) -> int:
    try:
        scen = [s.strip() for s in args.scenarios.split(",") if s.strip()]
        if args.calibrate and not args.commission:
            raise RobustnessError("--calibrate calibrates over the commissioning: give --commission too")
        kinds = [k.strip() for k in args.kinds.split(",") if k.strip()] if args.kinds else \
            ([k for k in KINDS if k in DEFAULT_KINDS or (k == "hce_calibrated" and args.calibrate)]
             if args.commission else [k for k in DEFAULT_KINDS if k not in KIND_MODEL])
        for k in kinds:
            if KIND_MODEL.get(k) == "calibrated" and not args.calibrate:
                raise RobustnessError(f"kind {k} needs --commission --calibrate")
            if KIND_MODEL.get(k) and not args.commission:
                raise RobustnessError(f"kind {k} needs --commission")
        cfg = load_config(Path(args.population) if args.population else None)
        weights, source = (None, "")
        if args.hard_corner:
            weights, source = load_weights(cfg, Path(args.corner_weights) if args.corner_weights else None)
            source = _relative(source)
        timing = run_sweep(Path(args.out), args.plants, args.seed, scen, kinds, workers=args.workers,
                           scheduler=args.scheduler, cfg=cfg, weights=weights,
                           population="hard-corner" if args.hard_corner else "normal")
        summary = finalize(Path(args.out), cfg, Path(args.doc) if args.doc else None, timing, _command(args),
                           weights_source=source)
    except (RobustnessError, OSError) as exc:
        print(f"corhda robustness: {exc}", file=sys.stderr)
        return 2
    for key, b in summary["by"].items():
        print(f"{key}: pass {b['passed']}/{b['runs']} ({_pct(b['pass_rate'])}), min tension p05 "
              f"{_f(b['min_true_p05_n'])} N, FC id2 p95 {_f(b['fc_id2_p95_pct'])} %, peak / RMS torque max "
              f"{_f(b['peak_torque_nm_max'], 2)} / {_f(b['rms_torque_nm_max'], 2)} N m, peak tension max "
              f"{_f(b['peak_tension_n_max'], 0)} N")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robustness", help="sweep a population of truth plants (Dask) and report pass rates")
    p.add_argument("--plants", type=int, default=20, help="number of sampled truth plants")
    p.add_argument("--seed", type=int, default=1, help="population seed")
    p.add_argument("--scenarios", default="benchmark", help=f"comma-separated: {','.join(SCENARIOS)}")
    p.add_argument("--kinds", default=None, help=f"comma-separated subset of {','.join(KINDS)}")
    p.add_argument("--commission", action="store_true",
                   help="commission every plant (corhda commission) and add the kind hce_commissioned")
    p.add_argument("--calibrate", action="store_true",
                   help="self-calibrate every plant over its commissioning (corhda calibrate): kind hce_calibrated")
    p.add_argument("--hard-corner", action="store_true",
                   help="run the population's hard corner (the worst share by the composite score) instead")
    p.add_argument("--corner-weights", default=None,
                   help="a normal sweep's summary.json, its rank correlations (default docs/robustness/summary.json)")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster workers (0: serial, in this process)")
    p.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler (tcp://HOST:8786)")
    p.add_argument("--population", default=None, help="population YAML (default scenarios/validation/robustness.yaml)")
    p.add_argument("--out", required=True, help="output directory (resumable)")
    p.add_argument("--doc", default=None, help="write the report here too (e.g. docs/robustness.md)")
    p.set_defaults(handler=_cmd)
