"""hw_sim takes a serialized DriveCommand (its subscription is raw: corhda_ros.drive_wire) into the
drive's arrays checking it once, by the drive's own rules (DriveCommand.make), plus the cable count
and the drive run's epoch: what is refused is counted, named with its tick, and nothing reaches the
queue."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from corhda_msgs.msg import DriveCommand
from rclpy.serialization import serialize_message

from corhda_hw_sim.hw_sim_node import HwSimNode
from corhda_ros.drive_wire import DriveCommandReader

M = 8
EPOCH = 0x1234_5679


class _Log:
    def __init__(self) -> None:
        self.errors: list[str] = []

    def error(self, text: str, **_kw: object) -> None:
        self.errors.append(text)


def _drive():
    log = _Log()
    return SimpleNamespace(m=M, epoch=EPOCH, rejected_commands=0, get_logger=lambda: log, log=log,
                           _command_wire=DriveCommandReader(M))


def _msg(**kw) -> bytes:
    msg = DriveCommand()
    msg.epoch, msg.tick, msg.num_cables, msg.enable = EPOCH, 7, M, True
    msg.position_counts = list(range(100, 100 + M))
    msg.velocity_ff_counts_per_s = [0.5] * M
    msg.path_id, msg.path_sample, msg.path_rate = 3, 12.5, 0.75
    for k, v in kw.items():
        setattr(msg, k, v)
    return serialize_message(msg)


def test_a_valid_command_gives_the_drive_arrays():
    d = _drive()
    got = HwSimNode._to_arrays(d, _msg())
    assert got is not None and d.rejected_commands == 0
    c, fields = got
    assert (fields["tick"], fields["epoch"]) == (7, EPOCH)
    assert c.position_counts.dtype == np.int64 and c.position_counts.tolist() == list(range(100, 100 + M))
    np.testing.assert_array_equal(c.velocity_ff_counts_per_s, 0.5)
    assert c.enable.shape == (M,) and c.enable.all()
    assert (c.path_id, c.path_sample, c.path_rate) == (3, 12.5, 0.75)


@pytest.mark.parametrize("bad, why", [
    ({"num_cables": M - 1}, "num_cables"),
    ({"epoch": EPOCH + 2}, "epoch"),
    ({"position_counts": list(range(M - 1)), "num_cables": M}, "position_counts"),
    ({"velocity_ff_counts_per_s": [float("nan")] * M}, "velocity_ff"),
    ({"path_rate": 1.5}, "path_rate"),
    ({"path_sample": float("nan")}, "path_sample"),
])
def test_a_command_breaking_the_contract_is_refused_and_counted(bad, why):
    d = _drive()
    assert HwSimNode._to_arrays(d, _msg(**bad)) is None
    assert d.rejected_commands == 1 and why in d.log.errors[0] and "for tick 7 refused" in d.log.errors[0]
