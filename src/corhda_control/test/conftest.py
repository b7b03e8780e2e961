"""Fixtures: the CORHDA and two-winch-bench descriptions, controller parameters, and a tiny
static drive+cable plant used by the unit tests that need a closed loop but not the full
corhda_hw_sim plant (the EE is clamped at its pose; each cable is a spring k/l in series with
the drive's torsional spring FE = c'_f tau and the friction of Eq. 3.3)."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_control.interfaces import DriveState
from corhda_control.params import controller_params
from corhda_kinematics.robot import load_robot
from corhda_kinematics.winch import friction_torque


@pytest.fixture(scope="session")
def robot():
    return load_robot("corhda")


@pytest.fixture(scope="session")
def bench():
    return load_robot("bench2")


@pytest.fixture
def params(robot):
    return controller_params(robot, "hce")


class ClampedPlant:
    """Static per-cable plant with the EE clamped at its pose.

    Unstretched length l0 = (theta_act - offset)/xi, tension f = max(0, k (l - l0) / l) (Eq. 2.55,
    the linearised form the controller inverts), drive spring theta_act = cmd + c'_f tau with
    tau = f r_D + tau_F(f, v) (Eq. 3.1 at a = 0, Eq. 3.8). f is affine in theta_act, so each
    tick is solved exactly. ``k_scale`` and ``friction_scale`` make it differ from the model.
    """

    def __init__(self, robot, free_lengths_m, offset_counts, k_scale=1.0, friction_scale=1.0):
        self.r = robot
        self.l = np.asarray(free_lengths_m, dtype=float)
        self.off = np.asarray(offset_counts, dtype=float)
        self.k = robot.cable.axial_stiffness_n * k_scale
        self.fs = friction_scale
        self.xi = robot.winch.counts_per_m
        self.cf = robot.drive.fe_per_torque_counts_per_nm
        self.rd = robot.winch.drum_radius_m
        self.cmd = self.off + self.xi * self.l     # drive set-point: just taut, f = 0
        self.f = np.zeros_like(self.l)
        self.tau = np.zeros_like(self.l)
        self.theta = self.cmd.copy()
        self.tick = 0

    def state(self):
        fe = self.theta - self.cmd
        return DriveState(position_counts=self.theta.copy(), following_error_counts=fe,
                          torque_nm=self.tau.copy(), tick=self.tick,
                          status_word=np.zeros(self.l.shape, dtype=int), load_cells_n=self.f.copy())

    def step(self, cmd, v=None):
        v = np.zeros_like(self.l) if v is None else np.asarray(v, dtype=float)
        t0 = self.fs * friction_torque(self.r.friction, 0.0, v)
        s1 = self.fs * friction_torque(self.r.friction, 1.0, v) - t0
        a = self.k / self.l
        num = a * (self.l - (cmd - self.off + self.cf * t0) / self.xi)
        f = np.maximum(num / (1.0 + a * self.cf * (self.rd + s1) / self.xi), 0.0)
        self.f = f
        self.tau = f * (self.rd + s1) + t0
        self.cmd = np.asarray(cmd, dtype=float).copy()
        self.theta = self.cmd + self.cf * self.tau
        self.tick += 1
        return self.state()


@pytest.fixture
def clamped_plant():
    return ClampedPlant
