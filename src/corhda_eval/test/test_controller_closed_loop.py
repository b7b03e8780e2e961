"""The controller in the one lockstep harness (corhda_eval.closed_loop, in process, no DDS),
under the "thesis_like" mismatch profile (EA -20 %, pulley radius +1 mm, mm anchor errors,
J_D +5 %, friction x1.15 + stiction, torque/FE noise): the controller's model is corhda.yaml,
the plant's truth is not. Tensions are the plant's true tensions. EE-2, start pose A, a slow
1.5 s 3-4-5 move A -> B across the pair border (5,6 -> 7,8)."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_control.plans import hold_tensions
from corhda_control.pretension import floor_lift
from corhda_eval.closed_loop import LockstepLoop, LoopSpec, Trajectory
from corhda_eval.metrics import pooled_id2 as id2
from corhda_kinematics.motion_laws import Polynomial345

EE = "ee2"
A = np.array([0.50, 1.15, 0.90, 0.0, 0.0, 0.0])
B = np.array([0.70, 1.20, 0.85, 0.0, 0.0, 0.0])
SLOW = Trajectory.waypoints([A, B], 1.5, law=Polynomial345(), name="slow")


def new_loop(kind: str, **spec) -> LockstepLoop:
    loop = LockstepLoop(LoopSpec(kind=kind, ee=EE, profile="thesis_like", **spec), start_pose=A)
    loop.tension_up(settle_s=0.0)
    return loop


def run_slow(kind: str, **spec):
    loop = new_loop(kind, **spec)
    pid, status, _ = loop.run_trajectory(SLOW, "slow", extra_s=0.3)
    assert status == "finished", (kind, status)
    assert loop.core.state.value == "active", loop.core.faults
    rec = loop.record()
    w = rec.window(pid)
    return loop, rec.f_true[w], rec.f_des[w], rec.fc[w]


def test_static_hold_fc_tensions_converge_to_the_fd():
    loop = new_loop("hce")
    loop.hold(0.8)
    rec = loop.record()
    hold = rec.window("hold")
    true, fc = rec.f_true[hold], rec.fc[hold]
    f_hold = floor_lift(loop.robot, A, hold_tensions(loop.robot, EE, A), loop.params.pretension_floor_n,
                        loop.params.pretension_cap_margin_n)             # the hold FD with the kind's floor
    fc0 = fc[-1]
    np.testing.assert_allclose(true[-200:].mean(axis=0)[fc0], f_hold[fc0], atol=1.5)     # FC pair at the FD
    assert true.min() >= loop.robot.tension.f_min_n                                      # every cable taut
    s = loop.core.status()
    assert s.state == "active" and [s.mode[i] for i in np.flatnonzero(fc0)] == ["FC", "FC"]
    np.testing.assert_allclose(s.tension_est_n[fc0], loop.plant.tensions_n[fc0], atol=3.0)


@pytest.fixture(scope="module")
def plan_runs():
    # the IKC slackens cables (thesis Tables 5.18-5.37); the harness disarms its slack stop so
    # that the comparison measures the tracking instead of stopping the run
    return {k: run_slow(k) for k in ("hce", "hce_thesis", "ikc", "hce_nofriction")}


@pytest.mark.slow  # plan_runs: five closed-loop runs, ~8 s
def test_slow_trajectory_hce_tracks_fc_tensions_and_keeps_cables_taut(plan_runs):
    loop, true, des, fc = plan_runs["hce"]
    assert fc[0, 4] and fc[-1, 6]                  # the plan switched the pair 5,6 -> 7,8 on the way
    err = id2(true, des, fc)
    assert err < 6.0, err
    assert true.min() >= loop.robot.tension.f_min_n
    np.testing.assert_allclose(loop.core.law.h[6:8], 1.0)
    np.testing.assert_allclose(loop.core.law.h[4:6], 0.0)


@pytest.mark.slow  # plan_runs: five closed-loop runs, ~8 s
def test_thesis_scheme_tracks_slow_motions_too(plan_runs):
    """At slow speeds the scheme as written and the improved one are close (their differences are
    fast-cycle terms); both keep every cable taut."""
    loop, true, des, fc = plan_runs["hce_thesis"]
    e_thesis, e_hce = id2(true, des, fc), id2(*plan_runs["hce"][1:])
    assert e_thesis < 8.0 and abs(e_thesis - e_hce) < 3.0, (e_thesis, e_hce)
    assert true.min() >= loop.robot.tension.f_min_n


@pytest.mark.slow  # plan_runs: five closed-loop runs, ~8 s
def test_hce_beats_ikc_on_fc_tensions(plan_runs):
    _, t_h, d_h, fc = plan_runs["hce"]
    _, t_i, d_i, _ = plan_runs["ikc"]
    e_hce, e_ikc = id2(t_h, d_h, fc), id2(t_i, d_i, fc)
    assert e_ikc > 3.0 * e_hce, (e_hce, e_ikc)


@pytest.mark.slow  # plan_runs: five closed-loop runs, ~8 s
def test_friction_model_helps(plan_runs):
    _, t_h, d_h, fc = plan_runs["hce"]
    _, t_n, d_n, _ = plan_runs["hce_nofriction"]
    assert id2(t_n, d_n, fc) > id2(t_h, d_h, fc)


@pytest.mark.slow  # plan_runs: five closed-loop runs, ~8 s
@pytest.mark.parametrize("kind", ["hcf", "hctau"])
def test_sensor_baselines_track_with_their_tuned_gains(plan_runs, kind):
    """HC-f (load cells) beats HC-e, as in thesis Tables 5.1-5.2; HC-tau is of the HC-e order."""
    _, t_h, d_h, fc = plan_runs["hce"]
    loop, t, d, fc_k = run_slow(kind)
    np.testing.assert_array_equal(fc_k, fc)
    e, e_hce = id2(t, d, fc), id2(t_h, d_h, fc)
    assert e < 6.0 and t.min() >= loop.robot.tension.f_min_n, (kind, e)
    if kind == "hcf":
        assert e < 0.5 * e_hce, (e, e_hce)


def test_dropped_states_fault_and_hold_without_jump():
    loop = new_loop("hce")
    loop.hold(0.2)
    n = loop.params.watchdog_ticks
    loop.plant.inject_fault("drop_states", count=3 * n)
    cmds = []
    for _ in range(6 * n):
        loop.step(1)
        cmds.append(np.asarray(loop.core.last_command.position_counts, dtype=float).copy())
    # as in the node: the drive link fills the gap when states resume and faults a gap past 2 n
    assert loop.core.state.value == "fault" and "drive states lost" in loop.core.faults[0], loop.core.faults
    assert np.abs(np.diff(np.array(cmds), axis=0)).max() < 50.0     # holds, no jump on recovery
    rec = loop.record()
    assert rec.f_true[~rec.window("tensioning")].min() >= loop.robot.tension.f_min_n


def test_cable_break_during_motion_stops_along_the_path_within_the_debounce():
    loop = new_loop("hce")
    loop.submit(SLOW, "slow")
    loop.step(600)
    loop.plant.inject_fault("cable_break", cable=3)
    t_break = loop.record().num_ticks
    loop.step(300)
    rec = loop.record()
    assert loop.core.state.value == "fault"
    assert any("cable 3 slack or broken" in f for f in loop.core.faults), loop.core.faults
    row, _ = next((r, f) for r, f in rec.faults if "slack or broken" in f)
    assert row - t_break <= 2 * loop.params.slack_debounce_ticks + 2      # seen within a few ms
    ev = [(e[1], e[2]) for e in rec.events]
    assert ev[-1] == ("slow", "stopped")
    assert not loop.core.executor.moving
