"""The PLC program's Structured Text (src/corhda_bridge/plc) and its Python mirror, side by side.

* :func:`generated`: the ST files made from Python (a test checks them equal to the files):
  the ADS interface (:func:`corhda_bridge.plc_layout.structured_text`) and ``GVL_DriveSide.st``,
  the drive side's rules as numbers: :func:`corhda_drive.setpoint_queue.drive_limits` of the
  nominal robot (as the bridge's own queue uses them), the queue's tick counts, the heartbeat
  timeout, the DriveState bits and command sources the PLC reports;
* :data:`MIRRORS`: every program organisation unit and method of the hand-written ST and the
  Python it mirrors (the emulator runs the Python; the ST is parsed, not run, here);
  :func:`st_units` lists the ST's units, so a test finds one without its mirror and a mirror
  that no longer exists.

Pure: no rclpy, no blark (the parse is the test's, in blark's own venv).
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

from corhda_drive import drive_io
from corhda_drive import setpoint_queue as sq

from . import plc_layout as pl

PLC_DIR = Path(__file__).resolve().parents[1] / "plc"

#: ST unit (POU or FB.method) -> the Python it mirrors (module.qualname)
MIRRORS: dict[str, str] = {
    # FB_SetpointQueue.st
    "F_Rint": "numpy.rint",
    "F_AnyEnabled": "numpy.any",
    "FB_SetpointQueue": "corhda_drive.setpoint_queue.SetpointQueue",
    "FB_SetpointQueue.M_Reset": "corhda_drive.setpoint_queue.SetpointQueue.reset",
    "FB_SetpointQueue.M_AddPath": "corhda_drive.setpoint_queue.SetpointQueue.add_path",
    "FB_SetpointQueue.M_Take": "corhda_drive.setpoint_queue.SetpointQueue.take",
    "FB_SetpointQueue.M_Implausible": "corhda_drive.setpoint_queue.SetpointQueue._implausible",
    "FB_SetpointQueue.M_Apply": "corhda_drive.setpoint_queue.SetpointQueue._apply",
    "FB_SetpointQueue.M_NewBranch": "corhda_drive.setpoint_queue.SetpointQueue._new_branch",
    "FB_SetpointQueue.M_Advance": "corhda_drive.setpoint_queue._Branch.advance",
    "FB_SetpointQueue.M_Setpoint": "corhda_drive.drive_io.DrivePath.setpoint",
    "FB_SetpointQueue.M_Starve": "corhda_drive.setpoint_queue.SetpointQueue._starve",
    "FB_SetpointQueue.M_Out": "corhda_drive.setpoint_queue.SetpointQueue._out",
    "FB_SetpointQueue.M_StatusBits": "corhda_drive.setpoint_queue.SetpointQueue.with_status",
    # FB_Cia402Master.st
    "F_Cia402State": "corhda_bridge.cia402.decode_state",
    "FB_Cia402Master": "corhda_bridge.cia402.Cia402Master.controlword",
    # FB_Ax8000Axis.st
    "FB_Ax8000Axis": "corhda_bridge.plc_emulator.EmulatedDrives",
    "FB_Ax8000Axis.M_Command": "corhda_bridge.plc_emulator.EmulatedDrives.cycle",
    "FB_Ax8000Axis.M_Feedback": "corhda_bridge.plc_emulator.EmulatedDrives.record",
    "FB_Ax8000Axis.M_Hold": "corhda_bridge.core.BridgeCore.hold_of",
    # MAIN.st
    "MAIN": "corhda_bridge.plc_emulator.PlcEmulator._loop",
    "FB_PlcProgram": "corhda_bridge.plc_emulator.PlcProgram.cycle",
    "FB_PlcProgram.M_Start": "corhda_bridge.plc_emulator.PlcEmulator.__init__",
    "FB_PlcProgram.M_Fault": "corhda_bridge.plc_emulator.PlcProgram._fault",
    "FB_PlcProgram.M_TakePaths": "corhda_bridge.plc_emulator.PlcProgram._take_paths",
    "FB_PlcProgram.M_Publish": "corhda_bridge.plc_emulator.PlcProgram.publish",
    "F_CommandSource": "corhda_drive.setpoint_queue.COMMAND_SOURCE",
}

#: ST units with no Python counterpart, and why
NOT_MIRRORED: dict[str, str] = {
    "FB_Ax8000Axis.M_FollowingError": "reads the axis's 0x60F4 input (the emulator reads its feedback array)",
}

_UNIT = re.compile(r"^(PROGRAM|FUNCTION_BLOCK|FUNCTION|METHOD)\s+(\w+)", re.M)
_COMMENT = re.compile(r"\(\*.*?\*\)", re.S)


def st_units(text: str) -> list[str]:
    """The POUs of an ST file and their methods (``FB.M_x``: a METHOD belongs to the FUNCTION_BLOCK
    or PROGRAM before it, as in a plain-text TwinCAT export), in file order, comments skipped."""
    out: list[str] = []
    owner = ""
    for kind, name in _UNIT.findall(_COMMENT.sub(lambda m: "\n" * m.group(0).count("\n"), text)):
        if kind == "METHOD":
            if not owner:
                raise ValueError(f"METHOD {name} outside a FUNCTION_BLOCK or PROGRAM")
            out.append(f"{owner}.{name}")
            continue
        if kind in ("PROGRAM", "FUNCTION_BLOCK"):
            owner = name
        out.append(name)
    return out


def split_target(dotted: str) -> tuple[str, str]:
    """(module, qualname) of a ``module.qualname`` name (ImportError if no prefix of it is a module)."""
    parts = dotted.split(".")
    for i in range(len(parts) - 1, 0, -1):
        module = ".".join(parts[:i])
        try:
            importlib.import_module(module)
        except ModuleNotFoundError:
            continue
        return module, ".".join(parts[i:])
    raise ImportError(f"no module in {dotted!r}")


def resolve(dotted: str) -> object:
    """The Python object named ``module.qualname`` (ImportError / AttributeError if there is none)."""
    module, qualname = split_target(dotted)
    obj: object = importlib.import_module(module)
    for attr in qualname.split("."):
        obj = getattr(obj, attr)
    return obj


def _lreal(x: float) -> str:
    text = repr(float(x))
    return text if ("." in text or "E" in text.upper()) else text + ".0"


def drive_side_text(robot_name: str = "corhda") -> str:
    """GVL_DriveSide.st: the numbers of the drive side's rules for ``robot_name``'s nominal winch and drive."""
    from corhda_kinematics.robot import load_robot

    robot = load_robot(robot_name)
    period = float(robot.period_s)
    lim = sq.drive_limits(robot, period)
    consts = [
        ("PERIOD_S", "LREAL", _lreal(period), "the task's cycle [s]"),
        ("EXTRAPOLATE_TICKS", "UDINT", sq.DEFAULT_EXTRAPOLATE_TICKS, "starved cycles continued before the stop"),
        ("HOLD_TICKS", "UDINT", sq.DEFAULT_HOLD_TICKS, "cycles held at rest before the brakes"),
        ("ACK_AT_REST_TICKS", "UDINT", sq.ACK_AT_REST_TICKS, "at rest this long before a stop is acknowledged"),
        ("FE_WINDOW_TICKS", "UDINT", sq.FE_WINDOW_TICKS, "cycles in a row beyond the FE window that fault"),
        ("MAX_STEP_COUNTS", "LREAL", _lreal(lim["max_step_counts"]), "plausibility: step per cycle (speed)"),
        ("MAX_STEP_CHANGE_COUNTS", "LREAL", _lreal(lim["max_step_change_counts"]),
         "plausibility: change of step (acceleration, torque)"),
        ("MAX_START_STEP_COUNTS", "LREAL", _lreal(lim["max_start_step_counts"]), "plausibility: step from rest"),
        ("FE_WINDOW_COUNTS", "LREAL", _lreal(lim["fe_window_counts"]), "following-error window [counts]"),
        ("BRIDGE_HEARTBEAT_TIMEOUT_TICKS", "UDINT", pl.BRIDGE_HEARTBEAT_TIMEOUT_TICKS,
         "the bridge's heartbeat unchanged this long: PLC fault 1"),
        ("NO_TICK", "ULINT", "16#FFFFFFFFFFFFFFFF", "a ring slot never written"),
        ("STATUS_FAULT", "UINT", drive_io.STATUS_FAULT, "DriveState bit 1"),
        ("STATUS_SETPOINT_EXTRAPOLATED", "UINT", drive_io.STATUS_SETPOINT_EXTRAPOLATED, "DriveState bit 5"),
        ("STATUS_QUICK_STOP", "UINT", drive_io.STATUS_QUICK_STOP, "DriveState bit 6"),
        ("STATUS_SETPOINT_REFUSED", "UINT", drive_io.STATUS_SETPOINT_REFUSED, "DriveState bit 7"),
    ] + [(f"COMMAND_{name}", "USINT", getattr(drive_io, f"COMMAND_{name}"), "DriveState.command_source")
         for name in ("IDLE", "APPLIED", "EXTRAPOLATED", "HELD", "QUICK_STOP", "STOPPING")]
    lines = [f"(* generated by corhda_bridge.plc_source.drive_side_text({robot_name!r}): drive_limits of robot "
             f"{robot.name}, period {period} s: do not edit, regenerate *)\n",
             "{attribute 'qualified_only'}\nVAR_GLOBAL CONSTANT\n"]
    lines += [f"    {name} : {typ} := {value}; (* {why} *)\n" for name, typ, value, why in consts]
    lines.append("END_VAR\n")
    return "".join(lines)


def generated() -> dict[str, str]:
    """Every generated file of plc/ (name -> text)."""
    out = dict(pl.structured_text())
    out["GVL_DriveSide.st"] = drive_side_text()
    return out


def write_generated(directory: Path = PLC_DIR) -> list[Path]:
    """Regenerate plc/'s generated files; the paths written."""
    paths = []
    for name, text in generated().items():
        path = Path(directory) / name
        path.write_text(text)
        paths.append(path)
    return paths


if __name__ == "__main__":
    for p in write_generated():
        print(p)
