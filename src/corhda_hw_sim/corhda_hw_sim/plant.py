"""The CORHDA plant: EE rigid body + 8 elastic cables over swivel pulleys + winches + drives.

One :meth:`Plant.step` is one I/O period (1 ms): the drives receive their command, the
plant advances ``profile.substeps_per_period`` fixed sub-steps (drive loop at
``drive.loop_rate_hz``, ``sim.substeps_per_drive_update`` physics steps per drive update)
and the drive feedback sampled at the end of the period is returned.

Coupling per sub-step (vectorised over cables, semi-implicit Euler):

1. B_i = p_G + R (b'_i - d'), rho_i = A_i - B_i with A_i the pulley exit point;
   l_i = |rho_i| + r_i alpha_i + l_span (cable.py), u_i = rho_i / |rho_i|;
2. L0_i = L_zero,i + r_D theta_i (L_zero = L_home until a broken cable is re-attached, see
   :meth:`Plant.inject_fault`); f_i from Eq. 2.55 + Kelvin-Voigt, unilateral;
3. EE: F = sum f_i u_i + m g + F_ext, M = sum (B_i - G) x f_i u_i + M_ext (ee_body.py);
4. drums: J_D omega_dot = f r_D + tau_F - tau (Eq. 3.1), drive loop (drive.py).

The pulley geometry (A_i, r_i alpha_i) comes from corhda_kinematics.ik and is re-solved at
the end of a period whenever some B_i has moved more than ``sim.geometry_refresh_m`` since
the last solve (or every period with ``geometry_refresh_every_tick``). Between solves the
exit points are frozen: the true length is stationary in the pulley variables (tangency
and zero swivel moment), so the frozen length differs from ik.py only to second order
(< 4e-8 m for 1 mm of anchor motion, tested), and u_i = rho_i/|rho_i| is exactly the
gradient of the frozen length, which keeps the cable forces conservative.

Faults (cable numbers 1-based as in Table 4.1): cable break, drive fault, stuck encoder,
dropped states (see :meth:`Plant.inject_fault`), visible in the drive status words.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from corhda_drive.drive_io import STATUS_SIM_CABLE_BROKEN, DriveCommand, DriveCommandError, DriveState
from corhda_kinematics.ik import inverse_kinematics, inverse_kinematics_rot

from .cable import cable_tension, elastic_energy, unstretched_for_tension
from .drive import DriveBank, DriveConstants, PlantFriction
from .ee_body import (
    BodyParams,
    com_from_pose,
    com_twist_from_origin,
    gyro_torque,
    kinetic_energy,
    orthonormalize,
    pose_of_origin,
    rotation_step,
    twist_of_origin,
)
from .profiles import PlantProfile, load_profile
from .pulley_fast import PulleySolver

FAULT_KINDS = ("cable_break", "drive_fault", "stuck_encoder", "drop_states")
BACKENDS = ("auto", "numpy", "numba")


class PlantError(RuntimeError):
    """The simulation cannot continue (e.g. the EE left the region where the IK exists)."""


@dataclass(frozen=True)
class GroundTruth:
    """What only a simulator knows (evaluation only; never fed back to a controller)."""

    tick: int
    time_s: float
    pose: np.ndarray                 # (6,) O' pose [p, eps], R = Rx Ry Rz
    twist: np.ndarray                # (6,) [p_dot_O', omega] (omega in the fixed frame)
    rotation: np.ndarray             # (3, 3)
    tensions_n: np.ndarray           # (m,) true cable tensions
    slack: np.ndarray                # (m,) bool: cable not stretched (or broken)
    broken: np.ndarray               # (m,) bool
    motor_angle_rad: np.ndarray      # (m,) theta (pays out positive)
    motor_speed_radps: np.ndarray    # (m,)
    motor_torque_nm: np.ndarray      # (m,) true (noise-free) motor torque
    cable_length_m: np.ndarray       # (m,) whole free length l (incl. the drum-to-pulley span)
    unstretched_length_m: np.ndarray  # (m,) L0


class Plant:
    """The hardware simulator's plant (pure library; the ROS node wraps it).

    ``Plant(profile)`` with a plant-profile name, path or :class:`PlantProfile`; ``ee``
    picks another end-effector of the truth robot, ``payload_kg`` overrides its payload.
    """

    def __init__(self, profile: str | PlantProfile = "nominal", *, ee: str | None = None,
                 payload_kg: float | None = None, backend: str = "auto"):
        if backend not in BACKENDS:
            raise ValueError(f"backend {backend!r}: expected one of {BACKENDS}")
        self._kernel = None
        self._truth_kernel = None
        if backend in ("auto", "numba"):
            try:
                from . import _kernel_numba
                self._kernel = _kernel_numba.advance_period
                self._truth_kernel = _kernel_numba.cable_truth
            except ImportError:
                if backend == "numba":
                    raise
        self.backend = "numba" if self._kernel is not None else "numpy"
        self.profile = prof = load_profile(profile)
        rb = prof.robot
        if rb.dof != 6:
            raise ValueError(f"Plant needs a 6-DOF robot description, {rb.name!r} has dof {rb.dof}")
        self.robot = rb
        self.geometry = g = rb.geometry
        self.m = m = rb.num_cables
        self.ee = rb.ee(ee) if ee else prof.ee
        self.body = BodyParams.from_ee(self.ee, g.pick_offset_m, payload_kg)
        self.gravity = np.asarray(rb.gravity_mps2, dtype=float)
        self.span_m = g.drum_to_pulley_length_m
        self.axial_stiffness_n = rb.cable.axial_stiffness_n
        self.damping_time_s = rb.cable.damping_time_s
        self.dconst = DriveConstants.build(m, rb.winch, prof.drive, prof.period_s,
                                           prof.sim.substeps_per_drive_update)
        self.friction = PlantFriction(rb.friction, prof.friction, 1.3 * rb.winch.cable_speed_max_mps)
        self.drives = DriveBank(self.dconst, self.friction, prof.noise, prof.encoder.offset_counts,
                                np.random.default_rng(0))
        self._seed_noise()
        self._bG = np.ascontiguousarray((g.ee_anchors_m - self.body.com_m[None, :]).T)   # (3, m)
        self._ones3 = np.ones(3)
        self._onesm = np.ones(m)
        self._f_last = np.zeros(m)
        self._f_end = np.zeros(m)                  # truth at the end of tick _end_tick (compiled path)
        self._slack_end = np.zeros(m, dtype=bool)
        self._end_tick = -1
        self._any_broken = False
        self._ext_const = None                     # _external() while it is constant (no random part)
        self._pulleys = PulleySolver(g)
        home = inverse_kinematics(g, prof.encoder.home_pose)
        self.L_home_m = home.lengths_m[0] + self.span_m
        self._ext_force = np.zeros(3)
        self._ext_moment = np.zeros(3)
        self._rand_force = np.zeros(3)
        self._rand_moment = np.zeros(3)
        self.reset(prof.encoder.home_pose)

    # ------------------------------------------------------------------------------------
    # set-up

    def _seed_noise(self) -> None:
        """The noise generators (drives, load cells, disturbance) from the profile's seed."""
        ss = np.random.SeedSequence(self.profile.noise.seed)
        self.drives.rng, self._rng_cells, self._rng_dist = (np.random.default_rng(s) for s in ss.spawn(3))

    def reset(self, pose, tensions_n=None, *, twist=None, slack_m: float = 0.0,
              enable: bool | np.ndarray = True) -> DriveState:
        """EE at ``pose`` (O' pose vector), cables at ``tensions_n`` [N] or slack.

        tensions_n: (m,) or scalar pretension, solved exactly for the unstretched lengths
        (L0 = k l / (k + f)) and so the motor angles; ``None`` leaves every cable straight
        with zero tension plus ``slack_m`` of extra length. The drives are placed so that
        they hold the resulting torque (f r_D) at rest; :meth:`hold_command` returns the
        command that keeps it. The pretension need not balance the EE: if it does not, the
        EE moves from the first step on. Faults are cleared. Returns the tick-0 state.
        """
        m = self.m
        self._seed_noise()              # every run from reset on draws the same noise (profile seed)
        self._p, self._R = com_from_pose(pose, self.body.com_m)
        tw = np.zeros(6) if twist is None else np.asarray(twist, dtype=float)
        self._v, self._wb = com_twist_from_origin(tw, self._R, self.body.com_m)
        self._v = self._v.copy()
        self._wb = self._wb.copy()
        self._refresh_geometry()
        self._broken = np.zeros(m, dtype=bool)
        self._any_broken = False
        self._k = np.full(m, self.axial_stiffness_n)
        self._l_zero = self.L_home_m.copy()      # L0 at theta = 0 (moves only when a cable is re-attached)
        self._drop_pending = 0
        ik = inverse_kinematics_rot(self.geometry, self._p - self._R @ self.body.com_m, self._R)
        length = ik.lengths_m[0] + self.span_m
        if tensions_n is None:
            if slack_m < 0.0 or not math.isfinite(slack_m):
                raise ValueError(f"slack_m: expected a finite value >= 0, got {slack_m!r}")
            l0 = length + slack_m
        else:
            f = np.broadcast_to(np.asarray(tensions_n, dtype=float), (m,))
            if not np.all(np.isfinite(f)):
                raise ValueError("tensions_n: not finite")
            l0 = unstretched_for_tension(length, f, self.axial_stiffness_n)
        rd = self.dconst.drum_radius_m
        theta = (l0 - self.L_home_m) / rd
        # drums move with the cables if the EE starts with a twist (stretch rate 0)
        ldot = (ik.jacobian[0] @ tw)
        d = self.drives
        d.fault[:] = False
        d.stuck[:] = False
        d.set_state(theta, ldot / rd, np.zeros(m), enable)
        drum_speed = np.where(d.locked, 0.0, ldot / rd)        # a closed brake holds its drum
        d.set_state(theta, drum_speed, np.zeros(m), enable)
        cs = self._cable_state()
        d.set_state(theta, drum_speed, np.where(d.torque_on, cs[6] * rd, 0.0), enable)
        self.tick = 0
        self._cache_tick = -1
        self._end_tick = -1
        self._rand_force[:] = 0.0
        self._rand_moment[:] = 0.0
        return d.end_period(0, t_ref=0.0)

    def set_external_wrench(self, force_n=(0.0, 0.0, 0.0), moment_nm=(0.0, 0.0, 0.0)) -> None:
        """An extra constant wrench on the EE at G (fixed frame), on top of the profile's disturbance."""
        f = np.asarray(force_n, dtype=float)
        mo = np.asarray(moment_nm, dtype=float)
        if f.shape != (3,) or mo.shape != (3,) or not (np.all(np.isfinite(f)) and np.all(np.isfinite(mo))):
            raise ValueError("set_external_wrench: force_n and moment_nm must be 3 finite numbers each")
        self._ext_force = f
        self._ext_moment = mo
        self._ext_const = None

    # ------------------------------------------------------------------------------------
    # geometry

    def _refresh_geometry(self) -> None:
        """Re-solve the swivel-pulley IK (corhda_kinematics.ik) at the present pose."""
        p_o = self._p - self._R @ self.body.com_m
        try:
            a_pts, straight, length = self._pulleys.solve(p_o, self._R)
        except ValueError as exc:
            raise PlantError(f"tick {getattr(self, 'tick', 0)}: pulley geometry undefined at the EE pose: {exc}"
                             ) from exc
        self._A = np.ascontiguousarray(a_pts)                          # (3, m)
        self._arcspan = length - straight + self.span_m                # r alpha + span
        self._B_ref = self._p[:, None] + self._R @ self._bG

    def _cable_state(self):
        """Cable kinematics and tensions at the present state (the per-substep formulas).

        Returns (Rb, rho, 1/|rho|, l, Delta l, Delta l_dot, f, slack, L0) with Rb = R (b' - d')
        and rho = A - B (3, m); l is the whole free length incl. the drum-to-pulley span.
        """
        d = self.drives
        rd = self.dconst.drum_radius_m
        rb = self._R @ self._bG
        rho = self._A - self._p[:, None] - rb
        wx, wy, wz = self._wb.tolist()
        om = np.array(((0.0, -wz, wy), (wz, 0.0, -wx), (-wy, wx, 0.0)))
        vb = (self._R @ om) @ self._bG
        vb += self._v[:, None]
        inv = 1.0 / np.sqrt(self._ones3 @ (rho * rho))
        straight = 1.0 / inv
        ldot = -(self._ones3 @ (rho * vb)) * inv
        l0 = self._l_zero + rd * d.theta
        stretch = straight + self._arcspan - l0
        rate = ldot - rd * d.omega
        f, slack = cable_tension(stretch, rate, self._k / l0, self.damping_time_s)
        return rb, rho, inv, straight + self._arcspan, stretch, rate, f, slack, l0

    # ------------------------------------------------------------------------------------
    # stepping

    def step(self, command: DriveCommand) -> DriveState:
        """Advance one I/O period under ``command``; returns the drive state at its end."""
        m = self.m
        if not isinstance(command, DriveCommand):
            raise DriveCommandError(f"command: expected DriveCommand, got {type(command).__name__}")
        if command.position_counts.shape != (m,) or command.velocity_ff_counts_per_s.shape != (m,) \
                or np.shape(command.enable) != (m,):
            raise DriveCommandError(f"command: arrays must have shape ({m},)")
        d = self.drives
        d.begin_period(command)
        self._update_disturbance()
        if self._kernel is not None:
            self._advance_kernel()
        else:
            self._advance_numpy()
        self.tick += 1
        self._R = orthonormalize(self._R) if self.tick % 1000 == 0 else self._R
        b_now = self._p[:, None] + self._R @ self._bG
        if self.profile.sim.geometry_refresh_every_tick or \
                np.max(np.abs(b_now - self._B_ref)) > self.profile.sim.geometry_refresh_m:
            self._refresh_geometry()
        dropped = self._drop_pending > 0
        if dropped:
            self._drop_pending -= 1
        state = d.end_period(self.tick, dropped=dropped)
        if self._any_broken:
            state.status_word[self._broken] |= STATUS_SIM_CABLE_BROKEN
        return state

    def _update_disturbance(self) -> None:
        dist = self.profile.disturbance
        if dist.random_force_n > 0.0 or dist.random_moment_nm > 0.0:
            rho = math.exp(-self.profile.period_s / dist.correlation_time_s)
            q = math.sqrt(1.0 - rho * rho)
            self._rand_force = rho * self._rand_force + q * dist.random_force_n * self._rng_dist.normal(size=3)
            self._rand_moment = rho * self._rand_moment + q * dist.random_moment_nm * self._rng_dist.normal(size=3)

    def _external(self):
        if self._ext_const is not None:
            return self._ext_const
        dist = self.profile.disturbance
        f_ext = self._ext_force + dist.force_n + self._rand_force
        m_ext = self._ext_moment + dist.moment_nm + self._rand_moment
        out = self.dconst.dt_s * (self.gravity + f_ext / self.body.mass_kg), m_ext
        if not (dist.random_force_n > 0.0 or dist.random_moment_nm > 0.0):
            self._ext_const = out           # the same every period until set_external_wrench
        return out

    def _advance_kernel(self) -> None:
        """All sub-steps of one period in the compiled kernel (_kernel_numba.py)."""
        d = self.drives
        c = self.dconst
        body = self.body
        dv_const, m_ext = self._external()
        self._R = np.ascontiguousarray(self._R)
        self._kernel(self._p, self._R, self._v, self._wb, d.theta, d.omega, d.tau, d.tau_cmd,
                     self._A, self._arcspan, self._bG, self._l_zero, self._k, self.damping_time_s,
                     c.drum_radius_m, c.inertia_kgm2, body.mass_kg, body.inertia_kgm2, body.inertia_inv,
                     dv_const, m_ext, c.dt_s, c.substeps_per_update, c.drive_updates,
                     np.ascontiguousarray(d.theta_c, dtype=float), np.ascontiguousarray(d.omega_ff, dtype=float),
                     c.k_pos, c.k_v, c.omega_max, c.tau_max, c.lag_alpha, d._on_f, d._free,
                     self.friction.grid, self.friction.t0, self.friction.s1, d.flags, self._f_last)

    def _advance_numpy(self) -> None:
        """All sub-steps of one period (numpy, vectorised over cables)."""
        d = self.drives
        c = self.dconst
        dt = c.dt_s
        nsub = c.substeps_per_update
        body = self.body
        dv_const, m_ext = self._external()
        dt_m = dt / body.mass_kg
        inertia, inertia_inv = body.inertia_kgm2, body.inertia_inv
        ones_m = self._onesm
        for j in range(c.drive_updates * nsub):
            if j % nsub == 0:
                d.drive_update(j * dt)
            rb, rho, inv, _, _, _, f, _, _ = self._cable_state()
            pf = rho * (f * inv)                     # f_i u_i (3, m)
            force = pf @ ones_m
            s = rb @ pf.T                            # sum (B_i - G) (f_i u_i)^T
            moment = np.array((s[1, 2] - s[2, 1], s[2, 0] - s[0, 2], s[0, 1] - s[1, 0])) + m_ext
            self._v += dt_m * force + dv_const
            self._p += dt * self._v
            wb = self._wb
            wb += dt * (inertia_inv @ (moment @ self._R - gyro_torque(inertia, wb)))
            self._R = rotation_step(self._R, wb, dt)
            d.drum_substep(f)

    # ------------------------------------------------------------------------------------
    # commands and sensors

    def hold_command(self) -> DriveCommand:
        """The command that makes the drives hold their present torque at rest."""
        return self.drives.hold_command()

    def counts_for_unstretched_length(self, unstretched_m: np.ndarray) -> np.ndarray:
        """TRUTH map L0 -> encoder counts (theta = (L0 - L_zero) / r_D); tests use it, a controller cannot."""
        theta = (np.asarray(unstretched_m, dtype=float) - self._l_zero) / self.dconst.drum_radius_m
        return np.rint(theta * self.dconst.counts_per_rad).astype(np.int64) + self.drives.offset_counts

    def _truth_cache(self):
        if self._cache_tick != self.tick:
            self._cache = self._cable_state()
            self._cache_tick = self.tick
        return self._cache

    def _tension_slack(self) -> tuple[np.ndarray, np.ndarray]:
        """True tensions and slack mask now (not copies): the compiled cable_truth where numba is
        there (once per tick, only when asked), else the reference _cable_state."""
        if self._truth_kernel is None:
            cs = self._truth_cache()
            return cs[6], cs[7]
        if self._end_tick != self.tick:
            d = self.drives
            self._R = np.ascontiguousarray(self._R)
            self._truth_kernel(self._p, self._R, self._v, self._wb, d.theta, d.omega, self._A, self._arcspan,
                               self._bG, self._l_zero, self._k, self.damping_time_s, self.dconst.drum_radius_m,
                               self._f_end, self._slack_end)
            self._end_tick = self.tick
        return self._f_end, self._slack_end

    @property
    def tensions_n(self) -> np.ndarray:
        """True cable tensions at the end of the last period."""
        return self._tension_slack()[0].copy()

    @property
    def slack(self) -> np.ndarray:
        """(m,) bool: cable not stretched (tension 0) or broken."""
        return self._tension_slack()[1].copy()

    def load_cells(self) -> np.ndarray:
        """Load cells at the EE attachments: true tension + N(0, noise.load_cell_n) [N]."""
        f = self.tensions_n
        sigma = self.profile.noise.load_cell_n
        if sigma > 0.0:
            f = f + self._rng_cells.normal(0.0, sigma, self.m)
        return f

    def truth_rows(self, copy: bool = True
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The raw CoM state and cable truth of this tick, cheap to take every tick:
        (p_G (3,), R (3, 3), v_G (3,), omega_body (3,), true tensions (m,), slack (m,)).
        :func:`truth_pose_twist` turns batches of them into O' poses and twists. ``copy=False``:
        the plant's own arrays, valid until the next step (for a caller that copies them anyway)."""
        f, slack = self._tension_slack()
        if not copy:
            return self._p, self._R, self._v, self._wb, f, slack
        return self._p.copy(), self._R.copy(), self._v.copy(), self._wb.copy(), f.copy(), slack.copy()

    def truth_pose_twist(self, p_g, rot, v_g, w_b) -> tuple[np.ndarray, np.ndarray]:
        """Batched O' pose (N, 6) and twist (N, 6) from rows of :meth:`truth_rows` (as in ground_truth)."""
        com = self.body.com_m
        return pose_of_origin(p_g, rot, com), twist_of_origin(v_g, rot, w_b, com)

    def ground_truth(self) -> GroundTruth:
        cs = self._truth_cache()
        f, slack = self._tension_slack()
        com = self.body.com_m
        d = self.drives
        return GroundTruth(
            tick=self.tick,
            time_s=self.tick * self.profile.period_s,
            pose=pose_of_origin(self._p, self._R, com),
            twist=twist_of_origin(self._v, self._R, self._wb, com),
            rotation=self._R.copy(),
            tensions_n=f.copy(),
            slack=slack.copy(),
            broken=self._broken.copy(),
            motor_angle_rad=d.theta.copy(),
            motor_speed_radps=d.omega.copy(),
            motor_torque_nm=d.tau.copy(),
            cable_length_m=cs[3].copy(),
            unstretched_length_m=cs[8].copy(),
        )

    def mechanical_energy(self) -> float:
        """EE kinetic + gravity potential + cable elastic + drum kinetic energy [J]."""
        cs = self._truth_cache()
        d = self.drives
        return (kinetic_energy(self.body, self._v, self._wb)
                - self.body.mass_kg * float(self.gravity @ self._p)
                + elastic_energy(cs[4], self._k / cs[8])
                + 0.5 * self.dconst.inertia_kgm2 * float(d.omega @ d.omega))

    # ------------------------------------------------------------------------------------
    # faults

    def inject_fault(self, kind: str, cable: int | None = None, active: bool = True, count: int = 1) -> None:
        """Fault injection; ``cable`` is 1-based (Table 4.1).

        * ``cable_break``: the cable carries no tension from now on. ``active=False`` re-attaches a
          broken cable (a cable that is not broken is left alone) at its present geometric length:
          its unstretched length is set to the free length l it has now, so it comes back slack
          (0 N, no snap however far the EE moved meanwhile) and takes up only as its winch winds
          it in. The encoder-to-L0 relation of that cable changes by the same amount (L_zero):
          a controller must re-home it;
        * ``drive_fault``: torque off, STATUS_FAULT set (brake closes if brake_on_disable);
          ``active=False`` resets the fault;
        * ``stuck_encoder``: the reported position freezes at its present value;
        * ``drop_states``: the next ``count`` states are marked ``dropped`` (cable ignored).
        """
        if kind not in FAULT_KINDS:
            raise ValueError(f"fault kind {kind!r}: expected one of {FAULT_KINDS}")
        if kind == "drop_states":
            if isinstance(count, bool) or not isinstance(count, int) or count < 0:
                raise ValueError(f"count: expected a non-negative integer, got {count!r}")
            self._drop_pending = count if active else 0
            return
        if isinstance(cable, bool) or not isinstance(cable, (int, np.integer)) or not 1 <= cable <= self.m:
            raise ValueError(f"cable: expected a cable number in 1..{self.m}, got {cable!r}")
        i = int(cable) - 1
        if kind == "cable_break":
            if not active and self._broken[i]:
                l_now = self._cable_state()[3][i]
                self._l_zero[i] = l_now - self.dconst.drum_radius_m * self.drives.theta[i]    # L0 = l
            self._broken[i] = active
            self._any_broken = bool(np.any(self._broken))
            self._k[i] = 0.0 if active else self.axial_stiffness_n
        elif kind == "drive_fault":
            self.drives.set_fault(i, active)
        else:
            self.drives.set_stuck(i, active)
        self._cache_tick = -1
        self._end_tick = -1
