"""PlanAuthority: only complete plans ACCEPTED in this graph's trajectory session move the robot."""

from __future__ import annotations

from corhda_control.plan_authority import PlanAuthority


def _pa(**kw) -> PlanAuthority:
    return PlanAuthority(session_of=lambda pid: pid // 100, **kw)     # plan 701: session 7


def test_a_complete_accepted_plan_of_this_session_is_handed_out_once():
    pa = _pa()
    assert pa.accept(701, now=0.0) == "ask"                        # session not confirmed yet
    assert pa.on_session(7) == (True, [])
    pa.add_half("trajectory", 701, "T")
    assert pa.take(701) is None                                    # the force plan is missing
    pa.add_half("force plan", 701, "F")
    assert pa.ready() == [701]
    assert pa.take(701) == ("T", "F") and pa.take(701) is None


def test_halves_without_acceptance_never_move_the_robot():
    pa = _pa()
    pa.on_session(7)
    pa.add_half("trajectory", 702, "T")
    pa.add_half("force plan", 702, "F")
    assert pa.ready() == [] and pa.take(702) is None
    pa.reject(702)
    assert pa.accept(702, 0.0) == "ok" and pa.take(702) is None     # a rejected plan's halves are gone


def test_a_foreign_or_replayed_session_is_refused_and_a_restart_makes_the_old_one_foreign():
    pa = _pa()
    pa.on_session(7)
    assert pa.accept(901, 0.0) == "ask"
    changed, refused = pa.on_session(7)
    assert not changed and refused == [(901, 9)] and pa.refused == 1
    assert pa.accept(902, 1.0) == "refused"                         # 9 is foreign from now on
    changed, refused = pa.on_session(8)                              # the trajectory node restarted
    assert changed and 7 in pa.foreign_sessions
    assert pa.accept(703, 2.0) == "refused"


def test_expire_refuses_unconfirmed_plans_and_names_the_missing_half_once():
    pa = _pa(authority_timeout_s=5.0, incomplete_after_s=1.0)
    pa.on_session(7)
    pa.accept(704, 0.0)
    pa.add_half("trajectory", 704, "T")
    out = pa.expire(1.5)
    assert out.incomplete == [(704, 1.5, ["force plan"])] and not out.refused
    assert pa.expire(2.0).incomplete == []                           # reported once
    pa.accept(305, 0.0)                                              # session 3 never confirmed
    assert pa.expire(2.0).ask_session
    out = pa.expire(6.0)
    assert out.refused == [(305, 3)]


def test_waiting_halves_are_bounded():
    pa = _pa(max_waiting=4)
    for k in range(10):
        pa.add_half("trajectory", 700 + k, k)
    pa.on_session(7)
    for k in range(10):
        pa.accept(700 + k, 0.0)
        pa.add_half("force plan", 700 + k, k)
    assert sorted(pa.ready()) == [706, 707, 708, 709]                # the oldest went first
