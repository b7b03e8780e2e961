"""positive_internal_force: the coarse-to-fine search equals the full 1-degree grid search."""

from __future__ import annotations

import numpy as np

from corhda_control.pretension import positive_internal_force
from corhda_kinematics.ik import inverse_kinematics


def _full_grid(structure: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ang = np.deg2rad(np.arange(360))
    dirs = np.stack([np.cos(ang), np.sin(ang)])
    _, _, vt = np.linalg.svd(structure)
    cand = np.swapaxes(vt[:, -2:, :], 1, 2) @ dirs
    worst = cand.min(axis=1)
    best = np.argmax(worst, axis=1)
    rows = np.arange(structure.shape[0])
    return cand[rows, :, best], worst[rows, best]


def test_coarse_to_fine_equals_the_full_grid(robot):
    rng = np.random.default_rng(11)
    n = 400
    poses = np.column_stack([rng.uniform(0.3, 0.9, n), rng.uniform(0.8, 1.3, n), rng.uniform(0.5, 1.2, n),
                             rng.uniform(-0.35, 0.35, (n, 3))])
    ik = inverse_kinematics(robot.geometry, poses)
    ok = ~ik.outside_frame
    structure = ik.structure_matrix[ok]
    d, w = positive_internal_force(structure)
    d_ref, w_ref = _full_grid(structure)
    np.testing.assert_allclose(w, w_ref, atol=1e-12)
    np.testing.assert_allclose(d, d_ref, atol=1e-12)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", structure, d), 0.0, atol=1e-9)   # no wrench


def test_the_schedule_meets_the_floor_everywhere_and_its_ends_are_the_holds_lift(robot):
    """Back-to-back plans: the first and last samples carry exactly the hold's constant lift
    (floor_lift), every sample reaches f'_min + floor, and the lift is an internal force."""
    from corhda_control.pretension import floor_lift, scheduled_tensions
    from corhda_fd.force_distribution import plan_distribution
    from corhda_kinematics.planner import benchmark_cycle

    plan = benchmark_cycle(robot)
    fd = plan_distribution(robot, plan.pose, plan.twist, plan.accel, ee="ee1")
    ik = inverse_kinematics(robot.geometry, plan.pose)
    accels = np.gradient(np.gradient(ik.lengths_m, plan.period_s, axis=0), plan.period_s, axis=0)
    floor, cap = 15.0, 30.0
    out = scheduled_tensions(robot, plan.pose, accels, fd.tensions_n, 15.0, 100.0, 0.02, plan.period_s, floor_n=floor,
                             cap_margin_n=cap)
    capped = out.max(axis=1) >= robot.tension.f_max_n - cap - 1e-6      # no room left below f_max - cap margin
    assert capped.mean() < 0.1
    assert out[~capped].min() >= robot.tension.f_min_fd_n + floor - 1e-6
    assert out.max() <= max(robot.tension.f_max_n - cap, fd.tensions_n.max()) + 1e-6
    for k in (0, -1):
        np.testing.assert_allclose(out[k], floor_lift(robot, plan.pose[k], fd.tensions_n[k], floor, cap), atol=1e-9)
    wrench_in = np.einsum("nij,nj->ni", ik.structure_matrix, fd.tensions_n)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", ik.structure_matrix, out), wrench_in, atol=1e-6)
    # floor 0 and margin 0: the plan as the FD gave it
    np.testing.assert_array_equal(scheduled_tensions(robot, plan.pose, accels, fd.tensions_n, 0.0, 100.0, 0.02,
                                                     plan.period_s), fd.tensions_n)


def test_a_plans_lifted_tensions_stay_below_f_max_minus_the_cap_margin(robot):
    """The plan as it runs (executor.prepare_plan, the kind's lift with the parameters' cap): on the
    benchmark cycle, whose lift reaches the cap, no planned tension exceeds f_max -
    pretension_cap_margin_n where the force distribution itself plans below it; a larger cap margin
    lowers the cap with it."""
    from corhda_control.executor import ForcePlan, TrajectoryPlan, fc_mask_from_pairs, prepare_plan
    from corhda_control.hce import ModelFeedforward
    from corhda_control.params import controller_params
    from corhda_fd.force_distribution import plan_distribution
    from corhda_kinematics.planner import benchmark_cycle

    plan = benchmark_cycle(robot)
    fd = plan_distribution(robot, plan.pose, plan.twist, plan.accel, ee="ee1")
    ik = inverse_kinematics(robot.geometry, plan.pose)
    rates = np.gradient(ik.lengths_m, plan.period_s, axis=0)
    tr = TrajectoryPlan.build("b", plan.pose, ik.lengths_m, rates, np.gradient(rates, plan.period_s, axis=0))
    fp = ForcePlan.build("b", fd.tensions_n, np.ones(plan.num_samples, bool),
                         fc_mask_from_pairs(np.zeros(plan.num_samples, int), ((5, 6), (7, 8)), robot.num_cables))
    assert fd.tensions_n.max() < robot.tension.f_max_n - 40.0           # the FD itself plans below every cap here
    peaks = {}
    for cap in (30.0, 40.0):
        params = controller_params(robot, "hce", pretension_cap_margin_n=cap)
        lifted, _ = prepare_plan(ModelFeedforward(robot, params), plan.period_s, tr, fp, ee="ee1")
        peaks[cap] = lifted.tensions_n.max()
        assert peaks[cap] <= robot.tension.f_max_n - cap + 1e-6
        assert peaks[cap] >= robot.tension.f_max_n - cap - 1.0           # the lift reaches the cap on this cycle
    assert controller_params(robot, "hce").pretension_cap_margin_n == 30.0
