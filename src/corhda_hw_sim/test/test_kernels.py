"""The optional numba kernel reproduces the numpy reference path."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_drive.drive_io import DriveCommand
from corhda_hw_sim.openloop import static_tensions
from corhda_hw_sim.plant import Plant

# numba is optional: Plant(backend="auto") falls back to the numpy path without it
pytest.importorskip("numba", reason="numba (optional: the plant's fast kernel) is not installed")


def _hold(pl, pose):
    return static_tensions(pl.robot, pl.body, pose)


def test_numba_equals_numpy(thesis_like, cycle):
    out = {}
    for backend in ("numpy", "numba"):
        pl = Plant(thesis_like, backend=backend)
        assert pl.backend == backend
        pl.reset(cycle.trajectory.poses[0], cycle.tensions_n[0])
        en = np.ones(8, bool)
        rec = []
        for k in range(0, 600):
            st = pl.step(DriveCommand(cycle.position_counts[k], cycle.velocity_ff_counts_per_s[k], en))
            if k == 300:
                pl.inject_fault("cable_break", 6)
            rec.append(np.concatenate([pl.tensions_n, pl.ground_truth().pose, st.torque_nm]))
        out[backend] = np.array(rec)
    np.testing.assert_allclose(out["numba"], out["numpy"], rtol=0, atol=1e-8)


def test_numba_saturation_flags(nominal):
    out = {}
    for backend in ("numpy", "numba"):
        pl = Plant(nominal, backend=backend)
        pl.reset(pl.profile.encoder.home_pose, _hold(pl, pl.profile.encoder.home_pose))
        cmd = pl.hold_command()
        big = DriveCommand(cmd.position_counts + 400000, np.zeros(8), cmd.enable)
        out[backend] = [pl.step(big).status_word for _ in range(3)]
    np.testing.assert_array_equal(np.array(out["numba"]), np.array(out["numpy"]))


def test_compiled_truth_equals_the_reference_cable_state(thesis_like, cycle):
    """The per-tick truth (cable_truth, compiled) is plant.py's _cable_state to rounding, every tick,
    after a fault (no stale tick) and after a reset; truth_rows(copy=False) gives the same values."""
    pl = Plant(thesis_like, backend="numba")
    pl.reset(cycle.trajectory.poses[0], cycle.tensions_n[0])
    en = np.ones(8, bool)
    for k in range(0, 400):
        pl.step(DriveCommand(cycle.position_counts[k], cycle.velocity_ff_counts_per_s[k], en))
        if k == 200:
            assert pl.tensions_n[2] > 0.0                  # this tick's truth taken, then ...
            pl.inject_fault("cable_break", 3)          # ... the tensions change without a step
        ref = pl._cable_state()
        rows = pl.truth_rows(copy=False)
        np.testing.assert_allclose(rows[4], ref[6], rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(rows[5], ref[7])
        np.testing.assert_array_equal(pl.tensions_n, rows[4])
        copied = pl.truth_rows()
        for a, b in zip(copied, rows, strict=True):
            np.testing.assert_array_equal(a, b)
    assert pl.slack[2] and pl.tensions_n[2] == 0.0
    pose = cycle.trajectory.poses[0]
    pl.reset(pose, _hold(pl, pose))                     # a reset: no stale truth
    np.testing.assert_allclose(pl.tensions_n, pl._cable_state()[6], rtol=1e-12, atol=1e-9)
