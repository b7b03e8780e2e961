"""corhda calibrate: the readings' plumbing (counts, FE and the controller's stretch model into the bundle
adjustment), the overlay every node loads, the HOLD segments of a bag, one-line errors, and
docs/calibration.md's generated sections (the tool's output, not typed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from corhda_eval import calibrate as cb
from corhda_kinematics import calibration as cal
from corhda_kinematics.robot import load_robot
from corhda_kinematics.winch import following_error_counts, motor_torque

ROOT = Path(__file__).resolve().parents[3]
ROBOT = load_robot("corhda")


def _synthetic_runs(model, truth_geometry, n: int = 45, seed: int = 0) -> cb.Runs:
    """Holds as a drive would report them on a plant of ``truth_geometry`` that obeys the controller's
    cable model exactly: counts = xi (U(l + span, f) + c), FE = c'_f tau(f) at rest."""
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(0.35, 0.85, n), rng.uniform(1.0, 1.25, n), rng.uniform(0.5, 1.3, n),
                             rng.uniform(-0.2, 0.2, (n, 3))])
    home = np.asarray(model.home_pose, float)
    f = np.vstack([np.zeros(8), rng.uniform(30.0, 150.0, (n, 8))])
    allp = np.vstack([home, poses])
    s, b, _, _ = cb.stretch_terms(model, "ee1", f)
    offsets = rng.normal(0.0, 0.01, 8)
    lam = cal.Model.of(truth_geometry)
    y, _ = cal.predict(lam, cal.Unknowns(lam.theta0(), offsets, allp),
                       cal.Observations.make(np.zeros((n + 1, 8)), allp, s, b))
    counts = y * model.winch.counts_per_m
    z = np.zeros(8)
    fe = following_error_counts(model.drive, motor_torque(model.winch, model.friction, f, z, z))
    guess = allp + np.vstack([np.zeros(6), rng.normal(0.0, 2e-3, (n, 6))])
    holds = [cb.Hold(guess[k], counts[k], fe[k], 0.0, None, allp[k]) for k in range(1, n + 1)]
    homing = cb.Hold(home, counts[0], fe[0], 0.0, np.zeros(8), home)
    return cb.Runs("synthetic", "ee1", holds, homing)


def _truth(seed: int = 3):
    import dataclasses

    rng = np.random.default_rng(seed)
    g = ROBOT.geometry
    return dataclasses.replace(g, frame_anchors_m=g.frame_anchors_m + rng.normal(0, 1.5e-3, (8, 3)),
                               ee_anchors_m=g.ee_anchors_m + rng.normal(0, 0.3e-3, (8, 3)),
                               pulley_radius_m=g.pulley_radius_m + rng.uniform(-1e-3, 1e-3, 8))


def test_readings_through_the_controllers_cable_model_fit_exactly_and_recover_the_geometry():
    truth = _truth()
    runs = _synthetic_runs(ROBOT, truth)
    res = cb.fit(ROBOT, cb.observations(ROBOT, runs, "ee1"), prior_weight=0.0)
    assert res.residual_rms_m < 1e-8                                 # the plumbing and the model agree
    # the homing fixes the frame's placement but for the frame and EE frame moved together (gauge):
    # gauge-free, the geometry is recovered
    free = cb.rigid_residual(res.geometry.frame_anchors_m, truth.frame_anchors_m)
    assert np.abs(free).max() < 1e-6
    assert np.abs(res.geometry.pulley_radius_m - truth.pulley_radius_m).max() < 1e-6
    assert abs(res.model.compliance(res.theta)) < 1e-8                # EA right: no change


def test_the_overlay_carries_commissioning_over_and_loads_as_a_robot_description(tmp_path):
    comm = tmp_path / "commissioned.yaml"
    comm.write_text(yaml.safe_dump({"schema_version": 1, "overlay_of": "corhda", "description": "commissioned",
                                    "overrides": {"cable": {"axial_stiffness_n": 80000.0},
                                                  "drive": {"fe_per_torque_counts_per_nm": 5100.0}},
                                    "uncertainty": {}, "identification": {}}))
    model = load_robot(comm)
    truth = _truth()
    res = cb.fit(model, cb.observations(model, _synthetic_runs(model, truth), "ee1"))
    out = tmp_path / "calibrated.yaml"
    rb = cb.write_overlay(res, model, str(comm), "synthetic", out)
    raw = yaml.safe_load(out.read_text())
    assert raw["overlay_of"] == "corhda" and "commissioned" in raw["description"]
    assert rb.drive.fe_per_torque_counts_per_nm == 5100.0             # commissioning's value kept
    assert rb.cable.axial_stiffness_n == pytest.approx(80000.0, rel=1e-4)
    np.testing.assert_allclose(rb.geometry.frame_anchors_m, res.geometry.frame_anchors_m, atol=1e-7)
    np.testing.assert_allclose(rb.geometry.pulley_radius_m, res.geometry.pulley_radius_m, atol=1e-7)
    assert np.shape(raw["uncertainty"]["geometry"]["frame_anchors_m"]) == (8, 3)
    assert "geometry.gauge" in raw["identification"]


def test_the_hold_segments_of_a_bag_are_read():
    runs = cb.runs_from_bag(ROOT / "bags" / "sample_cycle", ROBOT, min_hold_s=0.05)
    assert len(runs.holds) >= 1 and runs.homing is None
    for h in runs.holds:
        assert h.counts.shape == (8,) and np.all(np.isfinite(h.counts))
        assert h.pose_true is not None and np.linalg.norm(h.pose_true[:3] - h.pose_cmd[:3]) < 0.01


@pytest.mark.parametrize("argv, message", [
    ([], "give exactly one of --profile"),
    (["--profile", "thesis_like", "--bag", "x"], "give exactly one of --profile"),
    (["--profile", "thesis_like", "--out", "c.txt"], "--out c.txt: expected a .yaml file"),
    (["--profile", "thesis_like"], "--out calibrated.yaml is required"),
    (["--profile", "thesis_like", "--out", "c.yaml", "--groups", "frame_anchors,wheels"], "--groups"),
    (["--profile", "no_such_plant", "--out", "c.yaml"], "cannot read plant profile"),
    (["--bag", "no/such/bag", "--out", "c.yaml"], "--bag no/such/bag"),
    (["--bag", str(ROOT / "bags" / "sample_cycle"), "--out", "c.yaml"], "no HOLD segment of at least"),
    (["--population", "-1"], "--population"),
])
def test_bad_input_gives_a_one_line_error(argv, message, capsys, tmp_path, monkeypatch, corhda):
    monkeypatch.chdir(tmp_path)
    assert corhda(["calibrate", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "c.yaml").exists()


def _section(text: str, begin: str, end: str) -> str:
    assert begin in text and end in text
    return begin + text.split(begin, 1)[1].split(end, 1)[0] + end


def test_docs_calibration_proof_is_what_the_tool_renders_from_its_results():
    doc = (ROOT / "docs" / "calibration.md").read_text()
    data = json.loads(cb.results_path(ROOT / "docs" / "calibration.md").read_text())
    assert _section(doc, cb.BEGIN, cb.END) == cb.proof_text(data, data["command"])
    assert any(r["plant"] == "thesis_like" for r in data["results"])


@pytest.mark.slow  # ~17 s: every pose set of the table
def test_docs_calibration_observability_table_regenerates():
    doc = (ROOT / "docs" / "calibration.md").read_text()
    section = _section(doc, cb.OBS_BEGIN, cb.OBS_END)
    command = section.split("Generated by `", 1)[1].split("`", 1)[0]
    poses = int(command.split("--poses ", 1)[1].split()[0])
    rows = cb.observability_rows(ROBOT, "ee1", cb.plan_poses(ROBOT, "ee1", poses))
    assert section == cb.observability_table(rows, command)
