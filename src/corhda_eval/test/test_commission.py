"""Commissioning recovers the parameters of a plant it does not know, through the drive interface
only (corhda_eval.commission), and its overlay loads as a robot description. The truth is read
here, by the test, to judge the result; the commissioning code never sees it (it gets the
profile only to run motions on the simulated plant's drives)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from corhda_eval import commission as cm
from corhda_eval.validation import derive_profile
from corhda_hw_sim.drive import PlantFriction
from corhda_kinematics.robot import RobotDescriptionError, load_robot
from corhda_kinematics.winch import friction_torque

#: a plant far from the model: stiffer cables, a heavier drum, more friction, another drive gain,
#: a heavier EE, the thesis_like noise
PERTURBED = {"robot_overrides.cable.axial_stiffness_n": 1.3e5, "robot_overrides.winch.inertia_kgm2": 300e-6,
             "friction.scale": 1.3, "drive.position_gain_per_s": 92.0,
             "robot_overrides.end_effectors.ee1.mass_kg": 0.70, "noise.torque_nm": 0.03, "noise.fe_counts": 20.0}
#: stated tolerances (docs/robustness.md "Commissioning"): relative, friction on max |tau_F| of Table 3.4 x 3.5
TOLERANCE = {"drive.fe_per_torque_counts_per_nm": 0.01, "drive.position_gain_per_s": 0.06,
             "winch.inertia_kgm2": 0.06, "cable.axial_stiffness_n": 0.10, "end_effectors.ee1.mass_kg": 0.04,
             "friction": 0.05}


@pytest.fixture(scope="module")
def commissioned():
    prof = derive_profile("nominal", PERTURBED, "perturbed")
    result, runs = cm.commission_profile(prof, ee="ee1")
    return prof, result, runs


@pytest.mark.slow  # commissioning a plant: ~9 s
def test_commissioning_recovers_the_perturbed_parameters(commissioned):
    prof, res, _ = commissioned
    truth = {"drive.fe_per_torque_counts_per_nm": prof.drive.fe_per_torque_counts_per_nm,
             "drive.position_gain_per_s": prof.drive.position_gain_per_s,
             "winch.inertia_kgm2": prof.robot.winch.inertia_kgm2,
             "cable.axial_stiffness_n": prof.robot.cable.axial_stiffness_n,
             "end_effectors.ee1.mass_kg": prof.robot.ee("ee1").mass_kg}
    for key, true in truth.items():
        got = res.get(key)
        assert abs(got.value - true) <= TOLERANCE[key] * true, (key, got.value, true)
        assert abs(got.model_value - true) > TOLERANCE[key] * true, key        # the model was off
    # friction: the fitted Eq. 3.3 curve against the plant's on the thesis grid (both directions)
    fitted = load_robot("corhda")
    from corhda_kinematics.robot import FrictionModel
    fr = FrictionModel(fitted.friction.v_low_mps, fitted.friction.v_high_mps,
                       np.asarray(res.get("friction.positive").value), np.asarray(res.get("friction.negative").value))
    truth_fr = PlantFriction(prof.robot.friction, prof.friction, 1.0)
    g = 9.81
    mm, vv = np.meshgrid(np.asarray(cm.RIG_MASSES_KG), np.asarray(cm.RIG_SPEEDS_MPS), indexing="ij")
    f = np.concatenate([mm.ravel(), mm.ravel()]) * g
    v = np.concatenate([vv.ravel(), -vv.ravel()])
    t_true = truth_fr.exact(f, v)
    err = np.abs(friction_torque(fr, f, v) - t_true).max() / np.abs(t_true).max()
    assert err <= TOLERANCE["friction"], err


@pytest.mark.slow  # commissioning a plant: ~9 s
def test_uncertainties_are_reported_and_not_identified_parameters_named(commissioned):
    _, res, _ = commissioned
    for v in res.values:
        s = np.asarray(v.sigma, dtype=float)
        assert np.all(np.isfinite(s)) and np.all(s >= 0.0), v.key
    assert set(res.not_identified) == {"cable.damping_time_s", "geometry.pulley_radius_m"}


@pytest.mark.slow  # commissioning a plant: ~9 s
def test_overlay_loads_as_a_robot_description(commissioned, tmp_path):
    _, res, _ = commissioned
    out = tmp_path / "calibrated.yaml"
    out.write_text(yaml.safe_dump(cm.overlay(res, "corhda"), sort_keys=False))
    rb = load_robot(out)
    assert rb.cable.axial_stiffness_n == pytest.approx(res.get("cable.axial_stiffness_n").value)
    assert rb.drive.fe_per_torque_counts_per_nm == pytest.approx(res.get("drive.fe_per_torque_counts_per_nm").value)
    assert rb.ee("ee1").mass_kg == pytest.approx(res.get("end_effectors.ee1.mass_kg").value)
    # c'_f K_v K_pos consistency of the drive model
    assert rb.winch.counts_per_rad / (rb.drive.velocity_gain * rb.drive.position_gain_per_s) == pytest.approx(
        rb.drive.fe_per_torque_counts_per_nm, rel=1e-9)
    base = load_robot("corhda")
    np.testing.assert_array_equal(rb.geometry.frame_anchors_m, base.geometry.frame_anchors_m)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"schema_version": 1, "overlay_of": "corhda", "overrides": {"cable": {"ea": 1}}}))
    with pytest.raises(RobotDescriptionError, match="cable.ea: not a key"):
        load_robot(bad)


@pytest.mark.slow  # commissioning a plant: ~9 s
def test_recorded_runs_give_the_same_result(commissioned, tmp_path):
    """--bag: the same fits on the runs written as a bag (what real drives would record)."""
    _, res, runs = commissioned
    bag = cm.save_runs(runs, tmp_path / "runs")
    again = cm.fit_all(cm.load_runs(bag), load_robot("corhda"), "bag")
    for v in res.values:
        np.testing.assert_allclose(np.asarray(again.get(v.key).value, dtype=float), np.asarray(v.value, dtype=float),
                                   rtol=2e-3, atol=1e-9, err_msg=v.key)


def test_cli_rejects_bad_input(tmp_path, capsys, corhda):
    assert corhda(["commission", "--out", str(tmp_path / "x.yaml")]) == 2
    assert "exactly one of --profile" in capsys.readouterr().err
    assert corhda(["commission", "--profile", "nominal", "--out", str(tmp_path / "x.txt")]) == 2
    assert "expected a .yaml" in capsys.readouterr().err
    assert corhda(["commission", "--bag", str(tmp_path / "none"), "--out", str(tmp_path / "x.yaml")]) == 2
    assert "commissioning_runs.yaml" in capsys.readouterr().err
    assert not (tmp_path / "x.yaml").exists()
