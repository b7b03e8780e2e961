"""The drive contract as arrays: ONE drive-state and ONE drive-command type for the whole stack.

A servo bridge, ``corhda_hw_sim`` (plant, rig, set-point queue) and the controller
(``corhda_control``) exchange these once per 1 ms tick; the ROS messages DriveState and
DriveCommand carry the same fields. Arrays are over the m drives (0-based). Counts are motor
encoder counts; the motor angle increases as the cable pays out; FE = actual - commanded > 0
under tension (Eq. 3.8). No rclpy, no message classes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class DriveCommandError(ValueError):
    """A drive command has the wrong shape, type or a non-finite value."""


@dataclass(frozen=True)
class DriveState:
    """One drive-state sample of all m drives, taken at the end of ``tick``'s period.

    ``load_cells_n`` (EE-attachment load cells) is only for the HC-f baseline and for
    evaluation; ``dropped`` marks a state the simulated fieldbus lost (never published);
    ``late_commands`` is what the drive side counted (bridges may leave it 0).
    """

    tick: int | None
    position_counts: np.ndarray                 # (m,) encoder position
    following_error_counts: np.ndarray          # (m,) FE = actual - (interpolated) set-point
    torque_nm: np.ndarray                       # (m,) motor torque, tensioning sense
    velocity_counts_per_s: np.ndarray | None = None   # (m,) encoder velocity
    status_word: np.ndarray | None = None       # (m,) status bits
    load_cells_n: np.ndarray | None = None      # (m,) HC-f / evaluation only
    dropped: bool = False
    late_commands: int = 0

    @property
    def drive_setpoint_counts(self) -> np.ndarray:
        """The set-point the drive is currently following: actual - FE."""
        return np.asarray(self.position_counts, dtype=float) - np.asarray(self.following_error_counts,
                                                                          dtype=float)

    @staticmethod
    def of(source: object, load_cells_n: np.ndarray | None = None) -> DriveState:
        """The same fields taken from any object that has them (e.g. a decoded message)."""
        return DriveState(
            tick=getattr(source, "tick", None), position_counts=source.position_counts,
            following_error_counts=source.following_error_counts, torque_nm=source.torque_nm,
            velocity_counts_per_s=getattr(source, "velocity_counts_per_s", None),
            status_word=getattr(source, "status_word", None),
            load_cells_n=load_cells_n if load_cells_n is not None else getattr(source, "load_cells_n", None),
            dropped=bool(getattr(source, "dropped", False)),
            late_commands=int(getattr(source, "late_commands", 0)))


@dataclass(frozen=True)
class DriveCommand:
    """Cyclic-synchronous-position command of all m drives for one tick.

    ``position_counts`` is the set-point at the start of the period (a drive rounds it to
    integer counts: 0.24 um of cable); ``velocity_ff_counts_per_s`` the velocity feed-forward
    (the drive interpolates the set-point inside the period with it; on CiA 402 drives it is
    the velocity offset 0x60B1); ``enable`` one flag or one per drive; ``tick`` the tick the
    command is FOR (None: the next one the drive applies, as without lookahead).
    """

    position_counts: np.ndarray                 # (m,)
    velocity_ff_counts_per_s: np.ndarray        # (m,)
    enable: np.ndarray | bool = True
    tick: int | None = None

    @staticmethod
    def make(position_counts, velocity_ff_counts_per_s=None, enable=True, m: int | None = None,
             tick: int | None = None) -> DriveCommand:
        """Build and validate a command for a drive (integer positions; scalars broadcast)."""
        pos = np.asarray(position_counts)
        if pos.ndim != 1 or (m is not None and pos.shape != (m,)):
            raise DriveCommandError(f"position_counts: expected shape ({m if m else 'm'},), got {pos.shape}")
        if pos.dtype.kind not in "iu":
            raise DriveCommandError(f"position_counts: expected integer counts, got dtype {pos.dtype}")
        n = pos.shape[0]
        vel = np.zeros(n) if velocity_ff_counts_per_s is None else np.asarray(velocity_ff_counts_per_s, float)
        try:
            vel = np.broadcast_to(vel, (n,)).astype(float)
            en = np.broadcast_to(np.asarray(enable, dtype=bool), (n,)).copy()
        except ValueError as exc:
            raise DriveCommandError(f"velocity_ff/enable: cannot broadcast to ({n},): {exc}") from None
        if not np.all(np.isfinite(vel)):
            raise DriveCommandError("velocity_ff_counts_per_s: not finite")
        return DriveCommand(pos.astype(np.int64), vel, en, tick)

    def rounded(self, m: int) -> DriveCommand:
        """What a drive receives: integer counts, one enable flag per drive."""
        return DriveCommand.make(np.rint(np.asarray(self.position_counts, dtype=float)).astype(np.int64),
                                 self.velocity_ff_counts_per_s, self.enable, m, self.tick)
