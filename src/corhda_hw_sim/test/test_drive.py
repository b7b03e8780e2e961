"""Drive-only tests (no EE): friction truth, drive spring (Eq. 3.8), interpolation, limits, faults."""

from __future__ import annotations

import math

import numpy as np
import pytest

from corhda_drive.drive_io import (
    STATUS_BRAKE_ENGAGED,
    STATUS_ENABLED,
    STATUS_FAULT,
    STATUS_SIM_ENCODER_STUCK,
    STATUS_SPEED_LIMIT,
    STATUS_TORQUE_LIMIT,
    DriveCommand,
    DriveCommandError,
)
from corhda_hw_sim.drive import PlantFriction, decode_status
from corhda_hw_sim.identification import TABLE_3_5_SPEEDS_MPS, constant_speed_torques
from corhda_hw_sim.rig import WinchRig
from corhda_kinematics.winch import friction_torque, motor_torque


def test_friction_table_matches_formula(thesis_like, nominal):
    rng = np.random.default_rng(0)
    v = np.concatenate([rng.uniform(-0.1, 0.1, 4000), rng.uniform(-20, 20, 4000), [0.0, 0.05, -0.05]])
    f = rng.uniform(0.0, 400.0, v.size)
    for prof in (nominal, thesis_like):
        fr = PlantFriction(prof.robot.friction, prof.friction, 24.5)
        np.testing.assert_allclose(fr.torque(f, v), fr.exact(f, v), rtol=0, atol=1e-6)
    # nominal truth = Eq. 3.3 exactly; thesis-like = 1.15 x Eq. 3.3 - 0.02 tanh(v / 5 mm/s)
    fr_n = PlantFriction(nominal.robot.friction, nominal.friction, 24.5)
    np.testing.assert_array_equal(fr_n.exact(f, v), friction_torque(nominal.robot.friction, f, v))
    fr_t = PlantFriction(thesis_like.robot.friction, thesis_like.friction, 24.5)
    np.testing.assert_allclose(fr_t.exact(f, v), 1.15 * friction_torque(thesis_like.robot.friction, f, v)
                               - 0.02 * np.tanh(v / 0.005), rtol=0, atol=1e-15)


def test_static_fe_equals_cf_tau(nominal):
    """FE under a static load equals c'_f tau (Eq. 3.8) and tau = m g r_D."""
    masses = np.array([0.0, 1.04, 4.58, 15.9])
    rig = WinchRig(nominal, masses)
    rig.reset(0.8)
    tau_load = masses * rig.g * rig.dconst.drum_radius_m
    # start the drive holding only 70 % of the load: the mass sinks onto the drive spring
    d = rig.drives
    d.set_state(np.zeros(rig.n), np.zeros(rig.n), 0.7 * tau_load, True)
    cmd = d.hold_command()
    for _ in range(2000):
        st = rig.step(cmd)
    np.testing.assert_allclose(st.torque_nm, tau_load, rtol=1e-3, atol=1e-9)
    np.testing.assert_allclose(st.following_error_counts, 5144.71 * st.torque_nm, rtol=0, atol=1.0)
    assert np.all(st.following_error_counts[1:] > 0.3 / 0.7 * 5144.71 * 0.7 * tau_load[1:] - 2)
    assert np.all(st.following_error_counts[1:] > 0)          # FE > 0 under tension


def test_winding_at_table_3_5_speeds_gives_model_torques(nominal):
    """No EE: masses moved at the Table 3.5 speeds; mean torque = f r_D + tau_F(f, v) (Eq. 3.1, tau_In = 0)."""
    speeds = np.array(TABLE_3_5_SPEEDS_MPS)
    masses = np.repeat([2.66, 12.5], speeds.size)
    v = np.tile(speeds, 2)
    masses, v = np.concatenate([masses, masses]), np.concatenate([v, -v])
    res = constant_speed_torques(nominal, masses, v)
    f = masses * 9.81
    model = motor_torque(nominal.robot.winch, nominal.robot.friction, f, v, 0.0)
    np.testing.assert_allclose(res.torque_mean_nm, model, rtol=0, atol=1.5e-3)
    # the friction part alone is resolved too (up to 0.2 N m of it)
    tf = res.torque_mean_nm - f * 0.02
    assert np.max(np.abs(tf - friction_torque(nominal.robot.friction, f, v))) < 1.5e-3
    assert np.all(np.sign(tf) == -np.sign(v))                 # friction opposes the motion


def test_constant_speed_fe_equals_cf_tau_with_noise(thesis_like):
    """Interpolated CSP set-point: at constant speed and load FE = c'_f tau within the noise.

    Reported against the held set-point the FE would be off by omega_ff T (~4170 counts at 2 m/s).
    """
    v = np.array([0.5, 2.0, -0.5, -2.0, 1.0])
    masses = np.array([4.58, 10.5, 4.58, 10.5, 7.58])
    res = constant_speed_torques(thesis_like, masses, v)
    cf = thesis_like.drive.fe_per_torque_counts_per_nm
    dev = res.fe_mean_counts - cf * res.torque_mean_nm
    # noise of the means: FE 20/sqrt(1000), torque 0.03/sqrt(1000) * c'_f ~ 5 counts
    assert np.max(np.abs(dev)) < 25.0
    held = np.abs(v) / 0.02 * thesis_like.robot.winch.counts_per_rad * 1e-3
    assert np.all(np.abs(dev) < 0.01 * held)


def _free_rig(prof, n=1):
    rig = WinchRig(prof, np.zeros(n))
    rig.reset(0.5)
    return rig


def test_torque_and_speed_limits(nominal):
    rig = _free_rig(nominal, 2)
    st = rig.reset(0.5)
    big = st.position_counts + np.array([2_000_000, 0])
    st = rig.step(DriveCommand(big, np.zeros(2), np.ones(2, bool)))
    assert st.status_word[0] & STATUS_TORQUE_LIMIT and not st.status_word[1] & STATUS_TORQUE_LIMIT
    assert np.all(np.abs(rig.drives.tau) <= 9.1 + 1e-12)
    w_max = 9000 * 2 * math.pi / 60
    ff = np.array([1.5, 0.0]) * w_max * rig.dconst.counts_per_rad
    pos = st.position_counts.copy()
    for _ in range(400):
        pos = pos + np.rint(ff * 1e-3).astype(np.int64)
        st = rig.step(DriveCommand(pos, ff, np.ones(2, bool)))
    assert st.status_word[0] & STATUS_SPEED_LIMIT
    assert rig.drives.omega[0] == pytest.approx(w_max, rel=0.02)
    assert "speed_limit" in decode_status(st.status_word[0])


def test_drive_fault_brake_and_stuck_encoder(nominal):
    rig = WinchRig(nominal, np.array([5.0, 5.0, 5.0]))
    rig.reset(0.8)
    cmd = rig.hold_command()
    rig.drives.set_fault(0, True)             # drive fault: torque off, brake holds
    rig.drives.set_stuck(1, True)             # encoder 2 frozen
    pos0 = rig.step(cmd).position_counts.copy()
    moving = cmd.position_counts + np.array([0, 5000, 5000])
    for _ in range(200):
        st = rig.step(DriveCommand(moving, np.zeros(3), np.ones(3, bool)))
    assert st.status_word[0] & STATUS_FAULT and st.status_word[0] & STATUS_BRAKE_ENGAGED
    assert not st.status_word[0] & STATUS_ENABLED and st.torque_nm[0] == 0.0
    assert rig.drives.omega[0] == 0.0 and st.position_counts[0] == pos0[0]   # brake held the drum
    f, _ = rig.tension()
    assert f[0] == pytest.approx(5.0 * 9.81, rel=1e-3)
    assert st.status_word[1] & STATUS_SIM_ENCODER_STUCK and st.position_counts[1] == pos0[1]
    assert st.position_counts[2] > pos0[2] + 4000                            # healthy drive moved
    assert rig.drives.theta[1] * rig.dconst.counts_per_rad > pos0[1] + 4000  # the stuck one moved too
    rig.drives.set_fault(0, False)
    st = rig.step(cmd)
    assert st.status_word[0] & STATUS_ENABLED


def test_command_validation(nominal):
    rig = _free_rig(nominal, 2)
    with pytest.raises(DriveCommandError, match="integer"):
        DriveCommand.make(np.array([1.5, 2.0]))
    with pytest.raises(DriveCommandError, match="shape"):
        DriveCommand.make(np.array([1, 2, 3]), m=2)
    with pytest.raises(DriveCommandError, match="finite"):
        DriveCommand.make(np.array([1, 2]), [np.nan, 0.0])
    with pytest.raises(DriveCommandError):
        rig.step(DriveCommand.make(np.array([1, 2, 3])))
    cmd = DriveCommand.make(np.array([1, 2]), 0.0, True, m=2)
    assert cmd.enable.tolist() == [True, True]
