"""`corhda report` on a small synthetic bag written with rosbags' Writer (known answers)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from corhda_bag import bag as cb
from corhda_eval.report import RunData, _clean, compute_summary, format_markdown, write_report
from corhda_kinematics.robot import load_robot
from corhda_ros import ros_contract as rc

M = 8
N_TICKS = 1000
T0_NS = 5_000_000_000            # header stamps: sim time, tick k at 5 s + k ms
EXEC = (100, 900)                # controller EXECUTING for ticks [100, 900)
DIP = (100, 150)                 # cable 1 at 15 N (below f_min = 20 N)
PEAK = (200, 210)                # cable 2 at 360 N (above f_max = 350 N)
DROPPED_DRIVE_TICKS = range(600, 605)
BUMP_TICK = 500                  # ground truth 3 mm off in z (on top of 1 mm in x)
BATCH = 10                       # ticks per LoadCells / GroundTruth / ControllerStatus message


def _base_tension() -> np.ndarray:
    return 50.0 + np.arange(M)


def _tension(tick: int) -> np.ndarray:
    f = _base_tension()
    if DIP[0] <= tick < DIP[1]:
        f[0] = 15.0
    if PEAK[0] <= tick < PEAK[1]:
        f[1] = 360.0
    return f


def _state(tick: int) -> int:
    return 3 if EXEC[0] <= tick < EXEC[1] else 2  # EXECUTING / HOLD


def _plan_pose(s: int) -> np.ndarray:
    return np.array([0.5 + 1e-4 * s, 1.2, 0.9, 0.0, 0.0, 0.01])


def _write_bag(path, store, topics=("lc", "st", "gt", "plan", "fp", "ps", "ds")):
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]

    def hdr(ns: int):
        return Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=rc.FIXED_FRAME)

    def pose_stamped(ns: int):
        P = T["geometry_msgs/msg/Pose"]
        return T["geometry_msgs/msg/PoseStamped"](
            header=hdr(ns), pose=P(position=T["geometry_msgs/msg/Point"](x=0.1, y=0.9, z=0.3),
                                   orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))

    msgs: list[tuple[str, str, int, object]] = []   # (topic, type, stamp ns, message)

    def add(spec, ns, msg):
        msgs.append((spec.name, spec.type_name, ns, msg))

    for k in range(N_TICKS):
        ns = T0_NS + k * 1_000_000
        if "ds" in topics and k not in DROPPED_DRIVE_TICKS:
            add(rc.DRIVE_STATE, ns, T[rc.DRIVE_STATE.type_name](
                header=hdr(ns), epoch=1, tick=k, num_cables=M, position_counts=np.zeros(M, np.int64),
                following_error_counts=np.zeros(M, np.int32), torque_nm=np.zeros(M),
                velocity_counts_per_s=np.zeros(M), status_word=np.zeros(M, np.uint16),
                command_source=1, command_round_trip_us=700 + k % 10, command_margin_us=300,
                queue_depth=1, starved_ticks=0 if k < 700 else 2, late_commands=0 if k < 500 else 3,
                rejected_commands=0))
    for k0 in range(0, N_TICKS, BATCH):       # the batched topics: BATCH ticks per message
        ks = np.arange(k0, k0 + BATCH)
        ns = T0_NS + k0 * 1_000_000
        if "lc" in topics:
            add(rc.LOAD_CELLS, ns, T[rc.LOAD_CELLS.type_name](
                header=hdr(ns), first_tick=k0, num_ticks=BATCH, num_cables=M,
                tension_n=np.concatenate([_tension(k) for k in ks]), slack=np.zeros(M * BATCH, bool)))
        if "gt" in topics:
            poses = []
            for k in ks:
                s = min(max(k - EXEC[0], 0), EXEC[1] - EXEC[0] - 1)
                pose = _plan_pose(s)
                pose[0] += 0.001
                if k == BUMP_TICK:
                    pose[2] += 0.003
                poses.append(pose)
            add(rc.GROUND_TRUTH, ns, T[rc.GROUND_TRUTH.type_name](
                header=hdr(ns), first_tick=k0, num_ticks=BATCH, num_cables=M, pose=np.concatenate(poses),
                twist=np.zeros(6 * BATCH), true_tension_n=np.concatenate([_tension(k) for k in ks])))
        if "st" in topics:
            modes, fe_acts, states, plan_ids, samples = [], [], [], [], []
            for k in ks:
                executing = _state(k) == 3
                mode = np.zeros(M, np.uint8)
                fe_act = np.full(M, 1000, np.int32)
                if executing:
                    mode[:2] = 1                       # cables 1, 2 force-controlled
                    fe_act[0] = 1002                   # |FE_set - FE_act| = 2
                    fe_act[1] = 1000 + (4 if (k // 10) % 2 else 0)   # 0, 4, 0, 4 ... -> mean 2, max 4
                modes.append(mode)
                fe_acts.append(fe_act)
                states.append(_state(k))
                plan_ids.append(7 if executing else 0)
                samples.append(k - EXEC[0] if executing else 0)
            mode = np.concatenate(modes)
            add(rc.CONTROLLER_STATUS, ns, T[rc.CONTROLLER_STATUS.type_name](
                header=hdr(ns), controller="hce", first_tick=k0, num_ticks=BATCH, lookahead_ticks=0, num_cables=M,
                state=states[-1], active_plan_id=plan_ids[-1], queued_plans=0, reference_pose=np.zeros(6),
                faults=[], row_state=np.array(states, np.uint8),
                plan_id=np.array(plan_ids, np.uint64), plan_sample=np.array(samples, np.uint32),
                integral_gain=np.zeros(BATCH), mode=mode, blend_h=mode.astype(float),
                fe_set_counts=np.full(M * BATCH, 1000.0), fe_actual_counts=np.concatenate(fe_acts),
                desired_tension_n=np.tile(_base_tension() + 1.0, BATCH), estimated_tension_n=np.zeros(M * BATCH),
                delta_theta_counts=np.zeros(M * BATCH)))
    n_plan = EXEC[1] - EXEC[0]
    if "plan" in topics:
        poses = np.array([_plan_pose(s) for s in range(n_plan)])
        half = n_plan // 2
        for chunk, (a, b) in enumerate(((0, half), (half, n_plan))):   # two chunks, written in reverse order
            add(rc.PLAN, T0_NS + 60_000_000 - chunk, T[rc.PLAN.type_name](
                header=hdr(T0_NS + 50_000_000), plan_id=7, chunk_index=chunk, last_chunk=chunk == 1,
                start_time=Time(sec=0, nanosec=0), sample_period_s=0.001, num_samples=b - a, num_cables=M,
                pose=poses[a:b].ravel(), twist=np.zeros(6 * (b - a)), accel=np.zeros(6 * (b - a)),
                cable_length_m=np.zeros(M * (b - a)), cable_velocity_mps=np.zeros(M * (b - a)),
                cable_accel_mps2=np.zeros(M * (b - a)), phase=np.zeros(b - a, np.uint8),
                pick_pose=pose_stamped(0).pose, place_pose=pose_stamped(0).pose))
    if "fp" in topics:
        add(rc.FORCE_PLAN, T0_NS + 70_000_000, T[rc.FORCE_PLAN.type_name](
            header=hdr(T0_NS + 70_000_000), plan_id=7, chunk_index=0, last_chunk=True, num_samples=2, num_cables=M,
            feasible=True, reason="", first_infeasible_sample=-1, f_min_n=30.0, f_max_n=350.0,
            tension_n=np.full(2 * M, 40.0), sample_feasible=np.ones(2, bool), margin_min_n=np.array([10.0, 4.5]),
            margin_max_n=np.array([300.0, 300.0]), fc_cables=np.array([1, 2, 1, 2], np.uint8)))
    if "ps" in topics:
        PS = T[rc.PLAN_STATUS.type_name]
        for ms, pid, status, reason in ((50, 7, 1, ""), (80, 0, 2, "pick outside the bins"), (100, 7, 3, ""),
                                        (500, 7, 4, ""), (500, 8, 3, ""), (900, 8, 4, "")):
            ns = T0_NS + ms * 1_000_000
            add(rc.PLAN_STATUS, ns, PS(header=hdr(ns), plan_id=pid, status=status, reason=reason,
                                       pick_pose=pose_stamped(ns), duration_s=0.4))
    msgs.sort(key=lambda x: x[2])
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for topic, typ, ns, msg in msgs:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=store)
            w.write(conns[topic], ns + 123, store.serialize_cdr(msg, typ))   # receive time != header stamp
    return path


@pytest.fixture(scope="module")
def full_report(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    bag = _write_bag(d / "run", cb.typestore())
    return write_report(bag, d / "out"), d


def _cable(window: dict, i: int) -> dict:
    return window["per_cable"][i - 1]


def test_summary_numbers(full_report):
    rep, _ = full_report
    robot = load_robot("corhda")
    s = json.loads((rep.out_dir / "summary.json").read_text())
    assert s == rep.summary
    assert s["time_base"] == "header"
    ten = s["tensions"]
    assert (ten["f_min_n"], ten["f_max_n"]) == (robot.tension.f_min_n, robot.tension.f_max_n) == (20.0, 350.0)
    w_all, w_exec = ten["windows"]["all"], ten["windows"]["executing"]
    assert w_all["n_samples"] == N_TICKS and w_exec["n_samples"] == EXEC[1] - EXEC[0]
    # id1 over the 1000 status rows: 50 of them in the dip (|15 - 51| = 36), 950 with an error of 1 N
    c1 = _cable(w_all, 1)
    assert c1["id1_n"] == pytest.approx((50 * 36 + 950 * 1) / 1000)
    assert c1["id2_pct"] == pytest.approx((50 * 36 / 51 + 950 / 51) / 1000 * 100)
    assert c1["id3_pct"] == pytest.approx(50 / 1000 * 100) and c1["id4_n"] == pytest.approx(5.0)
    assert c1["min_tension_n"] == 15.0 and c1["time_below_f_min_s"] == pytest.approx(0.050)
    assert _cable(w_exec, 1)["id3_pct"] == pytest.approx(50 / 800 * 100)
    assert _cable(w_exec, 1)["id1_n"] == pytest.approx((50 * 36 + 750 * 1) / 800)
    c2 = _cable(w_all, 2)
    assert c2["id3_pct"] == pytest.approx(1.0) and c2["id5_n"] == pytest.approx(10.0) and c2["id4_n"] == 0.0
    for i in range(3, M + 1):
        c = _cable(w_all, i)
        assert c["id1_n"] == pytest.approx(1.0) and c["id2_pct"] == pytest.approx(100 / (50 + i))
        assert c["id3_pct"] == 0.0 and c["time_below_f_min_s"] == 0.0
    fe = s["fe_tracking"]
    assert fe["force_controlled_cables"] == [1, 2]
    assert fe["per_cable"][0]["mean_abs_counts"] == pytest.approx(2.0)
    assert fe["per_cable"][1]["mean_abs_counts"] == pytest.approx(2.0)
    assert fe["per_cable"][1]["max_abs_counts"] == pytest.approx(4.0)
    assert fe["per_cable"][2]["mean_abs_counts"] is None
    e = s["ee"]["position_error_mm"]
    assert e["n"] == 800
    assert e["max"] == pytest.approx(math.sqrt(10.0), rel=1e-6)
    assert e["mean"] == pytest.approx((799 * 1.0 + math.sqrt(10.0)) / 800, rel=1e-6)
    cy = s["cycles"]
    assert (cy["plans"], cy["accepted"], cy["rejected"], cy["done"], cy["aborted"]) == (1, 2, 1, 2, 0)
    assert cy["cycle_s_by_plan"] == {"7": pytest.approx(0.4), "8": pytest.approx(0.4)}
    assert cy["picks_per_min"] == pytest.approx(60 * 2 / 0.8)
    assert cy["force_plans"] == {"n": 1, "infeasible": 0, "min_margin_n": 4.5}
    assert cy["reject_abort_reasons"] == ["pick outside the bins"]
    dr = s["drive"]
    assert dr["late_commands"] == {"total": 3, "during_recording": 3}
    assert dr["ticks_missing_in_bag"] == len(DROPPED_DRIVE_TICKS)
    assert dr["starved_ticks"] == {"total": 2, "during_recording": 2}
    assert dr["drive_ticks_during_recording"] == N_TICKS - 1     # ticks 0..999: the counter covers 999 cycles
    assert dr["starved_pct_during_recording"] == pytest.approx(100.0 * 2 / (N_TICKS - 1))
    n_ds = N_TICKS - len(DROPPED_DRIVE_TICKS)
    assert dr["command_round_trip_us"]["n"] == n_ds and dr["command_round_trip_us"]["max"] == 709
    assert dr["command_margin_us"]["p50"] == 300 and dr["quick_stop_ticks"] == 0


def test_plots_and_markdown_written(full_report):
    rep, _ = full_report
    names = sorted(p.split("/")[-1] for p in rep.summary["plots"])
    assert names == ["ee.png", "fe_cycles.png", "fe_tracking.png", "modes.png", "tensions.png"]
    for n in names:
        data = (rep.out_dir / n).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    md = (rep.out_dir / "summary.md").read_text()
    assert "## Cable tensions (Eqs. 5.1-5.5)" in md and "| 1 | 2.75 |" in md
    assert "achieved 150.0 picks/min" in md


def test_missing_topics_are_reported_not_fatal(tmp_path, capsys, corhda):
    bag = _write_bag(tmp_path / "lc_only", cb.typestore(), topics=("lc",))
    assert corhda(["report", str(bag), "--out", str(tmp_path / "o"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert "id1/id2 needs /corhda/controller/status" in s["tensions"]["desired"]
    assert s["tensions"]["windows"]["all"]["per_cable"][0]["id1_n"] is None
    assert s["tensions"]["windows"]["all"]["per_cable"][0]["id3_pct"] == pytest.approx(5.0)
    assert "/corhda/controller/status" in s["fe_tracking"]["unavailable"]
    assert "/corhda/sim/ground_truth" in s["ee"]["unavailable"]
    assert "/corhda/plan_status" in s["cycles"]["unavailable"]
    assert "/corhda/drive/state" in s["drive"]["unavailable"]
    assert [p.split("/")[-1] for p in s["plots"]] == ["tensions.png"]
    assert len(s["plots_skipped"]) == 3
    assert "fe_cycles.png: needs /corhda/controller/status (not in the bag)" in s["plots_skipped"], s["plots_skipped"]


def test_report_of_a_bad_bag_is_a_clear_error(tmp_path, capsys, corhda):
    (tmp_path / "junk").mkdir()
    assert corhda(["report", str(tmp_path / "junk")]) == 1
    err = capsys.readouterr().err
    assert "junk" in err and "metadata.yaml" in err and "Traceback" not in err


def test_round_trips_of_a_bag_become_the_lookahead_harness_latency(full_report, tmp_path):
    """bench_lookahead --measure: the harness draws the round trips a realtime run measured."""
    from corhda_eval.closed_loop import LatencyModel

    _, d = full_report
    lat = LatencyModel.from_bag(d / "run", M)
    kept = [k for k in range(N_TICKS) if k not in DROPPED_DRIVE_TICKS]
    np.testing.assert_allclose(np.sort(lat.samples_s), np.sort([(700 + k % 10) * 1e-6 for k in kept]))
    assert "measured round trips of run" in lat.source
    bag = _write_bag(tmp_path / "no_drive", cb.typestore(), topics=("lc",))
    with pytest.raises(ValueError, match="no measured round trip"):
        LatencyModel.from_bag(bag, M)


def test_starved_percentage_is_of_the_drive_ticks_not_of_the_recorded_states():
    """A recorder that kept only every 10th drive state: the starved counter (cumulative since the
    drive started) rose by 150 over 990 drive ticks, 100 states in the bag. The share is 150 / 990,
    not 150 / 100 (the report once printed '170.453 % of 3689 ticks')."""
    ticks = np.arange(0, 1000, 10, dtype=np.int64)
    n = len(ticks)
    starved = 40 + (150 * (ticks - ticks[0]) // (ticks[-1] - ticks[0]))   # 40 before the recording
    run = RunData(M, {rc.DRIVE_STATE.name: n}, ds_t=ticks / 1e3, ds_tick=ticks,
                  ds_late=np.zeros(n, np.int64), ds_starved=starved.astype(np.int64),
                  ds_source=np.ones(n, np.int64), ds_round_trip_us=np.full(n, 700, np.int64),
                  ds_margin_us=np.full(n, 300, np.int64), ds_status=np.zeros(n, np.int64))
    s = _clean(compute_summary(run, 20.0, 350.0, "b", "corhda"))
    md = format_markdown(s)
    assert "(15.152 % of 990 drive ticks; 100 drive states in the bag)" in md, md
    dr = s["drive"]
    assert dr["n_samples"] == 100 and dr["ticks_missing_in_bag"] == 891
    assert dr["starved_ticks"] == {"total": 190, "during_recording": 150}
    assert dr["drive_ticks_during_recording"] == 990
    assert dr["starved_pct_during_recording"] == pytest.approx(100.0 * 150 / 990)


def test_the_recording_section_names_where_missing_ticks_went(tmp_path):
    from types import SimpleNamespace

    from corhda_bag.bag import RECORDING_FILE, recording_counts
    from corhda_eval.report import TOPICS, recording_section

    run = SimpleNamespace(ds_state_tick=np.r_[0:50, 60:100], lc_tick=np.arange(100), st_tick=np.r_[0:30, 40:100],
                          gt_tick=None, ds_tick=np.arange(100), ds_topic=TOPICS["drive_record"])
    assert recording_counts(tmp_path) is None
    (tmp_path / RECORDING_FILE).write_text(json.dumps({"counts": {TOPICS["drive_state"]: 90}}))
    sec = recording_section(run, recording_counts(tmp_path))
    assert set(sec) == {"drive_state", "load_cells", "status", "drive_record"}
    assert sec["drive_record"]["where"] == "nothing lost"
    assert sec["drive_state"]["ticks_missing"] == 10 and sec["drive_state"]["where"].startswith("recorder side")
    assert sec["load_cells"]["where"] == "nothing lost"
    # status rows: the controller publishes none for a tick it filled without answering a drive state,
    # so its diagnostics' filled_ticks tell those from recorder losses (none in the bag: unknown)
    assert sec["status"]["ticks_missing"] == 10 and sec["status"]["where"].startswith("unknown: the controller")
    run.ctrl_filled_ticks = 10
    sec = recording_section(run, recording_counts(tmp_path))["status"]
    assert sec["where"].startswith("not published: 10 ticks the controller filled") and sec["not_published"] == 10
    run.ctrl_filled_ticks = 4
    sec = recording_section(run, recording_counts(tmp_path))["status"]
    assert sec["where"].startswith("6 recorder side") and "1000 messages" in sec["where"]
    assert sec["where"].endswith("4 not published (ticks the controller filled without answering a drive state: "
                                 "no status row)") and sec["not_published"] == 4
    assert recording_section(run, None)["status"]["where"].startswith("6 unknown")


def test_the_controllers_filled_ticks_are_read_from_its_diagnostics():
    from types import SimpleNamespace as NS

    from corhda_eval.report import controller_filled_ticks

    def arr(*statuses):
        return NS(status=[NS(values=[NS(key=k, value=v) for k, v in st.items()]) for st in statuses])
    hw_sim = {"starved_ticks": "3", "late_commands": "0"}
    ctrl = {"tick": "10", "lookahead_ticks": "10", "filled_ticks": "7"}
    assert controller_filled_ticks([]) is None and controller_filled_ticks([arr(hw_sim)]) is None
    assert controller_filled_ticks([arr(hw_sim, ctrl), arr({**ctrl, "filled_ticks": "12"}),
                                    arr({**ctrl, "filled_ticks": "junk"})]) == 12


# --------------------------------------------------------------------------- the per-cycle FE plot

CYCLES = ((11, 100, (0, 1)), (12, 350, (2, 3)), (13, 600, (0, 1)))   # (plan id, first EXECUTING tick, FC cables)
CYCLE_TICKS = 200


def _cycles_bag(path, store, executing: bool = True):
    """Controller status only: three pick cycles of 200 ticks (HOLD between), each preceded by 5 rows
    of its plan still in HOLD (its plan id taken before it executes), FC cables per cycle; FE_set
    a ramp from the cycle's start, FE_act 3 counts above it."""
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    n_ticks = 900
    state, pid, mode = np.full(n_ticks, 2), np.zeros(n_ticks, np.int64), np.zeros((n_ticks, M), np.uint8)
    fe_set = np.full((n_ticks, M), 500.0)
    for p, k0, fc in CYCLES:
        pid[k0 - 5:k0 + CYCLE_TICKS] = p
        if executing:
            state[k0:k0 + CYCLE_TICKS] = 3
        mode[k0 + 20:k0 + 180, list(fc)] = 1
        fe_set[k0:k0 + CYCLE_TICKS, list(fc)] = 500.0 + 10.0 * np.arange(CYCLE_TICKS)[:, None]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection(rc.CONTROLLER_STATUS.name, rc.CONTROLLER_STATUS.type_name, typestore=store)
        for k0 in range(0, n_ticks, BATCH):
            ks = slice(k0, k0 + BATCH)
            ns = T0_NS + k0 * 1_000_000
            msg = T[rc.CONTROLLER_STATUS.type_name](
                header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=rc.FIXED_FRAME),
                controller="hce", first_tick=k0, num_ticks=BATCH, lookahead_ticks=0, num_cables=M,
                state=int(state[k0]), active_plan_id=int(pid[k0]), queued_plans=0, reference_pose=np.zeros(6),
                faults=[], row_state=state[ks].astype(np.uint8), plan_id=pid[ks].astype(np.uint64),
                plan_sample=np.zeros(BATCH, np.uint32), integral_gain=np.zeros(BATCH), mode=mode[ks].ravel(),
                blend_h=mode[ks].ravel().astype(float), fe_set_counts=fe_set[ks].ravel(),
                fe_actual_counts=(fe_set[ks] + 3.0).ravel().astype(np.int32),
                desired_tension_n=np.zeros(M * BATCH), estimated_tension_n=np.zeros(M * BATCH),
                delta_theta_counts=np.zeros(M * BATCH))
            w.write(conn, ns, store.serialize_cdr(msg, rc.CONTROLLER_STATUS.type_name))
    return path


def test_fe_per_cycle_plot_overlays_the_cycles_from_their_executing_start(tmp_path, monkeypatch):
    from corhda_eval import plots
    from corhda_eval.report import STATE_EXECUTING, load_run

    bag = _cycles_bag(tmp_path / "cycles", cb.typestore())
    run = load_run(bag, M)
    cycles = plots.pick_cycles(run.st_plan_id, run.st_state, STATE_EXECUTING)
    # one cycle per plan, in start order, each from its first EXECUTING row (not its first row)
    assert [p for p, _r in cycles] == [11, 12, 13]
    assert [int(run.st_tick[r[0]]) for _p, r in cycles] == [k0 for _p, k0, _fc in CYCLES]
    assert all(len(r) == CYCLE_TICKS for _p, r in cycles)
    rep = write_report(bag, tmp_path / "out")
    names = [p.split("/")[-1] for p in rep.summary["plots"]]
    assert "fe_cycles.png" in names and "- fe_cycles.png" in (rep.out_dir / "summary.md").read_text()
    data = (rep.out_dir / "fe_cycles.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    # the panels: the four cables force-controlled in some cycle, each cycle on the time from its start
    import matplotlib.pyplot as plt

    drawn = []          # the figure, kept instead of saved
    monkeypatch.setattr(plots, "_save", lambda fig, path: drawn.append(fig) or path)
    plots.plot_fe_cycles(tmp_path / "x.png", run.st_t, run.st_fe_set, run.st_fe_act, run.st_mode == 1, cycles)
    panels = [ax for ax in drawn[-1].axes if ax.get_visible()]
    assert [ax.get_title().split(":")[0] for ax in panels] == ["cable 1", "cable 2", "cable 3", "cable 4"]
    assert all("rms 3, max 3 counts" in ax.get_title() for ax in panels), [ax.get_title() for ax in panels]
    lines = panels[0].get_lines()          # cable 1: cycles 11 and 13, set and actual each
    assert len(lines) == 4
    for ln in lines:
        x = ln.get_xdata()
        assert x[0] == 0.0 and x[-1] == pytest.approx((CYCLE_TICKS - 1) * 1e-3)
    np.testing.assert_allclose(lines[0].get_ydata(), lines[2].get_ydata())   # aligned: the same ramp
    plt.close(drawn[-1])


def test_fe_per_cycle_plot_skipped_by_name(tmp_path):
    bag = _cycles_bag(tmp_path / "held", cb.typestore(), executing=False)
    rep = write_report(bag, tmp_path / "out")
    assert "fe_cycles.png" not in [p.split("/")[-1] for p in rep.summary["plots"]]
    assert "fe_cycles.png: no pick cycle in /corhda/controller/status (no row of an EXECUTING plan)" in \
        rep.summary["plots_skipped"], rep.summary["plots_skipped"]
    assert "_skipped fe_cycles.png: no pick cycle" in (rep.out_dir / "summary.md").read_text()
