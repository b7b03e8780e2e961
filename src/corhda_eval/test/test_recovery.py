"""Every fault has a way back, in the one closed-loop harness (the node's DriveLink and core, hw_sim's
drive-side queue and plant): fault -> its cause cleared -> enable -> TENSIONING -> HOLD -> the next
motion completes with every cable taut. The DDS graph runs the same sequences for the drive fault,
dropped states, a restarted drive side and a lifecycle re-activation (tests/test_fault_injection_ros.py)."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_control.safety import ControllerStateError, State
from corhda_eval.closed_loop import LockstepLoop, LoopSpec, Trajectory
from corhda_kinematics.motion_laws import Polynomial345

pytestmark = pytest.mark.slow      # each test runs a fault and its way back in the harness: ~2-4 s

A = np.array([0.50, 1.15, 0.90, 0.0, 0.0, 0.0])
B = np.array([0.70, 1.20, 0.85, 0.0, 0.0, 0.0])


def _loop() -> LockstepLoop:
    loop = LockstepLoop(LoopSpec(kind="hce", ee="ee2", profile="thesis_like", truth_every_ticks=1), start_pose=A)
    loop.tension_up(settle_s=0.1)
    return loop


def _until_fault(loop: LockstepLoop, max_ticks: int = 3000) -> list[str]:
    for _ in range(max_ticks // 10):
        loop.step(10)
        if loop.core.state is State.FAULT:
            break
    assert loop.core.state is State.FAULT, "no fault"
    loop.step(600)                       # the controlled stop is over, the robot holds
    return list(loop.core.faults)


def _way_back(loop: LockstepLoop) -> np.ndarray:
    """enable -> TENSIONING -> HOLD, then a motion away from where it stopped and back: every cable taut.
    Returns the pose the controller held once tensioned."""
    loop.tension_up()
    assert loop.core.state is State.ACTIVE, loop.core.faults
    row = loop._row - 1                  # from HOLD on (a replaced cable is slack until tensioned)
    here = loop.core.executor.hold.pose.copy()
    there = B if np.linalg.norm(here[:3] - B[:3]) > 0.05 else A
    pid, status, _ = loop.run_trajectory(Trajectory.waypoints([here, there, here], [1.0, 1.0], law=Polynomial345()),
                                         "next", extra_s=0.3)
    assert status == "finished", (status, loop.core.faults)
    rec = loop.record()
    assert rec.f_true[row:].min() >= loop.robot.tension.f_min_n, rec.f_true[row:].min(axis=0)
    assert rec.f_true[row:].max() <= loop.robot.tension.f_max_n
    return here


def test_a_stuck_encoder_faults_and_after_its_repair_enable_brings_the_robot_back():
    loop = _loop()
    loop.submit(Trajectory.waypoints([A, B], 1.5, law=Polynomial345()), "moving")
    loop.step(400)
    loop.plant.inject_fault("stuck_encoder", cable=3)
    faults = _until_fault(loop)
    assert any("stuck encoder on cable 3" in f for f in faults), faults
    loop.plant.inject_fault("stuck_encoder", cable=3, active=False)
    _way_back(loop)


def test_a_drive_fault_faults_and_after_its_reset_enable_brings_the_robot_back():
    loop = _loop()
    loop.plant.inject_fault("drive_fault", cable=2)
    faults = _until_fault(loop)
    assert any("drive fault on cable(s) 2" in f for f in faults), faults
    loop.plant.inject_fault("drive_fault", cable=2, active=False)
    loop.step(100)
    _way_back(loop)


def test_a_liveness_fault_stops_and_states_that_resume_do_not_carry_on():
    loop = _loop()
    now = float(loop.link.last_tick) * loop.period
    limit = 0.05
    assert loop.link.check_liveness(now + 0.1, limit) is None          # one late check alone is not enough
    reason = loop.link.check_liveness(now + 0.11, limit)
    assert reason and reason.startswith("liveness: no drive state"), reason
    assert loop.core.state is State.FAULT
    loop.step(600)
    assert "drive states resumed after a liveness fault" in loop.core.faults, loop.core.faults
    assert loop.core.state is State.FAULT                              # resumed states never carry on
    _way_back(loop)


def test_after_a_cable_break_the_replaced_cable_is_re_referenced_then_enable_tensions_it():
    loop = _loop()
    loop.plant.inject_fault("cable_break", cable=5)
    faults = _until_fault(loop)
    assert any("cable 5 slack or broken" in f for f in faults), faults
    loop.plant.inject_fault("cable_break", cable=5, active=False)    # replaced: straight, at 0 N
    with pytest.raises(ControllerStateError, match="1..8"):
        loop.core.request_rereference(9)
    assert "re-referenced at the next enable" in loop.core.request_rereference(5)
    truth = np.asarray(loop.record().pose_true)[-1]
    hold = _way_back(loop)
    # the hold was taken where the EE hung (tilted 20-25 degrees) on its six taut cables (cable 7 went
    # slack too), located with tensions estimated from the FE at rest (winch stiction: ~3 mm, 2 deg)
    assert np.linalg.norm(hold[:3] - truth[:3]) < 5e-3, (hold, truth)
    assert np.max(np.abs(hold[3:] - truth[3:])) < 0.05, (hold, truth)


def test_re_referencing_is_refused_while_the_controller_drives_the_cables():
    loop = _loop()
    with pytest.raises(ControllerStateError, match="only while stopped"):
        loop.core.request_rereference(5)


def test_a_cable_broken_at_the_graphs_home_hold_is_re_referenced_on_the_seven_others():
    """The demo graph's start (EE-1 pretensioned at home): there the EE hangs on the seven other
    cables (one nearly slack), located on all seven."""
    loop = LockstepLoop(LoopSpec(kind="hce", ee="ee1", profile="thesis_like", homing="pretensioned",
                                 tension_ramp_s=1.0, truth_every_ticks=1))
    loop.tension_up()
    loop.plant.inject_fault("cable_break", cable=5)
    _until_fault(loop)
    loop.step(1000)
    loop.plant.inject_fault("cable_break", cable=5, active=False)
    loop.core.request_rereference(5)
    truth = np.asarray(loop.record().pose_true)[-1]
    hold = _way_back(loop)
    assert np.linalg.norm(hold[:3] - truth[:3]) < 3e-3 and np.max(np.abs(hold[3:] - truth[3:])) < 0.02, \
        (hold, truth)


def test_an_fe_limit_fault_from_a_push_and_once_it_is_gone_enable_brings_the_robot_back():
    """A push on the EE (a collision: 80 N sideways) with the FE limit at the bottom of its physical
    bound (c'_f r_D f_min, 20 N of cable force): the FE limit stops the robot; the push gone, enable."""
    import dataclasses

    loop = _loop()
    normal = loop.core.params
    loop.core.update_params(dataclasses.replace(normal, fe_error_limit_counts=2058.0))
    loop.plant.set_external_wrench(force_n=(80.0, 0.0, 0.0))
    faults = _until_fault(loop)
    assert any(f.startswith("following error on cable") and "> 2058" in f for f in faults), faults
    loop.plant.set_external_wrench()             # the push is gone
    loop.core.update_params(normal)
    loop.step(300)
    _way_back(loop)
