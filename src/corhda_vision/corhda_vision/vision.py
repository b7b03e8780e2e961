"""Vision stand-in: pick poses of the pick point P, sampled in the bins or read from a file.

Pure library (no rclpy). A pose is (position (3,), quaternion (4,) [x, y, z, w]) in the fixed
frame. Tilts: the EE y' axis is tilted by psi <= max_tilt_rad about a horizontal axis at a
uniformly random azimuth (the cone of thesis section 4.2).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from corhda_kinematics import schema
from corhda_kinematics.quaternion import quaternion_from_axis_angle
from corhda_kinematics.robot import RobotDescription


class PickSourceError(ValueError):
    pass


#: one pick of a YAML pick-pose file: position [m], orientation [x, y, z, w] (default: none)
PICK = schema.Map({"position": schema.Array((3,)), "orientation": schema.Array((4,), default=[0.0, 0.0, 0.0, 1.0])})
#: a YAML pick-pose file: a list of picks, or a mapping with ``picks``
PICK_FILE = schema.AnyOf(schema.ListOf(PICK), schema.Map({"picks": schema.ListOf(PICK)}))


@dataclass(frozen=True)
class PickPoses:
    positions_m: np.ndarray     # (n, 3)
    quaternions: np.ndarray     # (n, 4) [x, y, z, w]

    def __len__(self) -> int:
        return int(self.positions_m.shape[0])


def sample_pick_poses(robot: RobotDescription, count: int, seed: int = 0, max_tilt_rad: float = 0.0,
                      margin_m: float = 0.02) -> PickPoses:
    """Uniform pick points inside the bins (shrunk by margin_m), tilted inside a cone."""
    if not robot.bins:
        raise PickSourceError(f"robot '{robot.name}' has no task.bins to sample pick poses in")
    if count < 0 or not math.isfinite(max_tilt_rad) or not 0.0 <= max_tilt_rad < math.pi / 2:
        raise PickSourceError("count must be >= 0 and max_tilt_rad in [0, pi/2)")
    rng = np.random.default_rng(seed)
    lo = np.array([b.min_m + margin_m for b in robot.bins])
    hi = np.array([b.max_m - margin_m for b in robot.bins])
    if np.any(hi <= lo):
        raise PickSourceError(f"margin_m={margin_m} leaves no room inside the bins")
    vol = np.prod(hi - lo, axis=1)
    which = rng.choice(len(robot.bins), size=count, p=vol / vol.sum())
    pos = lo[which] + rng.random((count, 3)) * (hi[which] - lo[which])
    beta = rng.random(count) * 2.0 * math.pi
    # uniform over the spherical cap of half-angle max_tilt
    cos_psi = 1.0 - rng.random(count) * (1.0 - math.cos(max_tilt_rad))
    psi = np.arccos(np.clip(cos_psi, -1.0, 1.0))
    axis = np.stack([np.cos(beta), np.zeros(count), np.sin(beta)], axis=1)
    quat = quaternion_from_axis_angle(axis, psi)
    return PickPoses(pos, quat)


def _poses_from_rows(rows: list[list[float]], where: str) -> PickPoses:
    pos, quat = [], []
    for k, row in enumerate(rows):
        if len(row) not in (3, 7):
            raise PickSourceError(f"{where}: row {k + 1} has {len(row)} values; need x y z [qx qy qz qw]")
        vals = np.asarray(row, dtype=float)
        if not np.all(np.isfinite(vals)):
            raise PickSourceError(f"{where}: row {k + 1} has non-finite values")
        pos.append(vals[:3])
        q = vals[3:] if len(row) == 7 else np.array([0.0, 0.0, 0.0, 1.0])
        n = np.linalg.norm(q)
        if n < 1e-6:
            raise PickSourceError(f"{where}: row {k + 1} has a zero quaternion")
        quat.append(q / n)
    if not pos:
        raise PickSourceError(f"{where}: no pick poses")
    return PickPoses(np.array(pos), np.array(quat))


def read_pick_file(path: str | Path) -> PickPoses:
    """CSV (x,y,z[,qx,qy,qz,qw] per row, optional header) or YAML (:data:`PICK_FILE`: a list of
    {position, orientation}, or a mapping with ``picks``; one-line errors naming the key path)."""
    p = Path(path)
    if not p.is_file():
        raise PickSourceError(f"pick pose file not found: {p}")
    if p.suffix in (".yaml", ".yml"):
        data = schema.check(PICK_FILE, schema.read_yaml(p, "pick pose file", PickSourceError), PickSourceError, str(p))
        picks = data["picks"] if isinstance(data, dict) else data
        return _poses_from_rows([[*pk["position"], *pk["orientation"]] for pk in picks], str(p))
    rows = []
    with p.open(newline="") as fh:
        for k, rec in enumerate(csv.reader(fh)):
            if not rec or rec[0].strip().startswith("#"):
                continue
            try:
                rows.append([float(x) for x in rec])
            except ValueError:
                if k == 0:  # header
                    continue
                raise PickSourceError(f"{p}: line {k + 1} is not numeric: {rec}") from None
    return _poses_from_rows(rows, str(p))
