"""Robot description: YAML -> validated, immutable dataclasses.

One loader for every package. Values are SI (m, kg, N, s, rad) except encoder
counts. A bad file raises :class:`RobotDescriptionError` naming the offending key;
nothing is half-loaded.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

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
# validation helpers


def _get(d: Mapping[str, Any], key: str, path: str) -> Any:
    if not isinstance(d, Mapping):
        raise RobotDescriptionError(f"{path}: expected a mapping")
    if key not in d:
        raise RobotDescriptionError(f"{path + '.' if path else ''}{key}: missing")
    return d[key]


def _num(d: Mapping[str, Any], key: str, path: str, lo: float | None = None,
         hi: float | None = None, lo_open: bool = False) -> float:
    full = f"{path + '.' if path else ''}{key}"
    v = _get(d, key, path)
    if isinstance(v, str):  # PyYAML reads "1.0e5" (no exponent sign) as a string
        try:
            v = float(v)
        except ValueError:
            raise RobotDescriptionError(f"{full}: expected a number, got {v!r}") from None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise RobotDescriptionError(f"{full}: expected a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise RobotDescriptionError(f"{full}: not finite")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise RobotDescriptionError(f"{full}: {v} below the allowed range ({'>' if lo_open else '>='} {lo})")
    if hi is not None and v > hi:
        raise RobotDescriptionError(f"{full}: {v} above the allowed range (<= {hi})")
    return v


def _arr(d: Mapping[str, Any], key: str, path: str, shape: tuple[int, ...]) -> np.ndarray:
    full = f"{path + '.' if path else ''}{key}"
    v = _get(d, key, path)
    if isinstance(v, (str, bool)):
        raise RobotDescriptionError(f"{full}: expected an array, got {v!r}")
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise RobotDescriptionError(f"{full}: not a numeric array ({exc})") from exc
    if a.shape != shape:
        raise RobotDescriptionError(f"{full}: shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        raise RobotDescriptionError(f"{full}: contains non-finite values")
    a.setflags(write=False)
    return a


def _unit_rows(a: np.ndarray, full: str) -> np.ndarray:
    n = np.linalg.norm(a, axis=-1)
    if np.any(n < 1e-9):
        raise RobotDescriptionError(f"{full}: zero-length direction")
    out = a / n[..., None]
    out.setflags(write=False)
    return out


def _box(d: Mapping[str, Any], path: str) -> Box:
    lo = _arr(d, "min", path, (3,))
    hi = _arr(d, "max", path, (3,))
    if np.any(hi <= lo):
        raise RobotDescriptionError(f"{path}: max must exceed min on every axis")
    return Box(lo, hi)


def check_assumptions(raw: Mapping[str, Any], error: type[ValueError] = RobotDescriptionError) -> dict[str, str]:
    """The ``assumptions`` of a configuration file: each names an existing dotted key path and
    gives a reason (raises ``error`` naming the first bad one)."""
    assumptions = dict(raw.get("assumptions") or {})
    for key, reason in assumptions.items():
        if not has_key_path(raw, key):
            raise error(f"assumptions.{key}: names a key that does not exist")
        if not isinstance(reason, str) or not reason.strip():
            raise error(f"assumptions.{key}: needs a reason")
    return assumptions


def has_key_path(raw: Mapping[str, Any], dotted: str) -> bool:
    node: Any = raw
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False
        node = node[part]
    return True


#: the keys a robot description may have (None: a leaf; "*": any name, e.g. an end-effector;
#: a list: a list of such mappings). A key outside it (a typo, a stale key) is rejected, never
#: silently ignored; ``assumptions`` keys are dotted key paths, checked separately.
ROBOT_SCHEMA: dict[str, Any] = {
    "schema_version": None, "name": None, "num_cables": None, "dof": None, "gravity_mps2": None,
    "geometry": {
        "frame_anchors_m": None, "ee_anchors_m": None, "pulley_radius_m": None, "swivel_axis": None,
        "pulley_reference_point_m": None, "cable_diameter_m": None, "drum_to_pulley_length_m": None,
        "pick_offset_m": None, "frame_box_m": {"min": None, "max": None},
    },
    "end_effectors": {"default": None, "*": {"mass_kg": None, "com_m": None, "inertia_kgm2": None,
                                             "payload_kg": None}},
    "tension": {"f_min_n": None, "f_min_fd_n": None, "f_max_n": None},
    "cable": {"axial_stiffness_n": None, "damping_time_s": None},
    "winch": {"drum_radius_m": None, "inertia_kgm2": None, "encoder_counts_per_rev": None,
              "torque_nominal_nm": None, "torque_max_nm": None, "speed_max_rpm": None},
    "friction": {"v_low_mps": None, "v_high_mps": None, "positive": None, "negative": None},
    "drive": {"fe_per_torque_counts_per_nm": None, "velocity_gain": None, "position_gain_per_s": None,
              "period_s": None},
    "task": {"home_pose": None, "bins": [{"min": None, "max": None}], "conveyor": [{"min": None, "max": None}]},
    "assumptions": "*paths",
}
#: largest payload (kg) a description (or a tool's --payload) may give an end-effector
MAX_PAYLOAD_KG = 50.0
#: +y is up: gravity must point along -y, within this tilt (a levelled frame) ...
GRAVITY_MAX_TILT_DEG = 5.0
#: ... with a magnitude of Earth's surface gravity (9.76-9.83 m/s^2; catches cm/s^2 or g units)
GRAVITY_RANGE_MPS2 = (9.7, 9.9)


def check_keys(node: Any, schema: Any, path: str = "") -> None:
    """Reject the first key of ``node`` that ``schema`` (:data:`ROBOT_SCHEMA`) does not allow."""
    if schema is None or isinstance(schema, str) or not isinstance(node, (Mapping, list)):
        return          # leaves, free sections and wrong types (reported by the value checks)
    if isinstance(schema, list):
        for i, item in enumerate(node if isinstance(node, list) else []):
            check_keys(item, schema[0], f"{path}[{i}]")
        return
    if not isinstance(node, Mapping):
        return
    for key, value in node.items():
        full = f"{path}.{key}" if path else str(key)
        if key in schema:
            check_keys(value, schema[key], full)
        elif "*" in schema:
            check_keys(value, schema["*"], full)
        else:
            raise RobotDescriptionError(f"{full}: unknown key; allowed here: {', '.join(sorted(schema))}")


def _check_gravity(g: np.ndarray) -> None:
    norm = float(np.linalg.norm(g))
    lo, hi = GRAVITY_RANGE_MPS2
    if not lo <= norm <= hi:
        raise RobotDescriptionError(f"gravity_mps2: |g| = {norm:g} m/s^2 outside [{lo}, {hi}] (units are m/s^2)")
    tilt = math.degrees(math.acos(min(1.0, max(-1.0, -g[1] / norm))))
    if tilt > GRAVITY_MAX_TILT_DEG:
        raise RobotDescriptionError(
            f"gravity_mps2: {g.tolist()} must point along -y (+y is up); it is {tilt:.1f} deg off"
            f" (at most {GRAVITY_MAX_TILT_DEG:g})"
        )


def _check_distinct(points: np.ndarray, full: str, tol_m: float) -> None:
    """Two cables on one anchor point (closer than ``tol_m``) are a duplicated table row."""
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)
    d[np.diag_indices(len(points))] = np.inf
    if np.any(d < tol_m):
        i, j = sorted(np.unravel_index(int(np.argmin(d)), d.shape))
        raise RobotDescriptionError(
            f"{full}: cables {i + 1} and {j + 1} share an anchor point ({points[i].tolist()} and {points[j].tolist()}"
            f" are {d[i, j] * 1e3:.2f} mm apart, less than the cable diameter {tol_m * 1e3:g} mm)"
        )


def parse_robot(raw: Mapping[str, Any], source: str = "<dict>") -> RobotDescription:
    """Validate a parsed YAML mapping and build the description."""
    if not isinstance(raw, Mapping):
        raise RobotDescriptionError(f"{source}: top level must be a mapping")
    if raw.get("schema_version") != 1:
        raise RobotDescriptionError(f"schema_version: expected 1, got {raw.get('schema_version')!r}")
    check_keys(raw, ROBOT_SCHEMA)
    name = str(_get(raw, "name", ""))
    m = _get(raw, "num_cables", "")
    if isinstance(m, bool) or not isinstance(m, int) or not 1 <= m <= 16:
        raise RobotDescriptionError(f"num_cables: expected an integer in [1, 16], got {m!r}")
    dof = raw.get("dof", 6)
    if dof not in (1, 6):
        raise RobotDescriptionError(f"dof: expected 1 or 6, got {dof!r}")
    gravity = _arr(raw, "gravity_mps2", "", (3,))
    _check_gravity(gravity)

    g = _get(raw, "geometry", "")
    p = "geometry"
    frame = _arr(g, "frame_anchors_m", p, (m, 3))
    ee_pts = _arr(g, "ee_anchors_m", p, (m, 3))
    radius = _arr(g, "pulley_radius_m", p, (m,))
    if np.any(radius < 0.0) or np.any(radius > 0.5):
        raise RobotDescriptionError(f"{p}.pulley_radius_m: values must lie in [0, 0.5] m")
    swivel = _unit_rows(_arr(g, "swivel_axis", p, (m, 3)), f"{p}.swivel_axis")
    ref = _arr(g, "pulley_reference_point_m", p, (3,))
    towards = ref[None, :] - frame
    towards = towards - np.sum(towards * swivel, axis=1, keepdims=True) * swivel
    if np.any(np.linalg.norm(towards, axis=1) < 1e-9):
        raise RobotDescriptionError(f"{p}.pulley_reference_point_m: lies on a swivel axis")
    i_fp = _unit_rows(towards, f"{p}.pulley_reference_point_m")
    k_fp = np.cross(i_fp, swivel)
    k_fp.setflags(write=False)
    frame_box = _box(_get(g, "frame_box_m", p), f"{p}.frame_box_m")
    diameter = _num(g, "cable_diameter_m", p, 0.0, 0.05, lo_open=True)
    _check_distinct(frame, f"{p}.frame_anchors_m", diameter)
    _check_distinct(ee_pts, f"{p}.ee_anchors_m", diameter)
    geometry = Geometry(
        frame_anchors_m=frame,
        ee_anchors_m=ee_pts,
        pulley_radius_m=radius,
        swivel_axis=swivel,
        pulley_i_axis=i_fp,
        pulley_k_axis=k_fp,
        cable_diameter_m=diameter,
        drum_to_pulley_length_m=_num(g, "drum_to_pulley_length_m", p, 0.0, 20.0),
        pick_offset_m=_arr(g, "pick_offset_m", p, (3,)),
        frame_min_m=frame_box.min_m,
        frame_max_m=frame_box.max_m,
    )

    ees_raw = _get(raw, "end_effectors", "")
    default_ee = str(_get(ees_raw, "default", "end_effectors"))
    ees: dict[str, EndEffector] = {}
    for key, e in ees_raw.items():
        if key == "default":
            continue
        ep = f"end_effectors.{key}"
        inertia = _arr(e, "inertia_kgm2", ep, (3, 3))
        if not np.allclose(inertia, inertia.T, atol=1e-12):
            raise RobotDescriptionError(f"{ep}.inertia_kgm2: not symmetric")
        if np.min(np.linalg.eigvalsh(inertia)) <= 0.0:
            raise RobotDescriptionError(f"{ep}.inertia_kgm2: not positive definite")
        ees[key] = EndEffector(
            name=key,
            mass_kg=_num(e, "mass_kg", ep, 0.0, 100.0, lo_open=True),
            com_m=_arr(e, "com_m", ep, (3,)),
            inertia_kgm2=inertia,
            payload_kg=_num(e, "payload_kg", ep, 0.0, MAX_PAYLOAD_KG),
        )
    if default_ee not in ees:
        raise RobotDescriptionError(f"end_effectors.default: {default_ee!r} is not defined")

    t = _get(raw, "tension", "")
    tension = TensionLimits(
        f_min_n=_num(t, "f_min_n", "tension", 0.0, lo_open=True),
        f_min_fd_n=_num(t, "f_min_fd_n", "tension", 0.0, lo_open=True),
        f_max_n=_num(t, "f_max_n", "tension", 0.0, lo_open=True),
    )
    if not tension.f_min_n <= tension.f_min_fd_n < tension.f_max_n:
        raise RobotDescriptionError("tension: need f_min_n <= f_min_fd_n < f_max_n")

    c = _get(raw, "cable", "")
    cable = CableModel(
        axial_stiffness_n=_num(c, "axial_stiffness_n", "cable", 1e2, 1e8),
        damping_time_s=_num(c, "damping_time_s", "cable", 0.0, 1.0),
    )

    w = _get(raw, "winch", "")
    cpr = _get(w, "encoder_counts_per_rev", "winch")
    if isinstance(cpr, bool) or not isinstance(cpr, int) or cpr < 1:
        raise RobotDescriptionError(f"winch.encoder_counts_per_rev: expected a positive integer, got {cpr!r}")
    winch = Winch(
        drum_radius_m=_num(w, "drum_radius_m", "winch", 0.0, 1.0, lo_open=True),
        inertia_kgm2=_num(w, "inertia_kgm2", "winch", 0.0, 1.0, lo_open=True),
        encoder_counts_per_rev=cpr,
        torque_nominal_nm=_num(w, "torque_nominal_nm", "winch", 0.0, lo_open=True),
        torque_max_nm=_num(w, "torque_max_nm", "winch", 0.0, lo_open=True),
        speed_max_rpm=_num(w, "speed_max_rpm", "winch", 0.0, lo_open=True),
    )
    if winch.torque_max_nm < winch.torque_nominal_nm:
        raise RobotDescriptionError("winch.torque_max_nm: below torque_nominal_nm")

    f = _get(raw, "friction", "")
    friction = FrictionModel(
        v_low_mps=_num(f, "v_low_mps", "friction", 0.0, lo_open=True),
        v_high_mps=_num(f, "v_high_mps", "friction", 0.0, lo_open=True),
        positive=_arr(f, "positive", "friction", (4,)),
        negative=_arr(f, "negative", "friction", (4,)),
    )
    if friction.v_high_mps <= friction.v_low_mps:
        raise RobotDescriptionError("friction.v_high_mps: must exceed v_low_mps")

    d = _get(raw, "drive", "")
    drive = DriveModel(
        fe_per_torque_counts_per_nm=_num(d, "fe_per_torque_counts_per_nm", "drive", 0.0, lo_open=True),
        velocity_gain=_num(d, "velocity_gain", "drive", 0.0, lo_open=True),
        position_gain_per_s=_num(d, "position_gain_per_s", "drive", 0.0, lo_open=True),
    )
    period_s = _num(d, "period_s", "drive", 1e-5, 0.1)

    task = _get(raw, "task", "")
    bins = tuple(_box(b, f"task.bins[{i}]") for i, b in enumerate(_get(task, "bins", "task") or []))
    conv = tuple(_box(b, f"task.conveyor[{i}]") for i, b in enumerate(_get(task, "conveyor", "task") or []))
    home = _arr(task, "home_pose", "task", (6,))
    if np.any(home[:3] < frame_box.min_m) or np.any(home[:3] > frame_box.max_m):
        raise RobotDescriptionError("task.home_pose: position outside geometry.frame_box_m")

    assumptions = check_assumptions(raw)

    return RobotDescription(
        name=name,
        num_cables=m,
        dof=int(dof),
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


def read_yaml(path: Path, what: str, error: type[ValueError] = RobotDescriptionError) -> Any:
    """A YAML file's content; ``error`` names the file and what is wrong with it."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not a text (YAML) file: {exc}") from exc
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise error(f"{path}: invalid YAML: {exc}") from exc


def load_robot(name_or_path: str | os.PathLike[str] = "corhda") -> RobotDescription:
    """Load and validate a robot description (packaged name or file path), or an overlay of one
    (a file with ``overlay_of``: see :func:`apply_overlay`)."""
    path = resolve_robot_path(name_or_path)
    raw = read_yaml(path, "robot description")
    if isinstance(raw, Mapping) and "overlay_of" in raw:
        raw = apply_overlay(raw, path)
    return parse_robot(raw, source=str(path))


OVERLAY_KEYS = {"schema_version", "overlay_of", "overrides", "uncertainty", "identification", "description"}


def apply_overlay(overlay: Mapping[str, Any], path: Path) -> dict[str, Any]:
    """A robot-description overlay (e.g. ``corhda commission --out calibrated.yaml``): the base
    description named by ``overlay_of`` (packaged name, or a path relative to the overlay) with
    ``overrides`` deep-merged into it; every overridden key must exist in the base (same keys and
    units). ``uncertainty`` and ``identification`` are documentation for the reader."""
    unknown = set(overlay) - OVERLAY_KEYS
    if unknown:
        raise RobotDescriptionError(f"{path}: {sorted(unknown)[0]}: unknown overlay key; "
                                    f"allowed: {sorted(OVERLAY_KEYS)}")
    if overlay.get("schema_version") != 1:
        raise RobotDescriptionError(f"{path}: schema_version: expected 1, got {overlay.get('schema_version')!r}")
    base_name = str(overlay["overlay_of"])
    base_path = resolve_robot_path(base_name)
    if base_path != config_dir() / f"{base_name}.yaml" and not base_path.is_absolute():
        base_path = path.parent / base_path
    try:
        base = yaml.safe_load(base_path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise RobotDescriptionError(f"{path}: overlay_of {base_name!r}: cannot load {base_path}: {exc}") from exc
    if isinstance(base, Mapping) and "overlay_of" in base:
        raise RobotDescriptionError(f"{path}: overlay_of {base_name!r} is itself an overlay")
    merged = copy.deepcopy(dict(base))

    def merge(into: dict, over: Any, where: str) -> None:
        if not isinstance(over, Mapping):
            raise RobotDescriptionError(f"{path}: {where}: expected a mapping")
        for key, value in over.items():
            full = f"{where}.{key}"
            if not isinstance(into, dict) or key not in into:
                raise RobotDescriptionError(f"{path}: {full}: not a key of the robot description {base_name!r}")
            if isinstance(value, Mapping):
                merge(into[key], value, full)
            else:
                into[key] = copy.deepcopy(value)

    merge(merged, overlay.get("overrides") or {}, "overrides")
    return merged
