"""The drive contract as arrays: the drive-state and drive-command types of the drive side and the controller.

A servo bridge, ``corhda_hw_sim`` (plant, rig), the drive-side set-point queue
(``corhda_drive.setpoint_queue``) and the controller (``corhda_control``) exchange these once per
1 ms tick; the ROS messages DriveState and DriveCommand carry the same fields, and
``corhda_ros.msg_conv`` decodes them into these types (the link fields, epoch and the queue figures,
stay on the message). Arrays are over the m
drives (0-based). Counts are motor encoder counts; the motor angle increases as the cable pays
out; FE = actual - commanded > 0 under tension (Eq. 3.8). No rclpy, no message classes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# -- DriveState.msg's status bits and command sources: the one table (hw_sim's drives and set-point
# queue, the controller, the report and a bridge import these; test_drive_status_table checks them against
# the message). Bits >= 8 are simulator diagnostics a real drive does not have (a bridge leaves them 0).
STATUS_ENABLED = 1 << 0                #: operation enabled, torque on
STATUS_FAULT = 1 << 1                  #: drive fault latched, torque off
STATUS_TORQUE_LIMIT = 1 << 2           #: torque saturated at tau_max during the cycle
STATUS_SPEED_LIMIT = 1 << 3            #: velocity saturated during the cycle
STATUS_BRAKE_ENGAGED = 1 << 4          #: holding brake closed (torque off)
STATUS_SETPOINT_EXTRAPOLATED = 1 << 5  #: no command for the cycle: the motion continued
STATUS_QUICK_STOP = 1 << 6             #: the stream ended: the drive side's stop latched
STATUS_SETPOINT_REFUSED = 1 << 7       #: a set-point failed the plausibility check
STATUS_SIM_CABLE_BROKEN = 1 << 8       #: [sim] cable broken by fault injection
STATUS_SIM_ENCODER_STUCK = 1 << 9      #: [sim] reported position frozen
STATUS_SIM_STATE_DROPPED = 1 << 10     #: [sim] state marked dropped (not published)
COMMAND_IDLE = 0                       #: no command applied yet since start
COMMAND_APPLIED = 1                    #: the command stamped for the cycle
COMMAND_EXTRAPOLATED = 2               #: starved: the motion continued
COMMAND_HELD = 3                       #: starved too long: held at rest, torque on
COMMAND_QUICK_STOP = 4                 #: brakes closed, torque off
COMMAND_STOPPING = 5                   #: starved: braking along the drive path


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

    ``path_id`` / ``path_sample`` / ``path_rate`` say where on a :class:`DrivePath` the set-point
    lies (sample index, fractional, and samples per tick: 1 along the plan, < 1 while the
    controller itself stops; a sample < 0: the plan is announced, it starts moving that many ticks
    later, the EE at rest at its sample 0 until then); ``path_id`` 0: on no path (the EE at rest:
    hold, tensioning).
    ``next_path_id``: the path that follows ``path_id`` at its end (the next plan, queued back to
    back; 0: none), which the drive side's extrapolation carries on along.
    """

    position_counts: np.ndarray                 # (m,)
    velocity_ff_counts_per_s: np.ndarray        # (m,)
    enable: np.ndarray | bool = True
    tick: int | None = None
    path_id: int = 0
    path_sample: float = 0.0
    path_rate: float = 0.0
    next_path_id: int = 0

    @staticmethod
    def make(position_counts, velocity_ff_counts_per_s=None, enable=True, m: int | None = None,
             tick: int | None = None, path_id: int = 0, path_sample: float = 0.0,
             path_rate: float = 0.0, next_path_id: int = 0) -> DriveCommand:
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
        if path_id and not (math.isfinite(path_sample) and math.isfinite(path_rate) and 0.0 <= path_rate <= 1.0):
            raise DriveCommandError(f"path_sample {path_sample} / path_rate {path_rate}: expected a finite sample "
                                    "(< 0: ticks before the plan starts) and a rate in [0, 1]")
        if next_path_id and (not path_id or int(next_path_id) == int(path_id)):
            raise DriveCommandError(f"next_path_id {next_path_id}: follows a path only (path_id {path_id}), "
                                    "and another one")
        return DriveCommand(pos.astype(np.int64), vel, en, tick, int(path_id), float(path_sample),
                            float(path_rate), int(next_path_id))

    def rounded(self, m: int) -> DriveCommand:
        """What a drive receives: integer counts, one enable flag per drive."""
        return DriveCommand.make(np.rint(np.asarray(self.position_counts, dtype=float)).astype(np.int64),
                                 self.velocity_ff_counts_per_s, self.enable, m, self.tick, self.path_id,
                                 self.path_sample, self.path_rate, self.next_path_id)


class DrivePathError(ValueError):
    """A drive path has the wrong shape, type or a non-finite value."""


@dataclass(frozen=True)
class DrivePath:
    """The set-points of a planned motion, per 1 ms plan sample, that the drive side brakes along
    when the set-point stream ends (the controlled stop of the msgs README, bridge rule 4).

    ``position_counts`` (N, m): the controller's feed-forward set-point of each sample at the
    plan's speed (model angle minus FE_set(f, v, a) plus homing offset: everything but feedback);
    ``static_position_counts`` (N, m): the same with the FE_set of the sample's tensions at rest
    (what the drives hold once the EE has stopped); ``velocity_ff_counts_per_s`` (N, m): the
    feed-forward at the plan's speed; ``stop_time_s``: the path rate falls linearly from the
    branch's rate to 0 in this time (the controller's own controlled stop, ``stop_time_s``);
    ``correction_fade_ticks``: the last command's closed-loop correction fades out linearly over
    this many ticks of the branch (it answered the motion of that moment: friction and inertia
    the model mismatched at that speed; kept through a stop it over-pulls the force-controlled
    cables at rest, measured in corhda stop-suite).
    """

    path_id: int
    position_counts: np.ndarray
    static_position_counts: np.ndarray
    velocity_ff_counts_per_s: np.ndarray
    stop_time_s: float
    correction_fade_ticks: int = 10

    @staticmethod
    def make(path_id: int, position_counts, static_position_counts, velocity_ff_counts_per_s,
             stop_time_s: float, m: int | None = None, correction_fade_ticks: int = 10) -> DrivePath:
        """Build and validate (integer positions, equal (N, m) shapes, N >= 1, stop time > 0)."""
        pos = np.asarray(position_counts)
        if pos.ndim != 2 or pos.shape[0] < 1 or (m is not None and pos.shape[1] != m):
            raise DrivePathError(f"position_counts: expected shape (N, {m if m else 'm'}), got {pos.shape}")
        arrays = [pos, np.asarray(static_position_counts), np.asarray(velocity_ff_counts_per_s, dtype=float)]
        for name, a in zip(("position_counts", "static_position_counts", "velocity_ff_counts_per_s"), arrays,
                           strict=True):
            if a.shape != pos.shape:
                raise DrivePathError(f"{name}: shape {a.shape}, expected {pos.shape}")
            if name != "velocity_ff_counts_per_s" and a.dtype.kind not in "iu":
                raise DrivePathError(f"{name}: expected integer counts, got dtype {a.dtype}")
            if not np.all(np.isfinite(a)):
                raise DrivePathError(f"{name}: not finite")
        if not (int(path_id) > 0):
            raise DrivePathError(f"path_id must be > 0, got {path_id}")
        if not (math.isfinite(stop_time_s) and stop_time_s > 0.0):
            raise DrivePathError(f"stop_time_s must be > 0, got {stop_time_s}")
        if int(correction_fade_ticks) < 0:
            raise DrivePathError(f"correction_fade_ticks must be >= 0, got {correction_fade_ticks}")
        return DrivePath(int(path_id), arrays[0].astype(np.int64), arrays[1].astype(np.int64), arrays[2],
                         float(stop_time_s), int(correction_fade_ticks))

    @property
    def num_samples(self) -> int:
        return self.position_counts.shape[0]

    def setpoint(self, sample: float, rate: float) -> np.ndarray:
        """The feed-forward set-point at fractional ``sample`` for a path rate ``rate`` in [0, 1]:
        the static set-point plus ``rate`` times the dynamic part (FE_set's velocity and
        acceleration terms shrink as the motion slows; at rate 0 the EE is at rest)."""
        i0, i1, w = self._where(sample)
        p, s = self.position_counts, self.static_position_counts
        row0 = s[i0] + rate * (p[i0] - s[i0])
        row1 = s[i1] + rate * (p[i1] - s[i1])
        return (1.0 - w) * row0 + w * row1

    def velocity(self, sample: float, rate: float) -> np.ndarray:
        i0, i1, w = self._where(sample)
        v = self.velocity_ff_counts_per_s
        return rate * ((1.0 - w) * v[i0] + w * v[i1])

    def _where(self, sample: float) -> tuple[int, int, float]:
        s = min(max(float(sample), 0.0), self.num_samples - 1.0)
        i0 = int(s)
        i1 = min(i0 + 1, self.num_samples - 1)
        return i0, i1, s - i0
