"""Robustness II (issue U4): the population's disturbance draws, its hard corner selected by the
composite score, and the cost columns (corhda_eval.robustness)."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from corhda_eval import population
from corhda_eval import robustness as rb
from corhda_kinematics.robot import load_robot

DIST = ("disturbance_force_n", "disturbance_moment_nm", "disturbance_correlation_s")


def test_disturbance_draws_are_in_their_ranges_and_reach_the_plant(cfg):
    pop = population.sample_population(cfg, 200, 5)
    for name in DIST:
        spec = cfg["population"][name]
        v = np.array([p["values"][name] for p in pop])
        assert v.min() >= spec["low"] and v.max() <= spec["high"], name
        assert v.max() - v.min() > 0.8 * (spec["high"] - spec["low"]), name
    assert cfg["population"]["disturbance_force_n"]["low"] == 0.0 and cfg["population"]["disturbance_force_n"][
        "high"] == 3.0
    assert cfg["population"]["disturbance_moment_nm"]["high"] == 0.3
    # the correlation time is loguniform: its log is spread evenly over the decades
    tc = np.log10([p["values"]["disturbance_correlation_s"] for p in pop])
    lo, hi = (math.log10(cfg["population"]["disturbance_correlation_s"][k]) for k in ("low", "high"))
    assert abs(np.median(tc) - 0.5 * (lo + hi)) < 0.15 * (hi - lo)
    prof = population.plant_profile(pop[3], cfg, load_robot("corhda"))
    d = prof.disturbance
    vals = pop[3]["values"]
    assert (d.random_force_n, d.random_moment_nm, d.correlation_time_s) == pytest.approx(
        (vals["disturbance_force_n"], vals["disturbance_moment_nm"], vals["disturbance_correlation_s"]))
    assert d.active


def test_disturbance_stream_leaves_every_other_draw_as_it_was(cfg):
    without = copy.deepcopy(cfg)
    for name in DIST:
        del without["population"][name]
    a, b = population.sample_population(cfg, 20, 1), population.sample_population(without, 20, 1)
    for pa, pb in zip(a, b, strict=True):
        assert pa["seed"] == pb["seed"]
        assert {k: v for k, v in pa["values"].items() if k not in DIST} == pb["values"]
    bad = copy.deepcopy(cfg)
    bad["population"]["disturbance_force_n"]["stream"] = -1
    with pytest.raises(rb.RobustnessError, match="stream"):
        population.sample_population(bad, 1, 1)


def test_quantile_and_score_by_hand(cfg):
    spec_u = {"dist": "uniform", "low": 2.0, "high": 4.0}
    spec_l = {"dist": "loguniform", "low": 1e-3, "high": 1e-1}
    assert population.quantile(spec_u, 3.0) == pytest.approx(0.5)
    assert population.quantile(spec_l, 1e-2) == pytest.approx(0.5)
    assert population.quantile(spec_l, 1e-3) == 0.0 and population.quantile(spec_u, 5.0) == 1.0
    with pytest.raises(rb.RobustnessError, match="rank"):
        population.quantile({"dist": "normal_sigma", "value": 1.0}, 0.0)
    pc = cfg["population"]
    plant = {"values": {"cable_damping_s": pc["cable_damping_s"]["low"],          # q = 0: least damped
                        "winch_inertia_kgm2": pc["winch_inertia_kgm2"]["high"],   # q = 1: heaviest
                        "friction_scale": 0.5 * (pc["friction_scale"]["low"] + pc["friction_scale"]["high"])}}
    w = {"cable_damping_s": 0.8, "winch_inertia_kgm2": -0.3, "friction_scale": -0.1}
    # -(0.8 (0 - 0.5) - 0.3 (1 - 0.5) - 0.1 (0.5 - 0.5)) = 0.4 + 0.15
    assert population.corner_score(plant, cfg, w) == pytest.approx(0.55)


def test_hard_corner_is_the_worst_share_of_the_pool_by_the_score(cfg):
    w = {"cable_damping_s": 0.8, "winch_inertia_kgm2": -0.3, "friction_scale": -0.05}
    corner = population.hard_corner_population(cfg, 30, 2, w)
    pool = population.sample_population(cfg, 300, 2)          # share 0.1: 30 of the first 300
    assert len(corner) == 30 and [p["index"] for p in corner] == sorted(p["index"] for p in corner)
    chosen = {p["index"] for p in corner}
    scores = {p["index"]: population.corner_score(p, cfg, w) for p in pool}
    assert min(scores[i] for i in chosen) >= max(s for i, s in scores.items() if i not in chosen)
    for p in corner:                                  # a plant keeps its index and its draws
        assert p["values"] == pool[p["index"]]["values"] and p["corner_score"] == pytest.approx(scores[p["index"]])
    damp = np.array([p["values"]["cable_damping_s"] for p in corner])
    inert = np.array([p["values"]["winch_inertia_kgm2"] for p in corner])
    pd = np.array([p["values"]["cable_damping_s"] for p in pool])
    pi = np.array([p["values"]["winch_inertia_kgm2"] for p in pool])
    assert np.median(damp) < np.percentile(pd, 25) and np.median(inert) > np.median(pi)
    # the weights' signs decide the side: with damping's correlation reversed the corner is the most damped
    rev = population.hard_corner_population(cfg, 30, 2, dict(w, cable_damping_s=-0.8))
    assert np.median([p["values"]["cable_damping_s"] for p in rev]) > np.percentile(pd, 75)


def test_corner_weights_come_from_a_normal_sweeps_summary(cfg, tmp_path):
    rc = {"cable_damping_s": 0.81, "winch_inertia_kgm2": -0.29, "friction_scale": 0.04, "stiction_nm": -0.02}
    assert population.corner_weights(cfg, {"rank_correlation_min_tension": rc}) == {
        "cable_damping_s": 0.81, "winch_inertia_kgm2": -0.29, "friction_scale": 0.04}
    with pytest.raises(rb.RobustnessError, match="friction_scale"):
        population.corner_weights(cfg, {"rank_correlation_min_tension": {"cable_damping_s": 0.8,
                                                                          "winch_inertia_kgm2": 0.1}})
    p = tmp_path / "summary.json"
    p.write_text(json.dumps({"population": "normal", "rank_correlation_min_tension": rc}))
    w, src = population.load_weights(cfg, p)
    assert w["cable_damping_s"] == 0.81 and src == str(p)
    p.write_text(json.dumps({"population": "hard-corner", "rank_correlation_min_tension": rc}))
    with pytest.raises(rb.RobustnessError, match="hard-corner"):
        population.load_weights(cfg, p)
    with pytest.raises(rb.RobustnessError, match="cannot read"):
        population.load_weights(cfg, tmp_path / "nope.json")


def test_cost_columns_by_hand():
    tau = np.array([[1.0, -3.0], [1.0, 1.0], [-1.0, 1.0], [1.0, -1.0]])
    f = np.array([[30.0, 200.0], [40.0, 351.0], [25.0, 100.0], [33.0, 80.0]])
    c = rb.cost_metrics(tau, f)
    # cable 1: RMS 1; cable 2: sqrt((9 + 1 + 1 + 1) / 4) = sqrt(3), the hottest motor
    assert c == {"peak_torque_nm": 3.0, "rms_torque_nm": pytest.approx(math.sqrt(3.0)), "peak_tension_n": 351.0}
    assert all(math.isnan(v) for v in rb.cost_metrics(np.zeros((0, 2)), np.zeros((0, 2))).values())
    s = rb._cost_stats([{"peak_torque_nm": 1.0, "rms_torque_nm": 0.5, "peak_tension_n": 100.0},
                        {"peak_torque_nm": 3.0, "rms_torque_nm": float("nan"), "peak_tension_n": 300.0}])
    assert s["peak_torque_nm_max"] == 3.0 and s["peak_torque_nm_p50"] == 2.0 and s["rms_torque_nm_max"] == 0.5


def test_hard_corner_sweep_reports_its_selection_and_cost(cfg, tmp_path):
    w = {"cable_damping_s": 0.8, "winch_inertia_kgm2": -0.3, "friction_scale": 0.04}
    out = tmp_path / "corner"
    rb.run_sweep(out, 1, 3, ["benchmark"], ["hce"], workers=0, cfg=cfg, stream=None, population="hard-corner",
                 weights=w)
    rows, _ = rb.read_results(out)
    (want,) = population.hard_corner_population(cfg, 1, 3, w)
    assert len(rows) == 1 and rows[0]["plant"] == want["index"]
    r = rows[0]
    assert r["corner_score"] == pytest.approx(want["corner_score"])
    model = load_robot("corhda")
    # the plant's motor torque: below its peak limit, RMS below the peak; the peak tension above the minimum
    assert 0.0 < r["rms_torque_nm"] < r["peak_torque_nm"] <= model.winch.torque_max_nm + 1e-9
    assert r["min_true_n"] < r["peak_tension_n"]
    with pytest.raises(rb.RobustnessError, match="other options"):
        rb.run_sweep(out, 1, 3, ["benchmark"], ["hce"], workers=0, cfg=cfg, stream=None, population="hard-corner",
                     weights=dict(w, friction_scale=-0.5))
    summary = rb.finalize(out, cfg, tmp_path / "doc" / "corner.md", None, "test", weights_source="docs/x.json")
    assert summary["population"] == "hard-corner" and summary["corner"]["pool"] == 10
    doc = (tmp_path / "doc" / "corner.md").read_text()
    assert "### The hard corner" in doc and "`docs/x.json`" in doc and "| `cable_damping_s` | +0.80 | low |" in doc
    assert "peak torque [N m]" in doc and "against the rated 2.1 N m" in doc
    assert json.loads((tmp_path / "doc" / "corner" / "summary.json").read_text())["population"] == "hard-corner"
    with pytest.raises(rb.RobustnessError, match="weights"):
        rb.run_sweep(tmp_path / "x", 1, 3, ["benchmark"], ["hce"], workers=0, cfg=cfg, stream=None,
                     population="hard-corner")


def test_cli_errors_are_one_line(tmp_path, capsys, corhda):
    assert corhda(["robustness", "--calibrate", "--out", str(tmp_path / "a")]) == 2
    assert "--commission" in capsys.readouterr().err
    assert corhda(["robustness", "--kinds", "hce_commissioned_floor0", "--out", str(tmp_path / "b")]) == 2
    assert "needs --commission" in capsys.readouterr().err
    assert corhda(["robustness", "--hard-corner", "--corner-weights", str(tmp_path / "none.json"),
                 "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "cannot read a sweep summary" in err and len(err.strip().splitlines()) == 1
