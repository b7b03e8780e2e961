"""The twin test: the in-process harness (corhda_eval.closed_loop) and the lockstep DDS graph run
the same code (DriveLink, ControllerCore, SetpointQueue, Plant), so the same plan on the same plant
profile gives the same command stream, tick by tick.

The graph runs the demo (one pick, recorded). The harness takes the plan the graph executed (its
TrajectoryChunk / ForcePlanChunk from the bag, converted as the node converts them) and submits it
for the tick at which the graph's controller started it (the first command on its drive path);
homing, the enable after the first state and everything else is the drive link's own sequence.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from corhda_launch.scenario import load_scenario
from corhda_tools.demo import configure, run_demo

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "scenarios" / "demo.yaml"


def _graph_run(tmp_path: Path):
    from corhda_bag.bag import read_messages
    from corhda_ros import ros_contract as rc

    picks = tmp_path / "picks.csv"
    picks.write_text("x,y,z\n0.45,1.0,0.6\n")
    sc = configure(load_scenario(DEMO), picks=1, rate_per_min=40.0, cycle_time_s=1.5, picks_file=str(picks))
    res = run_demo(sc, tmp_path / "bag", timeout_s=240, progress=False, report=False)
    assert res.ok and res.done == 1, res
    names = {rc.resolve(t.topic): t for t in (rc.DRIVE_COMMAND, rc.PLAN, rc.FORCE_PLAN, rc.CONTROLLER_STATUS)}
    commands: dict[int, tuple[np.ndarray, int]] = {}
    states: dict[int, int] = {}
    plans: dict[str, dict[int, object]] = {"traj": {}, "force": {}}
    for topic, _, msg in read_messages(res.bag, list(names)):
        spec = names[topic]
        if spec is rc.DRIVE_COMMAND:
            commands.setdefault(int(msg.tick), (np.asarray(msg.position_counts, dtype=float), int(msg.path_id)))
        elif spec is rc.CONTROLLER_STATUS:
            states.update({int(msg.first_tick) + i: int(v) for i, v in enumerate(msg.row_state)})
        else:
            plans["traj" if spec is rc.PLAN else "force"][int(msg.plan_id)] = msg
    return res, commands, plans, states


@pytest.mark.slow
def test_the_harness_and_the_lockstep_graph_send_the_same_command_stream(tmp_path):
    from corhda_msgs.msg import ControllerStatus

    from corhda_control.plans import executable_plan
    from corhda_eval.closed_loop import LockstepLoop, LoopSpec
    from corhda_ros.msg_conv import force_plan_from_msg, trajectory_from_msg

    _, commands, plans, states = _graph_run(tmp_path)
    (plan_id, tmsg), = plans["traj"].items()
    m = 8
    traj, force = trajectory_from_msg(tmsg, m), force_plan_from_msg(plans["force"][plan_id], m)
    tp, fp = executable_plan(str(plan_id), traj.pose, traj.lengths_m, traj.rates_mps, traj.accels_mps2,
                             force.tensions_n, force.sample_feasible, force.fc_cables, force.reason)
    start = min(k for k, (_, path) in commands.items() if path)
    # up to the demo's end: once the pick is done it stops the graph (the controller's stop, its own)
    end = min(k for k, v in states.items() if k > start and v not in (ControllerStatus.STATE_HOLD,
                                                                      ControllerStatus.STATE_EXECUTING))
    assert end >= start + traj.num_samples, "the graph's run is shorter than its plan"
    missing = sorted(set(range(end)) - set(commands))
    assert not missing, f"the bag lost the commands of ticks {missing[:20]} ({len(missing)})"

    # the node's configuration: bringup's hybrid_controller.yaml (hce, ee1, the robot's controller
    # config) and hw_sim.yaml (thesis_like, pretensioned at home); homing with the hold FD
    loop = LockstepLoop(LoopSpec(kind="hce", ee="ee1", profile="thesis_like", homing="pretensioned",
                                 lookahead_ticks=0, tension_ramp_s=1.0))
    loop.link.request_enable()                    # auto_enable: enable with the state after the first
    paths: dict[int, int] = {}
    while loop._plant_tick() < end:
        tick = loop._plant_tick()
        if tick == start:
            assert loop.core.state.value == "active", loop.core.faults
            assert loop.submit_built(tp, fp)
        loop.step(1)
        paths[tick] = int(loop.core.last_command.path_id) if loop.core.last_command is not None else 0
    rec = loop.record()
    assert rec.num_ticks == end
    diff = np.array([np.max(np.abs(rec.cmd[k] - commands[k][0])) for k in range(end)])
    worst = int(np.argmax(diff))
    # equal to the count: the same code on the same inputs (a difference found here was a real one:
    # the harness homed assuming the lifted hold reference, the node the hold FD, 0.3 mm apart)
    assert diff.max() <= 1.0, (f"command streams differ by up to {diff.max():.0f} counts at tick {worst} "
                               f"(plan from tick {start}); first tick over 1 count: {int(np.argmax(diff > 1.0))}")
    assert [paths[k] for k in range(end)] == [commands[k][1] for k in range(end)]
    assert rec.state[start] == rec.state[end - 1] == 2             # ACTIVE when the plan came, and after it
