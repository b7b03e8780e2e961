"""Robot description: YAML -> validated, immutable dataclasses.

One loader for every package. Values are SI (m, kg, N, s, rad) except encoder
counts. A bad file raises :class:`RobotDescriptionError` with one line naming the file, the
key path and what was expected (:data:`ROBOT_SCHEMA`, a :mod:`corhda_kinematics.schema` spec);
nothing is half-loaded.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from corhda_kinematics import schema
from corhda_kinematics.schema import Array, Choice, Int, ListOf, Map, Num, Value, Where

CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"


class RobotDescriptionError(ValueError):
    """A robot description file is malformed; the message names the key."""


def package_config_dir(package: str, source_dir: Path | None = None) -> Path:
    """``config/`` of a CORHDA package: ``source_dir`` (its source tree) when present, else
    ``<prefix>/share/<package>/config`` of an install."""
    if source_dir is not None and source_dir.is_dir():
        return source_dir
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(package)) / "config"
    except Exception as exc:  # pragma: no cover - only without source tree and index
        raise RobotDescriptionError(f"cannot locate {package}/config: {exc}") from exc


def config_dir() -> Path:
    """Directory of the packaged robot descriptions (source tree or install share/)."""
    return package_config_dir("corhda_kinematics", CONFIG_DIR)


@dataclass(frozen=True)
class Geometry:
    frame_anchors_m: np.ndarray          # (m, 3) A_0,i in O-xyz
    ee_anchors_m: np.ndarray             # (m, 3) b'_i in O'-x'y'z'
    pulley_radius_m: np.ndarray          # (m,)
    swivel_axis: np.ndarray              # (m, 3) j_fp,i, unit
    pulley_i_axis: np.ndarray            # (m, 3) i_fp,i, unit, normal to j_fp
    pulley_k_axis: np.ndarray            # (m, 3) k_fp,i = i_fp x j_fp
    cable_diameter_m: float
    drum_to_pulley_length_m: float
    pick_offset_m: np.ndarray            # (3,) P' in the EE frame
    frame_min_m: np.ndarray
    frame_max_m: np.ndarray


@dataclass(frozen=True)
class EndEffector:
    name: str
    mass_kg: float
    com_m: np.ndarray                    # (3,) d' from O' to G, EE frame
    inertia_kgm2: np.ndarray             # (3, 3) about G, EE frame
    payload_kg: float


@dataclass(frozen=True)
class TensionLimits:
    f_min_n: float
    f_min_fd_n: float
    f_max_n: float


@dataclass(frozen=True)
class CableModel:
    axial_stiffness_n: float
    damping_time_s: float


@dataclass(frozen=True)
class Winch:
    drum_radius_m: float
    inertia_kgm2: float
    encoder_counts_per_rev: int
    torque_nominal_nm: float
    torque_max_nm: float
    speed_max_rpm: float

    @property
    def counts_per_m(self) -> float:
        """Transmission ratio xi [count/m] (direct drive, L821)."""
        return self.encoder_counts_per_rev / (2.0 * math.pi * self.drum_radius_m)

    @property
    def counts_per_rad(self) -> float:
        return self.encoder_counts_per_rev / (2.0 * math.pi)

    @property
    def cable_speed_max_mps(self) -> float:
        """Eq. 4.2: v_max = 2 pi n_max / 60 * r_D."""
        return 2.0 * math.pi * self.speed_max_rpm / 60.0 * self.drum_radius_m


@dataclass(frozen=True)
class FrictionModel:
    v_low_mps: float
    v_high_mps: float
    positive: np.ndarray                 # (4,) c1p..c4p
    negative: np.ndarray                 # (4,) c1n..c4n


@dataclass(frozen=True)
class DriveModel:
    fe_per_torque_counts_per_nm: float
    velocity_gain: float
    position_gain_per_s: float


@dataclass(frozen=True)
class Box:
    min_m: np.ndarray
    max_m: np.ndarray


@dataclass(frozen=True)
class RobotDescription:
    name: str
    num_cables: int
    dof: int
    gravity_mps2: np.ndarray
    geometry: Geometry
    end_effectors: Mapping[str, EndEffector]
    default_ee: str
    tension: TensionLimits
    cable: CableModel
    winch: Winch
    friction: FrictionModel
    drive: DriveModel
    period_s: float                     # the drive cycle: one set-point per cable per period (1 ms, L739)
    bins: tuple[Box, ...]
    conveyor: tuple[Box, ...]
    home_pose: np.ndarray               # (6,) O' pose held at start-up / when idle
    assumptions: Mapping[str, str]
    source: str = ""
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def ee(self, name: str | None = None) -> EndEffector:
        key = name or self.default_ee
        if key not in self.end_effectors:
            raise RobotDescriptionError(
                f"{self.name}: unknown end-effector {key!r}; have {sorted(self.end_effectors)}"
            )
        return self.end_effectors[key]


# ----------------------------------------------------------------------------------------
# validation: the file's schema (corhda_kinematics.schema), then the checks across fields

#: largest payload (kg) a description (or a tool's --payload) may give an end-effector
MAX_PAYLOAD_KG = 50.0
#: +y is up: gravity must point along -y, within this tilt (a levelled frame) ...
GRAVITY_MAX_TILT_DEG = 5.0
#: ... with a magnitude of Earth's surface gravity (9.76-9.83 m/s^2; catches cm/s^2 or g units)
GRAVITY_RANGE_MPS2 = (9.7, 9.9)

_BOX = Map({"min": Array((3,)), "max": Array((3,))})
_POSITIVE = dict(lo=0.0, lo_open=True)
#: a robot description: every key, its type, shape and range. A key outside it (a typo, a stale key)
#: is rejected, never silently ignored; end-effector names are free; ``assumptions`` keys are dotted
#: key paths, checked by :func:`corhda_kinematics.schema.check_assumptions`. ``m`` is num_cables.
ROBOT_SCHEMA = Map({
    "schema_version": Choice((1,)),
    "name": Value(),
    "num_cables": Int(1, 16, dim="m"),
    "dof": Choice((1, 6), default=6),
    "gravity_mps2": Array((3,)),
    "geometry": Map({
        "frame_anchors_m": Array(("m", 3)),
        "ee_anchors_m": Array(("m", 3)),
        "pulley_radius_m": Array(("m",), lo=0.0, hi=0.5),
        "swivel_axis": Array(("m", 3)),
        "pulley_reference_point_m": Array((3,)),
        "cable_diameter_m": Num(0.0, 0.05, lo_open=True),
        "drum_to_pulley_length_m": Num(0.0, 20.0),
        "pick_offset_m": Array((3,)),
        "frame_box_m": _BOX,
    }),
    "end_effectors": Map({"default": Value()}, other=Map({
        "mass_kg": Num(0.0, 100.0, lo_open=True),
        "com_m": Array((3,)),
        "inertia_kgm2": Array((3, 3)),
        "payload_kg": Num(0.0, MAX_PAYLOAD_KG),
    })),
    "tension": Map({k: Num(**_POSITIVE) for k in ("f_min_n", "f_min_fd_n", "f_max_n")}),
    "cable": Map({"axial_stiffness_n": Num(1e2, 1e8), "damping_time_s": Num(0.0, 1.0)}),
    "winch": Map({
        "drum_radius_m": Num(0.0, 1.0, lo_open=True),
        "inertia_kgm2": Num(0.0, 1.0, lo_open=True),
        "encoder_counts_per_rev": Int(1),
        "torque_nominal_nm": Num(**_POSITIVE),
        "torque_max_nm": Num(**_POSITIVE),
        "speed_max_rpm": Num(**_POSITIVE),
    }),
    "friction": Map({"v_low_mps": Num(**_POSITIVE), "v_high_mps": Num(**_POSITIVE),
                     "positive": Array((4,)), "negative": Array((4,))}),
    "drive": Map({"fe_per_torque_counts_per_nm": Num(**_POSITIVE), "velocity_gain": Num(**_POSITIVE),
                  "position_gain_per_s": Num(**_POSITIVE), "period_s": Num(1e-5, 0.1)}),
    "task": Map({"home_pose": Array((6,)), "bins": ListOf(_BOX), "conveyor": ListOf(_BOX)}),
    "assumptions": Map(other=Value(), default={}),
})


def _unit_rows(a: np.ndarray, at: Where) -> np.ndarray:
    n = np.linalg.norm(a, axis=-1)
    if np.any(n < 1e-9):
        at.fail("zero-length direction")
    out = a / n[..., None]
    out.setflags(write=False)
    return out


def _box(b: Mapping[str, np.ndarray], at: Where) -> Box:
    if np.any(b["max"] <= b["min"]):
        at.fail("max must exceed min on every axis")
    return Box(b["min"], b["max"])


def _check_gravity(g: np.ndarray, at: Where) -> None:
    norm = float(np.linalg.norm(g))
    lo, hi = GRAVITY_RANGE_MPS2
    if not lo <= norm <= hi:
        at.fail(f"|g| = {norm:g} m/s^2 outside [{lo}, {hi}] (units are m/s^2)")
    tilt = math.degrees(math.acos(min(1.0, max(-1.0, -g[1] / norm))))
    if tilt > GRAVITY_MAX_TILT_DEG:
        at.fail(f"{g.tolist()} must point along -y (+y is up); it is {tilt:.1f} deg off"
                f" (at most {GRAVITY_MAX_TILT_DEG:g})")


def _check_distinct(points: np.ndarray, at: Where, tol_m: float) -> None:
    """Two cables on one anchor point (closer than ``tol_m``) are a duplicated table row."""
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    d[np.diag_indices(len(points))] = np.inf
    if np.any(d < tol_m):
        i, j = sorted(np.unravel_index(int(np.argmin(d)), d.shape))
        at.fail(f"cables {i + 1} and {j + 1} share an anchor point ({points[i].tolist()} and {points[j].tolist()}"
                f" are {d[i, j] * 1e3:.2f} mm apart, less than the cable diameter {tol_m * 1e3:g} mm)")


def parse_robot(raw: Mapping[str, Any], source: str = "<dict>") -> RobotDescription:
    """Validate a parsed YAML mapping and build the description (errors name ``source``, a file,
    unless it is ``<dict>``)."""
    top = Where(RobotDescriptionError, "" if source == "<dict>" else source)
    if isinstance(raw, Mapping):      # the version first: a newer file's keys are not typos
        ROBOT_SCHEMA.fields["schema_version"].check(raw.get("schema_version"), top.key("schema_version"))
    v = ROBOT_SCHEMA.check(raw, top)
    m = v["num_cables"]
    gravity = v["gravity_mps2"]
    _check_gravity(gravity, top.key("gravity_mps2"))

    g, at = v["geometry"], top.key("geometry")
    frame, ee_pts = g["frame_anchors_m"], g["ee_anchors_m"]
    swivel = _unit_rows(g["swivel_axis"], at.key("swivel_axis"))
    towards = g["pulley_reference_point_m"][None, :] - frame
    towards = towards - np.sum(towards * swivel, axis=1, keepdims=True) * swivel
    if np.any(np.linalg.norm(towards, axis=1) < 1e-9):
        at.key("pulley_reference_point_m").fail("lies on a swivel axis")
    i_fp = _unit_rows(towards, at.key("pulley_reference_point_m"))
    k_fp = np.cross(i_fp, swivel)
    k_fp.setflags(write=False)
    frame_box = _box(g["frame_box_m"], at.key("frame_box_m"))
    diameter = g["cable_diameter_m"]
    _check_distinct(frame, at.key("frame_anchors_m"), diameter)
    _check_distinct(ee_pts, at.key("ee_anchors_m"), diameter)
    geometry = Geometry(
        frame_anchors_m=frame,
        ee_anchors_m=ee_pts,
        pulley_radius_m=g["pulley_radius_m"],
        swivel_axis=swivel,
        pulley_i_axis=i_fp,
        pulley_k_axis=k_fp,
        cable_diameter_m=diameter,
        drum_to_pulley_length_m=g["drum_to_pulley_length_m"],
        pick_offset_m=g["pick_offset_m"],
        frame_min_m=frame_box.min_m,
        frame_max_m=frame_box.max_m,
    )

    ees_raw = dict(v["end_effectors"])
    default_ee = str(ees_raw.pop("default"))
    ees: dict[str, EndEffector] = {}
    for key, e in ees_raw.items():
        at = top.key("end_effectors").key(key).key("inertia_kgm2")
        inertia = e["inertia_kgm2"]
        if not np.allclose(inertia, inertia.T, atol=1e-12):
            at.fail("not symmetric")
        if np.min(np.linalg.eigvalsh(inertia)) <= 0.0:
            at.fail("not positive definite")
        ees[key] = EndEffector(name=key, mass_kg=e["mass_kg"], com_m=e["com_m"], inertia_kgm2=inertia,
                               payload_kg=e["payload_kg"])
    if default_ee not in ees:
        top.key("end_effectors.default").fail(f"{default_ee!r} is not defined; have {sorted(map(str, ees))}")

    tension = TensionLimits(**v["tension"])
    if not tension.f_min_n <= tension.f_min_fd_n < tension.f_max_n:
        top.key("tension").fail("need f_min_n <= f_min_fd_n < f_max_n")
    cable = CableModel(**v["cable"])
    winch = Winch(**v["winch"])
    if winch.torque_max_nm < winch.torque_nominal_nm:
        top.key("winch.torque_max_nm").fail("below torque_nominal_nm")
    friction = FrictionModel(**v["friction"])
    if friction.v_high_mps <= friction.v_low_mps:
        top.key("friction.v_high_mps").fail("must exceed v_low_mps")
    d = dict(v["drive"])
    period_s = d.pop("period_s")
    drive = DriveModel(**d)

    task, at = v["task"], top.key("task")
    bins = tuple(_box(b, at.key("bins").index(i)) for i, b in enumerate(task["bins"]))
    conv = tuple(_box(b, at.key("conveyor").index(i)) for i, b in enumerate(task["conveyor"]))
    home = task["home_pose"]
    if np.any(home[:3] < frame_box.min_m) or np.any(home[:3] > frame_box.max_m):
        at.key("home_pose").fail("position outside geometry.frame_box_m")

    assumptions = schema.check_assumptions(raw, top)

    return RobotDescription(
        name=str(v["name"]),
        num_cables=m,
        dof=int(v["dof"]),
        gravity_mps2=gravity,
        geometry=geometry,
        end_effectors=ees,
        default_ee=default_ee,
        tension=tension,
        cable=cable,
        winch=winch,
        friction=friction,
        drive=drive,
        period_s=period_s,
        bins=bins,
        conveyor=conv,
        home_pose=home,
        assumptions=assumptions,
        source=source,
        raw=raw,
    )


def resolve_robot_path(name_or_path: str | os.PathLike[str]) -> Path:
    """A packaged name ('corhda', 'bench2') or a path to a YAML file."""
    s = str(name_or_path)
    if s.endswith((".yaml", ".yml")) or os.sep in s:
        return Path(s)
    return config_dir() / f"{s}.yaml"


def load_robot(name_or_path: str | os.PathLike[str] = "corhda") -> RobotDescription:
    """Load and validate a robot description (packaged name or file path), or an overlay of one
    (a file with ``overlay_of``: see :func:`apply_overlay`)."""
    path = resolve_robot_path(name_or_path)
    raw = schema.read_yaml(path, "robot description", RobotDescriptionError)
    if isinstance(raw, Mapping) and "overlay_of" in raw:
        raw = apply_overlay(raw, path)
    return parse_robot(raw, source=str(path))


#: a robot-description overlay: the base and the overrides; ``uncertainty``, ``identification``
#: and ``description`` are documentation for the reader
OVERLAY_SCHEMA = Map({
    "schema_version": Choice((1,)),
    "overlay_of": Value(),
    "overrides": Map(other=Value(), default={}),
    "uncertainty": Value(default=None),
    "identification": Value(default=None),
    "description": Value(default=None),
})


def apply_overlay(overlay: Mapping[str, Any], path: Path) -> dict[str, Any]:
    """A robot-description overlay (e.g. ``corhda commission --out calibrated.yaml``): the base
    description named by ``overlay_of`` (packaged name, or a path relative to the overlay) with
    ``overrides`` deep-merged into it; every overridden key must exist in the base (same keys and
    units). ``uncertainty`` and ``identification`` are documentation for the reader."""
    top = Where(RobotDescriptionError, str(path))
    v = OVERLAY_SCHEMA.check(overlay, top)
    base_name = str(v["overlay_of"])
    base_path = resolve_robot_path(base_name)
    if base_path != config_dir() / f"{base_name}.yaml" and not base_path.is_absolute():
        base_path = path.parent / base_path
    try:
        base = yaml.safe_load(base_path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        top.key("overlay_of").fail(f"{base_name!r}: cannot load {base_path}: {exc}")
    if isinstance(base, Mapping) and "overlay_of" in base:
        top.key("overlay_of").fail(f"{base_name!r} is itself an overlay")
    return schema.merge_overrides(base, overlay.get("overrides"), top.key("overrides"),
                                  f"the robot description {base_name!r}")
