"""Fault injection, offline part of issue 12 (classes 3-bag and 6): bad input to the libraries
and the offline CLIs (`corhda plan | ik | fk | fd | workspace | identify | bag`).

One test per class. Every case must end in exactly one line on stderr naming the problem, the
documented exit code (2 for the kinematics/fd/identify tools, 1 for the bag tools), no
traceback, nothing on disk written or changed (the inputs and the working directory are
hashed before and after) and, for the size class, no large allocation: those run in a child
process capped at 3 GiB of address space and a time limit, so a regression is a clear failure
instead of an OOM kill of the test run.
"""

from __future__ import annotations

import hashlib
import os
import re
import resource
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
ROBOT_YAML = ROOT / "src" / "corhda_kinematics" / "config" / "corhda.yaml"
PICK = ["--pick", "0.4", "0.95", "0.6", "0", "0", "0"]
PLACE = ["--place", "0.6", "0.95", "1.15", "0", "0", "0"]
HOME = ["0.6", "1.1", "0.9", "0", "0", "0"]
MEMORY_CAP = 3 * 2**30


def _tree(*roots: Path) -> dict[str, str]:
    out = {}
    for root in roots:
        for p in sorted([root] if root.is_file() else root.rglob("*")):
            if p.is_file():
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _cap_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


def _run_capped(argv: list[str], cwd: Path) -> tuple[int, str, str]:
    """`corhda ARGV` in a child process with capped memory (a MemoryError or a kill fails the case)."""
    p = subprocess.run([sys.executable, "-m", "corhda_tools.cli", *argv], cwd=cwd, capture_output=True, text=True,
                       timeout=300, preexec_fn=_cap_memory)
    return p.returncode, p.stdout, p.stderr


def _run(argv: list[str], capsys) -> tuple[int, str, str]:
    from corhda_tools import cli

    try:
        rc = cli.main(argv)
    except SystemExit as exc:          # argparse errors
        rc = int(exc.code or 0)
    out = capsys.readouterr()
    return rc, out.out, out.err


def _check(cases, run, watched: list[Path]) -> None:
    """Run every case; collect the ones that misbehave, then fail listing all of them."""
    bad = []
    for argv, rc_want, needle in cases:
        before = _tree(*watched)
        rc, out, err = run(argv)
        lines = [ln for ln in err.strip().splitlines() if ln.strip()]
        problems = []
        if rc != rc_want:
            problems.append(f"rc {rc} != {rc_want}")
        if "Traceback" in err or len(lines) != 1:
            problems.append(f"{len(lines)} stderr lines")
        elif not re.search(needle, lines[0]):
            problems.append(f"message lacks {needle!r}")
        if rc_want == 2 and out.strip():
            problems.append("printed a result")
        if _tree(*watched) != before:
            problems.append("changed files")
        if problems:
            bad.append(f"{' '.join(argv)}: {', '.join(problems)}: {err.strip()[-300:]}")
    assert not bad, "\n".join(bad)


@pytest.mark.slow  # ~16 s: a CLI process per size
def test_sizes_from_user_input_are_bounded_before_allocating(tmp_path):
    """Class 6.1: a huge cycle time, dwell or grid, tiny limits or steps: a clear error naming the
    argument and the limit, fast, with no allocation (memory-capped child) and no output file."""
    npz = str(tmp_path / "plan.npz")
    png = str(tmp_path / "map.png")
    cases = [
        (["plan", *PICK, *PLACE, "--cycle-time", "1e9", "--output", npz], 2, r"cycle_time_s = 1e\+09 s.*MAX_PLAN"),
        (["plan", *PICK, *PLACE, "--cycle-time", "61", "--output", npz], 2, r"cycle_time_s.*limited to 60 s"),
        (["plan", *PICK, *PLACE, "--v-max", "1e-9", "--a-max", "1e-9", "--output", npz], 2,
         r"limits \(v_max_mps = 1e-09.*raise the limits"),
        (["plan", *PICK, *PLACE, "--v-max", "3", "--a-max", "10", "--j-max", "1e-12"], 2, r"j_max_mps3 = 1e-12"),
        (["plan", *PICK, *PLACE, "--v-max", "1e-300", "--a-max", "10"], 2, r"v_max_mps = 1e-300"),
        (["plan", *PICK, *PLACE, "--v-max", "1e-9", "--a-max", "1e-9", "--law", "cycloidal"], 2, r"limits"),
        (["plan", *PICK, *PLACE, "--v-max", "3", "--a-max", "30", "--dwell-pick", "1e12"], 2, r"dwell_pick_s = 1e\+12"),
        (["workspace", "--grid", "1e-6", "--quiet", "--png", png], 2, r"MAX_WORKSPACE_POSES"),
        (["workspace", "--grid", "2", "--quiet"], 2, r"MAX_GRID_POINTS"),
        (["workspace", "--psi", "30", "--psi-step", "1e-9", "--quiet"], 2, r"orientations.*MAX_WORKSPACE_POSES"),
        (["workspace", "--psi", "30", "--beta-step", "1e-9", "--quiet"], 2, r"orientations"),
        (["workspace", "--grid", "4", "--psi", "45", "--psi-step", "1", "--quiet"], 2, r"MAX_WORKSPACE_POSES"),
    ]
    _check(cases, lambda argv: _run_capped(argv, tmp_path), [tmp_path])


def test_library_sizes_are_bounded(corhda_robot):
    """The same bounds at the library level, each as the documented error type."""
    from corhda_hw_sim.openloop import point_to_point
    from corhda_kinematics.motion_laws import DoubleS, MotionLawError, Polynomial345
    from corhda_kinematics.planner import MotionLimits, PlanningError, plan_pick_and_place

    pick, place = (0.4, 0.95, 0.6, 0, 0, 0), (0.6, 0.95, 1.15, 0, 0, 0)
    for kw in (dict(cycle_time_s=1e9), dict(limits=MotionLimits(1e-9, 1e-9)), dict(cycle_time_s=0.6, dwell_pick_s=1e9),
               dict(limits=MotionLimits(3.0, 10.0, 1e-12))):
        with pytest.raises(PlanningError, match="MAX_PLAN"):
            plan_pick_and_place(corhda_robot, pick, place, **kw)
    # a motion-law failure met while planning is still the one planning error type
    class BrokenLaw(Polynomial345):
        def _eval(self, tau):
            raise MotionLawError("this law cannot be evaluated")

    with pytest.raises(PlanningError, match="cannot be evaluated") as exc:
        plan_pick_and_place(corhda_robot, pick, place, cycle_time_s=0.6, law=BrokenLaw())
    assert isinstance(exc.value, ValueError) and isinstance(exc.value.__cause__, MotionLawError)
    assert DoubleS.time_optimal(0.5, 3.0, 10.0, 2e4)[1] > 0
    with pytest.raises(MotionLawError, match="samples"):
        Polynomial345().numeric_coefficients(10**12)
    with pytest.raises(MotionLawError, match="v_max"):
        Polynomial345().duration_for_limits(1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="MAX_TRAJECTORY_SAMPLES"):
        point_to_point([[0.6, 1.1, 0.9, 0, 0, 0], [0.65, 1.1, 0.9, 0, 0, 0]], 1e9)
    with pytest.raises(ValueError, match="durations_s"):
        point_to_point([[0.6, 1.1, 0.9, 0, 0, 0], [0.65, 1.1, 0.9, 0, 0, 0]], float("nan"))


@pytest.fixture(scope="module")
def corhda_robot():
    from corhda_kinematics.robot import load_robot

    return load_robot("corhda")


def test_poses_outside_the_frame_are_rejected(capsys, tmp_path, corhda_robot):
    """Class 6.2: a pose whose O' or some EE anchor lies outside the robot's frame box is not a
    pose of the robot: ik / fd / fk / plan say so with the reason; the library says it per sample."""
    from corhda_kinematics.fk import ForwardKinematicsError, forward_kinematics
    from corhda_kinematics.ik import InverseKinematicsError, check_poses, inverse_kinematics

    cases = [
        (["ik", "--pose", "5", "5", "5", "0", "0", "0"], 2, r"not a pose of the robot: O' \[5.0, 5.0, 5.0\] outside"),
        (["ik", "--pose", "0.6", "-0.5", "0.9", "0", "0", "0"], 2, r"outside the frame box"),
        (["ik", "--pose", "1.19", "1.1", "0.9", "0", "0", "0"], 2, r"cable 3: EE anchor B outside the frame box"),
        (["ik", "--pose", "1e300", "0", "0", "0", "0", "0"], 2, r"not a pose of the robot"),
        (["ik", "--pose", "0.6", "1.1", "0.9", "1e300", "0", "0"], 2, r"Euler angles.*beyond"),
        (["fd", "--pose", "5", "5", "5", "0", "0", "0"], 2, r"not a pose of the robot"),
        (["fk", "--lengths", *["0.99"] * 8, "--seed", "50", "50", "50", "0", "0", "0"], 2, r"seed: O'.*outside"),
        (["plan", *PICK, *PLACE, "--start", "5", "5", "5", "0", "0", "0"], 2, r"start pose rejected.*outside"),
        (["plan", "--pick", "5", "5", "5", "0", "0", "0", *PLACE], 2, r"outside every task box"),
    ]
    _check(cases, lambda argv: _run(argv, capsys), [tmp_path])
    geo = corhda_robot.geometry
    poses = np.array([[0.6, 1.1, 0.9, 0, 0, 0], [5.0, 5.0, 5.0, 0, 0, 0], [1.19, 1.1, 0.9, 0, 0, 0]])
    ik = inverse_kinematics(geo, poses)                     # vectorised: one call, a mask
    assert ik.outside_frame.tolist() == [False, True, True]
    assert [bool(r) for r in check_poses(geo, poses).reasons] == [False, True, True]
    with pytest.raises(InverseKinematicsError, match="sample 1: not a pose of the robot"):
        inverse_kinematics(geo, poses, require_in_frame=True)
    with pytest.raises(ForwardKinematicsError, match="longer than any pose inside the frame box"):
        forward_kinematics(geo, np.full(8, 10.0))


def test_robot_description_errors_name_the_key(capsys, tmp_path):
    """Class 6.3: an unknown key (top level or nested), gravity not pointing -y, two cables on one
    frame anchor or one EE attachment point: one line naming the key; the file is untouched."""
    text = ROBOT_YAML.read_text()
    raw = yaml.safe_load(text)

    def variant(name: str, edit) -> Path:
        d = yaml.safe_load(text)
        edit(d)
        p = tmp_path / f"{name}.yaml"
        p.write_text(yaml.safe_dump(d))
        return p

    files = {
        "unknown": variant("unknown", lambda d: d.update(foo_bar=1)),
        "nested": variant("nested", lambda d: d["geometry"].update(cable_diamter_m=0.004)),
        "ee_key": variant("ee_key", lambda d: d["end_effectors"]["ee1"].update(mass=0.7)),
        "gravity": variant("gravity", lambda d: d.update(gravity_mps2=[0.0, 9.81, 0.0])),
        "gravity_units": variant("gravity_units", lambda d: d.update(gravity_mps2=[0.0, -981.0, 0.0])),
        "frame_dup": variant("frame_dup", lambda d: d["geometry"]["frame_anchors_m"].__setitem__(
            1, list(raw["geometry"]["frame_anchors_m"][0]))),
        "ee_dup": variant("ee_dup", lambda d: d["geometry"]["ee_anchors_m"].__setitem__(
            5, [v + 1e-4 for v in raw["geometry"]["ee_anchors_m"][4]])),
    }
    needles = {
        "unknown": r"foo_bar: unknown key", "nested": r"geometry.cable_diamter_m: unknown key",
        "ee_key": r"end_effectors.ee1.mass: unknown key", "gravity": r"gravity_mps2: .*must point along -y",
        "gravity_units": r"gravity_mps2: \|g\| = 981", "frame_dup": r"geometry.frame_anchors_m: cables 1 and 2 share",
        "ee_dup": r"geometry.ee_anchors_m: cables 5 and 6 share",
    }
    cases = []
    for name, path in files.items():
        cases.append((["ik", "--pose", *HOME, "--robot", str(path)], 2, needles[name]))
        cases.append((["plan", "--benchmark", "--robot", str(path)], 2, needles[name]))
    cases.append((["ik", "--pose", *HOME, "--robot", str(tmp_path / "none.yaml")], 2, r"cannot read robot"))
    _check(cases, lambda argv: _run(argv, capsys), [tmp_path, ROBOT_YAML])


def _sample_bag(path: Path, n: int = 3000) -> Path:
    """A small closed MCAP bag of DriveStates (a topic `corhda report` reads)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from corhda_bag import bag as cb
    from corhda_bag.testing import bag_drive_state
    from corhda_ros import ros_contract as rc

    store = cb.typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection(rc.DRIVE_STATE.name, rc.DRIVE_STATE.type_name, typestore=store)
        for k in range(n):
            m = bag_drive_state(store, k, stamp_ns=1_000_000_000 + k * 1000)
            w.write(c, 1_000_000_000 + k * 1_000_000, store.serialize_cdr(m, rc.DRIVE_STATE.type_name))
    return path


def test_bags_that_lie_or_were_cut_are_never_read_silently(capsys, tmp_path):
    """Class 3 (bag) and 6.4: a metadata.yaml that lies is refused by play (nothing published)
    and reported by info (rc 1, storage's counts shown); a killed/cut MCAP reads as an error
    pointing at reindex; reindex refuses what it cannot recover and changes nothing then."""
    good = _sample_bag(tmp_path / "good")
    lies = {
        "count": lambda m: m["topics_with_message_count"][0].update(message_count=0),
        "start": lambda m: m["starting_time"].update(nanoseconds_since_epoch=m["starting_time"]
                                                     ["nanoseconds_since_epoch"] + 2_000_000_000),
        "topic": lambda m: m["topics_with_message_count"][0]["topic_metadata"].update(name="/corhda/elsewhere"),
    }
    cases = []
    for name, edit in lies.items():
        bag = tmp_path / f"lie_{name}"
        shutil.copytree(good, bag)
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())
        edit(meta["rosbag2_bagfile_information"])
        (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
        cases.append((["bag", "play", str(bag), "--wait-for-subscribers", "0"], 1,
                      r"metadata.yaml disagrees with the storage.*reindex"))
        cases.append((["bag", "info", str(bag)], 1, r"warning: .*disagrees.*shown: what the storage holds"))
        cases.append((["report", str(bag), "--no-plots"], None, r"disagrees"))
    cut = tmp_path / "cut"
    shutil.copytree(good, cut)
    (cut / "metadata.yaml").unlink()
    f = cut / "good.mcap"
    f.write_bytes(f.read_bytes()[:60] + os.urandom(500))         # header + garbage: nothing recoverable
    cases += [
        (["bag", "info", str(cut)], 1, r"no metadata.yaml.*reindex"),
        (["bag", "reindex", str(cut)], 1, r"no complete message to recover"),
        (["bag", "reindex", str(tmp_path / "missing")], 1, r"no such directory"),
        (["bag", "reindex", str(good / "good.mcap")], 1, r"needs the bag directory"),
        (["bag", "play", str(good), "--start-offset", "nan"], 1, r"start offset must be finite"),
        (["bag", "play", str(good), "--start-offset", "100"], 1, r"beyond its last message"),
        (["bag", "play", str(good), "--topics", "/corhda/drive/state", "/typo", "--wait-for-subscribers", "0"], 1,
         r"requested topics not in the bag: \['/typo'\]"),
        (["bag", "play", str(good), "-r", "inf"], 1, r"rate must be finite"),
    ]
    resolved = []
    for argv, rc_want, needle in cases:
        if rc_want is None:            # `corhda report`: whatever its exit code, it must not read a lying bag
            rc, _, err = _run(argv, capsys)
            assert rc != 0 and "disagrees" in err and "Traceback" not in err, err
            continue
        resolved.append((argv, rc_want, needle))
    _check(resolved, lambda argv: _run(argv, capsys), [tmp_path])


def test_offline_cli_sweep(capsys, tmp_path):
    """Class 6.5: non-finite numbers, wrong counts, absurd values, unknown names, missing files and
    options that would be ignored: one line, rc 2, nothing written."""
    npz = str(tmp_path / "out.npz")
    cases = [
        (["fk", "--lengths", "1", "1", "1"], 2, r"expected 8 cable lengths, got 3"),
        (["fk", "--lengths", *["1e300"] * 8], 2, r"longer than any pose inside the frame box"),
        (["fk", "--lengths", *["0.99"] * 8, "--tol", "inf"], 2, r"residual_tol_m = inf"),
        (["fk", "--lengths", *["0.99"] * 8, "--seed", "nan", "0", "0", "0", "0", "0"], 2, r"--seed: non-finite"),
        (["ik", "--pose", *HOME, "--twist", "1e308", "0", "0", "0", "0", "0"], 2, r"--twist: .*sanity bound"),
        (["ik", "--pose", *HOME, "--accel", "nan", "0", "0", "0", "0", "0"], 2, r"--accel: non-finite"),
        (["fd", "--pose", *HOME, "--payload", "nan"], 2, r"--payload: nan kg"),
        (["fd", "--pose", *HOME, "--payload", "1e9"], 2, r"--payload: .* must lie in \[0, 50\]"),
        (["fd", "--pose", *HOME, "--f-min", "-5"], 2, r"cables only pull"),
        (["fd", "--pose", *HOME, "--ee", "ee9"], 2, r"unknown end-effector 'ee9'"),
        (["fd", "--pose", *HOME, "--twist", "1e300", "0", "0", "0", "0", "0"], 2, r"--twist"),
        (["workspace", "--box", "5", "6", "5", "6", "5", "6", "--quiet"], 2, r"reaches outside the frame box"),
        (["workspace", "--psi-step", "inf", "--psi", "20", "--quiet"], 2, r"psi step must be finite"),
        (["workspace", "--ee", "ee9", "--quiet"], 2, r"unknown end-effector"),
        (["workspace", "--grid", "100", "--png", str(tmp_path / "no" / "m.png"), "--quiet"], 2,
         r"--png: directory .* does not exist"),
        (["identify", "fe", "--profile", str(tmp_path / "none.yaml")], 2, r"cannot read plant profile"),
        (["plan", "--benchmark", "--cycle-time", "5"], 2, r"--benchmark fixes the whole cycle.*--cycle-time"),
        (["plan", "--benchmark", "--v-max", "1", "--a-max", "1"], 2, r"--benchmark .*--v-max"),
        (["plan", *PICK, *PLACE, "--output", str(tmp_path / "no" / "x.npz")], 2, r"--output: directory"),
        (["plan", *PICK, *PLACE, "--output", str(tmp_path)], 2, r"--output: .* is a directory"),
        (["plan", *PICK, *PLACE, "--blend", "nan", "--output", npz], 2, r"blend = nan"),
        (["plan", *PICK, *PLACE, "--start", "0.6", "1.1", "0.9", "0", "0", "0", "--dwell", "-1"], 2, r"dwell_pick_s"),
    ]
    _check(cases, lambda argv: _run(argv, capsys), [tmp_path])


@pytest.mark.slow  # a CLI process: ~2 s
def test_a_closed_pipe_is_no_traceback(tmp_path):
    """`corhda workspace --json | head -1`: the reader leaves early; exit 141 (SIGPIPE's), stderr clean."""
    argv = ["workspace", "--grid", "20", "--quiet", "--json"]
    proc = subprocess.Popen([sys.executable, "-m", "corhda_tools.cli", *argv], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=_cap_memory)
    assert proc.stdout.readline().strip() == b"{"
    proc.stdout.close()                # the JSON (~1 MB of points) cannot fit the pipe: the writer hits EPIPE
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 141 and "Traceback" not in err, err


def test_demo_options_are_checked_before_any_node_starts(tmp_path, capsys):
    """Class 6.3: `corhda demo` with a bad option: one line, rc 2, no graph, no bag."""
    out = str(tmp_path / "bag")
    scenario = yaml.safe_load((ROOT / "scenarios" / "demo.yaml").read_text())
    scenario["stop"]["fault_s"] = "soon"
    bad_stop = tmp_path / "bad_stop.yaml"
    bad_stop.write_text(yaml.safe_dump(scenario))
    cases = [
        (["demo", "--scenario", str(bad_stop), "--out", out], 2, r"stop.fault_s must be a positive number"),
        (["demo", "--picks", "-5", "--out", out], 2, r"picks must be >= 1, got -5"),
        (["demo", "--picks", "0", "--out", out], 2, r"picks must be >= 1"),
        (["demo", "--rate", "0", "--out", out], 2, r"rate must be a positive number, got 0"),
        (["demo", "--cycle-time", "nan", "--out", out], 2, r"cycle time must be a positive number"),
        (["demo", "--start-delay", "-1", "--out", out], 2, r"start delay must be a number >= 0"),
        (["demo", "--mode", "realtime", "--sched-priority", "120", "--out", out], 2, r"sched priority must be 0..98"),
        (["demo", "--mode", "realtime", "--sched-priority", "-1", "--out", out], 2, r"sched priority must be 0..98"),
        (["demo", "--lookahead", "21", "--out", out], 2, r"^corhda demo: lookahead must be 0..20 ticks, got 21$"),
        (["demo", "--controller", "pid", "--out", out], 2,
         r"^corhda demo: controller must be one of hce, hce_thesis, .*hctau, got 'pid'$"),
        (["demo", "--controller", "hc_e", "--out", out], 2, r"controller must be one of hce, .* got 'hc_e'"),
    ]
    _check(cases, lambda argv: _run(argv, capsys), [tmp_path])
    assert not (tmp_path / "bag").exists()


def test_the_demo_lookahead_option_is_bounded_and_reaches_the_controller():
    from corhda_launch.scenario import ScenarioError, load_scenario
    from corhda_tools.demo import configure

    sc = load_scenario(ROOT / "scenarios" / "demo.yaml")
    ctl = next(n for n in configure(sc, lookahead_ticks=3).nodes if n.name == "hybrid_controller")
    assert ctl.parameters["lookahead_ticks"] == 3
    for bad in (-1, 21, True, "3", 2.5):
        with pytest.raises(ScenarioError, match="lookahead must be 0..20 ticks"):
            configure(sc, lookahead_ticks=bad)


def test_realtime_without_fifo_gives_the_drive_pair_short_slices_and_lowers_the_other_nodes():
    from corhda_launch.scenario import load_scenario
    from corhda_tools.demo import BACKGROUND_NICENESS, ONE_KHZ_NODES, REALTIME_SLICE_US, configure

    sc = load_scenario(ROOT / "scenarios" / "demo.yaml")
    normal = {n.name: n for n in configure(sc, mode="realtime", sched_priority=0).nodes}
    for name, n in normal.items():
        if name in ONE_KHZ_NODES:
            assert n.parameters["sched_slice_us"] == REALTIME_SLICE_US and n.niceness == 0, name
            assert n.parameters.get("sched_priority", 0) == 0
        else:
            assert n.niceness == BACKGROUND_NICENESS and "sched_slice_us" not in n.parameters, name
    fifo = {n.name: n for n in configure(sc, mode="realtime", sched_priority=50).nodes}
    assert all(n.niceness == 0 and "sched_slice_us" not in n.parameters for n in fifo.values())
    assert {fifo[name].parameters["sched_priority"] for name in ONE_KHZ_NODES} == {50}
    lockstep = configure(sc, mode="lockstep").nodes
    assert all(n.niceness == 0 and "sched_slice_us" not in n.parameters for n in lockstep)


def test_a_realtime_recording_takes_the_drive_record_in_place_of_the_1khz_drive_pair():
    from corhda_launch.scenario import load_scenario
    from corhda_tools.demo import REALTIME_UNRECORDED, configure

    sc = load_scenario(ROOT / "scenarios" / "demo.yaml")
    assert set(REALTIME_UNRECORDED) <= set(sc.record["topics"]) and "drive/record" in sc.record["topics"]
    rt = configure(sc, mode="realtime", sched_priority=0).record["topics"]
    assert rt == [t for t in sc.record["topics"] if t not in REALTIME_UNRECORDED]
    assert configure(sc, mode="lockstep").record["topics"] == sc.record["topics"]
    no_record = replace(sc, record={**sc.record, "topics": [t for t in sc.record["topics"] if t != "drive/record"]})
    assert configure(no_record, mode="realtime", sched_priority=0).record == no_record.record


def test_a_node_niceness_outside_0_to_19_is_refused_by_name():
    from corhda_launch.scenario import ScenarioError, parse_scenario

    node = {"name": "hw_sim", "package": "corhda_hw_sim", "executable": "hw_sim"}
    assert parse_scenario({"name": "ok", "nodes": [{**node, "niceness": 7}]}).nodes[0].niceness == 7
    for bad in (-1, 20, True, "5", 2.5):
        with pytest.raises(ScenarioError, match=r"^<dict>: nodes\[0\]\.niceness: (expected an integer in \[0, 19\], "
                           r"got|-?\d+ (below|above) the allowed range)"):
            parse_scenario({"name": "bad", "nodes": [{**node, "niceness": bad}]})


def test_docs_realtime_states_the_scheduling_settings_the_code_uses():
    """docs/realtime.md names the unprivileged settings and the lookaheads by value: checked here."""
    from corhda_control.params import DEFAULT_LOOKAHEAD_TICKS, FIFO_LOOKAHEAD_TICKS, NORMAL_SCHEDULING_LOOKAHEAD_TICKS
    from corhda_ros.ros_qos import DEFAULT_REALTIME_PRIORITY
    from corhda_tools.demo import BACKGROUND_NICENESS, REALTIME_SLICE_US

    text = " ".join((ROOT / "docs" / "realtime.md").read_text().split())
    for phrase in (f"a {REALTIME_SLICE_US} us time slice", f"every other node (FD, trajectory, vision, markers, TF) "
                   f"at nice +{BACKGROUND_NICENESS}",
                   f"the lookahead is {NORMAL_SCHEDULING_LOOKAHEAD_TICKS} ticks instead of {DEFAULT_LOOKAHEAD_TICKS}",
                   f"default is {FIFO_LOOKAHEAD_TICKS} under SCHED_FIFO and "
                   f"{NORMAL_SCHEDULING_LOOKAHEAD_TICKS} without it",
                   f"Under SCHED_FIFO the lookahead is {FIFO_LOOKAHEAD_TICKS} ticks too",
                   f"(priority {DEFAULT_REALTIME_PRIORITY} where the OS allows it"):
        assert phrase in text, phrase
