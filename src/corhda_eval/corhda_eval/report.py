"""`corhda report BAG`: thesis indices and cycle metrics of a recorded run, with plots.

Reads the bag once (corhda_bag.bag.read_messages), turns the topics into arrays
(RunData), computes the metrics (corhda_eval.metrics) and writes summary.md, summary.json
and PNG plots (corhda_eval.plots) into the output directory (default: <bag>_report next
to the bag). A topic missing from the bag only disables the sections that need it; those
sections say which topic is missing.

Sources: actual tensions = /corhda/sim/load_cells (measured at the EE attachment, like the
CORHDA EE-2 load cells); desired tensions, FE set/actual, h, modes = /corhda/controller/status;
EE truth = /corhda/sim/ground_truth; planned poses = /corhda/plan; cycles = /corhda/plan_status;
late ticks = /corhda/drive/state.

Assumptions (also in docs/bags_and_reports.md):
- Time axis: header stamps when every topic used carries non-zero stamps, else the bag's
  receive timestamps for all topics (one consistent base); t = 0 at the first sample.
- id1/id2 pair each ControllerStatus sample (100 Hz) with the LoadCells sample of the same tick
  (exact tick match), so n_s is the number of status samples; id3/id4/id5, minimum tension and
  time below f_min use every load-cell sample (1 kHz).
- Windows: "executing" = controller state EXECUTING, "active" = any state but DISABLED/FAULT
  (state of a load-cell sample = the last status at or before its tick), "all" = every sample.
- f_min / f_max of Eqs. 5.3-5.5 are the robot description's tension.f_min_n / f_max_n
  (the true slack limit, not the force distribution's f'_min).
- EE position error = |planned position of the active plan sample - ground-truth position| at the
  status ticks while EXECUTING (plan_sample indexes the plan's chunks concatenated in order).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from corhda_bag.bag import BagError, info, read_messages, recording_counts
from corhda_drive.drive_io import COMMAND_APPLIED as DRIVE_COMMAND_APPLIED
from corhda_drive.drive_io import COMMAND_HELD as DRIVE_COMMAND_HELD
from corhda_drive.drive_io import COMMAND_STOPPING as DRIVE_COMMAND_STOPPING
from corhda_drive.drive_io import STATUS_QUICK_STOP as DRIVE_STATUS_QUICK_STOP
from corhda_ros import ros_contract as rc
from corhda_ros.msg_conv import (
    MessageError,
    controller_status_from_msg,
    ground_truth_from_msg,
    load_cells_from_msg,
)

from . import metrics as mt

PERIOD_S = 1e-3          # the drive cycle of the batched topics' rows (DriveState ticks)

# ControllerStatus constants (corhda_msgs/msg/ControllerStatus.msg)
STATE_DISABLED, STATE_EXECUTING, STATE_FAULT = 0, 3, 5
MODE_FORCE = 1
STATE_NAMES = ("DISABLED", "TENSIONING", "HOLD", "EXECUTING", "STOPPING", "FAULT")

TOPICS = {
    "load_cells": rc.LOAD_CELLS.name,
    "status": rc.CONTROLLER_STATUS.name,
    "ground_truth": rc.GROUND_TRUTH.name,
    "plan": rc.PLAN.name,
    "force_plan": rc.FORCE_PLAN.name,
    "plan_status": rc.PLAN_STATUS.name,
    "drive_state": rc.DRIVE_STATE.name,
    "drive_record": rc.DRIVE_RECORD.name,
}


class ReportError(RuntimeError):
    pass


# --------------------------------------------------------------------------- extraction

@dataclass
class RunData:
    """A run as arrays; t_* in s from the first sample, per-cable arrays (N, m) with NaN rows
    where a message had the wrong number of entries."""

    m: int
    topic_counts: dict[str, int]
    time_base: str = "header"
    lc_t: np.ndarray | None = None
    lc_tick: np.ndarray | None = None
    lc_tension: np.ndarray | None = None
    st_t: np.ndarray | None = None
    st_tick: np.ndarray | None = None
    st_state: np.ndarray | None = None
    st_plan_id: np.ndarray | None = None
    st_plan_sample: np.ndarray | None = None
    st_mode: np.ndarray | None = None
    st_h: np.ndarray | None = None
    st_fe_set: np.ndarray | None = None
    st_fe_act: np.ndarray | None = None
    st_desired: np.ndarray | None = None
    gt_t: np.ndarray | None = None
    gt_tick: np.ndarray | None = None
    gt_pose: np.ndarray | None = None
    gt_tension: np.ndarray | None = None        # noise-free tensions (N, m)
    plans: dict[int, np.ndarray] = field(default_factory=dict)
    force_plans: list[dict] = field(default_factory=list)
    ps_t: np.ndarray | None = None
    ps_plan_id: np.ndarray | None = None
    ps_status: np.ndarray | None = None
    ps_reasons: list[str] = field(default_factory=list)
    ds_t: np.ndarray | None = None
    ds_tick: np.ndarray | None = None
    ds_late: np.ndarray | None = None
    ds_starved: np.ndarray | None = None
    ds_source: np.ndarray | None = None          # DriveState.COMMAND_* per tick
    ds_round_trip_us: np.ndarray | None = None
    ds_topic: str = ""                          # where the ds_* rows come from (the drive record first)
    ds_state_tick: np.ndarray | None = None     # the ticks of the 1 kHz drive states in the bag
    ds_margin_us: np.ndarray | None = None
    ds_status: np.ndarray | None = None          # OR of the drives' status words per tick
    bad_rows: dict[str, int] = field(default_factory=dict)
    # the controller's filled_ticks (its diagnostics, the largest in the bag): ticks it commanded
    # without answering a drive state, for which it publishes no status row; None: not in the bag
    ctrl_filled_ticks: int | None = None


def _stamp_ns(msg) -> int:
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def _rows(values: list, m: int, dtype=float) -> tuple[np.ndarray, int]:
    """Stack per-cable arrays into (N, m); rows of the wrong length become NaN."""
    out = np.full((len(values), m), np.nan)
    bad = 0
    for k, v in enumerate(values):
        v = np.asarray(v)
        if v.shape == (m,):
            out[k] = v
        else:
            bad += 1
    return out, bad


def load_run(bag: str | Path, num_cables: int) -> RunData:
    """Read the report's topics from a bag into arrays (one pass)."""
    bi = info(bag)
    present = {t.name: t.count for t in bi.topics}
    wanted = [t for t in TOPICS.values() if present.get(t, 0) > 0]
    raw: dict[str, list] = {t: [] for t in wanted}
    if wanted:
        for topic, ts, msg in read_messages(bag, wanted):
            raw[topic].append((ts, msg))
    run = RunData(num_cables, {t: len(v) for t, v in raw.items()})
    if present.get(rc.DIAGNOSTICS.name, 0):
        run.ctrl_filled_ticks = controller_filled_ticks(
            msg for _topic, _ts, msg in read_messages(bag, [rc.DIAGNOSTICS.name]))
    stamped = [t for t in raw if raw[t] and hasattr(raw[t][0][1], "header")]
    header_ok = all(all(_stamp_ns(m) > 0 for _, m in raw[t]) for t in stamped)
    run.time_base = "header" if header_ok else "bag"

    def times(topic: str) -> np.ndarray:
        return np.array([_stamp_ns(m) if header_ok else ts for ts, m in raw[topic]], dtype=np.int64)

    all_t = [times(t) for t in stamped if raw[t]]
    t0 = min(int(a.min()) for a in all_t) if all_t else 0

    def rel(topic: str) -> np.ndarray:
        return (times(topic) - t0) / 1e9

    m = num_cables
    period_ns = int(round(PERIOD_S * 1e9))

    def batched(topic: str, unpack) -> tuple[list, np.ndarray, int]:
        """Unpack a batched topic: (batches, per-row times [s], malformed messages)."""
        out, times_s, bad = [], [], 0
        for (_ts, msg), t_msg in zip(raw[topic], times(topic), strict=True):
            try:
                b = unpack(msg, m)
            except MessageError:
                bad += 1
                continue
            out.append(b)
            times_s.append((t_msg - t0 + np.arange(len(b.ticks), dtype=np.int64) * period_ns) / 1e9)
        return out, (np.concatenate(times_s) if times_s else np.zeros(0)), bad

    if raw.get(TOPICS["load_cells"]):
        lcs, run.lc_t, run.bad_rows["load_cells"] = batched(TOPICS["load_cells"], load_cells_from_msg)
        run.lc_tick = np.concatenate([b.ticks for b in lcs]) if lcs else np.zeros(0, np.int64)
        run.lc_tension = np.concatenate([b.tension_n for b in lcs]) if lcs else np.zeros((0, m))
    if raw.get(TOPICS["status"]):
        sts, run.st_t, run.bad_rows["status"] = batched(TOPICS["status"], controller_status_from_msg)
        if sts:
            rows = {f: np.concatenate([b.rows[f] for b in sts]) for f in sts[0].rows}
            run.st_tick = np.concatenate([b.ticks for b in sts])
            run.st_state = rows["row_state"].astype(np.int64)
            run.st_plan_id = rows["plan_id"].astype(np.int64)
            run.st_plan_sample = rows["plan_sample"].astype(np.int64)
            run.st_mode = rows["mode"].astype(float)
            run.st_h = rows["blend_h"]
            run.st_fe_set = rows["fe_set_counts"]
            run.st_desired = rows["desired_tension_n"]
            # a row's FE was measured `lookahead` ticks before the tick its reference is for: align
            # FE_act with the FE_set of the same drive tick (NaN where that row is not in the bag)
            measured = np.concatenate([b.ticks - b.lookahead_ticks for b in sts])
            idx, ok = _match_ticks(measured, run.st_tick)
            run.st_fe_act = np.where(ok[:, None], rows["fe_actual_counts"][idx].astype(float), np.nan)
    if raw.get(TOPICS["ground_truth"]):
        gts, run.gt_t, run.bad_rows["ground_truth"] = batched(TOPICS["ground_truth"], ground_truth_from_msg)
        run.gt_tick = np.concatenate([b.ticks for b in gts]) if gts else np.zeros(0, np.int64)
        run.gt_pose = np.concatenate([b.pose for b in gts]) if gts else np.zeros((0, 6))
        run.gt_tension = np.concatenate([b.true_tension_n for b in gts]) if gts else np.zeros((0, m))
    chunks: dict[int, list] = {}
    for _, x in raw.get(TOPICS["plan"], []):
        pose = np.asarray(x.pose, float)
        if pose.size == 6 * int(x.num_samples):
            chunks.setdefault(int(x.plan_id), []).append((int(x.chunk_index), pose.reshape(-1, 6)))
    run.plans = {pid: np.concatenate([p for _, p in sorted(c, key=lambda c: c[0])]) for pid, c in chunks.items()}
    for _, x in raw.get(TOPICS["force_plan"], []):
        mn = np.asarray(x.margin_min_n, float)
        run.force_plans.append({"plan_id": int(x.plan_id), "feasible": bool(x.feasible), "reason": x.reason,
                                "min_margin_n": float(mn.min()) if mn.size else None})
    ps = raw.get(TOPICS["plan_status"])
    if ps:
        run.ps_t = rel(TOPICS["plan_status"])
        run.ps_plan_id = np.array([x.plan_id for _, x in ps], np.int64)
        run.ps_status = np.array([x.status for _, x in ps], np.int64)
        run.ps_reasons = [x.reason for _, x in ps]
    ds = raw.get(TOPICS["drive_state"])
    if ds:
        run.ds_state_tick = np.array([x.tick for _, x in ds], np.int64)
    rec = raw.get(TOPICS["drive_record"])
    if rec:         # the drive side's batched record: every cycle, where the 1 kHz states may miss some
        cols: dict[str, list] = {k: [] for k in ("tick", "t", "late", "starved", "source", "rtt", "margin", "status")}
        for (_ts, x), t_msg in zip(rec, times(TOPICS["drive_record"]), strict=True):
            n = int(x.num_ticks)
            if int(x.num_cables) != m or len(x.command_source) != n or len(x.status_word) != n * m:
                run.bad_rows["drive_record"] = run.bad_rows.get("drive_record", 0) + 1
                continue
            cols["tick"].append(int(x.first_tick) + np.arange(n, dtype=np.int64))
            cols["t"].append((t_msg - t0 + np.arange(n, dtype=np.int64) * period_ns) / 1e9)
            cols["late"].append(np.asarray(x.late_commands, np.int64))
            cols["starved"].append(np.asarray(x.starved_ticks, np.int64))
            cols["source"].append(np.asarray(x.command_source, np.int64))
            cols["rtt"].append(np.asarray(x.command_round_trip_us, np.int64))
            cols["margin"].append(np.asarray(x.command_margin_us, np.int64))
            cols["status"].append(np.bitwise_or.reduce(np.asarray(x.status_word, np.int64).reshape(n, m), axis=1))
        if cols["tick"]:
            c = {k: np.concatenate(v) for k, v in cols.items()}
            run.ds_topic, run.ds_tick, run.ds_t = TOPICS["drive_record"], c["tick"], c["t"]
            run.ds_late, run.ds_starved, run.ds_source = c["late"], c["starved"], c["source"]
            run.ds_round_trip_us, run.ds_margin_us, run.ds_status = c["rtt"], c["margin"], c["status"]
            return run
    if ds:
        run.ds_topic = TOPICS["drive_state"]
        run.ds_t, run.ds_tick = rel(TOPICS["drive_state"]), run.ds_state_tick
        run.ds_late = np.array([x.late_commands for _, x in ds], np.int64)
        run.ds_starved = np.array([x.starved_ticks for _, x in ds], np.int64)
        run.ds_source = np.array([x.command_source for _, x in ds], np.int64)
        run.ds_round_trip_us = np.array([x.command_round_trip_us for _, x in ds], np.int64)
        run.ds_margin_us = np.array([x.command_margin_us for _, x in ds], np.int64)
        run.ds_status = np.array([np.bitwise_or.reduce(np.asarray(x.status_word, np.int64)) if len(x.status_word)
                                  else 0 for _, x in ds], np.int64)
    return run


# --------------------------------------------------------------------------- metrics

def _missing(*keys: str) -> str:
    return "needs " + ", ".join(TOPICS[k] for k in keys) + " (not in the bag)"


def _held_state(run: RunData) -> np.ndarray:
    """Controller state of each load-cell sample: the last status at or before its tick (-1: none yet)."""
    order = np.argsort(run.st_tick, kind="stable")
    ticks, states = run.st_tick[order], run.st_state[order]
    k = np.searchsorted(ticks, run.lc_tick, side="right") - 1
    return np.where(k >= 0, states[np.clip(k, 0, None)], -1)


def _match_ticks(src_tick: np.ndarray, dst_tick: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each dst tick: index into src with the same tick, and whether it exists."""
    order = np.argsort(src_tick, kind="stable")
    s = src_tick[order]
    k = np.clip(np.searchsorted(s, dst_tick), 0, max(len(s) - 1, 0))
    ok = (s[k] == dst_tick) if len(s) else np.zeros(len(dst_tick), bool)
    return order[k], ok


def _per_cable(values: dict[str, np.ndarray], m: int) -> list[dict]:
    return [{"cable": i + 1, **{k: _num(v[i]) for k, v in values.items()}} for i in range(m)]


def _num(x):
    if isinstance(x, (np.integer, int)):
        return int(x)
    x = float(x)
    return None if math.isnan(x) or math.isinf(x) else x


def tension_section(run: RunData, f_min: float, f_max: float) -> dict:
    if run.lc_tension is None:
        return {"unavailable": _missing("load_cells")}
    windows: dict[str, np.ndarray] = {"all": np.ones(len(run.lc_t), bool)}
    if run.st_state is not None:
        held = _held_state(run)
        windows["active"] = (held >= 0) & (held != STATE_DISABLED) & (held != STATE_FAULT)
        windows["executing"] = held == STATE_EXECUTING
    st_windows: dict[str, np.ndarray] = {}
    if run.st_desired is not None:
        idx, ok = _match_ticks(run.lc_tick, run.st_tick)
        f_act_st = np.where(ok[:, None], run.lc_tension[idx], np.nan)
        st_windows = {"all": ok, "active": ok & (run.st_state != STATE_DISABLED) & (run.st_state != STATE_FAULT),
                      "executing": ok & (run.st_state == STATE_EXECUTING)}
    out: dict = {"source": TOPICS["load_cells"], "f_min_n": f_min, "f_max_n": f_max, "windows": {}}
    if run.st_desired is None:
        out["desired"] = "id1/id2 " + _missing("status")
    for name, win in windows.items():
        f = np.where(win[:, None], run.lc_tension, np.nan)
        if not win.any():
            out["windows"][name] = {"n_samples": 0, "note": "no sample in this window"}
            continue
        id3, id4, id5, nb, na, n = mt.limit_indices(f, f_min, f_max)
        vals = {"id3_pct": id3, "id4_n": id4, "id5_n": id5, "n_below_f_min": nb, "n_above_f_max": na,
                "min_tension_n": mt.min_tension(f), "time_below_f_min_s": mt.time_below(run.lc_t, f, f_min)}
        n_des = 0
        id1 = id2 = np.full(run.m, np.nan)   # no desired tensions: like the thesis' IKC/NC columns
        if name in st_windows:
            sw = st_windows[name]
            id1, id2, nd = mt.force_error_indices(np.where(sw[:, None], f_act_st, np.nan),
                                                  np.where(sw[:, None], run.st_desired, np.nan))
            n_des = int(nd.max()) if nd.size else 0
        vals = {"id1_n": id1, "id2_pct": id2, **vals}
        span = run.lc_t[win]
        out["windows"][name] = {"n_samples": int(win.sum()), "n_samples_desired": n_des,
                                "duration_s": float(mt.sample_durations(run.lc_t)[win].sum()),
                                "span_s": [float(span.min()), float(span.max())],
                                "per_cable": _per_cable(vals, run.m)}
    return out


def fe_section(run: RunData) -> dict:
    if run.st_fe_set is None:
        return {"unavailable": _missing("status")}
    force = run.st_mode == MODE_FORCE
    fe = mt.fe_tracking(run.st_fe_set, run.st_fe_act, force)
    cables = [i + 1 for i in range(run.m) if fe.n_samples[i] > 0]
    return {"source": TOPICS["status"], "force_controlled_cables": cables,
            "per_cable": _per_cable({"n_samples_force": fe.n_samples, "mean_abs_counts": fe.mean_abs,
                                     "max_abs_counts": fe.max_abs}, run.m)}


def ee_section(run: RunData) -> tuple[dict, np.ndarray | None, np.ndarray | None]:
    if run.gt_pose is None:
        return {"unavailable": _missing("ground_truth")}, None, None
    out: dict = {"source": TOPICS["ground_truth"], "n_samples": int(len(run.gt_t))}
    if run.gt_tension is not None and len(run.gt_tension):
        true_min = {"all": run.gt_tension.min(axis=0)}
        if run.st_state is not None:
            idx, ok = _match_ticks(run.st_tick, run.gt_tick)
            executing = ok & (run.st_state[idx] == STATE_EXECUTING)
            if np.any(executing):
                true_min["executing"] = run.gt_tension[executing].min(axis=0)
        out["true_tension_min_n"] = {w: [_num(v) for v in vals] for w, vals in true_min.items()}
    need = [k for k, v in (("status", run.st_state), ("plan", run.plans or None)) if v is None]
    if need:
        out["position_error"] = "position error " + _missing(*need)
        return out, None, None
    idx, ok = _match_ticks(run.gt_tick, run.st_tick)
    t_err, err = [], []
    for k in np.flatnonzero(ok & (run.st_state == STATE_EXECUTING)):
        plan = run.plans.get(int(run.st_plan_id[k]))
        s = int(run.st_plan_sample[k])
        if plan is not None and 0 <= s < len(plan):
            t_err.append(run.st_t[k])
            err.append(mt.position_error_mm(plan[s:s + 1, :3], run.gt_pose[idx[k]:idx[k] + 1, :3])[0])
    out["position_error_mm"] = mt.error_stats(err)
    out["position_error_mm"] = {k: _num(v) for k, v in out["position_error_mm"].items()}
    if not err:
        out["position_error"] = "no EXECUTING status sample with a known plan and a ground-truth sample of its tick"
    return out, np.asarray(t_err), np.asarray(err)


def cycle_section(run: RunData) -> dict:
    out: dict = {"plans": len(run.plans)}
    if run.force_plans:
        infeasible = [fp for fp in run.force_plans if not fp["feasible"]]
        margins = [fp["min_margin_n"] for fp in run.force_plans if fp["min_margin_n"] is not None]
        out["force_plans"] = {"n": len(run.force_plans), "infeasible": len(infeasible),
                              "min_margin_n": min(margins) if margins else None}
    if run.ps_status is None:
        out["unavailable"] = "cycle times " + _missing("plan_status")
        return out
    cs = mt.cycle_stats(run.ps_plan_id, run.ps_status, run.ps_t)
    reasons = sorted({r for r, s in zip(run.ps_reasons, run.ps_status, strict=True)
                      if s in (mt.REJECTED, mt.ABORTED) and r})
    out.update({"accepted": cs.n_accepted, "rejected": cs.n_rejected, "done": cs.n_done,
                "aborted": cs.n_aborted, "picks_per_min": _num(cs.picks_per_min),
                "cycle_time_s": {"mean": _num(cs.mean_s), "min": _num(cs.min_s), "max": _num(cs.max_s)},
                "cycle_s_by_plan": {str(k): v for k, v in sorted(cs.cycle_s.items())},
                "reject_abort_reasons": reasons[:20]})
    return out


def drive_section(run: RunData) -> dict:
    if run.ds_late is None:
        return {"unavailable": f"late ticks needs {TOPICS['drive_record']} or {TOPICS['drive_state']} (not in the bag)"}
    out = {"source": run.ds_topic or TOPICS["drive_state"], "n_samples": int(len(run.ds_tick)),
           "late_commands": mt.late_ticks(run.ds_late), "ticks_missing_in_bag": mt.missing_ticks(run.ds_tick)}
    if run.ds_starved is not None:
        out["starved_ticks"] = mt.late_ticks(run.ds_starved)
        # DriveState.starved_ticks counts the cycles completed before its tick, so the counter's
        # increase between the first and the last recorded state covers the drive cycles
        # tick_first .. tick_last - 1: the run's drive ticks during the recording, however many of
        # their states the bag holds (n_samples can be far smaller when the recorder dropped states)
        drive_ticks = int(run.ds_tick[-1] - run.ds_tick[0]) if len(run.ds_tick) else 0
        out["drive_ticks_during_recording"] = drive_ticks
        out["starved_pct_during_recording"] = (100.0 * out["starved_ticks"]["during_recording"] / drive_ticks
                                               if drive_ticks > 0 else math.nan)
        applied = run.ds_source == DRIVE_COMMAND_APPLIED
        out["command_round_trip_us"] = mt.percentiles(run.ds_round_trip_us[applied])
        out["command_margin_us"] = mt.percentiles(run.ds_margin_us[applied])
        out["quick_stop_ticks"] = int(np.count_nonzero(run.ds_status & DRIVE_STATUS_QUICK_STOP))
        # the drive side's own stop: ticks braking along the drive path, then holding at rest
        out["stopping_along_path_ticks"] = int(np.count_nonzero(run.ds_source == DRIVE_COMMAND_STOPPING))
        out["stop_held_ticks"] = int(np.count_nonzero(run.ds_source == DRIVE_COMMAND_HELD))
    return out


def _writer_depth(topic: str) -> int:
    spec = rc.spec_for(topic)
    return int(max(spec.depth, spec.writer_depth or 0)) if spec is not None else 0


def controller_filled_ticks(diagnostics) -> int | None:
    """The largest ``filled_ticks`` of the controller's status in DiagnosticArray messages (the
    status that has ``filled_ticks`` and ``lookahead_ticks``); None when there is none."""
    best = None
    for arr in diagnostics:
        for st in arr.status:
            values = {kv.key: kv.value for kv in st.values}
            if "filled_ticks" in values and "lookahead_ticks" in values:
                try:
                    n = int(values["filled_ticks"])
                except ValueError:
                    continue
                best = n if best is None else max(best, n)
    return best


def recording_section(run: RunData, recorded: dict[str, int] | None) -> dict:
    """Per tick-indexed stream: ticks in the bag, ticks missing between its first and last, and where
    they went. ``recorded``: the recorder's record (bag.recording_counts; None: the bag has none)."""
    streams = {"drive_state": run.ds_state_tick, "load_cells": run.lc_tick, "status": run.st_tick,
               "ground_truth": run.gt_tick,
               "drive_record": run.ds_tick if run.ds_topic == TOPICS["drive_record"] else None}
    out: dict[str, dict] = {}
    for key, ticks in streams.items():
        if ticks is None or len(ticks) == 0:
            continue
        topic = TOPICS[key]
        missing = mt.missing_ticks(ticks)
        filled = getattr(run, "ctrl_filled_ticks", None) if key == "status" else None
        unpublished = min(missing, filled) if filled is not None else 0
        if missing == 0:
            where = "nothing lost"
        elif key == "status" and filled is None:
            where = ("unknown: the controller publishes no row for a tick it filled without answering a drive "
                     "state, and its diagnostics (filled_ticks) are not in this bag")
        elif unpublished == missing:
            where = (f"not published: {unpublished} ticks the controller filled without answering a drive state "
                     "(the gap fill publishes no status row; its diagnostics' filled_ticks)")
        elif recorded is None:
            where = "unknown: no recorder's record in the bag (corhda_recording.json)"
        else:
            # hw_sim and the controller publish one message per tick (batched: per 10); a drive side
            # that drops a state on purpose (fault injection drop_states) counts it in its diagnostics
            where = ("recorder side: published (one per tick) but not recorded; the publishers keep "
                     f"{_writer_depth(topic)} messages for a stalled recorder")
        if unpublished and unpublished < missing:
            where = (f"{missing - unpublished} " + where + f"; {unpublished} not published (ticks the controller "
                     "filled without answering a drive state: no status row)")
        out[key] = {"topic": topic, "ticks_in_bag": int(np.unique(ticks).size), "ticks_missing": missing,
                    "where": where}
        if key == "status":
            out[key]["not_published"] = int(unpublished)
    return out


def compute_summary(run: RunData, f_min: float, f_max: float, bag: str = "", robot: str = "",
                    recorded: dict[str, int] | None = None) -> dict:
    ee, _, _ = ee_section(run)
    return {"bag": bag, "robot": robot, "num_cables": run.m, "time_base": run.time_base,
            "topics": dict(run.topic_counts), "rows_with_wrong_cable_count": dict(run.bad_rows),
            "tensions": tension_section(run, f_min, f_max), "fe_tracking": fe_section(run), "ee": ee,
            "cycles": cycle_section(run), "drive": drive_section(run), "recording": recording_section(run, recorded)}


# --------------------------------------------------------------------------- output

def _plots(run: RunData, out_dir: Path, f_min: float, f_max: float) -> tuple[list[str], list[str]]:
    from . import plots

    files, skipped = [], []
    if run.lc_tension is not None:
        files.append(plots.plot_tensions(out_dir / "tensions.png", run.lc_t, run.lc_tension, f_min, f_max,
                                         run.st_t, run.st_desired))
    else:
        skipped.append(f"tensions.png: {_missing('load_cells')}")
    if run.st_fe_set is not None:
        files.append(plots.plot_fe(out_dir / "fe_tracking.png", run.st_t, run.st_fe_set, run.st_fe_act,
                                   run.st_mode == MODE_FORCE))
        files.append(plots.plot_modes(out_dir / "modes.png", run.st_t, run.st_h,
                                      np.nan_to_num(run.st_mode, nan=0).astype(int), run.st_state))
    else:
        skipped.append(f"fe_tracking.png, modes.png: {_missing('status')}")
    # one pick cycle at a glance: every cycle overlaid from its EXECUTING start, per force-controlled cable
    if run.st_fe_set is None:
        skipped.append(f"fe_cycles.png: {_missing('status')}")
    else:
        cycles = plots.pick_cycles(run.st_plan_id, run.st_state, STATE_EXECUTING)
        force = run.st_mode == MODE_FORCE
        if not cycles:
            skipped.append(f"fe_cycles.png: no pick cycle in {TOPICS['status']} (no row of an EXECUTING plan)")
        elif not any(force[rows].any() for _p, rows in cycles):
            skipped.append("fe_cycles.png: no cable was force-controlled (MODE_FORCE) in a pick cycle")
        else:
            files.append(plots.plot_fe_cycles(out_dir / "fe_cycles.png", run.st_t, run.st_fe_set, run.st_fe_act,
                                              force, cycles))
    if run.gt_pose is not None:
        _, t_err, err = ee_section(run)
        planned = np.concatenate(list(run.plans.values()))[:, :3] if run.plans else None
        files.append(plots.plot_ee(out_dir / "ee.png", run.gt_t, run.gt_pose[:, :3], t_err, err, planned))
    else:
        skipped.append(f"ee.png: {_missing('ground_truth')}")
    return [str(f) for f in files], skipped


def _fmt(x, nd: int = 2) -> str:
    if x is None:
        return "-"
    if isinstance(x, int):
        return str(x)
    return f"{x:.{nd}f}"


def format_markdown(s: dict) -> str:
    lines = [f"# CORHDA run report: {s['bag']}", "",
             f"robot `{s['robot']}`, {s['num_cables']} cables, time base: {s['time_base']} stamps", ""]
    ten = s["tensions"]
    lines.append("## Cable tensions (Eqs. 5.1-5.5)")
    if "unavailable" in ten:
        lines += ["", f"_{ten['unavailable']}_", ""]
    else:
        lines += ["", f"f_min = {ten['f_min_n']:g} N, f_max = {ten['f_max_n']:g} N, actual = {ten['source']}"]
        if "desired" in ten:
            lines.append(f"_{ten['desired']}_")
        for name, w in ten["windows"].items():
            lines += ["", f"### window `{name}`: {w['n_samples']} samples"
                      + (f", {w.get('duration_s', 0):.2f} s" if w["n_samples"] else "")]
            if not w["n_samples"]:
                lines.append(f"_{w.get('note', '')}_")
                continue
            lines += ["", "| cable | id1 [N] | id2 [%] | id3 [%] | id4 [N] | id5 [N] | min f [N] | t < f_min [s] |",
                      "|---|---|---|---|---|---|---|---|"]
            for c in w["per_cable"]:
                lines.append(f"| {c['cable']} | {_fmt(c.get('id1_n'))} | {_fmt(c.get('id2_pct'))} | "
                             f"{_fmt(c['id3_pct'])} | {_fmt(c['id4_n'])} | {_fmt(c['id5_n'])} | "
                             f"{_fmt(c['min_tension_n'])} | {_fmt(c['time_below_f_min_s'], 3)} |")
    fe = s["fe_tracking"]
    lines += ["", "## FE tracking of force-controlled cables", ""]
    if "unavailable" in fe:
        lines.append(f"_{fe['unavailable']}_")
    elif not fe["force_controlled_cables"]:
        lines.append("no cable was in force control (MODE_FORCE)")
    else:
        lines += ["| cable | samples | mean abs(FE_set - FE_act) [counts] | max [counts] |", "|---|---|---|---|"]
        for c in fe["per_cable"]:
            if c["n_samples_force"]:
                lines.append(f"| {c['cable']} | {c['n_samples_force']} | {_fmt(c['mean_abs_counts'], 1)} | "
                             f"{_fmt(c['max_abs_counts'], 1)} |")
    ee = s["ee"]
    lines += ["", "## End-effector position error vs ground truth", ""]
    if "unavailable" in ee:
        lines.append(f"_{ee['unavailable']}_")
    else:
        if "position_error_mm" in ee and ee["position_error_mm"]["n"]:
            e = ee["position_error_mm"]
            lines.append(f"max {_fmt(e['max'], 3)} mm, mean {_fmt(e['mean'], 3)} mm, rms {_fmt(e['rms'], 3)} mm "
                         f"over {e['n']} samples while executing")
        if "position_error" in ee:
            lines.append(f"_{ee['position_error']}_")
        for w, vals in ee.get("true_tension_min_n", {}).items():
            lines.append(f"minimum true (noise-free) tension, window `{w}`: {_fmt(min(vals), 2)} N "
                         f"(per cable: {', '.join(_fmt(v, 1) for v in vals)})")
    cy = s["cycles"]
    lines += ["", "## Cycles", "", f"plans: {cy['plans']}"]
    if "force_plans" in cy:
        fp = cy["force_plans"]
        lines.append(f"force plans: {fp['n']} ({fp['infeasible']} infeasible), min margin above f'_min: "
                     f"{_fmt(fp['min_margin_n'])} N")
    if "unavailable" in cy:
        lines.append(f"_{cy['unavailable']}_")
    else:
        ct = cy["cycle_time_s"]
        lines += [f"accepted {cy['accepted']}, rejected {cy['rejected']}, done {cy['done']}, aborted {cy['aborted']}",
                  f"cycle time mean {_fmt(ct['mean'], 3)} s (min {_fmt(ct['min'], 3)}, max {_fmt(ct['max'], 3)}); "
                  f"achieved {_fmt(cy['picks_per_min'], 1)} picks/min"]
        for r in cy["reject_abort_reasons"]:
            lines.append(f"- {r}")
    dr = s["drive"]
    lines += ["", "## Drives", ""]
    if "unavailable" in dr:
        lines.append(f"_{dr['unavailable']}_")
    else:
        lc = dr["late_commands"]
        lines.append(f"late commands: {lc['total']} in total, {lc['during_recording']} during the recording; "
                     f"{dr['ticks_missing_in_bag']} drive ticks missing from the bag (from {dr['source']})")
        if "starved_ticks" in dr:
            sv, rt, mg = dr["starved_ticks"], dr["command_round_trip_us"], dr["command_margin_us"]
            lines.append(f"starved drive ticks: {sv['total']} in total, {sv['during_recording']} during the recording "
                         f"({_fmt(dr['starved_pct_during_recording'], 3)} % of "
                         f"{dr['drive_ticks_during_recording']} drive ticks; {dr['n_samples']} drive states in the "
                         f"bag); quick-stop ticks {dr['quick_stop_ticks']}")
            lines.append(f"state -> command round trip: p50 {_fmt(rt['p50'], 0)} us, p99 {_fmt(rt['p99'], 0)} us, "
                         f"max {_fmt(rt['max'], 0)} us; command arrived before its tick by p1 {_fmt(mg['p1'], 0)} us, "
                         f"p50 {_fmt(mg['p50'], 0)} us (n = {rt['n']})")
    rec = s.get("recording") or {}
    if rec:
        lines += ["", "## Recording", "", "| topic | ticks in the bag | ticks missing | where they went |",
                  "|---|---|---|---|"]
        lines += [f"| {v['topic']} | {v['ticks_in_bag']} | {v['ticks_missing']} | {v['where']} |" for v in rec.values()]
    if s.get("plots"):
        lines += ["", "## Plots", ""] + [f"- {Path(p).name}" for p in s["plots"]]
    for sk in s.get("plots_skipped", []):
        lines.append(f"- _skipped {sk}_")
    return "\n".join(lines) + "\n"


def _clean(obj):
    """JSON-safe: NaN/inf -> null, numpy -> python."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.integer, np.floating, float, int)) and not isinstance(obj, bool):
        return _num(obj)
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    return obj


@dataclass(frozen=True)
class Report:
    summary: dict
    out_dir: Path
    markdown: str


def write_report(bag: str | Path, out_dir: str | Path | None = None, robot: str = "corhda",
                 plots: bool = True) -> Report:
    """Compute the summary of a bag and write summary.md, summary.json and the PNGs into out_dir."""
    from corhda_kinematics.robot import RobotDescriptionError, load_robot

    try:
        r = load_robot(robot)
    except RobotDescriptionError as exc:
        raise ReportError(f"robot description '{robot}': {exc}") from None
    bag = Path(bag)
    out = Path(out_dir) if out_dir is not None else bag.with_name(bag.name.rstrip("/") + "_report")
    run = load_run(bag, r.num_cables)
    summary = compute_summary(run, r.tension.f_min_n, r.tension.f_max_n, str(bag), r.name, recording_counts(bag))
    out.mkdir(parents=True, exist_ok=True)
    if plots:
        summary["plots"], summary["plots_skipped"] = _plots(run, out, r.tension.f_min_n, r.tension.f_max_n)
    summary = _clean(summary)
    md = format_markdown(summary)
    (out / "summary.md").write_text(md)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return Report(summary, out, md)


def cmd_report(args: argparse.Namespace) -> int:
    try:
        rep = write_report(args.bag, args.out, args.robot, plots=not args.no_plots)
    except (BagError, ReportError) as exc:
        print(f"corhda report: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(rep.summary, indent=2))
    else:
        print(rep.markdown)
        print(f"summary: {rep.out_dir / 'summary.md'}, {rep.out_dir / 'summary.json'}")
        if rep.summary.get("plots"):
            print(f"plots in {rep.out_dir}: " + ", ".join(Path(p).name for p in rep.summary["plots"]))
    return 0


def add_report_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="rosbag2 directory (mcap or sqlite3)")
    p.add_argument("--robot", default="corhda", help="robot description (f_min, f_max, cables)")
    p.add_argument("--out", default=None, help="output directory (default <bag>_report)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(handler=cmd_report)
