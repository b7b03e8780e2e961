"""The runs of the validation suite: each section's in-process lockstep runs
(:mod:`corhda_eval.closed_loop`) and their summaries (:class:`RunSummary`), and :func:`run_suite`,
which runs the selected sections and returns a :class:`SuiteResult`."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from corhda_eval.closed_loop import BenchLoop, LockstepLoop, LoopRecord, LoopSpec, Trajectory
from corhda_eval.validation.scenarios import (
    DEFAULT_CONTROLLERS,
    REFINEMENTS_OFF,
    SECTIONS,
    ValidationError,
    default_scenario_dir,
    derive_profile,
    load_yaml,
    sensitivity_changes,
    variant_spec,
)
from corhda_eval.validation.trajectories import (
    bench_motion,
    benchmark_trajectories,
    demo_trajectories,
    grid_points,
    line_trajectory,
    path_test_trajectory,
    serpentine,
    triangle_wave,
)
from corhda_kinematics.motion_laws import Polynomial345
from corhda_kinematics.robot import load_robot
from corhda_kinematics.rotation import rotation_matrix
from corhda_kinematics.winch import tension_from_torque, torque_from_following_error

# ----------------------------------------------------------------------------------------
# run summaries


@dataclass
class RunSummary:
    """Indices of one closed-loop run over its evaluation window (cables 0-based in arrays)."""

    name: str
    kind: str
    status: str
    sim_s: float
    wall_s: float
    id1: np.ndarray
    id2: np.ndarray
    id3: np.ndarray
    id4: np.ndarray
    min_true: np.ndarray
    below20_s: np.ndarray
    window_s: float
    fc: np.ndarray
    estimate_stop: tuple[float, int] | None      # (s into the window, cable index) the armed stop would trip
    faults: tuple[str, ...]
    peaks: dict[str, float] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def rtf(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("nan")

    def max_over(self, values: np.ndarray, cables: np.ndarray) -> float:
        v = np.asarray(values)[np.asarray(cables, bool)]
        return float(np.nanmax(v)) if v.size else float("nan")


def summarize(rec: LoopRecord, window: np.ndarray, name: str, kind: str, wall_s: float, status: str,
              peaks: Mapping[str, float] | None = None, source: str = "cells") -> RunSummary:
    ix = rec.indices(window, source=source)
    stop = rec.estimate_stop_row(mask=window)
    t0 = int(np.flatnonzero(window)[0]) if window.any() else 0
    est = None if stop is None else ((stop[0] - t0) * rec.period_s, stop[1])
    return RunSummary(
        name=name, kind=kind, status=status, sim_s=rec.num_ticks * rec.period_s, wall_s=wall_s,
        id1=ix.id1_n, id2=ix.id2_pct, id3=ix.id3_pct, id4=ix.id4_n, min_true=rec.min_tension(window),
        below20_s=rec.time_below(rec.f_min_n, window), window_s=float(window.sum()) * rec.period_s,
        fc=rec.fc_cables(window), estimate_stop=est, faults=tuple(r for _, r in rec.faults),
        peaks=dict(peaks or {}),
        extra={"f_des_max": float(rec.f_des[window].max()) if window.any() else float("nan"),
               "f_true_max": float(rec.f_true[window].max()) if window.any() else float("nan")})


class Log:
    """Progress lines on stderr and the per-scenario timing table."""

    def __init__(self, stream=sys.stderr, verbose: bool = True) -> None:
        self.stream, self.verbose = stream, verbose
        self.timings: list[tuple[str, str, float, float]] = []    # (section, name, sim_s, wall_s)
        self.t0 = time.perf_counter()

    def __call__(self, msg: str) -> None:
        if self.verbose:
            print(f"[{time.perf_counter() - self.t0:7.1f} s] {msg}", file=self.stream, flush=True)

    def timing(self, section: str, name: str, sim_s: float, wall_s: float) -> None:
        self.timings.append((section, name, sim_s, wall_s))


@dataclass(frozen=True)
class SuiteOptions:
    quick: bool = False
    only: tuple[str, ...] = SECTIONS
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    scenario_dir: Path | None = None
    verbose: bool = True


@dataclass
class SuiteResult:
    options: SuiteOptions
    sections: dict[str, Any]
    thesis: dict[str, Any]
    timings: list[tuple[str, str, float, float]]
    wall_s: float
    records: dict[str, Any] = field(default_factory=dict)    # kept for the plots
    configs: dict[str, Any] = field(default_factory=dict)    # the scenario files read, by name
    load_average: tuple[float, float, float] = (float("nan"),) * 3


# ----------------------------------------------------------------------------------------
# paths (Tables 5.16, 5.18-5.37) and Table 5.17


def run_path_test(cfg: Mapping[str, Any], path_id: str, test_id: str, kind: str, v: float, a: float,
                  cycles: int, log: Log, fd_f_min_n: float | None = None, profile: Any = None,
                  section: str = "paths", label: str | None = None,
                  spec_kw: Mapping[str, Any] | None = None) -> tuple[RunSummary, LoopRecord]:
    traj = path_test_trajectory(cfg, path_id, v, a, cycles)
    t0 = time.perf_counter()
    spec = LoopSpec(kind=kind, ee=cfg["ee"], profile=profile or cfg["profile"], fd_f_min_n=fd_f_min_n,
                    slack_stop=False, **dict(spec_kw or {}))
    loop = LockstepLoop(spec, start_pose=traj.poses[0])
    loop.tension_up()
    pid, status, _ = loop.run_trajectory(traj, f"test{test_id}")
    loop.hold(float(cfg.get("hold_after_s", 0.2)))
    rec = loop.record()
    wall = time.perf_counter() - t0
    s = summarize(rec, rec.window(pid), f"test {test_id}", label or kind, wall, status, traj.peaks())
    log.timing(section, f"test {test_id} {label or kind}", s.sim_s, wall)
    return s, rec


def run_paths(cfg: Mapping[str, Any], thesis: Mapping[str, Any], controllers: Sequence[str], quick: bool,
              log: Log, keep: Sequence[str] = ("11", "31", "41")) -> tuple[dict, dict]:
    legend = thesis["table_5_16"]
    cycles = int(cfg["quick"]["cycles"] if quick else cfg["cycles"])
    tests = {t: pid for pid, p in cfg["paths"].items() for t in p["tests"]}
    selected = cfg["quick"]["tests"] if quick else list(tests)
    out: dict[str, dict[str, RunSummary]] = {}
    recs: dict[str, LoopRecord] = {}
    for t in selected:
        v, a = legend[t]["v_max_mps"], legend[t]["a_max_mps2"]
        out[t] = {}
        for kind in controllers:
            s, rec = run_path_test(cfg, tests[t], t, kind, v, a, cycles, log)
            out[t][kind] = s
            if t in keep and kind in ("hce", "ikc"):
                recs[f"{t}/{kind}"] = rec
            log(f"paths: test {t} {kind:15s} {s.status:9s} FC id2 {s.max_over(s.id2, s.fc):5.1f} % "
                f"PC id2 {s.max_over(s.id2, ~s.fc):5.1f} % min f {s.min_true.min():6.1f} N "
                f"({s.sim_s:.1f} s sim, RTF {s.rtf:.1f})")
    # the IKC's homing assumption: the same tests with slack-cable homing offsets
    for t in [x for x in ("11", "31") if x in out and not quick]:
        v, a = legend[t]["v_max_mps"], legend[t]["a_max_mps2"]
        s, _ = run_path_test(cfg, tests[t], t, "ikc", v, a, cycles, log, label="ikc_slack_homed",
                             spec_kw={"ikc_homed_tensioned": False})
        out[t]["ikc_slack_homed"] = s
        log(f"paths: test {t} IKC homed slack: max id2 {np.nanmax(s.id2):.1f} %, min f {s.min_true.min():.1f} N")
    return out, recs


def run_table_5_17(cfg: Mapping[str, Any], thesis: Mapping[str, Any], quick: bool, log: Log) -> dict:
    legend = thesis["table_5_16"]
    tests = {t: pid for pid, p in cfg["paths"].items() for t in p["tests"]}
    t517 = cfg["table_5_17"]
    cycles = int(cfg["quick"]["cycles"] if quick else cfg["cycles"])
    out = {}
    for t in (t517["tests"][:1] if quick else t517["tests"]):
        v, a = legend[t]["v_max_mps"], legend[t]["a_max_mps2"]
        s, _ = run_path_test(cfg, tests[t], t, "ikc", v, a, cycles, log, fd_f_min_n=float(t517["fd_f_min_n"]),
                             section="table_5_17", label="ikc50")
        out[t] = s
        log(f"table 5.17: test {t} IKC f'_min = {t517['fd_f_min_n']} N: max id2 {np.nanmax(s.id2):.1f} %, "
            f"max id3 {np.nanmax(s.id3):.1f} %, max f_des {s.extra['f_des_max']:.0f} N")
    return out


# ----------------------------------------------------------------------------------------
# two-winch bench (Tables 5.12-5.15, Fig. 5.17)


def run_bench_case(cfg: Mapping[str, Any], kind: str, ee: str, duration: float, f_profile: Callable,
                   y_low: float, stroke: float, log: Log, name: str) -> dict[str, Any]:
    y, yd, ydd, up, dw = bench_motion(y_low, stroke, duration, float(cfg["dwell_s"]))
    t = np.arange(y.shape[0]) * 1e-3
    f_low = f_profile(t)
    t0 = time.perf_counter()
    bl = BenchLoop(kind=kind, ee=ee, profile=cfg["profile"], y_m=y_low, f_lower_n=float(f_low[0]),
                   robot=cfg["robot"], truth_every_ticks=1)
    bl.tension_up()
    pid, status = bl.run_plan(y, yd, ydd, f_low, plan_id=name)
    rec = bl.record()
    wall = time.perf_counter() - t0
    w = rec.window(pid)
    out: dict[str, Any] = {"status": status, "sim_s": rec.num_ticks * rec.period_s, "wall_s": wall}
    rows = np.flatnonzero(w)
    samp = rec.sample[rows]
    for lab, mask in (("up", up), ("dw", dw)):
        sel = np.zeros(rec.num_ticks, bool)
        sel[rows[mask[samp]]] = True
        ix = rec.indices(sel, source="true")
        err = rec.f_true[sel, 1] - rec.f_des[sel, 1]
        tau_err = np.abs(rec.tau_meas[sel] - rec.tau_des[sel])
        out[lab] = {"id1": float(ix.id1_n[1]), "id2": float(ix.id2_pct[1]), "bias_n": float(err.mean()),
                    "min_n": float(rec.f_true[sel].min()), "tau_err_nm": tau_err.mean(axis=0).tolist(),
                    "tau_des_max_nm": np.abs(rec.tau_des[sel]).max(axis=0).tolist()}
    out["record"] = rec
    log.timing("bench", name, out["sim_s"], wall)
    return out


def run_bench(cfg: Mapping[str, Any], quick: bool, log: Log) -> dict[str, Any]:
    durations = cfg["quick"]["durations_s"] if quick else cfg["durations_s"]
    forces = cfg["quick"]["constant_forces_n"] if quick else cfg["constant_forces_n"]
    y0, stroke = float(cfg["y_low_m"]), float(cfg["stroke_m"])
    res: dict[str, Any] = {"constant": {}, "ramp": {}, "fast_ramps": {}, "fast_moves": {}}
    for f in forces:
        for kind in ("hce", "hce_nofriction"):
            for T in durations:
                name = f"const{f:g}_{kind}_T{T:g}"
                r = run_bench_case(cfg, kind, "loadcell", T, lambda t, f=f: np.full(t.shape, f), y0, stroke, log, name)
                res["constant"][(f, kind, T)] = r
                log(f"bench: {f:g} N {kind:15s} T = {T:g} s: Up id1 {r['up']['id1']:.1f} N id2 {r['up']['id2']:.1f} %"
                    f" | Dw id1 {r['dw']['id1']:.1f} N id2 {r['dw']['id2']:.1f} %")
    rp = cfg["ramp"]
    for T in durations:
        r = run_bench_case(cfg, "hce", "loadcell", T,
                           lambda t: triangle_wave(t, rp["low_n"], rp["high_n"], rp["rate_nps"]), y0, stroke, log,
                           f"ramp25_T{T:g}")
        res["ramp"][T] = r
        log(f"bench: ramp {rp['rate_nps']:g} N/s T = {T:g} s: Up id2 {r['up']['id2']:.1f} % "
            f"Dw id2 {r['dw']['id2']:.1f} %")
    if not quick:
        fr = cfg["fast_ramps"]
        for rate in fr["rates_nps"]:
            r = run_bench_case(cfg, "hce", "loadcell", float(fr["duration_s"]),
                               lambda t, rate=rate: triangle_wave(t, fr["low_n"], fr["high_n"], rate), y0, stroke,
                               log, f"ramp{rate:g}")
            res["fast_ramps"][rate] = r
            log(f"bench: ramp {rate:g} N/s: Up id2 {r['up']['id2']:.1f} % Dw id2 {r['dw']['id2']:.1f} %")
        fm = cfg["fast_moves"]
        for T in fm["durations_s"]:
            r = run_bench_case(cfg, "hce", fm["ee"], float(T), lambda t: np.full(t.shape, float(fm["force_n"])),
                               float(fm["y_low_m"]), float(fm["stroke_m"]), log, f"fast_T{T:g}")
            res["fast_moves"][T] = r
            log(f"bench: fast 1.5 m in {T:g} s: FC torque error Up {r['up']['tau_err_nm'][1]:.3f} N m, "
                f"min f {min(r['up']['min_n'], r['dw']['min_n']):.1f} N")
    return res


# ----------------------------------------------------------------------------------------
# max dynamics (section 5.3.3)


def run_max_dynamics(cfg: Mapping[str, Any], quick: bool, log: Log) -> dict[str, Any]:
    runs = cfg["quick"]["runs"] if quick else cfg["runs"]
    cycles = int(cfg["quick"]["cycles"] if quick else cfg["cycles"])
    out: dict[str, Any] = {}
    for v, a in runs:
        for kind in cfg["controllers"]:
            traj = line_trajectory(cfg["start"], cfg["end"], v, a, cycles, float(cfg["jerk_fraction"]))
            t0 = time.perf_counter()
            loop = LockstepLoop(LoopSpec(kind=kind, ee=cfg["ee"], profile=cfg["profile"], slack_stop=False),
                                start_pose=traj.poses[0])
            loop.tension_up()
            pid, status, _ = loop.run_trajectory(traj, f"maxdyn{v:g}")
            loop.hold(0.2)
            rec = loop.record()
            wall = time.perf_counter() - t0
            w = rec.window(pid)
            s = summarize(rec, w, f"{v:g} m/s, {a:g} m/s^2", kind, wall, status, traj.peaks(), source="true")
            fc = s.fc
            terr = np.abs(rec.tau_meas[w] - rec.tau_des[w])
            s.extra.update(tau_err_fc_nm=float(terr[:, fc].mean()), tau_err_pc_nm=float(terr[:, ~fc].mean()),
                           tau_des_max_nm=float(np.abs(rec.tau_des[w]).max()),
                           tau_in_max_nm=float(loop.robot.winch.inertia_kgm2 * np.abs(rec.a_plan[w]).max()
                                               / loop.robot.winch.drum_radius_m),
                           cable_a_max=float(np.abs(rec.a_plan[w]).max()),
                           cable_v_max=float(np.abs(rec.v_plan[w]).max()),
                           pose_err_max_mm=float(rec.pose_error_mm(w).max()))
            out[(v, a, kind)] = s
            if kind == "hce" and (v, a) == tuple(runs[-1]):
                out["record"] = rec
            log.timing("max_dynamics", f"{v:g} {kind}", s.sim_s, wall)
            log(f"max dynamics {v:g} m/s {a:g} m/s^2 {kind}: min f {s.min_true.min():.1f} N, FC torque error "
                f"{s.extra['tau_err_fc_nm']:.3f} N m of max {s.extra['tau_des_max_nm']:.2f}")
    return out


# ----------------------------------------------------------------------------------------
# pick and place: benchmark, limits, plants, the live demo


def run_cycles(trajs: Sequence[Trajectory], phases: Sequence[np.ndarray], spec: LoopSpec, start_pose, name: str,
               log: Log, section: str) -> tuple[RunSummary, LoopRecord]:
    t0 = time.perf_counter()
    loop = LockstepLoop(spec, start_pose=start_pose)
    loop.tension_up()
    res = loop.run_sequence(trajs, prefix=f"{name}-c")
    loop.hold(0.2)
    rec = loop.record()
    wall = time.perf_counter() - t0
    w = rec.window("plan")
    status = ",".join(sorted({v[0] for v in res.values()}))
    peaks = {k: max(t.peaks()[k] for t in trajs) for k in ("v_mps", "a_mps2")}
    s = summarize(rec, w, name, spec.kind, wall, status, peaks, source="true")
    # where is the minimum: cable, phase, planned cable acceleration, FC or PC
    f = np.where(w[:, None], rec.f_true, np.inf)
    row, cab = np.unravel_index(np.argmin(f), f.shape)
    k = rec.plan[row]
    ph = phases[k][min(rec.sample[row], len(phases[k]) - 1)] if 0 <= k < len(phases) else "-"
    s.extra.update(min_cable=int(cab), min_phase=str(ph), min_a_plan=float(rec.a_plan[row, cab]),
                   min_v_plan=float(rec.v_plan[row, cab]), min_fc=bool(rec.fc[row, cab]),
                   est_min=float(rec.min_tension(w, "estimate").min()),
                   pose_err_max_mm=float(rec.pose_error_mm(w).max()) if rec.truth_index.size else float("nan"),
                   below5_s=rec.time_below(rec.stop_threshold_n, w).tolist())
    log.timing(section, f"{name} {spec.kind}", s.sim_s, wall)
    return s, rec


def run_benchmark(cfg: Mapping[str, Any], quick: bool, log: Log) -> dict[str, Any]:
    robot = load_robot("corhda")
    cycles = int(cfg["quick"]["cycles"] if quick else cfg["benchmark"]["cycles"])
    trajs, phases = benchmark_trajectories(robot, 1.0, cycles)
    out: dict[str, Any] = {}
    for kind in cfg["benchmark"]["controllers"]:
        spec = LoopSpec(kind=kind, ee=cfg["ee"], profile=cfg["profile"], slack_stop=False)
        s, _ = run_cycles(trajs, phases, spec, trajs[0].poses[0], "benchmark", log, "benchmark")
        out[kind] = s
        log(f"benchmark 0.6 s cycle {kind}: min f {s.min_true.min():.1f} N (cable {s.extra['min_cable'] + 1}, "
            f"{s.extra['min_phase']}), stop would trip: {s.estimate_stop}")
    return out


def run_limits(cfg: Mapping[str, Any], quick: bool, log: Log) -> dict[str, Any]:
    robot = load_robot("corhda")
    lim = cfg["limits"]
    times = cfg["quick"]["limits_cycle_times_s"] if quick else lim["cycle_times_s"]
    cycles = int(cfg["quick"]["cycles"] if quick else lim["cycles"])
    out: dict[str, Any] = {"runs": {}, "f_limit_n": float(lim["f_limit_n"])}
    for T in times:
        trajs, phases = benchmark_trajectories(robot, float(T) / 0.6, cycles)
        for kind in lim["controllers"]:
            spec = LoopSpec(kind=kind, ee=cfg["ee"], profile=cfg["profile"], slack_stop=False)
            s, _ = run_cycles(trajs, phases, spec, trajs[0].poses[0], f"cycle {T:g} s", log, "limits")
            out["runs"][(float(T), kind)] = s
            log(f"limits: {T:g} s ({60.0 / T:.0f}/min) {kind}: peaks {s.peaks['v_mps']:.1f} m/s "
                f"{s.peaks['a_mps2']:.0f} m/s^2, min f {s.min_true.min():.1f} N (cable {s.extra['min_cable'] + 1}, "
                f"{s.extra['min_phase']}), FC id2 {s.max_over(s.id2, s.fc):.1f} %")
    out["fastest"] = {}
    for kind in lim["controllers"]:
        ok = [T for (T, k), s in out["runs"].items() if k == kind and s.min_true.min() >= out["f_limit_n"]]
        out["fastest"][kind] = min(ok) if ok else None
    return out


def run_plants(cfg: Mapping[str, Any], quick: bool, log: Log) -> dict[str, Any]:
    """The benchmark cycle on the exact plant and on plants with one truth parameter changed."""
    robot = load_robot("corhda")
    pl = cfg["plants"]
    cycles = int(cfg["quick"]["cycles"] if quick else pl["cycles"])
    names = list(pl["profiles"])[:2] if quick else list(pl["profiles"])
    trajs, phases = benchmark_trajectories(robot, 1.0, cycles)
    out: dict[str, Any] = {"runs": {}, "kinds": list(pl["kinds"]), "profiles": {n: pl["profiles"][n] for n in names},
                           "mismatch": pl["mismatch"]}
    for name in names:
        p = pl["profiles"][name]
        prof = derive_profile(p["base"], p.get("changes") or {}, name)
        for kind in pl["kinds"]:
            spec = variant_spec(kind, ee=cfg["ee"], profile=prof, slack_stop=False)
            s, _ = run_cycles(trajs, phases, spec, trajs[0].poses[0], f"plant {name}", log, "plants")
            out["runs"][(name, kind)] = s
            log(f"plants: {name} {kind}: min f {s.min_true.min():.1f} N, FC id2 {s.max_over(s.id2, s.fc):.1f} %")
    return out


def _longest_runs(low: np.ndarray) -> np.ndarray:
    """(m,) longest run of consecutive True rows per column."""
    best = np.zeros(low.shape[1], dtype=int)
    cur = np.zeros(low.shape[1], dtype=int)
    for row in low:
        cur = np.where(row, cur + 1, 0)
        np.maximum(best, cur, out=best)
    return best


def estimate_decomposition(rec: LoopRecord, robot, window: np.ndarray, a_min: float = 50.0) -> dict[str, Any]:
    """Split the FE-based estimate error f_est - f_true over the rows of ``window`` (truth every tick):
    f_est - f_tau (FE vs the true motor torque: the drive's FE = c'_f tau only holds at constant
    speed) and f_tau - f_true (Eq. 3.1 inverted with the model's J_D and friction and the PLANNED
    v, a instead of the plant's), with f_tau = tension_from_torque(true torque)."""
    if rec.truth_index.shape[0] != rec.num_ticks:
        raise ValueError("estimate_decomposition needs truth_every_ticks = 1")
    w = window & (np.abs(rec.a_plan) >= a_min).any(axis=1)
    tau = rec.motor_torque_nm
    f_tau = tension_from_torque(robot.winch, robot.friction, tau, rec.v_plan, rec.a_plan)
    fe_tau = torque_from_following_error(robot.drive, rec.fe_act)
    rows = np.flatnonzero(w)
    e_total = (rec.f_est - rec.f_true)[rows]
    e_fe = (rec.f_est - f_tau)[rows]
    e_model = (f_tau - rec.f_true)[rows]
    a = rec.a_plan[rows]
    hi = np.abs(a) >= a_min
    slope = float(np.polyfit(a[hi], e_total[hi], 1)[0]) if hi.sum() > 10 else float("nan")
    return {"rows": int(rows.size), "a_min": a_min,
            "total_mean_abs_n": float(np.abs(e_total[hi]).mean()) if hi.any() else float("nan"),
            "fe_mean_abs_n": float(np.abs(e_fe[hi]).mean()) if hi.any() else float("nan"),
            "model_mean_abs_n": float(np.abs(e_model[hi]).mean()) if hi.any() else float("nan"),
            "total_min_n": float(e_total[hi].min()) if hi.any() else float("nan"),
            "slope_n_per_mps2": slope,
            "fe_vs_tau_nm_mean_abs": float(np.abs(fe_tau - tau)[rows][hi].mean()) if hi.any() else float("nan")}


def run_demo(cfg: Mapping[str, Any], quick: bool, log: Log) -> dict[str, Any]:
    """The live demo's cycles in process: the armed run (what faulted), disarmed sweeps, what-ifs."""
    robot = load_robot("corhda")
    d = cfg["demo"]
    picks = int(cfg["quick"]["demo_picks"] if quick else d["picks"])
    times = cfg["quick"]["demo_cycle_times_s"] if quick else d["cycle_times_s"]
    base = dict(kind="hce", ee=cfg["ee"], profile=cfg["profile"], homing=d["homing"],
                tension_ramp_s=float(d["tension_ramp_s"]))
    from corhda_control.params import controller_params

    slack_n = controller_params(robot, "hce").tension_stop_min_n     # the slack stop's threshold
    out: dict[str, Any] = {"sweep": {}, "whatif": {}, "slack_n": slack_n}
    home = np.asarray(robot.home_pose, dtype=float)
    trajs, phases = demo_trajectories(robot, int(d["seed"]), picks, 0.6, float(d["dwell_s"]), float(d["lift_m"]),
                                      int(d["publisher_count"]))
    # 1. as live: stops armed
    s, rec = run_cycles(trajs, phases, LoopSpec(**base, slack_stop=True, truth_every_ticks=1), home, "demo armed",
                        log, "demo")
    out["armed"] = s
    fault = rec.first_fault()
    if fault is not None:
        row, reason = fault
        k = rec.plan[row]
        cab = int(np.argmin(rec.f_est[row]))
        stop_row = rec.estimate_stop_row()
        i = stop_row[1] if stop_row else cab
        first = int(np.flatnonzero(rec.phase == 2)[0])
        sl = slice(max(row - 40, 0), row + 1)
        out["fault"] = {
            "reason": reason, "t_into_first_plan_s": (row - first) * rec.period_s,
            "plan": rec.plan_ids[k] if k >= 0 else None, "sample": int(rec.sample[row]),
            "phase": str(phases[k][rec.sample[row]]) if k >= 0 else "-", "cable": i,
            "f_true_at_trip": float(rec.f_true[row, i]), "f_est_at_trip": float(rec.f_est[row, i]),
            "f_des_at_trip": float(rec.f_des[row, i]), "a_plan_at_trip": float(rec.a_plan[row, i]),
            "f_true_min_before": float(rec.f_true[sl, i].min()),
            "slack_ms_before": float((rec.f_true[sl, i] <= 0.0).sum()) * rec.period_s * 1e3,
            "fc_at_trip": bool(rec.fc[row, i]),
        }
        out["fault_trace"] = {"t_ms": (np.arange(sl.start, sl.stop) - first) * rec.period_s * 1e3,
                              "f_true": rec.f_true[sl, i], "f_est": rec.f_est[sl, i], "f_des": rec.f_des[sl, i],
                              "a_plan": rec.a_plan[sl, i]}
        log(f"demo armed: {reason} at {(row - first) * rec.period_s * 1e3:.0f} ms into the first plan; "
            f"true {rec.f_true[row, i]:.1f} N, min true in the 40 ms before {rec.f_true[sl, i].min():.1f} N")
    else:
        out["fault"] = None
        log("demo armed: no fault")
    # the same with the publisher drawing demo.yaml's 20 poses (other picks): does it stop the same way?
    alt = int(d.get("demo_yaml_count", 20))
    tr_alt, ph_alt = demo_trajectories(robot, int(d["seed"]), min(picks, 3), 0.6, float(d["dwell_s"]),
                                       float(d["lift_m"]), alt)
    s_alt, rec_alt = run_cycles(tr_alt, ph_alt, LoopSpec(**base, slack_stop=True), home, f"demo armed count {alt}",
                                log, "demo")
    fa = rec_alt.first_fault()
    first_alt = np.flatnonzero(rec_alt.phase == 2)
    out["fault_alt"] = None if fa is None else {
        "count": alt, "reason": fa[1],
        "t_into_first_plan_s": (fa[0] - int(first_alt[0])) * rec_alt.period_s if first_alt.size else float("nan")}
    log(f"demo armed, publisher count {alt}: {fa}")
    # 2. disarmed sweep over the cycle time
    for T in times:
        tr, ph = (trajs, phases) if T == 0.6 else demo_trajectories(robot, int(d["seed"]), picks, float(T),
                                                                    float(d["dwell_s"]), float(d["lift_m"]),
                                                                    int(d["publisher_count"]))
        s, rec = run_cycles(tr, ph, LoopSpec(**base, slack_stop=False, truth_every_ticks=1), home,
                            f"demo {T:g} s", log, "demo")
        if T == 0.6:
            w = rec.window("plan")
            s.extra["decomposition"] = estimate_decomposition(rec, robot, w)
            s.extra["longest_est_low"] = _longest_runs(rec.f_est[w] < slack_n).tolist()
            s.extra["longest_true_low"] = _longest_runs(rec.f_true[w] < slack_n).tolist()
            s.extra["longest_est_low_true_ok"] = _longest_runs((rec.f_est[w] < slack_n)
                                                               & (rec.f_true[w] >= slack_n)).tolist()
            out["record_0.6"] = rec
        out["sweep"][float(T)] = s
        log(f"demo {T:g} s disarmed: peaks {s.peaks['v_mps']:.1f} m/s {s.peaks['a_mps2']:.0f} m/s^2, min true "
            f"{s.min_true.min():.1f} N, min estimate {s.extra['est_min']:.1f} N, stop would trip {s.estimate_stop}")
    # 2b. the same with the plant equal to the model (profile nominal): mismatch or dynamics?
    s, _ = run_cycles(trajs, phases, LoopSpec(**dict(base, profile="nominal"), slack_stop=False), home,
                      "demo 0.6 s nominal plant", log, "demo")
    out["nominal_0.6"] = s
    log(f"demo 0.6 s, nominal plant: min true {s.min_true.min():.1f} N, stop would trip {s.estimate_stop}")
    # 3. the refinements switched off one at a time and together (the thesis scheme as written)
    for T in ((0.6,) if quick else (0.6, 0.8)):
        tr, ph = (trajs, phases) if T == 0.6 else demo_trajectories(robot, int(d["seed"]), picks, float(T),
                                                                    float(d["dwell_s"]), float(d["lift_m"]),
                                                                    int(d["publisher_count"]))
        for name, kw in (*REFINEMENTS_OFF.items(), ("thesis", None)):
            spec = (LoopSpec(**dict(base, kind="hce_thesis"), slack_stop=False) if kw is None
                    else LoopSpec(**base, slack_stop=False, controller_overrides=kw))
            s, _ = run_cycles(tr, ph, spec, home, f"demo {T:g} s {name}", log, "demo")
            out["whatif"][(float(T), name)] = s
            log(f"demo without {name} {T:g} s: min true {s.min_true.min():.1f} N, FC id2 "
                f"{s.max_over(s.id2, s.fc):.1f} %, pose error max {s.extra['pose_err_max_mm']:.1f} mm")
    f_min = robot.tension.f_min_n
    clean = [T for T, s in out["sweep"].items() if s.min_true.min() >= f_min and s.estimate_stop is None]
    no_slack = [T for T, s in out["sweep"].items() if s.min_true.min() >= slack_n and s.estimate_stop is None]
    out["clean_from_s"] = min(clean) if clean else None
    out["no_slack_from_s"] = min(no_slack) if no_slack else None
    return out


# ----------------------------------------------------------------------------------------
# accuracy grid (Table 5.38)


def run_accuracy(cfg: Mapping[str, Any], quick: bool, log: Log) -> dict[str, Any]:
    robot = load_robot("corhda")
    offset = np.asarray(robot.geometry.pick_offset_m, dtype=float)
    profile = derive_profile(cfg["profile"], {"geometry_offsets_m.frame_anchors": cfg["perturbation"]["frame_anchors"]},
                             f"{cfg['profile']}+uncalibrated_frame")
    pts = serpentine(grid_points(cfg))
    ap = cfg["approach"]
    reps = int(cfg["quick"]["repetitions"] if quick else ap["repetitions"])
    if quick:
        pts = pts[:: max(len(pts) // int(cfg["quick"]["points"]), 1)][: int(cfg["quick"]["points"])]
    up = np.array([0.0, float(ap["retract_m"]), 0.0])
    law = Polynomial345()
    out: dict[str, Any] = {"points": pts, "n_points": len(pts), "repetitions": reps}
    for kind in cfg["controllers"]:
        t0 = time.perf_counter()
        o_first = np.concatenate([pts[0] - offset + up, np.zeros(3)])
        loop = LockstepLoop(LoopSpec(kind=kind, ee=cfg["ee"], profile=profile, slack_stop=False), start_pose=o_first)
        loop.tension_up()
        windows = []                        # (plan id, first sample, last sample) per approach
        for j, p in enumerate(pts):
            target = np.concatenate([p - offset, np.zeros(3)])
            above = target.copy()
            above[:3] += up
            cur = loop.held_pose
            d = float(np.linalg.norm(above[:3] - cur[:3]))
            wp, durs, marks = [cur], [], []
            if d > 1e-6:
                wp.append(above)
                durs.append(max(0.3, law.c_v * d / float(ap["transfer_v_mps"])))
            for _ in range(reps):
                wp += [target, target, above]
                durs += [float(ap["move_s"]), float(ap["dwell_s"]), float(ap["move_s"])]
            tr = Trajectory.waypoints(wp, durs, law=law)
            # sample index where each dwell ends
            bounds = np.cumsum([0] + [int(round(x / 1e-3)) for x in durs])
            first_dwell = 1 + (1 if d > 1e-6 else 0)
            for r in range(reps):
                seg = first_dwell + 3 * r          # index of the dwell segment
                end = bounds[seg + 1]
                marks.append((end - int(round(float(ap["average_s"]) / 1e-3)), end))
            pid, status, _ = loop.run_trajectory(tr, f"pt{j}")
            windows.append((pid, marks, status))
        rec = loop.record()
        wall = time.perf_counter() - t0
        meas = np.full((len(pts), reps, 3), np.nan)
        failed = [(j, status) for j, (pid, _m, status) in enumerate(windows) if pid not in rec.plan_ids]
        if failed:
            log(f"accuracy {kind}: {len(failed)} approaches did not run (point, status): {failed[:5]}")
        for j, (pid, marks, _status) in enumerate(windows):
            if pid not in rec.plan_ids:
                continue                                       # left NaN, counted in "failed"
            rows_plan = rec.window(pid)
            for r, (s0, s1) in enumerate(marks):
                sel = rows_plan & (rec.sample >= s0) & (rec.sample < s1)
                jj = rec.truth_rows(sel)
                if jj.size:
                    pose = rec.pose_true[jj]
                    p_true = pose[:, :3] + np.einsum("nij,j->ni", rotation_matrix(pose[:, 3:]), offset)
                    meas[j, r] = p_true.mean(axis=0)
        err = meas - pts[:, None, :]                           # (P, reps, 3); NaN where it did not run
        ok = np.all(np.isfinite(err), axis=(1, 2))
        err = err[ok]
        e_mean = err.mean(axis=1)                              # per point
        zeta = err.std(axis=1, ddof=0)                         # repeatability per axis
        e_abs = np.abs(err).reshape(-1, 3) * 1e3
        e_xyz = np.linalg.norm(err, axis=2).ravel() * 1e3
        z_xyz = np.linalg.norm(zeta, axis=1) * 1e3
        e_point = np.full((len(pts), 3), np.nan)
        e_point[ok] = e_mean * 1e3
        out[kind] = {
            "n_failed": int((~ok).sum()),
            "eps_max_mm": np.append(e_abs.max(axis=0), e_xyz.max()).tolist(),
            "eps_mean_mm": np.append(e_abs.mean(axis=0), e_xyz.mean()).tolist(),
            "zeta_max_mm": np.append(zeta.max(axis=0) * 1e3, z_xyz.max()).tolist(),
            "zeta_mean_mm": np.append(zeta.mean(axis=0) * 1e3, z_xyz.mean()).tolist(),
            "err_point_mm": e_point, "sim_s": rec.num_ticks * rec.period_s, "wall_s": wall,
            "min_true": float(rec.min_tension(rec.window("plan")).min()),
            "statuses": sorted({w[2] for w in windows}),
        }
        log.timing("accuracy", f"{len(pts)} points x {reps} {kind}", rec.num_ticks * rec.period_s, wall)
        log(f"accuracy {kind}: eps mean {out[kind]['eps_mean_mm'][3]:.2f} mm max {out[kind]['eps_max_mm'][3]:.2f} mm, "
            f"zeta mean {out[kind]['zeta_mean_mm'][3] * 1e3:.1f} um max {out[kind]['zeta_max_mm'][3] * 1e3:.1f} um")
    return out


# ----------------------------------------------------------------------------------------
# sensitivity


def run_sensitivity(cfg: Mapping[str, Any], paths_cfg: Mapping[str, Any], thesis: Mapping[str, Any], quick: bool,
                    log: Log) -> dict[str, Any]:
    robot = load_robot("corhda")
    legend = thesis["table_5_16"]
    tests = {t: pid for pid, p in paths_cfg["paths"].items() for t in p["tests"]}
    params = cfg["parameters"]
    chosen = cfg["tests"]
    if quick:
        q = cfg["quick"]
        chosen = q["tests"]
        params = [dict(p, values=[p["values"][0], p["values"][-1]][: int(q["values"])]) for p in params
                  if p["kind"] in q["parameters"]]
    out: dict[str, Any] = {"parameters": params, "tests": chosen, "runs": {}}
    pcfg = dict(paths_cfg, ee=cfg["ee"])
    for p in params:
        for val in p["values"]:
            prof = derive_profile(cfg["profile"], sensitivity_changes(p["kind"], val, robot, cfg["ee"]),
                                  f"{cfg['profile']}:{p['kind']}={val:g}")
            for t in chosen:
                for kind in cfg["controllers"]:
                    s, _ = run_path_test(pcfg, tests[t], t, kind, legend[t]["v_max_mps"], legend[t]["a_max_mps2"],
                                         int(cfg["cycles"]), log, profile=prof, section="sensitivity",
                                         label=kind)
                    out["runs"][(p["kind"], float(val), t, kind)] = s
            log(f"sensitivity {p['kind']} = {val:g}: " + ", ".join(
                f"{t}/{k}: FC id2 {out['runs'][(p['kind'], float(val), t, k)].max_over(out['runs'][(p['kind'], float(val), t, k)].id2, out['runs'][(p['kind'], float(val), t, k)].fc):.1f} %"  # noqa: E501
                for t in chosen for k in cfg["controllers"]))
    return out


# ----------------------------------------------------------------------------------------
# the suite


def run_suite(options: SuiteOptions, log: Log | None = None) -> SuiteResult:
    log = log or Log(verbose=options.verbose)
    bad = [s for s in options.only if s not in SECTIONS]
    if bad:
        raise ValidationError(f"--only: unknown section {bad[0]!r}; sections: {', '.join(SECTIONS)}")
    from corhda_control.params import KINDS
    badk = [k for k in options.controllers if k not in KINDS]
    if badk:
        raise ValidationError(f"--controllers: unknown controller {badk[0]!r}; kinds: {', '.join(KINDS)}")
    sdir = options.scenario_dir or default_scenario_dir()
    thesis = load_yaml("thesis_tables", sdir)
    paths_cfg = load_yaml("paths", sdir)
    configs: dict[str, Any] = {"paths": paths_cfg}
    load = os.getloadavg()
    t0 = time.perf_counter()
    sec: dict[str, Any] = {}
    recs: dict[str, Any] = {}
    q = options.quick
    if "bench" in options.only:
        configs["bench"] = load_yaml("bench", sdir)
        sec["bench"] = run_bench(configs["bench"], q, log)
    if "paths" in options.only:
        sec["paths"], recs["paths"] = run_paths(paths_cfg, thesis, options.controllers, q, log)
    if "table_5_17" in options.only:
        sec["table_5_17"] = run_table_5_17(paths_cfg, thesis, q, log)
    if "max_dynamics" in options.only:
        configs["max_dynamics"] = load_yaml("max_dynamics", sdir)
        sec["max_dynamics"] = run_max_dynamics(configs["max_dynamics"], q, log)
    pnp = load_yaml("pick_and_place", sdir) if {"benchmark", "limits", "plants", "demo"} & set(options.only) else None
    if pnp is not None:
        configs["pick_and_place"] = pnp
    if "benchmark" in options.only:
        sec["benchmark"] = run_benchmark(pnp, q, log)
    if "limits" in options.only:
        sec["limits"] = run_limits(pnp, q, log)
    if "plants" in options.only:
        sec["plants"] = run_plants(pnp, q, log)
    if "demo" in options.only:
        sec["demo"] = run_demo(pnp, q, log)
    if "accuracy" in options.only:
        configs["accuracy_grid"] = load_yaml("accuracy_grid", sdir)
        sec["accuracy"] = run_accuracy(configs["accuracy_grid"], q, log)
    if "sensitivity" in options.only:
        configs["sensitivity"] = load_yaml("sensitivity", sdir)
        sec["sensitivity"] = run_sensitivity(configs["sensitivity"], paths_cfg, thesis, q, log)
    return SuiteResult(options, sec, thesis, log.timings, time.perf_counter() - t0, recs, configs, load)
