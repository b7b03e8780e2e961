"""`corhda ik | fk | plan` sub-commands (SI units, radians; cables numbered 1..m in messages).

The `corhda` entry point (corhda_tools) calls :func:`register` with its argparse
sub-parsers object; every sub-command stores its handler as ``handler`` (and ``func``);
``args.handler(args)`` returns the exit code: 0 ok, 1 `ik` computed at a pose that is not
valid (the reasons are listed in the output: singular wrap, interference...), 2 on a rejected
request (bad numbers, a pose outside the frame box, an unplannable cycle, a missing file),
with a one-line reason on stderr and nothing on stdout or on disk.

    corhda ik --pose X Y Z EX EY EZ [--twist VX VY VZ WX WY WZ] [--accel AX AY AZ BX BY BZ]
              [--robot FILE] [--json]
    corhda fk --lengths L1 ... Lm [--seed X Y Z EX EY EZ] [--robot FILE] [--json]
    corhda plan --pick X Y Z EX EY EZ --place X Y Z EX EY EZ [--cycle-time S] [--dwell S]
                [--lift M] [--v-max ... --a-max ... --j-max ...] [--law NAME] [--blend F]
                [--start POSE] [--output FILE.npz] [--json]
    corhda plan --benchmark [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .fk import ForwardKinematicsError, forward_kinematics
from .ik import (
    MAX_ABS_EULER_RAD,
    InverseKinematicsError,
    check_poses,
    inverse_kinematics,
    length_accelerations,
    length_rates,
)
from .motion_laws import LAWS, MotionLawError, make_law
from .planner import (
    MotionLimits,
    Plan,
    PlanningError,
    PlanState,
    benchmark_cycle,
    cable_profiles,
    plan_pick_and_place,
)
from .robot import RobotDescriptionError, load_robot

EXIT_OK = 0
EXIT_INVALID_POSE = 1
EXIT_REJECTED = 2
#: sanity bounds of the CLIs on twist / acceleration components ([m/s, rad/s], [m/s^2, rad/s^2]):
#: ~100x and ~400x CORHDA's peaks (winches 18.8 m/s of cable, 228 m/s^2 at the EE); beyond, a
#: value is a unit or typing error and its products overflow
MAX_ABS_TWIST = 1e3
MAX_ABS_ACCEL = 1e5
_ERRORS = (
    RobotDescriptionError, InverseKinematicsError, ForwardKinematicsError, PlanningError, MotionLawError, ValueError,
)


def _emit(data: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(data, indent=2))
        return
    for key, val in data.items():
        if isinstance(val, list) and val and isinstance(val[0], list):
            print(f"{key}:")
            for i, row in enumerate(val, start=1):
                print(f"  {i}: " + " ".join(f"{v: .6g}" for v in row))
        elif isinstance(val, list):
            print(f"{key}: " + " ".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in val))
        elif isinstance(val, dict):
            print(f"{key}:")
            for k2, v2 in val.items():
                print(f"  {k2}: {v2}")
        else:
            print(f"{key}: {val}")


def _fail(msg: str) -> int:
    print(f"corhda: error: {' '.join(str(msg).split())}", file=sys.stderr)
    return EXIT_REJECTED


def vector_arg(values, name: str, bound: float | None = None) -> np.ndarray:
    """A command-line vector as floats; ValueError (one line, naming the option) if a value is
    non-finite or, with ``bound``, larger than ``bound`` in magnitude."""
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: non-finite value in {arr.tolist()}")
    if bound is not None and np.any(np.abs(arr) > bound):
        raise ValueError(f"{name}: {arr.tolist()} has a component beyond +-{bound:g} (sanity bound)")
    return arr


def pose_arg(values, name: str = "--pose") -> np.ndarray:
    """A pose [x y z ex ey ez]: finite, Euler angles within +-MAX_ABS_EULER_RAD."""
    pose = vector_arg(values, name)
    if np.any(np.abs(pose[3:]) > MAX_ABS_EULER_RAD):
        raise ValueError(f"{name}: Euler angles {pose[3:].tolist()} beyond +-{MAX_ABS_EULER_RAD:g} rad")
    return pose


def cmd_ik(args: argparse.Namespace) -> int:
    """Inverse kinematics at one pose (+ rates/accelerations when a twist/accel is given)."""
    try:
        robot = load_robot(args.robot)
        geometry = robot.geometry
        pose = pose_arg(args.pose)
        twist = np.zeros(6) if args.twist is None else vector_arg(args.twist, "--twist", MAX_ABS_TWIST)
        accel = None if args.accel is None else vector_arg(args.accel, "--accel", MAX_ABS_ACCEL)
        ik = inverse_kinematics(geometry, pose, require_in_frame=True)   # outside the frame: rejected
        reasons = list(check_poses(geometry, pose).reasons[0])
        out: dict[str, Any] = {
            "robot": robot.name,
            "pose": pose.tolist(),
            "valid": not reasons,
            "reasons": reasons,
            "lengths_m": ik.lengths_m[0].tolist(),
            "straight_m": ik.straight_m[0].tolist(),
            "swivel_rad": ik.swivel_rad[0].tolist(),
            "wrap_rad": ik.wrap_rad[0].tolist(),
            "exit_points_m": ik.exit_points_m[0].tolist(),
            "unit_vectors": ik.unit[0].tolist(),
            "jacobian": ik.jacobian[0].tolist(),
        }
        if args.twist is not None:
            out["twist"] = twist.tolist()
            out["length_rates"] = length_rates(ik, twist)[0].tolist()
        if accel is not None:
            out["accel"] = accel.tolist()
            out["length_accelerations"] = length_accelerations(ik, geometry, twist, accel)[0].tolist()
    except _ERRORS as exc:
        return _fail(str(exc))
    _emit(out, args.json)
    return EXIT_OK if out["valid"] else EXIT_INVALID_POSE


def cmd_fk(args: argparse.Namespace) -> int:
    """Forward kinematics from cable lengths (Levenberg-Marquardt from a seed pose)."""
    try:
        robot = load_robot(args.robot)
        seed = None if args.seed is None else pose_arg(args.seed, "--seed")
        res = forward_kinematics(robot.geometry, args.lengths, seed, residual_tol_m=args.tol)
    except _ERRORS as exc:
        return _fail(str(exc))
    _emit(
        {
            "robot": robot.name,
            "pose": res.pose.tolist(),
            "position_m": res.pose[:3].tolist(),
            "euler_rad": res.pose[3:].tolist(),
            "converged": res.converged,
            "residual_norm_m": res.residual_norm_m,
            "iterations": res.iterations,
            "function_evaluations": res.function_evaluations,
            "lengths_m": [float(v) for v in args.lengths],
        },
        args.json,
    )
    return EXIT_OK


def plan_summary(plan: Plan, geometry) -> dict[str, Any]:
    """Peaks, boundary continuity and segment table of a plan (what `corhda plan` prints)."""
    cab = cable_profiles(plan, geometry)
    pk = plan.peaks()
    cp = cab.peaks()
    dv = np.linalg.norm(np.diff(plan.twist[:, :3], axis=0), axis=1)
    return {
        "duration_s": plan.duration_s,
        "samples": plan.num_samples,
        "period_s": plan.period_s,
        "law": plan.law_name,
        "peak_ee_speed_mps": pk["ee_speed_mps"],
        "peak_ee_accel_mps2": pk["ee_accel_mps2"],
        "peak_pick_point_speed_mps": pk["p_speed_mps"],
        "peak_pick_point_accel_mps2": pk["p_accel_mps2"],
        "peak_omega_radps": pk["omega_radps"],
        "peak_cable_speed_mps": cp["cable_speed_mps"],
        "peak_cable_accel_mps2": cp["cable_accel_mps2"],
        "boundary": {
            "start_speed_mps": float(np.linalg.norm(plan.twist[0])),
            "start_accel_mps2": float(np.linalg.norm(plan.accel[0])),
            "end_speed_mps": float(np.linalg.norm(plan.twist[-1])),
            "end_accel_mps2": float(np.linalg.norm(plan.accel[-1])),
            "at_rest": bool(
                max(np.linalg.norm(plan.twist[0]), np.linalg.norm(plan.accel[0]),
                    np.linalg.norm(plan.twist[-1]), np.linalg.norm(plan.accel[-1])) < 1e-9
            ),
            "max_velocity_step_mps": float(dv.max()) if dv.size else 0.0,
        },
        "start_pose": plan.pose[0].tolist(),
        "end_pose": plan.pose[-1].tolist(),
        "pick_pose": plan.pick_pose.tolist(),
        "place_pose": plan.place_pose.tolist(),
        "segments": [
            {"phase": s.label, "t_start_s": s.t_start_s, "duration_s": s.duration_s, "stroke_m": s.stroke_m,
             "rotation_rad": s.rotation_rad}
            for s in plan.segments
        ],
    }


def _output_path(text: str) -> Path:
    """The .npz file `--output` will write (numpy appends .npz), checked before planning."""
    path = Path(text if text.endswith(".npz") else text + ".npz")
    if path.is_dir() or Path(text).is_dir():
        raise ValueError(f"--output: {text} is a directory")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"--output: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ValueError(f"--output: directory {parent} is not writable")
    return path


def _save_npz(path: Path, **arrays) -> None:
    """Write atomically: a failure leaves no partial file behind."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


_BENCHMARK_FIXED = ("pick", "place", "start", "cycle_time", "dwell", "dwell_pick", "dwell_place", "lift",
                    "lift_direction", "v_max", "a_max", "j_max", "law", "blend")
_PLAN_DEFAULTS = {"dwell": 0.05, "lift": 0.10, "lift_direction": "tool", "blend": 0.0}


def cmd_plan(args: argparse.Namespace) -> int:
    """Plan one pick-and-place cycle and print its summary."""
    try:
        robot = load_robot(args.robot)
        output = None if args.output is None else _output_path(args.output)
        limits = None
        if any(v is not None for v in (args.v_max, args.a_max, args.j_max)):
            if args.v_max is None or args.a_max is None:
                raise PlanningError("--v-max and --a-max go together (--j-max optional)")
            limits = MotionLimits(args.v_max, args.a_max, *(() if args.j_max is None else (args.j_max,)))
        if args.benchmark:
            given = [k for k in _BENCHMARK_FIXED if getattr(args, k) is not None]
            if given:
                raise PlanningError(f"--benchmark fixes the whole cycle; it takes no --{given[0].replace('_', '-')}")
            plan = benchmark_cycle(robot)
        else:
            for key, val in _PLAN_DEFAULTS.items():
                if getattr(args, key) is None:
                    setattr(args, key, val)
            if args.pick is None or args.place is None:
                raise PlanningError("--pick and --place are required (or --benchmark)")
            cycle = args.cycle_time
            if cycle is None and limits is None:
                cycle = 0.6
            dwell_pick = args.dwell if args.dwell_pick is None else args.dwell_pick
            dwell_place = args.dwell if args.dwell_place is None else args.dwell_place
            plan = plan_pick_and_place(
                robot, args.pick, args.place,
                start=None if args.start is None else PlanState.at_rest(args.start),
                dwell_pick_s=dwell_pick, dwell_place_s=dwell_place, cycle_time_s=cycle, limits=limits,
                lift_height_m=args.lift, law=None if args.law is None else make_law(args.law), blend=args.blend,
                lift_direction=args.lift_direction,
            )
        summary = plan_summary(plan, robot.geometry)
        if output is not None:
            cab = cable_profiles(plan, robot.geometry)
            _save_npz(
                output, t=plan.t, pose=plan.pose, twist=plan.twist, accel=plan.accel, phase=plan.phase,
                lengths_m=cab.lengths_m, rates_mps=cab.rates_mps, accels_mps2=cab.accels_mps2,
            )
            summary["output"] = str(output)
    except (*_ERRORS, OSError) as exc:
        return _fail(str(exc))
    _emit(summary, args.json)
    return EXIT_OK


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `ik`, `fk` and `plan` sub-commands to an argparse sub-parsers object."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--robot", default="corhda", help="robot description: packaged name or YAML path")
    common.add_argument("--json", action="store_true", help="machine-readable JSON output")

    p = subparsers.add_parser("ik", parents=[common], help="inverse kinematics at a pose")
    p.add_argument("--pose", type=float, nargs=6, required=True, metavar=("X", "Y", "Z", "EX", "EY", "EZ"),
                   help="O' position [m] and Euler angles [rad], R = Rx Ry Rz")
    p.add_argument("--twist", type=float, nargs=6, metavar=("VX", "VY", "VZ", "WX", "WY", "WZ"),
                   help="[p_dot, omega] (omega in the fixed frame) -> length_rates")
    p.add_argument("--accel", type=float, nargs=6, metavar=("AX", "AY", "AZ", "BX", "BY", "BZ"),
                   help="[p_ddot, omega_dot] -> length_accelerations (twist 0 if not given)")
    p.set_defaults(func=cmd_ik, handler=cmd_ik)

    p = subparsers.add_parser("fk", parents=[common], help="forward kinematics from cable lengths")
    p.add_argument("--lengths", type=float, nargs="+", required=True, metavar="L", help="cable lengths 1..m [m]")
    p.add_argument("--seed", type=float, nargs=6, metavar=("X", "Y", "Z", "EX", "EY", "EZ"),
                   help="initial pose (default: workspace centre)")
    p.add_argument("--tol", type=float, default=1e-6, help="residual tolerance [m] (default 1e-6)")
    p.set_defaults(func=cmd_fk, handler=cmd_fk)

    p = subparsers.add_parser("plan", parents=[common], help="plan a pick-and-place cycle")
    pose_meta = ("X", "Y", "Z", "EX", "EY", "EZ")
    p.add_argument("--pick", type=float, nargs=6, metavar=pose_meta, help="pick pose of the pick point P")
    p.add_argument("--place", type=float, nargs=6, metavar=pose_meta, help="place pose of the pick point P")
    p.add_argument("--start", type=float, nargs=6, metavar=pose_meta,
                   help="held O' pose to start from (default: the robot's home pose)")
    p.add_argument("--cycle-time", type=float, help="cycle time [s] (default 0.6 without limits)")
    p.add_argument("--dwell", type=float, help="dwell at pick and place [s] (default 0.05)")
    p.add_argument("--dwell-pick", type=float, help="dwell at the pick [s] (overrides --dwell)")
    p.add_argument("--dwell-place", type=float, help="dwell at the place [s] (overrides --dwell)")
    p.add_argument("--lift", type=float, help="lift height [m] (default 0.10)")
    p.add_argument("--lift-direction", choices=("tool", "vertical"), help="default: tool (along -R P')")
    p.add_argument("--v-max", type=float, help="speed limit [m/s]")
    p.add_argument("--a-max", type=float, help="acceleration limit [m/s^2]")
    p.add_argument("--j-max", type=float, help="jerk limit [m/s^3]")
    p.add_argument("--law", choices=sorted(LAWS), help="motion law (default: bench double-S / time-optimal)")
    p.add_argument("--blend", type=float, help="overlap of vertical and horizontal moves, 0..1 (default 0)")
    p.add_argument("--benchmark", action="store_true", help="the thesis 0.6 s benchmark cycle")
    p.add_argument("--output", help="write the samples (and cable profiles) to this .npz file")
    p.set_defaults(func=cmd_plan, handler=cmd_plan)


def main(argv: list[str] | None = None) -> int:
    """Stand-alone runner (the real entry point is `corhda` in corhda_tools)."""
    parser = argparse.ArgumentParser(prog="corhda")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.handler(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
