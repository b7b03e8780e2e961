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
with different numbers. A bad file raises :class:`PlantProfileError` with one line naming the file,
the key path and what was expected (:data:`PROFILE_SCHEMA`, a :mod:`corhda_kinematics.schema` spec).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from corhda_kinematics import schema
from corhda_kinematics.robot import (
    EndEffector,
    RobotDescription,
    RobotDescriptionError,
    parse_robot,
    resolve_robot_path,
)
from corhda_kinematics.schema import (
    Array,
    Bool,
    Choice,
    Int,
    Map,
    Num,
    Str,
    Value,
    Where,
    merge_overrides,
    read_yaml,
    show,
)

CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"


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




# ----------------------------------------------------------------------------------------
# the file's schema (corhda_kinematics.schema); ``m`` is the truth robot's num_cables

#: a plant profile: every key, its type, shape, range and default. Arrays may be given as the word
#: ``zeros``; ``robot_overrides`` is checked key by key against the robot description it names.
PROFILE_SCHEMA = Map({
    "schema_version": Choice((1,)),
    "name": Value(),
    "description": Value(default=""),
    "robot": Str(nonempty=True, expected="a robot description name or path"),
    "end_effector": Value(default=None),                  # absent: the robot's default end-effector
    "robot_overrides": Map(other=Value(), default={}),
    "geometry_offsets_m": Map({k: Array(("m", 3), zeros=True, default="zeros")
                               for k in ("frame_anchors", "ee_anchors")}, default={}),
    "friction": Map({
        "scale": Num(0.0, 10.0, default=1.0),
        "stiction_nm": Num(0.0, 2.0, default=0.0),
        "stiction_velocity_mps": Num(1e-4, 1.0, default=0.005),
    }, default={}),
    "drive": Map({
        "loop_rate_hz": Num(1000.0, 100000.0, default=4000.0),
        "current_time_constant_s": Num(0.0, 0.01, default=2.0e-4),
        "brake_on_disable": Bool(default=True),
        # derived: K_pos = cpr / (c'_f K_v), the model's c'_f exactly (Eq. 3.8)
        "position_gain_per_s": Num(0.0, 1e4, lo_open=True, words=("derived",), default="derived"),
    }, default={}),
    "noise": Map({
        "seed": Int(0, default=1),
        "torque_nm": Num(0.0, 2.0, default=0.0),
        "fe_counts": Num(0.0, 1e4, default=0.0),
        "load_cell_n": Num(0.0, 100.0, default=0.0),
    }, default={}),
    "disturbance": Map({
        "force_n": Array((3,), zeros=True, default=[0.0, 0.0, 0.0]),
        "moment_nm": Array((3,), zeros=True, default=[0.0, 0.0, 0.0]),
        "random_force_n": Num(0.0, 1000.0, default=0.0),
        "random_moment_nm": Num(0.0, 100.0, default=0.0),
        "correlation_time_s": Num(1e-3, 100.0, default=0.05),
    }, default={}),
    "encoder": Map({
        "home_pose": Array((6,), zeros=True, default=None),   # absent: the robot's home pose
        "offset_counts": Value(default=0),                    # a scalar or m integers (checked below)
    }, default={}),
    "sim": Map({
        "substeps_per_drive_update": Int(1, 64, default=1),
        "geometry_refresh_m": Num(0.0, 0.1, default=1e-3),
        "geometry_refresh_every_tick": Bool(default=True),
    }, default={}),
    "assumptions": Map(other=Value(), default={}),
})


def _read_only(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


# ----------------------------------------------------------------------------------------
# parsing


def parse_profile(raw: Mapping[str, Any], source: str = "<dict>") -> PlantProfile:
    """Validate a parsed plant-profile mapping and build the truth description (errors name
    ``source``, a file, unless it is ``<dict>``)."""
    top = Where(PlantProfileError, "" if source == "<dict>" else source)
    if not isinstance(raw, Mapping):
        top.fail(f"expected a mapping, got {show(raw)}")
    # --- truth robot first (its num_cables sizes the offsets): robot YAML + overrides + anchor
    # offsets, validated by parse_robot
    robot_name = PROFILE_SCHEMA.fields["robot"].check(raw.get("robot"), top.key("robot"))
    rpath = resolve_robot_path(robot_name)
    if not rpath.is_absolute() and not rpath.exists() and source not in ("<dict>",):
        alt = Path(source).parent / rpath
        if alt.exists():
            rpath = alt
    try:
        robot_raw = read_yaml(rpath, "robot description", PlantProfileError)
    except PlantProfileError as exc:
        top.key("robot").fail(str(exc))
    if not isinstance(robot_raw, dict):
        top.key("robot").fail(f"{rpath} is not a robot description mapping")
    truth_raw = merge_overrides(robot_raw, raw.get("robot_overrides") or {}, top.key("robot_overrides"),
                                "the robot description")
    try:
        m = int(truth_raw["num_cables"])
    except (KeyError, TypeError, ValueError):
        top.key("robot").fail(f"{rpath} has no valid num_cables")
    geo_raw = truth_raw.get("geometry")
    if not isinstance(geo_raw, dict):
        top.key("robot").fail(f"{rpath} has no geometry mapping")

    v = PROFILE_SCHEMA.check(raw, top.with_dims(m=m))
    name = str(v["name"])
    for key, rkey in (("frame_anchors", "frame_anchors_m"), ("ee_anchors", "ee_anchors_m")):
        delta = v["geometry_offsets_m"][key]
        if np.any(np.abs(delta) > 0.05):
            top.key(f"geometry_offsets_m.{key}").fail("offsets above 50 mm are not survey errors")
        try:
            base = np.asarray(geo_raw[rkey], dtype=float)
        except (KeyError, TypeError, ValueError):
            top.key("robot").fail(f"geometry.{rkey} unreadable in {rpath}")
        geo_raw[rkey] = (base + delta).tolist() if base.shape == delta.shape else geo_raw[rkey]
    try:
        robot = parse_robot(truth_raw, source=f"{rpath} + plant profile {name!r}")
    except RobotDescriptionError as exc:
        top.key("robot_overrides").fail(f"truth robot invalid: {exc}")
    ee_name = raw.get("end_effector", robot.default_ee)
    if ee_name not in robot.end_effectors:
        top.key("end_effector").fail(f"{ee_name!r} is not one of {sorted(robot.end_effectors)}")
    ee = robot.ee(ee_name)

    friction = FrictionTruth(**v["friction"])

    dr = v["drive"]
    cpr = robot.winch.counts_per_rad
    kv = robot.drive.velocity_gain
    cf_model = robot.drive.fe_per_torque_counts_per_nm
    if dr["position_gain_per_s"] == "derived":
        kpos = cpr / (cf_model * kv)          # reproduces Eq. 3.8 exactly
        cf = cf_model
    else:
        kpos = dr["position_gain_per_s"]
        cf = cpr / (kv * kpos)
    loop = dr["loop_rate_hz"]
    per_period = loop * robot.period_s
    if abs(per_period - round(per_period)) > 1e-9 or round(per_period) < 1:
        top.key("drive.loop_rate_hz").fail(f"{loop} Hz is not an integer multiple of the "
                                           f"{1.0 / robot.period_s:g} Hz I/O rate")
    drive = DriveTruth(
        fe_per_torque_counts_per_nm=cf,
        velocity_gain=kv,
        position_gain_per_s=kpos,
        loop_rate_hz=loop,
        current_time_constant_s=dr["current_time_constant_s"],
        brake_on_disable=dr["brake_on_disable"],
    )

    noise = NoiseTruth(**v["noise"])
    disturbance = DisturbanceTruth(**v["disturbance"])

    en = v["encoder"]
    home = en["home_pose"] if en["home_pose"] is not None else _read_only(robot.home_pose)
    off_raw = en["offset_counts"]
    try:
        off = np.broadcast_to(np.asarray(off_raw), (m,))
    except ValueError:
        top.key("encoder.offset_counts").fail(f"expected a scalar or {m} integers, got {show(off_raw)}")
    if off.dtype.kind not in "iu":
        top.key("encoder.offset_counts").fail(f"expected integers, got {show(off_raw)}")
    off = off.astype(np.int64).copy()
    off.setflags(write=False)
    encoder = EncoderTruth(home_pose=home, offset_counts=off)

    sim = SimNumerics(**v["sim"])

    assumptions = schema.check_assumptions(raw, top)

    return PlantProfile(
        name=name,
        description=str(v["description"]),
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
    hint = "" if path.is_file() else f" (packaged: {', '.join(available_profiles())})"
    return parse_profile(read_yaml(path, "plant profile", PlantProfileError, hint), source=str(path))
