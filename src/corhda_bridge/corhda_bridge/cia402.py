"""CiA 402 (IEC 61800-7-201) for CORHDA's servo drives, transport-neutral: no rclpy, no ADS, no EtherCAT.

What is here:

* the drive state machine: statusword decoding (0x6041), controlword commands (0x6040), the
  standard's transition table (0-16), a drive-side model (:class:`DriveStateMachine`: what a drive
  does with each controlword, faults, fault reset on the rising edge of controlword bit 7) and the
  master side (:class:`Cia402Master`: the controlword that brings a drive to the requested state,
  the enable sequence);
* the objects of cyclic synchronous position (CSP, mode 8) process data, with their types;
* unit conversions between the drive contract (corhda_drive.drive_io: cable order, counts
  with the cable paying out as the angle grows, torque positive in the tensioning sense) and the
  drives (PLC axis order, 32-bit counts from each drive's encoder reference, torque in per mille of
  the motor's rated torque), per axis from a YAML (:func:`load_axis_mapping`).

Sign conventions of the mapping (checked at commissioning, docs/bridge.md): drive position
p_d = direction * (p - encoder_reference_counts); drive velocity v_d = direction * v; the drive's
torque is positive in its own positive direction, and the contract's torque is positive reeling in
(the contract angle decreasing), so tau_d = -direction * tau; 0x60F4 is taken as position actual -
position demand (the drive manual's sign; ``fe_sign`` -1 flips it), FE = fe_sign * direction * FE_d.
"""

from __future__ import annotations

import enum
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from corhda_drive.drive_io import STATUS_BRAKE_ENGAGED, STATUS_ENABLED, STATUS_FAULT, STATUS_TORQUE_LIMIT, DrivePath
from corhda_drive.setpoint_queue import STATUS_QUICK_STOP
from corhda_kinematics import schema


class Cia402Error(ValueError):
    """A statusword, controlword, value or mapping the CiA 402 layer cannot take (one line)."""


# ---------------------------------------------------------------------------------------------
# statusword 0x6041 and controlword 0x6040 bits

SW_READY_TO_SWITCH_ON = 1 << 0
SW_SWITCHED_ON = 1 << 1
SW_OPERATION_ENABLED = 1 << 2
SW_FAULT = 1 << 3
SW_VOLTAGE_ENABLED = 1 << 4
SW_QUICK_STOP = 1 << 5           # active low: 0 while a quick stop is active
SW_SWITCH_ON_DISABLED = 1 << 6
SW_WARNING = 1 << 7
SW_REMOTE = 1 << 9
SW_TARGET_REACHED = 1 << 10
SW_INTERNAL_LIMIT = 1 << 11      # a limit (torque, speed) is active
SW_CSP_FOLLOWING = 1 << 12       # CSP: the drive follows the target position
SW_CSP_FOLLOWING_ERROR = 1 << 13  # CSP: following error (0x6065 / 0x6066)

CW_SWITCH_ON = 1 << 0
CW_ENABLE_VOLTAGE = 1 << 1
CW_QUICK_STOP = 1 << 2           # active low
CW_ENABLE_OPERATION = 1 << 3
CW_FAULT_RESET = 1 << 7
CW_HALT = 1 << 8


class State(enum.IntEnum):
    """The eight states of the CiA 402 power drive system."""

    NOT_READY_TO_SWITCH_ON = 0
    SWITCH_ON_DISABLED = 1
    READY_TO_SWITCH_ON = 2
    SWITCHED_ON = 3
    OPERATION_ENABLED = 4
    QUICK_STOP_ACTIVE = 5
    FAULT_REACTION_ACTIVE = 6
    FAULT = 7


# (mask, value) of each state's statusword pattern, and the bits a drive reports in it
_PATTERNS: tuple[tuple[State, int, int], ...] = (
    (State.NOT_READY_TO_SWITCH_ON, 0x4F, 0x00),
    (State.SWITCH_ON_DISABLED, 0x4F, 0x40),
    (State.READY_TO_SWITCH_ON, 0x6F, 0x21),
    (State.SWITCHED_ON, 0x6F, 0x23),
    (State.OPERATION_ENABLED, 0x6F, 0x27),
    (State.QUICK_STOP_ACTIVE, 0x6F, 0x07),
    (State.FAULT_REACTION_ACTIVE, 0x4F, 0x0F),
    (State.FAULT, 0x4F, 0x08),
)
_STATE_BITS = {State.NOT_READY_TO_SWITCH_ON: 0x00, State.SWITCH_ON_DISABLED: 0x40,
               State.READY_TO_SWITCH_ON: 0x21, State.SWITCHED_ON: 0x23, State.OPERATION_ENABLED: 0x27,
               State.QUICK_STOP_ACTIVE: 0x07, State.FAULT_REACTION_ACTIVE: 0x0F, State.FAULT: 0x08}
#: states with the power stage on (torque produced)
TORQUE_STATES = frozenset({State.OPERATION_ENABLED, State.QUICK_STOP_ACTIVE, State.FAULT_REACTION_ACTIVE})


def decode_state(statusword: int) -> State:
    """The state a statusword reports; Cia402Error for a pattern the standard does not define.
    ST: F_Cia402State (plc/FB_Cia402Master.st; Unknown there instead of the error)."""
    sw = int(statusword)
    if not 0 <= sw <= 0xFFFF:
        raise Cia402Error(f"statusword {statusword!r}: expected a 16-bit value")
    for state, mask, value in _PATTERNS:
        if sw & mask == value:
            return state
    raise Cia402Error(f"statusword 0x{sw:04X}: no CiA 402 state has this pattern (bits 0-6)")


def statusword_of(state: State, extra: int = 0) -> int:
    """A statusword reporting ``state`` (voltage enabled while the power stage is on), plus ``extra``
    bits outside the state pattern (remote, internal limit, ...)."""
    sw = _STATE_BITS[State(state)]
    if state in TORQUE_STATES or state in (State.READY_TO_SWITCH_ON, State.SWITCHED_ON):
        sw |= SW_VOLTAGE_ENABLED
    return sw | (int(extra) & ~0x6F & 0xFFFF)


class Command(enum.Enum):
    """Device control commands (controlword bits 0-3 and 7)."""

    SHUTDOWN = "shutdown"
    SWITCH_ON = "switch on"                  # also "disable operation" (same bits)
    ENABLE_OPERATION = "enable operation"    # also "switch on + enable operation"
    DISABLE_VOLTAGE = "disable voltage"
    QUICK_STOP = "quick stop"
    FAULT_RESET = "fault reset"              # the rising edge of bit 7


#: the controlword of each command (bit 7 clear; FAULT_RESET sets it)
CONTROLWORD = {Command.SHUTDOWN: 0x06, Command.SWITCH_ON: 0x07, Command.ENABLE_OPERATION: 0x0F,
               Command.DISABLE_VOLTAGE: 0x00, Command.QUICK_STOP: 0x02, Command.FAULT_RESET: 0x80}
DISABLE_OPERATION = Command.SWITCH_ON


def decode_command(controlword: int, previous: int = 0) -> Command | None:
    """The command a controlword gives (``previous``: the controlword of the cycle before, for the
    fault reset edge); None for a bit pattern that is no command (e.g. 0x0B)."""
    cw = int(controlword)
    if not 0 <= cw <= 0xFFFF:
        raise Cia402Error(f"controlword {controlword!r}: expected a 16-bit value")
    if cw & CW_FAULT_RESET:
        return Command.FAULT_RESET if not int(previous) & CW_FAULT_RESET else None
    if cw & 0x02 == 0x00:
        return Command.DISABLE_VOLTAGE
    if cw & 0x06 == 0x02:
        return Command.QUICK_STOP
    low = cw & 0x0F
    if low in (0x06, 0x0E):
        return Command.SHUTDOWN
    if low == 0x07:
        return Command.SWITCH_ON
    if low == 0x0F:
        return Command.ENABLE_OPERATION
    return None


@dataclass(frozen=True)
class Transition:
    number: int
    source: State | None           # None: from any state (13, a fault)
    trigger: Command | str         # a command, or "auto" / "fault"
    target: State


#: the standard's transition table (IEC 61800-7-201, 6.3.2; CiA 402-2, 3.3)
TRANSITIONS: tuple[Transition, ...] = (
    Transition(1, State.NOT_READY_TO_SWITCH_ON, "auto", State.SWITCH_ON_DISABLED),
    Transition(2, State.SWITCH_ON_DISABLED, Command.SHUTDOWN, State.READY_TO_SWITCH_ON),
    Transition(3, State.READY_TO_SWITCH_ON, Command.SWITCH_ON, State.SWITCHED_ON),
    Transition(4, State.SWITCHED_ON, Command.ENABLE_OPERATION, State.OPERATION_ENABLED),
    Transition(5, State.OPERATION_ENABLED, DISABLE_OPERATION, State.SWITCHED_ON),
    Transition(6, State.SWITCHED_ON, Command.SHUTDOWN, State.READY_TO_SWITCH_ON),
    Transition(7, State.READY_TO_SWITCH_ON, Command.DISABLE_VOLTAGE, State.SWITCH_ON_DISABLED),
    Transition(7, State.READY_TO_SWITCH_ON, Command.QUICK_STOP, State.SWITCH_ON_DISABLED),
    Transition(8, State.OPERATION_ENABLED, Command.SHUTDOWN, State.READY_TO_SWITCH_ON),
    Transition(9, State.OPERATION_ENABLED, Command.DISABLE_VOLTAGE, State.SWITCH_ON_DISABLED),
    Transition(10, State.SWITCHED_ON, Command.DISABLE_VOLTAGE, State.SWITCH_ON_DISABLED),
    Transition(10, State.SWITCHED_ON, Command.QUICK_STOP, State.SWITCH_ON_DISABLED),
    Transition(11, State.OPERATION_ENABLED, Command.QUICK_STOP, State.QUICK_STOP_ACTIVE),
    Transition(12, State.QUICK_STOP_ACTIVE, Command.DISABLE_VOLTAGE, State.SWITCH_ON_DISABLED),
    Transition(12, State.QUICK_STOP_ACTIVE, "auto", State.SWITCH_ON_DISABLED),   # quick stop option 1-4
    Transition(13, None, "fault", State.FAULT_REACTION_ACTIVE),
    Transition(14, State.FAULT_REACTION_ACTIVE, "auto", State.FAULT),
    Transition(15, State.FAULT, Command.FAULT_RESET, State.SWITCH_ON_DISABLED),
    Transition(16, State.QUICK_STOP_ACTIVE, Command.ENABLE_OPERATION, State.OPERATION_ENABLED),  # option 5-8
)
_BY_COMMAND = {(t.source, t.trigger): t for t in TRANSITIONS if isinstance(t.trigger, Command)}


def transition_for(state: State, command: Command, quick_stop_option: int = 2) -> Transition | None:
    """The transition ``command`` takes from ``state`` (None: the command is not valid there).
    "Switch on + enable operation" from Ready to switch on takes 3 and 4 in one go (returned: 3)."""
    if command is Command.ENABLE_OPERATION and state is State.READY_TO_SWITCH_ON:
        return _BY_COMMAND[(state, Command.SWITCH_ON)]
    if command is Command.ENABLE_OPERATION and state is State.QUICK_STOP_ACTIVE and quick_stop_option < 5:
        return None
    return _BY_COMMAND.get((state, command))


class DriveStateMachine:
    """One drive's side of CiA 402: what it does with each controlword (one call per cycle).

    Starts in Not ready to switch on; :meth:`power_up` runs transitions 0-1. A fault (:meth:`fault`)
    goes to Fault reaction active from any state (13), and to Fault at the next cycle (14). A fault
    reset (the rising edge of controlword bit 7) leaves Fault (15) only once the cause is gone
    (:meth:`clear_cause`). A quick stop with option code 1-4 (0x605A; default 2) ends in Switch on
    disabled at the next cycle (12); 5-8 stay in Quick stop active until Enable operation (16).
    """

    def __init__(self, quick_stop_option: int = 2) -> None:
        if not 0 <= int(quick_stop_option) <= 8:
            raise Cia402Error(f"quick stop option code {quick_stop_option}: expected 0..8 (0x605A)")
        self.quick_stop_option = int(quick_stop_option)
        self.state = State.NOT_READY_TO_SWITCH_ON
        self.error_code = 0           # 0x603F
        self.cause = False            # the fault's cause still present
        self.extra_bits = SW_REMOTE
        self._previous_cw = 0
        self.refused: Command | None = None   # the last command not valid in its state (None: none)

    @property
    def statusword(self) -> int:
        return statusword_of(self.state, self.extra_bits)

    @property
    def torque_on(self) -> bool:
        return self.state in TORQUE_STATES

    def power_up(self) -> int:
        """Self-test done: Not ready to switch on -> Switch on disabled (transition 1)."""
        if self.state is not State.NOT_READY_TO_SWITCH_ON:
            raise Cia402Error(f"power up from {self.state.name}: the drive is already up")
        self.state = State.SWITCH_ON_DISABLED
        return 1

    def fault(self, error_code: int) -> int:
        """A fault with ``error_code`` (0x603F, e.g. 0x8611 following error): transition 13."""
        if not 0 < int(error_code) <= 0xFFFF:
            raise Cia402Error(f"error code {error_code!r}: expected 1..0xFFFF")
        self.error_code = int(error_code)
        self.cause = True
        if self.state in (State.FAULT_REACTION_ACTIVE, State.FAULT):
            return 0
        self.state = State.FAULT_REACTION_ACTIVE
        return 13

    def clear_cause(self) -> None:
        """The fault's cause is gone: the next fault reset is taken."""
        self.cause = False

    def step(self, controlword: int) -> int:
        """One cycle with ``controlword``: the transition taken (0: none). A command not valid in the
        present state changes nothing (:attr:`refused` names it)."""
        previous, self._previous_cw = self._previous_cw, int(controlword)
        self.refused = None
        if self.state is State.FAULT_REACTION_ACTIVE:
            self.state = State.FAULT
            return 14
        if self.state is State.NOT_READY_TO_SWITCH_ON:
            return 0
        if self.state is State.QUICK_STOP_ACTIVE and self.quick_stop_option < 5:
            self.state = State.SWITCH_ON_DISABLED       # quick stop completed (option 0-4), or disable voltage
            return 12
        cmd = decode_command(controlword, previous)
        if cmd is None:
            return 0
        if self.state is State.FAULT:
            if cmd is Command.FAULT_RESET and not self.cause:
                self.state = State.SWITCH_ON_DISABLED
                self.error_code = 0
                return 15
            if cmd is not Command.FAULT_RESET:
                self.refused = cmd
            return 0
        if cmd is Command.FAULT_RESET:
            return 0                  # no fault: nothing to reset
        t = transition_for(self.state, cmd, self.quick_stop_option)
        if t is None:
            if not self._holds(cmd):
                self.refused = cmd
            return 0
        self.state = t.target
        if t.number == 3 and cmd is Command.ENABLE_OPERATION:
            self.state = State.OPERATION_ENABLED      # switch on + enable operation: 3 then 4
        return t.number

    def _holds(self, cmd: Command) -> bool:
        """``cmd`` keeps the present state (e.g. Enable operation while enabled): not a refusal."""
        return cmd in _KEEPS.get(self.state, ())


_KEEPS = {State.SWITCH_ON_DISABLED: (Command.DISABLE_VOLTAGE, Command.QUICK_STOP),
          State.READY_TO_SWITCH_ON: (Command.SHUTDOWN,), State.SWITCHED_ON: (Command.SWITCH_ON,),
          State.OPERATION_ENABLED: (Command.ENABLE_OPERATION,), State.QUICK_STOP_ACTIVE: (Command.QUICK_STOP,)}


class Cia402Master:
    """The master's side for one drive: the controlword of each cycle from the drive's statusword and
    whether the drive is wanted in Operation enabled.

    Enable sequence: Switch on disabled -> (shutdown) Ready -> (switch on) Switched on -> (enable
    operation) Operation enabled. A drive not wanted enabled is kept in Switched on (power stage
    ready, torque off, brake closed), so enabling it takes one cycle. A faulted drive is reset (one
    cycle with bit 7, after one without) only on a rising edge of the enable request: a fault is
    never acknowledged behind the controller's back. A drive in Quick stop active (its own quick
    stop) is taken to Switch on disabled, never straight back to Operation enabled."""

    def __init__(self) -> None:
        self._want_before = False
        self._reset_pending = False
        self._last_cw = 0

    def controlword(self, statusword: int, enable: bool) -> int:
        # ST: FB_Cia402Master (plc/FB_Cia402Master.st)
        state = decode_state(statusword)
        want = bool(enable)
        if want and not self._want_before and state in (State.FAULT, State.FAULT_REACTION_ACTIVE):
            self._reset_pending = True
        self._want_before = want
        if state is State.FAULT:
            if self._reset_pending and not self._last_cw & CW_FAULT_RESET:
                cw = CONTROLWORD[Command.FAULT_RESET]
                self._reset_pending = False
            else:
                cw = CONTROLWORD[Command.DISABLE_VOLTAGE]
        elif state in (State.NOT_READY_TO_SWITCH_ON, State.FAULT_REACTION_ACTIVE):
            cw = CONTROLWORD[Command.DISABLE_VOLTAGE]
        elif state is State.QUICK_STOP_ACTIVE:
            cw = CONTROLWORD[Command.DISABLE_VOLTAGE]     # never re-enabled from the drive's own quick stop
        elif state is State.SWITCH_ON_DISABLED:
            cw = CONTROLWORD[Command.SHUTDOWN]
        elif state is State.READY_TO_SWITCH_ON:
            cw = CONTROLWORD[Command.SWITCH_ON]
        else:       # Switched on / Operation enabled
            cw = CONTROLWORD[Command.ENABLE_OPERATION if want else DISABLE_OPERATION]
        self._last_cw = cw
        return cw


# ---------------------------------------------------------------------------------------------
# CSP process data objects

MODE_CSP = 8     # 0x6060 modes of operation: cyclic synchronous position


@dataclass(frozen=True)
class OdObject:
    index: int
    name: str
    dtype: str        # IEC 61131-3 type of the PDO entry
    direction: str    # "rx": master -> drive (outputs), "tx": drive -> master (inputs)
    unit: str


OBJECTS: dict[int, OdObject] = {o.index: o for o in (
    OdObject(0x6040, "controlword", "UINT", "rx", "-"),
    OdObject(0x607A, "target position", "DINT", "rx", "counts"),
    OdObject(0x60B1, "velocity offset", "DINT", "rx", "counts/s"),
    OdObject(0x60B2, "torque offset", "INT", "rx", "per mille of rated torque"),
    OdObject(0x6041, "statusword", "UINT", "tx", "-"),
    OdObject(0x6064, "position actual value", "DINT", "tx", "counts"),
    OdObject(0x606C, "velocity actual value", "DINT", "tx", "counts/s"),
    OdObject(0x6077, "torque actual value", "INT", "tx", "per mille of rated torque"),
    OdObject(0x60F4, "following error actual value", "DINT", "tx", "counts"),
    OdObject(0x603F, "error code", "UINT", "tx", "-"),
)}
CSP_RXPDO = (0x6040, 0x607A, 0x60B1, 0x60B2)
CSP_TXPDO = (0x6041, 0x6064, 0x606C, 0x6077, 0x60F4, 0x603F)
RANGES = {"INT": (-2**15, 2**15 - 1), "DINT": (-2**31, 2**31 - 1), "UINT": (0, 2**16 - 1)}
NUMPY_TYPES = {"INT": np.int16, "DINT": np.int32, "UINT": np.uint16}

#: CiA 402 / DS 301 error codes (0x603F) the emulator and the docs use
ERROR_FOLLOWING = 0x8611      # following error
ERROR_GENERIC = 0x1000


def to_pdo(index: int, values, what: str = "") -> np.ndarray:
    """``values`` rounded to object ``index``'s integer type; Cia402Error naming the first out of range."""
    obj = OBJECTS[index]
    lo, hi = RANGES[obj.dtype]
    raw = np.asarray(values, dtype=float)
    v = np.rint(raw)
    bad = ~np.isfinite(v) | (v < lo) | (v > hi)
    if np.any(bad):
        idx = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
        where = f"{what or 'axis'} {idx[-1] + 1}" if idx else (what or "value")
        if len(idx) > 1:
            where += f" (sample {idx[0]})"
        raise Cia402Error(f"{where}: {float(raw[idx]):.6g} does not fit 0x{index:04X} {obj.name} "
                          f"({obj.dtype} {lo}..{hi} {obj.unit})")
    return v.astype(NUMPY_TYPES[obj.dtype])


# ---------------------------------------------------------------------------------------------
# per-axis mapping (YAML)


class AxisMappingError(Cia402Error):
    """A per-axis mapping file that cannot be used (one line)."""


@dataclass(frozen=True)
class Axis:
    cable: int                       # 1-based cable number (Table 4.1 order)
    axis: int                        # 1-based PLC axis (drive channel) that winds it
    direction: int                   # +1: the drive's positive direction pays the cable out
    encoder_reference_counts: int    # the contract's count at which the drive reports 0
    rated_torque_nm: float           # 0x6076: 1000 per mille


#: one axis of the mapping file (encoder references well inside the 64-bit counts)
AXIS = schema.Map({
    "cable": schema.Int(),
    "axis": schema.Int(),
    "direction": schema.Choice((1, -1)),
    "encoder_reference_counts": schema.Int(-2**62, 2**62, lo_open=True, hi_open=True, default=0),
    "rated_torque_nm": schema.Num(0.0, lo_open=True, strings=False, noun="a torque in N m"),
})
#: the per-axis mapping file (config/<robot>_axes.yaml); ``assumptions`` is free text per key
AXIS_MAPPING = schema.Map({
    "robot": schema.Str(default=""),
    "fe_sign": schema.Choice((1, -1), default=1),
    "brake": schema.Bool(default=True),
    "axes": schema.ListOf(AXIS, nonempty=True, expected="a non-empty list, one entry per cable"),
    "assumptions": schema.Map(other=schema.Str(), default={}),
})


@dataclass(frozen=True)
class AxisMapping:
    """The robot's drives as the PLC sees them. Arrays of the contract are in cable order, arrays of
    the PLC (process data) in axis order (index = axis - 1)."""

    robot: str
    axes: tuple[Axis, ...]           # in cable order
    fe_sign: int = 1
    brake: bool = True               # holding brakes close with the torque off (DriveState bit 4)
    source: str = ""

    def __post_init__(self) -> None:
        def vec(name: str, dtype=float) -> np.ndarray:
            v = np.array([getattr(a, name) for a in self.axes], dtype=dtype)
            v.setflags(write=False)
            return v

        # the per-axis arrays, once (the conversions run every 1 ms cycle)
        object.__setattr__(self, "axis_of_cable", vec("axis", np.int64) - 1)   # plc[axis_of_cable] = contract
        object.__setattr__(self, "direction", vec("direction", np.int64))
        object.__setattr__(self, "reference", vec("encoder_reference_counts", np.int64))
        object.__setattr__(self, "rated_torque_nm", vec("rated_torque_nm"))

    @property
    def num_axes(self) -> int:
        return len(self.axes)

    # contract (cable order) -> PLC (axis order)
    def _to_axes(self, v: np.ndarray) -> np.ndarray:
        out = np.empty_like(v)
        out[self.axis_of_cable] = v
        return out

    def _to_cables(self, v: np.ndarray) -> np.ndarray:
        return np.asarray(v)[self.axis_of_cable]

    def _check(self, v, what: str) -> np.ndarray:
        a = np.asarray(v)
        if a.shape != (self.num_axes,):
            raise Cia402Error(f"{what}: expected {self.num_axes} values (one per cable), got shape {a.shape}")
        return a

    def target_position(self, position_counts) -> np.ndarray:
        """0x607A per axis [DINT] from contract set-points [counts, cable order]."""
        p = self._check(position_counts, "position_counts").astype(np.int64)
        return self._to_axes(to_pdo(0x607A, self.direction * (p - self.reference), "cable"))

    def velocity_offset(self, velocity_counts_per_s) -> np.ndarray:
        """0x60B1 per axis [DINT counts/s] from contract feed-forward [counts/s, cable order]."""
        v = self._check(velocity_counts_per_s, "velocity_ff_counts_per_s").astype(float)
        return self._to_axes(to_pdo(0x60B1, self.direction * v, "cable"))

    def torque_offset(self, torque_nm) -> np.ndarray:
        """0x60B2 per axis [per mille] from contract torques [N m, tensioning positive, cable order]."""
        t = self._check(torque_nm, "torque_nm").astype(float)
        return self._to_axes(to_pdo(0x60B2, -self.direction * t / self.rated_torque_nm * 1000.0, "cable"))

    def enable_axes(self, enable) -> np.ndarray:
        e = np.broadcast_to(np.asarray(enable, dtype=bool), (self.num_axes,))
        return self._to_axes(e.copy())

    def position_counts(self, position_actual) -> np.ndarray:
        """Contract positions [counts, cable order] from 0x6064 (or any drive position) per axis."""
        d = self._to_cables(np.asarray(position_actual, dtype=np.int64))
        return self.reference + self.direction * d

    def velocity_counts_per_s(self, velocity_actual) -> np.ndarray:
        return self.direction * self._to_cables(np.asarray(velocity_actual, dtype=float))

    def torque_nm(self, torque_actual_permille) -> np.ndarray:
        return -self.direction * self._to_cables(np.asarray(torque_actual_permille, dtype=float)) \
            * self.rated_torque_nm / 1000.0

    def following_error_counts(self, fe_actual) -> np.ndarray:
        return self.fe_sign * self.direction * self._to_cables(np.asarray(fe_actual, dtype=np.int64))

    def following_error_actual(self, following_error_counts) -> np.ndarray:
        """0x60F4 per axis [DINT] from contract following errors (the drive's view: the emulator)."""
        fe = self._check(following_error_counts, "following_error_counts").astype(np.int64)
        return self._to_axes(to_pdo(0x60F4, self.fe_sign * self.direction * fe, "cable"))

    def drive_path(self, path: DrivePath) -> DrivePath:
        """A drive path in drive units and axis order (what the PLC keeps for its own stop along it)."""
        n = path.num_samples
        d, ref, cols = self.direction, self.reference, self.axis_of_cable

        def axes(a: np.ndarray, what: str, offset: np.ndarray | int = 0) -> np.ndarray:
            out = np.empty((n, self.num_axes), dtype=np.int64)
            out[:, cols] = to_pdo(0x607A, d * (np.asarray(a) - offset), f"path {path.path_id} {what}, cable"
                                  ).reshape(n, -1)
            return out

        if path.position_counts.shape[1] != self.num_axes:
            raise Cia402Error(f"path {path.path_id}: {path.position_counts.shape[1]} cables, the mapping has "
                              f"{self.num_axes} axes")
        vel = axes(path.velocity_ff_counts_per_s, "velocity").astype(float)
        return DrivePath.make(path.path_id, axes(path.position_counts, "set-point", ref),
                              axes(path.static_position_counts, "static set-point", ref), vel, path.stop_time_s,
                              self.num_axes, path.correction_fade_ticks)

    def per_cable(self, per_axis) -> np.ndarray:
        """Any per-axis array (statuswords, error codes) in cable order."""
        return self._to_cables(np.asarray(per_axis))

    def per_axis(self, per_cable) -> np.ndarray:
        return self._to_axes(np.asarray(per_cable).copy())


def parse_axis_mapping(raw, source: str = "<dict>", num_cables: int | None = None) -> AxisMapping:
    """An AxisMapping from parsed YAML; AxisMappingError (one line: file, key path) naming the first problem."""
    mp = schema.check(AXIS_MAPPING, raw, AxisMappingError, source)
    axes = [Axis(a["cable"], a["axis"], int(a["direction"]), a["encoder_reference_counts"], a["rated_torque_nm"])
            for a in mp["axes"]]
    m = len(axes)
    at = schema.Where(AxisMappingError, source, "axes")
    if num_cables is not None and m != num_cables:
        at.fail(f"{m} axes, the robot has {num_cables} cables")
    for key in ("cable", "axis"):
        got = sorted(getattr(a, key) for a in axes)
        if got != list(range(1, m + 1)):
            dup = sorted({v for v in got if got.count(v) > 1})
            at.fail(f"{key} numbers must be 1..{m}, each once "
                    + (f"({key} {dup[0]} twice)" if dup else f"(got {got})"))
    return AxisMapping(mp["robot"], tuple(sorted(axes, key=lambda a: a.cable)), int(mp["fe_sign"]), mp["brake"],
                       source)


def default_mapping_path(robot: str = "corhda") -> Path:
    """The installed (or source) per-axis mapping of a robot: config/<robot>_axes.yaml."""
    here = Path(__file__).resolve().parent.parent / "config" / f"{robot}_axes.yaml"
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("corhda_bridge")) / "config" / f"{robot}_axes.yaml"
    except Exception:  # noqa: BLE001 - not installed: the source path, which the error then names
        return here


def load_axis_mapping(path_or_robot: str | os.PathLike[str], num_cables: int | None = None) -> AxisMapping:
    """The mapping in a YAML file, or a robot's packaged one by name ("corhda")."""
    p = Path(path_or_robot)
    if not p.suffix:
        p = default_mapping_path(str(path_or_robot))
    return parse_axis_mapping(schema.read_yaml(p, "axis mapping", AxisMappingError), str(p), num_cables)


def status_bits(statusword, brake: bool = True) -> np.ndarray:
    """DriveState status bits 0-4 (and 6 for the drive's own quick stop) from statuswords (any order):
    enabled = Operation enabled; fault = Fault / Fault reaction active; torque limit = internal limit
    active (bit 11; CiA 402 has one limit bit: DriveState bit 3 stays 0); brake engaged = power stage
    off (with holding brakes); quick stop (bit 6) = Quick stop active."""
    sw = np.asarray(statusword, dtype=np.int64)
    out = np.zeros(sw.shape, dtype=np.int64)
    for i, word in np.ndenumerate(sw):
        state = decode_state(int(word))
        bits = 0
        if state is State.OPERATION_ENABLED:
            bits |= STATUS_ENABLED
        if state in (State.FAULT, State.FAULT_REACTION_ACTIVE):
            bits |= STATUS_FAULT
        if state is State.QUICK_STOP_ACTIVE:
            bits |= STATUS_QUICK_STOP
        if int(word) & SW_INTERNAL_LIMIT:
            bits |= STATUS_TORQUE_LIMIT
        if brake and state not in TORQUE_STATES:
            bits |= STATUS_BRAKE_ENGAGED
        out[i] = bits
    return out
