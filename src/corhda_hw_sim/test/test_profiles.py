"""Plant profiles: loading, truth vs model, validation errors that name the key."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from corhda_hw_sim.profiles import PlantProfileError, available_profiles, parse_profile, resolve_profile_path
from corhda_kinematics.robot import load_robot


def _raw(name="thesis_like"):
    return yaml.safe_load(resolve_profile_path(name).read_text())


def test_packaged_profiles_load(nominal, thesis_like):
    assert {"nominal", "thesis_like"} <= set(available_profiles())
    model = load_robot("corhda")
    # nominal: the truth is the model
    assert nominal.robot.cable.axial_stiffness_n == model.cable.axial_stiffness_n
    np.testing.assert_array_equal(nominal.robot.geometry.frame_anchors_m, model.geometry.frame_anchors_m)
    assert nominal.noise.torque_nm == 0.0
    # thesis_like: a declared mismatch
    t = thesis_like.robot
    assert t.cable.axial_stiffness_n == 8.0e4 != model.cable.axial_stiffness_n
    assert np.all(t.geometry.pulley_radius_m == 0.021)
    assert t.winch.inertia_kgm2 == pytest.approx(205e-6)
    off = np.abs(t.geometry.frame_anchors_m - model.geometry.frame_anchors_m)
    assert 0.0 < off.max() < 0.005                               # mm-level survey error
    assert thesis_like.friction.scale == 1.15 and thesis_like.friction.stiction_nm > 0.0
    assert thesis_like.noise.torque_nm == 0.03 and thesis_like.noise.fe_counts == 20.0


def test_drive_gain_reproduces_cf(nominal):
    d = nominal.drive
    cpr = nominal.robot.winch.counts_per_rad
    assert cpr / (d.velocity_gain * d.position_gain_per_s) == pytest.approx(5144.71, rel=1e-12)
    assert nominal.substeps_per_period == 4 and nominal.substep_s == pytest.approx(2.5e-4)


@pytest.mark.parametrize("mutate, key", [
    (lambda r: r.update(bogus=1), "bogus"),
    (lambda r: r["drive"].update(loop_rte_hz=4000), "drive.loop_rte_hz"),
    (lambda r: r["drive"].update(loop_rate_hz=3300), "drive.loop_rate_hz"),
    (lambda r: r["noise"].update(torque_nm=-1.0), "noise.torque_nm"),
    (lambda r: r["noise"].update(fe_counts="lots"), "noise.fe_counts"),
    (lambda r: r["robot_overrides"]["cable"].update(stiffnes=1.0), "robot_overrides.cable.stiffnes"),
    (lambda r: r["robot_overrides"]["cable"].update(axial_stiffness_n=-5.0), "cable.axial_stiffness_n"),
    (lambda r: r["geometry_offsets_m"].update(frame_anchors=[[0.0, 0.0, 0.0]]), "geometry_offsets_m.frame_anchors"),
    (lambda r: r["geometry_offsets_m"].update(ee_anchors=[[0.1, 0, 0]] * 8), "geometry_offsets_m.ee_anchors"),
    (lambda r: r["sim"].update(substeps_per_drive_update=0), "sim.substeps_per_drive_update"),
    (lambda r: r.update(end_effector="ee9"), "end_effector"),
    (lambda r: r["assumptions"].update({"drive.nothing": "why"}), "assumptions.drive.nothing"),
    (lambda r: r["encoder"].update(offset_counts=[1, 2]), "encoder.offset_counts"),
])
def test_validation_names_the_key(mutate, key):
    raw = copy.deepcopy(_raw())
    mutate(raw)
    with pytest.raises(PlantProfileError, match=key.replace(".", r"\.")):
        parse_profile(raw)


def test_missing_profile_lists_packaged():
    from corhda_hw_sim.profiles import load_profile

    with pytest.raises(PlantProfileError, match="nominal"):
        load_profile("no_such_profile")


def test_a_bad_file_is_refused_on_one_line_naming_file_and_key_path(tmp_path):
    """The schema helper's error style: file, key path, what was expected; the file is untouched."""
    from corhda_hw_sim.profiles import load_profile

    for edit, needle in (
        (lambda r: r["noise"].update(fe_counts="lots"), "noise.fe_counts: expected a number in [0, 10000], got 'lots'"),
        (lambda r: r["drive"].update(brake_on_disable="yes"), "drive.brake_on_disable: expected true or false, "
                                                              "got 'yes'"),
        (lambda r: r["disturbance"].update(force_n=[1.0, 2.0]), "disturbance.force_n: shape (2,), expected (3,)"),
    ):
        raw = copy.deepcopy(_raw())
        edit(raw)
        path = tmp_path / "plant_bad.yaml"
        path.write_text(yaml.safe_dump(raw))
        before = path.read_bytes()
        with pytest.raises(PlantProfileError) as exc:
            load_profile(path)
        assert str(exc.value) == f"{path}: {needle}"
        assert path.read_bytes() == before
