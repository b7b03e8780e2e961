"""The drive side's stop along the path in the one closed-loop harness (the stop suite's cases), the
way back after it, and docs/safety.md's generated table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from corhda_control.safety import State
from corhda_drive import setpoint_queue as sq
from corhda_eval import stop_suite as ss
from corhda_eval.closed_loop import DRIVE_EVENTS, LockstepLoop, LoopSpec, Trajectory
from corhda_eval.validation import benchmark_trajectories
from corhda_kinematics.robot import load_robot

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def cycle() -> Trajectory:
    trajs, _ = benchmark_trajectories(load_robot("corhda"), 1.0, 1)
    return trajs[0]


def _cut_at_peak_speed(cycle: Trajectory, profile: str = "thesis_like", **spec) -> tuple[LockstepLoop, int]:
    loop = LockstepLoop(LoopSpec(kind="hce", ee="ee1", profile=profile, truth_every_ticks=1, **spec),
                        start_pose=cycle.poses[0])
    loop.tension_up()
    loop.submit(cycle, "cut")
    loop.step(loop.core.executor.start_notice_ticks + ss.cut_sample("peak_speed", cycle, None))
    row = loop._row
    loop.link_up = False
    loop.step(400)
    return loop, row


def test_the_link_lost_at_peak_speed_stops_the_ee_on_its_path_with_every_cable_taut(cycle):
    loop, row = _cut_at_peak_speed(cycle)
    rec = loop.record()
    events = rec.drive_event[row:]
    assert DRIVE_EVENTS.index(sq.STOPPING) in events                  # braked along the drive path
    assert loop.queue.counters.path_stops == 1 and loop.queue.counters.axis_stops == 0
    f = rec.f_true[row:]
    assert f.min() >= loop.robot.tension.f_min_n, f.min(axis=0)
    assert f.max() <= loop.robot.tension.f_max_n
    pose = np.asarray(rec.pose_true)
    assert np.linalg.norm(pose[-1, :3] - pose[-2, :3]) / loop.period < 1e-3          # at rest
    assert ss.polyline_distance(cycle.poses[:, :3], pose[-1, :3]) < ss.PATH_BOUND_M


def test_without_drive_paths_the_same_cut_drops_the_cables(cycle, monkeypatch):
    """The baseline the stop replaces: the per-axis quick stop at 8.6 m/s slackens cables."""
    monkeypatch.setattr("corhda_control.core.ControllerCore.pop_drive_paths", lambda self: [])
    loop, row = _cut_at_peak_speed(cycle)
    assert loop.queue.counters.axis_stops == 1
    assert loop.record().f_true[row:].min() < 1.0


def test_after_the_drive_sides_stop_enable_rehomes_where_it_stopped_and_the_next_pick_runs(cycle):
    loop, _ = _cut_at_peak_speed(cycle)
    core = loop.core
    assert core.state is State.FAULT and core.drive_stopped
    loop.link_up = True
    loop.step(50)                       # the acknowledgment (disabled drives) reaches the drive at rest
    assert not loop.queue.in_quick_stop
    held_before = core.executor.hold.pose.copy()
    loop.tension_up()
    assert core.state is State.ACTIVE and not core.drive_stopped
    # the hold moved to where the drives stopped, not where the controller's own stop ended
    moved = np.linalg.norm(core.executor.hold.pose[:3] - held_before[:3])
    truth = np.asarray(loop.record().pose_true)[-1, :3]
    assert np.linalg.norm(core.executor.hold.pose[:3] - truth) < 3e-3, (moved, core.executor.hold.pose, truth)
    row = loop._row
    back = Trajectory.waypoints([core.executor.hold.pose, cycle.poses[0]], [0.8])
    assert loop.run_trajectory(back, "back")[1] == "finished"
    assert loop.run_trajectory(cycle, "next")[1] == "finished"
    assert loop.record().f_true[row:].min() >= loop.robot.tension.f_min_n


def test_enable_says_why_while_the_drive_sides_stop_is_still_latched(cycle):
    from corhda_control.safety import ControllerStateError

    loop, _ = _cut_at_peak_speed(cycle)
    with pytest.raises(ControllerStateError, match="still latched"):
        loop.core.enable()
    assert loop.core.state is State.FAULT


def test_a_suite_case_measures_the_cut_on_a_population_plant():
    plant = ss.select_plants(1, 0)[0]
    row = ss.run_case({"plant": plant, "moment": "max_speed", "mode": "lockstep"})    # commissioned here
    assert row["kind"] == "hce_commissioned"
    assert row["status"] == "ok" and row["path_stops"] == 1 and row["axis_stops"] == 0
    assert row["path_dev_mm"] < 10.0 and row["rest_speed_mps"] < 1e-3
    assert row["drives_at_rest"] and row["drum_speed_mps"] < ss.DRUM_REST_SPEED_MPS
    assert np.isfinite(row["min_true_n"]) and row["min_true_n"] > 0.0


def test_at_rest_is_judged_on_the_drive_side():
    """A drive holding one set-point whose drum the disturbance wrench moves elastically (1 mm/s mean,
    a 15 mm/s vibration on top: first_command realtime, measured) is at rest; a set-point that still
    moves, a velocity feed-forward or a drum running away is not."""
    n, m, dt, r = 200, 8, 1e-3, 0.02
    t = np.arange(n) * dt
    cmd, vff = np.full((n, m), 1234.0), np.zeros((n, m))
    # drum surface 1 mm/s drift + 15 mm/s peak vibration at 30 Hz, as motor speed [rad/s]
    omega = np.tile(((1e-3 + 15e-3 * np.cos(2 * np.pi * 30 * t)) / r)[:, None], (1, m))
    ok, drum = ss.drives_at_rest(cmd, vff, omega, r, dt)
    assert ok and drum == pytest.approx(1e-3, rel=0.3)
    moving = cmd + np.arange(n)[:, None]
    assert not ss.drives_at_rest(moving, vff, omega, r, dt)[0]
    fed = vff.copy()
    fed[-1, 3] = 5.0
    assert not ss.drives_at_rest(cmd, fed, omega, r, dt)[0]
    runaway = omega.copy()
    runaway[:, 2] += 2.0 * t / r          # a free drum accelerating at 2 m/s^2 at its surface
    ok, drum = ss.drives_at_rest(cmd, vff, runaway, r, dt)
    assert not ok and drum > ss.DRUM_REST_SPEED_MPS


def test_the_suite_runs_a_known_kind_and_a_bad_one_is_a_one_line_error(capsys):
    import argparse

    ap = argparse.ArgumentParser(prog="corhda")
    ss.register(ap.add_subparsers())
    args = ap.parse_args(["stop-suite", "--plants", "1", "--kind", "hce_nominal", "--workers", "0"])
    assert args.handler(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "kind 'hce_nominal' is not one of hce_commissioned, hce" in err, err
    assert ap.parse_args(["stop-suite"]).kind == ss.DEFAULT_KIND == "hce_commissioned"
    with pytest.raises(ss.StopSuiteError, match="kind"):
        ss.run_case({"plant": ss.select_plants(1, 0)[0], "moment": "max_speed", "mode": "lockstep", "kind": "ikc"})


def test_polyline_distance_and_the_generated_section(tmp_path):
    pts = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0]])
    assert ss.polyline_distance(pts, np.array([0.5, 0.2, 0.0])) == pytest.approx(0.2)
    assert ss.polyline_distance(pts, np.array([2.0, 0.5, 0.0])) == pytest.approx(1.0)
    doc = tmp_path / "d.md"
    doc.write_text(f"head\n{ss.BEGIN}\nold\n{ss.END}\ntail\n")
    ss.write_section(doc, f"{ss.BEGIN}\nnew\n{ss.END}")
    assert doc.read_text() == f"head\n{ss.BEGIN}\nnew\n{ss.END}\ntail\n"
    with pytest.raises(ss.StopSuiteError, match="markers"):
        ss.write_section(tmp_path / "d.md" if False else _no_markers(tmp_path), "x")


def _no_markers(tmp_path: Path) -> Path:
    p = tmp_path / "plain.md"
    p.write_text("nothing generated here\n")
    return p


def test_docs_safety_holds_the_generated_stop_table():
    """docs/safety.md's table is the stop suite's output (corhda stop-suite --write), not typed."""
    text = (ROOT / "docs" / "safety.md").read_text()
    section = text.split(ss.BEGIN, 1)[1].split(ss.END, 1)[0]
    assert "Generated by `corhda stop-suite --plants 20" in section
    assert "controller kind `hce_commissioned`" in section         # the controller as deployed
    for moment in ss.MOMENTS:
        for mode in ss.MODES:
            assert f"| {moment} | {mode} |" in section


def test_enable_refuses_to_rehome_from_positions_that_describe_no_pose(cycle):
    import dataclasses

    from corhda_control.safety import ControllerStateError

    loop, _ = _cut_at_peak_speed(cycle)
    loop.link_up = True
    loop.step(100)
    st = loop.core.last_state
    pos = np.asarray(st.position_counts, dtype=np.int64).copy()
    for error_m, why in ((0.02, "cannot hold at the measured pose"), (0.10, "cannot locate the EE")):
        bad = pos.copy()
        bad[2] += int(error_m * loop.robot.winch.counts_per_m)      # cable 3 reads this much longer
        loop.core.last_state = dataclasses.replace(st, position_counts=bad)
        with pytest.raises(ControllerStateError, match=why):
            loop.core.enable()
        assert loop.core.state is State.FAULT


def test_disable_after_the_drive_sides_stop_keeps_the_drives_off(cycle):
    """A lifecycle deactivate (the demo's end) after the drive side stopped on its own: the drives
    are acknowledged disabled already; the controller must not enable them again to stop."""
    loop, _ = _cut_at_peak_speed(cycle)
    loop.link_up = True
    loop.step(60)
    assert not loop.queue.in_quick_stop and loop.core.state is State.FAULT
    loop.core.disable()
    loop.step(300)
    assert loop.core.state is State.DISABLED and loop.queue.counters.refused == 0, loop.queue.fault
    assert loop.core.drive_stopped              # the next enable still re-homes where the drives stopped


def test_the_drive_path_carries_the_configured_stop(cycle):
    """stop_time_s and correction_fade_ticks are controller parameters (YAML, ROS) that each DrivePath
    carries to the drive side."""
    loop = LockstepLoop(LoopSpec(kind="hce", ee="ee1", controller_overrides={"stop_time_s": 0.08,
                                                                            "correction_fade_ticks": 4}),
                        start_pose=cycle.poses[0])
    loop.tension_up()
    loop.submit(cycle, "p")
    loop.step(5)
    path = next(iter(loop.queue._paths.values()))
    assert (path.stop_time_s, path.correction_fade_ticks) == (0.08, 4)


def test_the_benchmark_cycle_stays_inside_half_the_following_error_window(cycle):
    """HC-e never trips the drive side's FE window: the 100 picks/min cycle at 8.6 m/s (thesis_like)
    keeps every cable's |FE| below half of it, and the window never faulted (docs/safety.md)."""
    loop = LockstepLoop(LoopSpec(kind="hce", ee="ee1", truth_every_ticks=100), start_pose=cycle.poses[0])
    loop.tension_up()
    assert loop.run_trajectory(cycle, "cycle")[1] == "finished"
    window = loop.queue.fe_window_counts
    assert np.abs(loop.record().fe_act).max() < 0.5 * window
    assert loop.queue.counters.fe_window_faults == 0


def test_a_starved_plan_seam_carries_on_along_the_next_plan_and_every_cable_stays_taut(cycle):
    """The slow-day finding of issue [U1] (realtime demo under `corhda_tools.slow_day`: 1.6 N true on
    cable 7 after 9 starved ticks at the start of a pick): the set-point stream misses 9 ticks at the
    seam of two plans back to back and then resumes. Before the fix the drives rested at the first
    plan's end (its seam command was off any path) while the controller's commands moved on, and
    met them again as a step of the second plan's first samples: cable 7 went to 0 N here."""
    loop = LockstepLoop(LoopSpec(kind="hce", ee="ee1", profile="thesis_like", slack_stop=False, truth_every_ticks=1),
                        start_pose=cycle.poses[0])
    loop.tension_up()
    loop.submit(cycle, "a")
    loop.submit(cycle, "b")
    n = cycle.num_samples
    loop.step(loop.core.executor.start_notice_ticks + n // 2)
    # the next plan's drive path went out ahead, and a's commands name it as their successor
    cmd = loop.core.last_command
    assert cmd.path_id and cmd.next_path_id and cmd.next_path_id in loop.queue._paths
    next_id = cmd.next_path_id
    loop.step(n - 1 - n // 2)
    row = loop._row
    loop.link_up = False
    loop.step(9)
    loop.link_up = True
    loop.step(20)
    assert loop.core.last_command.path_id == next_id          # b bound to the path issued ahead
    loop.step(n + 30)
    rec = loop.record()
    events = [DRIVE_EVENTS[e] for e in rec.drive_event[row:row + 12]]
    assert sq.EXTRAPOLATED in events and sq.STOPPING not in events
    f = rec.f_true[row:]
    f_min, f_max = loop.robot.tension.f_min_n, loop.robot.tension.f_max_n
    assert f.min() >= f_min and f.max() <= f_max, (f.min(), f.max())
    assert [loop._status_by_plan[p][0] for p in ("a", "b")] == ["finished", "finished"]
    assert not loop.core.faults


def test_the_seam_command_is_labelled_on_the_finishing_plans_path(cycle):
    """At the seam of plans back to back the command of the first plan's last sample names that
    plan's path at its last sample and the next path (not the next plan's sample 0): the two plans'
    dynamic set-points differ there (the end's and the start's planned acceleration in FE_set), and a
    drive side starved from the seam took that difference for feedback and carried it into the next
    plan (the stop suite's plan_seam, plant 14: cable 7 at 17.4 N where uncut it stays at 27.1 N)."""
    loop = LockstepLoop(LoopSpec(kind="hce", ee="ee1", profile="thesis_like", slack_stop=False, truth_every_ticks=100),
                        start_pose=cycle.poses[0])
    loop.tension_up()
    loop.submit(cycle, "a")
    loop.submit(cycle, "b")
    n, seen, paths = cycle.num_samples, [], {}
    for _ in range(loop.core.executor.start_notice_ticks + n + 5):
        loop.step(1)
        paths.update(loop.queue._paths)
        c = loop.core.last_command
        seen.append((c, loop.core.executor.current.fc_mask.copy()))
    a_id = seen[0][0].path_id
    b_id = next(c.path_id for c, _ in seen if c.path_id != a_id)
    seam, fc = [x for x in seen if x[0].path_id == a_id][-1]
    assert seam.path_sample == n - 1 and seam.next_path_id == b_id      # a's last sample, naming b
    assert [c.path_sample for c, _ in seen if c.path_id == b_id][0] == 1.0    # b from its sample 1 on
    # what a starved drive side takes for feedback there: nothing on the length-controlled cables
    delta = seam.position_counts - paths[a_id].setpoint(n - 1, 1.0)
    assert np.all(np.abs(delta[~fc]) <= 1.0), delta
    assert np.abs(seam.position_counts - paths[b_id].setpoint(0.0, 1.0))[~fc].max() > 100.0   # b's sample 0 differs


def test_a_plan_from_hold_whose_first_commands_are_lost_starts_on_the_drive_side_too(cycle):
    """The from-hold twin of the seam case: the stream misses the first 9 commands of a plan that
    starts from hold. Announced on its path start_notice_ticks ahead, the plan is started by the
    drive side on the same tick as by the controller; before that (plans started at once) the drives
    rested while the commands moved on, and cable 7 went to 0 N here."""
    loop = LockstepLoop(LoopSpec(kind="hce", ee="ee1", profile="thesis_like", slack_stop=False, truth_every_ticks=1),
                        start_pose=cycle.poses[0])
    assert loop.core.executor.start_notice_ticks > sq.DEFAULT_EXTRAPOLATE_TICKS
    loop.tension_up()
    loop.step(50)
    loop.submit(cycle, "a")
    notice = loop.core.executor.start_notice_ticks
    loop.step(notice)                       # the announcement went out; the plan moves from the next tick
    row = loop._row
    loop.link_up = False
    loop.step(9)
    loop.link_up = True
    loop.step(cycle.num_samples)
    rec = loop.record()
    f = rec.f_true[row:]
    assert sq.EXTRAPOLATED in [DRIVE_EVENTS[e] for e in rec.drive_event[row:row + 12]]
    assert f.min() >= loop.robot.tension.f_min_n and f.max() <= loop.robot.tension.f_max_n, (f.min(), f.max())
    assert loop._status_by_plan["a"][0] == "finished" and not loop.core.faults
