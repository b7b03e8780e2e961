"""Plant stepping speed without ROS, and the internal-step convergence study.

    PYTHONPATH=src/corhda_kinematics:src/corhda_hw_sim .venv/bin/python bench/bench_plant.py [--convergence]

Speed: 1 ms I/O periods of the 8-cable plant (thesis-like profile, noise on) at the chosen
internal step, at rest and on an open-loop cycle, for each available backend, against a
naive baseline measured in the same run: the numpy path re-solving the full ik.py pulley
IK at every sub-step. Prints us per period, real-time factor and sub-steps per second.

--convergence: tension and pose differences of the open-loop cycles between internal steps
(the table in docs/simulator.md).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from corhda_drive.drive_io import DriveCommand
from corhda_hw_sim.openloop import open_loop_commands, point_to_point, static_tensions
from corhda_hw_sim.plant import Plant
from corhda_hw_sim.profiles import load_profile
from corhda_kinematics.ik import inverse_kinematics_rot

HOME = [0.6, 1.15, 0.9, 0.0, 0.0, 0.0]


class NaivePlant(Plant):
    """Baseline: the obvious implementation, full ik.py pulley IK at every sub-step."""

    def __init__(self, profile):
        super().__init__(profile, backend="numpy")

    def _cable_state(self):
        p_o = self._p - self._R @ self.body.com_m
        ik = inverse_kinematics_rot(self.geometry, p_o, self._R)
        self._A = ik.exit_points_m[0].T.copy()
        self._arcspan = ik.lengths_m[0] - ik.straight_m[0] + self.span_m
        return super()._cable_state()


def cycles():
    slow = point_to_point([HOME, [0.75, 1.05, 1.0, 0.05, -0.05, 0.08], HOME], [0.4, 0.4], dwell_s=0.15)
    fast = point_to_point([HOME, [0.85, 1.0, 1.1, 0.0, 0.0, 0.1], HOME], [0.18, 0.18], dwell_s=0.1)
    return {"slow": open_loop_commands(slow, "corhda"), "fast": open_loop_commands(fast, "corhda")}


def run(plant, cmds, ticks=None, record=False):
    plant.reset(cmds.trajectory.poses[0], cmds.tensions_n[0])
    en = np.ones(plant.m, bool)
    k_end = cmds.position_counts.shape[0] if ticks is None else ticks
    out = []
    t0 = time.perf_counter()
    for k in range(k_end):
        k2 = min(k, cmds.position_counts.shape[0] - 1)
        plant.step(DriveCommand(cmds.position_counts[k2], cmds.velocity_ff_counts_per_s[k2], en))
        if record:
            out.append(np.concatenate([plant.tensions_n, plant.ground_truth().pose]))
    return time.perf_counter() - t0, (np.array(out) if record else None)


def run_hold(plant, ticks):
    pose = np.array(HOME)
    plant.reset(pose, static_tensions(plant.robot, plant.body, pose))
    cmd = plant.hold_command()
    t0 = time.perf_counter()
    for _ in range(ticks):
        plant.step(cmd)
    return time.perf_counter() - t0


def speed(ticks: int) -> None:
    prof = load_profile("thesis_like")
    cmds = cycles()["slow"]
    n_sub = prof.substeps_per_period
    print(f"profile {prof.name}: {prof.robot.num_cables} cables, {n_sub} sub-steps of "
          f"{prof.substep_s * 1e6:.1f} us per 1 ms period, drive loop {prof.drive.loop_rate_hz:.0f} Hz")
    rows = []
    candidates = [("naive (ik.py every sub-step)", lambda: NaivePlant(prof)),
                  ("numpy", lambda: Plant(prof, backend="numpy"))]
    try:
        import numba  # noqa: F401

        candidates.append(("numba", lambda: Plant(prof, backend="numba")))
    except ImportError:
        print("numba not installed: compiled backend skipped")
    for name, make in candidates:
        pl = make()
        run(pl, cmds, ticks=20)                                  # warm-up (and JIT)
        n = ticks if not name.startswith("naive") else max(ticks // 5, 100)
        t_hold = run_hold(pl, n) / n
        t_move, _ = run(pl, cmds, ticks=n)
        t_move /= n
        rows.append((name, t_hold, t_move))
    base = rows[0][2]
    print(f"{'backend':32s} {'hold us/tick':>13s} {'RT hold':>8s} {'cycle us/tick':>14s} {'RT cycle':>9s}"
          f" {'substeps/s':>11s} {'vs naive':>9s}")
    for name, th, tm in rows:
        print(f"{name:32s} {th * 1e6:13.1f} {1e-3 / th:8.1f} {tm * 1e6:14.1f} {1e-3 / tm:9.1f}"
              f" {n_sub / tm:11.0f} {base / tm:8.1f}x")


def convergence() -> None:
    base = load_profile("nominal")
    for cname, cmds in cycles().items():
        v = np.max(np.linalg.norm(cmds.trajectory.twists[:, :3], axis=1))
        a = np.max(np.linalg.norm(cmds.trajectory.accels[:, :3], axis=1))
        print(f"cycle {cname}: {cmds.position_counts.shape[0]} ms, peak {v:.2f} m/s, {a:.1f} m/s^2, "
              f"FD tensions {cmds.tensions_n.min():.1f}..{cmds.tensions_n.max():.1f} N")
        res = {}
        for loop, nsub in ((4000, 1), (4000, 2), (4000, 4), (4000, 8), (4000, 16), (8000, 1), (8000, 8)):
            prof = replace(base, drive=replace(base.drive, loop_rate_hz=float(loop)),
                           sim=replace(base.sim, substeps_per_drive_update=nsub))
            _, rec = run(Plant(prof), cmds, record=True)
            res[(loop, nsub)] = rec
        ref = res[(4000, 16)]
        print(f"  {'drive Hz':>8s} {'dt us':>7s} {'max|df| vs dt/2 N':>18s} {'max|df| vs ref N':>17s}"
              f" {'max|dp| vs ref um':>18s}")
        for (loop, nsub), rec in res.items():
            dt = 1e6 / loop / nsub
            half = res.get((loop, nsub * 2))
            dh = f"{np.max(np.abs(rec[:, :8] - half[:, :8])):.4f}" if half is not None else "-"
            if loop == 4000:
                dr = f"{np.max(np.abs(rec[:, :8] - ref[:, :8])):.4f}"
                dp = f"{np.max(np.abs(rec[:, 8:11] - ref[:, 8:11])) * 1e6:.2f}"
            else:
                dr = f"{np.max(np.abs(rec[:, :8] - res[(8000, 8)][:, :8])):.4f}" if nsub == 1 else "-"
                dp = "-"
            print(f"  {loop:8d} {dt:7.2f} {dh:>18s} {dr:>17s} {dp:>18s}")
        d48 = np.max(np.abs(res[(4000, 2)][:, :8] - res[(8000, 1)][:, :8]))
        print(f"  same 125 us step, drive loop 4 kHz vs 8 kHz: max|df| = {d48:.4f} N")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--convergence", action="store_true")
    args = ap.parse_args()
    speed(args.ticks)
    if args.convergence:
        convergence()


if __name__ == "__main__":
    main()
