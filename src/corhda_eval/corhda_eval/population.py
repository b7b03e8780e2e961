"""The plant population of the robustness sweep (``scenarios/validation/robustness.yaml``): its file,
the sampled plants and their truth profiles, and the population's hard corner. Read by the sweep
(corhda_eval.robustness), the stop suite and self-calibration's population runs (corhda_eval.calibrate).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from corhda_kinematics import schema

#: a plant's scalar parameter columns (flat_values), in the sweep's CSV order
PARAM_COLUMNS = ("cable_ea_factor", "cable_damping_s", "winch_inertia_kgm2", "friction_scale", "stiction_nm",
                 "fe_gain_factor", "pulley_radius_offset_m", "frame_anchor_sigma_m", "ee_anchor_sigma_m",
                 "ee_mass_factor", "torque_noise_nm", "fe_noise_counts", "current_time_constant_s",
                 "disturbance_force_n", "disturbance_moment_nm", "disturbance_correlation_s")


class RobustnessError(ValueError):
    """Bad options or an output directory of another sweep (the message says why)."""


def config_path() -> Path:
    from corhda_eval.validation.scenarios import default_scenario_dir

    return default_scenario_dir() / "robustness.yaml"


#: the population file: a non-empty ``population`` (the other sections are read by key where used)
POPULATION_FILE = schema.Map({"population": schema.Map(other=schema.Value(), nonempty=True)}, other=schema.Value())


def load_config(path: Path | None = None) -> dict[str, Any]:
    """The population file as read (a mapping with a non-empty ``population``; its entries are read
    where they are used); one-line RobustnessErrors naming the file."""
    p = path or config_path()
    cfg = schema.read_yaml(Path(p), "the population file", RobustnessError)
    schema.check(POPULATION_FILE, cfg, RobustnessError, str(p))
    return cfg


# ----------------------------------------------------------------------------------------
# the population


def sample_population(cfg: Mapping[str, Any], n: int, seed: int) -> list[dict[str, Any]]:
    """N plants: for each the sampled values (one per population entry, per-cable arrays where
    the entry says so) and its own noise seed. Plant k depends only on (seed, k). An entry with
    ``stream: s`` (s >= 1) draws from its own generator (seed, k, s): entries added that way leave
    every other draw of a plant as it was."""
    plants = []
    for k in range(int(n)):
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), k]))
        streams: dict[int, np.random.Generator] = {}
        values: dict[str, Any] = {}
        for name, spec in cfg["population"].items():
            s = spec.get("stream", 0)
            if not isinstance(s, int) or isinstance(s, bool) or s < 0:
                raise RobustnessError(f"population.{name}.stream: expected an integer >= 0, got {s!r}")
            gen = rng if s == 0 else streams.setdefault(s, np.random.default_rng(
                np.random.SeedSequence([int(seed), k, s])))
            shape: Any = ()
            if spec.get("per_cable") is True:
                shape = (8,)
            elif isinstance(spec.get("per_cable"), int):
                shape = (8, int(spec["per_cable"]))
            d = spec["dist"]
            if d == "uniform":
                v = gen.uniform(spec["low"], spec["high"], shape)
            elif d == "loguniform":
                v = np.exp(gen.uniform(math.log(spec["low"]), math.log(spec["high"]), shape))
            elif d == "normal_sigma":
                v = gen.normal(0.0, spec["value"], shape)
            else:
                raise RobustnessError(f"population.{name}.dist: unknown distribution {d!r}")
            values[name] = np.asarray(v).tolist()
        values["drive_split"] = float(rng.uniform(0.0, 1.0))      # share of K_pos in the c'_f factor
        plants.append({"index": k, "seed": int(rng.integers(0, 2**31 - 1)), "values": values})
    return plants


def plant_changes(values: Mapping[str, Any], model) -> dict[str, Any]:
    """The sampled values as changes of the base plant profile (corhda_eval.validation.scenarios.derive_profile)."""
    ch: dict[str, Any] = {
        "robot_overrides.cable.axial_stiffness_n": float(values["cable_ea_factor"]) * model.cable.axial_stiffness_n,
        "robot_overrides.cable.damping_time_s": float(values["cable_damping_s"]),
        "robot_overrides.winch.inertia_kgm2": float(values["winch_inertia_kgm2"]),
        "friction.scale": float(values["friction_scale"]),
        "friction.stiction_nm": float(values["stiction_nm"]),
        "robot_overrides.geometry.pulley_radius_m":
            (np.asarray(model.geometry.pulley_radius_m) + np.asarray(values["pulley_radius_offset_m"])).tolist(),
        "geometry_offsets_m.frame_anchors": np.clip(values["frame_anchor_sigma_m"], -0.05, 0.05).tolist(),
        "geometry_offsets_m.ee_anchors": np.clip(values["ee_anchor_sigma_m"], -0.05, 0.05).tolist(),
        "noise.torque_nm": float(values["torque_noise_nm"]),
        "noise.fe_counts": float(values["fe_noise_counts"]),
        "drive.current_time_constant_s": float(values["current_time_constant_s"]),
    }
    # the EE's random disturbance wrench (plant: first-order Gauss-Markov per axis, sigma and correlation time)
    for name, key in (("disturbance_force_n", "disturbance.random_force_n"),
                      ("disturbance_moment_nm", "disturbance.random_moment_nm"),
                      ("disturbance_correlation_s", "disturbance.correlation_time_s")):
        if name in values:
            ch[key] = float(values[name])
    u = float(values["fe_gain_factor"])
    a = float(values["drive_split"])
    kv = model.drive.velocity_gain / u ** (1.0 - a)
    ch["robot_overrides.drive.velocity_gain"] = kv
    # the plant's c'_f = cpr / (K_v K_pos) = u c'_f(model): K_pos takes the rest of the factor
    ch["drive.position_gain_per_s"] = model.winch.counts_per_rad / (u * model.drive.fe_per_torque_counts_per_nm * kv)
    for ee in model.end_effectors:
        ch[f"robot_overrides.end_effectors.{ee}.mass_kg"] = model.ee(ee).mass_kg * float(values["ee_mass_factor"])
    return ch


def plant_profile(plant: Mapping[str, Any], cfg: Mapping[str, Any], model=None):
    from corhda_eval.validation.scenarios import derive_profile
    from corhda_kinematics.robot import load_robot

    model = model or load_robot("corhda")
    ch = plant_changes(plant["values"], model)
    ch.update({k: v for k, v in (cfg.get("fixed") or {}).items()})
    ch["noise.seed"] = int(plant["seed"])
    return derive_profile(cfg.get("base_profile", "nominal"), ch, f"population_{plant['index']:04d}")


def flat_values(plant: Mapping[str, Any]) -> dict[str, float]:
    """Scalar columns of a plant: arrays as their largest magnitude (radius) or RMS (anchors)."""
    v = plant["values"]
    out = {}
    for name in PARAM_COLUMNS:
        if name not in v:                       # a population file without this entry
            out[name] = float("nan")
            continue
        a = np.asarray(v[name], dtype=float)
        if a.ndim == 0:
            out[name] = float(a)
        elif name == "pulley_radius_offset_m":
            out[name] = float(a[np.argmax(np.abs(a))])
        else:
            out[name] = float(np.sqrt(np.mean(a * a)))
    return out


# ----------------------------------------------------------------------------------------
# the hard corner


def quantile(spec: Mapping[str, Any], x: float) -> float:
    """Where ``x`` lies in its entry's distribution, 0..1 (the CDF: the plant's expected rank)."""
    d = spec["dist"]
    if d == "uniform":
        q = (float(x) - spec["low"]) / (spec["high"] - spec["low"])
    elif d == "loguniform":
        q = math.log(float(x) / spec["low"]) / math.log(spec["high"] / spec["low"])
    else:
        raise RobustnessError(f"hard corner: a {d} entry has no rank of its own (use a uniform or loguniform one)")
    return min(max(q, 0.0), 1.0)


def corner_weights(cfg: Mapping[str, Any], summary: Mapping[str, Any], source: str = "summary") -> dict[str, float]:
    """The hard corner's weights: the rank correlations of the minimum true tension with each of the
    corner's parameters (``hard_corner.parameters``) that a normal sweep computed (its summary's
    ``rank_correlation_min_tension``, target kind and scenario)."""
    hc = cfg.get("hard_corner") or {}
    names = list(hc.get("parameters") or [])
    if not names:
        raise RobustnessError("the population file has no hard_corner.parameters")
    rc = summary.get("rank_correlation_min_tension") or {}
    missing = [n for n in names if n not in rc]
    if missing:
        raise RobustnessError(f"{source}: no rank correlation for {', '.join(missing)} (a normal sweep's summary.json "
                              "with the target kind computes them)")
    for n in names:
        spec = cfg["population"].get(n)
        if spec is None or spec.get("per_cable"):
            raise RobustnessError(f"hard_corner.parameters: {n} is not a scalar population entry")
    return {n: float(rc[n]) for n in names}


def corner_score(plant: Mapping[str, Any], cfg: Mapping[str, Any], weights: Mapping[str, float]) -> float:
    """Composite score, higher = harder: -sum_p rho_p (q_p - 1/2), q_p the plant's quantile of p.
    A parameter whose rank correlates positively with the minimum tension scores where it is low."""
    return float(-sum(w * (quantile(cfg["population"][n], plant["values"][n]) - 0.5) for n, w in weights.items()))


def hard_corner_population(cfg: Mapping[str, Any], n: int, seed: int,
                           weights: Mapping[str, float]) -> list[dict[str, Any]]:
    """The hard corner of N plants: the N of the normal population's first N / share plants (seed
    ``seed``, the same plants a normal sweep of that size runs) with the highest corner score, in
    index order (a plant keeps its index: population_0137 is the same plant in both)."""
    share = float((cfg.get("hard_corner") or {}).get("share", 0.1))
    if not 0.0 < share <= 1.0:
        raise RobustnessError(f"hard_corner.share: {share} must be in (0, 1]")
    pool = sample_population(cfg, int(math.ceil(int(n) / share - 1e-9)), seed)
    for p in pool:
        p["corner_score"] = corner_score(p, cfg, weights)
    worst = sorted(pool, key=lambda p: (-p["corner_score"], p["index"]))[:int(n)]
    return sorted(worst, key=lambda p: p["index"])


def default_weights_path() -> Path:
    from corhda_eval.validation.scenarios import repo_root

    return repo_root() / "docs" / "robustness" / "summary.json"


def load_weights(cfg: Mapping[str, Any], path: Path | None = None) -> tuple[dict[str, float], str]:
    """(weights, their source) from a normal sweep's summary.json (default: docs/robustness/summary.json)."""
    p = Path(path) if path else default_weights_path()
    try:
        summary = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise RobustnessError(f"--corner-weights {p}: cannot read a sweep summary ({exc})") from exc
    if summary.get("population", "normal") != "normal":
        raise RobustnessError(f"--corner-weights {p}: the summary of a {summary['population']} sweep, "
                              "not of the normal population")
    return corner_weights(cfg, summary, str(p)), str(p)
