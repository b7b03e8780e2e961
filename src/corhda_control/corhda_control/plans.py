"""Plan assembly: the one path from a planned EE motion to what the controller executes.

The ROS graph does it in three nodes; everything that runs in process (the lockstep harness,
validation, robustness, tests, benches) calls :func:`assemble_plan`, which chains the same
library calls in the same order:

1. cable profiles l, l_dot, l_ddot (``corhda_kinematics.planner.cable_profiles``, trajectory_node);
2. the force distribution along the motion (``corhda_fd.force_distribution.plan_distribution``)
   and the force-controlled pair per sample with hysteresis, continuing from the previous
   plan (``corhda_fd.pair_selection.PairSelector.select``), force_distribution_node;
3. the two halves the controller executes (:func:`executable_plan`, hybrid_controller).

:func:`hold_tensions` is the hold FD of every hold pose and :func:`hold_reference` the whole
hold (lengths, FD, pair), for the node and the harness alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from corhda_fd.force_distribution import FDResult, hold_distribution, plan_distribution
from corhda_fd.pair_selection import PairSelector
from corhda_kinematics.ik import inverse_kinematics
from corhda_kinematics.planner import cable_profiles
from corhda_kinematics.robot import RobotDescription

from .executor import ForcePlan, PlanError, TrajectoryPlan


class PlanAssemblyError(ValueError):
    """A motion that cannot become an executable plan (the message says why)."""


def hold_tensions(robot: RobotDescription, ee: str | None, pose) -> np.ndarray:
    """Hold FD at ``pose`` (gravity only, corhda_fd.hold_distribution): (m,) tensions [N]."""
    fd = hold_distribution(robot, ee, np.asarray(pose, dtype=float))
    if not fd.all_feasible:
        raise PlanAssemblyError(f"hold pose not force-feasible: {fd.summary()}")
    return fd.tensions_n[0]


@dataclass(frozen=True)
class HoldReference:
    """What the controller holds at a pose at rest: IK lengths, hold FD, FC pair (mask and pair)."""

    pose: np.ndarray
    lengths_m: np.ndarray
    tensions_n: np.ndarray
    fc_mask: np.ndarray
    pair: tuple[int, int]


def hold_reference(robot: RobotDescription, ee: str | None, selector: PairSelector, pose,
                   initial_pair: tuple[int, int] | None = None) -> HoldReference:
    """The hold at ``pose``: ``ControllerCore.set_hold(r.pose, r.lengths_m, r.tensions_n, r.fc_mask)``."""
    pose = np.asarray(pose, dtype=float).reshape(6)
    lengths = inverse_kinematics(robot.geometry, pose).lengths_m[0]
    pair = selector.select(pose[None], initial=initial_pair)[0]
    return HoldReference(pose, lengths, hold_tensions(robot, ee, pose), fc_mask_from_cables(pair, robot.num_cables),
                         (int(pair[0]), int(pair[1])))


def fc_mask_from_cables(fc_cables, num_cables: int) -> np.ndarray:
    """1-based force-controlled pairs, (N, 2) or (2,), -> (N, m) or (m,) boolean mask."""
    fc = np.asarray(fc_cables, dtype=int)
    pairs = fc.reshape(-1, fc.shape[-1]) if fc.ndim else fc.reshape(1, 1)
    if np.any(pairs < 1) or np.any(pairs > num_cables):
        raise PlanError(f"fc_cables: cable numbers must be in 1..{num_cables}")
    mask = np.zeros((pairs.shape[0], num_cables), dtype=bool)
    rows = np.repeat(np.arange(pairs.shape[0]), pairs.shape[1])
    mask[rows, pairs.reshape(-1) - 1] = True
    return mask if fc.ndim > 1 else mask[0]


def executable_plan(plan_id: str, poses, lengths_m, rates_mps, accels_mps2, tensions_n, feasible, fc_cables,
                    reason: str = "", fc_mask=None) -> tuple[TrajectoryPlan, ForcePlan]:
    """The trajectory and force halves of a plan from its arrays (fc_cables: (N, 2) 1-based
    pairs; or None with ``fc_mask`` (N, m) given directly, e.g. the two-winch bench)."""
    lengths = np.asarray(lengths_m, dtype=float)
    if lengths.ndim != 2:
        raise PlanError(f"lengths_m: expected (N, m), got shape {lengths.shape}")
    traj = TrajectoryPlan.build(plan_id, poses, lengths, rates_mps, accels_mps2)
    mask = fc_mask if fc_cables is None else fc_mask_from_cables(fc_cables, lengths.shape[1])
    force = ForcePlan.build(plan_id, tensions_n, feasible, mask, reason)
    return traj, force


@dataclass(frozen=True)
class BuiltPlan:
    """A motion turned into the two halves the controller executes, plus the FD result."""

    trajectory: TrajectoryPlan
    force: ForcePlan
    fd: FDResult
    fc_cables: np.ndarray         # (N, 2) 1-based force-controlled pair per sample

    @property
    def last_pair(self) -> tuple[int, int]:
        return int(self.fc_cables[-1, 0]), int(self.fc_cables[-1, 1])


def cable_motion(robot: RobotDescription, poses, twist, accel):
    """Cable lengths, rates and accelerations of an O' motion (trajectory_node's cable_profiles)."""
    pose = np.asarray(poses, dtype=float)
    motion = SimpleNamespace(pose=pose, twist=np.asarray(twist, dtype=float), accel=np.asarray(accel, dtype=float),
                             num_samples=int(pose.shape[0]))
    return cable_profiles(motion, robot.geometry)


def assemble_plan(robot: RobotDescription, plan_id: str, poses, twist, accel, *, ee: str | None,
                  selector: PairSelector, initial_pair: tuple[int, int] | None = None,
                  f_min_n: float | None = None, payload_kg: float | None = None,
                  method: str = "min_norm") -> BuiltPlan:
    """What trajectory_node, force_distribution_node and hybrid_controller compute for one
    planned motion (module docstring): poses, twist, accel (N, 6) of O' at the control period."""
    poses, twist, accel = (np.asarray(a, dtype=float) for a in (poses, twist, accel))
    prof = cable_motion(robot, poses, twist, accel)
    fd = plan_distribution(robot, poses, twist, accel, ee=ee, payload_kg=payload_kg, method=method, f_min=f_min_n)
    pairs = selector.select(poses, initial=initial_pair)
    tensions = np.where(np.isfinite(fd.tensions_n), fd.tensions_n, 0.0)
    reason = "" if fd.all_feasible else fd.summary()
    traj, force = executable_plan(plan_id, poses, prof.lengths_m, prof.rates_mps, prof.accels_mps2,
                                  tensions, fd.feasible, pairs, reason)
    return BuiltPlan(traj, force, fd, pairs)
