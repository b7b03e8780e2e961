"""The pick-pose files of the vision stand-in (corhda_vision.vision.read_pick_file): YAML checked by
the schema of corhda_kinematics (one line naming the file and the key path), CSV as before."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from corhda_vision.vision import PickSourceError, read_pick_file


def _write(path, data):
    path.write_text(yaml.safe_dump(data))
    return path


def test_yaml_pick_files_load_as_a_list_or_a_mapping_with_picks(tmp_path):
    picks = [{"position": [0.4, 0.95, 0.6]}, {"position": [0.5, 0.9, 0.6], "orientation": [0.0, 0.0, 0.0, 2.0]}]
    for data in (picks, {"picks": picks}):
        got = read_pick_file(_write(tmp_path / "p.yaml", data))
        assert len(got) == 2
        assert np.allclose(got.positions_m, [[0.4, 0.95, 0.6], [0.5, 0.9, 0.6]])
        assert np.allclose(got.quaternions, [[0, 0, 0, 1], [0, 0, 0, 1]])      # default, and normalised
    csv = tmp_path / "p.csv"
    csv.write_text("x,y,z\n0.4,0.95,0.6\n0.5,0.9,0.6,0,0,1,0\n")
    assert np.allclose(read_pick_file(csv).quaternions, [[0, 0, 0, 1], [0, 0, 1, 0]])


@pytest.mark.parametrize("data,message", [
    ([{"position": [0.4, 0.95]}], r"\[0\]\.position: shape \(2,\), expected \(3,\)"),
    ([{"position": [0.4, 0.95, 0.6]}, {"orientation": [0, 0, 0, 1]}], r"\[1\]\.position: missing; expected an array"),
    ({"picks": [{"position": [0.4, "x", 0.6]}]}, r"picks\[0\]\.position: expected an array of shape \(3,\), not a "),
    ({"picks": [{"position": [0, 0, 0], "orientation": [0, 0, 1]}]}, r"picks\[0\]\.orientation: shape \(3,\)"),
    ({"picks": [{"position": [0, 0, 0], "tilt": 0.1}]}, r"picks\[0\]\.tilt: unknown key; allowed here: position"),
    ({"pick": []}, r"pick: unknown key; allowed here: picks"),
    ("picks", r"top level: expected a list or a mapping, got 'picks'"),
    ([{"position": [0, 0, 0], "orientation": [0, 0, 0, 0]}], r"row 1 has a zero quaternion"),
    ([], r"no pick poses"),
])
def test_a_bad_yaml_pick_file_is_refused_on_one_line_naming_the_key_path(tmp_path, data, message):
    path = _write(tmp_path / "bad.yaml", data)
    with pytest.raises(PickSourceError, match=f"^{path}: {message}") as e:
        read_pick_file(path)
    assert "\n" not in str(e.value)


def test_unreadable_pick_files(tmp_path):
    with pytest.raises(PickSourceError, match="pick pose file not found"):
        read_pick_file(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("picks: [\n")
    with pytest.raises(PickSourceError, match=f"^{bad}: invalid YAML: ") as e:
        read_pick_file(bad)
    assert "\n" not in str(e.value)
