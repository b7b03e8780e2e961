"""What the validation suite reads and names: the scenario files of ``scenarios/validation/``
(:func:`load_yaml`), the sections and controller kinds it runs, the named controller variants, and
plant profiles derived from a base profile (:func:`derive_profile`, :func:`sensitivity_changes`)."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from corhda_eval.closed_loop import LoopSpec
from corhda_hw_sim.profiles import PlantProfile, parse_profile, resolve_profile_path
from corhda_kinematics import schema

#: the improved HC-e with one of its refinements switched back to the thesis's term
REFINEMENTS_OFF = {"model_ff": {"velocity_feedforward": "cable_rate"}, "fc_ff": {"fc_fe_feedforward": False},
                   "drum_inertia": {"inertia_feedforward": "cable"}}

SECTIONS = ("bench", "paths", "table_5_17", "max_dynamics", "benchmark", "limits", "plants", "demo", "accuracy",
            "sensitivity")
#: controllers of the paths section (thesis: HC-e vs IKC; the others have no thesis column)
DEFAULT_CONTROLLERS = ("hce", "ikc", "hce_thesis", "hce_nofriction", "hcf", "hctau")
KIND_LABEL = {"hce": "HC-e", "hce_thesis": "HC-e (thesis scheme)", "hce_nofriction": "HC-e (tau_F = 0)", "ikc": "IKC",
              "ikc_rigid": "IKC (rigid)", "hcf": "HC-f", "hctau": "HC-tau", "ikc50": "IKC f'_min = 50 N",
              "ikc_slack_homed": "IKC (slack-homed)", "hce_before_r3": "HC-e before R3"}
#: variants that are a kind with overrides: label -> (kind, overrides)
VARIANTS = {"hce_before_r3": ("hce", {"inertia_feedforward": "cable", "stretch_smoothing_s": 0.0,
                                      "pretension_margin_n": 0.0, "lookahead_ticks": 0, "tension_estimate": "fe"})}


def variant_spec(label: str, **spec: Any) -> LoopSpec:
    """A LoopSpec for a kind or a named variant (VARIANTS)."""
    kind, over = VARIANTS.get(label, (label, {}))
    merged = dict(over, **dict(spec.pop("controller_overrides", {}) or {}))
    return LoopSpec(kind=kind, controller_overrides=merged, **spec)


def repo_root() -> Path:
    return Path(__file__).resolve().parents[4]       # this file: src/corhda_eval/corhda_eval/validation/


def default_scenario_dir() -> Path:
    return repo_root() / "scenarios" / "validation"


class ValidationError(ValueError):
    """A malformed scenario or option (the message names it)."""


def load_yaml(name: str, directory: Path | None = None) -> dict[str, Any]:
    """A validation scenario file (a mapping; its sections are read by key where they are used)."""
    path = (directory or default_scenario_dir()) / f"{name}.yaml"
    data = schema.read_yaml(path, "scenario file", ValidationError)
    return schema.check(schema.Map(other=schema.Value()), data, ValidationError, str(path))


# ----------------------------------------------------------------------------------------
# plant profiles derived from a base profile (sensitivity, accuracy perturbation)


def derive_profile(base: str, changes: Mapping[str, Any], name: str) -> PlantProfile:
    """The base profile's YAML with dotted keys set (e.g. ``robot_overrides.cable.axial_stiffness_n``,
    ``friction.scale``, ``geometry_offsets_m.frame_anchors``), validated by corhda_hw_sim."""
    path = resolve_profile_path(base)
    raw = copy.deepcopy(yaml.safe_load(path.read_text()))
    for dotted, value in changes.items():
        node = raw
        parts = dotted.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ValidationError(f"{dotted}: {p} is not a mapping in profile {base!r}")
        node[parts[-1]] = value
    raw["name"] = name
    return parse_profile(raw, source=str(path))


def sensitivity_changes(kind: str, value: float, model_robot, ee: str) -> dict[str, Any]:
    m = model_robot.num_cables
    if kind == "cable_stiffness":
        return {"robot_overrides.cable.axial_stiffness_n": float(value)}
    if kind == "pulley_radius":
        return {"robot_overrides.geometry.pulley_radius_m": [float(value) * 1e-3] * m}
    if kind == "ee_inertia_scale":
        inertia = np.asarray(model_robot.ee(ee).inertia_kgm2, dtype=float) * float(value)
        return {f"robot_overrides.end_effectors.{ee}.inertia_kgm2": inertia.tolist()}
    if kind == "friction_scale":
        return {"friction.scale": float(value)}
    if kind == "stiction":
        return {"friction.stiction_nm": float(value)}
    if kind == "drum_inertia":
        return {"robot_overrides.winch.inertia_kgm2": float(value) * 1e-6}
    raise ValidationError(f"sensitivity: unknown parameter kind {kind!r}")
