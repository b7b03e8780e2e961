"""FD sensitivity index and the force-controlled pair selector."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from corhda_fd.force_pairs import load_force_pairs
from corhda_fd.pair_selection import (
    PairSelector,
    fd_sensitivity,
    pair_map,
    pair_sensitivity,
    side_assignment,
)
from corhda_kinematics.ik import inverse_kinematics


def test_index_is_the_worst_pc_tension_change_per_newton(corhda, dynamic_problems):
    A, w = dynamic_problems
    A, w = A[:20], w[:20]
    pairs = [(4, 5), (6, 7), (0, 3)]
    sig = fd_sensitivity(A, pairs)
    sig2 = fd_sensitivity(A, pairs, norm="2")
    for k in range(A.shape[0]):
        for p, (i, j) in enumerate(pairs):
            pc = [c for c in range(8) if c not in (i, j)]
            f_fc = np.array([60.0, 80.0])

            def pc_tensions(df, k=k, i=i, j=j, pc=pc, f_fc=f_fc):
                rhs = -w[k] - A[k][:, [i, j]] @ (f_fc + df)
                return np.linalg.solve(A[k][:, pc], rhs)

            base = pc_tensions(np.zeros(2))
            # worst case over |df_i|, |df_j| <= 1 N is at a corner of the square
            worst = max(np.abs(pc_tensions(np.array(c)) - base).max()
                        for c in itertools.product((-1.0, 1.0), repeat=2))
            assert sig[k, p] == pytest.approx(worst, rel=1e-9)
            ang = np.linspace(0, 2 * np.pi, 721)
            worst2 = max(np.linalg.norm(pc_tensions(np.array([np.cos(a), np.sin(a)])) - base) for a in ang)
            assert sig2[k, p] == pytest.approx(worst2, rel=1e-4)


def test_index_is_mirror_symmetric_about_x_0_6(corhda):
    rng = np.random.default_rng(8)
    p = rng.uniform([0.25, 1.05, 0.5], [0.95, 1.2, 1.3], (30, 3))
    mirror = p.copy()
    mirror[:, 0] = 1.2 - p[:, 0]
    zero = np.zeros((30, 3))
    s = pair_sensitivity(corhda, np.c_[p, zero], pairs=[(5, 6), (7, 8)])
    sm = pair_sensitivity(corhda, np.c_[mirror, zero], pairs=[(5, 6), (7, 8)])
    assert np.allclose(s[:, 0], sm[:, 1], rtol=1e-9) and np.allclose(s[:, 1], sm[:, 0], rtol=1e-9)


def test_side_assignment_and_map(corhda):
    low, high, det = side_assignment(corhda, grid_mm=40.0)
    assert {low, high} == {(5, 6), (7, 8)}
    # the mirror maps 5<->8 and 6<->7, so the votes of the two sides are mirror images
    assert det["low_votes"] == det["high_votes"][::-1]
    pm = pair_map(corhda, grid_mm=40.0)
    assert np.all(np.isfinite(pm.sigma_n))
    assert np.all(pm.sigma_n[np.arange(len(pm.best)), pm.best] <= pm.sigma_n.min(axis=1))
    ik = inverse_kinematics(corhda.geometry, np.c_[pm.origins_m[:3], np.zeros((3, 3))])
    assert np.allclose(fd_sensitivity(ik.structure_matrix, pm.pairs - 1), pm.sigma_n[:3])


def test_selector_hysteresis():
    sel = PairSelector((5, 6), (7, 8), split_axis=0, split_m=0.6, hysteresis_m=0.01)
    x = np.array([0.50, 0.595, 0.605, 0.609, 0.611, 0.605, 0.595, 0.591, 0.589, 0.60])
    pos = np.c_[x, np.full(10, 1.1), np.full(10, 0.9)]
    got = sel.select_index(pos)
    assert got.tolist() == [0, 0, 0, 0, 1, 1, 1, 1, 0, 0]
    assert sel.select(pos)[4].tolist() == [7, 8]
    # starting inside the band: side of the plane, or the pair held before
    assert sel.select_index(pos[[3, 4]]).tolist() == [1, 1]
    assert sel.select_index(pos[[2, 1, 0]], initial=(7, 8)).tolist() == [1, 1, 0]
    # a dwell on the plane never chatters
    wobble = np.c_[0.6 + 0.009 * np.sin(np.linspace(0, 30, 300)), np.ones((300, 2))]
    assert np.unique(sel.select_index(wobble)).size == 1
    with pytest.raises(ValueError, match="differ"):
        PairSelector((5, 6), (5, 6), 0, 0.6, 0.01)


def test_selector_from_robot_uses_the_index(corhda):
    sel = PairSelector.from_robot(corhda, grid_mm=40.0)
    low, high, _ = side_assignment(corhda, grid_mm=40.0)
    assert sel.low_pair == low and sel.high_pair == high
    # the FD node takes the sides from the index, the controller its hold from the file: they agree
    assert low == tuple(load_force_pairs(corhda).low_side_pair)
    assert sel.hysteresis_m == load_force_pairs(corhda).hysteresis_m
    yaml = PairSelector.from_robot(corhda, use_index=False)
    assert yaml.low_pair == tuple(load_force_pairs(corhda).low_side_pair)
