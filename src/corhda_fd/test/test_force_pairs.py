"""The force-pair files (corhda_fd/config): the FD's and the controller's parameter, not the robot's."""

from __future__ import annotations

import copy

import pytest
import yaml

from corhda_fd.force_pairs import ForcePairsError, force_pairs_path, load_force_pairs, parse_force_pairs
from corhda_kinematics.robot import load_robot


@pytest.fixture(scope="module")
def raw():
    return yaml.safe_load(force_pairs_path("corhda").read_text())


def test_packaged_pairs_are_the_thesis_pairs():
    fp = load_force_pairs(load_robot("corhda"))
    assert fp.pairs == ((5, 6), (7, 8)) and fp.low_side_pair == (5, 6)       # section 3.4, Fig. 3.14
    assert (fp.split_axis, fp.split_m, fp.hysteresis_m) == (0, 0.6, 0.01)
    assert load_force_pairs(load_robot("bench2")).pairs == ((2,),)             # the lower cable (L1419)


@pytest.mark.parametrize("key,value,needle", [
    ("pairs", [[5, 9]], "force_pairs.pairs: distinct cable numbers in 1..8"),
    ("pairs", [[5, 5], [7, 8]], "force_pairs.pairs: distinct"),
    ("pairs", [[5, 6], [7]], "force_pairs.pairs: expected non-empty pairs of one size"),
    ("split_axis", "w", "force_pairs.split_axis: expected x, y or z"),
    ("split_axis", 0, "force_pairs.split_axis: expected x, y or z"),
    ("split_axis", "xy", "force_pairs.split_axis: expected x, y or z"),
    ("low_side_pair", [1, 2], "force_pairs.low_side_pair"),
    ("split_m", "far", "force_pairs.split_m: expected a finite length"),
    ("hysteresis_m", -0.01, "force_pairs.hysteresis_m"),
])
def test_bad_values_name_the_key(raw, key, value, needle):
    bad = copy.deepcopy(raw)
    bad["force_pairs"][key] = value
    with pytest.raises(ForcePairsError, match=f"^corhda.yaml: {needle}") as e:
        parse_force_pairs(bad, num_cables=8, source="corhda.yaml")
    assert "\n" not in str(e.value)


def test_every_packaged_pair_file_loads():
    files = sorted(force_pairs_path("corhda").parent.glob("*.yaml"))
    assert {p.stem for p in files} >= {"corhda", "bench2"}
    for p in files:
        robot = load_robot(p.stem)
        fp = load_force_pairs(robot, p)
        assert all(1 <= c <= robot.num_cables for pr in fp.pairs for c in pr) and fp.low_side_pair in fp.pairs


def test_bad_files_name_the_key(raw, tmp_path):
    for mutate, needle in ((lambda r: r.update(extra=1), "extra: unknown key; allowed here: schema_version, "),
                           (lambda r: r["force_pairs"].pop("split_m"),
                            r"force_pairs: expected exactly \['pairs', .*\] \(missing split_m\)"),
                           (lambda r: r.update(schema_version=2), "schema_version: expected 1, got 2"),
                           (lambda r: r.update(schema_version=True), "schema_version: expected 1, got True"),
                           (lambda r: r.update(robot=3), "robot: expected a string, got 3"),
                           (lambda r: r.update(force_pairs=[1]), r"force_pairs: expected a mapping of exactly"),
                           (lambda r: r["assumptions"].update({"force_pairs.nope": "x"}),
                            "assumptions.force_pairs.nope: names a key that does not exist")):
        bad = copy.deepcopy(raw)
        mutate(bad)
        with pytest.raises(ForcePairsError, match=f"^f.yaml: {needle}") as e:
            parse_force_pairs(bad, num_cables=8, source="f.yaml")
        assert "\n" not in str(e.value)
    robot = load_robot("corhda")
    path = tmp_path / "pairs.yaml"
    path.write_text("force_pairs: [")
    with pytest.raises(ForcePairsError, match="invalid YAML"):
        load_force_pairs(robot, path)


def test_a_robot_without_a_pair_file_is_refused_by_name():
    import dataclasses

    other = dataclasses.replace(load_robot("corhda"), name="corhda_mk2")
    with pytest.raises(ForcePairsError, match="robot 'corhda_mk2': no force-pair file .* force_pairs_file"):
        load_force_pairs(other)
