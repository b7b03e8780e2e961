"""Workspace (Eqs. 2.56/2.57): grid, cone sampling, agreement with direct per-pose checks, symmetry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from corhda_fd.force_distribution import hold_distribution
from corhda_fd.workspace import (
    TaskBox,
    cone_orientations,
    evaluate_static,
    make_grid,
    plot_workspace,
    task_boxes,
    workspace_map,
)
from corhda_kinematics.ik import cable_pair_distances, inverse_kinematics_rot
from corhda_kinematics.rotation import rotation_to_euler


def test_grid_is_cell_centred_and_volume_weighted(corhda):
    boxes = task_boxes(corhda)
    g = make_grid(boxes, 0.02)
    assert g.cell_volume_m3.sum() == pytest.approx(sum(b.volume_m3 for b in boxes))
    for k, b in enumerate(boxes):
        p = g.points_m[g.box_index == k]
        assert np.all(p > b.min_m) and np.all(p < b.max_m)
        assert np.allclose(p.min(0) - b.min_m, b.max_m - p.max(0))     # symmetric cell centres
    assert len(np.unique(np.round(g.points_m, 9), axis=0)) == len(g.points_m)
    with pytest.raises(ValueError, match="overlap"):
        make_grid([TaskBox([0, 0, 0], [1, 1, 1]), TaskBox([0.5, 0.5, 0.5], [2, 2, 2])], 0.1)
    with pytest.raises(ValueError, match="exceed"):
        TaskBox([0, 0, 0], [1, 0, 1])


def test_cone_orientations_tilt_y_axis_by_psi():
    rots, psi, beta = cone_orientations(math.radians(20), math.radians(5), math.radians(30))
    assert rots.shape[0] == 1 + 4 * 12
    y = rots[:, :, 1]                                     # image of the EE y' axis
    assert np.allclose(np.degrees(np.arccos(np.clip(y[:, 1], -1, 1))), np.degrees(psi), atol=1e-9)
    assert np.allclose(np.einsum("kji,kjl->kil", rots, rots), np.eye(3), atol=1e-12)
    # the tilt axis is horizontal: R a = a for a = (cos b, 0, sin b)
    a = np.stack([np.cos(beta), np.zeros_like(beta), np.sin(beta)], 1)
    assert np.allclose(np.einsum("kij,kj->ki", rots, a), a, atol=1e-12)
    rb, pb, _ = cone_orientations(math.radians(20), boundary_only=True)
    assert set(np.round(np.degrees(pb), 9)) == {0.0, 20.0}


def test_translation_map_agrees_with_direct_hold_fd(corhda):
    box = TaskBox([0.18, 0.90, 0.45], [0.60, 1.00, 0.75], "bin1")
    res = workspace_map(corhda, "ee1", psi_deg=0.0, grid_mm=60.0, boxes=[box])
    off = corhda.geometry.pick_offset_m
    for p, ok in zip(res.points_m, res.feasible, strict=True):
        h = hold_distribution(corhda, "ee1", np.r_[p - off, 0, 0, 0])
        assert ok == bool(h.feasible[0])
    assert res.volume_percent == pytest.approx(100.0 * res.feasible.mean())
    assert 0 < res.feasible.sum() < res.feasible.size     # the bin corner is outside W_TO here


def test_cone_map_agrees_with_pose_by_pose_check(corhda):
    box = TaskBox([0.30, 0.90, 0.45], [0.90, 1.00, 0.75], "b")
    res = workspace_map(corhda, "ee1", psi_deg=30.0, grid_mm=100.0, boxes=[box], psi_step_deg=15.0,
                        beta_step_deg=45.0)
    rots, psi, _ = cone_orientations(math.radians(30), math.radians(15), math.radians(45))
    off = corhda.geometry.pick_offset_m
    for p, ok, pmax in zip(res.points_m, res.feasible, res.psi_max_deg, strict=True):
        good = []
        for r in rots:
            o = p - r @ off
            ik = inverse_kinematics_rot(corhda.geometry, o[None], r[None])
            h = hold_distribution(corhda, "ee1", np.r_[o, rotation_to_euler(r)])
            good.append(bool(h.feasible[0]) and cable_pair_distances(ik).min() > corhda.geometry.cable_diameter_m)
        good = np.array(good)
        assert ok == good.all()
        expect_max = -1.0 if not good[0] else max(lv for lv in (0.0, 15.0, 30.0)
                                                  if good[np.degrees(psi) <= lv + 1e-9].all())
        assert pmax == pytest.approx(expect_max)


def test_volume_decreases_with_psi_and_is_mirror_symmetric(corhda):
    res = workspace_map(corhda, "ee1", psi_deg=20.0, grid_mm=50.0, psi_step_deg=10.0, beta_step_deg=30.0)
    v = [res.volume_percent_at(p) for p in (0.0, 10.0, 20.0)]
    assert v[0] >= v[1] >= v[2] and v[0] > 50.0
    # the frame, the EE and the placeholder boxes are symmetric about x = 0.6 m, and so is the beta set
    pts = np.round(res.points_m, 6)
    mirror = pts.copy()
    mirror[:, 0] = np.round(1.2 - pts[:, 0], 6)
    lookup = {tuple(p): k for k, p in enumerate(pts)}
    idx = np.array([lookup.get(tuple(p), -1) for p in mirror])
    assert np.all(idx >= 0)
    assert np.array_equal(res.psi_max_deg, res.psi_max_deg[idx])
    with pytest.raises(ValueError, match="computed up to"):
        res.volume_percent_at(30.0)


def test_cable_interference_is_detected(corhda):
    # a 35 deg tilt at beta = 105 deg makes cables 2 and 6 cross (found by the workspace run)
    rots, psi, beta = cone_orientations(math.radians(35), math.radians(35), math.radians(15))
    k = int(np.flatnonzero(np.isclose(np.degrees(beta), 105.0) & np.isclose(np.degrees(psi), 35.0))[0])
    p = np.array([0.6, 0.95, 0.6])
    o = p - rots[k] @ corhda.geometry.pick_offset_m
    chk = evaluate_static(corhda, "ee1", o[None], rots[k])
    assert not chk.interference_free[0] and chk.min_cable_distance_m[0] < corhda.geometry.cable_diameter_m
    ok = evaluate_static(corhda, "ee1", o[None], rots[k], check_interference=False)
    assert ok.interference_free[0]


def test_progress_json_and_png(corhda, tmp_path):
    calls = []
    res = workspace_map(corhda, None, psi_deg=5.0, grid_mm=80.0, progress=lambda d, t: calls.append((d, t)))
    assert calls and calls[-1][0] == calls[-1][1]
    d = res.to_dict()
    assert len(d["points_m"]) == len(d["feasible"]) == res.feasible.size
    assert d["volume_percent"] == pytest.approx(res.volume_percent)
    png = plot_workspace(res, str(tmp_path / "ws.png"))
    with open(png, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="grid"):
        workspace_map(corhda, None, grid_mm=0.0)
    with pytest.raises(ValueError, match="half-angle"):
        workspace_map(corhda, None, psi_deg=95.0)


@pytest.mark.parametrize("psi,psi_step,beta_step,boundary", [(0.0, 5.0, 15.0, False), (30.0, 5.0, 15.0, False),
                                                              (33.0, 10.0, 50.0, False), (20.0, 5.0, 15.0, True)])
def test_sizes_are_known_before_allocating(corhda, psi, psi_step, beta_step, boundary):
    """grid_size / cone_size (the bounds' inputs) count exactly what make_grid / cone_orientations build."""
    from corhda_fd.workspace import cone_size, grid_size

    boxes = task_boxes(corhda)
    for grid_m in (0.02, 0.037, 0.3):
        assert grid_size(boxes, grid_m) == make_grid(boxes, grid_m).points_m.shape[0]
    rots, _, _ = cone_orientations(math.radians(psi), math.radians(psi_step), math.radians(beta_step), boundary)
    assert cone_size(math.radians(psi), math.radians(psi_step), math.radians(beta_step), boundary) == len(rots)


def test_oversized_maps_and_boxes_outside_the_frame_are_refused(corhda):
    with pytest.raises(ValueError, match="MAX_GRID_POINTS"):
        make_grid(task_boxes(corhda), 0.002)
    with pytest.raises(ValueError, match="MAX_WORKSPACE_POSES"):
        workspace_map(corhda, None, psi_deg=40.0, grid_mm=5.0)
    with pytest.raises(ValueError, match="orientations"):
        cone_orientations(math.radians(30.0), 1e-9)
    with pytest.raises(ValueError, match="reaches outside the frame box"):
        workspace_map(corhda, None, boxes=[TaskBox([1.0, 0.9, 0.5], [1.3, 1.0, 0.9], "edge")])
