#!/usr/bin/env python3
"""Controller compute per 1 ms tick (8 winches) without ROS: the vectorised ControllerCore
against a naive per-cable loop (one object per winch, the model terms of the improved HC-e
evaluated per tick from the plan rows with the same corhda_kinematics.winch functions),
measured in the same run on the same drive states.

Both replay an identical, pre-generated drive-state sequence (a slow plan with a pair switch
from 5,6 to 7,8 assembled as the nodes do, then a hold; FE = FE_set + noise, position =
the set-point of the last command + FE), and the bench
checks that the two produce the same commands and tension estimates before it reports times.
Prints numbers; asserts nothing about speed.

``--tune`` instead runs the simulation sweep that chose the HC-f / HC-tau gains (the one
closed-loop harness, corhda_eval.closed_loop; profile thesis_like, EE-2; docs/controller.md).

    . tools/env.sh && python bench/bench_controller.py [--tune]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from corhda_control.core import ControllerCore
from corhda_control.interfaces import DriveState
from corhda_control.params import controller_params
from corhda_control.plans import assemble_plan, hold_reference
from corhda_control.pretension import scheduled_tensions
from corhda_control.safety import State
from corhda_fd.pair_selection import PairSelector
from corhda_kinematics.robot import load_robot
from corhda_kinematics.winch import following_error_counts, motor_torque, tension_from_torque

POSE = np.array([0.50, 1.15, 0.9, 0.0, 0.0, 0.0])


def make_plan(robot, selector: PairSelector, n: int):
    """x from 0.50 to 0.70 m (crossing the x = 0.6 pair border) with a 3-4-5 law, assembled as
    the nodes do (corhda_control.plans.assemble_plan: IK, FD, pair selection with hysteresis)."""
    T = (n - 1) * robot.period_s
    t = np.linspace(0.0, 1.0, n)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    sd = (30 * t**2 - 60 * t**3 + 30 * t**4) / T
    sdd = (60 * t - 180 * t**2 + 120 * t**3) / T**2
    d = np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    built = assemble_plan(robot, "bench", POSE + s[:, None] * d, sd[:, None] * d, sdd[:, None] * d, ee=None,
                          selector=selector)
    return built.trajectory, built.force


class NaiveWinch:
    """One winch, scalar code: what a per-axis PLC function block ported line by line does. The
    improved HC-e (kind "hce"): model-rate feed-forward, drum inertia on the planned drum
    acceleration (cable minus the smoothed stretch), FE_set fed forward on the FC pair, the
    tension estimate with the drive's velocity-loop term, the debounced limits. The plan's
    pretension lift is part of the plan rows it reads (the core applies it when the plan starts)."""

    def __init__(self, robot, params, i, offset):
        self.r, self.p, self.i, self.off = robot, params, i, offset
        self.alpha = 0.0
        self.integral = 0.0
        self.ff_prev = 0.0
        self.fe_count = self.low_count = self.high_count = 0

    def stretch(self, l_ik, f):
        l_free = l_ik + self.r.geometry.drum_to_pulley_length_m
        return l_free, f * l_free / self.p.axial_stiffness_n

    def model(self, rows, k, moving):
        """theta, rate of the stretch and its acceleration at plan sample k (the core's terms:
        the stretch smoothed with the same zero-phase Gaussian, 'nearest' at the plan ends, then
        finite differences along the plan; no derivative at a hold)."""
        lengths, tensions = rows
        i, T = self.i, self.p.period_s
        l_free, s = self.stretch(float(lengths[k][i]), float(tensions[k][i]))
        if not moving:
            return l_free - s, 0.0, 0.0
        n = len(lengths)
        sigma = self.p.stretch_smoothing_s / T
        radius = int(4.0 * sigma + 0.5)               # scipy.ndimage.gaussian_filter1d's truncate = 4
        w = [math.exp(-0.5 * (x / sigma) ** 2) for x in range(-radius, radius + 1)] if sigma > 0 else [1.0]
        wsum = sum(w)

        def raw(j):
            j = min(max(j, 0), n - 1)
            return self.stretch(float(lengths[j][i]), float(tensions[j][i]))[1]

        def sv(j):                                    # smoothed stretch at sample j
            if sigma <= 0:
                return raw(j)
            return sum(wk * raw(j + x) for wk, x in zip(w, range(-radius, radius + 1), strict=True)) / wsum
        if k == 0:
            s_dot = (sv(1) - sv(0)) / T
        elif k == n - 1:
            s_dot = (sv(k) - sv(k - 1)) / T
        else:
            s_dot = (sv(k + 1) - sv(k - 1)) / (2 * T)
        kk = min(max(k, 1), n - 2)                    # end rows take their neighbour's value
        s_dd = (sv(kk + 1) - 2.0 * sv(kk) + sv(kk - 1)) / (T * T)
        return l_free - sv(k), s_dot, s_dd

    def step(self, rows, k, moving, v, a, f, fc, fe_act, vel, k_i):
        r, p = self.r, self.p
        l0, s_dot, s_dd = self.model(rows, k, moving)
        theta = r.winch.counts_per_m * l0 + self.off
        a_drum = a - s_dd
        tau = float(motor_torque(r.winch, r.friction, f, v, a_drum))
        fe_set = float(following_error_counts(r.drive, tau))
        e = fe_set - fe_act
        if fc and self.alpha <= 0.0:
            self.integral = 0.0                       # Delta_theta = -FE_set + I starts at the PC command
        a_new = self.alpha + (p.blend_delta_rad if fc else -p.blend_delta_rad)
        self.alpha = 0.0 if a_new < 1e-12 else (math.pi / 2 if a_new > math.pi / 2 - 1e-12 else a_new)
        h = math.sin(self.alpha) ** 2
        if h > 0.0:
            i_new = self.integral - k_i * p.period_s * e
            self.integral = min(max(i_new, -p.integrator_limit_counts), p.integrator_limit_counts)
        cmd = theta - (1.0 - h) * fe_set + h * (-fe_set + self.integral)
        ff = r.winch.counts_per_m * (v - s_dot)
        fe_c = fe_act + (vel - self.ff_prev) / r.drive.position_gain_per_s
        f_est = float(tension_from_torque(r.winch, r.friction, fe_c / r.drive.fe_per_torque_counts_per_nm, v,
                                          a_drum))
        self.ff_prev = ff
        self.fe_count = self.fe_count + 1 if abs(fe_act - fe_set) > p.fe_error_limit_counts else 0
        self.low_count = self.low_count + 1 if f_est < p.tension_stop_min_n else 0
        self.high_count = self.high_count + 1 if f_est > p.tension_stop_max_n else 0
        return cmd, ff, f_est


def tune() -> None:
    """Closed-loop sweep of the constant K_i of HC-f and HC-tau (and HC-e/IKC for reference)."""
    from corhda_eval.closed_loop import LockstepLoop, LoopSpec, Trajectory
    from corhda_eval.metrics import pooled_id2
    from corhda_kinematics.motion_laws import Polynomial345

    a = np.array([0.50, 1.15, 0.90, 0.0, 0.0, 0.0])
    b = np.array([0.70, 1.20, 0.85, 0.0, 0.0, 0.0])
    slow = Trajectory.waypoints([a, b], 1.5, law=Polynomial345())
    print("slow 1.5 s plan A -> B with pair switch 5,6 -> 7,8; EE-2; plant thesis_like; id2 in %")
    print(f"{'kind':10s} {'K_i':>10s} {'FC id2':>7s} {'PC id2':>7s} {'min f':>6s} {'hold std':>8s}  note")
    runs = [("hce", None), ("hce_thesis", None), ("ikc", None)]
    runs += [("hcf", g) for g in (3e3, 1e4, 3e4, 6e4, 1.2e5, 2.4e5, 4.8e5)]
    runs += [("hctau", g) for g in (1e5, 2e5, 4e5, 8e5, 1.6e6, 3.2e6, 6.4e6)]
    for kind, g in runs:
        over = {} if g is None else {"k_i_min": g, "k_i_max": g}
        loop = LockstepLoop(LoopSpec(kind=kind, ee="ee2", profile="thesis_like", controller_overrides=over),
                            start_pose=a)
        try:
            loop.tension_up(settle_s=0.0)
        except RuntimeError as exc:
            print(f"{kind:10s} {g if g else 0:10.3g} {'-':>7s} {'-':>7s} {'-':>6s} {'-':>8s}  failed: {exc}")
            continue
        pid, status, _ = loop.run_trajectory(slow, "slow", extra_s=0.3)
        rec = loop.record()
        w = rec.window(pid)
        t, d, fc = rec.f_true[w], rec.f_des[w], rec.fc[w]
        hold = rec.f_true[rec.window("hold")][-150:][:, fc[-1]]
        print(f"{kind:10s} {loop.params.k_i_max:10.3g} {pooled_id2(t, d, fc):7.2f} {pooled_id2(t, d, ~fc):7.2f} "
              f"{t.min():6.1f} "
              f"{hold.std(axis=0).max():8.3f}  {status}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=2000, help="plan samples (1 ms each)")
    ap.add_argument("--hold", type=int, default=500, help="hold ticks after the plan")
    ap.add_argument("--tune", action="store_true", help="run the HC-f/HC-tau gain sweep instead")
    args = ap.parse_args()
    if args.tune:
        tune()
        return

    robot = load_robot("corhda")
    # lookahead 0: the naive loop answers each state with the command of the same sample (the
    # compute per tick does not depend on d; the core's d-sample shift is tested elsewhere)
    params = controller_params(robot, "hce", tension_ramp_s=0.05, lookahead_ticks=0)
    m = robot.num_cables
    selector = PairSelector.from_robot(robot, use_index=False)
    hold = hold_reference(robot, None, selector, POSE)
    traj, force = make_plan(robot, selector, args.samples)
    rng = np.random.default_rng(0)
    z = np.zeros(m)

    def state(k, fe, vel, core):
        """The state of tick k from a plausible drive: it followed the core's last command (the
        set-point interpolated over the period with the velocity feed-forward, what the drive's FE
        is taken against) and reports position = set-point + FE. A reading that stood still while
        the commands moved would be, rightly, a stuck encoder to the core's monitor."""
        fe = np.rint(fe)
        cmd = core.last_command
        setpoint = z if cmd is None else (np.asarray(cmd.position_counts, dtype=float)
                                          + np.asarray(cmd.velocity_ff_counts_per_s, dtype=float) * params.period_s)
        return DriveState(tick=k, position_counts=np.rint(setpoint + fe).astype(np.int64), following_error_counts=fe,
                          torque_nm=z.copy(), velocity_counts_per_s=vel, status_word=np.zeros(m, dtype=int))

    def new_core():
        core = ControllerCore(robot, params)
        core.set_hold(hold.pose, hold.lengths_m, hold.tensions_n, hold.fc_mask)
        core.set_homing(np.zeros(m))
        core.tick(state(0, z, z.copy(), core))
        core.enable()
        j = 0
        while core.state is not State.ACTIVE:      # a well-behaved plant: FE = FE_set
            j += 1
            core.tick(state(j, core.ref.fe_set_counts if core.ref is not None else z, z.copy(), core))
            assert j < 5000, core.faults
        core.submit_trajectory(traj)
        core.submit_force_plan(force)
        return core, j

    # --- generate the state sequence once (FE = FE_set + noise, velocity = feed-forward + noise)
    core, k = new_core()
    states, refs = [], []
    for _ in range(args.samples + args.hold):
        k += 1
        fe = core.ref.fe_set_counts + rng.normal(0.0, 20.0, m)
        ff = np.asarray(core.last_command.velocity_ff_counts_per_s, dtype=float)
        st = state(k, fe, ff + rng.normal(0.0, 2000.0, m), core)
        states.append(st)
        core.tick(st)
        refs.append((core.ref.sample, core.ref.moving, core.ref.lengths_m, core.ref.rates_mps,
                     core.ref.accels_mps2, core.ref.tensions_n, core.ref.fc_mask))

    # --- vectorised core on the sequence (fresh core brought to the same state)
    c, _ = new_core()
    dtheta0 = c.law.pid.integral.copy()
    t0 = time.perf_counter()
    out_vec, est_vec = [], []
    for st in states:
        out_vec.append(c.tick(st).position_counts)
        est_vec.append(c.tension_est)
    dt_vec = time.perf_counter() - t0
    cmd_vec, est_vec = np.array(out_vec), np.array(est_vec)

    # --- naive per-cable loop on the same sequence and the same plan rows
    winches = [NaiveWinch(robot, params, i, 0.0) for i in range(m)]
    for i in np.flatnonzero(hold.fc_mask):     # start where the core started: FC pair active
        winches[i].alpha = math.pi / 2
        winches[i].integral = float(dtheta0[i])
    for w in winches:
        w.ff_prev = 0.0
    ki_beta = 0.0
    d_ki = (math.pi / 2) * params.period_s / params.k_i_ramp_s
    # the plan's tensions as the executor lifts them when it starts the plan (pretension scheduling
    # with its constant floor, as corhda_control.executor calls it;
    # a per-plan computation shared by both: the per-tick law is what is compared)
    lifted = scheduled_tensions(robot, traj.poses, traj.accels_mps2, force.tensions_n, params.pretension_margin_n,
                                params.pretension_accel_ref_mps2, params.pretension_smoothing_s, params.period_s,
                                floor_n=params.pretension_floor_n, cap_margin_n=params.pretension_cap_margin_n)
    plan_rows = (traj.lengths_m.tolist(), lifted.tolist())
    out = np.zeros((len(states), m))
    est = np.zeros((len(states), m))
    t0 = time.perf_counter()
    for k, (st, (sample, moving, lk, vk, ak, fk, mk)) in enumerate(zip(states, refs, strict=True)):
        ki_beta = min(ki_beta + d_ki, math.pi / 2) if moving else max(ki_beta - d_ki, 0.0)
        k_i = params.k_i_min + (params.k_i_max - params.k_i_min) * math.sin(ki_beta) ** 2
        fe_act, vel = st.following_error_counts, st.velocity_counts_per_s
        if moving:
            rows, kk = plan_rows, int(sample)
        else:
            rows, kk = ([lk.tolist()], [fk.tolist()]), 0      # the hold: the pose the plan ended at
        for i, w in enumerate(winches):
            out[k, i], _, est[k, i] = w.step(rows, kk, moving, float(vk[i]), float(ak[i]), float(fk[i]),
                                             bool(mk[i]), float(fe_act[i]), float(vel[i]), k_i)
    dt_naive = time.perf_counter() - t0

    dev = np.abs(out - cmd_vec).max()
    dev_est = np.abs(est - est_vec).max()
    n = len(states)
    print(f"controller tick, {m} winches, {n} ticks ({args.samples} plan + {args.hold} hold), HC-e (improved), "
          f"no ROS")
    print(f"  vectorised ControllerCore.tick : {dt_vec / n * 1e6:8.1f} us/tick  "
          f"({dt_vec / n / params.period_s * 100:.1f} % of the 1 ms period)")
    print(f"  naive per-cable loop           : {dt_naive / n * 1e6:8.1f} us/tick")
    print(f"  speed-up                       : {dt_naive / dt_vec:8.1f} x")
    print(f"  max |command difference|       : {dev:.3g} counts (same law, same states)")
    print(f"  max |estimate difference|      : {dev_est:.3g} N")
    print(f"  final state {c.state.value}, plan events {[e.status for e in c.pop_events()]}")
    if dev > 1e-6 or dev_est > 1e-6:
        raise SystemExit("the naive loop does not compute what the core computes: no timing reported as valid")


if __name__ == "__main__":
    main()
