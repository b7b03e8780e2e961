"""EncoderMonitor: a frozen encoder is found while its drive is told to move, never at rest."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_control.encoder_monitor import EncoderMonitor


def test_a_frozen_encoder_under_a_moving_set_point_is_stuck():
    mon = EncoderMonitor(3, stuck_ticks=10, min_motion_counts=100.0)
    cmd = np.zeros(3)
    pos = np.array([0, 1000, 2000])
    flags = []
    for _ in range(30):
        cmd = cmd + 50.0                       # every drive commanded to move 50 counts a tick
        pos = pos + np.array([50, 50, 0])      # drive 3's encoder stays frozen
        flags.append(mon.update(pos, cmd))
    flags = np.array(flags)
    assert not flags[:, :2].any()
    first = int(np.argmax(flags[:, 2]))
    assert flags[first:, 2].all() and first == 10        # after stuck_ticks identical readings in motion


def test_standstill_is_never_judged_and_motion_resets():
    mon = EncoderMonitor(2, stuck_ticks=5, min_motion_counts=100.0)
    for _ in range(50):                        # at rest: identical counts, set-point still
        assert not mon.update([7, 7], [7.0, 7.0]).any()
    for k in range(1, 5):                      # a few identical counts after the start, then it moves
        assert not mon.update([7, 7], [7.0 + 60 * k, 7.0]).any()
    assert not mon.update([300, 7], [300.0, 7.0]).any()


def test_bad_configuration_and_shapes_are_refused():
    with pytest.raises(ValueError, match="stuck_ticks"):
        EncoderMonitor(2, stuck_ticks=1)
    with pytest.raises(ValueError, match=r"\(2,\)"):
        EncoderMonitor(2).update([1, 2, 3], [1.0, 2.0])


def test_excluded_drives_are_not_judged_and_start_afresh():
    mon = EncoderMonitor(2, stuck_ticks=5, min_motion_counts=10.0)
    cmd = np.zeros(2)
    for _ in range(30):                        # drive 2 frozen while excluded (e.g. its brake closed)
        cmd = cmd + 5.0
        assert not mon.update([int(cmd[0]), 0], cmd, judged=[True, False]).any()
    flags = [mon.update([int(cmd[0]) + 5 * (k + 1), 0], cmd + 5.0 * (k + 1))[1] for k in range(8)]
    assert flags == [False] * 4 + [True] * 4   # judged again: 5 moving ticks from then on
    assert mon.longest_run == 4 and mon.max_travel_counts == 20.0


def test_a_set_point_taken_up_as_tension_is_no_stuck_encoder():
    """A standing motor whose FE takes up the set-point (force correction, turning point,
    stiction) reads the same count while the set-point travels: not stuck. The same reading
    with an FE that says the drum moved is."""
    mon = EncoderMonitor(2, stuck_ticks=5, min_motion_counts=100.0)
    flags = []
    for k in range(40):
        cmd = np.array([10.0 * k, 10.0 * k])
        fe = np.array([-10.0 * k, 0.0])        # drive 1: FE = reading - set-point; drive 2: the drum follows
        flags.append(mon.update([0, 0], cmd, fe))
    flags = np.array(flags)
    assert not flags[:, 0].any() and mon.travel[0] == 0.0
    assert flags[11:, 1].all() and not flags[:11, 1].any()     # 5 moving ticks, then > 100 counts of travel
