"""Workspace benchmark: the pure-translation CORHDA map on a 20 mm grid and the cone maps.

Prints map times, poses per second (vectorised) against a per-point loop baseline measured in
the same run, the volume percentages of the task workspace for psi = 0, 10, 20, 30, 35 deg
(one total-orientation run up to 35 deg gives every smaller cone), and the force-controlled
pair assignment of the FD sensitivity index. Target (issue [S3]): 20 mm translation map < 1 min.

Run: PYTHONPATH=src/corhda_kinematics:src/corhda_fd .venv/bin/python bench/bench_workspace.py [--png DIR]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from corhda_fd.force_distribution import hold_distribution
from corhda_fd.force_pairs import load_force_pairs
from corhda_fd.pair_selection import pair_map, side_assignment
from corhda_fd.workspace import plot_workspace, workspace_map
from corhda_kinematics.robot import load_robot


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--grid", type=float, default=20.0, help="grid spacing [mm]")
    ap.add_argument("--psi-max", type=float, default=35.0, help="largest cone half-angle [deg]")
    ap.add_argument("--png", default=None, help="directory for PNG maps")
    ap.add_argument("--ee", default="ee1")
    args = ap.parse_args()
    robot = load_robot("corhda")

    t0 = time.perf_counter()
    tr = workspace_map(robot, args.ee, psi_deg=0.0, grid_mm=args.grid)
    t_tr = time.perf_counter() - t0
    n = tr.feasible.size
    print(f"pure translation, {args.grid:g} mm grid, {args.ee}: {n} points in {t_tr:.3f} s "
          f"({n / t_tr:,.0f} points/s); volume {tr.volume_percent:.1f} % of the task workspace")

    # baseline: the same check point by point (IK + dynamics + FD per call)
    sub = tr.points_m[:: max(1, n // 300)]
    off = robot.geometry.pick_offset_m
    t0 = time.perf_counter()
    for p in sub:
        hold_distribution(robot, args.ee, np.r_[p - off, 0.0, 0.0, 0.0])
    t_loop = (time.perf_counter() - t0) / sub.shape[0]
    print(f"per-point loop baseline: {1.0 / t_loop:,.0f} points/s (vectorised map is {t_loop * n / t_tr:.0f}x faster)")

    t0 = time.perf_counter()
    cone = workspace_map(robot, args.ee, psi_deg=args.psi_max, grid_mm=args.grid, psi_step_deg=5.0,
                         beta_step_deg=15.0)
    t_cone = time.perf_counter() - t0
    print(f"cone up to {args.psi_max:g} deg (psi step 5 deg, beta step 15 deg, {cone.n_orientations} orientations): "
          f"{cone.n_poses_evaluated:,} poses in {t_cone:.1f} s ({cone.n_poses_evaluated / t_cone:,.0f} poses/s)")
    print("volume % of the task workspace in W_TO (static, gravity only, cable interference d_c = 3 mm):")
    for psi in (0.0, 10.0, 20.0, 30.0, 35.0):
        if psi <= args.psi_max:
            print(f"  psi = {psi:4.0f} deg: {cone.volume_percent_at(psi):5.1f} %")
    print(f"  (wrench-infeasible at some orientation: {np.sum(~cone.wrench_feasible)} points, "
          f"cable interference: {np.sum(~cone.interference_free)} points of {n})")

    low, high, det = side_assignment(robot, grid_mm=args.grid)
    pm = pair_map(robot, grid_mm=args.grid)
    best = pm.sigma_n.min(axis=1)
    print(f"pair index (R = I, task grid): x < 0.6 m -> cables {low}, x > 0.6 m -> cables {high} "
          f"(configured low_side_pair {tuple(load_force_pairs(robot).low_side_pair)}); "
          f"votes low side {det['low_votes']}, high side {det['high_votes']}")
    print(f"  sigma of the best pair: median {np.median(best):.2f} N, max {best.max():.2f} N, "
          f"{100 * np.mean(best < 2.0):.1f} % of points below 2 N")
    if args.png:
        os.makedirs(args.png, exist_ok=True)
        plot_workspace(tr, os.path.join(args.png, "workspace_translation.png"))
        plot_workspace(cone, os.path.join(args.png, f"workspace_cone_{args.psi_max:g}.png"))
        print(f"PNGs in {args.png}")


if __name__ == "__main__":
    main()
