"""`corhda info`: the `corhda` sub-command corhda_tools adds besides its evaluation tools."""

from __future__ import annotations

import argparse
import sys

from corhda_kinematics.robot import RobotDescriptionError, load_robot


def _info(args: argparse.Namespace) -> int:
    from corhda_fd.force_pairs import ForcePairsError, load_force_pairs
    from corhda_tools.cli import emit

    try:
        r = load_robot(args.robot)
    except RobotDescriptionError as exc:
        print(f"corhda info: {exc}", file=sys.stderr)
        return 2
    try:
        pairs = load_force_pairs(r).pairs
    except ForcePairsError:
        pairs = None
    emit({
        "name": r.name,
        "source": r.source,
        "num_cables": r.num_cables,
        "dof": r.dof,
        "end_effectors": {k: {"mass_kg": e.mass_kg} for k, e in r.end_effectors.items()},
        "tension_n": {"f_min": r.tension.f_min_n, "f_min_fd": r.tension.f_min_fd_n, "f_max": r.tension.f_max_n},
        "counts_per_m": r.winch.counts_per_m,
        "cable_speed_max_mps": r.winch.cable_speed_max_mps,
        "fe_per_torque_counts_per_nm": r.drive.fe_per_torque_counts_per_nm,
        "period_s": r.period_s,
        "force_pairs": [list(p) for p in pairs] if pairs else None,     # the FD's parameter (corhda_fd/config)
        "assumptions": dict(r.assumptions),
    }, args.json)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="validate and summarise a robot description")
    p.add_argument("--robot", default="corhda", help="packaged name or YAML path")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=_info)
