"""The one status-bit / command-source table (corhda_kinematics.drive_io) is DriveState.msg's, both ways,
and the modules that name the bits take them from it."""

from __future__ import annotations

from corhda_msgs.msg import DriveState

from corhda_kinematics import drive_io


def _constants(obj, prefixes=("STATUS_", "COMMAND_")) -> dict[str, int]:
    return {n: int(getattr(obj, n)) for n in dir(obj) if n.startswith(prefixes) and isinstance(getattr(obj, n), int)}


def test_the_table_is_the_messages_both_ways():
    assert _constants(drive_io) == _constants(DriveState)


def test_the_drive_side_the_controller_and_the_report_name_the_same_bits():
    from corhda_control.core import ControllerCore
    from corhda_hw_sim import drive
    from corhda_hw_sim import setpoint_queue as sq
    from corhda_tools import report

    for name, bit in _constants(drive, ("STATUS_",)).items():
        assert bit == getattr(drive_io, name), name
    assert ControllerCore.STATUS_QUICK_STOP == drive_io.STATUS_QUICK_STOP
    assert ControllerCore.STATUS_BRAKE_ENGAGED == drive_io.STATUS_BRAKE_ENGAGED
    assert report.DRIVE_STATUS_QUICK_STOP == drive_io.STATUS_QUICK_STOP
    for event, code in sq.COMMAND_SOURCE.items():
        assert code == getattr(drive_io, f"COMMAND_{event.upper()}"), event
