"""Pick-and-place planner: the 0.6 s benchmark, C2 continuity, plan chaining, limits, rejections."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from corhda_kinematics.planner import (
    BENCHMARK_CABLE_PEAKS,
    BENCHMARK_EE_PEAKS,
    BENCHMARK_TOLERANCE,
    PHASES,
    MotionLimits,
    PlanningError,
    PlanState,
    benchmark_cycle,
    cable_profiles,
    plan_pick_and_place,
)
from corhda_kinematics.rotation import log_so3, rotation_matrix

PICK = [0.40, 0.95, 0.60, 0.0, 0.0, 0.0]
PLACE = [0.60, 0.95, 1.15, 0.0, 0.0, 0.0]
TILTED_PICK = [0.75, 0.93, 0.62, 0.25, 0.0, -0.2]      # EE cone pick (thesis 4.2)
TILTED_PLACE = [0.55, 0.97, 1.12, 0.0, 0.15, 0.3]


@pytest.fixture(scope="module")
def bench_plan(corhda):
    return benchmark_cycle(corhda)


def _trapezoid_error(x, xdot, dt):
    return np.linalg.norm(np.diff(x, axis=0) - dt * (xdot[1:] + xdot[:-1]) / 2, axis=-1)


def _assert_c2(t, pose, twist, accel, dt, tol=(2e-5, 0.05, 1e-5, 0.02)):
    """Samples agree with their derivatives (trapezoid rule between samples) and are jump-free.

    The error bound is O(dt^3) where the jerk is smooth and O(dt^2 jerk step) in the few
    intervals that contain a jerk step of a double-S; ``tol`` = (position, velocity,
    rotation, angular velocity) bounds.
    """
    p, v, a = pose[:, :3], twist[:, :3], accel[:, :3]
    rot = rotation_matrix(pose[:, 3:])
    w, wd = twist[:, 3:], accel[:, 3:]
    step = log_so3(rot[1:] @ np.swapaxes(rot[:-1], 1, 2))
    assert _trapezoid_error(p, v, dt).max() < tol[0]
    assert _trapezoid_error(v, a, dt).max() < tol[1]
    assert np.linalg.norm(step - dt * (w[1:] + w[:-1]) / 2, axis=-1).max() < tol[2]
    assert _trapezoid_error(w, wd, dt).max() < tol[3]
    # no jumps: every per-sample change is bounded by the derivative peaks
    assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) <= dt * np.max(np.linalg.norm(a, axis=1)) * 1.01
    np.testing.assert_allclose(np.diff(t), dt, atol=1e-12)


def _fine(robot, period_s=1e-5):
    """The robot with a finer control period: the derivative checks become tight."""
    return dataclasses.replace(robot, period_s=period_s)


FINE_TOL = (1e-9, 5e-6, 1e-9, 2e-6)     # at dt = 1e-5 s


def test_benchmark_cycle_reproduces_the_thesis_peaks(bench_plan, corhda):
    peaks = bench_plan.peaks()
    cab = cable_profiles(bench_plan, corhda.geometry).peaks()
    print(
        f"\nbenchmark 0.6 s cycle: EE {peaks['ee_speed_mps']:.2f} m/s, {peaks['ee_accel_mps2']:.1f} m/s^2 "
        f"(thesis {BENCHMARK_EE_PEAKS[0]}, {BENCHMARK_EE_PEAKS[1]}); cables {cab['cable_speed_mps']:.2f} m/s, "
        f"{cab['cable_accel_mps2']:.1f} m/s^2 (thesis {BENCHMARK_CABLE_PEAKS[0]}, {BENCHMARK_CABLE_PEAKS[1]})"
    )
    tol = BENCHMARK_TOLERANCE
    assert peaks["ee_speed_mps"] == pytest.approx(BENCHMARK_EE_PEAKS[0], rel=tol)
    assert peaks["ee_accel_mps2"] == pytest.approx(BENCHMARK_EE_PEAKS[1], rel=tol)
    assert cab["cable_speed_mps"] == pytest.approx(BENCHMARK_CABLE_PEAKS[0], rel=tol)
    assert cab["cable_accel_mps2"] == pytest.approx(BENCHMARK_CABLE_PEAKS[1], rel=tol)
    # 100 picks/min: 0.6 s at the 1 ms control period, closed cycle at rest
    assert bench_plan.duration_s == pytest.approx(0.6)
    assert bench_plan.num_samples == 601 and bench_plan.period_s == corhda.period_s
    np.testing.assert_allclose(bench_plan.pose[0], bench_plan.pose[-1], atol=1e-12)
    assert [k for k, _ in itertools.groupby(bench_plan.phase)] == list(PHASES)
    # R = I throughout; pick and place inside the task boxes
    np.testing.assert_allclose(bench_plan.pose[:, 3:], 0.0, atol=1e-15)
    for pose, boxes in ((bench_plan.pick_pose_p, corhda.bins), (bench_plan.place_pose_p, corhda.conveyor)):
        assert any(np.all(pose[:3] >= b.min_m) and np.all(pose[:3] <= b.max_m) for b in boxes)
    # the pick is a bin point farthest from the place (L902): the farthest point of a box is a corner
    corners = np.array([np.where(c, b.max_m, b.min_m) for b in corhda.bins
                        for c in itertools.product((False, True), repeat=3)])
    far = np.linalg.norm(corners - bench_plan.place_pose_p[:3], axis=1).max()
    assert np.linalg.norm(bench_plan.pick_pose_p[:3] - bench_plan.place_pose_p[:3]) == pytest.approx(far, abs=1e-12)


PLANS = {
    "bench": None,
    "tilted": (TILTED_PICK, TILTED_PLACE, dict(cycle_time_s=0.8, dwell_pick_s=0.05)),
    "blended": (PICK, PLACE, dict(cycle_time_s=0.6, blend=0.6)),
    "limits": (TILTED_PICK, PLACE, dict(limits=MotionLimits(5.0, 100.0, 1e4))),
}


def _make(robot, kind, **extra):
    if PLANS[kind] is None:
        return benchmark_cycle(robot, **extra)
    pick, place, kw = PLANS[kind]
    return plan_pick_and_place(robot, pick, place, **kw, **extra)


@pytest.mark.parametrize("kind", list(PLANS))
def test_plans_are_continuous_and_self_consistent(corhda, kind):
    plan = _make(corhda, kind)
    _assert_c2(plan.t, plan.pose, plan.twist, plan.accel, plan.period_s)
    # exact derivatives: the same plan sampled at 10 us satisfies the trapezoid rule tightly
    fine = _make(_fine(corhda), kind, validate_path=False)
    _assert_c2(fine.t, fine.pose, fine.twist, fine.accel, fine.period_s, FINE_TOL)
    coarse = fine.pose[::100]
    n = min(len(coarse), plan.num_samples)          # (durations off the 1 ms grid pad differently)
    np.testing.assert_allclose(coarse[:n], plan.pose[:n], atol=1e-12)
    # P = O' + R P' everywhere
    rot = rotation_matrix(plan.pose[:, 3:])
    np.testing.assert_allclose(plan.pick_point, plan.pose[:, :3] + rot @ corhda.geometry.pick_offset_m, atol=1e-12)
    for arr in (plan.twist, plan.accel):
        np.testing.assert_allclose(arr[[0, -1]], 0.0, atol=1e-9)
    # dwell: P at the requested pick / place pose, orientation included
    for label, target, o_pose in (("dwell_pick", plan.pick_pose_p, plan.pick_pose),
                                  ("dwell_place", plan.place_pose_p, plan.place_pose)):
        sel = plan.phase == label
        assert sel.any()
        np.testing.assert_allclose(plan.pick_point[sel], np.broadcast_to(target[:3], (sel.sum(), 3)), atol=1e-12)
        np.testing.assert_allclose(rotation_matrix(plan.pose[sel, 3:]),
                                   np.broadcast_to(rotation_matrix(target[3:]), (sel.sum(), 3, 3)), atol=1e-12)
        np.testing.assert_allclose(plan.pose[sel][0, :3], o_pose[:3], atol=1e-12)


def test_descend_follows_the_tool_axis_of_a_tilted_pick(corhda):
    plan = plan_pick_and_place(corhda, TILTED_PICK, TILTED_PLACE, cycle_time_s=0.8, lift_height_m=0.08)
    sel = plan.phase == "descend_pick"
    axis = -rotation_matrix(np.array(TILTED_PICK[3:])) @ corhda.geometry.pick_offset_m
    axis /= np.linalg.norm(axis)
    rel = plan.pick_point[sel] - np.asarray(TILTED_PICK[:3])
    np.testing.assert_allclose(np.cross(rel, axis), 0.0, atol=1e-12)
    assert np.max(rel @ axis) == pytest.approx(0.08, abs=1e-3) and np.min(rel @ axis) >= -1e-12
    vertical = plan_pick_and_place(corhda, TILTED_PICK, TILTED_PLACE, cycle_time_s=0.8, lift_direction="vertical")
    rel_v = vertical.pick_point[vertical.phase == "descend_pick"] - np.asarray(TILTED_PICK[:3])
    np.testing.assert_allclose(rel_v[:, [0, 2]], 0.0, atol=1e-12)


def test_plans_chain_continuously(corhda):
    first = plan_pick_and_place(corhda, PICK, PLACE, cycle_time_s=0.6)
    second = plan_pick_and_place(corhda, TILTED_PICK, TILTED_PLACE, start=first.end_state, cycle_time_s=0.7)
    np.testing.assert_array_equal(second.pose[0], first.pose[-1])
    dt = first.period_s
    joined = [np.concatenate([a, b[1:]]) for a, b in ((first.pose, second.pose), (first.twist, second.twist),
                                                       (first.accel, second.accel))]
    t = np.arange(len(joined[0])) * dt
    _assert_c2(t, *joined, dt)
    # default start: the robot's held home pose
    np.testing.assert_allclose(first.pose[0], corhda.home_pose, atol=1e-12)


def test_limits_are_respected(corhda):
    lim = MotionLimits(3.0, 40.0, 4000.0)
    plan = plan_pick_and_place(corhda, PICK, PLACE, limits=lim)
    pk = plan.peaks()
    assert pk["p_speed_mps"] <= 3.0 * (1 + 1e-9) and pk["p_accel_mps2"] <= 40.0 * (1 + 1e-9)
    jerk = np.diff(plan.pick_point_acceleration, axis=0) / plan.period_s
    assert np.max(np.abs(jerk)) <= 4000.0 * 1.001
    assert plan.law_name == "double_s_time_optimal"
    # cycle time and limits: the cycle is checked against the limits
    with pytest.raises(PlanningError, match="too short for the limits"):
        plan_pick_and_place(corhda, PICK, PLACE, cycle_time_s=0.6, limits=lim)
    ok = plan_pick_and_place(corhda, PICK, PLACE, cycle_time_s=3.0, limits=lim)
    assert ok.duration_s == pytest.approx(3.0)


def test_cycle_time_split_gives_equal_peak_accelerations(corhda, bench_plan):
    acc = np.linalg.norm(bench_plan.pick_point_acceleration, axis=1)
    for label in ("approach", "descend_pick", "lift_pick", "transfer", "descend_place", "lift_place"):
        assert np.max(acc[bench_plan.phase == label]) == pytest.approx(228.0, rel=0.01)


def test_cable_profiles_match_differenced_lengths(corhda, bench_plan):
    cab = cable_profiles(bench_plan, corhda.geometry)
    dt = bench_plan.period_s
    np.testing.assert_allclose(np.diff(cab.lengths_m, axis=0), dt * (cab.rates_mps[1:] + cab.rates_mps[:-1]) / 2,
                               atol=2e-5)
    np.testing.assert_allclose(np.diff(cab.rates_mps, axis=0), dt * (cab.accels_mps2[1:] + cab.accels_mps2[:-1]) / 2,
                               atol=0.05)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(pick_pose=[0.4, np.nan, 0.6, 0, 0, 0]), "non-finite"),
        (dict(pick_pose=[0.4, 0.95, 0.6, 0, 0]), "expected 6 values"),
        (dict(pick_pose=[0.6, 1.3, 0.9, 0, 0, 0]), "outside every task box"),
        (dict(pick_pose=[1.3, 0.95, 0.6, 0, 0, 0], require_task_boxes=False), "outside the frame box"),
        (dict(pick_pose=[0.03, 1.0, 0.9, 0, 0, 0], require_task_boxes=False), "path rejected at t ="),
        (dict(pick_pose=[0.4, 0.95, 0.6, 0, 1.5708, 0]), "Euler singularity"),
        (dict(dwell_pick_s=-0.1), "dwell_pick_s"),
        (dict(cycle_time_s=0.1, dwell_pick_s=0.05, dwell_place_s=0.05), "no motion time"),
        (dict(cycle_time_s=None), "give cycle_time_s or limits"),
        (dict(blend=1.0), "blend"),
        (dict(lift_height_m=2.0), "lift_height_m"),
        (dict(start=PlanState(np.array([0.6, 1.1, 0.9, 0, 0, 0]), np.ones(6), np.zeros(6))), "not at rest"),
        (dict(start=[1.6, 1.1, 0.9, 0, 0, 0]), "start pose rejected"),
        (dict(lift_direction="sideways"), "lift_direction"),
    ],
)
def test_bad_requests_are_rejected(corhda, kwargs, match):
    args = dict(pick_pose=PICK, place_pose=PLACE, cycle_time_s=0.6)
    args.update(kwargs)
    with pytest.raises(PlanningError, match=match):
        plan_pick_and_place(corhda, args.pop("pick_pose"), args.pop("place_pose"), **args)


def test_plan_size_is_bounded_before_allocating(corhda):
    """Bounds: MAX_PLAN_DURATION_S at the control period and MAX_PLAN_SAMPLES at a finer one;
    the longest allowed plan is planned, one period more is rejected naming the argument."""
    from corhda_kinematics.planner import MAX_PLAN_DURATION_S, MAX_PLAN_SAMPLES

    plan = plan_pick_and_place(corhda, PICK, PLACE, cycle_time_s=MAX_PLAN_DURATION_S, validate_path=False)
    assert plan.num_samples == int(MAX_PLAN_DURATION_S / corhda.period_s) + 1
    with pytest.raises(PlanningError, match=r"cycle_time_s = 60\.001 s.*MAX_PLAN_DURATION_S"):
        plan_pick_and_place(corhda, PICK, PLACE, cycle_time_s=MAX_PLAN_DURATION_S + 1e-3)
    fine = _fine(corhda, 1e-5)                                 # 2 s at 10 us = MAX_PLAN_SAMPLES
    assert plan_pick_and_place(fine, PICK, PLACE, cycle_time_s=2.0, validate_path=False).num_samples == \
        MAX_PLAN_SAMPLES
    with pytest.raises(PlanningError, match="MAX_PLAN_SAMPLES"):
        plan_pick_and_place(fine, PICK, PLACE, cycle_time_s=2.01)
    with pytest.raises(PlanningError, match=r"limits \(v_max_mps = 0\.001.*alone >="):
        plan_pick_and_place(corhda, PICK, PLACE, limits=MotionLimits(1e-3, 1e-3))


def test_cable_profiles_in_blocks_equal_one_batch(corhda, monkeypatch):
    import corhda_kinematics.planner as planner_mod

    plan = plan_pick_and_place(corhda, PICK, PLACE, cycle_time_s=1.5)
    whole = cable_profiles(plan, corhda.geometry)
    monkeypatch.setattr(planner_mod, "PROFILE_BLOCK", 97)
    blocks = cable_profiles(plan, corhda.geometry)
    for a, b in ((whole.lengths_m, blocks.lengths_m), (whole.rates_mps, blocks.rates_mps),
                 (whole.accels_mps2, blocks.accels_mps2)):
        np.testing.assert_array_equal(a, b)
    assert whole.lengths_m.shape == (plan.num_samples, 8)
