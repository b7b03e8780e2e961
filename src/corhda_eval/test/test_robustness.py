"""The plant population sweep (corhda_eval.robustness): the sampled distribution, a 4-plant
sweep on a 2-worker Dask LocalCluster, per-plant files and resume, the report."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from corhda_eval import population
from corhda_eval import robustness as rb
from corhda_kinematics.robot import load_robot


def test_the_population_file_loads_and_a_bad_one_is_refused_on_one_line(tmp_path):
    import yaml

    shipped = population.config_path()
    assert population.load_config() == yaml.safe_load(shipped.read_text())          # as read: nothing converted
    bad = tmp_path / "pop.yaml"
    for text, message in (("section: robustness\n", r"population: missing; expected a non-empty mapping"),
                          ("population: {}\n", r"population: expected a non-empty mapping, got \{\}"),
                          ("- population\n", r"top level: expected a mapping, got \['population'\]"),
                          ("population: [\n", r"invalid YAML: ")):
        bad.write_text(text)
        with pytest.raises(rb.RobustnessError, match=f"^{bad}: {message}") as e:
            population.load_config(bad)
        assert "\n" not in str(e.value)
    with pytest.raises(rb.RobustnessError, match="^cannot read the population file .*none.yaml"):
        population.load_config(tmp_path / "none.yaml")


def test_population_is_reproducible_and_inside_the_documented_ranges(cfg):
    a = population.sample_population(cfg, 50, 3)
    b = population.sample_population(cfg, 50, 3)
    assert a == b and a[:10] == population.sample_population(cfg, 10, 3)          # plant k depends on (seed, k) only
    assert a != population.sample_population(cfg, 50, 4)
    for name, spec in cfg["population"].items():
        v = np.array([p["values"][name] for p in a], dtype=float)
        if spec["dist"] in ("uniform", "loguniform"):
            assert v.min() >= spec["low"] and v.max() <= spec["high"], name
            assert v.max() - v.min() > 0.5 * (spec["high"] - spec["low"]), name     # spread over the range
        else:
            assert abs(v.std() - spec["value"]) < 0.25 * spec["value"], name
    model = load_robot("corhda")
    prof = population.plant_profile(a[0], cfg, model)
    vals = a[0]["values"]
    assert prof.robot.cable.axial_stiffness_n == pytest.approx(vals["cable_ea_factor"] * model.cable.axial_stiffness_n)
    assert prof.robot.winch.inertia_kgm2 == pytest.approx(vals["winch_inertia_kgm2"])
    assert prof.drive.fe_per_torque_counts_per_nm == pytest.approx(
        vals["fe_gain_factor"] * model.drive.fe_per_torque_counts_per_nm, rel=1e-9)     # c'_f through the gains
    assert prof.ee.mass_kg == pytest.approx(vals["ee_mass_factor"] * model.ee(prof.ee.name).mass_kg)


@pytest.mark.slow  # ~13 s: a Dask cluster
def test_four_plant_sweep_on_a_two_worker_local_cluster_resumes_and_reports(cfg, tmp_path):
    out = tmp_path / "sweep"
    seen = []
    timing = rb.run_sweep(out, 4, 7, ["benchmark"], ["hce", "ikc"], workers=2, cfg=cfg, stream=None,
                          on_result=lambda r: seen.append(r["pid"]))
    assert timing["plants_run"] == 4 and len(set(seen)) == 2          # two worker processes did the work
    files = sorted((out / "plants").glob("plant_*.csv"))
    assert [f.name for f in files] == [f"plant_{k:04d}.csv" for k in range(4)]
    rows, _ = rb.read_results(out)
    assert len(rows) == 8 and {r["kind"] for r in rows} == {"hce", "ikc"}
    for r in rows:
        assert r["status"] == "finished" and np.isfinite(r["min_true_n"])
        assert r["passed"] == (r["min_true_n"] >= 20.0 and r["fc_id2_pct"] <= 10.0)
    # resume: a plant file removed is the only one run again; the others are kept as they are
    before = files[1].read_text()
    files[2].unlink()
    again = rb.run_sweep(out, 4, 7, ["benchmark"], ["hce", "ikc"], workers=0, cfg=cfg, stream=None)
    assert again["plants_run"] == 1 and files[1].read_text() == before
    with pytest.raises(rb.RobustnessError, match="other options"):
        rb.run_sweep(out, 5, 7, ["benchmark"], ["hce", "ikc"], workers=0, cfg=cfg, stream=None)
    summary = rb.finalize(out, cfg, tmp_path / "doc" / "robustness.md", again, "test")
    assert summary["by"]["benchmark/hce"]["runs"] == 4
    with (out / "results.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == 8
    doc = (tmp_path / "doc" / "robustness.md").read_text()
    assert "| benchmark | `hce` | 4 |" in doc and "distributions.png" in doc
    assert json.loads((out / "summary.json").read_text())["plants"] == 4


def test_bad_options_are_named(cfg, tmp_path, corhda):
    with pytest.raises(rb.RobustnessError, match="scenarios"):
        rb.run_sweep(tmp_path / "a", 2, 1, ["nope"], ["hce"], workers=0, cfg=cfg, stream=None)
    with pytest.raises(rb.RobustnessError, match="kind"):
        rb.run_sweep(tmp_path / "b", 2, 1, ["benchmark"], ["hcx"], workers=0, cfg=cfg, stream=None)
    assert corhda(["robustness", "--kinds", "hce_commissioned", "--out", str(tmp_path / "c")]) == 2


def test_the_report_quotes_the_command_without_machine_paths(tmp_path, monkeypatch):
    import argparse

    monkeypatch.chdir(tmp_path)
    args = argparse.Namespace(plants=200, seed=1, workers=2, scheduler=None, commission=True,
                              scenarios="benchmark,paths", kinds=None, population=None,
                              out=str(tmp_path / "scratch" / "sweep"), doc=str(tmp_path / "docs" / "robustness.md"))
    cmd = rb._command(args)
    assert cmd == ("corhda robustness --plants 200 --seed 1 --workers 2 --commission --scenarios benchmark,paths "
                   "--out DIR --doc docs/robustness.md")
    args.doc, args.scheduler = "/elsewhere/r.md", "tcp://10.0.0.1:8786"
    assert "/elsewhere" not in rb._command(args) and "10.0.0.1" not in rb._command(args)
