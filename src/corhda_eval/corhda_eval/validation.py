"""Validation suite against thesis chapter 5 (issue S7): scenarios -> closed-loop runs -> indices -> report.

Every run is an in-process lockstep loop (:mod:`corhda_eval.closed_loop`) of the
corhda_hw_sim plant under a declared mismatch profile and the corhda_control core; the
scenarios are the YAML files of ``scenarios/validation/`` (geometry the thesis only draws is
written down there as assumptions), the thesis numbers compared against are in
``scenarios/validation/thesis_tables.yaml`` (each table cited). Sections:

``bench``         two-winch bench, Tables 5.12-5.15 and the fast moves of Fig. 5.17
``paths``         CORHDA paths 1-5, Table 5.16 tests, Tables 5.18-5.37 (HC-e, IKC, variants)
``table_5_17``    IKC with f'_min = 50 N on tests 31, 32
``max_dynamics``  EE-1 on the symmetry plane, 6.8/153 -> 8.8/255 (section 5.3.3)
``benchmark``     the 100 picks/min cycle (planner.benchmark_cycle, EE-1)
``limits``        the benchmark cycle scaled in time: fastest cycle with every cable >= 20 N
``demo``          the live demo's cycles in process: the "cable 6 slack or broken" stop
``accuracy``      the 71-point grid, 3 repetitions, Table 5.38
``sensitivity``   cable EA, pulley radius, EE inertia, friction, stiction, J_D

``run_suite(options)`` runs the selected sections and returns a :class:`SuiteResult`;
``write_report(result, path)`` writes docs/validation.md and the PNGs. The command line is
``corhda validate`` (:mod:`corhda_tools.validation_cli`).
"""

from __future__ import annotations

import copy
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from corhda_eval.closed_loop import BenchLoop, LockstepLoop, LoopRecord, LoopSpec, Trajectory
from corhda_hw_sim.profiles import PlantProfile, parse_profile, resolve_profile_path
from corhda_kinematics import schema
from corhda_kinematics.motion_laws import BENCH_LAW, DoubleS, Polynomial345
from corhda_kinematics.planner import (
    BENCHMARK_PLACE_P,
    PHASES,
    PlanState,
    benchmark_cycle,
    benchmark_law,
    plan_pick_and_place,
)
from corhda_kinematics.quaternion import matrix_from_quaternion
from corhda_kinematics.robot import load_robot
from corhda_kinematics.rotation import rotation_matrix, rotation_to_euler
from corhda_kinematics.winch import tension_from_torque, torque_from_following_error
from corhda_vision.vision import sample_pick_poses

#: the improved HC-e with one of its refinements switched back to the thesis's term
REFINEMENTS_OFF = {"model_ff": {"velocity_feedforward": "cable_rate"}, "fc_ff": {"fc_fe_feedforward": False},
                   "drum_inertia": {"inertia_feedforward": "cable"}}

SECTIONS = ("bench", "paths", "table_5_17", "max_dynamics", "benchmark", "limits", "plants", "demo", "accuracy",
            "sensitivity")
#: controllers of the paths section (thesis: HC-e vs IKC; the others have no thesis column)
DEFAULT_CONTROLLERS = ("hce", "ikc", "hce_thesis", "hce_nofriction", "hcf", "hctau")
KIND_LABEL = {"hce": "HC-e", "hce_thesis": "HC-e (thesis scheme)", "hce_nofriction": "HC-e (tau_F = 0)", "ikc": "IKC",
              "ikc_rigid": "IKC (rigid)", "hcf": "HC-f", "hctau": "HC-tau", "ikc50": "IKC f'_min = 50 N",
              "ikc_slack_homed": "IKC (slack-homed)", "hce_before_r3": "HC-e before R3"}
#: variants that are a kind with overrides: label -> (kind, overrides)
VARIANTS = {"hce_before_r3": ("hce", {"inertia_feedforward": "cable", "stretch_smoothing_s": 0.0,
                                      "pretension_margin_n": 0.0, "lookahead_ticks": 0, "tension_estimate": "fe"})}


def variant_spec(label: str, **spec: Any) -> LoopSpec:
    """A LoopSpec for a kind or a named variant (VARIANTS)."""
    kind, over = VARIANTS.get(label, (label, {}))
    merged = dict(over, **dict(spec.pop("controller_overrides", {}) or {}))
    return LoopSpec(kind=kind, controller_overrides=merged, **spec)


def repo_root() -> Path:
    return Path(__file__).resolve().parents[3]


def default_scenario_dir() -> Path:
    return repo_root() / "scenarios" / "validation"


class ValidationError(ValueError):
    """A malformed scenario or option (the message names it)."""


def load_yaml(name: str, directory: Path | None = None) -> dict[str, Any]:
    """A validation scenario file (a mapping; its sections are read by key where they are used)."""
    path = (directory or default_scenario_dir()) / f"{name}.yaml"
    data = schema.read_yaml(path, "scenario file", ValidationError)
    return schema.check(schema.Map(other=schema.Value()), data, ValidationError, str(path))


# ----------------------------------------------------------------------------------------
# plant profiles derived from a base profile (sensitivity, accuracy perturbation)


def derive_profile(base: str, changes: Mapping[str, Any], name: str) -> PlantProfile:
    """The base profile's YAML with dotted keys set (e.g. ``robot_overrides.cable.axial_stiffness_n``,
    ``friction.scale``, ``geometry_offsets_m.frame_anchors``), validated by corhda_hw_sim."""
    path = resolve_profile_path(base)
    raw = copy.deepcopy(yaml.safe_load(path.read_text()))
    for dotted, value in changes.items():
        node = raw
        parts = dotted.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ValidationError(f"{dotted}: {p} is not a mapping in profile {base!r}")
        node[parts[-1]] = value
    raw["name"] = name
    return parse_profile(raw, source=str(path))


# ----------------------------------------------------------------------------------------
# trajectories of the scenarios


def line_trajectory(start, end, v_max: float, a_max: float, cycles: int, jerk_fraction: float,
                    period_s: float = 1e-3) -> Trajectory:
    """Back and forth ``cycles`` times between two poses; each stroke is the double-S whose
    peaks on this stroke are exactly v_max and a_max (DoubleS.from_peaks), rest to rest."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    h = float(np.linalg.norm(b[:3] - a[:3]))
    law, duration = DoubleS.from_peaks(h, v_max, a_max, jerk_fraction=jerk_fraction)
    wp = [a] + [b, a] * int(cycles)
    return Trajectory.waypoints(wp, duration, law=law, period_s=period_s)


def ellipse_trajectory(centre, semi_axes_xz, revolutions: float, law: DoubleS, v_max: float,
                       period_s: float = 1e-3) -> Trajectory:
    """Horizontal ellipse x = cx - a_x cos(phi), z = cz + a_z sin(phi), R = I, with
    phi = 2 pi revolutions s(t/T) for one double-S; T so that the peak speed is v_max."""
    cx, cy, cz = (float(c) for c in centre)
    ax, az = (float(s) for s in semi_axes_xz)
    total = 2.0 * math.pi * float(revolutions)
    # peak speed = max|p'(phi)| * phi_dot_max, max|p'(phi)| = max(ax, az)
    n = int(round(max(ax, az) * total * law.c_v / v_max / period_s))
    duration = n * period_s                       # whole periods: samples and derivatives agree
    prof = law.evaluate(np.arange(n + 1) / n)
    phi, dphi, ddphi = total * prof.s, total * prof.ds / duration, total * prof.dds / duration**2
    c, s = np.cos(phi), np.sin(phi)
    poses = np.zeros((n + 1, 6))
    twist = np.zeros((n + 1, 6))
    accel = np.zeros((n + 1, 6))
    poses[:, 0], poses[:, 1], poses[:, 2] = cx - ax * c, cy, cz + az * s
    twist[:, 0], twist[:, 2] = ax * s * dphi, az * c * dphi
    accel[:, 0] = ax * c * dphi**2 + ax * s * ddphi
    accel[:, 2] = -az * s * dphi**2 + az * c * ddphi
    return Trajectory(poses, twist, accel, period_s)


def path_test_trajectory(cfg: Mapping[str, Any], path_id: str, v_max: float, a_max: float,
                         cycles: int) -> Trajectory:
    p = cfg["paths"][path_id]
    if p["type"] == "line":
        return line_trajectory(p["start"], p["end"], v_max, a_max, cycles, float(cfg["jerk_fraction"]))
    if p["type"] == "ellipse":
        law = DoubleS(float(p["law"]["t_a"]), float(p["law"]["t_j"]))
        revs = float(p["revolutions"]) * cycles / float(cfg["cycles"])
        return ellipse_trajectory(p["centre"], p["semi_axes_xz_m"], revs, law, v_max)
    raise ValidationError(f"paths.{path_id}.type: expected line or ellipse, got {p['type']!r}")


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


def triangle_wave(t: np.ndarray, low: float, high: float, rate: float) -> np.ndarray:
    """low -> high -> low ... at +-rate [N/s], starting at low going up."""
    span = high - low
    period = 2.0 * span / rate
    ph = np.mod(t, period) * rate
    return low + np.where(ph <= span, ph, 2.0 * span - ph)


def bench_motion(y_low: float, stroke: float, duration: float, dwell: float, period: float = 1e-3):
    """dwell, Up (BENCH_LAW), dwell, Dw, dwell -> (y, y_dot, y_ddot, up mask, down mask) per sample."""
    n = int(round(duration / period))
    nd = int(round(dwell / period))
    prof = BENCH_LAW.evaluate(np.arange(n + 1) / n)
    up = y_low + stroke * prof.s
    ud, udd = stroke * prof.ds / duration, stroke * prof.dds / duration**2
    parts_y = [np.full(nd, y_low), up, np.full(nd, y_low + stroke), up[::-1], np.full(nd + 1, y_low)]
    parts_v = [np.zeros(nd), ud, np.zeros(nd), -ud[::-1], np.zeros(nd + 1)]
    parts_a = [np.zeros(nd), udd, np.zeros(nd), udd[::-1], np.zeros(nd + 1)]
    y, yd, ydd = (np.concatenate(p) for p in (parts_y, parts_v, parts_a))
    k = np.arange(y.shape[0])
    up_mask = (k >= nd) & (k <= nd + n)
    dw_mask = (k >= 2 * nd + n + 1) & (k <= 2 * nd + 2 * n + 1)
    return y, yd, ydd, up_mask, dw_mask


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
# pick and place: benchmark, limits, the live demo


def _phase_labels(plan) -> np.ndarray:
    ph = np.asarray(plan.phase)
    return np.array([PHASES[int(x) - 1] if ph.dtype.kind in "iu" else str(x) for x in ph])


def benchmark_trajectories(robot, scale: float, cycles: int) -> tuple[list[Trajectory], list[np.ndarray]]:
    """The benchmark cycle with cycle time and dwells scaled by ``scale`` (closed cycle, repeated)."""
    _, _, dwell = benchmark_law()
    plan = benchmark_cycle(robot, cycle_time_s=0.6 * scale, dwell_pick_s=dwell * scale, dwell_place_s=dwell * scale)
    tr = Trajectory.from_plan(plan)
    return [tr] * cycles, [_phase_labels(plan)] * cycles


def demo_trajectories(robot, seed: int, picks: int, cycle_s: float, dwell_s: float, lift_m: float,
                      publisher_count: int | None = None) -> tuple[list[Trajectory], list[np.ndarray]]:
    """What trajectory_node plans for pick_pose_publisher's sampled picks (scenarios/demo.yaml): the
    first ``picks`` of the ``publisher_count`` poses the publisher draws (the draw depends on it)."""
    poses = sample_pick_poses(robot, max(int(publisher_count or picks), picks), seed)
    state = PlanState.at_rest(robot.home_pose)
    out, phases = [], []
    for k in range(picks):
        eps = rotation_to_euler(matrix_from_quaternion(poses.quaternions[k]))
        pick = np.concatenate([poses.positions_m[k], np.ravel(eps)])
        plan = plan_pick_and_place(robot, pick, np.asarray(BENCHMARK_PLACE_P, dtype=float), start=state,
                                   dwell_pick_s=dwell_s, dwell_place_s=dwell_s, cycle_time_s=cycle_s,
                                   lift_height_m=lift_m)
        state = plan.end_state
        out.append(Trajectory.from_plan(plan))
        phases.append(_phase_labels(plan))
    return out, phases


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


def grid_points(cfg: Mapping[str, Any]) -> np.ndarray:
    pts = []
    for layer in cfg["layers"]:
        for x in np.linspace(*cfg["x_range_m"], int(layer["nx"])):
            for z in np.linspace(*cfg["z_range_m"], int(layer["nz"])):
                pts.append([x, float(layer["y_m"]), z])
    return np.array(pts)


def _serpentine(points: np.ndarray) -> np.ndarray:
    """Visit order: layer by layer, rows in x alternating in z (short transfers)."""
    order = np.lexsort((points[:, 2], points[:, 0], points[:, 1]))
    p = points[order]
    out = []
    for y in np.unique(p[:, 1]):
        lay = p[p[:, 1] == y]
        for j, x in enumerate(np.unique(lay[:, 0])):
            row = lay[lay[:, 0] == x]
            out.append(row if j % 2 == 0 else row[::-1])
    return np.concatenate(out)


def run_accuracy(cfg: Mapping[str, Any], quick: bool, log: Log) -> dict[str, Any]:
    robot = load_robot("corhda")
    offset = np.asarray(robot.geometry.pick_offset_m, dtype=float)
    profile = derive_profile(cfg["profile"], {"geometry_offsets_m.frame_anchors": cfg["perturbation"]["frame_anchors"]},
                             f"{cfg['profile']}+uncalibrated_frame")
    pts = _serpentine(grid_points(cfg))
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


def sensitivity_changes(kind: str, value: float, model_robot, ee: str) -> dict[str, Any]:
    m = model_robot.num_cables
    if kind == "cable_stiffness":
        return {"robot_overrides.cable.axial_stiffness_n": float(value)}
    if kind == "pulley_radius":
        return {"robot_overrides.geometry.pulley_radius_m": [float(value) * 1e-3] * m}
    if kind == "ee_inertia_scale":
        inertia = np.asarray(model_robot.ee(ee).inertia_kgm2, dtype=float) * float(value)
        return {f"robot_overrides.end_effectors.{ee}.inertia_kgm2": inertia.tolist()}
    if kind == "friction_scale":
        return {"friction.scale": float(value)}
    if kind == "stiction":
        return {"friction.stiction_nm": float(value)}
    if kind == "drum_inertia":
        return {"robot_overrides.winch.inertia_kgm2": float(value) * 1e-6}
    raise ValidationError(f"sensitivity: unknown parameter kind {kind!r}")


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


# ----------------------------------------------------------------------------------------
# report: docs/validation.md and docs/validation/*.png


def _f(x: Any, nd: int = 1) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(v):
        return "-"
    return f"{v:.{nd}f}"


def _pair(ours: float, thesis: float | None, nd: int = 1) -> str:
    return _f(ours, nd) if thesis is None else f"{_f(ours, nd)} ({_f(thesis, nd)})"


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return out + [""]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    _plt().close(fig)
    return path


def _cables(mask) -> str:
    idx = np.flatnonzero(np.asarray(mask, bool)) + 1
    return ",".join(str(i) for i in idx) if idx.size else "-"


def plot_paths_id2(paths: Mapping[str, Any], thesis: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    tests = list(paths)
    x = np.arange(len(tests))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), sharey=False)
    panels = ((axes[0], "id2", "max id2 on FC cables [%]"), (axes[1], "id3", "max id3 [%] (time < 20 N)"))
    for ax, metric, lab in panels:
        for kind, col in (("hce", "C0"), ("ikc", "C3")):
            ours, th = [], []
            for t in tests:
                s = paths[t].get(kind)
                tt = thesis["corhda_tests"][t]
                fc = np.zeros(8, bool)
                fc[np.asarray(tt["fc_cables"]) - 1] = True
                key = f"{metric}_{'hc' if kind == 'hce' else 'ik'}"
                th.append(max(np.asarray(tt[key])[fc]) if metric == "id2" else max(tt[key]))
                if s is None:
                    ours.append(np.nan)
                else:
                    vals = s.id2 if metric == "id2" else s.id3
                    ours.append(s.max_over(vals, fc) if metric == "id2" else float(np.nanmax(vals)))
            ax.plot(x, ours, "o-", color=col, label=f"{KIND_LABEL[kind]} (sim)")
            ax.plot(x, th, "s--", color=col, mfc="none", label=f"{KIND_LABEL[kind]} (thesis)")
        ax.set_xticks(x, tests, fontsize=7)
        ax.set_xlabel("test (Table 5.16)")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    return _save(fig, path)


def plot_path_tensions(rec_h: LoopRecord, rec_i: LoopRecord, test: str, cables: Sequence[int], path: Path) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(len(cables) // 2, 2, figsize=(10, 1.7 * len(cables) // 2 + 0.6), sharex=True,
                             squeeze=False)
    for k, c in enumerate(cables):
        ax = axes[k // 2][k % 2]
        for rec, lab, col in ((rec_h, "HC-e", "C0"), (rec_i, "IKC", "C3")):
            w = rec.window("plan")
            t = np.arange(w.sum()) * rec.period_s
            ax.plot(t, rec.f_true[w, c - 1], lw=0.8, color=col, label=lab)
            if lab == "HC-e":
                ax.plot(t, rec.f_des[w, c - 1], lw=0.8, ls="--", color="k", label="desired (FD)")
                fc = rec.fc[w, c - 1]
                ax.fill_between(t, 0, 5, where=fc, color="C2", alpha=0.4, lw=0, label="FC (HC-e)")
        ax.axhline(20.0, color="r", lw=0.6, ls=":")
        ax.set_ylabel(f"cable {c} [N]")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=6, ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"test {test}: true tensions (dotted: f_min = 20 N)", fontsize=9)
    return _save(fig, path)


def plot_bench(bench: Mapping[str, Any], path: Path) -> Path | None:
    const = bench.get("constant", {})
    if not const:
        return None
    f0 = sorted({k[0] for k in const})[0]
    T0 = sorted({k[2] for k in const})[0]
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3))
    for kind, col in (("hce", "C0"), ("hce_nofriction", "C1")):
        r = const.get((f0, kind, T0))
        if r is None:
            continue
        rec = r["record"]
        w = rec.window("plan")
        t = np.arange(w.sum()) * rec.period_s
        ax.plot(t, rec.f_true[w, 1], lw=0.8, color=col, label=f"{KIND_LABEL[kind]}: lower cable")
    ax.axhline(f0, color="k", ls="--", lw=0.8, label="desired")
    ax.set_xlabel("t [s] (dwell, Up, dwell, Dw, dwell)")
    ax.set_ylabel("force [N]")
    ax.set_title(f"two-winch bench, {f0:g} N, 1 m in T = {T0:g} s", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def plot_limits(limits: Mapping[str, Any], demo: Mapping[str, Any] | None, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.3))
    runs = limits["runs"]
    for j, kind in enumerate(sorted({k for _, k in runs})):
        ts = sorted(T for (T, k) in runs if k == kind)
        ax.plot([60.0 / T for T in ts], [runs[(T, kind)].min_true.min() for T in ts], "o-", color=f"C{j}",
                label=f"{KIND_LABEL[kind]}, benchmark path")
    if demo:
        ts = sorted(demo["sweep"])
        ax.plot([60.0 / T for T in ts], [demo["sweep"][T].min_true.min() for T in ts], "^--", color="C0",
                mfc="none", label="HC-e, live-demo picks")
    ax.axhline(limits["f_limit_n"], color="r", ls=":", lw=0.8)
    ax.set_xlabel("picks per minute")
    ax.set_ylabel("min true tension, any cable [N]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def plot_demo_fault(trace: Mapping[str, Any], cable: int, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.2))
    t = trace["t_ms"]
    ax.plot(t, trace["f_true"], label="true tension", color="C0")
    ax.plot(t, trace["f_est"], label="FE-based estimate (stop input)", color="C3")
    ax.plot(t, trace["f_des"], "--", color="k", lw=0.8, label="desired")
    ax.axhline(5.0, color="r", ls=":", lw=0.8)
    ax.set_xlabel("time into the first plan [ms]")
    ax.set_ylabel(f"cable {cable + 1} [N]")
    ax2 = ax.twinx()
    ax2.plot(t, trace["a_plan"], color="C2", lw=0.8, alpha=0.6)
    ax2.set_ylabel("planned cable accel [m/s^2]", color="C2")
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_accuracy(acc: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    kinds = [k for k in ("hce", "ikc") if k in acc]
    fig, axes = plt.subplots(1, len(kinds), figsize=(5 * len(kinds), 3.6), squeeze=False)
    pts = acc["points"]
    for ax, kind in zip(axes[0], kinds, strict=True):
        e = acc[kind]["err_point_mm"]
        q = ax.quiver(pts[:, 0], pts[:, 2], e[:, 0], e[:, 2], np.linalg.norm(e, axis=1), cmap="viridis",
                      scale=40, scale_units="width")
        ax.set_title(f"{KIND_LABEL[kind]}: P error in x-z (colour |e| mm)", fontsize=8)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        fig.colorbar(q, ax=ax)
    return _save(fig, path)


def plot_sensitivity(sens: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    params = sens["parameters"]
    fig, axes = plt.subplots(2, len(params), figsize=(2.4 * len(params) + 0.5, 4.6), squeeze=False)
    for j, p in enumerate(params):
        for t, mk in zip(sens["tests"], ("o", "s", "^"), strict=False):
            for kind, col in (("hce", "C0"), ("ikc", "C3")):
                vals = [v for v in p["values"] if (p["kind"], float(v), t, kind) in sens["runs"]]
                runs = [sens["runs"][(p["kind"], float(v), t, kind)] for v in vals]
                if not runs:
                    continue
                axes[0][j].plot(vals, [r.max_over(r.id2, r.fc) for r in runs], mk + "-", color=col, ms=3,
                                label=f"{KIND_LABEL[kind]} {t}")
                axes[1][j].plot(vals, [r.min_true.min() for r in runs], mk + "-", color=col, ms=3)
        for i in (0, 1):
            axes[i][j].axvline(float(p["model"]), color="k", ls=":", lw=0.7)
            axes[i][j].grid(alpha=0.3)
        axes[1][j].set_xlabel(p["name"], fontsize=7)
        axes[1][j].axhline(20.0, color="r", ls=":", lw=0.6)
    axes[0][0].set_ylabel("max FC id2 [%]")
    axes[1][0].set_ylabel("min true tension [N]")
    axes[0][0].legend(fontsize=6)
    return _save(fig, path)


def plot_max_dynamics(rec: LoopRecord, path: Path) -> Path:
    plt = _plt()
    w = rec.window("plan")
    fc = np.flatnonzero(rec.fc_cables(w))
    pc = [i for i in (2, 4) if i not in fc]
    cables = list(fc[:2]) + pc[:2]
    fig, axes = plt.subplots(len(cables), 1, figsize=(8, 1.6 * len(cables) + 0.5), sharex=True, squeeze=False)
    t = np.arange(w.sum()) * rec.period_s
    for ax, c in zip(axes[:, 0], cables, strict=True):
        ax.plot(t, rec.tau_des[w, c], "--", color="k", lw=0.8, label="desired torque (Eq. 3.1)")
        ax.plot(t, rec.tau_meas[w, c], color="C0", lw=0.7, label="measured torque")
        ax.set_ylabel(f"{c + 1} {'FC' if c in fc else 'PC'} [N m]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    return _save(fig, path)


def _thesis_fc_mask(tt: Mapping[str, Any]) -> np.ndarray:
    fc = np.zeros(8, bool)
    fc[np.asarray(tt["fc_cables"], dtype=int) - 1] = True
    return fc


def write_report(result: SuiteResult, out: Path, plots_dir: Path | None = None) -> Path:
    """docs/validation.md (and PNGs in ``plots_dir``, default <out dir>/validation/)."""
    out = Path(out)
    plots_dir = Path(plots_dir) if plots_dir is not None else out.parent / "validation"
    rel = Path(plots_dir.name) if plots_dir.parent == out.parent else plots_dir
    th = result.thesis
    S = result.sections
    L: list[str] = []
    mode = "quick subset (--quick)" if result.options.quick else "full suite"
    tl = load_robot("corhda").tension
    L += ["# Validation against the thesis (chapter 5)", "",
          f"Generated by `corhda validate` ({mode}) in {result.wall_s / 60:.1f} min of wall time on "
          f"{time.strftime('%Y-%m-%d')}; do not edit by hand. Every number below comes from an in-process "
          "lockstep run of the corhda_hw_sim plant and the corhda_control core (`corhda_eval/closed_loop.py`, "
          "the harness that reproduces what `hw_sim` + `hybrid_controller` do per tick), or from "
          "`scenarios/validation/thesis_tables.yaml` (the thesis's tables, cited per table); the scenarios and "
          "every geometry assumption are in `scenarios/validation/*.yaml`. The generator types no number and no "
          "verdict (`test_validation.py` checks its source).", "",
          "Cells read **sim (thesis)**. Tensions are the plant's load cells (true tension + noise) for the "
          "thesis indices, as the thesis measured with load cells, and the true tensions for minima and slack. "
          f"id1..id4 are Eqs. 5.1-5.4 (`corhda_eval.metrics`), f_min = {tl.f_min_n:g} N, f_max = "
          f"{tl.f_max_n:g} N, FD with f'_min = {tl.f_min_fd_n:g} N.", ""]
    C = result.configs
    L += _summary(result)
    L += _setup_section(result)
    if "bench" in S:
        L += _bench_section(S["bench"], th, C["bench"])
        p = plot_bench(S["bench"], plots_dir / "bench.png")
        if p:
            L += [f"![bench]({rel / p.name})", ""]
    if "paths" in S:
        L += _paths_section(S["paths"], th, result.options.controllers, C["paths"])
        p = plot_paths_id2(S["paths"], th, plots_dir / "paths_id2.png")
        L += [f"![max FC id2 and id3 per test]({rel / p.name})", ""]
        recs = result.records.get("paths", {})
        for t, cables in (("31", (5, 6, 7, 8)), ("11", (5, 6, 7, 8)), ("41", (5, 6, 7, 8))):
            if f"{t}/hce" in recs and f"{t}/ikc" in recs:
                p = plot_path_tensions(recs[f"{t}/hce"], recs[f"{t}/ikc"], t, cables, plots_dir / f"test{t}.png")
                L += [f"![test {t}]({rel / p.name})", ""]
                break
        L += _per_test_tables(S["paths"], th)
    if "table_5_17" in S:
        L += _table_5_17_section(S["table_5_17"], S.get("paths", {}), th, C["paths"])
    if "max_dynamics" in S:
        L += _max_dynamics_section(S["max_dynamics"], C["max_dynamics"])
        if "record" in S["max_dynamics"]:
            p = plot_max_dynamics(S["max_dynamics"]["record"], plots_dir / "max_dynamics.png")
            L += [f"![torques at the fastest run]({rel / p.name})", ""]
    if "benchmark" in S or "limits" in S or "plants" in S:
        L += _pnp_section(S.get("benchmark"), S.get("limits"), S.get("plants"))
        if "limits" in S:
            p = plot_limits(S["limits"], S.get("demo"), plots_dir / "limits.png")
            L += [f"![limits]({rel / p.name})", ""]
    if "demo" in S:
        L += _demo_section(S["demo"], C["pick_and_place"])
        if S["demo"].get("fault_trace") is not None:
            p = plot_demo_fault(S["demo"]["fault_trace"], S["demo"]["fault"]["cable"], plots_dir / "demo_fault.png")
            L += [f"![demo fault]({rel / p.name})", ""]
    if "accuracy" in S:
        L += _accuracy_section(S["accuracy"], th, C["accuracy_grid"])
        p = plot_accuracy(S["accuracy"], plots_dir / "accuracy.png")
        L += [f"![accuracy]({rel / p.name})", ""]
    if "sensitivity" in S:
        L += _sensitivity_section(S["sensitivity"], C["sensitivity"])
        p = plot_sensitivity(S["sensitivity"], plots_dir / "sensitivity.png")
        L += [f"![sensitivity]({rel / p.name})", ""]
    L += _differences_section(result)
    L += _runtime_section(result)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(L) + "\n")
    return out


SLOW_TESTS = ("11", "12", "21", "22", "31", "32", "41", "42", "43", "51", "52")


def _fc_pc(s: RunSummary, tt: Mapping[str, Any]) -> tuple[float, float]:
    fc = _thesis_fc_mask(tt)
    return s.max_over(s.id2, fc), s.max_over(s.id2, ~fc)


def _thesis_bench_max_id2(th: Mapping[str, Any]) -> float:
    vals = [v for tab in ("table_5_12", "table_5_13") for key in ("f_actUp", "f_actDw")
            for v in th[tab]["rows"][key]["id2"]]
    return float(max(vals))


def _cmp(a: float, b: float, more: str, less: str, same: str = "equal to") -> str:
    """A verdict computed from two numbers (never typed)."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return "not comparable with"
    return more if a > b else (less if a < b else same)


def _kinds_line(kinds: Sequence[str]) -> str:
    return ", ".join(f"{KIND_LABEL.get(k, k)} (`{k}`)" for k in kinds)


def _summary(result: SuiteResult) -> list[str]:
    S, th, cfg = result.sections, result.thesis, result.configs
    L = ["## Key numbers", ""]
    if "bench" in S and S["bench"]["constant"]:
        c = S["bench"]["constant"]
        hce = [max(r["up"]["id2"], r["dw"]["id2"]) for (f, k, T), r in c.items() if k == "hce"]
        nof = [(r["up"]["bias_n"], r["dw"]["bias_n"]) for (f, k, T), r in c.items() if k == "hce_nofriction"]
        asym = all(u > d for u, d in nof)
        L.append(f"- **Bench (Tables 5.12-5.13):** HC-e max id2 {_f(max(hce))} % over all constant-force moves "
                 f"(thesis: max {_f(_thesis_bench_max_id2(th))} %). Without the friction model the Up force is "
                 f"{'always above' if asym else 'not always above'} the Dw force (thesis: f'_Up > f_Up, "
                 f"f'_Dw < f_Dw, L1446).")
    if "paths" in S:
        P = S["paths"]
        slow = [t for t in SLOW_TESTS if t in P and "hce" in P[t]]
        f_min = float(cfg["pick_and_place"]["limits"]["f_limit_n"]) if "pick_and_place" in cfg else 20.0
        for kind in [k for k in ("hce", "hce_thesis") if slow and all(k in P[t] for t in slow)]:
            fcs = [_fc_pc(P[t][kind], th["corhda_tests"][t])[0] for t in slow]
            thf = [max(np.asarray(th["corhda_tests"][t]["id2_hc"])[_thesis_fc_mask(th["corhda_tests"][t])])
                   for t in slow]
            taut = [t for t in slow if P[t][kind].min_true.min() >= f_min]
            th_taut = [t for t in slow if max(th["corhda_tests"][t]["id3_hc"]) == 0.0]
            L.append(f"- **CORHDA slow tests ({', '.join(slow)}), {KIND_LABEL[kind]}:** FC-cable id2 "
                     f"{_f(min(fcs))}-{_f(max(fcs))} % (thesis {_f(min(thf))}-{_f(max(thf))} %); all cables "
                     f">= {f_min:g} N in {len(taut)} of {len(slow)} (thesis: no sample below f_min in "
                     f"{len(th_taut)} of these).")
        both = [t for t in P if "hce" in P[t] and "ikc" in P[t]]
        if both:
            ik_slack = [t for t in both if P[t]["ikc"].min_true.min() < f_min]
            better = [t for t in both if np.nanmax(P[t]["ikc"].id2) < np.nanmax(P[t]["hce"].id2)]
            L.append(f"- **HC-e vs IKC:** the IKC drops below {f_min:g} N in {len(ik_slack)} of {len(both)} tests, "
                     f"HC-e in {sum(P[t]['hce'].min_true.min() < f_min for t in both)}; the IKC has the lower max "
                     f"id2 in {len(better)} test(s){' (' + ', '.join(better) + ')' if better else ''}.")
    if "max_dynamics" in S:
        md = S["max_dynamics"]
        for kind in ("hce", "hce_thesis"):
            keys = sorted(k for k in md if isinstance(k, tuple) and k[2] == kind)
            if keys:
                s = md[keys[-1]]
                L.append(f"- **Max dynamics (thesis 5.3.3), {KIND_LABEL[kind]}:** at {keys[-1][0]:g} m/s, "
                         f"{keys[-1][1]:g} m/s^2 (EE-1) min true tension {_f(s.min_true.min())} N; FC torque "
                         f"tracking error {_f(s.extra['tau_err_fc_nm'], 3)} N m of "
                         f"{_f(s.extra['tau_des_max_nm'], 2)} N m peak.")
    if "limits" in S:
        lim = S["limits"]
        tested = ", ".join(f"{T:g}" for T in sorted({k[0] for k in lim["runs"]}))
        L.append("- **Limits:** fastest benchmark cycle with every cable >= "
                 f"{lim['f_limit_n']:g} N: " + ", ".join(f"{KIND_LABEL[k]} {_cyc(lim['fastest'].get(k))}"
                                                         for k in lim["fastest"]) + f" (tested {tested} s).")
    if "plants" in S:
        pl = S["plants"]
        for kind in pl["kinds"]:
            nom, tl = pl["runs"].get(("nominal", kind)), pl["runs"].get((pl["mismatch"], kind))
            if nom and tl:
                L.append(f"- **Exact vs mismatched plant, {KIND_LABEL[kind]}:** benchmark min true tension "
                         f"{_f(nom.min_true.min())} N with the plant equal to the model, {_f(tl.min_true.min())} N "
                         f"with `{pl['mismatch']}` (section 5b).")
    if "demo" in S:
        d = S["demo"]
        f = d.get("fault")
        if f:
            L.append(f"- **Live-demo replay, stops armed:** '{f['reason']}' {f['t_into_first_plan_s'] * 1e3:.0f} ms "
                     f"into the first plan (section 6).")
        else:
            L.append("- **Live-demo replay, stops armed:** no stop on these picks (section 6).")
    if "accuracy" in S:
        a = S["accuracy"]
        t = th["table_5_38"]["rows"]
        parts = [f"{KIND_LABEL[k]} mean {_f(a[k]['eps_mean_mm'][3], 2)} mm, repeatability "
                 f"{_f(a[k]['zeta_mean_mm'][3] * 1e3, 1)} um" for k in ("hce", "ikc") if k in a]
        L.append(f"- **Accuracy grid ({a['n_points']} points x {a['repetitions']}):** " + "; ".join(parts)
                 + f" (thesis HC-e: {_f(t['eps_mean_mm'][3], 2)} mm mean, {_f(t['zeta_mean_mm'][3], 2)} mm "
                 "repeatability).")
    return L + [""]


def _cyc(T: float | None) -> str:
    return "none of the tested" if T is None else f"{T:g} s ({60.0 / T:.0f} picks/min)"


def _setup_section(result: SuiteResult) -> list[str]:
    from corhda_control.params import controller_params
    from corhda_hw_sim.profiles import load_profile

    cfg = result.configs
    prof_names = sorted({c["profile"] for c in cfg.values() if isinstance(c, dict) and "profile" in c})
    L = ["## Set-up", ""]
    for name in prof_names:
        prof = load_profile(name)
        L.append(f"- **Truth `{name}`** (`corhda_hw_sim/config/plant_{name}.yaml`), every deviation from the "
                 "model with the profile's reason:")
        L += [f"  - `{k}`: {v}" for k, v in prof.assumptions.items()]
    robot = load_robot("corhda")
    p = controller_params(robot, "hce")
    L += [f"- **Controllers** (`corhda_control` kinds, docs/controller.md): {_kinds_line(result.options.controllers)}. "
          f"The improved HC-e runs with the lookahead of its parameters (`lookahead_ticks` = {p.lookahead_ticks}, "
          f"compensation `{p.delay_compensation}`) and no transport latency (lockstep). Gains of Table 3.8 from "
          "the controller configuration (corhda_control/config/corhda.yaml); HC-f and HC-tau gains tuned in "
          "simulation (no thesis counterpart on CORHDA). FD: "
          f"corhda_fd's min-norm FD with f'_min = {robot.tension.f_min_fd_n:g} N; FC pair from the split plane "
          "with hysteresis (PairSelector).",
          "- **Start of each run:** homing at the plant's home pose with straight, slack cables; the EE placed at "
          "the first pose with straight slack cables; the start-up tensioning of the safety layer. "
          "[ASSUMPTION] The IKC's homing offsets absorb the FE of the hold FD at the home pose (an IKC homed "
          "with the robot tensioned; section 2 shows it slack-homed too).",
          f"- **Safety stops:** disarmed for the comparisons (the thesis had none); whether HC-e's armed estimate "
          f"stop ({p.tension_stop_min_n:g} N for {p.slack_debounce_ticks} ticks) would have tripped is computed "
          "from the recorded estimate.",
          "- **Alignment:** row k of a record holds the reference of the state's tick and the plant state at "
          "the same instant (the state the controller reads that tick).",
          "- **Run it:** `corhda validate` (this file; `--quick`, `--only SECTION ...`, `--controllers ...`); "
          "timing: `bench/bench_validation.py`. CI subset: `src/corhda_eval/test/test_validation.py`.", ""]
    return L


def _bench_section(b: Mapping[str, Any], th: Mapping[str, Any], cfg: Mapping[str, Any]) -> list[str]:
    from corhda_control.params import controller_params

    bench_robot = load_robot(cfg["robot"])
    k_i = controller_params(bench_robot, "hce", ee="loadcell").k_i_max
    L = ["## 1. Two-winch bench (thesis 5.2, Tables 5.12-5.15, Fig. 5.17)", "",
         f"Lower cable force-controlled (HC-e, K_i = {k_i:g}), {cfg['stroke_m']:g} m moves with the bench double-S, "
         f"EE {bench_robot.ee('loadcell').mass_kg:g} kg, plant `{cfg['profile']}` winch truth. Index over the Up "
         "(against gravity) and the Dw move of the lower cable. Cells: sim (thesis).", ""]
    const = b["constant"]
    for f, tab in ((float(x), t) for x, t in zip(cfg["constant_forces_n"], ("table_5_12", "table_5_13"), strict=False)):
        Ts = sorted({k[2] for k in const if k[0] == f})
        if not Ts:
            continue
        cols = [f"T = {T:g} s" for T in Ts]
        tcols = th[tab]["columns"]
        rows = []
        for kind, lab, tl in (("hce", "f_act", "f_act"), ("hce_nofriction", "f'_act", "fp_act")):
            for d, dl in (("up", "Up"), ("dw", "Dw")):
                for idx in ("id1", "id2"):
                    cells = []
                    for T in Ts:
                        r = const.get((f, kind, T))
                        j = tcols.index(f"T = {T:g} s") if f"T = {T:g} s" in tcols else None
                        tv = th[tab]["rows"][f"{tl}{dl}"][idx][j] if j is not None else None
                        cells.append(_pair(r[d][idx], tv) if r else "-")
                    rows.append([f"{lab}{dl}", f"{idx} [{'N' if idx == 'id1' else '%'}]"] + cells)
        L += [f"**Table {tab[6:].replace('_', '.')}: f_des = {f:g} N**", ""] + _table(["", ""] + cols, rows)
        bias = [(T, const[(f, 'hce_nofriction', T)]["up"]["bias_n"], const[(f, 'hce_nofriction', T)]["dw"]["bias_n"])
                for T in Ts if (f, "hce_nofriction", T) in const]
        if bias:
            L += ["Mean signed error without the friction model (Up / Dw) [N]: " + ", ".join(
                f"T = {T:g} s: {_f(u)} / {_f(d)}" for T, u, d in bias) + ". The thesis: Up forces higher, Dw "
                "lower (L1446).", ""]
    if b["ramp"]:
        rp = cfg["ramp"]
        Ts = sorted(b["ramp"])
        tcols = th["table_5_14"]["columns"]
        rows = []
        for d, dl in (("up", "Up"), ("dw", "Dw")):
            for idx in ("id1", "id2"):
                cells = []
                for T in Ts:
                    j = tcols.index(f"T = {T:g} s") if f"T = {T:g} s" in tcols else None
                    cells.append(_pair(b["ramp"][T][d][idx], th["table_5_14"]["rows"][f"f_act{dl}"][idx][j]
                                       if j is not None else None))
                rows.append([f"f_act{dl}", idx] + cells)
        L += [f"**Table 5.14: f_des ramping {rp['low_n']:g} <-> {rp['high_n']:g} N at {rp['rate_nps']:g} N/s**",
              ""] + _table(["", ""] + [f"T = {T:g} s" for T in Ts], rows)
    if b["fast_ramps"]:
        fr = cfg["fast_ramps"]
        rates = sorted(b["fast_ramps"])
        rows = []
        for d, dl in (("up", "Up"), ("dw", "Dw")):
            for idx in ("id1", "id2"):
                cells = [_pair(b["fast_ramps"][r][d][idx], th["table_5_15"]["rows"][f"f_act{dl}"][idx][j])
                         for j, r in enumerate(rates)]
                rows.append([f"f_act{dl}", idx] + cells)
        L += [f"**Table 5.15: f_des {fr['low_n']:g} <-> {fr['high_n']:g} N at "
              f"{' and '.join(f'{r:g}' for r in rates)} N/s, T = {fr['duration_s']:g} s**", ""] + _table(
            ["", ""] + [f"{r:g} N/s" for r in rates], rows)
    if b["fast_moves"]:
        fm = cfg["fast_moves"]
        rows = []
        for T, r in sorted(b["fast_moves"].items()):
            for d in ("up", "dw"):
                rows.append([f"{fm['stroke_m']:g} m in {T:g} s", d.capitalize(), _f(r[d]["tau_err_nm"][1], 3),
                             _f(r[d]["tau_des_max_nm"][1], 2), _f(r[d]["tau_err_nm"][0], 3), _f(r[d]["min_n"])])
        L += [f"**Fig. 5.17: fast moves, {fm['ee']} EE, {fm['force_n']:g} N** (the thesis shows torques only)",
              ""] + _table(["move", "dir", "FC mean abs(tau - tau_des) [N m]", "FC max abs(tau_des) [N m]",
                            "PC mean abs(tau - tau_des) [N m]", "min true tension [N]"], rows)
    return L


def _paths_section(P: Mapping[str, Any], th: Mapping[str, Any], controllers: Sequence[str],
                   cfg: Mapping[str, Any]) -> list[str]:
    legend = th["table_5_16"]
    L = ["## 2. CORHDA force tracking (Table 5.16; Tables 5.18-5.37)", "",
         f"{cfg['ee']}, {cfg['cycles']} cycles per test, paths as assumed in `scenarios/validation/paths.yaml`. "
         "'FC' = the cables the thesis marks force-controlled, 'PC' the others. Max over cables. "
         "Cells: sim (thesis).", ""]
    rows = []
    for t in P:
        tt = th["corhda_tests"][t]
        fc = _thesis_fc_mask(tt)
        h, i = P[t].get("hce"), P[t].get("ikc")
        th_fc = max(np.asarray(tt["id2_hc"])[fc])
        th_pc = max(np.asarray(tt["id2_hc"])[~fc])
        row = [t, f"{legend[t]['v_max_mps']:g} / {legend[t]['a_max_mps2']:g}"]
        if h is not None:
            a, b = _fc_pc(h, tt)
            row += [_pair(a, th_fc), _pair(b, th_pc), _pair(np.nanmax(h.id3), max(tt["id3_hc"])),
                    _pair(np.nanmax(h.id4), max(tt["id4_hc"])), _f(h.min_true.min())]
        else:
            row += ["-"] * 5
        if i is not None:
            row += [_pair(np.nanmax(i.id2), max(tt["id2_ik"])), _pair(np.nanmax(i.id3), max(tt["id3_ik"])),
                    _pair(np.nanmax(i.id4), max(tt["id4_ik"])), _f(i.min_true.min())]
        else:
            row += ["-"] * 4
        stop = h.estimate_stop if h is not None else None
        row.append("-" if stop is None else f"{stop[0]:.3f} s, cable {stop[1] + 1}")
        rows.append(row)
    L += _table(["test", "v / a", "HC-e FC id2 %", "HC-e PC id2 %", "HC-e id3 %", "HC-e id4 N", "HC-e min f N",
                 "IKC id2 %", "IKC id3 %", "IKC id4 N", "IKC min f N", "HC-e stop would trip"], rows)
    sh = [(t, P[t]["ikc_slack_homed"]) for t in P if "ikc_slack_homed" in P[t]]
    if sh:
        L += ["The IKC's homing (not given in the thesis): the same IKC with offsets from a slack-cable homing: "
              + "; ".join(f"test {t}: max id2 {_f(np.nanmax(s.id2))} %, max id3 {_f(np.nanmax(s.id3))} %, "
                          f"min true {_f(s.min_true.min())} N (tensioned homing: {_f(np.nanmax(P[t]['ikc'].id2))} %, "
                          f"{_f(np.nanmax(P[t]['ikc'].id3))} %, {_f(P[t]['ikc'].min_true.min())} N)" for t, s in sh)
              + ".", ""]
    extra = [k for k in controllers if k not in ("hce", "ikc")]
    if extra:
        rows = []
        for t in P:
            tt = th["corhda_tests"][t]
            th_fc = max(np.asarray(tt["id2_hc"])[_thesis_fc_mask(tt)])
            row = [t, _f(th_fc)]
            for k in ("hce",) + tuple(extra):
                s = P[t].get(k)
                row += ["-", "-"] if s is None else [_f(_fc_pc(s, tt)[0]), _f(s.min_true.min())]
            rows.append(row)
        hdr = ["test", "thesis HC-e FC id2 %"]
        for k in ("hce",) + tuple(extra):
            hdr += [f"{KIND_LABEL[k]} FC id2 %", f"{KIND_LABEL[k]} min f N"]
        L += ["Every kind side by side (the thesis scheme as written is `hce_thesis`; the others have no thesis "
              "counterpart on CORHDA except the tau_F zero rows of the bench):", ""]
        L += _table(hdr, rows)
    return L


def _per_test_tables(P: Mapping[str, Any], th: Mapping[str, Any]) -> list[str]:
    L = ["### Per-cable tables (sim (thesis))", "",
         "<details><summary>Tables 5.18-5.37, one per test (click)</summary>", ""]
    for t in P:
        tt = th["corhda_tests"][t]
        h, i = P[t].get("hce"), P[t].get("ikc")
        fc = _thesis_fc_mask(tt)
        rows = []
        for c in range(fc.size):
            row = [f"{c + 1}{' (FC)' if fc[c] else ''}"]
            for idx in ("id1", "id2", "id3", "id4"):
                for s, key in ((i, f"{idx}_ik"), (h, f"{idx}_hc")):
                    row.append("-" if s is None else _pair(getattr(s, idx)[c], tt[key][c]))
            rows.append(row)
        L += [f"**Table {tt['table']}: test {t}**", ""] + _table(
            ["cable", "id1 IK N", "id1 HC N", "id2 IK %", "id2 HC %", "id3 IK %", "id3 HC %", "id4 IK N", "id4 HC N"],
            rows)
    return L + ["</details>", ""]


def _table_5_17_section(T: Mapping[str, Any], P: Mapping[str, Any], th: Mapping[str, Any],
                        cfg: Mapping[str, Any]) -> list[str]:
    f50 = float(cfg["table_5_17"]["fd_f_min_n"])
    f_fd = load_robot("corhda").tension.f_min_fd_n
    L = [f"## 3. IKC with f'_min = {f50:g} N (Table 5.17)", "",
         f"The FD's lower limit raised to {f50:g} N. Cells: sim (thesis).", ""]
    for t, s in T.items():
        tt = th["table_5_17"][t]
        rows = [[c + 1] + [_pair(getattr(s, k)[c], tt[k][c]) for k in ("id1", "id2", "id3", "id4")]
                for c in range(len(tt["id1"]))]
        L += [f"**Test {t}** (max desired tension {_f(s.extra['f_des_max'], 0)} N, max true "
              f"{_f(s.extra['f_true_max'], 0)} N)", ""] + _table(["cable", "id1 N", "id2 %", "id3 %", "id4 N"], rows)
        base = P.get(t, {}).get("ikc")
        if base is not None:
            L += [f"Against the IKC with f'_min = {f_fd:g} N on the same test: max id2 {_f(np.nanmax(base.id2))} % -> "
                  f"{_f(np.nanmax(s.id2))} %, max id3 {_f(np.nanmax(base.id3))} % -> {_f(np.nanmax(s.id3))} %, "
                  f"min true tension {_f(base.min_true.min())} -> {_f(s.min_true.min())} N.", ""]
    return L


def _max_dynamics_section(md: Mapping[str, Any], cfg: Mapping[str, Any]) -> list[str]:
    f_min = load_robot("corhda").tension.f_min_n
    L = ["## 4. Maximum dynamics (thesis 5.3.3, Figs. 5.66-5.68)", "",
         f"{cfg['ee']} on the symmetry plane (`max_dynamics.yaml`), {cfg['cycles']} cycles. The thesis shows only "
         "torques; the simulator also knows the true tensions.", ""]
    rows = []
    for k in sorted(k for k in md if isinstance(k, tuple)):
        s = md[k]
        e = s.extra
        rows.append([f"{k[0]:g} / {k[1]:g}", KIND_LABEL[k[2]], _f(e["cable_v_max"], 1), _f(e["cable_a_max"], 0),
                     _f(e["tau_des_max_nm"], 2), _f(e["tau_in_max_nm"], 2), _f(e["tau_err_fc_nm"], 3),
                     _f(e["tau_err_pc_nm"], 3), _f(s.min_true.min()), _cables(s.below20_s > 0),
                     _f(s.max_over(s.id2, s.fc)), _f(e["pose_err_max_mm"])])
    return L + _table(["EE v / a", "ctrl", "cable v max", "cable a max", "max abs(tau_des) N m",
                       "J_D a / r_D N m", "FC mean abs(tau - tau_des) N m", "PC same N m", "min true f N",
                       f"cables < {f_min:g} N", "FC id2 %", "pose err max mm"], rows)


def _pnp_section(bm: Mapping[str, Any] | None, lim: Mapping[str, Any] | None, pl: Mapping[str, Any] | None
                 ) -> list[str]:
    f_min = load_robot("corhda").tension.f_min_n
    L = ["## 5. The 100 picks/min cycle and the limits (thesis 4.1)", ""]
    if bm:
        rows = [[KIND_LABEL[k], _f(s.peaks["v_mps"]), _f(s.peaks["a_mps2"], 0), _f(s.min_true.min()),
                 f"{s.extra['min_cable'] + 1} ({s.extra['min_phase']}, {'FC' if s.extra['min_fc'] else 'PC'})",
                 _f(max(s.below20_s) * 1e3, 0), _f(s.max_over(s.id2, s.fc)), _f(s.max_over(s.id2, ~s.fc)),
                 "-" if s.estimate_stop is None else f"{s.estimate_stop[0]:.3f} s, cable {s.estimate_stop[1] + 1}"]
                for k, s in bm.items()]
        L += ["Benchmark cycle (`planner.benchmark_cycle`, EE-1), back to back; v and a are the EE peaks:", ""] + \
            _table(["ctrl", "v max", "a max", "min true f N", "worst cable (phase)", f"max time < {f_min:g} N ms",
                    "FC id2 %", "PC id2 %", "armed stop would trip"], rows)
    if lim:
        rows = []
        for (T, k), s in sorted(lim["runs"].items()):
            rows.append([f"{T:g}", f"{60.0 / T:.0f}", KIND_LABEL[k], _f(s.peaks["v_mps"]), _f(s.peaks["a_mps2"], 0),
                         _f(s.min_true.min()), f"{s.extra['min_cable'] + 1} ({s.extra['min_phase']}, "
                         f"{'FC' if s.extra['min_fc'] else 'PC'}, a {s.extra['min_a_plan']:+.0f})",
                         _f(s.max_over(s.id2, s.fc)), "yes" if s.estimate_stop else "no"])
        L += ["Benchmark cycle scaled in time (`pick_and_place.yaml`, peaks ~ 1/T and 1/T^2):", ""] + _table(
            ["cycle s", "picks/min", "ctrl", "v max", "a max", "min true f N",
             "worst cable (phase, FC/PC, planned cable accel m/s^2)", "FC id2 %", "stop would trip"], rows)
        L += [f"Fastest cycle with every cable >= {lim['f_limit_n']:g} N: " + ", ".join(
            f"{KIND_LABEL[k]} {_cyc(v)}" for k, v in lim["fastest"].items()) + ".", ""]
    if pl:
        L += ["### 5b. The same cycle on the exact plant and on mismatched ones", "",
              "Benchmark cycle, one truth parameter of `nominal` (truth = model) changed at a time "
              "(`pick_and_place.yaml`, `plants`); `hce_before_r3` is the improved HC-e with the terms this issue "
              "added switched off (inertia on the cable acceleration, no stretch smoothing, no pretension, no "
              "lookahead), i.e. the controller that showed the mismatched plant doing better than the exact "
              "one.", ""]
        names = list(pl["profiles"])
        rows = []
        for name in names:
            row = [f"`{name}`", ", ".join(f"`{k}` = {v:g}" if isinstance(v, (int, float)) else f"`{k}`"
                                          for k, v in pl["profiles"][name]["changes"].items()) or "-"]
            for kind in pl["kinds"]:
                s = pl["runs"].get((name, kind))
                row.append("-" if s is None else f"{_f(s.min_true.min())} / {_f(s.max_over(s.id2, s.fc))}")
            rows.append(row)
        L += _table(["plant", "changes", *[f"{KIND_LABEL[k]}: min f N / FC id2 %" for k in pl["kinds"]]], rows)
        for kind in pl["kinds"]:
            nom, tl = pl["runs"].get(("nominal", kind)), pl["runs"].get((pl["mismatch"], kind))
            if nom and tl:
                L.append(f"- {KIND_LABEL[kind]}: the minimum true tension on `{pl['mismatch']}` is "
                         f"{_cmp(tl.min_true.min(), nom.min_true.min(), 'higher than', 'lower than', 'the same as')}"
                         " on the exact plant.")
        L.append("")
    return L


def _demo_section(d: Mapping[str, Any], cfg: Mapping[str, Any]) -> list[str]:
    dm = cfg["demo"]
    f = d.get("fault")
    title = f"'{f['reason']}'" if f else "no stop"
    L = [f"## 6. The live demo's picks in process, stops armed: {title}", "",
         f"In process, with what `scenarios/demo.yaml` runs: {cfg['ee']}, HC-e, picks of `pick_pose_publisher` "
         f"(seed {dm['seed']}, {dm['publisher_count']} poses drawn, first {dm['picks']}), `trajectory_node` cycles "
         f"with {dm['dwell_s']:g} s dwells, hw_sim started pretensioned (`static_tensions`) and the controller "
         "homed assuming the hold FD, safety layer armed.", ""]
    if f:
        L += [f"- **Stop:** '{f['reason']}' at {f['t_into_first_plan_s'] * 1e3:.0f} ms into the first plan "
              f"({f['phase']} phase, cable {f['cable'] + 1} {'FC' if f['fc_at_trip'] else 'PC'}, planned cable "
              f"acceleration {f['a_plan_at_trip']:+.0f} m/s^2).",
              f"- **Truth before the stop:** the minimum true tension of cable {f['cable'] + 1} in the window before "
              f"it was {_f(f['f_true_min_before'])} N, zero for {_f(f['slack_ms_before'], 0)} ms (desired "
              f"{_f(f['f_des_at_trip'])} N); at the trip true {_f(f['f_true_at_trip'])} N, estimate "
              f"{_f(f['f_est_at_trip'])} N.", ""]
    fa = d.get("fault_alt")
    L += [f"- With demo.yaml's pose count: {('stop ' + repr(fa['reason'])) if fa else 'no stop'}.", ""]
    s06 = d["sweep"].get(min(d["sweep"])) if d["sweep"] else None
    if s06 is not None and "decomposition" in s06.extra:
        e = s06.extra["decomposition"]
        L += [f"Tension estimate error at the fastest demo cycles (rows with some |planned cable accel| >= "
              f"{e['a_min']:g} m/s^2): mean abs(f_est - f_true) {_f(e['total_mean_abs_n'])} N, worst "
              f"{_f(e['total_min_n'])} N; split with the plant's true motor torque: FE-vs-torque part mean "
              f"{_f(e['fe_mean_abs_n'])} N (the drive's velocity-loop term), Eq. 3.1 model part mean "
              f"{_f(e['model_mean_abs_n'])} N.", ""]
    rows = []
    for T, s in sorted(d["sweep"].items()):
        rows.append([f"{T:g}", f"{60.0 / T:.0f}", _f(s.peaks["v_mps"]), _f(s.peaks["a_mps2"], 0), _f(s.min_true.min()),
                     _cables(np.asarray(s.extra["below5_s"]) > 0), _f(max(s.below20_s) * 1e3, 0),
                     _f(s.extra["est_min"]), "-" if s.estimate_stop is None else
                     f"{s.estimate_stop[0]:.3f} s, cable {s.estimate_stop[1] + 1}",
                     _f(s.max_over(s.id2, s.fc)), _f(s.extra["pose_err_max_mm"])])
    p = load_robot("corhda").tension
    slack = d["slack_n"]
    L += [f"Same picks, stops disarmed, cycle time swept ({dm['picks']} picks):", ""] + _table(
        ["cycle s", "picks/min", "v max", "a max", "min true f N", f"slack cables (< {slack:g} N)",
         f"max time < {p.f_min_n:g} N ms", "min estimate N", "armed stop would trip", "FC id2 %", "pose err max mm"],
        rows)
    L += [f"HC-e is clean (no stop and every cable >= {p.f_min_n:g} N) from {_cyc(d.get('clean_from_s'))}; no cable "
          f"below {slack:g} N from {_cyc(d.get('no_slack_from_s'))}.", ""]
    if d["whatif"]:
        rows = []
        for (T, name), s in sorted(d["whatif"].items()):
            base = d["sweep"].get(T)
            rows.append([f"{T:g}", name, _f(s.min_true.min()), _f(base.min_true.min()) if base else "-",
                         _f(s.max_over(s.id2, s.fc)), _f(base.max_over(base.id2, base.fc)) if base else "-",
                         _f(s.extra["pose_err_max_mm"]), _f(base.extra["pose_err_max_mm"]) if base else "-"])
        L += ["One refinement of the improved HC-e switched back to the thesis's term at a time (`REFINEMENTS_OFF`: "
              + "; ".join(f"`{k}` = {v}" for k, v in REFINEMENTS_OFF.items())
              + "), and `thesis` = the kind `hce_thesis`. 'default' columns: the sweep above.", ""] + _table(
            ["cycle s", "switched off", "min true f N", "default", "FC id2 %", "default", "pose err max mm",
             "default"], rows)
    return L


def _accuracy_section(a: Mapping[str, Any], th: Mapping[str, Any], cfg: Mapping[str, Any]) -> list[str]:
    t = th["table_5_38"]["rows"]
    ap = cfg["approach"]
    L = ["## 7. Positioning accuracy and repeatability (thesis 5.3.2, Table 5.38)", "",
         f"{a['n_points']} points x {a['repetitions']} approaches, {cfg['ee']}, P commanded, true P measured (mean "
         f"of the last {ap['average_s']:g} s of a {ap['dwell_s']:g} s dwell). Plant: `{cfg['profile']}` with the "
         "frame anchors of `accuracy_grid.yaml`, homed at the home pose. eps = error, zeta = repeatability (std of "
         "the approaches). Cells: sim (thesis, HC-e).", ""]
    for kind in ("hce", "ikc"):
        if a.get(kind, {}).get("n_failed"):
            L += [f"{KIND_LABEL[kind]}: {a[kind]['n_failed']} of {a['n_points']} points did not complete their "
                  "approaches (plan not executed) and are left out of the statistics.", ""]
    rows = []
    for kind in ("hce", "ikc"):
        if kind not in a:
            continue
        r = a[kind]
        for key, lab, thk, nd in (("eps_max_mm", "eps_max [mm]", "eps_max_mm", 2),
                                  ("eps_mean_mm", "eps_mean [mm]", "eps_mean_mm", 2),
                                  ("zeta_max_mm", "zeta_max [um]", "zeta_max_mm", 1),
                                  ("zeta_mean_mm", "zeta_mean [um]", "zeta_mean_mm", 1)):
            scale = 1e3 if key.startswith("zeta") else 1.0
            ref = t[thk] if kind == "hce" else [None] * 4
            rows.append([KIND_LABEL[kind], lab] + [_pair(r[key][j] * scale, None if ref[j] is None else ref[j] * scale,
                                                         nd) for j in range(4)])
    return L + _table(["ctrl", "", "x", "y", "z", "xyz"], rows)


def _sensitivity_section(sens: Mapping[str, Any], cfg: Mapping[str, Any]) -> list[str]:
    L = ["## 8. Sensitivity to the parameters the thesis does not give", "",
         f"One parameter of the `{cfg['profile']}` truth changed at a time (the controller's model stays corhda.yaml), "
         f"tests {', '.join(sens['tests'])}, {cfg['cycles']} cycle(s). Max FC id2 [%] / min true tension [N].", ""]
    for p in sens["parameters"]:
        rows = []
        for v in p["values"]:
            row = [f"{float(v):g}" + (" (model)" if float(v) == float(p["model"]) else "")
                   + (" (base)" if float(v) == float(p["base"]) else "")]
            for t in sens["tests"]:
                for kind in cfg["controllers"]:
                    s = sens["runs"].get((p["kind"], float(v), t, kind))
                    row.append("-" if s is None else f"{_f(s.max_over(s.id2, s.fc))} / {_f(s.min_true.min())}")
            rows.append(row)
        hdr = [p["name"]] + [f"{t} {KIND_LABEL[k]}" for t in sens["tests"] for k in cfg["controllers"]]
        L += _table(hdr, rows)
    spans = []
    for p in sens["parameters"]:
        for t in sens["tests"]:
            for kind in cfg["controllers"]:
                runs = [sens["runs"][(p["kind"], float(v), t, kind)] for v in p["values"]
                        if (p["kind"], float(v), t, kind) in sens["runs"]]
                if runs:
                    ids = [r.max_over(r.id2, r.fc) for r in runs]
                    mins = [r.min_true.min() for r in runs]
                    spans.append((kind, t, p["name"], max(ids) - min(ids), max(mins) - min(mins)))
    for kind in cfg["controllers"]:
        for t in sens["tests"]:
            sub = [x for x in spans if x[0] == kind and x[1] == t]
            if sub:
                a = max(sub, key=lambda x: x[3])
                b = max(sub, key=lambda x: x[4])
                L.append(f"- {KIND_LABEL[kind]}, test {t}: FC id2 moves most with {a[2]} ({_f(a[3])} points over the "
                         f"range), the minimum tension with {b[2]} ({_f(b[4])} N).")
    return L + [""]


def _differences_section(result: SuiteResult) -> list[str]:
    """Comparisons with the thesis, each computed from the runs and thesis_tables.yaml."""
    S, th = result.sections, result.thesis
    L = ["## 9. Where the simulation differs from the thesis", "",
         "Each line compares our runs with the thesis's table of the same test; the direction is computed.", ""]
    P = S.get("paths", {})
    for t in sorted(P):
        if "hce" not in P[t]:
            continue
        tt = th["corhda_tests"][t]
        a, b = _fc_pc(P[t]["hce"], tt)
        fc = _thesis_fc_mask(tt)
        ta, tb = max(np.asarray(tt["id2_hc"])[fc]), max(np.asarray(tt["id2_hc"])[~fc])
        L.append(f"- test {t}: HC-e FC id2 {_f(a)} % is {_cmp(a, ta, 'above', 'below')} the thesis's {_f(ta)} %, "
                 f"PC id2 {_f(b)} % {_cmp(b, tb, 'above', 'below')} its {_f(tb)} %"
                 + (f"; IKC max id2 {_f(np.nanmax(P[t]['ikc'].id2))} % against {_f(max(tt['id2_ik']))} %"
                    if "ikc" in P[t] else "") + ".")
    T517 = S.get("table_5_17", {})
    for t, s in T517.items():
        tt = th["table_5_17"][t]
        L.append(f"- Table 5.17 test {t}: IKC max id3 {_f(np.nanmax(s.id3))} % against the thesis's "
                 f"{_f(max(tt['id3']))} %, max id2 {_f(np.nanmax(s.id2))} % against {_f(max(tt['id2']))} % "
                 f"(max desired tension here {_f(s.extra['f_des_max'], 0)} N).")
    b = S.get("bench", {})
    for rate, r in sorted(b.get("fast_ramps", {}).items()):
        j = sorted(b["fast_ramps"]).index(rate)
        tv = th["table_5_15"]["rows"]["f_actUp"]["id2"][j]
        L.append(f"- Bench ramp at {rate:g} N/s: Up id2 {_f(r['up']['id2'])} % is "
                 f"{_cmp(r['up']['id2'], tv, 'above', 'below')} the thesis's {_f(tv)} %.")
    acc = S.get("accuracy", {})
    if "hce" in acc:
        t538 = th["table_5_38"]["rows"]
        h = acc["hce"]["eps_mean_mm"][3]
        z = acc["hce"]["zeta_mean_mm"][3]
        L.append(f"- Accuracy: HC-e mean error {_f(h, 2)} mm is {_cmp(h, t538['eps_mean_mm'][3], 'above', 'below')} "
                 f"the thesis's {_f(t538['eps_mean_mm'][3], 2)} mm (set by the declared anchor perturbation here, by "
                 f"the uncalibrated geometry there); repeatability {_f(z * 1e3, 1)} um against "
                 f"{_f(t538['zeta_mean_mm'][3] * 1e3, 0)} um.")
    md = S.get("max_dynamics", {})
    keys = sorted(k for k in md if isinstance(k, tuple) and k[2] == "hce")
    if keys:
        s = md[keys[-1]]
        f_min = load_robot("corhda").tension.f_min_n
        taut = s.min_true.min() >= f_min
        L.append(f"- Max dynamics: the thesis judged 'cables always taut' from torque tracking alone; here, at "
                 f"{keys[-1][0]:g} m/s, HC-e's minimum true tension is {_f(s.min_true.min())} N: every cable "
                 f"{'stays' if taut else 'does not stay'} >= {f_min:g} N.")
    return L + [""]


def _runtime_section(result: SuiteResult) -> list[str]:
    rows = []
    per: dict[str, list[float]] = {}
    for sec, _name, sim, wall in result.timings:
        a = per.setdefault(sec, [0.0, 0.0, 0])
        a[0] += sim
        a[1] += wall
        a[2] += 1
    for sec, (sim, wall, n) in per.items():
        rows.append([sec, n, _f(sim, 1), _f(wall, 1), _f(sim / wall if wall else float("nan"), 1)])
    tot_sim = sum(v[0] for v in per.values())
    tot_wall = sum(v[1] for v in per.values())
    rows.append(["total", sum(v[2] for v in per.values()), _f(tot_sim, 1), _f(tot_wall, 1),
                 _f(tot_sim / tot_wall if tot_wall else float("nan"), 1)])
    load = result.load_average
    return ["## 10. Runtime", "",
            f"Whole suite {result.wall_s / 60:.1f} min wall in one process on {os.cpu_count()} cores, load average "
            f"{load[0]:.1f} / {load[1]:.1f} (last minute / last five minutes) at the start. Real-time factor = "
            "simulated time (incl. "
            "homing, tensioning, holds) / wall time (incl. set-up and FD).", ""] + \
        _table(["section", "runs", "simulated s", "wall s", "RTF"], rows)
