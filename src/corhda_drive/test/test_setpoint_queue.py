"""SetpointQueue: the drive side of the lookahead contract (apply the stamped command, extrapolate,
hold, quick stop; duplicates, conflicts, late and early commands)."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_drive.drive_io import DriveCommand
from corhda_drive.setpoint_queue import (
    APPLIED,
    CONFLICT,
    DUPLICATE,
    EXTRAPOLATED,
    HELD,
    IDLE,
    LATE,
    QUEUED,
    QUICK_STOP,
    TOO_EARLY,
    SetpointQueue,
    SetpointQueueError,
)

M = 3
T = 1e-3


def cmd(pos, vel=0.0, enable=True) -> DriveCommand:
    return DriveCommand.make(np.full(M, pos, dtype=np.int64), vel, enable, m=M)


def make(**kw) -> SetpointQueue:
    q = SetpointQueue(M, T, **kw)
    q.reset(0, cmd(0, enable=False))
    return q


def test_applies_the_command_stamped_for_each_tick_in_any_arrival_order():
    q = make()
    for k in (2, 0, 1):
        assert q.push(k, cmd(100 + k)) == QUEUED
    for k in range(3):
        c, ev = q.take()
        assert ev == APPLIED and int(c.position_counts[0]) == 100 + k
    assert q.counters.applied == 3 and q.counters.starved == 0


def test_idle_before_the_first_command_is_not_starvation():
    q = make()
    c, ev = q.take()
    assert ev == IDLE and not np.any(c.enable)
    assert q.counters.starved == 0


def test_starved_extrapolates_with_the_last_feed_forward_then_resumes():
    q = make(extrapolate_ticks=3, hold_ticks=5)
    q.push(0, cmd(1000, vel=2.0e5))          # 200 counts per tick
    q.take()
    for j in (1, 2, 3):
        c, ev = q.take()
        assert ev == EXTRAPOLATED
        assert int(c.position_counts[0]) == 1000 + 200 * j
        np.testing.assert_array_equal(c.velocity_ff_counts_per_s, 2.0e5)
    q.push(4, cmd(1800, vel=2.0e5))          # back in time: nothing latched
    c, ev = q.take()
    assert ev == APPLIED and int(c.position_counts[0]) == 1800
    assert q.counters.extrapolated == 3 and q.counters.starved == 3 and not q.in_quick_stop


def test_long_starvation_holds_at_zero_velocity_then_quick_stops_with_brakes():
    q = make(extrapolate_ticks=2, hold_ticks=3)
    q.push(0, cmd(0, vel=1.0e5))
    q.take()
    events = [q.take() for _ in range(8)]
    kinds = [ev for _, ev in events]
    assert kinds == [EXTRAPOLATED] * 2 + [HELD] * 3 + [QUICK_STOP] * 3
    held = events[2][0]
    assert int(held.position_counts[0]) == 200          # where extrapolation left it
    np.testing.assert_array_equal(held.velocity_ff_counts_per_s, 0.0)
    assert np.all(held.enable)
    off = events[-1][0]
    assert not np.any(off.enable) and int(off.position_counts[0]) == 200
    assert q.in_quick_stop and q.counters.quick_stops == 1


def test_quick_stop_latches_until_the_controller_disables():
    q = make(extrapolate_ticks=0, hold_ticks=1)
    q.push(0, cmd(0))
    q.take()
    q.take()                                            # starved -> held (latched)
    assert q.in_quick_stop
    q.push(2, cmd(5000))                                # an enable command is not enough
    c, ev = q.take()
    assert ev == QUICK_STOP and q.counters.ignored_in_stop == 1
    q.push(3, cmd(7, enable=False))                     # acknowledged
    c, ev = q.take()
    assert ev == APPLIED and not q.in_quick_stop and int(c.position_counts[0]) == 7
    q.push(4, cmd(8))
    assert q.take()[1] == APPLIED


def test_one_command_per_tick_duplicates_conflicts_late_and_early():
    q = make(capacity_ticks=4)
    assert q.push(1, cmd(1)) == QUEUED
    assert q.push(1, cmd(1)) == DUPLICATE
    assert q.push(1, cmd(2)) == CONFLICT
    assert q.push(5, cmd(5)) == TOO_EARLY
    assert q.push(4, cmd(4)) == QUEUED
    q.take()                                            # tick 0: idle
    c, ev = q.take()                                    # tick 1: the first of the two
    assert ev == APPLIED and int(c.position_counts[0]) == 1
    assert q.push(1, cmd(9)) == LATE
    assert (q.counters.duplicates, q.counters.conflicts, q.counters.late, q.counters.too_early) == (1, 1, 1, 1)
    assert q.depth == 1 and q.lead_ticks() == 2


def test_bad_configuration_is_refused():
    with pytest.raises(SetpointQueueError, match="extrapolate_ticks"):
        SetpointQueue(M, T, extrapolate_ticks=-1)
    with pytest.raises(SetpointQueueError, match="period_s"):
        SetpointQueue(M, 0.0)


def test_a_disabled_drive_is_never_starved():
    q = make(extrapolate_ticks=1, hold_ticks=1)
    q.push(0, cmd(5, enable=False))
    q.take()
    for _ in range(10):
        c, ev = q.take()
        assert ev == IDLE and not np.any(c.enable)
    assert q.counters.starved == 0 and not q.in_quick_stop
    q.push(11, cmd(6))
    assert q.take()[1] == APPLIED


def test_a_resent_copy_of_the_applied_command_is_a_duplicate_not_late():
    """Lockstep re-send: the command applied for a tick arrives again -> duplicate; a different
    command for that tick, or one for a tick that was starved, stays late."""
    q = make()
    q.push(0, cmd(5))
    assert q.take()[1] == APPLIED
    assert q.push(0, cmd(5)) == DUPLICATE
    assert q.push(0, cmd(6)) == LATE
    q.take()                      # tick 1: starved (extrapolated), nothing applied for it
    assert q.push(1, cmd(5)) == LATE
    assert q.counters.duplicates == 1 and q.counters.late == 2


# -- the stop along a drive path and the plausibility check (issue [U1]) ------------------

def _path(n: int = 200, step: float = 300.0, dyn: float = 40.0, stop_time_s: float = 0.02, fade: int = 0):
    """A path moving every axis at ``step`` counts per sample; the dynamic FE part is ``dyn``."""
    from corhda_drive.drive_io import DrivePath

    shape = np.array([1.0, -0.5, 2.0])[None, :M]
    static = np.rint(np.arange(n, dtype=float)[:, None] * step * shape).astype(np.int64)
    full = static - np.rint(dyn * shape).astype(np.int64)
    return DrivePath.make(7, full, static, np.full((n, M), step / T), stop_time_s, m=M, correction_fade_ticks=fade)


def _on_path(path, k: int, delta: int = 0) -> DriveCommand:
    return DriveCommand.make(path.position_counts[k] + delta, path.velocity_ff_counts_per_s[k], True, m=M,
                                   path_id=path.path_id, path_sample=float(k), path_rate=1.0)


def test_starved_on_a_path_follows_it_then_brakes_along_it_to_rest_and_holds():
    from corhda_drive.setpoint_queue import STOPPING

    path = _path()
    q = make(extrapolate_ticks=3, hold_ticks=5)
    q.add_path(path)
    for k in range(10):
        q.push(k, _on_path(path, k, delta=11))
        q.take()
    out, events = [], []
    for _ in range(60):
        c, ev = q.take()
        out.append(c.position_counts.astype(float))
        events.append(ev)
    out = np.array(out)
    # extrapolated along the path at full rate: exactly the path's set-points (+ the kept correction)
    assert events[:3] == [EXTRAPOLATED] * 3
    np.testing.assert_array_equal(out[:3], path.position_counts[10:13] + 11)
    assert events[3] == STOPPING and q.in_quick_stop and q.stopping_along_path
    # every set-point lies on the path: the axes stay consistent (cable 3 = 2 x cable 1, -0.5 for cable 2)
    moving = out[3:] - 11
    np.testing.assert_allclose(moving[:, 2] - moving[0, 2], 2.0 * (moving[:, 0] - moving[0, 0]), atol=2.0)
    # the steps shrink linearly to zero (rate 1 -> 0 in stop_time_s = 20 ticks), then it holds
    steps = np.diff(out[:, 0])
    assert np.all(np.diff(steps[3:22]) <= 1.0)
    n_stop = q.counters.stopping
    assert 18 <= n_stop <= 21
    # at rest: the static set-point (the dynamic FE part gone) plus the kept correction
    rest = out[3 + n_stop - 1]
    np.testing.assert_allclose(out[3 + n_stop:3 + n_stop + 5], np.broadcast_to(rest, (5, M)))
    assert events[3 + n_stop:3 + n_stop + 5] == [HELD] * 5
    assert events[-1] == QUICK_STOP
    assert q.counters.path_stops == 1 and q.counters.axis_stops == 0


def test_the_closed_loop_correction_fades_out_over_the_paths_fade_ticks():
    path = _path(fade=4)
    q = make(extrapolate_ticks=10, hold_ticks=5)
    q.add_path(path)
    q.push(0, _on_path(path, 0, delta=400))
    q.take()
    got = [int(q.take()[0].position_counts[0]) - int(path.position_counts[j][0]) for j in range(1, 7)]
    assert got == [300, 200, 100, 0, 0, 0]


def _shifted(path, path_id: int, offset):
    """A path that starts where ``path`` ends (the next plan, back to back)."""
    from corhda_drive.drive_io import DrivePath

    shift = path.position_counts[-1] - path.position_counts[0] + np.asarray(offset, dtype=np.int64)
    return DrivePath.make(path_id, path.position_counts + shift, path.static_position_counts + shift,
                          path.velocity_ff_counts_per_s, path.stop_time_s, m=M,
                          correction_fade_ticks=path.correction_fade_ticks)


def test_extrapolation_past_a_paths_end_carries_on_along_the_next_path_and_brakes_there():
    from corhda_drive.setpoint_queue import STOPPING

    a = _path(n=20)
    b = _shifted(a, 8, [0, 0, 0])
    q = make(extrapolate_ticks=6, hold_ticks=5)
    q.add_path(a)
    q.add_path(b)
    for k in range(17):                         # the last applied command: sample 16 of 19, next path b
        c = _on_path(a, k, delta=11)
        q.push(k, DriveCommand.make(c.position_counts, c.velocity_ff_counts_per_s, True, m=M,
                                          path_id=a.path_id, path_sample=float(k), path_rate=1.0,
                                          next_path_id=b.path_id))
        q.take()
    out = [q.take() for _ in range(8)]
    pos = np.array([c.position_counts for c, _ in out])
    assert [ev for _, ev in out[:6]] == [EXTRAPOLATED] * 6 and out[6][1] == STOPPING
    # samples 17, 18, 19 of a, then 1, 2, 3 of b (b's 0 is a's 19): no step at the seam
    np.testing.assert_array_equal(pos[:3], a.position_counts[17:20] + 11)
    np.testing.assert_array_equal(pos[3:6], b.position_counts[1:4] + 11)
    # and the stop brakes along b (its steps shrink), not at a's end
    assert np.all(np.abs(np.diff(pos[5:, 0])) > 0)
    assert q.counters.path_stops == 1 and q.counters.axis_stops == 0


def test_an_announced_plan_starts_on_its_tick_and_a_stop_before_it_stays_at_rest():
    """A command at sample -3 (a plan from hold, announced): starved, the drive starts the path 3
    ticks later, as the controller does; with a budget that ends before the start, it stays at rest."""
    a = _path(n=20)
    for budget, moves in ((6, True), (2, False)):
        q = make(extrapolate_ticks=budget, hold_ticks=5)
        q.add_path(a)
        q.push(0, DriveCommand.make(a.position_counts[0], 0.0, True, m=M, path_id=a.path_id,
                                          path_sample=-3.0, path_rate=1.0))
        q.take()
        pos = np.array([q.take()[0].position_counts for _ in range(8)])
        np.testing.assert_array_equal(pos[:3], np.broadcast_to(a.position_counts[0], (3, M)))
        if moves:
            np.testing.assert_array_equal(pos[3:6], a.position_counts[1:4])
        else:
            np.testing.assert_array_equal(pos, np.broadcast_to(a.position_counts[0], (8, M)))


def test_without_a_next_path_or_while_the_controller_stops_the_branch_ends_at_the_paths_end():
    a = _path(n=20)
    b = _shifted(a, 8, [0, 0, 0])
    for next_id, rate in ((0, 1.0), (b.path_id, 0.9)):
        q = make(extrapolate_ticks=6, hold_ticks=5)
        q.add_path(a)
        q.add_path(b)
        q.push(0, DriveCommand.make(a.position_counts[17], a.velocity_ff_counts_per_s[17], True, m=M,
                                          path_id=a.path_id, path_sample=17.0, path_rate=rate,
                                          next_path_id=next_id))
        q.take()
        pos = np.array([q.take()[0].position_counts for _ in range(6)])
        # it stays at a's end (within the dynamic FE part of the path): nothing of b
        np.testing.assert_array_equal(pos[-3:], np.broadcast_to(pos[-1], (3, M)))
        assert np.all(np.abs(pos[-1] - a.position_counts[-1]) <= np.abs(a.position_counts[-1]
                                                                        - a.static_position_counts[-1]))


def test_a_path_that_never_arrived_stops_per_axis_and_says_so():
    path = _path()
    q = make(extrapolate_ticks=2, hold_ticks=3)
    q.push(0, _on_path(path, 0))          # names path 7, which the drive never got
    q.take()
    evs = [q.take()[1] for _ in range(4)]
    assert evs == [EXTRAPOLATED, EXTRAPOLATED, HELD, HELD]
    assert q.counters.axis_stops == 1 and q.counters.path_stops == 0


def test_a_set_point_beyond_the_axis_speed_is_refused_and_stops_along_the_path():
    from corhda_drive.setpoint_queue import STOPPING

    path = _path()
    q = make(extrapolate_ticks=5, hold_ticks=3, max_step_counts=2000.0, max_step_change_counts=1000.0,
             max_start_step_counts=1000.0)
    q.add_path(path)
    for k in range(5):
        q.push(k, _on_path(path, k))
        assert q.take()[1] == APPLIED
    forged = DriveCommand.make(path.position_counts[5] + np.array([40000, 0, 0]), 0.0, True, m=M)
    q.push(5, forged)
    c, ev = q.take()
    assert ev == STOPPING                      # no extrapolation: the stream is not trusted
    assert abs(int(c.position_counts[0]) - int(path.position_counts[5][0])) < 400
    assert q.counters.refused == 1 and "cable 1 steps 40" in q.fault and "speed" in q.fault
    # later commands are ignored until the controller acknowledges with enable = False
    q.push(6, _on_path(path, 6))
    assert q.take()[1] == STOPPING and q.counters.ignored_in_stop == 1


def test_a_first_command_far_from_the_held_set_point_is_refused_and_nothing_moves():
    q = make(max_step_counts=40000.0, max_step_change_counts=50000.0, max_start_step_counts=3000.0)
    q.push(0, cmd(0, enable=False))
    q.take()
    q.push(1, cmd(33000))                       # 16 mm of cable from where the drive is, at once
    c, ev = q.take()
    assert ev == QUICK_STOP and not np.any(c.enable) and int(c.position_counts[0]) == 0
    assert "starts 33000 counts from the drive" in q.fault
    q.push(2, cmd(0, enable=False))             # acknowledged: the latch and the fault clear
    assert q.take()[1] == APPLIED and not q.in_quick_stop and q.fault == ""
    q.push(3, cmd(1000))                        # a plausible first step from rest
    assert q.take()[1] == APPLIED


def test_plausibility_limits_follow_the_winch():
    from corhda_drive.setpoint_queue import plausibility_limits
    from corhda_kinematics.robot import load_robot

    r = load_robot("corhda")
    step, dstep, start = plausibility_limits(r.winch, 1e-3, r.tension.f_max_n, 5144.71, margin=1.0)
    cpr = r.winch.encoder_counts_per_rev / (2 * np.pi)
    assert step == pytest.approx(9000 / 60 * 2 * np.pi * 1e-3 * cpr)
    assert start == pytest.approx((9.1 + 350 * 0.02) / 195.3e-6 * 1e-6 * cpr)
    assert dstep == pytest.approx(start + 5144.71 * 9.1)


def test_the_acknowledgment_is_taken_only_once_the_drives_held_at_rest():
    from corhda_drive.setpoint_queue import ACK_AT_REST_TICKS

    q = make(extrapolate_ticks=0, hold_ticks=500)
    q.push(0, cmd(0, vel=1.0e5))                # moving, no drive path: the stop is per axis
    q.take()
    assert q.take()[1] == HELD and q.in_quick_stop
    q.push(2, cmd(0, enable=False))             # at once: the drums may still turn
    assert q.take()[1] == HELD and q.in_quick_stop
    for _ in range(3, ACK_AT_REST_TICKS + 1):
        q.take()
    q.push(ACK_AT_REST_TICKS + 1, cmd(0, enable=False))
    assert q.take()[1] == APPLIED and not q.in_quick_stop


def _fe_state(tick: int, fe) -> object:
    from corhda_drive.drive_io import DriveState

    fe = np.broadcast_to(np.asarray(fe, dtype=np.int64), (M,))
    return DriveState(tick=tick, position_counts=np.zeros(M, np.int64), following_error_counts=fe.copy(),
                            torque_nm=np.zeros(M), velocity_counts_per_s=np.zeros(M),
                            status_word=np.zeros(M, np.int64))


def test_an_axis_beyond_the_following_error_window_faults_and_stops_along_the_path():
    from corhda_drive.drive_io import STATUS_FAULT
    from corhda_drive.setpoint_queue import STOPPING

    path = _path()
    q = make(extrapolate_ticks=5, hold_ticks=3, fe_window_counts=1000.0, fe_window_ticks=4)
    q.add_path(path)
    for k in range(10):
        q.push(k, _on_path(path, k))
        c, ev = q.take()
        assert ev == APPLIED
        fe = [0, 5000, 0] if k >= 6 else [0, 900, 0]        # cable 2 stops following at tick 6
        st = q.with_status(_fe_state(k, fe), ev)
        if k < 9:
            assert q.fault == "" and not np.any(st.status_word & STATUS_FAULT), k
    # the 4th cycle in a row beyond the window (tick 9) faults cable 2 only, and names it
    assert "following error window on cable 2" in q.fault and "5000 counts" in q.fault
    assert list(st.status_word & STATUS_FAULT) == [0, STATUS_FAULT, 0]
    assert q.counters.fe_window_faults == 1
    # the next cycle brakes along the path (all axes), whatever the controller sends
    q.push(10, _on_path(path, 10))
    c, ev = q.take()
    assert ev == STOPPING and q.in_quick_stop and q.counters.ignored_in_stop == 1
    assert abs(int(c.position_counts[0]) - int(path.position_counts[10][0])) < 400   # on the path
    # acknowledged at rest (enable false), the fault and the bit clear
    for k in range(11, 80):
        q.push(k, cmd(0, enable=False))
        c, ev = q.take()
        st = q.with_status(_fe_state(k, 0), ev)
        if not q.in_quick_stop:
            break
    assert not q.in_quick_stop and q.fault == "" and not np.any(st.status_word & STATUS_FAULT)


def test_a_following_error_below_the_window_or_on_a_disabled_drive_never_faults():
    q = make(fe_window_counts=1000.0, fe_window_ticks=3)
    for k in range(10):
        q.push(k, cmd(0, enable=False))
        c, ev = q.take()
        q.with_status(_fe_state(k, 50000), ev)             # brakes closed: the FE means nothing
    for k in range(10, 20):
        q.push(k, cmd(0))
        c, ev = q.take()
        q.with_status(_fe_state(k, 999 if k % 2 else 1500), ev)   # never 3 cycles in a row beyond
    assert q.fault == "" and q.counters.fe_window_faults == 0


def test_the_following_error_window_is_above_what_force_control_commands():
    from corhda_drive.setpoint_queue import drive_limits, fe_window_counts
    from corhda_kinematics.robot import load_robot

    r = load_robot("corhda")
    w = fe_window_counts(r.winch, r.drive.fe_per_torque_counts_per_nm)
    fe_f_max = r.drive.fe_per_torque_counts_per_nm * r.tension.f_max_n * r.winch.drum_radius_m
    assert w > 2.0 * fe_f_max                          # HC-e's FE_set at f_max, static: far inside
    assert drive_limits(r, 1e-3)["fe_window_counts"] == w
    # docs/safety.md states both figures
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[3] / "docs" / "safety.md").read_text()
    assert f"{round(w / 1000)}k counts on CORHDA" in doc and f"at f_max at rest is {round(fe_f_max / 1000)}k" in doc
