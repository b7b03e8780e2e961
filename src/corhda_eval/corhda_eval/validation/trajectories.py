"""The trajectories of the validation scenarios: the thesis's line and ellipse paths (Table 5.16),
the two-winch bench motion and its force profiles, the benchmark cycle scaled in time, the live demo's
picks as trajectory_node plans them, and the accuracy grid with its visit order."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from corhda_eval.closed_loop import Trajectory
from corhda_eval.validation.scenarios import ValidationError
from corhda_kinematics.motion_laws import BENCH_LAW, DoubleS
from corhda_kinematics.planner import (
    BENCHMARK_PLACE_P,
    PHASES,
    PlanState,
    benchmark_cycle,
    benchmark_law,
    plan_pick_and_place,
)
from corhda_kinematics.quaternion import matrix_from_quaternion
from corhda_kinematics.rotation import rotation_to_euler
from corhda_vision.vision import sample_pick_poses

# ----------------------------------------------------------------------------------------
# trajectories of the scenarios


def line_trajectory(start, end, v_max: float, a_max: float, cycles: int, jerk_fraction: float,
                    period_s: float = 1e-3) -> Trajectory:
    """Back and forth ``cycles`` times between two poses; each stroke is the double-S whose
    peaks on this stroke are exactly v_max and a_max (DoubleS.from_peaks), rest to rest."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    h = float(np.linalg.norm(b[:3] - a[:3]))
    law, duration = DoubleS.from_peaks(h, v_max, a_max, jerk_fraction=jerk_fraction)
    wp = [a] + [b, a] * int(cycles)
    return Trajectory.waypoints(wp, duration, law=law, period_s=period_s)


def ellipse_trajectory(centre, semi_axes_xz, revolutions: float, law: DoubleS, v_max: float,
                       period_s: float = 1e-3) -> Trajectory:
    """Horizontal ellipse x = cx - a_x cos(phi), z = cz + a_z sin(phi), R = I, with
    phi = 2 pi revolutions s(t/T) for one double-S; T so that the peak speed is v_max."""
    cx, cy, cz = (float(c) for c in centre)
    ax, az = (float(s) for s in semi_axes_xz)
    total = 2.0 * math.pi * float(revolutions)
    # peak speed = max|p'(phi)| * phi_dot_max, max|p'(phi)| = max(ax, az)
    n = int(round(max(ax, az) * total * law.c_v / v_max / period_s))
    duration = n * period_s                       # whole periods: samples and derivatives agree
    prof = law.evaluate(np.arange(n + 1) / n)
    phi, dphi, ddphi = total * prof.s, total * prof.ds / duration, total * prof.dds / duration**2
    c, s = np.cos(phi), np.sin(phi)
    poses = np.zeros((n + 1, 6))
    twist = np.zeros((n + 1, 6))
    accel = np.zeros((n + 1, 6))
    poses[:, 0], poses[:, 1], poses[:, 2] = cx - ax * c, cy, cz + az * s
    twist[:, 0], twist[:, 2] = ax * s * dphi, az * c * dphi
    accel[:, 0] = ax * c * dphi**2 + ax * s * ddphi
    accel[:, 2] = -az * s * dphi**2 + az * c * ddphi
    return Trajectory(poses, twist, accel, period_s)


def path_test_trajectory(cfg: Mapping[str, Any], path_id: str, v_max: float, a_max: float,
                         cycles: int) -> Trajectory:
    p = cfg["paths"][path_id]
    if p["type"] == "line":
        return line_trajectory(p["start"], p["end"], v_max, a_max, cycles, float(cfg["jerk_fraction"]))
    if p["type"] == "ellipse":
        law = DoubleS(float(p["law"]["t_a"]), float(p["law"]["t_j"]))
        revs = float(p["revolutions"]) * cycles / float(cfg["cycles"])
        return ellipse_trajectory(p["centre"], p["semi_axes_xz_m"], revs, law, v_max)
    raise ValidationError(f"paths.{path_id}.type: expected line or ellipse, got {p['type']!r}")


# ----------------------------------------------------------------------------------------
# two-winch bench (Tables 5.12-5.15, Fig. 5.17)


def triangle_wave(t: np.ndarray, low: float, high: float, rate: float) -> np.ndarray:
    """low -> high -> low ... at +-rate [N/s], starting at low going up."""
    span = high - low
    period = 2.0 * span / rate
    ph = np.mod(t, period) * rate
    return low + np.where(ph <= span, ph, 2.0 * span - ph)


def bench_motion(y_low: float, stroke: float, duration: float, dwell: float, period: float = 1e-3):
    """dwell, Up (BENCH_LAW), dwell, Dw, dwell -> (y, y_dot, y_ddot, up mask, down mask) per sample."""
    n = int(round(duration / period))
    nd = int(round(dwell / period))
    prof = BENCH_LAW.evaluate(np.arange(n + 1) / n)
    up = y_low + stroke * prof.s
    ud, udd = stroke * prof.ds / duration, stroke * prof.dds / duration**2
    parts_y = [np.full(nd, y_low), up, np.full(nd, y_low + stroke), up[::-1], np.full(nd + 1, y_low)]
    parts_v = [np.zeros(nd), ud, np.zeros(nd), -ud[::-1], np.zeros(nd + 1)]
    parts_a = [np.zeros(nd), udd, np.zeros(nd), udd[::-1], np.zeros(nd + 1)]
    y, yd, ydd = (np.concatenate(p) for p in (parts_y, parts_v, parts_a))
    k = np.arange(y.shape[0])
    up_mask = (k >= nd) & (k <= nd + n)
    dw_mask = (k >= 2 * nd + n + 1) & (k <= 2 * nd + 2 * n + 1)
    return y, yd, ydd, up_mask, dw_mask


# ----------------------------------------------------------------------------------------
# pick and place: benchmark, limits, the live demo


def _phase_labels(plan) -> np.ndarray:
    ph = np.asarray(plan.phase)
    return np.array([PHASES[int(x) - 1] if ph.dtype.kind in "iu" else str(x) for x in ph])


def benchmark_trajectories(robot, scale: float, cycles: int) -> tuple[list[Trajectory], list[np.ndarray]]:
    """The benchmark cycle with cycle time and dwells scaled by ``scale`` (closed cycle, repeated)."""
    _, _, dwell = benchmark_law()
    plan = benchmark_cycle(robot, cycle_time_s=0.6 * scale, dwell_pick_s=dwell * scale, dwell_place_s=dwell * scale)
    tr = Trajectory.from_plan(plan)
    return [tr] * cycles, [_phase_labels(plan)] * cycles


def demo_trajectories(robot, seed: int, picks: int, cycle_s: float, dwell_s: float, lift_m: float,
                      publisher_count: int | None = None) -> tuple[list[Trajectory], list[np.ndarray]]:
    """What trajectory_node plans for pick_pose_publisher's sampled picks (scenarios/demo.yaml): the
    first ``picks`` of the ``publisher_count`` poses the publisher draws (the draw depends on it)."""
    poses = sample_pick_poses(robot, max(int(publisher_count or picks), picks), seed)
    state = PlanState.at_rest(robot.home_pose)
    out, phases = [], []
    for k in range(picks):
        eps = rotation_to_euler(matrix_from_quaternion(poses.quaternions[k]))
        pick = np.concatenate([poses.positions_m[k], np.ravel(eps)])
        plan = plan_pick_and_place(robot, pick, np.asarray(BENCHMARK_PLACE_P, dtype=float), start=state,
                                   dwell_pick_s=dwell_s, dwell_place_s=dwell_s, cycle_time_s=cycle_s,
                                   lift_height_m=lift_m)
        state = plan.end_state
        out.append(Trajectory.from_plan(plan))
        phases.append(_phase_labels(plan))
    return out, phases


# ----------------------------------------------------------------------------------------
# accuracy grid (Table 5.38)


def grid_points(cfg: Mapping[str, Any]) -> np.ndarray:
    pts = []
    for layer in cfg["layers"]:
        for x in np.linspace(*cfg["x_range_m"], int(layer["nx"])):
            for z in np.linspace(*cfg["z_range_m"], int(layer["nz"])):
                pts.append([x, float(layer["y_m"]), z])
    return np.array(pts)


def serpentine(points: np.ndarray) -> np.ndarray:
    """Visit order: layer by layer, rows in x alternating in z (short transfers)."""
    order = np.lexsort((points[:, 2], points[:, 0], points[:, 1]))
    p = points[order]
    out = []
    for y in np.unique(p[:, 1]):
        lay = p[p[:, 1] == y]
        for j, x in enumerate(np.unique(lay[:, 0])):
            row = lay[lay[:, 0] == x]
            out.append(row if j % 2 == 0 else row[::-1])
    return np.concatenate(out)
