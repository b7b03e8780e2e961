"""The bridge core (pure): the drive contract in, CSP set-points per axis out, drive feedback back.

DriveCommand / DrivePath (corhda_drive.drive_io arrays, cable order) go into the drive side's
set-point queue, :class:`corhda_drive.setpoint_queue.SetpointQueue` (the class hw_sim and the
harness run, with ``drive_limits(robot, period)``): one command per tick, extrapolation, the stop
along the drive path, plausibility, the following-error window, the acknowledgment at rest. Each
tick the queue gives is turned into the CSP process data of every axis (0x607A target position,
0x60B1 velocity offset, 0x60B2 torque offset, the enable request the PLC turns into controlwords)
through the per-axis mapping (:mod:`corhda_bridge.cia402`). Feedback per axis (0x6041, 0x6064,
0x606C, 0x6077, 0x60F4, 0x603F) comes back as a DriveState in contract units, its status word made
of the CiA 402 state (bits 0-4), the PLC's own queue bits and this queue's bits 5-7.

No transport, no rclpy: the ADS link (:mod:`corhda_bridge.ads_transport`) and the node
(:mod:`corhda_bridge.ads_bridge_node`) are its adapters.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from corhda_drive.drive_io import DriveCommand, DrivePath, DriveState
from corhda_drive.setpoint_queue import (
    APPLIED,
    COMMAND_SOURCE,
    DEFAULT_EXTRAPOLATE_TICKS,
    DEFAULT_HOLD_TICKS,
    IDLE,
    SetpointQueue,
    drive_limits,
)

from . import cia402
from .cia402 import AxisMapping, Cia402Error


class BridgeError(RuntimeError):
    """Something the drives cannot be given (one line)."""


@dataclass(frozen=True)
class Setpoint:
    """One tick's CSP set-points of every axis (drive units, PLC axis order)."""

    tick: int
    enable: np.ndarray               # (m,) bool: the axis wanted in Operation enabled
    target_position: np.ndarray      # (m,) int32, 0x607A
    velocity_offset: np.ndarray      # (m,) int32, 0x60B1 [counts/s]
    torque_offset: np.ndarray        # (m,) int16, 0x60B2 [per mille]
    path_id: int
    path_sample: float
    path_rate: float
    next_path_id: int                # the path that follows path_id at its end (plans back to back; 0: none)
    event: str                       # what the queue did for this tick (setpoint_queue.APPLIED, ...)


@dataclass(frozen=True)
class Feedback:
    """One tick's drive feedback (drive units, PLC axis order) and the PLC's own queue figures."""

    tick: int
    statusword: np.ndarray           # (m,) 0x6041
    position_actual: np.ndarray      # (m,) 0x6064
    velocity_actual: np.ndarray      # (m,) 0x606C
    torque_actual: np.ndarray        # (m,) 0x6077 [per mille]
    following_error: np.ndarray      # (m,) 0x60F4
    error_code: np.ndarray           # (m,) 0x603F
    queue_bits: np.ndarray | None = None   # (m,) DriveState bits the PLC's queue set (1, 5-7)
    queue_source: int = 0            # the PLC queue's DriveState.command_source of the cycle
    plc_starved: int = 0             # the PLC queue's starved ticks so far


_EVENTS_KEPT = 512


class BridgeCore:
    """SetpointQueue + axis mapping: see the module docstring."""

    def __init__(self, mapping: AxisMapping, robot=None, period_s: float = 0.001,
                 extrapolate_ticks: int = DEFAULT_EXTRAPOLATE_TICKS, hold_ticks: int = DEFAULT_HOLD_TICKS,
                 capacity_ticks: int = 32) -> None:
        self.mapping = mapping
        self.m = mapping.num_axes
        if robot is not None and int(robot.num_cables) != self.m:
            raise BridgeError(f"the axis mapping has {self.m} axes, robot {robot.name} {robot.num_cables} cables")
        limits = drive_limits(robot, period_s) if robot is not None else {}
        self.limits = limits
        self.queue = SetpointQueue(self.m, period_s, extrapolate_ticks, hold_ticks, capacity_ticks, **limits)
        self._events: OrderedDict[int, str] = OrderedDict()

    # -- set-up -----------------------------------------------------------------------------
    def hold_of(self, fb: Feedback | None) -> DriveCommand:
        """What the drives follow now: their set-point (actual - FE), at rest, enabled as they are.
        ST (per axis, the PLC queue's start): FB_Ax8000Axis.M_Hold."""
        if fb is None:
            return DriveCommand.make(np.zeros(self.m, dtype=np.int64), None, False, self.m)
        mp = self.mapping
        pos = mp.position_counts(fb.position_actual) - mp.following_error_counts(fb.following_error)
        enabled = (cia402.status_bits(mp.per_cable(fb.statusword), mp.brake) & 1).astype(bool)
        return DriveCommand.make(pos.astype(np.int64), None, enabled, self.m)

    def reset(self, tick: int, fb: Feedback | None) -> None:
        """A new drive run from ``tick``, the drives as ``fb`` reports them."""
        self.queue.reset(int(tick), self.hold_of(fb))
        self._events.clear()

    # -- the contract in ------------------------------------------------------------------------
    def push(self, tick: int, cmd: DriveCommand) -> str:
        return self.queue.push(int(tick), cmd)

    def add_path(self, path: DrivePath) -> DrivePath:
        """Keep ``path`` for the stop along it; returns it in drive units for the PLC's own copy.
        BridgeError when the PLC cannot hold it (the queue keeps it anyway)."""
        self.queue.add_path(path)
        try:
            return self.mapping.drive_path(path)
        except Cia402Error as exc:
            raise BridgeError(f"drive path {path.path_id} not given to the PLC: {exc}") from None

    # -- set-points out -------------------------------------------------------------------------
    def take(self, tick: int) -> Setpoint:
        """The set-points of ``tick`` (the queue's rules decide what they are)."""
        cmd, event = self.queue.take(int(tick))
        mp = self.mapping
        try:
            sp = Setpoint(int(tick), mp.enable_axes(cmd.enable), mp.target_position(cmd.position_counts),
                          mp.velocity_offset(cmd.velocity_ff_counts_per_s), np.zeros(self.m, dtype=np.int16),
                          int(cmd.path_id), float(cmd.path_sample), float(cmd.path_rate), int(cmd.next_path_id),
                          event)
        except Cia402Error as exc:
            raise BridgeError(f"set-point of tick {tick} not given to the drives: {exc}") from None
        self._events[int(tick)] = event
        while len(self._events) > _EVENTS_KEPT:
            self._events.popitem(last=False)
        return sp

    # -- feedback in ----------------------------------------------------------------------------
    def state(self, fb: Feedback) -> tuple[DriveState, int]:
        """The DriveState of ``fb`` (contract units, cable order, status word complete) and its
        command_source: the PLC queue's when it did not apply the ring's set-point, else this queue's."""
        mp = self.mapping
        event = self._events.pop(int(fb.tick) - 1, IDLE)
        bits = cia402.status_bits(mp.per_cable(fb.statusword), mp.brake)
        if fb.queue_bits is not None:
            bits = bits | mp.per_cable(fb.queue_bits).astype(np.int64)
        st = DriveState(tick=int(fb.tick), position_counts=mp.position_counts(fb.position_actual),
                        following_error_counts=mp.following_error_counts(fb.following_error),
                        torque_nm=mp.torque_nm(fb.torque_actual),
                        velocity_counts_per_s=mp.velocity_counts_per_s(fb.velocity_actual), status_word=bits)
        st = self.queue.with_status(st, event)
        plc = int(fb.queue_source)
        source = plc if plc not in (COMMAND_SOURCE[IDLE], COMMAND_SOURCE[APPLIED]) else COMMAND_SOURCE[event]
        return st, source

    @property
    def fault(self) -> str:
        return self.queue.fault
