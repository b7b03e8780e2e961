"""The robot-description loader: the packaged files load, bad files fail naming the key."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from corhda_kinematics.robot import RobotDescriptionError, load_robot, parse_robot, resolve_robot_path


@pytest.fixture(scope="module")
def raw() -> dict:
    return yaml.safe_load(resolve_robot_path("corhda").read_text())


def test_corhda_values_match_thesis():
    r = load_robot("corhda")
    assert r.num_cables == 8 and r.dof == 6
    # Table 4.1, first and last rows (mm -> m)
    np.testing.assert_allclose(r.geometry.frame_anchors_m[0], [0.05, 1.45, 0.1245])
    np.testing.assert_allclose(r.geometry.ee_anchors_m[7], [0.0155, 0.1, -0.06])
    assert (r.tension.f_min_n, r.tension.f_min_fd_n, r.tension.f_max_n) == (20.0, 30.0, 350.0)
    assert r.ee("ee1").mass_kg == 0.65 and r.ee("ee2").mass_kg == 1.58
    assert r.drive.fe_per_torque_counts_per_nm == 5144.71
    assert r.period_s == 0.001                                    # 1 ms cycle (L739)
    # derived (control.md 3.4.2): xi = 262144 / (2 pi 0.02) = 2.086e6 count/m; 1000 counts ~ 0.48 mm
    assert r.winch.counts_per_m == pytest.approx(2.086e6, rel=1e-3)
    assert 1000 / r.winch.counts_per_m == pytest.approx(0.48e-3, rel=0.01)
    # Eq. 4.2: 18.8 m/s motor-limited cable speed
    assert r.winch.cable_speed_max_mps == pytest.approx(18.8, abs=0.05)
    assert not hasattr(r, "control")    # geometry and physics only: gains and pairs are the nodes' parameters


def test_pulley_frames_are_orthonormal():
    g = load_robot("corhda").geometry
    for a, b in ((g.pulley_i_axis, g.swivel_axis), (g.pulley_i_axis, g.pulley_k_axis),
                 (g.swivel_axis, g.pulley_k_axis)):
        np.testing.assert_allclose(np.sum(a * b, axis=1), 0.0, atol=1e-12)
    for a in (g.pulley_i_axis, g.swivel_axis, g.pulley_k_axis):
        np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0)


def test_every_assumption_is_labelled():
    r = load_robot("corhda")
    for key in ("geometry.pulley_radius_m", "cable.axial_stiffness_n", "end_effectors.ee1.inertia_kgm2"):
        assert key in r.assumptions and len(r.assumptions[key]) > 20


def test_bench_description_loads():
    b = load_robot("bench2")
    assert b.num_cables == 2 and b.dof == 1
    assert b.period_s == 0.001


def test_arrays_are_read_only():
    r = load_robot("corhda")
    with pytest.raises(ValueError):
        r.geometry.frame_anchors_m[0, 0] = 1.0


def _set(d: dict, dotted: str, value) -> dict:
    d = copy.deepcopy(d)
    node = d
    parts = dotted.split(".")
    for p in parts[:-1]:
        node = node[p]
    if value is _DELETE:
        del node[parts[-1]]
    else:
        node[parts[-1]] = value
    return d


_DELETE = object()


@pytest.mark.parametrize("key,value,needle", [
    ("winch.drum_radius_m", _DELETE, "winch.drum_radius_m: missing"),
    ("winch.drum_radius_m", -0.02, "winch.drum_radius_m"),
    ("winch.drum_radius_m", "twenty", "winch.drum_radius_m: expected a number"),
    ("geometry.frame_anchors_m", [[0, 0, 0]] * 7, "geometry.frame_anchors_m: shape (7, 3)"),
    ("geometry.pulley_radius_m", [0.02] * 7 + [-0.01], "geometry.pulley_radius_m"),
    ("tension.f_min_fd_n", 500.0, "tension"),
    ("num_cables", 8.5, "num_cables"),
    ("end_effectors.ee1.inertia_kgm2", [[1, 2, 0], [0, 1, 0], [0, 0, 1]], "end_effectors.ee1.inertia_kgm2"),
    ("end_effectors.ee1.mass_kg", math.nan, "end_effectors.ee1.mass_kg"),
    ("end_effectors.default", "ee9", "end_effectors.default"),
    ("drive.period_s", 0.5, "drive.period_s"),
    ("drive.period_s", _DELETE, "drive.period_s: missing"),
    ("friction.v_high_mps", 0.01, "friction.v_high_mps"),
    ("schema_version", 2, "schema_version"),
])
def test_bad_values_name_the_key(raw, key, value, needle):
    with pytest.raises(RobotDescriptionError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        parse_robot(_set(raw, key, value))


@pytest.mark.parametrize("key,value,needle", [
    ("foo_bar", 1, "foo_bar: unknown key"),
    ("geometry.cable_diamter_m", 0.004, "geometry.cable_diamter_m: unknown key"),
    ("end_effectors.ee1.mass", 0.7, "end_effectors.ee1.mass: unknown key"),
    ("control", {"gains": {}}, "control: unknown key"),   # gains and pairs are no longer the robot's
    ("geometry.frame_box_m.centre", [0, 0, 0], "geometry.frame_box_m.centre: unknown key"),
])
def test_unknown_keys_are_rejected(raw, key, value, needle):
    with pytest.raises(RobotDescriptionError, match=needle):
        parse_robot(_set(raw, key, value))
    bad = copy.deepcopy(raw)
    bad["task"]["bins"][1]["mid"] = [0.7, 0.95, 0.7]
    with pytest.raises(RobotDescriptionError, match=r"task.bins\[1\].mid: unknown key"):
        parse_robot(bad)


@pytest.mark.parametrize("gravity,needle", [
    ([0.0, 9.81, 0.0], "must point along -y"),
    ([9.81, 0.0, 0.0], "must point along -y"),
    ([0.0, -981.0, 0.0], "outside"),
    ([0.0, -1.0, 0.0], "outside"),
    ([0.0, 0.0, 0.0], "outside"),
])
def test_gravity_points_down_with_earth_magnitude(raw, gravity, needle):
    with pytest.raises(RobotDescriptionError, match=f"gravity_mps2: .*{needle}"):
        parse_robot(_set(raw, "gravity_mps2", gravity))
    tilted = parse_robot(_set(raw, "gravity_mps2", [0.3, -9.8, 0.0]))     # 1.8 deg: a frame off level
    assert tilted.gravity_mps2[0] == 0.3


@pytest.mark.parametrize("table", ["frame_anchors_m", "ee_anchors_m"])
def test_duplicated_anchor_is_rejected(raw, table):
    rows = [list(r) for r in raw["geometry"][table]]
    rows[6] = [v + 0.001 for v in rows[2]]                  # 1.7 mm from cable 3's: under the 3 mm rope
    with pytest.raises(RobotDescriptionError, match=f"geometry.{table}: cables 3 and 7 share an anchor point"):
        parse_robot(_set(raw, f"geometry.{table}", rows))
    rows[6] = [v + 0.004 for v in rows[2]]                  # 6.9 mm apart: distinct points
    assert parse_robot(_set(raw, f"geometry.{table}", rows)).num_cables == 8


def test_binary_file_is_named(tmp_path):
    junk = tmp_path / "junk.yaml"
    junk.write_bytes(bytes(range(128, 256)))
    with pytest.raises(RobotDescriptionError, match="junk.yaml: not a text"):
        load_robot(junk)


def test_assumption_must_name_an_existing_key(raw):
    bad = copy.deepcopy(raw)
    bad["assumptions"]["winch.no_such_thing"] = "made up"
    with pytest.raises(RobotDescriptionError, match="assumptions.winch.no_such_thing"):
        parse_robot(bad)


def test_bad_files(tmp_path):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(RobotDescriptionError, match="cannot read"):
        load_robot(missing)
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: [unclosed\n")
    with pytest.raises(RobotDescriptionError, match="invalid YAML"):
        load_robot(broken)
    scalar = tmp_path / "scalar.yaml"
    scalar.write_text("42\n")
    with pytest.raises(RobotDescriptionError, match="mapping"):
        load_robot(scalar)


def test_a_bad_file_is_refused_on_one_line_naming_file_and_key_path(raw, tmp_path):
    """The schema helper's error style: file, key path, what was expected; the file is untouched."""
    for edit, needle in (
        (lambda d: d["winch"].update(drum_radius_m="twenty"), "winch.drum_radius_m: expected a number in (0, 1], "
                                                              "got 'twenty'"),
        (lambda d: d["end_effectors"]["ee2"].pop("payload_kg"), "end_effectors.ee2.payload_kg: missing; expected "
                                                                "a number in [0, 50]"),
        (lambda d: d["task"]["bins"][0].update(mid=[0, 0, 0]), "task.bins[0].mid: unknown key; allowed here: min, max"),
    ):
        bad = copy.deepcopy(raw)
        edit(bad)
        path = tmp_path / "bad.yaml"
        path.write_text(yaml.safe_dump(bad))
        before = path.read_bytes()
        with pytest.raises(RobotDescriptionError) as exc:
            load_robot(path)
        assert str(exc.value) == f"{path}: {needle}"
        assert path.read_bytes() == before
