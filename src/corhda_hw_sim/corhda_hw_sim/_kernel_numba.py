"""Optional compiled kernel: the sub-steps of one period, the same formulas as Plant._advance_numpy.

Used by :class:`corhda_hw_sim.plant.Plant` when numba is importable (``backend="auto"``);
test_kernels.py checks that it reproduces the numpy path. The numpy implementation in
plant.py / drive.py / cable.py / ee_body.py is the reference and the documentation of the
model; this file only re-expresses its per-substep loop with explicit loops over cables so
that numba can compile it (a numpy call costs ~1 us, a compiled sub-step ~1 us in total).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from corhda_drive.drive_io import STATUS_SPEED_LIMIT as _SPEED_LIMIT
from corhda_drive.drive_io import STATUS_TORQUE_LIMIT as _TORQUE_LIMIT


@njit(cache=True, fastmath=False, inline="always")
def _cable(i, p, rot, v, wb, theta, omega, a_pts, arcspan, b_g, l_home, k_axial, beta, r_d):
    """Cable i at the present state (plant.py's _cable_state, cable.py's cable_tension): its tension,
    whether it is taut, the vector h from B_i to A_i with 1/|h|, and R b'_i."""
    wx, wy, wz = wb[0], wb[1], wb[2]
    bx, by, bz = b_g[0, i], b_g[1, i], b_g[2, i]
    r0 = rot[0, 0] * bx + rot[0, 1] * by + rot[0, 2] * bz
    r1 = rot[1, 0] * bx + rot[1, 1] * by + rot[1, 2] * bz
    r2 = rot[2, 0] * bx + rot[2, 1] * by + rot[2, 2] * bz
    h0 = a_pts[0, i] - p[0] - r0
    h1 = a_pts[1, i] - p[1] - r1
    h2 = a_pts[2, i] - p[2] - r2
    # omega_b x b' then R: velocity of B relative to G
    c0 = wy * bz - wz * by
    c1 = wz * bx - wx * bz
    c2 = wx * by - wy * bx
    vb0 = rot[0, 0] * c0 + rot[0, 1] * c1 + rot[0, 2] * c2 + v[0]
    vb1 = rot[1, 0] * c0 + rot[1, 1] * c1 + rot[1, 2] * c2 + v[1]
    vb2 = rot[2, 0] * c0 + rot[2, 1] * c1 + rot[2, 2] * c2 + v[2]
    inv = 1.0 / math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
    straight = 1.0 / inv
    ldot = -(h0 * vb0 + h1 * vb1 + h2 * vb2) * inv
    l0 = l_home[i] + r_d * theta[i]
    stretch = straight + arcspan[i] - l0
    rate = ldot - r_d * omega[i]
    kl = k_axial[i] / l0
    taut = stretch > 0.0 and kl > 0.0
    fi = max(kl * (stretch + beta * rate), 0.0) if taut else 0.0
    return fi, taut, h0, h1, h2, inv, r0, r1, r2


@njit(cache=True, fastmath=False)
def advance_period(p, rot, v, wb, theta, omega, tau, tau_cmd,
                   a_pts, arcspan, b_g, l_home, k_axial, beta, r_d, j_d, mass, inertia, inertia_inv,
                   dv_const, m_ext, dt, nsub, n_updates, theta_c, omega_ff, k_pos, k_v, omega_max, tau_max,
                   lag_alpha, on_f, free, grid, t0, s1, flags, f_out):
    m = theta.shape[0]
    rb = np.empty((3, m))
    f = np.empty(m)
    dt_m = dt / mass
    for j in range(n_updates * nsub):
        if j % nsub == 0:                                    # drive loop (drive.py: drive_update)
            tin = j * dt
            for i in range(m):
                w_cmd = k_pos * (theta_c[i] + omega_ff[i] * tin - theta[i]) + omega_ff[i]
                if abs(w_cmd) > omega_max:
                    flags[i] |= _SPEED_LIMIT
                    w_cmd = min(max(w_cmd, -omega_max), omega_max)
                tq = k_v * (omega[i] - w_cmd)
                if abs(tq) > tau_max:
                    flags[i] |= _TORQUE_LIMIT
                    tq = min(max(tq, -tau_max), tau_max)
                tau_cmd[i] = tq * on_f[i]
        wx, wy, wz = wb[0], wb[1], wb[2]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        mx = 0.0
        my = 0.0
        mz = 0.0
        for i in range(m):                                   # cables (plant.py: _cable_state)
            fi, _taut, h0, h1, h2, inv, r0, r1, r2 = _cable(i, p, rot, v, wb, theta, omega, a_pts, arcspan, b_g,
                                                            l_home, k_axial, beta, r_d)
            rb[0, i] = r0
            rb[1, i] = r1
            rb[2, i] = r2
            f[i] = fi
            s = fi * inv
            px, py, pz = h0 * s, h1 * s, h2 * s
            fx += px
            fy += py
            fz += pz
            mx += r1 * pz - r2 * py
            my += r2 * px - r0 * pz
            mz += r0 * py - r1 * px
        mx += m_ext[0]
        my += m_ext[1]
        mz += m_ext[2]
        v[0] += dt_m * fx + dv_const[0]
        v[1] += dt_m * fy + dv_const[1]
        v[2] += dt_m * fz + dv_const[2]
        p[0] += dt * v[0]
        p[1] += dt * v[1]
        p[2] += dt * v[2]
        # body-frame moment R^T M and gyroscopic term (ee_body.py)
        mb0 = rot[0, 0] * mx + rot[1, 0] * my + rot[2, 0] * mz
        mb1 = rot[0, 1] * mx + rot[1, 1] * my + rot[2, 1] * mz
        mb2 = rot[0, 2] * mx + rot[1, 2] * my + rot[2, 2] * mz
        hh0 = inertia[0, 0] * wx + inertia[0, 1] * wy + inertia[0, 2] * wz
        hh1 = inertia[1, 0] * wx + inertia[1, 1] * wy + inertia[1, 2] * wz
        hh2 = inertia[2, 0] * wx + inertia[2, 1] * wy + inertia[2, 2] * wz
        q0 = mb0 - (wy * hh2 - wz * hh1)
        q1 = mb1 - (wz * hh0 - wx * hh2)
        q2 = mb2 - (wx * hh1 - wy * hh0)
        wb[0] += dt * (inertia_inv[0, 0] * q0 + inertia_inv[0, 1] * q1 + inertia_inv[0, 2] * q2)
        wb[1] += dt * (inertia_inv[1, 0] * q0 + inertia_inv[1, 1] * q1 + inertia_inv[1, 2] * q2)
        wb[2] += dt * (inertia_inv[2, 0] * q0 + inertia_inv[2, 1] * q1 + inertia_inv[2, 2] * q2)
        ax, ay, az = wb[0] * dt, wb[1] * dt, wb[2] * dt    # ee_body.rotation_step
        th2 = ax * ax + ay * ay + az * az
        if th2 >= 1e-30:
            th = math.sqrt(th2)
            sn = math.sin(th) / th
            cc = (1.0 - math.cos(th)) / th2
            d00 = 1.0 - cc * (ay * ay + az * az)
            d01 = cc * ax * ay - sn * az
            d02 = cc * ax * az + sn * ay
            d10 = cc * ax * ay + sn * az
            d11 = 1.0 - cc * (ax * ax + az * az)
            d12 = cc * ay * az - sn * ax
            d20 = cc * ax * az - sn * ay
            d21 = cc * ay * az + sn * ax
            d22 = 1.0 - cc * (ax * ax + ay * ay)
            for r in range(3):
                e0, e1, e2 = rot[r, 0], rot[r, 1], rot[r, 2]
                rot[r, 0] = e0 * d00 + e1 * d10 + e2 * d20
                rot[r, 1] = e0 * d01 + e1 * d11 + e2 * d21
                rot[r, 2] = e0 * d02 + e1 * d12 + e2 * d22
        for i in range(m):                                   # drums (drive.py: drum_substep)
            vel = r_d * omega[i]
            tf = np.interp(vel, grid, t0) + np.interp(vel, grid, s1) * f[i]
            omega[i] += (dt / j_d) * (f[i] * r_d + tf - tau[i])
            omega[i] *= free[i]
            theta[i] += dt * omega[i]
            tau[i] += lag_alpha * (tau_cmd[i] - tau[i])
    for i in range(m):
        f_out[i] = f[i]


@njit(cache=True, fastmath=False)
def cable_truth(p, rot, v, wb, theta, omega, a_pts, arcspan, b_g, l_home, k_axial, beta, r_d, f_out, slack_out):
    """Tension and slack of every cable at the present state: plant.py's _cable_state and cable.py's
    cable_tension, the same formulas per cable (equal to rounding). The per-tick truth of hw_sim
    without the ~20 small numpy calls of the reference path."""
    for i in range(theta.shape[0]):
        fi, taut, _h0, _h1, _h2, _inv, _r0, _r1, _r2 = _cable(i, p, rot, v, wb, theta, omega, a_pts, arcspan, b_g,
                                                              l_home, k_axial, beta, r_d)
        f_out[i] = fi
        slack_out[i] = not taut
