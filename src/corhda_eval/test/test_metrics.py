"""Thesis indices (Eqs. 5.1-5.5) and cycle metrics on series with hand-computed answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from corhda_eval import metrics as mt

F_MIN, F_MAX = 20.0, 100.0


def _series():
    # cable 1: small errors around 50 N; cable 2: below f_min twice, above f_max twice;
    # cable 3: always 10 % above a varying desired tension.
    f_des = np.empty((10, 3))
    f_des[:, 0] = 50.0
    f_des[:, 1] = 40.0
    f_des[:, 2] = 20.0 + 5.0 * np.arange(10)      # 20 .. 65 N, actual 22 .. 71.5 N
    f_act = np.empty((10, 3))
    f_act[:, 0] = [50, 52, 48, 55, 45, 50, 50, 50, 50, 50]
    f_act[:, 1] = [10, 15, 20, 25, 30, 110, 120, 50, 50, 50]
    f_act[:, 2] = f_des[:, 2] * 1.1
    return f_act, f_des


def test_indices_match_hand_computation():
    f_act, f_des = _series()
    ti = mt.tension_indices(f_act, f_des, F_MIN, F_MAX)
    # Eq. 5.1: cable 1 |err| = 0,2,2,5,5,0,... -> 14/10; cable 2: 280/10; cable 3: 0.1 * mean(20..65)
    np.testing.assert_allclose(ti.id1_n, [1.4, 28.0, 0.1 * 42.5])
    # Eq. 5.2: relative errors
    np.testing.assert_allclose(ti.id2_pct, [1.4 / 50 * 100, 28.0 / 40 * 100, 10.0])
    # Eq. 5.3: cable 2 has 10, 15 below 20 (20 itself is not below) and 110, 120 above 100
    np.testing.assert_allclose(ti.id3_pct, [0.0, 40.0, 0.0])
    np.testing.assert_array_equal(ti.n_below, [0, 2, 0])
    np.testing.assert_array_equal(ti.n_above, [0, 2, 0])
    # Eq. 5.4: (10 + 5) / 2; Eq. 5.5 with the n_sMax limit: (10 + 20) / 2; 0 where no sample is outside
    np.testing.assert_allclose(ti.id4_n, [0.0, 7.5, 0.0])
    np.testing.assert_allclose(ti.id5_n, [0.0, 15.0, 0.0])
    np.testing.assert_array_equal(ti.n_samples, [10, 10, 10])


def test_without_desired_only_limit_indices():
    f_act, _ = _series()
    ti = mt.tension_indices(f_act, None, F_MIN, F_MAX)
    assert np.isnan(ti.id1_n).all() and np.isnan(ti.id2_pct).all()
    np.testing.assert_allclose(ti.id3_pct, [0.0, 40.0, 0.0])


def test_nan_samples_are_left_out_per_cable():
    f_act, f_des = _series()
    f_act[3, 0] = np.nan      # the |err| = 5 sample of cable 1
    f_act[0, 1] = np.nan      # the 10 N sample of cable 2
    ti = mt.tension_indices(f_act, f_des, F_MIN, F_MAX)
    np.testing.assert_array_equal(ti.n_samples, [9, 9, 10])
    assert ti.id1_n[0] == pytest.approx(9.0 / 9)
    assert ti.id3_pct[1] == pytest.approx(3 / 9 * 100)
    assert ti.id4_n[1] == pytest.approx(5.0)


def test_indices_against_a_loop_implementation():
    rng = np.random.default_rng(11)
    f_act = rng.uniform(0, 130, (500, 8))
    f_des = rng.uniform(25, 90, (500, 8))
    ti = mt.tension_indices(f_act, f_des, F_MIN, F_MAX)
    for i in range(8):
        fa, fd = list(f_act[:, i]), list(f_des[:, i])
        lo = [F_MIN - f for f in fa if f < F_MIN]
        hi = [f - F_MAX for f in fa if f > F_MAX]
        assert ti.id1_n[i] == pytest.approx(sum(abs(a - d) for a, d in zip(fa, fd, strict=True)) / len(fa))
        assert ti.id2_pct[i] == pytest.approx(100 * sum(abs(a - d) / d for a, d in zip(fa, fd, strict=True)) / len(fa))
        assert ti.id3_pct[i] == pytest.approx(100 * (len(lo) + len(hi)) / len(fa))
        assert ti.id4_n[i] == pytest.approx(sum(lo) / len(lo) if lo else 0.0)
        assert ti.id5_n[i] == pytest.approx(sum(hi) / len(hi) if hi else 0.0)


def test_time_below_and_min_tension():
    t = np.array([0.0, 0.5, 1.5, 1.6])          # durations 0.5, 1.0, 0.1, last = median 0.5
    f = np.array([[25.0, 30.0], [10.0, 30.0], [10.0, 19.0], [30.0, 30.0]])
    np.testing.assert_allclose(mt.sample_durations(t), [0.5, 1.0, 0.1, 0.5])
    np.testing.assert_allclose(mt.time_below(t, f, F_MIN), [1.1, 0.1])
    np.testing.assert_allclose(mt.min_tension(f), [10.0, 19.0])
    with pytest.raises(ValueError, match="non-decreasing"):
        mt.sample_durations([0.0, 1.0, 0.5])
    with pytest.raises(ValueError, match="samples"):
        mt.time_below(t[:3], f, F_MIN)


def test_fe_tracking_only_force_controlled_samples():
    fe_set = np.full((4, 3), 1000.0)
    fe_act = np.array([[1002, 990, 0], [998, 1010, 0], [1004, 1000, 0], [1000, 5000, 0]], float)
    mask = np.array([[1, 1, 0], [1, 1, 0], [1, 0, 0], [1, 0, 0]], bool)
    fe = mt.fe_tracking(fe_set, fe_act, mask)
    np.testing.assert_array_equal(fe.n_samples, [4, 2, 0])
    np.testing.assert_allclose(fe.mean_abs[:2], [2.0, 10.0])  # (2 + 2 + 4 + 0) / 4
    np.testing.assert_allclose(fe.max_abs[:2], [4.0, 10.0])   # the 5000 sample is not force-controlled
    assert math.isnan(fe.mean_abs[2]) and math.isnan(fe.max_abs[2])


def test_position_error_and_stats():
    err = mt.position_error_mm([[0, 0, 0], [1, 1, 1]], [[0.003, 0.004, 0], [1, 1, 1]])
    np.testing.assert_allclose(err, [5.0, 0.0])
    st = mt.error_stats(err)
    assert st == {"n": 2, "max": 5.0, "mean": 2.5, "rms": pytest.approx(math.sqrt(12.5))}
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        mt.position_error_mm([[0, 0]], [[0, 0]])


def test_cycle_stats_from_plan_status():
    # plan 1: accepted 0.1, executing 1.0, done 1.6; plan 2: executing 1.6, done 2.5; a rejected
    # request (plan 0); plan 3 executing at 2.5 then aborted
    pid = [1, 1, 0, 1, 2, 2, 2, 3, 3]
    st = [mt.ACCEPTED, mt.EXECUTING, mt.REJECTED, mt.DONE, mt.ACCEPTED, mt.EXECUTING, mt.DONE, mt.EXECUTING,
          mt.ABORTED]
    ts = [0.1, 1.0, 1.2, 1.6, 1.3, 1.6, 2.5, 2.5, 2.7]
    cs = mt.cycle_stats(pid, st, ts)
    assert cs.cycle_s == {1: pytest.approx(0.6), 2: pytest.approx(0.9)}
    assert (cs.n_accepted, cs.n_rejected, cs.n_done, cs.n_aborted) == (3, 1, 2, 1)
    assert cs.picks_per_min == pytest.approx(60 * 2 / (2.5 - 1.0))
    assert cs.mean_s == pytest.approx(0.75) and cs.max_s == pytest.approx(0.9)
    empty = mt.cycle_stats([], [], [])
    assert empty.n_done == 0 and math.isnan(empty.picks_per_min)


def test_late_and_missing_ticks():
    assert mt.late_ticks([2, 2, 3, 7]) == {"total": 7, "during_recording": 5}
    assert mt.late_ticks([]) == {"total": 0, "during_recording": 0}
    assert mt.missing_ticks([5, 6, 7, 10, 11]) == 2


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="same shape"):
        mt.force_error_indices(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="f_max"):
        mt.limit_indices(np.zeros((3, 2)), 50.0, 20.0)
    with pytest.raises(ValueError, match="samples x cables"):
        mt.limit_indices(np.zeros((2, 2, 2)), 1.0, 2.0)
