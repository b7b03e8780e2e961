"""Homing from measured state: do the drives' absolute encoder positions agree with the pose the
controller is about to assume?

Servo drives on a CDPR carry absolute (multi-turn) encoders referenced once, at commissioning:
with the EE at a known reference pose and the cables just taut (zero tension), the drives read
``reference_counts``. From that reference the controller knows the offset between its model's
motor angle (xi l0) and the encoder counts; homing at a pose assumed to be the home pose gives an
offset of its own. If the two disagree by more than the cable-length tolerance, the EE is not
where the controller would assume it is (a restarted controller, a robot moved by hand, a
different drive): the controller must not enable. Pure numpy, no ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from corhda_kinematics.ik import inverse_kinematics
from corhda_kinematics.robot import RobotDescription

from .hce import homing_offsets
from .params import ControllerParams


@dataclass(frozen=True)
class HomingCheck:
    """Cable-length disagreement [m] between the homing offsets and the encoder reference."""

    deviation_m: np.ndarray          # (m,) (homing offset - reference offset) / xi, + = paid out more
    tolerance_m: float

    @property
    def ok(self) -> bool:
        return bool(np.all(np.abs(self.deviation_m) <= self.tolerance_m))

    def reason(self) -> str:
        i = int(np.argmax(np.abs(self.deviation_m)))
        return (f"the drives' encoders put cable {i + 1} {self.deviation_m[i] * 1e3:+.1f} mm from its length at "
                f"the assumed home pose (tolerance {self.tolerance_m * 1e3:.1f} mm): the EE is not at the home "
                "pose; not enabling (bring it there, or start the controller with home_pose where it is)")


def reference_offsets(robot: RobotDescription, params: ControllerParams, reference_pose,
                      reference_counts) -> np.ndarray:
    """Offsets (counts - xi l0) implied by the encoder reference: counts at the reference pose, taut at 0 N."""
    ik = inverse_kinematics(robot.geometry, np.asarray(reference_pose, dtype=float))
    counts = np.broadcast_to(np.asarray(reference_counts, dtype=float), (robot.num_cables,))
    return homing_offsets(robot, params, ik.lengths_m[0], counts, np.zeros(robot.num_cables))


def check_homing(robot: RobotDescription, offsets_counts, reference_offsets_counts,
                 tolerance_m: float) -> HomingCheck:
    counts_per_m = float(robot.winch.counts_per_m)
    dev = (np.asarray(offsets_counts, dtype=float) - np.asarray(reference_offsets_counts, dtype=float)) / counts_per_m
    return HomingCheck(dev, float(tolerance_m))
