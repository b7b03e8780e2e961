"""Unit tests of the in-process lockstep runner (corhda_eval.closed_loop): trajectories, plan
assembly, record alignment and indices, the armed-stop replay, the IKC homing assumption, the
two-winch bench truth, and the transport (lookahead, latency, the drive-side SetpointQueue)."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_control.plans import assemble_plan
from corhda_control.pretension import floor_lift
from corhda_drive import setpoint_queue as sq
from corhda_drive.drive_io import DriveCommand
from corhda_eval import metrics
from corhda_eval.closed_loop import (
    DRIVE_EVENTS,
    BenchLoop,
    LatencyModel,
    LockstepLoop,
    LoopRecord,
    LoopSpec,
    Trajectory,
    TwoWinchBench,
)
from corhda_fd.force_distribution import hold_distribution
from corhda_fd.force_pairs import load_force_pairs
from corhda_fd.pair_selection import PairSelector
from corhda_kinematics.ik import inverse_kinematics
from corhda_kinematics.motion_laws import DoubleS
from corhda_kinematics.robot import load_robot

A = np.array([0.50, 1.15, 0.90, 0.0, 0.0, 0.0])
B = np.array([0.70, 1.15, 0.90, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def robot():
    return load_robot("corhda")


def test_trajectory_waypoints_peaks_and_concatenation():
    law, T = DoubleS.from_peaks(0.2, 1.0, 10.0)
    tr = Trajectory.waypoints([A, B], T, law=law)
    pk = tr.peaks()
    assert pk["v_mps"] == pytest.approx(1.0, rel=2e-3)
    assert pk["a_mps2"] == pytest.approx(10.0, rel=2e-3)
    # the velocity integrates to the displacement (trapezoid rule at 1 ms)
    disp = np.trapezoid(tr.twist[:, 0], dx=tr.period_s)
    assert disp == pytest.approx(0.2, abs=1e-6)
    back = Trajectory.waypoints([B, A], T, law=law)
    both = tr.then(back)
    assert both.num_samples == tr.num_samples + back.num_samples - 1
    np.testing.assert_allclose(both.poses[-1], A)
    with pytest.raises(ValueError, match="starts"):
        tr.then(tr)
    with pytest.raises(ValueError, match="poses"):
        Trajectory(np.zeros((1, 6)), np.zeros((1, 6)), np.zeros((1, 6)))
    with pytest.raises(ValueError, match="twist"):
        Trajectory(tr.poses, tr.twist[:-1], tr.accel)


def test_plan_assembly_switches_the_pair_across_the_split_plane(robot):
    tr = Trajectory.waypoints([A, B], 1.0)
    sel = PairSelector.from_robot(robot, use_index=False)
    built = assemble_plan(robot, "p", tr.poses, tr.twist, tr.accel, ee="ee2", selector=sel)
    assert built.fd.all_feasible
    np.testing.assert_allclose(built.trajectory.lengths_m, inverse_kinematics(robot.geometry, tr.poses).lengths_m)
    fc = built.force.fc_mask
    assert fc[0].tolist() == [False] * 4 + [True, True, False, False]       # 5,6 at x = 0.5
    assert fc[-1].tolist() == [False] * 6 + [True, True]                    # 7,8 at x = 0.7
    switch = np.flatnonzero(np.diff(built.fc_cables[:, 0]))[0]
    fp = load_force_pairs(robot)
    assert tr.poses[switch + 1, 0] > fp.split_m + fp.hysteresis_m - 1e-3
    assert built.last_pair == (7, 8)
    # a plan starting in the hysteresis band keeps the pair it continues from
    mid = Trajectory.waypoints([np.r_[0.605, A[1:]], B], 0.5)
    keep = assemble_plan(robot, "k", mid.poses, mid.twist, mid.accel, ee="ee2", selector=sel, initial_pair=(5, 6))
    assert keep.fc_cables[0].tolist() == [5, 6]
    # a higher FD lower limit raises the planned tensions to it
    b50 = assemble_plan(robot, "q", tr.poses, tr.twist, tr.accel, ee="ee2", selector=sel, f_min_n=50.0)
    assert b50.force.tensions_n.min() >= 50.0 - 1e-6 > built.force.tensions_n.min()


@pytest.fixture(scope="module")
def short_run():
    loop = LockstepLoop(LoopSpec(kind="hce", truth_every_ticks=2), start_pose=A)
    loop.tension_up(settle_s=0.3)
    tr = Trajectory.waypoints([A, B], 0.8)
    pid, status, _ = loop.run_trajectory(tr, "move")
    loop.hold(0.1)
    return loop, tr, pid, status, loop.record()


def test_record_windows_alignment_and_hold(short_run, robot):
    loop, tr, pid, status, rec = short_run
    assert status == "finished"
    w = rec.window(pid)
    assert w.sum() == tr.num_samples - 1                     # sample 0 is the held state, not replayed
    np.testing.assert_array_equal(rec.sample[w], np.arange(1, tr.num_samples))
    np.testing.assert_allclose(rec.pose_plan[w], tr.poses[1:])
    assert rec.window("tensioning").sum() > 0 and rec.window("hold").sum() > 0
    assert not (rec.window("plan") & rec.window("hold")).any()
    # truth every 2 ticks, aligned to rows
    assert np.all(np.diff(rec.truth_index) == 2)
    assert rec.pose_true.shape == (rec.truth_index.size, 6)
    # holding before the plan: desired = hold FD at the start pose (lifted by the kind's constant
    # pretension floor), FC pair on it, all cables taut
    hold = rec.window("hold") & (np.arange(rec.num_ticks) < np.flatnonzero(w)[0])
    f_hold = floor_lift(robot, A, hold_distribution(robot, "ee2", A).tensions_n[0], loop.params.pretension_floor_n,
                        loop.params.pretension_cap_margin_n)
    np.testing.assert_allclose(rec.f_des[hold][-1], f_hold)
    fc = rec.fc[hold][-1]
    np.testing.assert_allclose(rec.f_true[hold][-100:, fc].mean(axis=0), f_hold[fc], atol=2.0)
    assert rec.f_true[w].min() >= robot.tension.f_min_n
    # EE follows the plan to within a few mm (mismatch profile, slow move)
    assert rec.pose_error_mm(w).max() < 5.0
    with pytest.raises(KeyError, match="no plan"):
        rec.window(["nope"])


def test_record_indices_match_a_direct_computation(short_run):
    _, _, pid, _, rec = short_run
    w = rec.window(pid)
    ix = rec.indices(w, source="true")
    fa, fd = rec.f_true[w], rec.f_des[w]
    np.testing.assert_allclose(ix.id1_n, np.abs(fa - fd).mean(axis=0))
    np.testing.assert_allclose(ix.id2_pct, (np.abs(fa - fd) / fd).mean(axis=0) * 100.0)
    np.testing.assert_allclose(rec.time_below(20.0, w), 1e-3 * (fa < 20.0).sum(axis=0))
    cells = rec.indices(w)                  # load cells: truth + 0.5 N noise
    assert np.all(np.abs(cells.id1_n - ix.id1_n) < 1.0)


def _synthetic_record(f_est: np.ndarray) -> LoopRecord:
    k, m = f_est.shape
    z = np.zeros((k, m))
    e = np.zeros((0, m))
    return LoopRecord(period_s=1e-3, kind="hce", ee="ee2", profile="x", f_min_n=20.0, f_max_n=350.0,
                      stop_threshold_n=5.0, stop_debounce_ticks=50, transport={},
                      tick=np.arange(k), phase=np.full(k, 2, np.int8), plan=np.zeros(k, np.int32), plan_ids=("p",),
                      sample=np.arange(k), state=np.zeros(k, np.int8), drive_event=np.zeros(k, np.int8),
                      f_true=z, f_cell=z, f_des=z + 30.0,
                      f_est=f_est, fe_set=z, fe_act=z, tau_des=z, tau_meas=z, h=z, fc=z > 0, v_plan=z, a_plan=z,
                      pose_plan=np.zeros((k, 6)), cmd=z, v_ff=z, vel=z, truth_index=np.zeros(0, np.int64),
                      pose_true=np.zeros((0, 6)),
                      motor_speed_radps=e, motor_torque_nm=e, events=(), faults=())


def test_estimate_stop_row_is_the_debounced_low_limit():
    rng = np.random.default_rng(3)
    f = 30.0 + rng.normal(0.0, 1.0, (400, 3))
    f[100:115, 0] = 0.0            # 15 ticks low: no trip
    f[200:260, 2] = -3.0           # cable 3 low from row 200: trips at row 219
    f[250:300, 1] = 1.0            # cable 2 later
    rec = _synthetic_record(f)
    assert rec.estimate_stop_row(debounce_ticks=20) == (219, 2)
    # a second, plain implementation of the same rule
    run = np.zeros(3, int)
    first = None
    for r in range(400):
        run = np.where(f[r] < 5.0, run + 1, 0)
        if first is None and (run >= 20).any():
            first = (r, int(np.argmax(run >= 20)))
    assert first == (219, 2)
    mask = np.arange(400) >= 230
    assert rec.estimate_stop_row(mask=mask, debounce_ticks=20) == (249, 2)
    assert rec.estimate_stop_row(threshold_n=-5.0, debounce_ticks=20) is None
    # the default is the run's slack-stop rule (here 5 N for 50 ticks): the 60-tick run on cable 3 trips at 249
    assert rec.estimate_stop_row() == (249, 2)


def test_ikc_homing_assumption_tensioned_vs_slack(robot):
    """Tensioned homing keeps the IKC's hold tensions near the FD at the home pose; slack-cable
    offsets lose about 2/3 of every tension to the drive spring (20 N/mm in series with the cable)."""
    home = np.asarray(robot.home_pose, dtype=float)
    f_hold = hold_distribution(robot, "ee2", home).tensions_n[0]
    out = {}
    for tensioned in (True, False):
        loop = LockstepLoop(LoopSpec(kind="ikc", ikc_homed_tensioned=tensioned), start_pose=home)
        loop.tension_up(settle_s=0.4)
        rec = loop.record()
        out[tensioned] = rec.f_true[-200:].mean(axis=0)
    ratio_t = out[True] / f_hold
    ratio_s = out[False] / f_hold
    assert np.all(np.abs(ratio_t - 1.0) < 0.2), ratio_t
    # per cable, the drive spring in series with the cable would keep k_d / (k_d + k_c) ~ 0.37; the free
    # EE redistributes it (the lower cables lose most), so the slack-homed IKC keeps well under half
    w = robot.winch
    k_drive = w.counts_per_rad / (w.drum_radius_m**2 * robot.drive.fe_per_torque_counts_per_nm)   # ~20.3 N/mm
    ik = inverse_kinematics(robot.geometry, home)
    k_cable = 8.0e4 / (ik.lengths_m[0] + robot.geometry.drum_to_pulley_length_m)       # thesis_like EA
    series = k_drive / (k_drive + k_cable)
    assert np.all(ratio_s < 0.5) and abs(ratio_s.mean() - series.mean()) < 0.1, (ratio_s, series)
    assert np.all(out[False][4:] < robot.tension.f_min_n)                 # every lower cable below f_min


def test_fast_cycle_refinements_are_inactive_at_rest():
    """The refinements act on a changing theta / FE_set only: at rest the model-rate and the
    cable-rate feed-forward are the same, and the scheme as written ends on the same hold (the
    improved kind's constant pretension floor, a different hold FD, is off here)."""
    res = {}
    off = {"pretension_floor_n": 0.0}
    for name, kind, kw in (("base", "hce", off), ("cable_rate", "hce", {"velocity_feedforward": "cable_rate", **off}),
                           ("thesis", "hce_thesis", {})):
        loop = LockstepLoop(LoopSpec(kind=kind, controller_overrides=kw), start_pose=A)
        loop.tension_up(settle_s=0.3)
        res[name] = loop.record().f_true[-50:].mean(axis=0)
    np.testing.assert_array_equal(res["base"], res["cable_rate"])
    np.testing.assert_allclose(res["thesis"], res["base"], atol=1.5)


def test_two_winch_bench_statics_and_hold():
    bench_robot = load_robot("bench2")
    m = bench_robot.ee("loadcell").mass_kg
    f0 = np.array([50.0 + m * 9.81, 50.0])
    rig = TwoWinchBench("thesis_like", bench_robot, "loadcell", 0.8, f0)
    f, slack = rig.tension()
    np.testing.assert_allclose(f, f0, rtol=1e-9)
    assert not slack.any()
    hold = rig.hold_command()
    for _ in range(300):
        rig.step(DriveCommand(hold.position_counts, hold.velocity_ff_counts_per_s, hold.enable))
    f, _ = rig.tension()
    assert abs(rig.y - 0.8) < 2e-4                      # held in place
    assert f[0] - f[1] == pytest.approx(m * 9.81, abs=0.5)   # static equilibrium of the EE
    with pytest.raises(Exception, match="2-cable"):
        TwoWinchBench("thesis_like", load_robot("corhda"), "ee2", 0.8)


def test_bench_loop_tracks_a_constant_force():
    bl = BenchLoop(kind="hce", y_m=0.8, f_lower_n=50.0)
    bl.tension_up()
    n = 1001
    s = DoubleS()                                   # the bench law
    prof = s.evaluate(np.linspace(0.0, 1.0, n))
    T = 1.0
    pid, status = bl.run_plan(0.8 + prof.s, prof.ds / T, prof.dds / T**2, 50.0, "up")
    rec = bl.record()
    assert status == "finished"
    w = rec.window(pid)
    assert abs(rec.pose_true[rec.truth_rows(w)][-1, 1] - 1.8) < 5e-3
    ix = metrics.tension_indices(rec.f_true[w], rec.f_des[w], 20.0, 350.0)
    assert ix.id2_pct[1] < 5.0                     # the FC (lower) cable, thesis Table 5.12: <= 5.2 %


# ----------------------------------------------------------------------------------------
# transport: lookahead, latency, the drive-side queue


def _move_record(**spec) -> LoopRecord:
    loop = LockstepLoop(LoopSpec(kind="hce", truth_every_ticks=1, **spec), start_pose=A)
    loop.tension_up(settle_s=0.05)
    loop.run_trajectory(Trajectory.waypoints([A, B], 0.4), "move", extra_s=0.1)
    loop.hold(0.05)
    return loop.record()


def test_zero_lookahead_and_latency_through_the_queue_is_the_classic_lockstep():
    """d = 0 and zero latency: every command goes through SetpointQueue and is applied in the
    tick it answers, bit for bit what the command -> plant lockstep gives."""
    direct = _move_record(lookahead_ticks=0, drive_queue=False)
    queued = _move_record(lookahead_ticks=0, drive_queue=True, latency=LatencyModel.zero())
    for name in ("f_true", "f_est", "fe_act", "fe_set", "f_des", "pose_true", "motor_torque_nm"):
        np.testing.assert_array_equal(getattr(queued, name), getattr(direct, name), err_msg=name)
    assert set(queued.drive_event.tolist()) == {DRIVE_EVENTS.index(sq.APPLIED)}
    assert queued.starved_ticks() == 0 and queued.transport["applied"] == queued.num_ticks


def test_lookahead_runs_the_reference_ahead_and_records_it_aligned():
    """With d ticks of lookahead the plan is commanded d ticks earlier; the record compares each
    state with the reference of ITS tick, so the desired tensions of the plan rows are the same."""
    d0 = _move_record(lookahead_ticks=0, drive_queue=False)
    d3 = _move_record(lookahead_ticks=3)
    w0, w3 = d0.window("move"), d3.window("move")
    assert w0.sum() == w3.sum()
    np.testing.assert_allclose(d3.f_des[w3], d0.f_des[w0])
    assert d3.starved_ticks() == 0 and d3.transport["lookahead_ticks"] == 3
    assert abs(d3.f_true[w3].min() - d0.f_true[w0].min()) < 3.0


def test_status_rows_carry_the_reference_of_the_command_tick():
    """ControllerStatus rows are stamped with the command's tick k + d (the node, the report), so
    the snapshot gives that command's reference (plan sample, FE_set, desired tensions) and the FE
    measured at tick k; the reference of tick k (what the FE is compared with) is d samples older."""
    d = 3
    loop = LockstepLoop(LoopSpec(kind="hce", truth_every_ticks=1, lookahead_ticks=d), start_pose=A)
    loop.tension_up(settle_s=0.05)
    loop.submit(Trajectory.waypoints([A, B], 0.4), "move")
    seen = 0
    for _ in range(600):
        loop.step()
        core = loop.core
        st = core.status()
        if core.ref_command.plan_id == "move" and core.ref.plan_id == "move" and core.ref.moving:
            assert st.sample == core.ref_command.sample == core.ref.sample + d
            np.testing.assert_array_equal(st.tension_des_n, core.ref_command.tensions_n)
            np.testing.assert_array_equal(st.fe_set_counts, core.ref_command.fe_set_counts)
            np.testing.assert_array_equal(st.fe_act_counts, core.fe_act)
            seen += 1
    assert seen > 300


def test_late_commands_are_extrapolated_like_the_drive_side_does():
    """Latencies longer than the lookahead starve the drive: the queue extrapolates (and counts)."""
    sometimes_late = LatencyModel(np.r_[np.zeros(9), 2.5e-3], "0 ms, 1 in 10 at 2.5 ms")
    rec = _move_record(lookahead_ticks=1, latency=sometimes_late)
    assert rec.transport["late"] > 0 and rec.starved_ticks() == rec.transport["extrapolated"] > 0
    assert rec.transport["quick_stops"] == 0           # isolated late commands never latch a stop
    ok = _move_record(lookahead_ticks=3, latency=sometimes_late)
    assert ok.starved_ticks() == 0 and ok.transport["late"] == 0


def test_latency_model_provisional_and_from_file(tmp_path):
    lat = LatencyModel.provisional()
    q = lat.percentiles_ms()
    assert 0.8 <= q["p50_ms"] <= 1.07 and 3.5 <= q["p99_ms"] <= 4.7          # the platform notes' ranges
    assert "PROVISIONAL" in lat.source
    f = tmp_path / "rtt.txt"
    f.write_text("0.0008\n0.0011, 0.0042\n")
    got = LatencyModel.from_file(f)
    np.testing.assert_allclose(got.samples_s, [0.0008, 0.0011, 0.0042])
    np.save(tmp_path / "rtt.npy", np.array([1e-3, 2e-3]))
    assert LatencyModel.from_file(tmp_path / "rtt.npy").samples_s.size == 2
    bad = tmp_path / "bad.txt"
    bad.write_text("-1")
    with pytest.raises(ValueError, match="finite value >= 0"):
        LatencyModel.from_file(bad)
    with pytest.raises(ValueError, match="cannot read"):
        LatencyModel.from_file(tmp_path / "missing.txt")
