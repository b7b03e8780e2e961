"""Drive-only test rig: N independent winch chains, each with a hanging mass or no load.

This is the set-up of the thesis's identification protocols (L669-L682): one cable
detached from the EE runs from the drum over its pulley and carries a hanging mass
(m > 0), or the cable is fully coiled and the drum spins with no load (m = 0). The winch,
drive, friction and noise are the plant profile's truth (drive.py), the cable the same
elastic model as the plant (cable.py). The N channels are simulated together (vectorised),
so a whole grid of masses x velocities runs at once.

Coordinates per channel: z [m] is the vertical distance from the pulley exit down to the
mass (grows as the cable pays out), so the free cable length is l = z + l_span and the
mass obeys m z_ddot = m g - f.
"""

from __future__ import annotations

import numpy as np

from corhda_drive.drive_io import DriveCommand, DriveCommandError, DriveState

from .cable import cable_tension, unstretched_for_tension
from .drive import DriveBank, DriveConstants, PlantFriction
from .profiles import PlantProfile, load_profile


class WinchRig:
    """N winch chains of the plant profile's truth, loaded by hanging masses (0: no load)."""

    def __init__(self, profile: str | PlantProfile, masses_kg, *, span_m: float | None = None,
                 seed_offset: int = 0):
        self.profile = prof = load_profile(profile)
        rb = prof.robot
        masses = np.atleast_1d(np.asarray(masses_kg, dtype=float))
        if masses.ndim != 1 or masses.size == 0 or np.any(masses < 0.0) or not np.all(np.isfinite(masses)):
            raise ValueError("masses_kg: expected a non-empty 1-D array of finite masses >= 0")
        self.n = n = masses.size
        self.masses_kg = masses
        self.loaded = masses > 0.0
        self.g = float(np.linalg.norm(rb.gravity_mps2))
        self.span_m = rb.geometry.drum_to_pulley_length_m if span_m is None else float(span_m)
        self.axial_stiffness_n = rb.cable.axial_stiffness_n
        self.damping_time_s = rb.cable.damping_time_s
        self.dconst = DriveConstants.build(n, rb.winch, prof.drive, prof.period_s,
                                           prof.sim.substeps_per_drive_update)
        self.friction = PlantFriction(rb.friction, prof.friction, 1.3 * rb.winch.cable_speed_max_mps)
        rng = np.random.default_rng(np.random.SeedSequence([prof.noise.seed, 101, seed_offset]))
        self.drives = DriveBank(self.dconst, self.friction, prof.noise, 0, rng)
        self._k = np.where(self.loaded, self.axial_stiffness_n, 0.0)
        self._minv = np.where(self.loaded, 1.0 / np.where(self.loaded, masses, 1.0), 0.0)
        self.z = np.zeros(n)
        self.zdot = np.zeros(n)
        self.L_home_m = np.zeros(n)
        self.tick = 0
        self.reset(0.5)

    def reset(self, z_m, enable: bool = True) -> DriveState:
        """Masses at rest at depth ``z_m`` below the pulley (scalar or (N,)), in static
        equilibrium (f = m g); the drives hold them. theta = 0 at the start position."""
        z = np.broadcast_to(np.asarray(z_m, dtype=float), (self.n,)).copy()
        if np.any(z <= 0.0):
            raise ValueError("z_m: masses must hang below the pulley (z > 0)")
        self.z = z
        self.zdot = np.zeros(self.n)
        f = self.masses_kg * self.g
        l0 = unstretched_for_tension(z + self.span_m, f, self.axial_stiffness_n)
        self.L_home_m = l0.copy()               # theta = 0 at the start
        rd = self.dconst.drum_radius_m
        self.drives.fault[:] = False
        self.drives.stuck[:] = False
        self.drives.set_state(np.zeros(self.n), np.zeros(self.n), f * rd, enable)
        self.tick = 0
        return self.drives.end_period(0, t_ref=0.0)

    def tension(self) -> tuple[np.ndarray, np.ndarray]:
        """(f, slack) at the present state."""
        d = self.drives
        rd = self.dconst.drum_radius_m
        l0 = self.L_home_m + rd * d.theta
        return cable_tension(self.z + self.span_m - l0, self.zdot - rd * d.omega, self._k / l0,
                             self.damping_time_s)

    def hold_command(self) -> DriveCommand:
        return self.drives.hold_command()

    def step(self, command: DriveCommand) -> DriveState:
        if not isinstance(command, DriveCommand) or command.position_counts.shape != (self.n,):
            raise DriveCommandError(f"command: expected DriveCommand of {self.n} channels")
        d = self.drives
        c = self.dconst
        d.begin_period(command)
        dt = c.dt_s
        nsub = c.substeps_per_update
        g_dt = self.g * dt * self.loaded
        minv_dt = self._minv * dt
        for j in range(c.drive_updates * nsub):
            if j % nsub == 0:
                d.drive_update(j * dt)
            f, _ = self.tension()
            self.zdot += g_dt - minv_dt * f
            self.zdot *= self.loaded
            self.z += dt * self.zdot
            d.drum_substep(f)
        self.tick += 1
        return d.end_period(self.tick)
