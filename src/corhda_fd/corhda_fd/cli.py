"""`corhda fd` and `corhda workspace`: registered into the `corhda` entry point (corhda_tools.cli).

Exit codes: 0 = done (fd: the pose is feasible), 1 = fd: the pose is infeasible (the output
still lists the violated cables), 2 = bad input or any other error (one line on stderr, nothing
on stdout or on disk): non-finite or absurd numbers, a pose or box outside the frame box, an
unknown end-effector, a missing file or directory, a workspace map too large to compute
(:data:`corhda_fd.workspace.MAX_WORKSPACE_POSES`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np


def _jsonable(obj: Any) -> Any:
    tolist = getattr(obj, "tolist", None)
    if callable(tolist):
        return tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _emit(result: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(result, indent=2, default=_jsonable))
        return
    for key, value in result.items():
        text = value if isinstance(value, (str, int, float, bool)) else json.dumps(value, default=_jsonable)
        print(f"{key}: {text}")


def _fail(cmd: str, exc: BaseException) -> int:
    print(f"corhda {cmd}: {' '.join(str(exc).split())}", file=sys.stderr)
    return 2


def _payload(value: float | None) -> float | None:
    from corhda_kinematics.robot import MAX_PAYLOAD_KG

    if value is not None and not 0.0 <= value <= MAX_PAYLOAD_KG:    # also catches nan
        raise ValueError(f"--payload: {value} kg must lie in [0, {MAX_PAYLOAD_KG:g}] kg")
    return value


def _png_path(text: str | None) -> str | None:
    """--png checked before a long computation: its directory must exist."""
    if text is None:
        return None
    from pathlib import Path

    path = Path(text)
    if path.is_dir():
        raise ValueError(f"--png: {text} is a directory")
    if not (path.parent if str(path.parent) else Path(".")).is_dir():
        raise ValueError(f"--png: directory {path.parent} does not exist")
    return text


def _cmd_fd(args: argparse.Namespace) -> int:
    try:
        from corhda_kinematics.cli import MAX_ABS_ACCEL, MAX_ABS_TWIST, pose_arg, vector_arg
        from corhda_kinematics.ik import inverse_kinematics
        from corhda_kinematics.robot import load_robot

        from .dynamics import total_wrench
        from .force_distribution import distribute, tension_limits

        robot = load_robot(args.robot)
        ee = robot.ee(args.ee)
        pose = pose_arg(args.pose)
        twist = None if args.twist is None else vector_arg(args.twist, "--twist", MAX_ABS_TWIST)
        accel = None if args.accel is None else vector_arg(args.accel, "--accel", MAX_ABS_ACCEL)
        payload = _payload(args.payload)
        lo, hi = tension_limits(robot)
        lo = lo if args.f_min is None else args.f_min
        hi = hi if args.f_max is None else args.f_max
        if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
            raise ValueError(f"--f-min/--f-max: need finite 0 <= f_min < f_max (cables only pull), got {lo}, {hi}")
        ik = inverse_kinematics(robot.geometry, pose, require_in_frame=True)   # outside the frame: rejected
        w = total_wrench(robot, ee.name, ik.rotation, twist, accel, payload_kg=payload)
        res = distribute(ik.structure_matrix, w, lo, hi, method=args.method, backend=args.backend)
    except Exception as exc:  # every library error is a clear ValueError/RobotDescriptionError
        return _fail("fd", exc)
    out = res.sample_dict(0)
    out.update({
        "robot": robot.name,
        "ee": ee.name,
        "pose": pose.tolist(),
        "wrench_n": w[0].tolist(),
        "lengths_m": ik.lengths_m[0].tolist(),
        "backend": res.backend,
        "description": res.describe(0),
    })
    _emit(out, args.json)
    return 0 if res.feasible[0] else 1


class _Progress:
    """A one-line progress bar on stderr."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self.last = -1.0
        self.finished = False

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or self.finished:
            return
        now = time.perf_counter()
        if done < total and now - self.last < 0.2:
            return
        self.last = now
        frac = done / max(total, 1)
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\rworkspace [{bar:<30}] {100 * frac:5.1f} %  {now - self.t0:6.1f} s")
        if done >= total:
            self.finished = True
            sys.stderr.write("\n")
        sys.stderr.flush()


def _cmd_workspace(args: argparse.Namespace) -> int:
    try:
        from corhda_kinematics.robot import load_robot

        from .workspace import TaskBox, plot_workspace, workspace_map

        robot = load_robot(args.robot)
        ee = robot.ee(args.ee)
        png = _png_path(args.png)
        payload = _payload(args.payload)
        boxes = None
        if args.box is not None:
            b = np.asarray(args.box, dtype=float)
            boxes = [TaskBox(b[[0, 2, 4]], b[[1, 3, 5]], "--box")]
        show = not args.quiet and (args.progress or sys.stderr.isatty())
        res = workspace_map(robot, ee.name, psi_deg=args.psi, grid_mm=args.grid, boxes=boxes,
                            psi_step_deg=args.psi_step, beta_step_deg=args.beta_step,
                            boundary_only=args.boundary_only, check_interference=not args.no_interference,
                            payload_kg=payload, progress=_Progress(show))
        out = res.to_dict(include_points=not args.no_points)
        out["robot"] = robot.name
        if png:
            out["png"] = plot_workspace(res, png)
    except Exception as exc:
        return _fail("workspace", exc)
    if not args.json:
        out.pop("points_m", None)
        for key in ("feasible", "psi_max_deg", "wrench_feasible", "interference_free"):
            out.pop(key, None)
    _emit(out, args.json)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `fd` and `workspace` sub-commands to the `corhda` parser."""
    p = sub.add_parser("fd", help="force distribution at one pose (exit 1 if infeasible)",
                       description="Tensions of the minimum 2-norm FD (thesis Eq. 2.54) at one pose. "
                                   "Exit code 0: feasible, 1: infeasible (violated cables listed), 2: error.")
    p.add_argument("--pose", nargs=6, type=float, required=True, metavar=("X", "Y", "Z", "EX", "EY", "EZ"),
                   help="pose of O' [m, rad], R = Rx(ex) Ry(ey) Rz(ez)")
    p.add_argument("--twist", nargs=6, type=float, metavar=("VX", "VY", "VZ", "WX", "WY", "WZ"),
                   help="[p_dot, omega] [m/s, rad/s], omega in the fixed frame (default: rest)")
    p.add_argument("--accel", nargs=6, type=float, metavar=("AX", "AY", "AZ", "DWX", "DWY", "DWZ"),
                   help="[p_ddot, omega_dot] [m/s^2, rad/s^2] (default: 0)")
    p.add_argument("--ee", default=None, help="end-effector name (default: the robot's default, e.g. ee1)")
    p.add_argument("--robot", default="corhda", help="packaged robot name or YAML path")
    p.add_argument("--payload", type=float, default=None, help="payload at the pick point [kg] (default: YAML)")
    p.add_argument("--method", default="min_norm", choices=("min_norm", "weighted", "centroid"))
    p.add_argument("--backend", default="auto", choices=("auto", "polygon", "daqp", "quadprog"))
    p.add_argument("--f-min", type=float, default=None, help="lower FD bound [N] (default: tension.f_min_fd_n)")
    p.add_argument("--f-max", type=float, default=None, help="upper FD bound [N] (default: tension.f_max_n)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=_cmd_fd)

    q = sub.add_parser("workspace", help="wrench-feasible workspace map (Eqs. 2.56/2.57)",
                       description="Volume % of the task workspace (boxes bound the pick point P) in the "
                                   "total-orientation wrench-feasible workspace for a cone of half-angle psi.")
    q.add_argument("--psi", type=float, default=0.0, help="cone half-angle [deg] (0: pure translation)")
    q.add_argument("--grid", type=float, default=20.0, help="grid spacing [mm]")
    q.add_argument("--box", nargs=6, type=float, metavar=("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX"),
                   help="one box of P positions [m] instead of the YAML bins + conveyor")
    q.add_argument("--ee", default=None, help="end-effector name")
    q.add_argument("--robot", default="corhda", help="packaged robot name or YAML path")
    q.add_argument("--payload", type=float, default=None, help="payload at the pick point [kg] (default: YAML)")
    q.add_argument("--psi-step", type=float, default=5.0, help="cone sampling step in psi [deg]")
    q.add_argument("--beta-step", type=float, default=15.0, help="azimuth sampling step [deg]")
    q.add_argument("--boundary-only", action="store_true", help="test only psi' = 0 and the cone rim")
    q.add_argument("--no-interference", action="store_true", help="skip the cable-cable check (Eq. 2.57)")
    q.add_argument("--png", default=None, help="write a PNG map to this file")
    q.add_argument("--no-points", action="store_true", help="omit the per-point arrays from the JSON")
    q.add_argument("--progress", action="store_true", help="progress bar on stderr even if it is not a tty")
    q.add_argument("--quiet", action="store_true", help="no progress bar")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(handler=_cmd_workspace)
