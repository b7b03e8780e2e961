"""Plan executor: back-to-back playback, rejections, hold, controlled stop."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_control.executor import (
    ForcePlan,
    PlanError,
    PlanExecutor,
    TrajectoryPlan,
    fc_mask_from_pairs,
    prepare_plan,
)
from corhda_control.hce import ModelFeedforward

M = 8


def line_plan(pid, l_start, stroke, n, m=M):
    """Lengths moving by ``stroke`` along a 3-4-5 law in n samples of 1 ms (cable-space plan)."""
    t = np.linspace(0.0, 1.0, n)
    T = (n - 1) * 1e-3
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    sd = (30 * t**2 - 60 * t**3 + 30 * t**4) / T
    sdd = (60 * t - 180 * t**2 + 120 * t**3) / T**2
    d = np.linspace(-1.0, 1.0, m) * stroke
    lengths = l_start + s[:, None] * d
    poses = np.zeros((n, 6))
    poses[:, 0] = s
    return TrajectoryPlan.build(pid, poses, lengths, sd[:, None] * d, sdd[:, None] * d)


def force_plan(pid, n, value=40.0, feasible=True, mask_pair=0, m=M):
    fp = np.full((n, m), value)
    feas = np.full(n, feasible)
    return ForcePlan.build(pid, fp, feas, fc_mask_from_pairs(np.full(n, mask_pair), ((5, 6), (7, 8)), m))


@pytest.fixture
def ex(robot, params):
    e = PlanExecutor(ModelFeedforward(robot, params), 1e-3, 1e-3, 0.05, 0.05)
    e.set_hold(np.zeros(6), np.full(M, 1.0), np.full(M, 40.0), fc_mask_from_pairs([0], ((5, 6), (7, 8)), M)[0])
    return e


def test_back_to_back_playback(ex):
    p1 = line_plan("a", 1.0, 0.1, 50)
    p2 = line_plan("b", p1.lengths_m[-1], -0.05, 30)
    assert ex.submit_trajectory(p1) and ex.submit_trajectory(p2)
    assert ex.submit_force_plan(force_plan("b", 30, mask_pair=1))
    assert ex.submit_force_plan(force_plan("a", 50))
    out = [ex.tick() for _ in range(49 + 29 + 5)]
    lengths = np.array([r.lengths_m for r in out])
    expect = np.vstack([p1.lengths_m[1:], p2.lengths_m[1:], np.repeat(p2.lengths_m[-1:], 5, axis=0)])
    np.testing.assert_allclose(lengths, expect)
    assert [r.plan_id for r in out[:49]] == ["a"] * 49 and out[49].plan_id == "b" and out[-1].plan_id is None
    assert out[60].fc_mask[6] and not out[10].fc_mask[6]
    np.testing.assert_allclose(out[-1].rates_mps, 0.0)
    ev = [(e.plan_id, e.status) for e in ex.pop_events()]
    assert ev == [("a", "queued"), ("b", "queued"), ("a", "started"), ("a", "finished"), ("b", "started"),
                  ("b", "finished")]
    assert not ex.moving


def test_a_plan_queued_behind_another_is_on_its_path_from_the_others_last_sample(ex):
    """No tick between two plans back to back is off a plan: the tick of a's last sample is b's
    sample 0 on b's path, so a drive side extrapolating there carries on along b (the slow-day
    finding of issue [U1]: a hold tick there let the drives rest while b's commands moved on)."""
    p1 = line_plan("a", 1.0, 0.1, 50)
    p2 = line_plan("b", p1.lengths_m[-1], -0.05, 30)
    for tp, fp in ((p1, force_plan("a", 50)), (p2, force_plan("b", 30))):
        ex.submit_trajectory(tp)
        ex.submit_force_plan(fp)
    rows = []
    for _ in range(49 + 29):
        r = ex.tick()
        rows.append((r.plan_id, r.sample, ex.active_plan_id, ex.path_position()))
    assert rows[47] == ("a", 48, "a", (48.0, 1.0))
    assert rows[48] == ("a", 49, "b", (0.0, 1.0))            # a's last sample: b started, at its sample 0
    assert rows[49] == ("b", 1, "b", (1.0, 1.0))
    assert all(active is not None for _, _, active, _ in rows[:-1]) and rows[-1][2] is None   # b ends: hold
    ev = [(e.plan_id, e.status) for e in ex.pop_events()]
    assert ev[-3:] == [("a", "finished"), ("b", "started"), ("b", "finished")]


def test_a_plan_from_hold_is_announced_on_its_path_before_it_moves(robot, params):
    """From hold a plan starts ``start_notice_ticks`` after it is announced: the executor holds the
    pose at rest (sample 0) while its path position counts up to 0; a stop in the notice goes back
    to hold without braking (the EE never moved)."""
    e = PlanExecutor(ModelFeedforward(robot, params), 1e-3, 1e-3, 0.05, 0.05, start_notice_ticks=4)
    e.set_hold(np.zeros(6), np.full(M, 1.0), np.full(M, 40.0), fc_mask_from_pairs([0], ((5, 6), (7, 8)), M)[0])
    p1 = line_plan("a", 1.0, 0.1, 20)
    e.submit_trajectory(p1)
    e.submit_force_plan(force_plan("a", 20))
    rows = []
    for _ in range(6):
        r = e.tick()
        rows.append((r.plan_id, r.sample, r.moving, e.path_position()))
    # the notice is still the hold (its reference), labelled with the plan's path at samples -3 .. 0
    assert rows == [(None, 0, False, (-3.0, 1.0)), (None, 0, False, (-2.0, 1.0)), (None, 0, False, (-1.0, 1.0)),
                    (None, 0, False, (0.0, 1.0)), ("a", 1, True, (1.0, 1.0)), ("a", 2, True, (2.0, 1.0))]
    assert e.active_plan_id == "a"
    np.testing.assert_allclose(e.tick().lengths_m, p1.lengths_m[3])
    # a stop during the notice: back to hold at once
    e2 = PlanExecutor(ModelFeedforward(robot, params), 1e-3, 1e-3, 0.05, 0.05, start_notice_ticks=4)
    e2.set_hold(np.zeros(6), np.full(M, 1.0), np.full(M, 40.0), fc_mask_from_pairs([0], ((5, 6), (7, 8)), M)[0])
    e2.submit_trajectory(p1)
    e2.submit_force_plan(force_plan("a", 20))
    e2.tick()
    e2.stop("test")
    assert not e2.moving and e2.tick().plan_id is None
    assert [(x.plan_id, x.status) for x in e2.pop_events()][-1] == ("a", "stopped")


def test_the_next_plan_is_prepared_ahead_and_given_with_its_terms(ex):
    p1 = line_plan("a", 1.0, 0.1, 50)
    p2 = line_plan("b", p1.lengths_m[-1], -0.05, 30)
    assert ex.next_prepared() is None
    ex.submit_trajectory(p1)
    ex.submit_force_plan(force_plan("a", 50))
    ex.tick()                                               # a runs
    ex.submit_trajectory(p2)
    assert ex.next_prepared() is None                       # b's force plan missing
    ex.submit_force_plan(force_plan("b", 30))
    pid, fp, terms = ex.next_prepared()
    assert pid == "b" and terms.theta_counts.shape == (30, M) and fp.tensions_n.shape == (30, M)
    assert ex.next_prepared()[2] is terms                   # once: the executor starts b with these terms
    for _ in range(49):
        ex.tick()
    assert ex.active_plan_id == "b" and ex.active.terms is terms
    ex2 = PlanExecutor(ex.ff, 1e-3, 1e-3, 0.05, 0.05)       # realtime: only what the worker delivered
    ex2.external_prepare = True
    ex2.set_hold(np.zeros(6), np.full(M, 1.0), np.full(M, 40.0), fc_mask_from_pairs([0], ((5, 6), (7, 8)), M)[0])
    ex2.submit_trajectory(p1)
    ex2.submit_force_plan(force_plan("a", 50))
    assert ex2.next_prepared() is None


def test_rejects_infeasible_and_missing_force_plans(ex):
    p = line_plan("x", 1.0, 0.1, 20)
    ex.submit_trajectory(p)
    fp = force_plan("x", 20)
    bad = ForcePlan.build("x", fp.tensions_n, np.arange(20) % 7 != 3, fp.fc_mask, reason="cable 5 below f_min")
    assert not ex.submit_force_plan(bad)
    (e1, e2) = ex.pop_events()
    assert e2.status == "rejected" and "[3, 10, 17]" in e2.reason and "cable 5 below f_min" in e2.reason
    for _ in range(5):
        assert ex.tick().plan_id is None          # never started
    ex.submit_trajectory(line_plan("y", 1.0, 0.1, 20))
    for _ in range(60):
        r = ex.tick()
        assert r.plan_id is None                   # holding while waiting
    ev = ex.pop_events()
    assert ev[-1].status == "rejected" and "force plan missing" in ev[-1].reason
    assert not ex.queue


def test_rejects_plan_not_starting_at_hold(ex):
    ex.submit_trajectory(line_plan("far", 1.01, 0.1, 20))
    ex.submit_force_plan(force_plan("far", 20))
    ex.tick()
    ev = ex.pop_events()[-1]
    assert ev.status == "rejected" and "away from the held pose" in ev.reason


def test_rejects_mismatched_shapes_and_duplicates(ex):
    ex.submit_trajectory(line_plan("s", 1.0, 0.1, 20))
    assert not ex.submit_force_plan(force_plan("s", 21))
    assert "shape" in ex.pop_events()[-1].reason
    ex.submit_trajectory(line_plan("d", 1.0, 0.1, 20))
    assert not ex.submit_trajectory(line_plan("d", 1.0, 0.1, 20))
    assert ex.pop_events()[-1].reason == "duplicate plan id"
    with pytest.raises(PlanError, match="poses"):
        TrajectoryPlan.build("z", np.zeros((3, 5)), np.ones((3, 8)), np.ones((3, 8)), np.ones((3, 8)))
    with pytest.raises(PlanError, match="rates_mps: contains non-finite"):
        TrajectoryPlan.build("z", np.zeros((3, 6)), np.ones((3, 8)), np.full((3, 8), np.inf), np.ones((3, 8)))


def test_hold_uses_hold_fd_when_given(robot, params):
    calls = []

    def hold_fd(pose):
        calls.append(pose.copy())
        return np.full(M, 33.0)

    e = PlanExecutor(ModelFeedforward(robot, params), 1e-3, 1e-3, 0.05, 0.05, hold_fd=hold_fd)
    e.set_hold(np.zeros(6), np.full(M, 1.0), np.full(M, 40.0), np.zeros(M, dtype=bool))
    e.submit_trajectory(line_plan("h", 1.0, 0.1, 20))
    e.submit_force_plan(force_plan("h", 20, value=50.0))
    for _ in range(25):
        r = e.tick()
    np.testing.assert_allclose(r.tensions_n, 33.0)
    assert len(calls) == 1 and calls[0][0] == pytest.approx(1.0)


def test_controlled_stop_decelerates_along_the_path(ex):
    p = line_plan("s", 1.0, 0.3, 400)
    ex.submit_trajectory(p)
    ex.submit_force_plan(force_plan("s", 400))
    ex.submit_trajectory(line_plan("q", p.lengths_m[-1], 0.1, 100))
    for _ in range(150):
        ex.tick()
    v0 = ex.current.rates_mps.copy()
    ex.stop("test stop")
    refs = [ex.tick() for _ in range(80)]
    rates = np.array([r.rates_mps for r in refs])
    lengths = np.array([r.lengths_m for r in refs])
    speed = np.abs(rates[:, 0])
    assert speed[0] < abs(v0[0]) * 1.01 and np.all(np.diff(speed[:45]) < 1e-9)   # monotone slow-down
    np.testing.assert_allclose(rates[-1], 0.0)
    assert np.abs(np.diff(lengths[:, 0])).max() <= abs(v0[0]) * 1e-3 * 1.05       # no position jump
    # the stopped pose lies on the path: it matches the plan lengths at some fractional sample
    k = np.interp(lengths[-1, 7], p.lengths_m[:, 7], np.arange(400))   # cable 8 pays out monotonically
    np.testing.assert_allclose(lengths[-1], np.array([np.interp(k, np.arange(400), p.lengths_m[:, i])
                                                      for i in range(M)]), atol=1e-9)
    ev = ex.pop_events()
    assert ("q", "aborted") in [(e.plan_id, e.status) for e in ev]
    assert ev[-1].status == "stopped" and ev[-1].reason == "test stop"
    assert not ex.moving


def test_fc_mask_from_pairs():
    m = fc_mask_from_pairs([0, 1, -1], ((5, 6), (7, 8)), 8)
    assert m[0].tolist() == [False] * 4 + [True, True, False, False]
    assert m[1].tolist() == [False] * 6 + [True, True]
    assert not m[2].any()
    with pytest.raises(PlanError, match="pair_index"):
        fc_mask_from_pairs([2], ((5, 6), (7, 8)), 8)


def test_events_and_orphan_force_plans_stay_bounded(robot, params):
    """Issue 12: nothing the executor keeps grows with a flood of plans or events."""
    e = PlanExecutor(ModelFeedforward(robot, params), 1e-3, 1e-3, 0.05, 0.05, max_queue=4, max_events=50)
    e.set_hold(np.zeros(6), np.full(M, 1.0), np.full(M, 40.0), fc_mask_from_pairs([0], ((5, 6), (7, 8)), M)[0])
    n_submitted = 0
    for k in range(300):                                   # queue fills at 4, the rest is refused
        e.submit_trajectory(line_plan(f"p{k}", 1.0, 0.1, 20))
        e.submit_force_plan(force_plan(f"p{k}", 20))       # the refused plans' force halves arrive too
        n_submitted += 1
    assert len(e.queue) == 4 and len(e.trajectories) == 4
    assert len(e.force_plans) <= 4 + 4                     # the queued plans' + at most max_queue orphans
    assert all(f"p{k}" in e.force_plans for k in range(4))   # the queued plans keep theirs
    assert len(e.events) == 50 and e.dropped_events == n_submitted - 50
    ev = e.pop_events()
    assert ev[-1].plan_id == "p299" and ev[-1].status == "rejected" and "queue full" in ev[-1].reason
    assert e.pop_events() == [] and len(e.events) == 0
    # the queued plans still run with their force plans
    out = [e.tick() for _ in range(5)]
    assert out[-1].plan_id == "p0"


def test_external_prepare_waits_for_the_prepared_plan_and_never_computes_it_in_a_tick(ex):
    """Realtime: the loop never prepares a plan itself; the plan starts once prepare() beside the
    loop delivered, is rejected when that never happens, and a failed preparation says why."""
    ex.external_prepare = True
    p = line_plan("a", 1.0, 0.1, 20)
    ex.submit_trajectory(p)
    ex.submit_force_plan(force_plan("a", 20))
    prepared = ex.prepare(p, force_plan("a", 20))          # what the worker thread computes
    ex.prepare = None                                      # a tick calling it would raise TypeError
    for _ in range(10):
        assert ex.tick().plan_id is None                   # holding: not prepared yet
    ex.prepared["a"] = prepared
    assert ex.tick().plan_id == "a"
    assert [e.status for e in ex.pop_events()] == ["queued", "started"]

    for _ in range(20):
        ex.tick()
    ex.submit_trajectory(line_plan("late", p.lengths_m[-1], 0.1, 20))
    ex.submit_force_plan(force_plan("late", 20))
    for _ in range(60):                                    # force_plan_timeout 0.05 s
        assert ex.tick().plan_id is None
    ev = ex.pop_events()
    assert ev[-1].status == "rejected" and "not prepared after 0.050 s" in ev[-1].reason and not ex.queue

    ex.submit_trajectory(line_plan("bad", p.lengths_m[-1], 0.1, 20))
    ex.prepare_failed("bad", "ValueError: no pretension")
    ev = ex.pop_events()
    assert ev[-1].status == "rejected" and ev[-1].reason == "plan preparation failed: ValueError: no pretension"
    assert not ex.queue


def _ramp_force(pid, n, start, end):
    f = np.linspace(start, end, n)[:, None] * np.ones(M)
    return ForcePlan.build(pid, f, np.full(n, True), fc_mask_from_pairs(np.zeros(n, int), ((5, 6), (7, 8)), M))


@pytest.mark.parametrize("n1", [50, 300])       # 300 > LEAD_ROWS: the lead is recomputed from the tail
def test_a_plan_queued_back_to_back_starts_from_the_stretch_the_previous_one_commands(ex, n1):
    ff = ex.ff
    assert ff.params.stretch_smoothing_s > 0.0 and ff.params.elastic_correction
    p1, f1 = line_plan("a", 1.0, 0.1, n1), _ramp_force("a", n1, 40.0, 120.0)    # ends stretched more
    p2, f2 = line_plan("b", p1.lengths_m[-1], -0.05, 30), _ramp_force("b", 30, 40.0, 60.0)
    _, t1 = prepare_plan(ff, 1e-3, p1, f1)
    _, alone = prepare_plan(ff, 1e-3, p2, f2)
    fp2, joined = prepare_plan(ff, 1e-3, p2, f2, lead=(p1, f1))
    # the join sample is both plans' (b starts on a's last tick): one commanded angle there
    np.testing.assert_allclose(joined.theta_counts[0], t1.theta_counts[-1], rtol=0, atol=1e-6)
    assert np.max(np.abs(alone.theta_counts[0] - t1.theta_counts[-1])) > 1.0     # from rest: a step
    np.testing.assert_allclose(joined.theta_counts[-1], alone.theta_counts[-1], atol=1e-3)   # faded out
    np.testing.assert_array_equal(fp2.tensions_n, prepare_plan(ff, 1e-3, p2, f2)[0].tensions_n)
    # the executor prepares b ahead behind the running a with a as its lead, and plays it so
    assert ex.submit_trajectory(p1) and ex.submit_force_plan(f1)
    ex.tick()
    assert ex.submit_trajectory(p2) and ex.submit_force_plan(f2)
    assert ex.lead_for("b")[0] is p1
    _, _, terms = ex.next_prepared()
    np.testing.assert_allclose(terms.theta_counts, joined.theta_counts)
    out = [ex.tick() for _ in range(n1 + 2)]
    th = np.array([r.theta_counts for r in out])
    assert out[n1 - 2].plan_id == "b"
    assert np.max(np.abs(np.diff(th[n1 - 6:n1 + 2], axis=0))) < 2.0 * np.max(np.abs(np.diff(th[:n1 - 6], axis=0)))


def test_a_plan_from_hold_is_prepared_without_a_lead(ex):
    p1, f1 = line_plan("a", 1.0, 0.1, 50), _ramp_force("a", 50, 40.0, 120.0)
    p2, f2 = line_plan("b", p1.lengths_m[-1], -0.05, 30), _ramp_force("b", 30, 40.0, 60.0)
    assert ex.submit_trajectory(p1) and ex.submit_force_plan(f1)
    assert ex.lead_for("a") is None                             # nothing runs: from hold
    _, _, terms = ex.next_prepared()
    np.testing.assert_array_equal(terms.theta_counts, prepare_plan(ex.ff, 1e-3, p1, f1)[1].theta_counts)
    assert ex.submit_trajectory(p2) and ex.submit_force_plan(f2)
    assert ex.lead_for("b")[0] is p1                            # queued behind a
    while ex.active_plan_id != "b":
        ex.tick()
    ex.stop("test")                                             # b stopped: a plan queued now is from hold
    while ex.active_plan_id is not None:
        ex.tick()
    p3 = line_plan("c", ex.current.lengths_m, 0.02, 20)
    assert ex.submit_trajectory(p3) and ex.submit_force_plan(force_plan("c", 20))
    assert ex.lead_for("c") is None
    np.testing.assert_array_equal(ex.next_prepared()[2].theta_counts,
                                  prepare_plan(ex.ff, 1e-3, p3, force_plan("c", 20))[1].theta_counts)
