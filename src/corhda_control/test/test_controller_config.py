"""The controller configuration (corhda_control/config): gains, safety limits and tensioning are
the controller's parameters, not the robot description's."""

from __future__ import annotations

import copy
import dataclasses

import pytest
import yaml

from corhda_control.params import (
    CONFIG_PARAMETERS,
    PARAMETER_SPECS,
    ControllerParamsError,
    controller_config_path,
    controller_params,
    load_controller_config,
    parse_controller_config,
)
from corhda_kinematics.robot import load_robot


@pytest.fixture(scope="module")
def raw():
    return yaml.safe_load(controller_config_path("corhda").read_text())


def test_gains_are_table_3_8_per_end_effector():
    robot = load_robot("corhda")
    for ee, k_i_max in (("ee1", 500.0), ("ee2", 200.0)):
        p = controller_params(robot, "hce", ee=ee)
        assert (p.k_hl, p.k_i_min, p.k_i_max, p.t_v_s, p.t_d_s) == (0.0, 100.0, k_i_max, 0.0, 0.0)
    assert controller_params(robot, "hcf").k_i_max == load_controller_config(robot).baseline_gains["hcf"]
    bench = controller_params(load_robot("bench2"), "hce")
    assert bench.k_i_min == bench.k_i_max == 200.0                      # constant K_i = 200 (L1417)


def test_the_safety_limits_follow_their_stated_derivation():
    """The file's numbers are those its comments derive from the robot's physics (no stale copy)."""
    for name in ("corhda", "bench2"):
        robot = load_robot(name)
        p = controller_params(robot, "hce")
        cf, r = robot.drive.fe_per_torque_counts_per_nm, robot.winch.drum_radius_m
        assert p.fe_error_limit_counts == round(cf * r * 200.0)            # 200 N of cable force
        assert p.tension_stop_max_n == 0.5 * (robot.tension.f_max_n + robot.winch.torque_max_nm / r)
        assert p.tension_stop_min_n < robot.tension.f_min_n < p.tension_stop_max_n


def test_every_configured_parameter_is_a_declared_node_parameter(raw):
    assert set(raw["parameters"]) == set(CONFIG_PARAMETERS) <= set(PARAMETER_SPECS)
    p = controller_params(load_robot("corhda"), "hce")
    for key, value in raw["parameters"].items():
        assert getattr(p, key) == value


@pytest.mark.parametrize("mutate,needle", [
    (lambda r: r.update(control={}), "control: unknown key"),
    (lambda r: r["parameters"].update(k_i_max=300.0), "parameters.k_i_max: not a configurable"),
    (lambda r: r["parameters"].pop("watchdog_ticks"), "parameters.watchdog_ticks: missing"),
    (lambda r: r["parameters"].update(watchdog_ticks=2.5), "parameters.watchdog_ticks: expected an integer"),
    (lambda r: r["parameters"].update(stop_time_s=-1.0), r"parameters.stop_time_s: -1.0 below the allowed range"),
    (lambda r: r["parameters"].update(tension_stop_min_n="low"), "parameters.tension_stop_min_n: expected a finite"),
    (lambda r: r["gains"]["ee1"].update(k_i_max=50.0), "gains.ee1.k_i_max: below k_i_min"),
    (lambda r: r["gains"]["ee1"].update(k_i_max=1e9), "gains.ee1.k_i_max: 1000000000.0 above the allowed range"),
    (lambda r: r["gains"]["ee1"].update(k_hl=True), "gains.ee1.k_hl: expected a finite number"),
    (lambda r: r["gains"]["ee1"].pop("t_d_s"), "gains.ee1: expected exactly"),
    (lambda r: r["baseline_gains"].pop("hctau"), "baseline_gains: expected exactly"),
    (lambda r: r["assumptions"].update({"parameters.nope": "x"}), "assumptions.parameters.nope"),
])
def test_a_bad_configuration_names_the_key(raw, mutate, needle):
    bad = copy.deepcopy(raw)
    mutate(bad)
    with pytest.raises(ControllerParamsError, match=needle):
        parse_controller_config(bad, "cfg.yaml")


def test_an_explicit_configuration_replaces_the_packaged_one(raw, tmp_path):
    robot = load_robot("corhda")
    mine = copy.deepcopy(raw)
    mine["gains"]["ee1"]["k_i_max"] = 300.0
    mine["parameters"]["watchdog_ticks"] = 25
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(mine))
    p = controller_params(robot, "hce", config=load_controller_config(robot, path))
    assert (p.k_i_max, p.watchdog_ticks) == (300.0, 25)
    assert controller_params(robot, "hce").k_i_max == 500.0                 # the packaged one untouched
    with pytest.raises(ControllerParamsError, match="no entry for end-effector 'ee9'"):
        controller_params(robot, "hce", ee="ee9")
    other = dataclasses.replace(robot, name="corhda_mk2")
    with pytest.raises(ControllerParamsError, match="robot 'corhda_mk2': no controller configuration"):
        controller_params(other, "hce")


def test_a_bad_file_is_refused_on_one_line_naming_file_and_key_path(raw, tmp_path):
    """The schema helper's error style: file, key path, what was expected; the file is untouched."""
    robot = load_robot("corhda")
    for edit, needle in (
        (lambda r: r["gains"]["ee2"].update(t_v_s=2.0), "gains.ee2.t_v_s: 2.0 above the allowed range (<= 1)"),
        (lambda r: r["parameters"].update(watchdog_ticks="ten"), "parameters.watchdog_ticks: expected an integer in "
                                                                 "[1, 100000], got 'ten'"),
        (lambda r: r["parameters"].pop("stop_time_s"), "parameters.stop_time_s: missing; expected a finite number "
                                                       "in [0.001, 1]"),
    ):
        bad = copy.deepcopy(raw)
        edit(bad)
        path = tmp_path / "bad.yaml"
        path.write_text(yaml.safe_dump(bad))
        before = path.read_bytes()
        with pytest.raises(ControllerParamsError) as exc:
            load_controller_config(robot, path)
        assert str(exc.value) == f"{path}: {needle}"
        assert path.read_bytes() == before
