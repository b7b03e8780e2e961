"""The PLC's ADS interface: symbols, their packed structures and sizes (pure: numpy only).

One layout for the bridge (ads_transport), the PLC emulator and the Structured Text of the PLC
(``{attribute 'pack_mode' := '1'}`` structures, docs/bridge.md). Every structure is packed (no
padding), little-endian, in PLC axis order (index = axis - 1). A layout change bumps
:data:`LAYOUT_VERSION`, which the PLC serves as ``GVL_Bridge.nLayoutVersion`` and the bridge checks.

Symbols (``GVL_Bridge.``):

* ``stHeader`` (ST_PlcHeader, read each batch): the newest feedback tick, the next ring tick the
  PLC takes, its heartbeat, the bridge heartbeat it saw last, underruns, late slots, its fault;
* ``aSetpoint`` (ARRAY[0..RING_SLOTS-1] OF ST_Setpoint, written ahead): the CSP set-points of
  tick k in slot k mod RING_SLOTS, stamped with k, and where they lie on the drive paths (the path,
  the sample, the rate, and the path that follows it at its end: DriveCommand.next_path_id);
* ``aFeedback`` (ARRAY[0..FEEDBACK_SLOTS-1] OF ST_Feedback, read in batches): the drive feedback of
  tick k in slot k mod FEEDBACK_SLOTS;
* ``stBridge`` (ST_BridgeControl, written): the bridge's heartbeat and run (epoch);
* ``aPathHeader`` / ``aPathPosition`` / ``aPathStatic`` / ``aPathVelocity``: MAX_PATHS drive paths in
  drive units for the PLC's own stop along the path (header valid only once its arrays are written);
* ``nLayoutVersion`` (UDINT).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LAYOUT_VERSION = 2            # 2: ST_Setpoint.nNextPathId (plans back to back)
NUM_AXES = 8                 # ARRAY[1..8] in the PLC program (one AX8000 channel per cable)
RING_SLOTS = 64              # set-point ring: > the queue's capacity (32 ticks) + the write-ahead
FEEDBACK_SLOTS = 64          # feedback ring: 64 ms of states the bridge can fall behind by
MAX_PATHS = 4                # as setpoint_queue.MAX_PATHS
PATH_MAX_SAMPLES = 4000      # 4 s of 1 ms samples per path
FAULT_TEXT_BYTES = 120       # STRING(119)

#: index group of the PLC's memory (%M, TwinCAT 3 PLC port 851) and the symbol-version group
INDEX_GROUP_MEMORY = 0x4020
INDEX_GROUP_SYMBOL_VERSION = 0xF008     # ADSIGRP_SYM_VERSION: one byte, changes with every online change
AMS_PORT_PLC = 851                       # TwinCAT 3 PLC runtime 1

# PLC-side fault codes (stHeader.nFaultCode)
PLC_FAULT_NONE = 0
PLC_FAULT_BRIDGE_HEARTBEAT = 1           # the bridge's heartbeat stopped while it streamed
PLC_FAULT_RING_OVERRUN = 2               # a slot for a tick RING_SLOTS or more ahead overwrote one not taken
PLC_FAULT_PATH = 3                       # a drive path the PLC could not take (its text says why)
#: the PLC faults (PLC_FAULT_BRIDGE_HEARTBEAT) after this many cycles without a new bridge heartbeat
BRIDGE_HEARTBEAT_TIMEOUT_TICKS = 50


def header_dtype() -> np.dtype:
    return np.dtype([("nCycle", "<u8"), ("nReadTick", "<u8"), ("nHeartbeat", "<u4"), ("nBridgeHeartbeat", "<u4"),
                     ("nUnderruns", "<u4"), ("nLateSlots", "<u4"), ("nFaultCode", "<u4"),
                     ("sFault", f"S{FAULT_TEXT_BYTES}"), ("aPathLoaded", "<u4", (MAX_PATHS,)),
                     ("nPathsRefused", "<u4")])


def setpoint_dtype(m: int = NUM_AXES) -> np.dtype:
    return np.dtype([("nTick", "<u8"), ("nPathId", "<u4"), ("nNextPathId", "<u4"), ("fPathSample", "<f8"),
                     ("fPathRate", "<f8"),
                     ("aEnable", "u1", (m,)), ("aTargetPosition", "<i4", (m,)), ("aVelocityOffset", "<i4", (m,)),
                     ("aTorqueOffset", "<i2", (m,))])


def feedback_dtype(m: int = NUM_AXES) -> np.dtype:
    return np.dtype([("nTick", "<u8"), ("nQueueSource", "u1"), ("nPlcStarved", "<u4"),
                     ("aStatusword", "<u2", (m,)), ("aErrorCode", "<u2", (m,)), ("aControlword", "<u2", (m,)),
                     ("aQueueBits", "<u2", (m,)), ("aPositionActual", "<i4", (m,)),
                     ("aVelocityActual", "<i4", (m,)), ("aTorqueActual", "<i2", (m,)),
                     ("aFollowingError", "<i4", (m,))])


def bridge_dtype() -> np.dtype:
    return np.dtype([("nHeartbeat", "<u4"), ("nEpoch", "<u8")])


def path_header_dtype() -> np.dtype:
    return np.dtype([("nPathId", "<u4"), ("nSamples", "<u4"), ("fStopTime", "<f8"), ("nFadeTicks", "<u4"),
                     ("bValid", "u1")])


@dataclass(frozen=True)
class Symbol:
    name: str
    offset: int          # in INDEX_GROUP_MEMORY
    size: int
    plc_type: str        # the declared type (for the symbol table)
    ads_type: int        # pyads ADST_* of the symbol (ADST_BIGTYPE 65 for structures and arrays)


ADST_UINT32 = 19
ADST_BIGTYPE = 65


@dataclass(frozen=True)
class Layout:
    """Where each symbol lives in the PLC's memory for ``m`` axes (offsets packed from 0)."""

    m: int
    header: np.dtype
    setpoint: np.dtype
    feedback: np.dtype
    bridge: np.dtype
    path_header: np.dtype
    symbols: dict[str, Symbol]

    @property
    def memory_size(self) -> int:
        last = max(self.symbols.values(), key=lambda s: s.offset)
        return last.offset + last.size

    def sym(self, short: str) -> Symbol:
        return self.symbols[f"GVL_Bridge.{short}"]

    def setpoint_offset(self, tick: int) -> int:
        return self.sym("aSetpoint").offset + (int(tick) % RING_SLOTS) * self.setpoint.itemsize

    def feedback_offset(self, tick: int) -> int:
        return self.sym("aFeedback").offset + (int(tick) % FEEDBACK_SLOTS) * self.feedback.itemsize

    def path_row_offset(self, array: str, slot: int, sample: int) -> int:
        """Offset of sample ``sample`` of path slot ``slot`` in aPathPosition / aPathStatic / aPathVelocity."""
        return self.sym(array).offset + ((int(slot) * PATH_MAX_SAMPLES + int(sample)) * self.m) * 4


def make_layout(m: int = NUM_AXES) -> Layout:
    if not 1 <= int(m) <= 64:
        raise ValueError(f"axes: expected 1..64, got {m}")
    m = int(m)
    hd, sp, fb, br, ph = header_dtype(), setpoint_dtype(m), feedback_dtype(m), bridge_dtype(), path_header_dtype()
    path_values = MAX_PATHS * PATH_MAX_SAMPLES * m
    entries = [
        ("nLayoutVersion", 4, "UDINT", ADST_UINT32),
        ("stHeader", hd.itemsize, "ST_PlcHeader", ADST_BIGTYPE),
        ("stBridge", br.itemsize, "ST_BridgeControl", ADST_BIGTYPE),
        ("aSetpoint", RING_SLOTS * sp.itemsize, f"ARRAY [0..{RING_SLOTS - 1}] OF ST_Setpoint", ADST_BIGTYPE),
        ("aFeedback", FEEDBACK_SLOTS * fb.itemsize, f"ARRAY [0..{FEEDBACK_SLOTS - 1}] OF ST_Feedback", ADST_BIGTYPE),
        ("aPathHeader", MAX_PATHS * ph.itemsize, f"ARRAY [0..{MAX_PATHS - 1}] OF ST_PathHeader", ADST_BIGTYPE),
        ("aPathPosition", path_values * 4, f"ARRAY [0..{path_values - 1}] OF DINT", ADST_BIGTYPE),
        ("aPathStatic", path_values * 4, f"ARRAY [0..{path_values - 1}] OF DINT", ADST_BIGTYPE),
        ("aPathVelocity", path_values * 4, f"ARRAY [0..{path_values - 1}] OF DINT", ADST_BIGTYPE),
    ]
    symbols, offset = {}, 0
    for short, size, plc_type, ads_type in entries:
        name = f"GVL_Bridge.{short}"
        symbols[name] = Symbol(name, offset, size, plc_type, ads_type)
        offset += size
    return Layout(m, hd, sp, fb, br, ph, symbols)


# ---------------------------------------------------------------------------------------------
# the same layout as IEC 61131-3 Structured Text (plc/*.st: generated, checked equal by a test)

_ST_TYPES = {"<u8": "ULINT", "<u4": "UDINT", "<u2": "UINT", "<i4": "DINT", "<i2": "INT", "<f8": "LREAL"}
_BOOLS = {"aEnable", "bValid"}
_COMMENTS = {
    "nCycle": "tick of the newest feedback slot", "nReadTick": "next set-point tick the PLC takes",
    "nHeartbeat": "+1 every PLC cycle", "nBridgeHeartbeat": "the bridge heartbeat seen last",
    "nUnderruns": "cycles without their set-point while streaming", "nLateSlots": "slots for ticks already past",
    "nFaultCode": "PLC_FAULT_* (0: none)", "aPathLoaded": "path ids the PLC holds",
    "nTick": "the tick this slot is for", "nPathId": "DrivePath id (0: on no path)",
    "nNextPathId": "the path that follows nPathId at its end (plans back to back; 0: none)",
    "fPathSample": "sample on that path", "fPathRate": "path samples per tick", "aEnable": "axis wanted enabled",
    "aTargetPosition": "0x607A", "aVelocityOffset": "0x60B1 [counts/s]", "aTorqueOffset": "0x60B2 [per mille]",
    "nQueueSource": "the PLC queue's DriveState.command_source", "nPlcStarved": "the PLC queue's starved ticks",
    "aStatusword": "0x6041", "aErrorCode": "0x603F", "aControlword": "0x6040 sent", "aQueueBits":
    "DriveState bits 1, 5-7 of the PLC queue", "aPositionActual": "0x6064", "aVelocityActual": "0x606C",
    "aTorqueActual": "0x6077 [per mille]", "aFollowingError": "0x60F4", "nEpoch": "the bridge's drive run",
    "nSamples": "N", "fStopTime": "stop_time_s", "nFadeTicks": "correction_fade_ticks",
    "bValid": "TRUE once the arrays are written", "ST_BridgeControl.nHeartbeat": "+1 with every write of the bridge",
}


def _st_type(name: str, base: np.dtype, shape: tuple[int, ...]) -> str:
    if base.kind == "S":
        t = f"STRING({base.itemsize - 1})"
    elif base.itemsize == 1:
        t = "BOOL" if name in _BOOLS else "USINT"
    else:
        t = _ST_TYPES[base.str]
    if not shape:
        return t
    lo = 1 if name.startswith("a") and shape[0] != MAX_PATHS else 0      # axes 1..m; path slots 0..3
    return f"ARRAY [{lo}..{lo + shape[0] - 1}] OF {t}"


def structured_text(m: int = NUM_AXES) -> dict[str, str]:
    """The PLC's data types and global variables for this layout, as Structured Text files."""
    lay = make_layout(m)
    head = (f"(* generated from corhda_bridge.plc_layout (LAYOUT_VERSION {LAYOUT_VERSION}, {m} axes): do not edit, "
            "regenerate *)\n")
    types = [head]
    for name, dt in (("ST_PlcHeader", lay.header), ("ST_Setpoint", lay.setpoint), ("ST_Feedback", lay.feedback),
                     ("ST_BridgeControl", lay.bridge), ("ST_PathHeader", lay.path_header)):
        fields = []
        for field in dt.names:
            base, _ = dt.fields[field][:2]
            sub, shape = (base.subdtype if base.subdtype else (base, ()))
            text = _COMMENTS.get(f"{name}.{field}", _COMMENTS.get(field, ""))
            comment = f" (* {text} *)" if text else ""
            fields.append(f"        {field} : {_st_type(field, sub, shape)};{comment}\n")
        types.append("{attribute 'pack_mode' := '1'}\nTYPE " + name + " :\n    STRUCT\n" + "".join(fields)
                     + "    END_STRUCT\nEND_TYPE\n")
    glob = [head, "{attribute 'qualified_only'}\nVAR_GLOBAL CONSTANT\n",
            f"    LAYOUT_VERSION : UDINT := {LAYOUT_VERSION};\n    NUM_AXES : INT := {m};\n",
            f"    RING_SLOTS : UDINT := {RING_SLOTS};\n    FEEDBACK_SLOTS : UDINT := {FEEDBACK_SLOTS};\n",
            f"    MAX_PATHS : UDINT := {MAX_PATHS};\n    PATH_MAX_SAMPLES : UDINT := {PATH_MAX_SAMPLES};\n",
            f"    PLC_FAULT_BRIDGE_HEARTBEAT : UDINT := {PLC_FAULT_BRIDGE_HEARTBEAT};\n",
            f"    PLC_FAULT_RING_OVERRUN : UDINT := {PLC_FAULT_RING_OVERRUN};\n",
            f"    PLC_FAULT_PATH : UDINT := {PLC_FAULT_PATH};\nEND_VAR\n",
            "{attribute 'qualified_only'}\nVAR_GLOBAL\n"]
    for sym in lay.symbols.values():
        short = sym.name.split(".", 1)[1]
        init = " := LAYOUT_VERSION" if short == "nLayoutVersion" else ""
        glob.append(f"    {short} : {sym.plc_type}{init}; (* {sym.size} bytes *)\n")
    glob.append("END_VAR\n")
    return {"corhda_bridge_types.st": "\n".join(types), "GVL_Bridge.st": "".join(glob)}
