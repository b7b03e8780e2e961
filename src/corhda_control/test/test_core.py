"""ControllerCore + safety layer against the clamped static plant of conftest (no hw_sim)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from corhda_control.core import MAX_FAULT_ENTRIES, ControllerCore
from corhda_control.executor import ForcePlan, TrajectoryPlan, fc_mask_from_pairs
from corhda_control.hce import free_cable_length
from corhda_control.interfaces import DriveState
from corhda_control.params import controller_params, replace_params
from corhda_control.safety import ControllerStateError, State
from corhda_fd.force_distribution import hold_distribution
from corhda_kinematics.ik import inverse_kinematics

POSE = np.array([0.55, 1.15, 0.9, 0.0, 0.0, 0.0])
PAIR56 = fc_mask_from_pairs([0], ((5, 6), (7, 8)), 8)[0]


def setup(robot, clamped_plant, kind="hce", k_scale=0.8, **over):
    params = controller_params(robot, kind, tension_ramp_s=0.2, **over)
    ik = inverse_kinematics(robot.geometry, POSE)
    f_hold = hold_distribution(robot, None, POSE).tensions_n[0]
    plant = clamped_plant(robot, free_cable_length(robot, ik.lengths_m[0]), np.arange(8) * 1e5 + 777.0,
                          k_scale=k_scale)
    core = ControllerCore(robot, params)
    core.set_hold(POSE, ik.lengths_m[0], f_hold, PAIR56)
    st = plant.state()
    core.tick(st)                    # disabled: sees the drives
    core.home_from_state(st, 0.0)    # just taut at the known pose
    # the tensions held: the hold FD lifted by the kind's constant pretension floor (0 for IKC)
    return core, plant, core.executor.hold.tensions_n.copy()


def test_the_hold_carries_the_constant_pretension_floor_as_an_internal_force(robot, clamped_plant):
    core, _, held = setup(robot, clamped_plant)
    f_fd = hold_distribution(robot, None, POSE).tensions_n[0]
    floor = core.params.pretension_floor_n
    assert floor > 0.0
    assert held.min() == pytest.approx(robot.tension.f_min_fd_n + floor, abs=1e-6)
    a = inverse_kinematics(robot.geometry, POSE).structure_matrix[0]
    np.testing.assert_allclose(a @ held, a @ f_fd, atol=1e-6)          # same wrench on the EE
    assert np.all(held >= f_fd - 1e-9)
    ikc, _, held_ikc = setup(robot, clamped_plant, kind="ikc")
    np.testing.assert_allclose(held_ikc, f_fd)                          # no floor: the FD as planned


def run(core, plant, n, drop=()):
    st = plant.state()
    cmds = []
    for k in range(n):
        cmd = core.tick(None if k in drop else st)
        cmds.append(cmd.position_counts.copy())
        st = plant.step(cmd.position_counts)
    return np.array(cmds)


def tension_up(core, plant):
    core.enable()
    assert core.state is State.TENSIONING
    cmds = run(core, plant, 600)
    assert core.state is State.ACTIVE, core.faults
    return cmds


def test_tensioning_from_slack_is_bumpless_and_converges(robot, clamped_plant):
    core, plant, f_hold = setup(robot, clamped_plant)
    set_before = plant.cmd.copy()
    cmds = tension_up(core, plant)
    assert np.abs(cmds[0] - set_before).max() < 1.0            # first command = drive set-point
    steps = np.abs(np.diff(cmds, axis=0)).max()
    assert steps < 150.0                                        # smooth ramp, no jump
    np.testing.assert_allclose(plant.f[PAIR56], f_hold[PAIR56], atol=1.0)   # FC pair reaches the FD
    assert np.all(plant.f > robot.tension.f_min_n)
    s = core.status()
    assert s.state == "active" and s.mode[4] == "FC" and s.mode[0] == "PC" and s.fc_cables == (5, 6)
    assert s.k_i == pytest.approx(100.0)
    np.testing.assert_allclose(s.tension_est_n, plant.f, atol=0.5)


def test_perfect_model_pc_cables_hit_the_fd(robot, clamped_plant):
    core, plant, f_hold = setup(robot, clamped_plant, k_scale=1.0)
    tension_up(core, plant)
    np.testing.assert_allclose(plant.f, f_hold, atol=0.05)   # theta - FE_set lands on theta (L832)


def test_ikc_loses_tension_to_the_drive_spring(robot, clamped_plant):
    core, plant, f_hold = setup(robot, clamped_plant, kind="ikc", k_scale=1.0)
    tension_up(core, plant)
    # pure IK: the drive spring pays out c'_f r_D f counts, so tensions fall well short of the FD
    assert np.all(plant.f < 0.7 * f_hold)


def test_watchdog_hold_fault_and_no_jump_on_recovery(robot, clamped_plant):
    core, plant, _ = setup(robot, clamped_plant)
    tension_up(core, plant)
    n = core.params.watchdog_ticks
    run(core, plant, n + 5, drop=range(1, n))                   # n - 1 missing: tolerated
    assert core.state is State.ACTIVE
    cmds = run(core, plant, 3 * n, drop=range(1, 2 * n + 1))    # 2n missing: fault
    assert core.state is State.FAULT
    assert any("watchdog" in f for f in core.faults)
    assert np.abs(np.diff(cmds, axis=0)).max() < 5.0            # held, and no jump on recovery
    assert not core.submit_trajectory(TrajectoryPlan.build("p", np.zeros((2, 6)), np.ones((2, 8)),
                                                           np.zeros((2, 8)), np.zeros((2, 8))))
    assert "fault" in core.pop_events()[-1].reason
    core.enable()                                                # re-tension from where it is
    run(core, plant, 600)
    assert core.state is State.ACTIVE and not core.faults


def _fake_state(plant, fe_offset_cable=None, counts=0.0, status=0):
    st = plant.state()
    fe = np.asarray(st.following_error_counts, dtype=float).copy()
    if fe_offset_cable is not None:
        fe[fe_offset_cable] += counts
    return dataclasses.replace(st, following_error_counts=fe, status_word=np.full(8, status))


def test_following_error_limit_is_debounced_and_names_the_cable(robot, clamped_plant):
    core, plant, _ = setup(robot, clamped_plant)
    tension_up(core, plant)
    big = core.params.fe_error_limit_counts + 500.0
    for _ in range(core.params.limit_debounce_ticks - 1):
        core.tick(_fake_state(plant, 2, big))
    assert core.state is State.ACTIVE
    core.tick(_fake_state(plant, 2, big))
    assert core.state is State.FAULT
    assert any("following error on cable 3" in f for f in core.faults)


def test_broken_cable_stops_with_reason(robot, clamped_plant):
    core, plant, _ = setup(robot, clamped_plant)
    tension_up(core, plant)
    plant.k = plant.k * np.where(np.arange(8) == 1, 1e-9, 1.0)
    run(core, plant, core.params.slack_debounce_ticks - 2)
    assert core.state is State.ACTIVE          # a shorter dip than the slack debounce is no stop
    run(core, plant, 40)
    assert core.state is State.FAULT
    assert any("cable 2 slack or broken" in f for f in core.faults)


def test_drive_fault_bit(robot, clamped_plant):
    core, plant, _ = setup(robot, clamped_plant)
    tension_up(core, plant)
    core.tick(_fake_state(plant, status=0x0002))
    assert core.state is State.FAULT and "drive fault on cable(s) 1 (status 0x0002)" in core.faults[0]
    with pytest.raises(ControllerStateError, match="drive fault"):
        core.enable()


def test_disable_ramps_fc_out(robot, clamped_plant):
    core, plant, _ = setup(robot, clamped_plant)
    tension_up(core, plant)
    core.disable()
    cmds = run(core, plant, 40)
    assert core.state is State.DISABLED
    assert np.abs(np.diff(cmds, axis=0)).max() < 100.0
    np.testing.assert_allclose(core.law.h, 0.0)
    assert core.tick(plant.state()).enable is False


def test_enable_preconditions(robot, clamped_plant):
    core = ControllerCore(robot, controller_params(robot, "hce"))
    with pytest.raises(ControllerStateError, match="hold pose"):
        core.enable()
    core.set_hold(POSE, np.ones(8), np.full(8, 30.0), PAIR56)
    with pytest.raises(ControllerStateError, match="homing"):
        core.enable()
    core.set_homing(np.zeros(8))
    with pytest.raises(ControllerStateError, match="drive state"):
        core.enable()
    assert core.tick(None) is None


def test_plan_execution_raises_k_i_and_tracks_the_fc_pair(robot, clamped_plant):
    """Plan through the core with the clamped plant moved kinematically along the plan."""
    core, plant, f_hold = setup(robot, clamped_plant)
    tension_up(core, plant)
    n = 400
    s = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, n))
    poses = POSE + np.outer(s, [0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    ik = inverse_kinematics(robot.geometry, poses)
    T = 1e-3
    rates = np.gradient(ik.lengths_m, T, axis=0)
    accels = np.gradient(rates, T, axis=0)
    tensions = hold_distribution(robot, None, POSE).tensions_n + 0.0 * s[:, None]
    core.submit_trajectory(TrajectoryPlan.build("up", poses, ik.lengths_m, rates, accels))
    core.submit_force_plan(ForcePlan.build("up", np.repeat(tensions, n, axis=0)[:n], True,
                                           np.repeat(PAIR56[None], n, axis=0)))
    st = plant.state()
    k_i = []
    for _ in range(n + 200):
        cmd = core.tick(st)
        ref = core.ref
        plant.l = free_cable_length(robot, ref.lengths_m)
        st = plant.step(cmd.position_counts, ref.rates_mps)
        k_i.append(core.law.ki.value)
    assert max(k_i) == pytest.approx(500.0) and k_i[-1] == pytest.approx(100.0)
    ev = [(e.plan_id, e.status) for e in core.pop_events()]
    assert ("up", "started") in ev and ("up", "finished") in ev
    assert np.all(plant.f > robot.tension.f_min_n)
    assert abs(plant.f[4] - f_hold[4]) < 1.0


def test_hcf_and_hctau_converge_on_the_clamped_plant(robot, clamped_plant):
    for kind in ("hcf", "hctau"):
        core, plant, f_hold = setup(robot, clamped_plant, kind=kind)
        tension_up(core, plant)
        np.testing.assert_allclose(plant.f[PAIR56], f_hold[PAIR56], atol=1.0)


def test_drive_state_setpoint():
    st = DriveState(0, np.array([100.0, 50.0]), np.array([30.0, -5.0]), np.zeros(2))
    np.testing.assert_allclose(st.drive_setpoint_counts, [70.0, 55.0])


def test_live_parameter_update_keeps_state(robot, clamped_plant):
    core, plant, f_hold = setup(robot, clamped_plant)
    tension_up(core, plant)
    before = run(core, plant, 5)[-1]
    core.update_params(replace_params(core.params, k_i_min=150.0, k_i_max=300.0, fe_error_limit_counts=30000.0))
    after = run(core, plant, 300)
    assert core.state is State.ACTIVE
    assert np.abs(after[0] - before).max() < 5.0                  # no jump
    assert core.law.ki.value == pytest.approx(150.0) and core.limits.p.fe_error_limit_counts == 30000.0
    with pytest.raises(ControllerStateError, match="use_friction"):
        core.update_params(replace_params(core.params, use_friction=False))
    core.disable()
    run(core, plant, 50)
    core.update_params(replace_params(core.params, use_friction=False))
    assert core.ff.friction is None and core.executor.hold is not None


def test_watchdog_sees_tick_gaps(robot, clamped_plant):
    core, plant, _ = setup(robot, clamped_plant)
    tension_up(core, plant)
    st = dataclasses.replace(plant.state(), tick=core.watchdog.last_tick + core.params.watchdog_ticks)
    core.tick(st)                       # n - 1 states lost upstream: tolerated
    assert core.state is State.ACTIVE
    st = dataclasses.replace(plant.state(), tick=core.watchdog.last_tick + 2 * core.params.watchdog_ticks)
    core.tick(st)
    assert core.state is State.FAULT and core.faults == [f"watchdog: {2 * core.params.watchdog_ticks - 1} "
                                                         f"drive states missing (limit {core.params.watchdog_ticks})"]



def test_watchdog_floor_holds_for_filled_gaps_and_survives_a_parameter_update(robot, clamped_plant):
    """Realtime: states the node fills (tick(None)) fault only from the floor on, not watchdog_ticks."""
    core, plant, _ = setup(robot, clamped_plant)
    tension_up(core, plant)
    floor = 5 * core.params.watchdog_ticks
    core.set_watchdog_floor(floor)
    core.update_params(replace_params(core.params, k_i_max=core.params.k_i_max))   # keeps the floor
    assert core.watchdog.limit == floor

    def gap(n: int) -> None:
        last = core.watchdog.last_tick
        for _ in range(n):
            core.tick(None)
        core.tick(dataclasses.replace(plant.state(), tick=last + n + 1))

    gap(3 * core.params.watchdog_ticks)
    assert core.state is State.ACTIVE and core.faults == []
    gap(floor)
    assert core.state is State.FAULT
    assert core.faults == [f"watchdog: no drive state for {floor} ticks"]

@pytest.mark.parametrize("how", ["fault", "disable"])
def test_interrupted_tensioning_does_not_jump(robot, clamped_plant, how):
    core, plant, _ = setup(robot, clamped_plant)
    core.enable()
    cmds = list(run(core, plant, 100))                     # halfway up the 0.2 s ramp
    if how == "fault":
        cmds += list(run(core, plant, 3 * core.params.watchdog_ticks, drop=range(0, 2 * core.params.watchdog_ticks)))
        assert core.state is State.FAULT
    else:
        core.disable()
        cmds += list(run(core, plant, 60))
        assert core.state is State.DISABLED
    assert np.abs(np.diff(np.array(cmds), axis=0)).max() < 150.0


# -- issue 12: stuck encoder, bounded fault list ------------------------------------------------

def _submit_move(core, robot, plan_id="up", dy=0.05, n=400):
    s = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, n))
    poses = POSE + np.outer(s, [0.0, dy, 0.0, 0.0, 0.0, 0.0])
    ik = inverse_kinematics(robot.geometry, poses)
    rates = np.gradient(ik.lengths_m, 1e-3, axis=0)
    accels = np.gradient(rates, 1e-3, axis=0)
    tensions = np.repeat(hold_distribution(robot, None, POSE).tensions_n, n, axis=0)
    assert core.submit_trajectory(TrajectoryPlan.build(plan_id, poses, ik.lengths_m, rates, accels))
    assert core.submit_force_plan(ForcePlan.build(plan_id, tensions, True, np.repeat(PAIR56[None], n, axis=0)))


def _follow(core, plant, robot, n, freeze=None, status=None):
    """The clamped plant moved along the reference; ``freeze`` = (cable 0-based, from tick): that
    encoder reading is frozen from then on. Returns the tick of the first fault (or None)."""
    st = plant.state()
    frozen = None
    first = None
    for k in range(n):
        if freeze is not None and k >= freeze[1]:
            pos = np.asarray(st.position_counts).copy()
            frozen = pos[freeze[0]] if frozen is None else frozen
            pos[freeze[0]] = frozen
            st = dataclasses.replace(st, position_counts=pos)
        if status is not None:
            st = dataclasses.replace(st, status_word=status)
        cmd = core.tick(st)
        if first is None and core.state is State.FAULT:
            first = k
        plant.l = free_cable_length(robot, core.ref.lengths_m)
        st = plant.step(cmd.position_counts, core.ref.rates_mps)
    return first


def test_a_frozen_encoder_in_motion_is_a_stuck_encoder_stop_naming_the_cable(robot, clamped_plant):
    core, plant, _ = setup(robot, clamped_plant)
    tension_up(core, plant)
    _submit_move(core, robot)
    first = _follow(core, plant, robot, 600, freeze=(2, 150))
    p = core.params
    assert first is not None and 150 + p.stuck_encoder_ticks <= first <= 150 + p.stuck_encoder_ticks + 3
    assert core.faults[0].startswith("stuck encoder on cable 3: reading frozen"), core.faults
    assert len(core.faults) == 1                           # reported once, not once per tick
    ev = [(e.plan_id, e.status) for e in core.pop_events()]
    assert ("up", "stopped") in ev                         # the controlled stop along the path
    assert not core.executor.moving                        # and it ended holding


def test_no_stuck_encoder_on_a_healthy_move_at_rest_or_on_a_braked_drive(robot, clamped_plant):
    core, plant, _ = setup(robot, clamped_plant)
    tension_up(core, plant)
    _submit_move(core, robot)
    assert _follow(core, plant, robot, 600) is None and not core.faults
    # identical readings do occur in slow phases (a 0.6-count step), but under little travel
    assert core.encoders.max_travel_counts < 0.25 * core.params.stuck_encoder_travel_counts
    # holding still: a frozen reading is never judged
    assert _follow(core, plant, robot, 500, freeze=(2, 0)) is None and not core.faults
    # a drive reporting a closed brake (bit 4) is held on purpose: not judged while it moves
    _submit_move(core, robot, "down", dy=-0.05)
    braked = np.where(np.arange(8) == 2, 1 << 4, 0)
    core.params = dataclasses.replace(core.params, status_fault_mask=0)   # only the brake bit, no drive fault
    assert _follow(core, plant, robot, 600, freeze=(2, 100), status=braked) is None and not core.faults


def test_the_fault_list_stays_bounded_and_counts_repeats(robot, clamped_plant):
    core, plant, _ = setup(robot, clamped_plant)
    tension_up(core, plant)
    core._fault("watchdog: 12 drive states missing (limit 10)")
    for _ in range(5):
        core._fault("watchdog: 12 drive states missing (limit 10)")       # the same fault still present
    for n in range(13, 16):
        core._fault(f"watchdog: {n} drive states missing (limit 10)")      # the same kind again: counted
    assert core.faults == ["watchdog: 12 drive states missing (limit 10) (x4)"]
    for i in range(1000):                                                  # a storm of distinct faults
        core._fault(f"{i + 30} drive states lost (ticks 1..{i + 30})")
    faults = core.faults
    assert len(faults) == 16 == MAX_FAULT_ENTRIES
    assert faults[0].startswith("watchdog: 12") and faults[1] == "30 drive states lost (ticks 1..30)"
    assert faults[-1] == f"... and {1000 - 14} more fault(s)"
    assert core.status().faults == tuple(faults)
    assert len(core.fault_log._listed) == 15                               # memory bounded too
    core.enable()
    assert core.faults == []


def test_docs_safety_states_the_bounds_and_defaults_the_code_has(robot):
    from pathlib import Path

    from corhda_control.executor import PlanExecutor
    text = " ".join((Path(__file__).resolve().parents[3] / "docs" / "safety.md").read_text().split())
    p = controller_params(robot, "hce")
    defaults = PlanExecutor.__init__.__defaults__            # (hold_fd, max_queue, max_events)
    for phrase in (f"at most {MAX_FAULT_ENTRIES} entries", f"The first {MAX_FAULT_ENTRIES - 1} keys",
                   f"at most {defaults[1]} queued plans", f"at most {defaults[1]} force plans",
                   f"at most {defaults[2]} undrained", f"`stuck_encoder_ticks` ({p.stuck_encoder_ticks})",
                   f"`stuck_encoder_travel_counts` ({p.stuck_encoder_travel_counts:.0f} counts, "
                   f"{p.stuck_encoder_travel_counts / robot.winch.counts_per_m * 1e3:.1f} mm of cable)"):
        assert phrase in text, phrase
