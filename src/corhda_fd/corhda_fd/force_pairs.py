"""The force-controlled cable pairs of a robot (thesis section 3.4, Fig. 3.14): a parameter of
the force distribution and of the controller, not of the robot description.

One file per robot, ``corhda_fd/config/<robot name>.yaml`` (key ``force_pairs``): which cables
the hybrid controller force-controls, and on which side of the split plane. The FD node and the
controller declare them as ROS parameters ``force_pairs.*`` whose defaults come from this file
(:mod:`corhda_fd.force_pair_parameters`); library harnesses load the same file. A bad file or
value raises :class:`ForcePairsError` naming the key; nothing is half-loaded.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from corhda_kinematics import schema
from corhda_kinematics.robot import package_config_dir

CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"
AXES = "xyz"


class ForcePairsError(ValueError):
    """Bad force-pair configuration (the message names the key)."""


@dataclass(frozen=True)
class ForcePairs:
    pairs: tuple[tuple[int, ...], ...]   # 1-based cable numbers
    split_axis: int                      # 0, 1, 2 for x, y, z
    split_m: float
    hysteresis_m: float
    low_side_pair: tuple[int, ...]


def make_force_pairs(pairs: Sequence[Sequence[int]], split_axis: str, split_m: float, hysteresis_m: float,
                     low_side_pair: Sequence[int], num_cables: int, where: str = "force_pairs") -> ForcePairs:
    """Validated :class:`ForcePairs` (``split_axis`` "x", "y" or "z"; cables 1-based)."""
    try:
        prs = tuple(tuple(int(i) for i in pr) for pr in pairs)
        low = tuple(int(i) for i in low_side_pair)
    except (TypeError, ValueError) as exc:
        raise ForcePairsError(f"{where}.pairs: expected lists of cable numbers: {exc}") from exc
    if not prs or len({len(p) for p in prs}) != 1 or not prs[0]:
        raise ForcePairsError(f"{where}.pairs: expected non-empty pairs of one size, got {prs}")
    for pr in prs:
        if any(not 1 <= i <= num_cables for i in pr) or len(set(pr)) != len(pr):
            raise ForcePairsError(f"{where}.pairs: distinct cable numbers in 1..{num_cables} expected, got {pr}")
    if not isinstance(split_axis, str) or split_axis not in ("x", "y", "z"):
        raise ForcePairsError(f"{where}.split_axis: expected x, y or z, got {split_axis!r}")
    if low not in prs:
        raise ForcePairsError(f"{where}.low_side_pair: {low} is not one of the pairs {prs}")
    values = {}
    for key, v in (("split_m", split_m), ("hysteresis_m", hysteresis_m)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v != v or abs(v) > 100.0:
            raise ForcePairsError(f"{where}.{key}: expected a finite length in m, got {v!r}")
        values[key] = float(v)
    if not 0.0 <= values["hysteresis_m"] <= 1.0:
        raise ForcePairsError(f"{where}.hysteresis_m: expected 0..1 m, got {hysteresis_m!r}")
    return ForcePairs(prs, AXES.index(split_axis), values["split_m"], values["hysteresis_m"], low)


#: a force-pair file; the values are :func:`make_force_pairs`'s to check (the ROS parameters' rules too)
FILE = schema.Map({
    "schema_version": schema.Choice((1,)),
    "robot": schema.Str(default=""),
    "force_pairs": schema.Map({k: schema.Value() for k in ("pairs", "split_axis", "split_m", "hysteresis_m",
                                                           "low_side_pair")}, exact=True),
    "assumptions": schema.Value(default=None),
})


def parse_force_pairs(raw: Any, num_cables: int, source: str = "<dict>") -> ForcePairs:
    """A parsed force-pair file (schema_version 1, ``force_pairs``, ``assumptions``); a bad one
    raises a one-line ForcePairsError naming the file and the key path."""
    fp = schema.check(FILE, raw, ForcePairsError, source)["force_pairs"]
    schema.check_assumptions(raw, schema.Where(ForcePairsError, source))
    return make_force_pairs(**fp, num_cables=num_cables, where=f"{source}: force_pairs")


def force_pairs_path(robot_name: str) -> Path:
    return package_config_dir("corhda_fd", CONFIG_DIR) / f"{robot_name}.yaml"


@functools.lru_cache(maxsize=16)
def _load(path: Path, num_cables: int) -> ForcePairs:
    return parse_force_pairs(schema.read_yaml(path, "force-pair file", ForcePairsError), num_cables, str(path))


def load_force_pairs(robot: Any, path: str | Path | None = None) -> ForcePairs:
    """The force pairs of ``robot`` (a RobotDescription): ``path``, or the packaged file of the
    robot's name."""
    p = Path(path) if path else force_pairs_path(robot.name)
    if not path and not p.is_file():
        raise ForcePairsError(f"robot {robot.name!r}: no force-pair file {p} (give one: parameter "
                              "force_pairs_file)")
    return _load(p, int(robot.num_cables))
