"""The full plant: EE rigid body + elastic cables + winches + drives."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from corhda_drive.drive_io import (
    STATUS_BRAKE_ENGAGED,
    STATUS_FAULT,
    STATUS_SIM_CABLE_BROKEN,
    STATUS_SIM_ENCODER_STUCK,
    STATUS_SIM_STATE_DROPPED,
    DriveCommand,
)
from corhda_hw_sim.openloop import static_tensions
from corhda_hw_sim.plant import Plant
from corhda_kinematics.ik import inverse_kinematics

HOME = np.array([0.6, 1.15, 0.9, 0.0, 0.0, 0.0])
POSE = np.array([0.55, 1.1, 0.95, 0.04, -0.03, 0.05])


def _with_sim(prof, **kw):
    return replace(prof, sim=replace(prof.sim, **kw))


def _with_cable(prof, **kw):
    rob = replace(prof.robot, cable=replace(prof.robot.cable, **kw))
    return replace(prof, robot=rob)


def _hold(pl, pose):
    return static_tensions(pl.robot, pl.body, pose)


def test_reset_geometry_and_pretension(thesis_like):
    pl = Plant(thesis_like)
    f = np.linspace(30.0, 100.0, 8)
    pl.reset(POSE, f)
    gt = pl.ground_truth()
    ik = inverse_kinematics(thesis_like.robot.geometry, POSE)
    np.testing.assert_allclose(gt.cable_length_m, ik.lengths_m[0] + 1.288, rtol=0, atol=1e-12)
    np.testing.assert_allclose(gt.tensions_n, f, rtol=1e-12)
    np.testing.assert_allclose(gt.pose, POSE, atol=1e-12)
    np.testing.assert_allclose(gt.motor_torque_nm, f * 0.02, rtol=1e-12)
    assert not gt.slack.any()
    np.testing.assert_allclose(pl.load_cells().mean(), f.mean(), atol=1.0)   # 0.5 N noise


def test_static_equilibrium_under_gravity(nominal):
    pl = Plant(nominal)
    f = _hold(pl, POSE)
    assert f.min() > 20.0
    st0 = pl.reset(POSE, f)
    cmd = pl.hold_command()
    for _ in range(500):
        st = pl.step(cmd)
    gt = pl.ground_truth()
    np.testing.assert_allclose(gt.pose, POSE, atol=2e-6)
    np.testing.assert_allclose(gt.twist, 0.0, atol=1e-5)
    np.testing.assert_allclose(gt.tensions_n, f, atol=0.05)
    # FE under the static load equals c'_f tau (Eq. 3.8), both as reported
    np.testing.assert_allclose(st.following_error_counts, 5144.71 * st.torque_nm, atol=1.0)
    np.testing.assert_allclose(st.following_error_counts, st0.following_error_counts, atol=3)


def test_energy_decays_with_damping_and_is_kept_without(nominal):
    """Drives off, brakes closed (drums fixed): EE on 8 springs. Energy never grows with damping."""
    energies = {}
    for beta in (1e-3, 0.0):
        prof = _with_cable(nominal, damping_time_s=beta)
        pl = Plant(prof)
        f = _hold(pl, POSE)
        pl.reset(POSE, f, twist=[0.05, -0.03, 0.02, 0.5, -0.3, 0.4], enable=False)
        cmd = DriveCommand(pl.hold_command().position_counts, np.zeros(8), np.zeros(8, bool))
        e = [pl.mechanical_energy()]
        for _ in range(300):
            st = pl.step(cmd)
            e.append(pl.mechanical_energy())
        assert np.all(st.status_word & STATUS_BRAKE_ENGAGED)
        energies[beta] = np.array(e)
    e = energies[1e-3]
    assert np.all(np.diff(e) <= 1e-9)
    assert e[0] - e[-1] > 0.9 * (e[0] - e.min())            # it decays ...
    ke0 = 0.5 * 1.58 * (0.05**2 + 0.03**2 + 0.02**2)
    assert e[0] - e[-1] > 0.5 * ke0                         # ... by much of the initial kinetic energy
    e0 = energies[0.0]
    ke0 += 0.5 * np.array([0.5, -0.3, 0.4]) @ pl.body.inertia_kgm2 @ np.array([0.5, -0.3, 0.4])
    # symplectic Euler: energy error bounded by ~ omega_max dt / 2 ~ 0.15 of the oscillation energy,
    # and no drift
    assert np.max(np.abs(e0 - e0[0])) < 0.15 * ke0
    assert abs(e0[-100:].mean() - e0[1:101].mean()) < 0.01 * ke0


def test_slack_cables_give_zero_tension_and_free_fall(nominal):
    pl = Plant(nominal)
    pl.reset(POSE, None, slack_m=0.05)                       # every cable 5 cm too long
    cmd = pl.hold_command()
    n = 100
    for _ in range(n):
        pl.step(cmd)
        assert np.all(pl.tensions_n == 0.0) and np.all(pl.slack)
    gt = pl.ground_truth()
    dt = nominal.substep_s
    steps = n * nominal.substeps_per_period
    drop = 9.81 * dt * dt * steps * (steps + 1) / 2          # semi-implicit Euler free fall
    assert gt.pose[1] == pytest.approx(POSE[1] - drop, abs=1e-12)
    assert drop == pytest.approx(0.5 * 9.81 * (n * 1e-3) ** 2, rel=0.01)
    np.testing.assert_allclose(gt.pose[[0, 2, 3, 4, 5]], POSE[[0, 2, 3, 4, 5]], atol=1e-12)


def test_broken_cable_ee_accelerates_as_physics_says(nominal):
    """Cable 5 breaks at equilibrium: the EE's initial acceleration is -f_5 u_5 / m (plus rotation)."""
    pl = Plant(nominal)
    f = _hold(pl, POSE)
    pl.reset(POSE, f)
    ik = inverse_kinematics(nominal.robot.geometry, POSE)
    u5 = ik.unit[0, 4]
    pl.inject_fault("cable_break", 5)
    st = pl.step(pl.hold_command())
    gt = pl.ground_truth()
    assert gt.tensions_n[4] == 0.0 and gt.slack[4] and gt.broken[4]
    assert st.status_word[4] & STATUS_SIM_CABLE_BROKEN
    # velocity of G after one short period ~ a T with a = -f5 u5 / m
    d = gt.rotation @ pl.body.com_m
    v_g = gt.twist[:3] + np.cross(gt.twist[3:], d)
    a_pred = -f[4] * u5 / pl.body.mass_kg
    cos = v_g @ a_pred / np.linalg.norm(v_g) / np.linalg.norm(a_pred)
    assert cos > 0.98
    assert np.linalg.norm(v_g) == pytest.approx(np.linalg.norm(a_pred) * 1e-3, rel=0.15)
    for _ in range(300):
        pl.step(pl.hold_command())
    assert np.linalg.norm(pl.ground_truth().pose[:3] - POSE[:3]) > 1e-3   # it moved off and stays taut
    assert pl.tensions_n[4] == 0.0


def test_halving_the_step_changes_tensions_by_less_than_1_percent(nominal, cycle):
    """Open-loop cycle (IK set-points minus FE_set): 250 us vs 125 us physics step."""
    out = []
    for nsub in (1, 2):
        pl = Plant(_with_sim(nominal, substeps_per_drive_update=nsub))
        pl.reset(cycle.trajectory.poses[0], cycle.tensions_n[0])
        en = np.ones(8, bool)
        f = np.empty_like(cycle.tensions_n)
        for k in range(cycle.tensions_n.shape[0]):
            pl.step(DriveCommand(cycle.position_counts[k], cycle.velocity_ff_counts_per_s[k], en))
            f[k] = pl.tensions_n
        out.append(f)
    assert np.max(np.abs(out[0] - out[1])) < 0.01 * nominal.robot.tension.f_max_n
    assert np.max(np.abs(out[0] - out[1])) < 0.1                 # in fact far below
    # and the open-loop plant follows the plan's forces (nominal plant = model)
    assert np.max(np.abs(out[1][1:] - cycle.tensions_n[:-1])) < 3.0


def test_faults_stuck_encoder_drive_fault_dropped(nominal):
    pl = Plant(nominal)
    f = _hold(pl, HOME)
    pl.reset(HOME, f)
    cmd = pl.hold_command()
    pl.inject_fault("stuck_encoder", 2)
    pl.inject_fault("drive_fault", 3)
    pl.inject_fault("drop_states", count=2)
    frozen = pl.step(cmd).position_counts[1]
    moved = DriveCommand(cmd.position_counts - 3000, np.zeros(8), cmd.enable)
    states = [pl.step(moved) for _ in range(50)]
    st = states[-1]
    assert st.position_counts[1] == frozen and st.status_word[1] & STATUS_SIM_ENCODER_STUCK
    assert st.status_word[2] & STATUS_FAULT and st.torque_nm[2] == 0.0
    assert pl.drives.omega[2] == 0.0                              # brake closed
    assert st.position_counts[0] < frozen                         # healthy drives reel in
    assert [s.dropped for s in states[:2]] == [True, False]       # 1st of 2 used by the first step
    assert not st.status_word[0] & STATUS_SIM_STATE_DROPPED
    with pytest.raises(ValueError, match="cable"):
        pl.inject_fault("cable_break", 9)
    with pytest.raises(ValueError, match="fault kind"):
        pl.inject_fault("melt", 1)


def test_payload_and_external_wrench(nominal):
    pl = Plant(nominal, payload_kg=1.0)
    assert pl.body.mass_kg == pytest.approx(2.58)
    f = _hold(pl, HOME)
    pl.reset(HOME, f)
    pl.set_external_wrench([0.0, -1.0 * 9.81, 0.0])              # another kilogram
    for _ in range(1200):
        pl.step(pl.hold_command())
    gt = pl.ground_truth()
    assert np.max(np.abs(gt.twist)) < 1e-6
    assert gt.pose[1] < HOME[1] - 1e-4                           # sags on the drive springs
    up = inverse_kinematics(nominal.robot.geometry, gt.pose).structure_matrix[0][:3] @ gt.tensions_n
    assert up[1] == pytest.approx(3.58 * 9.81, rel=2e-3)         # cables carry EE + payload + push


def test_profile_disturbance_is_seeded_and_acts(nominal):
    push = replace(nominal, disturbance=replace(nominal.disturbance, force_n=np.array([3.0, 0.0, 0.0])))
    rand = replace(nominal, disturbance=replace(nominal.disturbance, random_force_n=2.0))
    poses = []
    for p in (push, rand, rand, nominal):
        pl = Plant(p)
        pl.reset(HOME, _hold(pl, HOME))
        for _ in range(300):
            pl.step(pl.hold_command())
        poses.append(pl.ground_truth().pose)
    assert poses[0][0] - poses[3][0] > 1e-5                         # pushed along +x
    np.testing.assert_array_equal(poses[1], poses[2])              # same seed, same run
    assert np.max(np.abs(poses[1] - poses[3])) > 1e-6               # the random force acts


def test_point_to_point_derivatives_match_the_sampled_positions():
    """A duration that is not a whole number of periods: velocity is the derivative of the samples."""
    from corhda_hw_sim.openloop import point_to_point

    wp = np.array([[0.6, 1.1, 0.9, 0, 0, 0], [0.7, 1.1, 0.95, 0, 0, 0]])
    tr = point_to_point(wp, 0.1125)          # 112.5 periods: sampled as 112
    fd = np.gradient(tr.poses[:, 0], 1e-3)
    np.testing.assert_allclose(tr.twists[1:-1, 0], fd[1:-1], atol=1e-3 * np.max(np.abs(fd)))


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_a_reattached_cable_comes_back_slack_and_takes_up_as_its_winch_winds(nominal, backend):
    """Issue 12: clear after a cable break re-attaches the cable at its present length (no snap)."""
    pl = Plant(nominal, backend=backend)
    pl.reset(HOME, _hold(pl, HOME))
    cmd = pl.hold_command()
    pl.inject_fault("cable_break", 5)
    for _ in range(1000):                       # the EE settles on the 7 other cables, ~4 mm away
        pl.step(cmd)
    before = pl.ground_truth()
    assert before.cable_length_m[4] - before.unstretched_length_m[4] > 5e-3    # the old L0 would be 1 cm short
    assert np.linalg.norm(before.twist[:3]) < 1e-4
    pl.inject_fault("cable_break", 5, active=False)
    at_clear = pl.ground_truth()
    assert not at_clear.broken[4] and at_clear.tensions_n[4] == 0.0
    assert at_clear.unstretched_length_m[4] == pytest.approx(at_clear.cable_length_m[4], abs=1e-12)
    np.testing.assert_array_equal(at_clear.tensions_n, before.tensions_n)      # nothing else changed
    speeds, f5 = [], []
    for _ in range(300):                        # held: the cable stays slack, nothing moves
        pl.step(cmd)
        gt = pl.ground_truth()
        speeds.append(np.linalg.norm(gt.twist[:3]))
        f5.append(gt.tensions_n[4])
    v0 = np.linalg.norm(before.twist[:3])
    assert max(speeds) < 0.05 and max(speeds) <= v0 + 1e-9 and max(f5) == 0.0   # it only settles further
    # the winch winds 5 mm of cable in over 0.5 s: the tension rises smoothly from 0
    rd, cpr = pl.dconst.drum_radius_m, pl.dconst.counts_per_rad
    wind = 5e-3 / rd * cpr
    pos = cmd.position_counts.astype(float)
    for k in range(1, 501):
        target = pos.copy()
        target[4] -= wind * k / 500
        pl.step(DriveCommand(np.rint(target).astype(np.int64), np.zeros(8), cmd.enable))
        gt = pl.ground_truth()
        speeds.append(np.linalg.norm(gt.twist[:3]))
        f5.append(gt.tensions_n[4])
    assert f5[-1] > 20.0                                   # taken up and carrying load again
    assert np.max(np.abs(np.diff(f5))) < 2.0               # no jump: < 2 N per 1 ms tick
    assert max(speeds) < 0.05
