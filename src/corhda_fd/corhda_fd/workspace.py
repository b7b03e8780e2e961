"""Wrench-feasible workspace (thesis section 2.5, Eqs. 2.56-2.57; section 4.2, Table 4.3).

A position of the pick point P belongs to the total-orientation wrench-feasible workspace
W_TO if, for every orientation R of the set R_O,

* Eq. 2.56: A(p, R) f + w_T = 0 has a solution with f_min <= f_i <= f_max (the exact
  feasible polygon of :mod:`corhda_fd.force_distribution`, static wrench: gravity only
  unless an extra wrench is given), and
* Eq. 2.57: every pair of straight cable segments A_i-B_i is farther apart than d_c (the
  cable diameter), with the segment distance of :mod:`corhda_kinematics.ik`.

Conventions and assumptions (also in docs/force_distribution.md):

* The task boxes (robot.bins + robot.conveyor; placeholder layout, see the YAML
  assumptions) bound the PICK POINT P; the EE origin is O' = P - R P', P' =
  robot.geometry.pick_offset_m.
* Grid: cell-centred points, ceil(extent / grid) cells per axis and box, so every point
  stands for an equal cell volume; volume_percent = feasible volume / task volume. Boxes
  must not overlap (checked).
* Orientation set R_O for a cone of half-angle psi (section 4.2, Fig. 4.7 is not in the
  text): R = Rot(a(beta), psi') with the tilt axis a(beta) = (cos beta, 0, sin beta)
  normal to y' (a rotation about y', which the design ignores, is not sampled). psi' is
  sampled at 0, psi_step, 2 psi_step, ..., psi (the whole cone, not only its rim: wrench
  feasibility is not convex in orientation, so a rim-only test could pass a point whose
  interior orientations fail; interior levels also give psi_max per point, i.e. Table 4.3
  for all smaller cones in the same run). ``boundary_only=True`` tests psi' = 0 and psi.
* Limits default to the FD limits (f'_min = tension.f_min_fd_n, f_max), as the thesis' FD.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from corhda_kinematics.ik import InverseKinematicsError, cable_pair_distances, inverse_kinematics_rot
from corhda_kinematics.rotation import exp_so3

from .dynamics import static_wrench
from .force_distribution import distribute, tension_limits

__all__ = [
    "TaskBox",
    "WorkspaceGrid",
    "WorkspaceResult",
    "task_boxes",
    "make_grid",
    "cone_orientations",
    "evaluate_static",
    "workspace_map",
    "plot_workspace",
]

ProgressFn = Callable[[int, int], None]
_CHUNK = 4096
#: sizes bounded before anything is allocated (a 1 mm grid or a 1e-9 deg step must be a clear
#: error, not a MemoryError or a run of hours): grid points over all boxes (1 M: a 3.4 mm grid
#: over the CORHDA task boxes; the per-point results and their JSON stay below ~1 GB), sampled
#: orientations of the cone, and poses of one map (points x orientations). At the ~32k poses/s
#: measured on the shared 2-core machine (loaded), 10 M poses take about 5 minutes.
MAX_GRID_POINTS = 1_000_000
MAX_CONE_ORIENTATIONS = 10_000
MAX_WORKSPACE_POSES = 10_000_000


@dataclass(frozen=True)
class TaskBox:
    """Axis-aligned box of pick-point positions [m] with a label."""

    min_m: np.ndarray
    max_m: np.ndarray
    label: str = "box"

    def __post_init__(self) -> None:
        lo = np.asarray(self.min_m, dtype=float)
        hi = np.asarray(self.max_m, dtype=float)
        if lo.shape != (3,) or hi.shape != (3,) or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ValueError(f"box {self.label!r}: min and max must be 3 finite values")
        if np.any(hi <= lo):
            raise ValueError(f"box {self.label!r}: max {hi.tolist()} must exceed min {lo.tolist()} on every axis")
        object.__setattr__(self, "min_m", lo)
        object.__setattr__(self, "max_m", hi)

    @property
    def volume_m3(self) -> float:
        return float(np.prod(self.max_m - self.min_m))

    def as_dict(self) -> dict[str, Any]:
        return {"label": self.label, "min_m": self.min_m.tolist(), "max_m": self.max_m.tolist()}


def task_boxes(robot: Any) -> tuple[TaskBox, ...]:
    """The task workspace of the YAML: robot.bins + robot.conveyor (bounds of P)."""
    out = [TaskBox(b.min_m, b.max_m, f"bin{i + 1}") for i, b in enumerate(robot.bins)]
    out += [TaskBox(b.min_m, b.max_m, f"conveyor{i + 1}") for i, b in enumerate(robot.conveyor)]
    if not out:
        raise ValueError(f"robot {robot.name!r} has no task boxes (task.bins / task.conveyor); give a box")
    return tuple(out)


@dataclass(frozen=True)
class WorkspaceGrid:
    """Cell-centred grid: points_m (N, 3) of P, box_index (N,), cell_volume_m3 (N,)."""

    points_m: np.ndarray
    box_index: np.ndarray
    cell_volume_m3: np.ndarray
    boxes: tuple[TaskBox, ...]
    grid_m: float

    @property
    def total_volume_m3(self) -> float:
        return float(sum(b.volume_m3 for b in self.boxes))


def _cells_per_axis(box: TaskBox, grid_m: float) -> np.ndarray:
    """Cells per axis (float: a tiny spacing must not overflow an integer)."""
    return np.maximum(np.ceil((box.max_m - box.min_m) / grid_m - 1e-9), 1.0)


def grid_size(boxes: Sequence[TaskBox], grid_m: float) -> float:
    """Number of points :func:`make_grid` would create (computed, nothing allocated)."""
    if not (math.isfinite(grid_m) and grid_m > 0.0):
        raise ValueError(f"grid spacing must be positive, got {grid_m!r}")
    return float(sum(np.prod(_cells_per_axis(b, grid_m)) for b in boxes))


def make_grid(boxes: Sequence[TaskBox], grid_m: float) -> WorkspaceGrid:
    """Cell-centred grid with spacing <= grid_m in every box (boxes must not overlap), at most
    :data:`MAX_GRID_POINTS` points."""
    boxes = tuple(boxes)
    if not boxes:
        raise ValueError("no boxes to grid")
    total = grid_size(boxes, grid_m)
    if total > MAX_GRID_POINTS:
        raise ValueError(f"grid: {total:.3g} points at {grid_m * 1e3:g} mm exceed MAX_GRID_POINTS = "
                         f"{MAX_GRID_POINTS}; use a coarser grid")
    for a in range(len(boxes)):
        for b in range(a + 1, len(boxes)):
            ov = np.minimum(boxes[a].max_m, boxes[b].max_m) - np.maximum(boxes[a].min_m, boxes[b].min_m)
            if np.all(ov > 1e-9):
                raise ValueError(f"boxes {boxes[a].label!r} and {boxes[b].label!r} overlap; volumes would double count")
    pts, idx, vol = [], [], []
    for k, box in enumerate(boxes):
        ext = box.max_m - box.min_m
        n = _cells_per_axis(box, grid_m).astype(int)
        axes = [box.min_m[a] + (np.arange(n[a]) + 0.5) * ext[a] / n[a] for a in range(3)]
        g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        pts.append(g)
        idx.append(np.full(g.shape[0], k))
        vol.append(np.full(g.shape[0], box.volume_m3 / g.shape[0]))
    return WorkspaceGrid(np.concatenate(pts), np.concatenate(idx), np.concatenate(vol), boxes, float(grid_m))


def cone_size(psi_rad: float, psi_step_rad: float = math.radians(5.0), beta_step_rad: float = math.radians(15.0),
              boundary_only: bool = False) -> float:
    """Number of orientations :func:`cone_orientations` would return (validated, nothing allocated)."""
    if not (math.isfinite(psi_rad) and 0.0 <= psi_rad < math.pi / 2):
        raise ValueError(f"cone half-angle must be in [0, 90) deg, got {math.degrees(psi_rad):.3g} deg")
    for name, step in (("psi", psi_step_rad), ("beta", beta_step_rad)):
        if not (math.isfinite(step) and step > 0.0):
            raise ValueError(f"{name} step must be finite and > 0, got {math.degrees(step):.3g} deg")
    if psi_rad == 0.0:
        return 1.0
    levels = 1.0 if boundary_only else math.ceil(psi_rad / psi_step_rad - 1e-9)
    return 1.0 + levels * max(math.ceil(2 * math.pi / beta_step_rad - 1e-9), 1)


def cone_orientations(psi_rad: float, psi_step_rad: float = math.radians(5.0),
                      beta_step_rad: float = math.radians(15.0),
                      boundary_only: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sampled cone of half-angle psi about y' (section 4.2): (rotations (K,3,3), psi (K,), beta (K,)).

    R = exp(psi' [a(beta)]x), a(beta) = (cos beta, 0, sin beta); psi' in {0, step, ..., psi}
    (or {0, psi} with boundary_only), beta in [0, 2 pi) every beta_step. Sorted by psi'.
    """
    count = cone_size(psi_rad, psi_step_rad, beta_step_rad, boundary_only)
    if count > MAX_CONE_ORIENTATIONS:
        raise ValueError(f"cone: {count:.3g} orientations (psi step {math.degrees(psi_step_rad):g} deg, beta step "
                         f"{math.degrees(beta_step_rad):g} deg) exceed MAX_CONE_ORIENTATIONS = {MAX_CONE_ORIENTATIONS}")
    if psi_rad == 0.0:
        levels = np.array([0.0])
    elif boundary_only:
        levels = np.array([0.0, psi_rad])
    else:
        n = int(math.ceil(psi_rad / psi_step_rad - 1e-9))
        levels = np.minimum(np.arange(n + 1) * psi_step_rad, psi_rad)
    nb = max(int(math.ceil(2 * math.pi / beta_step_rad - 1e-9)), 1)
    betas = np.arange(nb) * (2 * math.pi / nb)
    psi_list, beta_list = [0.0], [0.0]
    for lv in levels[1:]:
        psi_list += [float(lv)] * nb
        beta_list += betas.tolist()
    psi = np.array(psi_list)
    beta = np.array(beta_list)
    axis = np.stack([np.cos(beta), np.zeros_like(beta), np.sin(beta)], axis=1)
    return exp_so3(axis * psi[:, None]), psi, beta


@dataclass(frozen=True)
class StaticCheck:
    """Per-pose verdict of :func:`evaluate_static`."""

    wrench_feasible: np.ndarray      # (N,) Eq. 2.56
    interference_free: np.ndarray    # (N,) Eq. 2.57
    ik_ok: np.ndarray                # (N,) pose reachable by the IK (B_i outside the pulley circles)
    margin_n: np.ndarray             # (N,) min(margin to f_min, margin to f_max) of the min-norm FD; nan if infeasible
    min_cable_distance_m: np.ndarray  # (N,)

    @property
    def feasible(self) -> np.ndarray:
        return self.wrench_feasible & self.interference_free & self.ik_ok


def evaluate_static(robot: Any, ee: str | None, origins_m: np.ndarray, rotations: np.ndarray,
                    f_min: float | None = None, f_max: float | None = None,
                    external_wrench: np.ndarray | None = None, payload_kg: float | None = None,
                    check_interference: bool = True) -> StaticCheck:
    """Eqs. 2.56/2.57 at EE origins O' (N, 3) with rotations (N, 3, 3) (or one (3, 3))."""
    o = np.asarray(origins_m, dtype=float).reshape(-1, 3)
    n = o.shape[0]
    rot = np.asarray(rotations, dtype=float)
    rot = np.broadcast_to(rot, (n, 3, 3)) if rot.shape == (3, 3) else rot.reshape(n, 3, 3)
    lo, hi = tension_limits(robot)
    lo = lo if f_min is None else float(f_min)
    hi = hi if f_max is None else float(f_max)
    try:
        ik = inverse_kinematics_rot(robot.geometry, o, rot)
    except InverseKinematicsError:
        # rare (a B_i inside a pulley circle): find them in one batch and drop the failures
        ik_ok = np.all(np.isfinite(inverse_kinematics_rot(robot.geometry, o, rot, strict=False).lengths_m), axis=1)
        good = np.flatnonzero(ik_ok)
        sub = evaluate_static(robot, ee, o[good], rot[good], lo, hi,
                              None if external_wrench is None else np.broadcast_to(external_wrench, (n, 6))[good],
                              payload_kg, check_interference)
        out = StaticCheck(np.zeros(n, bool), np.zeros(n, bool), ik_ok, np.full(n, np.nan), np.full(n, np.nan))
        for name in ("wrench_feasible", "interference_free", "margin_n", "min_cable_distance_m"):
            getattr(out, name)[good] = getattr(sub, name)
        return out
    ik_ok = np.ones(n, dtype=bool)
    ext = None if external_wrench is None else np.broadcast_to(np.asarray(external_wrench, float), (n, 6))
    w = static_wrench(robot, ee, rot, payload_kg=payload_kg, external_wrench=ext)
    fd = distribute(ik.structure_matrix, w, lo, hi, least_violation=False)
    margin = np.where(fd.feasible, np.minimum(fd.margin_min_n, fd.margin_max_n), np.nan)
    if check_interference:
        d = cable_pair_distances(ik).min(axis=1)
        free = d > robot.geometry.cable_diameter_m
    else:
        d = np.full(n, np.nan)
        free = np.ones(n, dtype=bool)
    return StaticCheck(fd.feasible, free, ik_ok, margin, d)


@dataclass(frozen=True)
class WorkspaceResult:
    """Workspace map on a grid of pick-point positions.

    feasible (N,): in W_TO for the whole cone psi_deg; psi_max_deg (N,): largest sampled
    cone level whose orientations all pass (-1: not even R = I); wrench_feasible /
    interference_free (N,): the two conditions over the orientations tested before the
    point failed; worst_margin_n (N,): least FD margin to the bounds over the orientations
    tested (nan once infeasible).
    """

    grid: WorkspaceGrid
    psi_deg: float
    psi_levels_deg: np.ndarray
    feasible: np.ndarray
    psi_max_deg: np.ndarray
    wrench_feasible: np.ndarray
    interference_free: np.ndarray
    worst_margin_n: np.ndarray
    ee: str
    f_min_n: float
    f_max_n: float
    n_orientations: int
    n_poses_evaluated: int
    elapsed_s: float
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def points_m(self) -> np.ndarray:
        return self.grid.points_m

    @property
    def volume_percent(self) -> float:
        return self.volume_percent_at(self.psi_deg)

    def volume_percent_at(self, psi_deg: float) -> float:
        """Volume % of the task workspace in W_TO for a smaller cone (a sampled level <= psi_deg)."""
        if psi_deg > self.psi_deg + 1e-9:
            raise ValueError(f"map computed up to psi = {self.psi_deg} deg, asked for {psi_deg}")
        ok = self.psi_max_deg >= psi_deg - 1e-9
        return float(100.0 * np.sum(self.grid.cell_volume_m3[ok]) / self.grid.total_volume_m3)

    def to_dict(self, include_points: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {
            "volume_percent": self.volume_percent,
            "psi_deg": self.psi_deg,
            "grid_mm": self.grid.grid_m * 1e3,
            "boxes": [b.as_dict() for b in self.grid.boxes],
            "box_reference_point": "pick point P (O' = P - R P')",
            "ee": self.ee,
            "f_min_n": self.f_min_n,
            "f_max_n": self.f_max_n,
            "n_points": int(self.feasible.size),
            "n_orientations": self.n_orientations,
            "n_poses_evaluated": self.n_poses_evaluated,
            "elapsed_s": self.elapsed_s,
            "volume_percent_by_psi": {f"{p:g}": self.volume_percent_at(p) for p in self.psi_levels_deg},
            "settings": self.settings,
        }
        if include_points:
            out["points_m"] = np.round(self.grid.points_m, 6).tolist()
            out["feasible"] = self.feasible.astype(bool).tolist()
            out["psi_max_deg"] = [float(x) for x in self.psi_max_deg]
            out["wrench_feasible"] = self.wrench_feasible.astype(bool).tolist()
            out["interference_free"] = self.interference_free.astype(bool).tolist()
        return out

    def to_json(self, include_points: bool = True) -> str:
        return json.dumps(self.to_dict(include_points))


def workspace_map(
    robot: Any,
    ee: str | None = None,
    psi_deg: float = 0.0,
    grid_mm: float = 20.0,
    boxes: Sequence[TaskBox] | None = None,
    psi_step_deg: float = 5.0,
    beta_step_deg: float = 15.0,
    boundary_only: bool = False,
    f_min: float | None = None,
    f_max: float | None = None,
    external_wrench: np.ndarray | None = None,
    payload_kg: float | None = None,
    check_interference: bool = True,
    progress: ProgressFn | None = None,
) -> WorkspaceResult:
    """Constant-orientation (psi = 0, R = I) or total-orientation (cone psi) workspace map.

    Vectorised over all grid points per orientation; orientations are processed in
    increasing psi' and only points still feasible are re-evaluated. progress(done, total)
    is called after every block of poses (total = an upper bound on the poses).
    """
    t0 = time.perf_counter()
    if not math.isfinite(grid_mm) or grid_mm <= 0.0:
        raise ValueError(f"grid must be a positive spacing in mm, got {grid_mm!r}")
    boxes = task_boxes(robot) if boxes is None else tuple(boxes)
    lo_f, hi_f = robot.geometry.frame_min_m, robot.geometry.frame_max_m
    for b in boxes:     # the boxes bound P, which must be a point of the robot's frame
        if np.any(b.min_m < lo_f) or np.any(b.max_m > hi_f):
            raise ValueError(f"box {b.label!r} {b.min_m.tolist()}-{b.max_m.tolist()} reaches outside the frame box "
                             f"{lo_f.tolist()}-{hi_f.tolist()}")
    n_points = grid_size(boxes, grid_mm * 1e-3)
    n_orient = cone_size(math.radians(psi_deg), math.radians(psi_step_deg), math.radians(beta_step_deg),
                         boundary_only)
    if n_points * n_orient > MAX_WORKSPACE_POSES:
        raise ValueError(f"map of {n_points:.4g} points x {n_orient:.4g} orientations = {n_points * n_orient:.3g} "
                         f"poses exceeds MAX_WORKSPACE_POSES = {MAX_WORKSPACE_POSES:.3g} (~5 min here); use a "
                         "coarser grid or larger psi/beta steps")
    grid = make_grid(boxes, grid_mm * 1e-3)
    rots, psi_s, _ = cone_orientations(math.radians(psi_deg), math.radians(psi_step_deg),
                                       math.radians(beta_step_deg), boundary_only)
    lo, hi = tension_limits(robot)
    lo = lo if f_min is None else float(f_min)
    hi = hi if f_max is None else float(f_max)
    ee_name = robot.ee(ee).name
    p_off = np.asarray(robot.geometry.pick_offset_m, dtype=float)
    pts = grid.points_m
    n = pts.shape[0]
    alive = np.ones(n, dtype=bool)
    wrench_ok = np.ones(n, dtype=bool)
    free_ok = np.ones(n, dtype=bool)
    worst = np.full(n, np.inf)
    levels = np.unique(psi_s)
    psi_max = np.full(n, -1.0)
    total = n * rots.shape[0]
    done = 0
    evaluated = 0
    for lv in levels:
        for k in np.flatnonzero(psi_s == lv):
            idx = np.flatnonzero(alive)
            if idx.size == 0:
                break
            rot = rots[k]
            for s in range(0, idx.size, _CHUNK):
                sl = idx[s:s + _CHUNK]
                origins = pts[sl] - rot @ p_off                     # O' = P - R P'
                chk = evaluate_static(robot, ee_name, origins, rot, lo, hi, external_wrench, payload_kg,
                                      check_interference)
                wrench_ok[sl] &= chk.wrench_feasible & chk.ik_ok
                free_ok[sl] &= chk.interference_free
                worst[sl] = np.where(chk.feasible, np.minimum(worst[sl], chk.margin_n), np.nan)
                alive[sl] &= chk.feasible
                evaluated += sl.size
            done += n
            if progress is not None:
                progress(min(done, total), total)
        psi_max[alive] = math.degrees(lv)
    if progress is not None:
        progress(total, total)
    worst = np.where(np.isfinite(worst), worst, np.nan)
    settings = {"psi_step_deg": psi_step_deg, "beta_step_deg": beta_step_deg, "boundary_only": boundary_only,
                "check_interference": check_interference, "cable_diameter_m": robot.geometry.cable_diameter_m,
                "wrench": "static (gravity)" + ("" if external_wrench is None else " + external"),
                "payload_kg": payload_kg}
    return WorkspaceResult(
        grid=grid, psi_deg=float(psi_deg), psi_levels_deg=np.degrees(levels), feasible=alive.copy(),
        psi_max_deg=psi_max, wrench_feasible=wrench_ok, interference_free=free_ok, worst_margin_n=worst,
        ee=ee_name, f_min_n=lo, f_max_n=hi, n_orientations=int(rots.shape[0]), n_poses_evaluated=evaluated,
        elapsed_s=time.perf_counter() - t0, settings=settings,
    )


def plot_workspace(result: WorkspaceResult, path: str, title: str | None = None,
                   values: np.ndarray | None = None, value_label: str | None = None,
                   max_layers: int = 6) -> str:
    """PNG of the map: one top-view panel (x horizontal, z vertical) per y layer of P.

    Colour: psi_max per point (or ``values``), for points feasible at least at R = I;
    red crosses mark points outside W_TO for the requested cone. Box outlines
    are drawn. Uses the Agg backend (no display).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = result.grid.points_m
    ys = np.unique(np.round(pts[:, 1], 6))
    if ys.size > max_layers:
        ys = ys[np.linspace(0, ys.size - 1, max_layers).round().astype(int)]
    vals = result.psi_max_deg if values is None else np.asarray(values, dtype=float)
    label = value_label or ("psi_max [deg]" if values is None else "value")
    ncol = min(3, ys.size)
    nrow = int(math.ceil(ys.size / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.2 * ncol, 3.6 * nrow), squeeze=False)
    vmin = np.nanmin(vals) if np.any(np.isfinite(vals)) else 0.0
    vmax = np.nanmax(vals) if np.any(np.isfinite(vals)) else 1.0
    sc = None
    for ax, y in zip(axes.ravel(), ys, strict=False):
        sel = np.abs(pts[:, 1] - y) < 1e-6
        shown = sel & np.isfinite(vals) & (result.psi_max_deg >= 0.0)
        bad = sel & ~result.feasible
        sc = ax.scatter(pts[shown, 0], pts[shown, 2], c=vals[shown], s=14, cmap="viridis", vmin=vmin,
                        vmax=max(vmax, vmin + 1e-9), marker="s")
        ax.scatter(pts[bad, 0], pts[bad, 2], c="tab:red", s=10, marker="x")
        for b in result.grid.boxes:
            ax.add_patch(plt.Rectangle((b.min_m[0], b.min_m[2]), b.max_m[0] - b.min_m[0], b.max_m[2] - b.min_m[2],
                                       fill=False, lw=0.8, ec="k"))
        ax.set_title(f"P_y = {y * 1e3:.0f} mm")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        ax.set_aspect("equal")
    for ax in axes.ravel()[ys.size:]:
        ax.axis("off")
    if sc is not None:
        fig.colorbar(sc, ax=axes.ravel().tolist(), label=label, shrink=0.8)
    fig.suptitle(title or f"W_TO, psi = {result.psi_deg:g} deg, {result.ee}: {result.volume_percent:.1f} % "
                 f"of the task workspace (x: outside)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
