"""The thesis benchmark and random bin picks are force-feasible with EE-1 (thesis 4.1, L902-932).

The thesis claims its 0.6 s benchmark cycle (8.6 m/s, 228 m/s^2 at P) is feasible with the FD
limits f'_min = 30 N, f_max = 350 N and the EE-1 mass (L923). The path and the task layout are
our choices (planner BENCHMARK_* constants, corhda.yaml `task`, docs/task_layout.md); these
tests pin that the choices keep the claim true:

* every sample of ``benchmark_cycle`` is feasible, by the exact polygon method and by DAQP, with
  the same tensions (min 2-norm is unique);
* picks sampled uniformly in the bins (the vision stand-in), chained as the trajectory node
  chains them at 0.6 s, are feasible at the measured rate (docs/task_layout.md: 1200 of 1200
  with the sampler's 20 mm margin; the floor below allows one miss in 20).
"""

from __future__ import annotations

import numpy as np
import pytest

from corhda_fd.force_distribution import distribute, plan_distribution, tension_limits
from corhda_fd.qp import qp_distribution
from corhda_kinematics.planner import BENCHMARK_PLACE_P, benchmark_cycle, plan_pick_and_place

# trajectory_node defaults (corhda_trajectory/trajectory_node.py parameters)
NODE_CYCLE_S = 0.6
NODE_DWELL_S = 0.1
NODE_LIFT_M = 0.10
RANDOM_PICKS = 20
RANDOM_SEED = 4
#: measured: 1200/1200 chained picks feasible (3 seeds x 400, docs/task_layout.md)
RANDOM_FEASIBLE_FLOOR = 0.95



@pytest.fixture(scope="module")
def corhda():
    from corhda_kinematics.robot import load_robot

    return load_robot("corhda")


def _problem(robot, plan):
    from corhda_fd.dynamics import total_wrench
    from corhda_kinematics.ik import inverse_kinematics

    ik = inverse_kinematics(robot.geometry, plan.pose)
    return ik.structure_matrix, total_wrench(robot, "ee1", ik.rotation, plan.twist, plan.accel)


def test_benchmark_cycle_is_force_feasible_on_every_sample(corhda):
    plan = benchmark_cycle(corhda)
    f_min, f_max = tension_limits(corhda)
    assert (f_min, f_max) == (30.0, 350.0)          # L923
    A, w = _problem(corhda, plan)
    poly = distribute(A, w, f_min, f_max, backend="polygon")
    bad = np.flatnonzero(~poly.feasible)
    assert bad.size == 0, f"{bad.size} of {plan.num_samples} samples infeasible, first: {poly.describe(int(bad[0]))}"
    qp = qp_distribution(A, w, f_min, f_max, "daqp")
    assert qp.feasible.all()
    assert np.abs(poly.tensions_n - qp.tensions_n).max() < 1e-6
    for f in (poly.tensions_n, qp.tensions_n):
        assert f.min() >= f_min - 1e-6 and f.max() <= f_max + 1e-6
        np.testing.assert_allclose(np.einsum("nim,nm->ni", A, f), -w, atol=1e-6)
    # the robot-level helper gives the same verdict (the FD node's path)
    assert plan_distribution(corhda, plan.pose, plan.twist, plan.accel, ee="ee1").all_feasible


def test_chained_random_bin_picks_are_force_feasible(corhda):
    from corhda_vision import vision
    picks = vision.sample_pick_poses(corhda, RANDOM_PICKS, seed=RANDOM_SEED).positions_m
    state = None                     # the held home pose, as the node starts
    verdicts = []
    for p in picks:
        plan = plan_pick_and_place(corhda, np.r_[p, 0.0, 0.0, 0.0], BENCHMARK_PLACE_P, start=state,
                                   dwell_pick_s=NODE_DWELL_S, dwell_place_s=NODE_DWELL_S,
                                   cycle_time_s=NODE_CYCLE_S, lift_height_m=NODE_LIFT_M)
        ok = bool(plan_distribution(corhda, plan.pose, plan.twist, plan.accel, ee="ee1").all_feasible)
        verdicts.append(ok)
        if ok:                       # the node advances its state on accepted plans only
            state = plan.end_state
    rate = float(np.mean(verdicts))
    failed = np.round(picks[~np.array(verdicts)], 3).tolist()
    assert rate >= RANDOM_FEASIBLE_FLOOR, f"{rate:.0%} feasible; infeasible picks {failed}"
