"""Plant.truth_rows + truth_pose_twist (what hw_sim batches every tick) equal Plant.ground_truth."""

from __future__ import annotations

import numpy as np

from corhda_hw_sim.openloop import static_tensions
from corhda_hw_sim.plant import Plant


def test_batched_truth_equals_ground_truth_per_tick():
    pl = Plant("thesis_like", ee="ee1")
    pose = np.array([0.6, 1.1, 0.9, 0.05, -0.03, 0.02])
    pl.reset(pose, static_tensions(pl.robot, pl.body, pose), twist=np.array([0.1, -0.2, 0.3, 0.5, -0.4, 0.2]))
    rows, truths = [], []
    for _ in range(7):
        pl.step(pl.hold_command())
        rows.append(pl.truth_rows())
        truths.append(pl.ground_truth())
    p, rot, v, wb, tens, slack = (np.array([r[i] for r in rows]) for i in range(6))
    pose_b, twist_b = pl.truth_pose_twist(p, rot, v, wb)
    np.testing.assert_array_equal(pose_b, [g.pose for g in truths])
    np.testing.assert_array_equal(twist_b, [g.twist for g in truths])
    np.testing.assert_array_equal(tens, [g.tensions_n for g in truths])
    np.testing.assert_array_equal(slack, [g.slack for g in truths])
