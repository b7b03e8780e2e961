"""Plant profiles: the simulator's truth, as validated immutable dataclasses.

A plant profile (``config/plant_*.yaml``) names a robot description (the controller's
model, e.g. ``corhda``) and declares how the plant differs from it:

* ``robot_overrides``: a mapping deep-merged into the robot YAML before it is validated
  by :func:`corhda_kinematics.robot.parse_robot` (same keys and units; a key that does not
  exist in the robot description is rejected), e.g. cable EA, pulley radius, J_D;
* ``geometry_offsets_m``: mm-level offsets added to the anchor tables (survey errors);
* ``friction``: a scale on Eq. 3.3 and a smoothed stiction the controller does not model;
* ``drive``: drive-internal loop rate, current-loop lag, brake behaviour;
* ``noise``, ``disturbance``, ``encoder`` (home pose, offsets), ``sim`` (numerics).

The result is a :class:`PlantProfile` whose ``robot`` is a full
:class:`~corhda_kinematics.robot.RobotDescription` of the TRUTH (validated like any robot
description), so the plant uses the same loader and the same formulas as the controller,
with different numbers. A bad file raises :class:`PlantProfileError` naming the key.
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

from corhda_kinematics.robot import (
    EndEffector,
    RobotDescription,
    RobotDescriptionError,
    check_assumptions,
    parse_robot,
    resolve_robot_path,
)

CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"

_TOP_KEYS = {
    "schema_version", "name", "description", "robot", "end_effector", "robot_overrides",
    "geometry_offsets_m", "friction", "drive", "noise", "disturbance", "encoder", "sim", "assumptions",
}


class PlantProfileError(ValueError):
    """A plant profile is malformed; the message names the key."""


@dataclass(frozen=True)
class FrictionTruth:
    """Plant friction: tau_F,plant(f, v) = scale * tau_F,Eq3.3(f, v) - stiction * tanh(v / v_s).

    The Eq. 3.3 coefficients are those of the truth robot description (``robot.friction``).
    """

    scale: float
    stiction_nm: float
    stiction_velocity_mps: float


@dataclass(frozen=True)
class DriveTruth:
    """Drive internals (control.md 7.1): cascade theta-loop -> pure-P omega-loop -> torque.

    tau_cmd = K_v (K_pos (theta_ref - theta) + omega_ff - omega); static FE = c'_f tau with
    c'_f = counts_per_rad / (K_v K_pos) (Eq. 3.8).
    """

    fe_per_torque_counts_per_nm: float    # c'_f the drive realises
    velocity_gain: float                  # K_v [N m s/rad]
    position_gain_per_s: float            # K_pos [1/s]
    loop_rate_hz: float
    current_time_constant_s: float
    brake_on_disable: bool


@dataclass(frozen=True)
class NoiseTruth:
    seed: int
    torque_nm: float
    fe_counts: float
    load_cell_n: float


@dataclass(frozen=True)
class DisturbanceTruth:
    force_n: np.ndarray
    moment_nm: np.ndarray
    random_force_n: float
    random_moment_nm: float
    correlation_time_s: float

    @property
    def active(self) -> bool:
        return bool(np.any(self.force_n) or np.any(self.moment_nm) or self.random_force_n > 0.0
                    or self.random_moment_nm > 0.0)


@dataclass(frozen=True)
class EncoderTruth:
    home_pose: np.ndarray                 # (6,) pose where theta = 0 <-> L_unstretched = l_total
    offset_counts: np.ndarray             # (m,) int64 added to the reported position


@dataclass(frozen=True)
class SimNumerics:
    substeps_per_drive_update: int
    geometry_refresh_m: float
    geometry_refresh_every_tick: bool


@dataclass(frozen=True)
class PlantProfile:
    name: str
    description: str
    robot: RobotDescription               # the TRUTH robot (overrides and offsets applied)
    model_robot_name: str                 # the robot description the truth was derived from
    ee: EndEffector
    friction: FrictionTruth
    drive: DriveTruth
    noise: NoiseTruth
    disturbance: DisturbanceTruth
    encoder: EncoderTruth
    sim: SimNumerics
    assumptions: Mapping[str, str]
    source: str = ""
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def period_s(self) -> float:
        """The I/O period of one :meth:`Plant.step` (the PLC cycle, control.period_s)."""
        return self.robot.period_s

    @property
    def drive_updates_per_period(self) -> int:
        return int(round(self.drive.loop_rate_hz * self.period_s))

    @property
    def substeps_per_period(self) -> int:
        return self.drive_updates_per_period * self.sim.substeps_per_drive_update

    @property
    def substep_s(self) -> float:
        return self.period_s / self.substeps_per_period

    def with_changes(self, **changes: Any) -> PlantProfile:
        """A copy with some top-level sections replaced, e.g. ``sim=SimNumerics(...)``."""
        from dataclasses import replace

        return replace(self, **changes)


# ----------------------------------------------------------------------------------------
# helpers


def config_dir() -> Path:
    """Directory of the packaged plant profiles (source tree or install share/)."""
    if CONFIG_DIR.is_dir():
        return CONFIG_DIR
    try:  # installed layout: <prefix>/share/corhda_hw_sim/config
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("corhda_hw_sim")) / "config"
    except Exception as exc:  # pragma: no cover - only without source tree and index
        raise PlantProfileError(f"cannot locate corhda_hw_sim/config: {exc}") from exc


def available_profiles() -> list[str]:
    return sorted(p.stem[len("plant_"):] for p in config_dir().glob("plant_*.yaml"))


def _section(raw: Mapping[str, Any], key: str, allowed: set[str]) -> Mapping[str, Any]:
    sec = raw.get(key) or {}
    if not isinstance(sec, Mapping):
        raise PlantProfileError(f"{key}: expected a mapping")
    unknown = set(sec) - allowed
    if unknown:
        raise PlantProfileError(f"{key}.{sorted(unknown)[0]}: unknown key; allowed: {sorted(allowed)}")
    return sec


def _num(sec: Mapping[str, Any], key: str, path: str, default: float, lo: float | None = None,
         hi: float | None = None, lo_open: bool = False) -> float:
    full = f"{path}.{key}"
    v = sec.get(key, default)
    if isinstance(v, str):
        try:
            v = float(v)
        except ValueError:
            raise PlantProfileError(f"{full}: expected a number, got {v!r}") from None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise PlantProfileError(f"{full}: expected a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise PlantProfileError(f"{full}: not finite")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise PlantProfileError(f"{full}: {v} below the allowed range ({'>' if lo_open else '>='} {lo})")
    if hi is not None and v > hi:
        raise PlantProfileError(f"{full}: {v} above the allowed range (<= {hi})")
    return v


def _bool(sec: Mapping[str, Any], key: str, path: str, default: bool) -> bool:
    v = sec.get(key, default)
    if not isinstance(v, bool):
        raise PlantProfileError(f"{path}.{key}: expected true or false, got {v!r}")
    return v


def _vec(sec: Mapping[str, Any], key: str, path: str, shape: tuple[int, ...], default: Any) -> np.ndarray:
    full = f"{path}.{key}"
    v = sec.get(key, default)
    if isinstance(v, str) and v == "zeros":
        v = np.zeros(shape)
    if isinstance(v, (str, bool)):
        raise PlantProfileError(f"{full}: expected an array, got {v!r}")
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PlantProfileError(f"{full}: not a numeric array ({exc})") from exc
    if a.shape != shape:
        raise PlantProfileError(f"{full}: shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        raise PlantProfileError(f"{full}: contains non-finite values")
    a.setflags(write=False)
    return a


def _merge_overrides(base: dict[str, Any], over: Mapping[str, Any], path: str) -> None:
    """Deep-merge ``over`` into ``base`` in place; every key must already exist in ``base``."""
    for key, value in over.items():
        full = f"{path}.{key}"
        if not isinstance(base, dict) or key not in base:
            raise PlantProfileError(f"{full}: not a key of the robot description")
        if isinstance(value, Mapping):
            if not isinstance(base[key], dict):
                raise PlantProfileError(f"{full}: the robot description has a value here, not a mapping")
            _merge_overrides(base[key], value, full)
        else:
            base[key] = copy.deepcopy(value)


# ----------------------------------------------------------------------------------------
# parsing


def parse_profile(raw: Mapping[str, Any], source: str = "<dict>") -> PlantProfile:
    """Validate a parsed plant-profile mapping and build the truth description."""
    if not isinstance(raw, Mapping):
        raise PlantProfileError(f"{source}: top level must be a mapping")
    unknown = set(raw) - _TOP_KEYS
    if unknown:
        raise PlantProfileError(f"{sorted(unknown)[0]}: unknown top-level key; allowed: {sorted(_TOP_KEYS)}")
    if raw.get("schema_version") != 1:
        raise PlantProfileError(f"schema_version: expected 1, got {raw.get('schema_version')!r}")
    if "name" not in raw:
        raise PlantProfileError("name: missing")
    name = str(raw["name"])
    robot_name = raw.get("robot")
    if not isinstance(robot_name, str) or not robot_name:
        raise PlantProfileError(f"robot: expected a robot description name or path, got {robot_name!r}")

    # --- truth robot: robot YAML + overrides + anchor offsets, validated by parse_robot
    rpath = resolve_robot_path(robot_name)
    if not rpath.is_absolute() and not rpath.exists() and source not in ("<dict>",):
        alt = Path(source).parent / rpath
        if alt.exists():
            rpath = alt
    try:
        robot_raw = yaml.safe_load(Path(rpath).read_text())
    except OSError as exc:
        raise PlantProfileError(f"robot: cannot read robot description {rpath}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise PlantProfileError(f"robot: invalid YAML in {rpath}: {exc}") from exc
    if not isinstance(robot_raw, dict):
        raise PlantProfileError(f"robot: {rpath} is not a robot description mapping")
    truth_raw = copy.deepcopy(robot_raw)
    over = raw.get("robot_overrides") or {}
    if not isinstance(over, Mapping):
        raise PlantProfileError("robot_overrides: expected a mapping")
    _merge_overrides(truth_raw, over, "robot_overrides")

    try:
        m = int(truth_raw["num_cables"])
    except (KeyError, TypeError, ValueError) as exc:
        raise PlantProfileError(f"robot: {rpath} has no valid num_cables") from exc
    offs = _section(raw, "geometry_offsets_m", {"frame_anchors", "ee_anchors"})
    geo_raw = truth_raw.get("geometry")
    if not isinstance(geo_raw, dict):
        raise PlantProfileError(f"robot: {rpath} has no geometry mapping")
    for key, rkey in (("frame_anchors", "frame_anchors_m"), ("ee_anchors", "ee_anchors_m")):
        delta = _vec(offs, key, "geometry_offsets_m", (m, 3), "zeros")
        if np.any(np.abs(delta) > 0.05):
            raise PlantProfileError(f"geometry_offsets_m.{key}: offsets above 50 mm are not survey errors")
        try:
            base = np.asarray(geo_raw[rkey], dtype=float)
        except (KeyError, TypeError, ValueError) as exc:
            raise PlantProfileError(f"robot: geometry.{rkey} unreadable in {rpath}") from exc
        geo_raw[rkey] = (base + delta).tolist() if base.shape == delta.shape else geo_raw[rkey]
    try:
        robot = parse_robot(truth_raw, source=f"{rpath} + plant profile {name!r}")
    except RobotDescriptionError as exc:
        raise PlantProfileError(f"robot_overrides (truth robot invalid): {exc}") from exc
    ee_name = raw.get("end_effector", robot.default_ee)
    if ee_name not in robot.end_effectors:
        raise PlantProfileError(f"end_effector: {ee_name!r} is not one of {sorted(robot.end_effectors)}")
    ee = robot.ee(ee_name)

    fr = _section(raw, "friction", {"scale", "stiction_nm", "stiction_velocity_mps"})
    friction = FrictionTruth(
        scale=_num(fr, "scale", "friction", 1.0, 0.0, 10.0),
        stiction_nm=_num(fr, "stiction_nm", "friction", 0.0, 0.0, 2.0),
        stiction_velocity_mps=_num(fr, "stiction_velocity_mps", "friction", 0.005, 1e-4, 1.0),
    )

    dr = _section(raw, "drive", {"loop_rate_hz", "current_time_constant_s", "brake_on_disable",
                                 "position_gain_per_s"})
    cpr = robot.winch.counts_per_rad
    kv = robot.drive.velocity_gain
    cf_model = robot.drive.fe_per_torque_counts_per_nm
    kpos_raw = dr.get("position_gain_per_s", "derived")
    if kpos_raw == "derived":
        kpos = cpr / (cf_model * kv)          # reproduces Eq. 3.8 exactly
        cf = cf_model
    else:
        kpos = _num(dr, "position_gain_per_s", "drive", 0.0, 0.0, 1e4, lo_open=True)
        cf = cpr / (kv * kpos)
    loop = _num(dr, "loop_rate_hz", "drive", 4000.0, 1000.0, 100000.0)
    per_period = loop * robot.period_s
    if abs(per_period - round(per_period)) > 1e-9 or round(per_period) < 1:
        raise PlantProfileError(f"drive.loop_rate_hz: {loop} Hz is not an integer multiple of the "
                                f"{1.0 / robot.period_s:g} Hz I/O rate")
    drive = DriveTruth(
        fe_per_torque_counts_per_nm=cf,
        velocity_gain=kv,
        position_gain_per_s=kpos,
        loop_rate_hz=loop,
        current_time_constant_s=_num(dr, "current_time_constant_s", "drive", 2.0e-4, 0.0, 0.01),
        brake_on_disable=_bool(dr, "brake_on_disable", "drive", True),
    )

    nz = _section(raw, "noise", {"seed", "torque_nm", "fe_counts", "load_cell_n"})
    seed = nz.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise PlantProfileError(f"noise.seed: expected a non-negative integer, got {seed!r}")
    noise = NoiseTruth(
        seed=seed,
        torque_nm=_num(nz, "torque_nm", "noise", 0.0, 0.0, 2.0),
        fe_counts=_num(nz, "fe_counts", "noise", 0.0, 0.0, 1e4),
        load_cell_n=_num(nz, "load_cell_n", "noise", 0.0, 0.0, 100.0),
    )

    ds = _section(raw, "disturbance", {"force_n", "moment_nm", "random_force_n", "random_moment_nm",
                                       "correlation_time_s"})
    disturbance = DisturbanceTruth(
        force_n=_vec(ds, "force_n", "disturbance", (3,), [0.0, 0.0, 0.0]),
        moment_nm=_vec(ds, "moment_nm", "disturbance", (3,), [0.0, 0.0, 0.0]),
        random_force_n=_num(ds, "random_force_n", "disturbance", 0.0, 0.0, 1000.0),
        random_moment_nm=_num(ds, "random_moment_nm", "disturbance", 0.0, 0.0, 100.0),
        correlation_time_s=_num(ds, "correlation_time_s", "disturbance", 0.05, 1e-3, 100.0),
    )

    en = _section(raw, "encoder", {"home_pose", "offset_counts"})
    default_home = getattr(robot, "home_pose", None)
    home = _vec(en, "home_pose", "encoder", (6,),
                [0.6, 1.1, 0.9, 0.0, 0.0, 0.0] if default_home is None else np.asarray(default_home).tolist())
    off_raw = en.get("offset_counts", 0)
    try:
        off = np.broadcast_to(np.asarray(off_raw), (m,))
    except ValueError:
        raise PlantProfileError(f"encoder.offset_counts: expected a scalar or {m} integers") from None
    if off.dtype.kind not in "iu":
        raise PlantProfileError(f"encoder.offset_counts: expected integers, got {off_raw!r}")
    off = off.astype(np.int64).copy()
    off.setflags(write=False)
    encoder = EncoderTruth(home_pose=home, offset_counts=off)

    sm = _section(raw, "sim", {"substeps_per_drive_update", "geometry_refresh_m", "geometry_refresh_every_tick"})
    nsub = sm.get("substeps_per_drive_update", 1)
    if isinstance(nsub, bool) or not isinstance(nsub, int) or not 1 <= nsub <= 64:
        raise PlantProfileError(f"sim.substeps_per_drive_update: expected an integer in [1, 64], got {nsub!r}")
    sim = SimNumerics(
        substeps_per_drive_update=nsub,
        geometry_refresh_m=_num(sm, "geometry_refresh_m", "sim", 1e-3, 0.0, 0.1),
        geometry_refresh_every_tick=_bool(sm, "geometry_refresh_every_tick", "sim", True),
    )

    assumptions = check_assumptions(raw, PlantProfileError)

    return PlantProfile(
        name=name,
        description=str(raw.get("description", "")),
        robot=robot,
        model_robot_name=robot_name,
        ee=ee,
        friction=friction,
        drive=drive,
        noise=noise,
        disturbance=disturbance,
        encoder=encoder,
        sim=sim,
        assumptions=assumptions,
        source=source,
        raw=raw,
    )


def resolve_profile_path(name_or_path: str | os.PathLike[str]) -> Path:
    """A packaged name ('nominal', 'thesis_like', or 'plant_nominal') or a YAML path."""
    s = str(name_or_path)
    if s.endswith((".yaml", ".yml")) or os.sep in s:
        return Path(s)
    stem = s if s.startswith("plant_") else f"plant_{s}"
    return config_dir() / f"{stem}.yaml"


def load_profile(name_or_path: str | os.PathLike[str] | PlantProfile = "nominal") -> PlantProfile:
    """Load and validate a plant profile (packaged name or file path); a profile passes through."""
    if isinstance(name_or_path, PlantProfile):
        return name_or_path
    path = resolve_profile_path(name_or_path)
    try:
        text = path.read_text()
    except OSError as exc:
        have = ", ".join(available_profiles())
        raise PlantProfileError(f"cannot read plant profile {path}: {exc} (packaged: {have})") from exc
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise PlantProfileError(f"{path}: invalid YAML: {exc}") from exc
    return parse_profile(raw, source=str(path))
