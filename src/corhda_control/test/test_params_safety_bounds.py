"""Safety limits cannot be configured away (issue U1 item 4): the tension stops, the FE limit, the
watchdog and the debounces are bounded by the robot's physics (corhda_control.params.safety_bounds)
on every path -- the controller configuration, library overrides, the node's start-up overrides and
its ROS parameter updates -- and a refused value changes nothing."""

from __future__ import annotations

import copy

import pytest
import yaml
from rclpy.parameter import Parameter

from corhda_control.params import (
    CONFIG_PARAMETERS,
    KINDS,
    SAFETY_BOUNDED,
    ControllerParamsError,
    PhysicalLimits,
    check_safety_bounds,
    controller_config_path,
    controller_params,
    load_controller_config,
    parse_controller_config,
    replace_params,
    safety_bounds,
)
from corhda_kinematics.robot import load_robot

ROBOTS = ("corhda", "bench2")

# (parameter, refused value, side, the bound the message must name) on CORHDA: f_min 20 N,
# f_max 350 N, tau_max / r_D = 9.1 / 0.02 = 455 N, c'_f = 5144.71 counts/N m, stop_time_s 0.1 s
OUTSIDE = [
    ("tension_stop_min_n", 0.0, "below", 1.0),          # the slack / broken-cable stop gone
    ("tension_stop_min_n", 0.5, "below", 1.0),
    ("tension_stop_min_n", 20.5, "above", 20.0),
    ("tension_stop_max_n", 349.0, "below", 350.0),
    ("tension_stop_max_n", 460.0, "above", 455.0),
    ("tension_stop_max_n", 99999.0, "above", 455.0),    # 285x f_max
    ("fe_error_limit_counts", 2000.0, "below", 5144.71 * 0.02 * 20.0),
    ("fe_error_limit_counts", 46900.0, "above", 5144.71 * 9.1),
    ("fe_error_limit_counts", 1e6, "above", 5144.71 * 9.1),
    ("watchdog_ticks", 101, "above", 100),
    ("watchdog_ticks", 100000, "above", 100),
    ("limit_debounce_ticks", 101, "above", 100),
    ("slack_debounce_ticks", 5000, "above", 100),
    ("f_min_n", 0.0, "below", 20.0),
    ("f_max_n", 1e4, "above", 350.0),
]


def _message(name, value, side, bound, where=""):
    """The one-line reason: where + parameter, value, side and bound."""
    return rf"^{where}{name}: {value} {side} its physical bound {bound:.6g} [^\n]+$"


@pytest.fixture(scope="module")
def raw():
    return yaml.safe_load(controller_config_path("corhda").read_text())


def test_the_bounds_follow_the_robot_description():
    for name in ROBOTS:
        robot = load_robot(name)
        p = controller_params(robot, "hce")
        cf, r, tau = robot.drive.fe_per_torque_counts_per_nm, robot.winch.drum_radius_m, robot.winch.torque_max_nm
        f_min, f_max = robot.tension.f_min_n, robot.tension.f_max_n
        b = {k: v[:2] for k, v in safety_bounds(p.physics, p.stop_time_s).items()}
        assert b["tension_stop_min_n"] == pytest.approx((0.05 * f_min, f_min))
        assert b["tension_stop_max_n"] == pytest.approx((f_max, min(1.5 * f_max, tau / r)))
        assert b["fe_error_limit_counts"] == pytest.approx((cf * r * f_min, cf * tau))
        ticks = round(p.stop_time_s / robot.period_s)
        for k in ("watchdog_ticks", "limit_debounce_ticks", "slack_debounce_ticks"):
            assert b[k] == (1, ticks)
        assert b["f_min_n"] == b["f_max_n"] == (f_min, f_max)
    corhda = controller_params(load_robot("corhda"), "hce")
    assert safety_bounds(corhda.physics, 0.1)["tension_stop_max_n"][:2] == pytest.approx((350.0, 455.0))
    assert safety_bounds(corhda.physics, 0.1)["watchdog_ticks"][:2] == (1, 100)


def test_the_packaged_values_and_every_kind_are_accepted():
    for name in ROBOTS:
        robot = load_robot(name)
        cfg = load_controller_config(robot)
        check_safety_bounds(cfg.parameters, PhysicalLimits.of(robot))
        for kind in KINDS:
            for ee in robot.end_effectors:
                p = controller_params(robot, kind, ee=ee)
                for key, (lo, hi, _, _) in safety_bounds(p.physics, p.stop_time_s).items():
                    assert lo <= getattr(p, key) <= hi, (name, kind, ee, key)
                    # the bounds themselves are inside too (f_min_n / f_max_n: their own side only)
                    typed = float if isinstance(getattr(p, key), float) else int
                    if key != "f_max_n":
                        assert getattr(replace_params(p, **{key: typed(lo)}), key) == typed(lo)
                    if key != "f_min_n":
                        assert getattr(replace_params(p, **{key: typed(hi)}), key) == typed(hi)


@pytest.mark.parametrize("name,value,side,bound", OUTSIDE)
def test_a_value_outside_is_refused_by_override_and_by_update(params, robot, name, value, side, bound):
    msg = _message(name, value, side, bound)
    with pytest.raises(ControllerParamsError, match=msg):
        controller_params(robot, "hce", **{name: value})
    before = copy.copy(params)
    with pytest.raises(ControllerParamsError, match=msg):
        replace_params(params, **{name: value})        # the node's start-up overrides and parameter updates
    assert params == before == controller_params(robot, "hce")     # nothing changed
    assert getattr(params, name) != value


@pytest.mark.parametrize("name,value,side,bound", [c for c in OUTSIDE if c[0] in CONFIG_PARAMETERS])
def test_a_configuration_outside_is_refused_naming_its_file(raw, robot, name, value, side, bound):
    bad = copy.deepcopy(raw)
    bad["parameters"][name] = value
    cfg = parse_controller_config(bad, "cfg.yaml")      # the robot-free checks pass ...
    with pytest.raises(ControllerParamsError, match=_message(name, value, side, bound, "cfg.yaml: parameters.")):
        controller_params(robot, "hce", config=cfg)      # ... the robot's physics does not
    bench = load_robot("bench2")            # same tension band and drives: the same bounds
    with pytest.raises(ControllerParamsError, match=_message(name, value, side, bound, "cfg.yaml: parameters.")):
        controller_params(bench, "hce", ee="loadcell", config=parse_controller_config(
            {**bad, "gains": {"loadcell": raw["gains"]["ee1"]}}, "cfg.yaml"))


def test_the_issue_examples_in_a_configuration_file(raw, robot, tmp_path):
    """tension_stop_min_n: 0 and tension_stop_max_n: 99999 used to load without a word."""
    for key, value, needle in (("tension_stop_min_n", 0, "tension_stop_min_n: 0.0 below its physical bound 1 N"),
                               ("tension_stop_max_n", 99999, "tension_stop_max_n: 99999.0 above its physical bound "
                                                             "455 N")):
        mine = copy.deepcopy(raw)
        mine["parameters"][key] = value
        path = tmp_path / f"{key}.yaml"
        path.write_text(yaml.safe_dump(mine))
        with pytest.raises(ControllerParamsError, match=f"{path}: parameters.{needle}"):
            controller_params(robot, "hce", config=load_controller_config(robot, path))


def test_the_watchdog_and_debounce_bounds_follow_the_stop_time(params):
    longer = replace_params(params, stop_time_s=0.5, watchdog_ticks=500, limit_debounce_ticks=500)
    assert (longer.watchdog_ticks, longer.limit_debounce_ticks) == (500, 500)
    # a shorter stop is refused while the watchdog's wait exceeds it (the reason names the watchdog)
    with pytest.raises(ControllerParamsError, match=_message("watchdog_ticks", 10, "above", 5)):
        replace_params(params, stop_time_s=0.005)
    # the stop time cannot be raised far enough to carry the watchdog away
    with pytest.raises(ControllerParamsError, match=r"^stop_time_s: 2.0 above the allowed range"):
        replace_params(params, stop_time_s=2.0, watchdog_ticks=2000)
    # nor can the period parameter: the ticks are the robot's drive cycle
    with pytest.raises(ControllerParamsError, match=_message("watchdog_ticks", 500, "above", 100)):
        replace_params(params, period_s=1e-4, watchdog_ticks=500)


def test_the_band_may_be_narrowed_and_does_not_move_the_stops(params):
    narrow = replace_params(params, f_min_n=30.0, f_max_n=300.0)
    assert (narrow.f_min_n, narrow.f_max_n) == (30.0, 300.0)
    # the stop bounds are the robot description's, not the controller's copy of the band
    with pytest.raises(ControllerParamsError, match=_message("tension_stop_max_n", 500.0, "above", 455.0)):
        replace_params(narrow, tension_stop_max_n=500.0)
    replace_params(narrow, tension_stop_min_n=20.0, tension_stop_max_n=350.0)


def test_the_physics_cannot_be_overridden(params, robot):
    weak = PhysicalLimits(robot="weak", period_s=1.0, f_min_n=0.0, f_max_n=1e4, f_min_fd_n=0.0,
                          fe_per_newton_counts=1.0, drive_fe_max_counts=1e7, drive_tension_max_n=1e5)
    with pytest.raises(ControllerParamsError, match="^physics: cannot be overridden"):
        controller_params(robot, "hce", physics=weak)
    with pytest.raises(ControllerParamsError, match="^physics: fixed by the robot description"):
        replace_params(params, physics=weak, tension_stop_min_n=0.0)
    assert params.physics == PhysicalLimits.of(robot)


def test_every_bounded_name_is_a_node_parameter():
    from corhda_control.params import PARAMETER_SPECS

    assert set(SAFETY_BOUNDED) <= set(PARAMETER_SPECS)


@pytest.mark.ros
def test_the_node_refuses_an_update_outside_and_keeps_its_parameters(ros_context):
    from corhda_control.hybrid_controller_node import HybridControllerNode

    ctx, _ = ros_context
    node = HybridControllerNode(context=ctx)
    try:
        before = node.params
        for name, value, side, bound in (("tension_stop_min_n", 0.0, "below", 1.0),
                                         ("tension_stop_max_n", 99999.0, "above", 455.0),
                                         ("fe_error_limit_counts", 46900.0, "above", 5144.71 * 9.1),
                                         ("watchdog_ticks", 101, "above", 100)):
            old = node.get_parameter(name).value
            (res,) = node.set_parameters([Parameter(name, value=value)])
            assert not res.successful
            assert res.reason.startswith(f"{name}: {value} {side} its physical bound {bound:.6g} ")
            assert "\n" not in res.reason
            assert node.get_parameter(name).value == old           # the ROS parameter kept its value
            assert node.params is before and node.core.params is before
            assert node.core.watchdog.limit == before.watchdog_ticks
        (res,) = node.set_parameters([Parameter("tension_stop_min_n", value=8.0)])
        assert res.successful and node.params.tension_stop_min_n == 8.0
        assert node.core.params.tension_stop_min_n == node.core.limits.p.tension_stop_min_n == 8.0
    finally:
        node.destroy_node()


@pytest.mark.ros
def test_the_node_refuses_a_start_up_override_outside(ros_context):
    from corhda_control.hybrid_controller_node import HybridControllerNode

    ctx, _ = ros_context
    with pytest.raises(ControllerParamsError, match=_message("tension_stop_max_n", 99999.0, "above", 455.0)):
        HybridControllerNode(context=ctx, parameter_overrides=[Parameter("tension_stop_max_n", value=99999.0)])


@pytest.mark.ros
def test_the_liveness_limit_may_not_outlast_the_stop(ros_context):
    from corhda_control.hybrid_controller_node import HybridControllerNode

    ctx, _ = ros_context
    with pytest.raises(ValueError, match=r"state_timeout_s 0.5 s: at most stop_time_s \(0.1 s\)"):
        HybridControllerNode(context=ctx, parameter_overrides=[Parameter("state_timeout_s", value=0.5)])


@pytest.mark.parametrize("value,needle", [
    (320.0, r"^pretension_cap_margin_n: 320.0 not below its physical bound 320 N, f_max - f'_min of robot corhda"
            r"[^\n]+$"),
    (500.0, r"^pretension_cap_margin_n: 500.0 not below its physical bound 320 N[^\n]+$"),
    (-1.0, r"^pretension_cap_margin_n: -1.0 below the allowed range[^\n]*$"),
])
def test_the_pretension_cap_margin_is_bounded_by_the_tension_band(params, robot, value, needle):
    """pretension_cap_margin_n in [0, f_max - f'_min): at f_max - f'_min the cap leaves no room above the FD's
    floor. Refused by override and by update with one line; nothing changes."""
    with pytest.raises(ControllerParamsError, match=needle):
        controller_params(robot, "hce", pretension_cap_margin_n=value)
    before = copy.copy(params)
    with pytest.raises(ControllerParamsError, match=needle):
        replace_params(params, pretension_cap_margin_n=value)
    assert params == before and params.pretension_cap_margin_n == 30.0
    assert replace_params(params, pretension_cap_margin_n=0.0).pretension_cap_margin_n == 0.0
    assert replace_params(params, pretension_cap_margin_n=319.0).pretension_cap_margin_n == 319.0
