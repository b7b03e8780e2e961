"""Pretension scheduling: more internal force while the robot moves fast (improved HC-e).

The force distribution keeps the desired tensions near f'_min = 30 N (thesis L923), 10 N above
the true slack limit f_min = 20 N. At the benchmark's 228 m/s^2 the dynamic tension errors of
a sensorless controller are of that size (drive, drum and cable transients the FE loop cannot
cancel within a few ms; docs/controller.md "Pretension scheduling"), so the margin is raised
with the planned dynamics: the planned tensions are lifted along an all-positive null-space
direction of the structure matrix (an internal force, no change of the wrench on the EE, so
the EE motion is the planned one) until every cable is at least

    floor = f'_min + base + margin * clip(a / a_ref, 0, 1),   a = max_i |l_ddot_i| (planned),

the dynamic part of the lift smoothed in time (zero phase, the plan is known) and tapered at
the plan ends to the constant part, i.e. the lift that brings every cable to f'_min + base.
That constant part (``base``, `pretension_floor_n`) is held at rest too (:func:`floor_lift`
on the hold FD), so a plan starts and ends on its hold and back-to-back plans keep their floor
across the seam, where one motion's deceleration rings into the next one's start. The lift is
capped: it takes no cable above f_max - cap margin (`pretension_cap_margin_n`, its own margin: the
dynamic error of a force-controlled cable comes on top of its planned tension, ~23 N at 228 m/s^2
measured, docs/controller.md "Pretension scheduling"); a tension the force distribution itself
plans higher is not lowered. Pure numpy; computed once per plan.
"""

from __future__ import annotations

import numpy as np

from corhda_kinematics.ik import inverse_kinematics
from corhda_kinematics.robot import RobotDescription

from .smoothing import gaussian_smooth, running_max

_COARSE = np.arange(0, 360, 10)                               # degrees: search coarse, then to 1 deg
_FINE = np.arange(-10, 11)


def _unit(deg: np.ndarray) -> np.ndarray:
    a = np.deg2rad(deg)
    return np.stack([np.cos(a), np.sin(a)], axis=-2)             # (..., 2, k)


def positive_internal_force(structure: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per sample of (N, 6, m) structure matrices A (A f = wrench): the unit null-space tension
    vector n (N, m) with the largest smallest entry on a 1-degree grid of null-space directions,
    and that entry (N,) (> 0: the pose can be pretensioned without a wrench).

    min_i n_i(theta) is a minimum of sinusoids, concave on the arc where it is positive, so the
    1-degree optimum lies within 10 degrees of the best 10-degree direction: a coarse search then
    a fine one (57 directions instead of 360; the full grid where no coarse direction is positive).
    """
    _, _, vt = np.linalg.svd(structure)                        # (N, m, m)
    null = np.swapaxes(vt[:, -2:, :], 1, 2)                    # (N, m, 2) orthonormal basis
    coarse = (null @ _unit(_COARSE)).min(axis=1)               # (N, 36)
    start = _COARSE[np.argmax(coarse, axis=1)]                 # (N,) degrees
    grid = start[:, None] + _FINE[None, :]                     # (N, 21) degrees
    full = coarse.max(axis=1) <= 0.0       # nothing positive on the coarse grid: every degree there
    cand = np.einsum("nmk,nkj->nmj", null, _unit(grid))       # (N, m, 21)
    worst = cand.min(axis=1)
    best = np.argmax(worst, axis=1)
    rows = np.arange(structure.shape[0])
    direction, value = cand[rows, :, best], worst[rows, best]
    if np.any(full):
        idx = np.flatnonzero(full)
        all_dirs = null[idx] @ _unit(np.arange(360))            # (k, m, 360)
        w = all_dirs.min(axis=1)
        b = np.argmax(w, axis=1)
        direction[idx] = all_dirs[np.arange(idx.size), :, b]
        value[idx] = w[np.arange(idx.size), b]
    return direction, value


_CHUNK = 64    # samples per batched IK/SVD call: no single numpy call holds the GIL for long (~1 ms)


def _internal_force_along(robot: RobotDescription, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """positive_internal_force of the structure matrices along ``poses``, in chunks of _CHUNK samples
    (same result as one call). The controller runs this in a worker thread beside its 1 kHz loop;
    between chunks the loop thread gets the GIL at once, where one call over a whole plan held it
    for up to 8 ms (measured)."""
    parts = [positive_internal_force(inverse_kinematics(robot.geometry, poses[i:i + _CHUNK]).structure_matrix)
             for i in range(0, poses.shape[0], _CHUNK)]
    return np.concatenate([d for d, _ in parts]), np.concatenate([w for _, w in parts])


def _lift_to(floor: np.ndarray, f: np.ndarray, direction: np.ndarray, worst: np.ndarray) -> np.ndarray:
    """(N,) internal-force amount along ``direction`` that brings every cable to ``floor`` (N,)."""
    ok = worst > 1e-3
    need = np.where(ok, np.max((floor[:, None] - f) / np.where(direction > 1e-9, direction, np.inf), axis=1), 0.0)
    return np.maximum(need, 0.0)


def _room(robot: RobotDescription, f: np.ndarray, direction: np.ndarray, cap_margin_n: float) -> np.ndarray:
    return np.maximum(np.min((robot.tension.f_max_n - cap_margin_n - f)
                             / np.where(direction > 1e-9, direction, np.inf), axis=1), 0.0)


def floor_lift(robot: RobotDescription, poses: np.ndarray, tensions_n: np.ndarray, floor_n: float,
               cap_margin_n: float = 0.0) -> np.ndarray:
    """Tensions (N, m) (or (m,)) at rest lifted by an internal force until every cable is at least
    f'_min + ``floor_n``: the constant part of the schedule, held with the hold FD. No cable is lifted
    above f_max - ``cap_margin_n``."""
    f = np.asarray(tensions_n, dtype=float)
    if floor_n <= 0.0:
        return f
    one = f.ndim == 1
    f2, p2 = np.atleast_2d(f), np.atleast_2d(np.asarray(poses, dtype=float))
    direction, worst = _internal_force_along(robot, p2)
    floor = np.full(f2.shape[0], robot.tension.f_min_fd_n + floor_n)
    lift = np.minimum(_lift_to(floor, f2, direction, worst), _room(robot, f2, direction, cap_margin_n))
    out = f2 + lift[:, None] * direction
    return out[0] if one else out


def scheduled_tensions(robot: RobotDescription, poses: np.ndarray, accels_mps2: np.ndarray,
                       tensions_n: np.ndarray, margin_n: float, accel_ref_mps2: float, smoothing_s: float,
                       period_s: float, floor_n: float = 0.0, cap_margin_n: float = 0.0) -> np.ndarray:
    """The plan's tensions (N, m) lifted by the internal force of the module docstring; no cable is
    lifted above f_max - ``cap_margin_n``."""
    f = np.asarray(tensions_n, dtype=float)
    n = f.shape[0]
    if (margin_n <= 0.0 and floor_n <= 0.0) or n < 3:
        return f
    a = np.abs(np.asarray(accels_mps2, dtype=float)).max(axis=1)
    base = robot.tension.f_min_fd_n + max(floor_n, 0.0)
    direction, worst = _internal_force_along(robot, np.asarray(poses, dtype=float))
    need_base = _lift_to(np.full(n, base), f, direction, worst)
    need = _lift_to(base + max(margin_n, 0.0) * np.clip(a / accel_ref_mps2, 0.0, 1.0), f, direction, worst)
    w = max(int(round(smoothing_s / period_s)), 1)
    lift = gaussian_smooth(running_max(need, 2 * w + 1), w)
    taper = np.minimum(1.0, np.minimum(np.arange(n), np.arange(n)[::-1]) / w)
    lift = np.maximum(lift * taper, need_base)
    lift = np.minimum(lift, _room(robot, f, direction, max(cap_margin_n, 0.0)))
    return f + lift[:, None] * direction
