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
