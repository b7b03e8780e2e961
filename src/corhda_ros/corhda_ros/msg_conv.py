"""corhda_msgs <-> numpy, without importing rclpy or the message classes.

Unpacking works on any object with the message's fields (rclpy messages, rosbags
messages), so nodes, the recorder and the report share one validated conversion. Packing
fills a message instance the caller created. Malformed messages raise MessageError with
the field that is wrong; callers log it and drop the message.
"""

from __future__ import annotations

import array
from dataclasses import dataclass

import numpy as np

from corhda_drive.drive_io import DrivePath, DrivePathError


class MessageError(ValueError):
    """A message violates the contract (sizes, finiteness, cable count)."""


_TYPECODES = {np.dtype(np.float64): "d", np.dtype(np.int64): "q", np.dtype(np.int32): "i",
              np.dtype(np.uint64): "Q", np.dtype(np.uint32): "I", np.dtype(np.uint16): "H",
              np.dtype(np.uint8): "B"}


def to_seq(values: np.ndarray, dtype: type) -> array.array:
    """A contiguous array.array for a sequence field (rclpy assigns it without per-item checks)."""
    a = np.ascontiguousarray(values, dtype=dtype).ravel()
    out = array.array(_TYPECODES[a.dtype])
    out.frombytes(a.tobytes())
    return out


def _arr(msg: object, field: str, dtype: type, size: int, finite: bool = True) -> np.ndarray:
    raw = getattr(msg, field)
    a = np.asarray(raw if not isinstance(raw, (bytes, bytearray)) else np.frombuffer(raw, np.uint8), dtype=dtype)
    if a.size != size:
        raise MessageError(f"{field}: {a.size} values, expected {size}")
    if finite and a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        raise MessageError(f"{field}: contains non-finite values")
    return a


def _count(msg: object, field: str, lo: int, hi: int) -> int:
    n = int(getattr(msg, field))
    if not lo <= n <= hi:
        raise MessageError(f"{field} = {n} outside [{lo}, {hi}]")
    return n


# -- trajectory chunk --------------------------------------------------------------------

@dataclass(frozen=True)
class TrajectoryArrays:
    plan_id: int
    chunk_index: int
    last_chunk: bool
    period_s: float
    pose: np.ndarray          # (N, 6)
    twist: np.ndarray         # (N, 6)
    accel: np.ndarray         # (N, 6)
    lengths_m: np.ndarray     # (N, m)
    rates_mps: np.ndarray     # (N, m)
    accels_mps2: np.ndarray   # (N, m)
    phase: np.ndarray         # (N,)

    @property
    def num_samples(self) -> int:
        return int(self.pose.shape[0])


def trajectory_from_msg(msg: object, num_cables: int, max_samples: int = 600_000) -> TrajectoryArrays:
    n = _count(msg, "num_samples", 1, max_samples)
    m = _count(msg, "num_cables", 1, 64)
    if m != num_cables:
        raise MessageError(f"num_cables = {m}, this robot has {num_cables}")
    period = float(msg.sample_period_s)
    if not np.isfinite(period) or not 1e-5 <= period <= 1.0:
        raise MessageError(f"sample_period_s = {period} outside [1e-5, 1] s")
    return TrajectoryArrays(
        plan_id=int(msg.plan_id), chunk_index=int(msg.chunk_index), last_chunk=bool(msg.last_chunk),
        period_s=period,
        pose=_arr(msg, "pose", np.float64, n * 6).reshape(n, 6),
        twist=_arr(msg, "twist", np.float64, n * 6).reshape(n, 6),
        accel=_arr(msg, "accel", np.float64, n * 6).reshape(n, 6),
        lengths_m=_arr(msg, "cable_length_m", np.float64, n * m).reshape(n, m),
        rates_mps=_arr(msg, "cable_velocity_mps", np.float64, n * m).reshape(n, m),
        accels_mps2=_arr(msg, "cable_accel_mps2", np.float64, n * m).reshape(n, m),
        phase=_arr(msg, "phase", np.uint8, n),
    )


def fill_trajectory_msg(msg: object, plan_id: int, period_s: float, pose: np.ndarray, twist: np.ndarray,
                        accel: np.ndarray, lengths_m: np.ndarray, rates_mps: np.ndarray,
                        accels_mps2: np.ndarray, phase: np.ndarray, chunk_index: int = 0,
                        last_chunk: bool = True) -> object:
    n, m = lengths_m.shape
    msg.plan_id = int(plan_id)
    msg.chunk_index = int(chunk_index)
    msg.last_chunk = bool(last_chunk)
    msg.sample_period_s = float(period_s)
    msg.num_samples = int(n)
    msg.num_cables = int(m)
    msg.pose = to_seq(pose, np.float64)
    msg.twist = to_seq(twist, np.float64)
    msg.accel = to_seq(accel, np.float64)
    msg.cable_length_m = to_seq(lengths_m, np.float64)
    msg.cable_velocity_mps = to_seq(rates_mps, np.float64)
    msg.cable_accel_mps2 = to_seq(accels_mps2, np.float64)
    msg.phase = to_seq(phase, np.uint8)
    return msg


# -- force plan chunk --------------------------------------------------------------------

@dataclass(frozen=True)
class ForcePlanArrays:
    plan_id: int
    chunk_index: int
    feasible: bool
    reason: str
    first_infeasible_sample: int
    f_min_n: float
    f_max_n: float
    tensions_n: np.ndarray        # (N, m)
    sample_feasible: np.ndarray   # (N,) bool
    margin_min_n: np.ndarray      # (N,)
    margin_max_n: np.ndarray      # (N,)
    fc_cables: np.ndarray         # (N, 2) 1-based cable numbers

    @property
    def num_samples(self) -> int:
        return int(self.tensions_n.shape[0])


def force_plan_from_msg(msg: object, num_cables: int, max_samples: int = 600_000) -> ForcePlanArrays:
    n = _count(msg, "num_samples", 1, max_samples)
    m = _count(msg, "num_cables", 1, 64)
    if m != num_cables:
        raise MessageError(f"num_cables = {m}, this robot has {num_cables}")
    fc = _arr(msg, "fc_cables", np.uint8, n * 2).reshape(n, 2).astype(np.int64)
    if np.any(fc < 1) or np.any(fc > m):
        raise MessageError(f"fc_cables: cable numbers must be in 1..{m}")
    sample_feasible = np.asarray(list(msg.sample_feasible), dtype=bool)
    if sample_feasible.size != n:
        raise MessageError(f"sample_feasible: {sample_feasible.size} values, expected {n}")
    return ForcePlanArrays(
        plan_id=int(msg.plan_id), chunk_index=int(msg.chunk_index), feasible=bool(msg.feasible),
        reason=str(msg.reason), first_infeasible_sample=int(msg.first_infeasible_sample),
        f_min_n=float(msg.f_min_n), f_max_n=float(msg.f_max_n),
        tensions_n=_arr(msg, "tension_n", np.float64, n * m, finite=False).reshape(n, m),
        sample_feasible=sample_feasible,
        margin_min_n=_arr(msg, "margin_min_n", np.float64, n, finite=False),
        margin_max_n=_arr(msg, "margin_max_n", np.float64, n, finite=False),
        fc_cables=fc,
    )


def fill_force_plan_msg(msg: object, plan_id: int, tensions_n: np.ndarray, sample_feasible: np.ndarray,
                        margin_min_n: np.ndarray, margin_max_n: np.ndarray, fc_cables: np.ndarray,
                        f_min_n: float, f_max_n: float, reason: str = "", chunk_index: int = 0,
                        last_chunk: bool = True) -> object:
    n, m = tensions_n.shape
    bad = np.flatnonzero(~np.asarray(sample_feasible, dtype=bool))
    msg.plan_id = int(plan_id)
    msg.chunk_index = int(chunk_index)
    msg.last_chunk = bool(last_chunk)
    msg.num_samples = int(n)
    msg.num_cables = int(m)
    msg.feasible = bool(bad.size == 0 and not reason)
    msg.reason = reason
    msg.first_infeasible_sample = int(bad[0]) if bad.size else -1
    msg.f_min_n = float(f_min_n)
    msg.f_max_n = float(f_max_n)
    msg.tension_n = to_seq(tensions_n, np.float64)
    msg.sample_feasible = [bool(x) for x in sample_feasible]
    msg.margin_min_n = to_seq(margin_min_n, np.float64)
    msg.margin_max_n = to_seq(margin_max_n, np.float64)
    msg.fc_cables = to_seq(fc_cables, np.uint8)
    return msg


# -- drive command / state: the 1 kHz pair itself is corhda_ros.drive_wire's (bytes, no message object) --

#: the rows of a DriveRecord (per cycle: per-cable arrays, then scalars), for the drive side's batch
DRIVE_RECORD_CABLE_FIELDS: dict[str, type] = {"position_counts": np.int64, "setpoint_counts": np.int64,
                                              "following_error_counts": np.int32,
                                              "torque_nm": np.float64, "velocity_counts_per_s": np.float64,
                                              "status_word": np.uint16}
DRIVE_RECORD_ROW_FIELDS: dict[str, type] = {"command_source": np.uint8, "command_round_trip_us": np.uint32,
                                            "command_margin_us": np.int32, "late_commands": np.uint32,
                                            "starved_ticks": np.uint32}


def drive_record_rows(m: int, capacity: int) -> TickBatch:
    """The batch behind a DriveRecord of m drives, ``capacity`` cycles per message."""
    return TickBatch(capacity, {**{f: ((m,), dt) for f, dt in DRIVE_RECORD_CABLE_FIELDS.items()},
                                **{f: ((), dt) for f, dt in DRIVE_RECORD_ROW_FIELDS.items()}})


def drive_record_row(msg: object, setpoint_counts: np.ndarray) -> dict[str, object]:
    """One DriveState message (filled) as a DriveRecord row, with the set-point its cycle followed."""
    row = {f: getattr(msg, f) for f in (*DRIVE_RECORD_CABLE_FIELDS, *DRIVE_RECORD_ROW_FIELDS) if f != "setpoint_counts"}
    row["setpoint_counts"] = setpoint_counts
    return row


def fill_drive_record_msg(msg: object, rows: TickBatch, epoch: int, num_cables: int) -> object:
    msg.epoch = int(epoch)
    msg.first_tick = int(rows.first_tick)
    msg.num_ticks = int(rows.n)
    msg.num_cables = int(num_cables)
    for f, dt in {**DRIVE_RECORD_CABLE_FIELDS, **DRIVE_RECORD_ROW_FIELDS}.items():
        setattr(msg, f, to_seq(rows[f], dt))
    return msg


def drive_path_from_msg(msg: object, num_cables: int) -> DrivePath:
    """The DrivePath a message carries (shapes, integers and finiteness checked: MessageError)."""
    m, n = int(msg.num_cables), int(msg.num_samples)
    if m != num_cables:
        raise MessageError(f"num_cables = {m}, this robot has {num_cables}")
    try:
        return DrivePath.make(int(msg.path_id), _arr(msg, "position_counts", np.int64, n * m).reshape(n, m),
                              _arr(msg, "static_position_counts", np.int64, n * m).reshape(n, m),
                              _arr(msg, "velocity_ff_counts_per_s", np.float64, n * m).reshape(n, m),
                              float(msg.stop_time_s), m=m, correction_fade_ticks=int(msg.correction_fade_ticks))
    except DrivePathError as exc:
        raise MessageError(str(exc)) from None


def fill_drive_path_msg(msg: object, path: DrivePath, *, epoch: int = 0) -> object:
    n, m = path.position_counts.shape
    msg.epoch = int(epoch)
    msg.path_id = int(path.path_id)
    msg.num_cables = int(m)
    msg.num_samples = int(n)
    msg.stop_time_s = float(path.stop_time_s)
    msg.correction_fade_ticks = int(path.correction_fade_ticks)
    msg.position_counts = to_seq(path.position_counts.ravel(), np.int64)
    msg.static_position_counts = to_seq(path.static_position_counts.ravel(), np.int64)
    msg.velocity_ff_counts_per_s = to_seq(path.velocity_ff_counts_per_s.ravel(), np.float64)
    return msg


# -- batched evaluation topics (N ticks per message, every 1 ms sample kept) --------------

MAX_BATCH_TICKS = 10_000


@dataclass(frozen=True)
class LoadCellsBatch:
    first_tick: int
    tension_n: np.ndarray     # (N, m)
    slack: np.ndarray         # (N, m) bool

    @property
    def ticks(self) -> np.ndarray:
        return self.first_tick + np.arange(self.tension_n.shape[0], dtype=np.int64)


def fill_load_cells_msg(msg: object, first_tick: int, tension_n: np.ndarray, slack: np.ndarray) -> object:
    n, m = np.shape(tension_n)
    msg.first_tick = int(first_tick)
    msg.num_ticks = int(n)
    msg.num_cables = int(m)
    msg.tension_n = to_seq(tension_n, np.float64)
    msg.slack = [bool(x) for x in np.asarray(slack, dtype=bool).ravel()]
    return msg


def load_cells_from_msg(msg: object, num_cables: int) -> LoadCellsBatch:
    n = _count(msg, "num_ticks", 1, MAX_BATCH_TICKS)
    m = _count(msg, "num_cables", 1, 64)
    if m != num_cables:
        raise MessageError(f"num_cables = {m}, this robot has {num_cables}")
    slack = np.asarray(list(msg.slack), dtype=bool)
    if slack.size != n * m:
        raise MessageError(f"slack: {slack.size} values, expected {n * m}")
    return LoadCellsBatch(int(msg.first_tick), _arr(msg, "tension_n", np.float64, n * m).reshape(n, m),
                          slack.reshape(n, m))


@dataclass(frozen=True)
class GroundTruthBatch:
    first_tick: int
    pose: np.ndarray              # (N, 6)
    twist: np.ndarray             # (N, 6)
    true_tension_n: np.ndarray    # (N, m)

    @property
    def ticks(self) -> np.ndarray:
        return self.first_tick + np.arange(self.pose.shape[0], dtype=np.int64)


def fill_ground_truth_msg(msg: object, first_tick: int, pose: np.ndarray, twist: np.ndarray,
                          true_tension_n: np.ndarray) -> object:
    n, m = np.shape(true_tension_n)
    msg.first_tick = int(first_tick)
    msg.num_ticks = int(n)
    msg.num_cables = int(m)
    msg.pose = to_seq(pose, np.float64)
    msg.twist = to_seq(twist, np.float64)
    msg.true_tension_n = to_seq(true_tension_n, np.float64)
    return msg


def ground_truth_from_msg(msg: object, num_cables: int) -> GroundTruthBatch:
    n = _count(msg, "num_ticks", 1, MAX_BATCH_TICKS)
    m = _count(msg, "num_cables", 1, 64)
    if m != num_cables:
        raise MessageError(f"num_cables = {m}, this robot has {num_cables}")
    return GroundTruthBatch(int(msg.first_tick), _arr(msg, "pose", np.float64, n * 6).reshape(n, 6),
                            _arr(msg, "twist", np.float64, n * 6).reshape(n, 6),
                            _arr(msg, "true_tension_n", np.float64, n * m).reshape(n, m))


class TickBatch:
    """Preallocated rows for N consecutive ticks, the buffer behind every batched topic.

    ``fields`` maps a name to (per-row shape, dtype). :meth:`append` adds the row of one tick and
    returns True when the batch is full; a tick that does not follow the previous row raises
    (flush first: a batch always holds consecutive ticks). No allocation per row.
    """

    def __init__(self, capacity: int, fields: dict[str, tuple[tuple[int, ...], type]]) -> None:
        if not 1 <= capacity <= MAX_BATCH_TICKS:
            raise ValueError(f"batch capacity {capacity} outside [1, {MAX_BATCH_TICKS}]")
        self.capacity = int(capacity)
        self._data = {k: np.zeros((capacity, *shape), dtype=dt) for k, (shape, dt) in fields.items()}
        self.first_tick = 0
        self.n = 0

    def follows(self, tick: int) -> bool:
        return self.n == 0 or int(tick) == self.first_tick + self.n

    def append(self, tick: int, **values: object) -> bool:
        if not self.follows(tick):
            raise ValueError(f"tick {tick} does not follow the batch ({self.first_tick} + {self.n})")
        if self.n == 0:
            self.first_tick = int(tick)
        k = self.n
        for name, arr in self._data.items():
            arr[k] = values[name]
        self.n += 1
        return self.n >= self.capacity

    def __getitem__(self, name: str) -> np.ndarray:
        return self._data[name][: self.n]

    def clear(self) -> None:
        self.n = 0


# ControllerStatus rows: per-row scalars and per-row-per-cable arrays, in one place for the node
# (filling) and the report/tests (reading).
STATUS_ROW_FIELDS: dict[str, type] = {"row_state": np.uint8, "plan_id": np.uint64, "plan_sample": np.uint32,
                                      "integral_gain": np.float64}
STATUS_CABLE_FIELDS: dict[str, type] = {"mode": np.uint8, "blend_h": np.float64, "fe_set_counts": np.float64,
                                        "fe_actual_counts": np.int32, "desired_tension_n": np.float64,
                                        "estimated_tension_n": np.float64, "delta_theta_counts": np.float64}


@dataclass(frozen=True)
class ControllerStatusBatch:
    controller: str
    first_tick: int
    lookahead_ticks: int
    state: int
    active_plan_id: int
    faults: tuple[str, ...]
    rows: dict[str, np.ndarray]      # STATUS_ROW_FIELDS -> (N,), STATUS_CABLE_FIELDS -> (N, m)

    @property
    def num_ticks(self) -> int:
        return int(self.rows["row_state"].shape[0])

    @property
    def ticks(self) -> np.ndarray:
        return self.first_tick + np.arange(self.num_ticks, dtype=np.int64)


def controller_status_from_msg(msg: object, num_cables: int) -> ControllerStatusBatch:
    """Rows of a ControllerStatus; a message with 0 rows is a state event (a fault between ticks)."""
    n = _count(msg, "num_ticks", 0, MAX_BATCH_TICKS)
    m = _count(msg, "num_cables", 1, 64)
    if m != num_cables:
        raise MessageError(f"num_cables = {m}, this robot has {num_cables}")
    rows = {f: _arr(msg, f, dt, n) for f, dt in STATUS_ROW_FIELDS.items()}
    rows.update({f: _arr(msg, f, dt, n * m).reshape(n, m) for f, dt in STATUS_CABLE_FIELDS.items()})
    return ControllerStatusBatch(str(msg.controller), int(msg.first_tick), int(msg.lookahead_ticks), int(msg.state),
                                 int(msg.active_plan_id), tuple(str(f) for f in msg.faults), rows)
