"""Stuck-encoder detection: a reading that stands still while the drum, by the drive's own account, moved.

A frozen position reading (a broken encoder line, a stuck counter, a stale feedback channel:
corhda_hw_sim's ``stuck_encoder``) hides the drum's motion from the controller: nothing else
shows the fault until the cable is slack or torn. The rule: a drive whose reported position is
bit-identical for ``stuck_ticks`` consecutive moving states (the set-point moved by more than
half a count in each) is stuck once the drum position those states imply, set-point + FE
(FE = actual - set-point, Eq. 3.8's sign), has moved by more than ``min_motion_counts`` since
the reading last changed.

Why set-point + FE and not the set-point alone: a set-point step may be taken up entirely as
tension, the motor standing still while its FE changes by the same amount (an FC cable
correcting its force, a drum at a turning point, stiction), so a healthy reading can stand
still while the set-point travels hundreds of counts. For a healthy reading set-point + FE is
the reading itself (up to rounding), so its travel under a frozen reading stays at a few
counts. ``following_error`` None falls back to the set-point alone (a drive without FE).

At rest nothing is judged (a real encoder at standstill may well read the same count every
cycle), nor is a drive the caller excludes (``judged`` False: e.g. faulted or braked, whose drum
is held on purpose); an excluded drive starts afresh. ``longest_run`` and ``max_travel_counts``
are the longest run of identical readings in motion and the largest implied travel under one
reading seen on a drive not flagged: the margins to the limits on a healthy run. Pure numpy,
vectorised over the drives. ControllerCore wires it in (params ``stuck_encoder_ticks``,
``stuck_encoder_travel_counts``; docs/safety.md "Stuck encoder").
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
        self._anchor = np.zeros(self.m)                     # implied drum position when the reading last changed
        self.travel = np.zeros(self.m)                      # |implied drum travel| since then

    def update(self, position_counts, commanded_counts, following_error=None, judged=None) -> np.ndarray:
        """One drive state, the set-point the drive followed for it and the state's FE; (m,)
        bool: stuck now. ``judged`` (m,) bool, default all: the drives to judge this tick."""
        pos = np.asarray(position_counts, dtype=np.int64)
        cmd = np.asarray(commanded_counts, dtype=float)
        if pos.shape != (self.m,) or cmd.shape != (self.m,):
            raise ValueError(f"expected ({self.m},) positions and commands, got {pos.shape}, {cmd.shape}")
        implied = cmd if following_error is None else cmd + np.asarray(following_error, dtype=float)
        if self._last_pos is None:
            self._last_pos, self._prev_cmd, self._anchor = pos.copy(), cmd.copy(), implied.copy()
            return np.zeros(self.m, dtype=bool)
        same = pos == self._last_pos
        if judged is not None:
            same &= np.asarray(judged, dtype=bool)
        moving = np.abs(cmd - self._prev_cmd) > 0.5
        self._anchor = np.where(same, self._anchor, implied)
        self.travel = np.abs(implied - self._anchor)
        self._same = np.where(same, self._same + moving, 0)     # only ticks that asked for motion
        self._last_pos, self._prev_cmd = pos.copy(), cmd.copy()
        stuck = (self._same >= self.stuck_ticks) & (self.travel > self.min_motion)
        if not stuck.all():
            self.longest_run = max(self.longest_run, int(self._same[~stuck].max()))
            self.max_travel_counts = max(self.max_travel_counts, float(self.travel[~stuck].max()))
        return stuck
