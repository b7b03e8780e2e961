"""Data exchanged with the drives once per tick: the stack's one drive-contract family.

The controller receives a :class:`DriveState` every 1 ms and answers with a
:class:`DriveCommand` stamped with the tick it is for (``lookahead_ticks`` ahead of the state
it answers). Both types live in :mod:`corhda_drive.drive_io` and are shared with
``corhda_hw_sim`` and the ROS conversions. ``DriveState.load_cells_n`` is only used by the
HC-f baseline (the thesis's EE-2 carried load cells for validation, L563); a gap in
``DriveState.tick`` counts as missing states for the watchdog.
"""

from __future__ import annotations

from corhda_drive.drive_io import DriveCommand, DriveState

__all__ = ["DriveCommand", "DriveState"]
