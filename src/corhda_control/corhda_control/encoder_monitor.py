"""Stuck-encoder detection: an encoder whose position does not change while its drive is told to move.

A frozen encoder (broken cable to the encoder, a stuck counter) makes the drive's position loop
follow a value that is not the motor's: the FE it reports stays whatever it was and nothing else
shows the fault until the cable is slack or torn. The rule: a drive whose reported position is
bit-identical for ``stuck_ticks`` consecutive states while its commanded set-point moved by more
than ``min_motion_counts`` over the same ticks is stuck. At rest nothing is judged (a real encoder
at standstill may well read the same count every cycle), nor is a drive the caller excludes
(``judged`` False: e.g. faulted or braked, whose drum is held on purpose); an excluded drive
starts counting afresh. ``longest_run`` and ``max_travel_counts`` are the longest run of
identical readings in motion and the largest set-point travel under one reading seen on a drive
not flagged: the margins to the limits on a healthy run. Pure numpy, vectorised
over the drives. ControllerCore wires it in (params ``stuck_encoder_ticks``,
``stuck_encoder_travel_counts``).
"""

from __future__ import annotations

import numpy as np


class EncoderMonitor:
    def __init__(self, num_drives: int, stuck_ticks: int = 20, min_motion_counts: float = 200.0) -> None:
        if stuck_ticks < 2:
            raise ValueError(f"stuck_ticks must be >= 2, got {stuck_ticks}")
        if not (min_motion_counts > 0):
            raise ValueError(f"min_motion_counts must be > 0, got {min_motion_counts}")
        self.m = int(num_drives)
        self.stuck_ticks = int(stuck_ticks)
        self.min_motion = float(min_motion_counts)
        self.longest_run = 0                                # over the monitor's life (reset keeps them)
        self.max_travel_counts = 0.0
        self.reset()

    def reset(self) -> None:
        self._last_pos: np.ndarray | None = None
        self._same = np.zeros(self.m, dtype=np.int64)      # moving ticks with an identical position
        self._cmd_travel = np.zeros(self.m)                 # |set-point change| summed over the run

    def update(self, position_counts, commanded_counts, judged=None) -> np.ndarray:
        """One drive state and the set-point the drive followed for it; (m,) bool: stuck now.
        ``judged`` (m,) bool, default all: the drives to judge this tick."""
        pos = np.asarray(position_counts, dtype=np.int64)
        cmd = np.asarray(commanded_counts, dtype=float)
        if pos.shape != (self.m,) or cmd.shape != (self.m,):
            raise ValueError(f"expected ({self.m},) positions and commands, got {pos.shape}, {cmd.shape}")
        if self._last_pos is None:
            self._last_pos, self._prev_cmd = pos.copy(), cmd.copy()
            return np.zeros(self.m, dtype=bool)
        same = pos == self._last_pos
        if judged is not None:
            same &= np.asarray(judged, dtype=bool)
        step = np.abs(cmd - self._prev_cmd)
        self._cmd_travel = np.where(same, self._cmd_travel + step, 0.0)
        self._same = np.where(same, self._same + (step > 0.5), 0)    # only ticks that asked for motion
        self._last_pos, self._prev_cmd = pos.copy(), cmd.copy()
        stuck = (self._same >= self.stuck_ticks) & (self._cmd_travel > self.min_motion)
        if not stuck.all():
            self.longest_run = max(self.longest_run, int(self._same[~stuck].max()))
            self.max_travel_counts = max(self.max_travel_counts, float(self._cmd_travel[~stuck].max()))
        return stuck
