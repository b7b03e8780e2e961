"""CiA 402 layer against the standard's state table: every transition, invalid commands refused,
fault and fault reset, the master's enable sequence, the process data types and the axis mapping."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_bridge import cia402 as c
from corhda_bridge.cia402 import Command, State

CW = c.CONTROLWORD
# the shortest command path from Switch on disabled to each state
PATH_TO = {
    State.SWITCH_ON_DISABLED: [],
    State.READY_TO_SWITCH_ON: [Command.SHUTDOWN],
    State.SWITCHED_ON: [Command.SHUTDOWN, Command.SWITCH_ON],
    State.OPERATION_ENABLED: [Command.SHUTDOWN, Command.SWITCH_ON, Command.ENABLE_OPERATION],
    State.QUICK_STOP_ACTIVE: [Command.SHUTDOWN, Command.SWITCH_ON, Command.ENABLE_OPERATION, Command.QUICK_STOP],
}


def _drive_in(state: State, quick_stop_option: int = 2) -> c.DriveStateMachine:
    d = c.DriveStateMachine(quick_stop_option)
    if state is State.NOT_READY_TO_SWITCH_ON:
        return d
    d.power_up()
    if state in (State.FAULT_REACTION_ACTIVE, State.FAULT):
        d.fault(c.ERROR_GENERIC)
        if state is State.FAULT:
            d.step(0)
        return d
    for cmd in PATH_TO[state]:
        d.step(CW[cmd])
    assert d.state is state
    return d


@pytest.mark.parametrize("state", list(State))
def test_each_state_reads_back_from_its_statusword(state):
    for extra in (0, c.SW_REMOTE | c.SW_INTERNAL_LIMIT | c.SW_WARNING | 0xC000):
        assert c.decode_state(c.statusword_of(state, extra)) is state


@pytest.mark.parametrize("word", [0x0001, 0x0003, 0x0041 & 0x0F | 0x01, 0x0027 & ~0x20 & ~0x04 | 0x01])
def test_a_statusword_no_state_has_is_refused(word):
    with pytest.raises(c.Cia402Error, match="no CiA 402 state"):
        c.decode_state(word)


def test_statusword_and_controlword_ranges_are_checked():
    with pytest.raises(c.Cia402Error, match="16-bit"):
        c.decode_state(0x1_0000)
    with pytest.raises(c.Cia402Error, match="16-bit"):
        c.decode_command(-1)


@pytest.mark.parametrize("word,cmd", [(0x06, Command.SHUTDOWN), (0x0E, Command.SHUTDOWN), (0x07, Command.SWITCH_ON),
                                      (0x0F, Command.ENABLE_OPERATION), (0x00, Command.DISABLE_VOLTAGE),
                                      (0x0D, Command.DISABLE_VOLTAGE), (0x02, Command.QUICK_STOP),
                                      (0x0B, Command.QUICK_STOP), (0x80, Command.FAULT_RESET), (0x0100 | 0x0F,
                                                                                               Command.ENABLE_OPERATION)])
def test_controlword_commands(word, cmd):
    assert c.decode_command(word) is cmd


def test_fault_reset_is_the_rising_edge_of_bit_7():
    assert c.decode_command(0x80, previous=0x00) is Command.FAULT_RESET
    assert c.decode_command(0x80, previous=0x80) is None      # held high: no new reset


COMMANDED = [t for t in c.TRANSITIONS if isinstance(t.trigger, Command)]


@pytest.mark.parametrize("t", COMMANDED, ids=lambda t: f"{t.number}-{t.source.name}-{t.trigger.name}")
def test_every_commanded_transition_of_the_table(t):
    option = 6 if t.number == 16 else (2 if t.number != 12 else 6)
    d = _drive_in(t.source, quick_stop_option=option)
    if t.trigger is Command.FAULT_RESET:
        d.clear_cause()
    assert d.step(CW[t.trigger]) == t.number
    assert d.state is t.target
    assert d.refused is None


def test_the_automatic_transitions_and_a_fault_from_every_state():
    d = c.DriveStateMachine()
    assert d.state is State.NOT_READY_TO_SWITCH_ON and d.step(CW[Command.SHUTDOWN]) == 0   # not up yet
    assert d.power_up() == 1 and d.state is State.SWITCH_ON_DISABLED
    with pytest.raises(c.Cia402Error, match="already up"):
        d.power_up()
    for state in (State.SWITCH_ON_DISABLED, State.READY_TO_SWITCH_ON, State.SWITCHED_ON, State.OPERATION_ENABLED,
                  State.QUICK_STOP_ACTIVE, State.NOT_READY_TO_SWITCH_ON):
        d = _drive_in(state, quick_stop_option=6)
        assert d.fault(c.ERROR_FOLLOWING) == 13
        assert d.state is State.FAULT_REACTION_ACTIVE and d.statusword & c.SW_FAULT and d.torque_on
        assert d.step(CW[Command.ENABLE_OPERATION]) == 14
        assert d.state is State.FAULT and not d.torque_on and d.error_code == c.ERROR_FOLLOWING


def test_quick_stop_option_codes():
    d = _drive_in(State.QUICK_STOP_ACTIVE, quick_stop_option=2)
    assert d.step(CW[Command.QUICK_STOP]) == 12 and d.state is State.SWITCH_ON_DISABLED   # ramp done: 12 auto
    d = _drive_in(State.QUICK_STOP_ACTIVE, quick_stop_option=2)
    assert d.step(CW[Command.ENABLE_OPERATION]) == 12      # 16 only with option 5-8
    d = _drive_in(State.QUICK_STOP_ACTIVE, quick_stop_option=6)
    assert d.step(CW[Command.QUICK_STOP]) == 0 and d.state is State.QUICK_STOP_ACTIVE
    assert d.step(CW[Command.SHUTDOWN]) == 0 and d.refused is Command.SHUTDOWN
    with pytest.raises(c.Cia402Error, match="0x605A"):
        c.DriveStateMachine(9)


def test_switch_on_and_enable_operation_in_one_command():
    d = _drive_in(State.READY_TO_SWITCH_ON)
    assert d.step(CW[Command.ENABLE_OPERATION]) == 3
    assert d.state is State.OPERATION_ENABLED


_HOLDS = {State.SWITCH_ON_DISABLED: {Command.DISABLE_VOLTAGE, Command.QUICK_STOP},
          State.READY_TO_SWITCH_ON: {Command.SHUTDOWN}, State.SWITCHED_ON: {Command.SWITCH_ON},
          State.OPERATION_ENABLED: {Command.ENABLE_OPERATION}, State.QUICK_STOP_ACTIVE: {Command.QUICK_STOP}}


@pytest.mark.parametrize("state", list(_HOLDS))
def test_commands_not_in_the_table_are_refused_and_change_nothing(state):
    valid = {t.trigger for t in COMMANDED if t.source is state}
    if state is State.READY_TO_SWITCH_ON:
        valid.add(Command.ENABLE_OPERATION)      # switch on + enable operation
    for cmd in set(Command) - valid - _HOLDS[state] - {Command.FAULT_RESET}:
        d = _drive_in(state, quick_stop_option=6)
        assert d.step(CW[cmd]) == 0, cmd
        assert d.state is state and d.refused is cmd
    for cmd in _HOLDS[state]:
        d = _drive_in(state, quick_stop_option=6)
        assert d.step(CW[cmd]) == 0 and d.state is state and d.refused is None


def test_fault_reset_needs_the_edge_and_the_cause_gone():
    d = _drive_in(State.FAULT)
    assert d.step(CW[Command.FAULT_RESET]) == 0 and d.state is State.FAULT      # cause still there
    d.clear_cause()
    assert d.step(CW[Command.FAULT_RESET]) == 0 and d.state is State.FAULT      # bit 7 held: no edge
    assert d.step(CW[Command.ENABLE_OPERATION]) == 0 and d.refused is Command.ENABLE_OPERATION
    assert d.step(CW[Command.FAULT_RESET]) == 15 and d.state is State.SWITCH_ON_DISABLED and d.error_code == 0
    with pytest.raises(c.Cia402Error, match="error code"):
        d.fault(0)


def _run_master(d: c.DriveStateMachine, m: c.Cia402Master, enable: bool, cycles: int) -> list[State]:
    seen = []
    for _ in range(cycles):
        d.step(m.controlword(d.statusword, enable))
        seen.append(d.state)
    return seen


def test_the_master_enables_in_three_cycles_and_keeps_a_disabled_drive_switched_on():
    d, m = _drive_in(State.SWITCH_ON_DISABLED), c.Cia402Master()
    assert _run_master(d, m, True, 3) == [State.READY_TO_SWITCH_ON, State.SWITCHED_ON, State.OPERATION_ENABLED]
    assert _run_master(d, m, False, 2) == [State.SWITCHED_ON, State.SWITCHED_ON]
    assert _run_master(d, m, True, 1) == [State.OPERATION_ENABLED]       # re-enabling takes one cycle


def test_the_master_resets_a_fault_only_on_a_new_enable_request():
    d, m = _drive_in(State.SWITCH_ON_DISABLED), c.Cia402Master()
    _run_master(d, m, True, 3)
    d.fault(c.ERROR_FOLLOWING)
    d.clear_cause()
    assert _run_master(d, m, True, 5)[-1] is State.FAULT       # enable held through the fault: no reset
    _run_master(d, m, False, 2)
    states = _run_master(d, m, True, 6)
    assert State.SWITCH_ON_DISABLED in states and states[-1] is State.OPERATION_ENABLED


def test_the_master_never_re_enables_from_the_drives_own_quick_stop():
    d, m = _drive_in(State.QUICK_STOP_ACTIVE, quick_stop_option=6), c.Cia402Master()
    assert m.controlword(d.statusword, True) == CW[Command.DISABLE_VOLTAGE]


def test_csp_process_data_objects_and_ranges():
    assert {c.OBJECTS[i].direction for i in c.CSP_RXPDO} == {"rx"}
    assert {c.OBJECTS[i].direction for i in c.CSP_TXPDO} == {"tx"}
    assert [c.OBJECTS[i].dtype for i in (0x607A, 0x60B1, 0x60B2, 0x6064, 0x606C, 0x6077, 0x60F4, 0x6041, 0x6040,
                                         0x603F)] == ["DINT", "DINT", "INT", "DINT", "DINT", "INT", "DINT", "UINT",
                                                      "UINT", "UINT"]
    assert c.to_pdo(0x60B2, [1.4, -2.6]).tolist() == [1, -3]
    with pytest.raises(c.Cia402Error, match=r"axis 2: .*0x607A target position \(DINT"):
        c.to_pdo(0x607A, [0, 2**31])
    with pytest.raises(c.Cia402Error, match="0x60B1"):
        c.to_pdo(0x60B1, [float("nan")])


def _mapping(**over) -> c.AxisMapping:
    raw = {"robot": "t", "axes": [
        {"cable": 1, "axis": 3, "direction": -1, "encoder_reference_counts": 1000, "rated_torque_nm": 2.0},
        {"cable": 2, "axis": 1, "direction": 1, "encoder_reference_counts": -50, "rated_torque_nm": 4.0},
        {"cable": 3, "axis": 2, "direction": 1, "rated_torque_nm": 1.0}]}
    raw.update(over)
    return c.parse_axis_mapping(raw, "test.yaml")


def test_the_axis_mapping_converts_both_ways_in_axis_order():
    mp = _mapping()
    p = np.array([5000, 100, -7], dtype=np.int64)
    tp = mp.target_position(p)
    assert tp.dtype == np.int32 and tp.tolist() == [150, -7, -4000]      # axis 1 winds cable 2, ...
    assert mp.position_counts(tp).tolist() == p.tolist()
    v = np.array([100.4, -3.0, 2.0])
    assert mp.velocity_counts_per_s(mp.velocity_offset(v)).tolist() == [100.0, -3.0, 2.0]
    tau = np.array([1.0, 2.0, 0.5])           # tensioning positive
    tq = mp.torque_offset(tau)
    assert tq.tolist() == [-500, -500, 500]   # drive sense: -direction, per mille of the rated torque
    assert np.allclose(mp.torque_nm(tq), tau)
    assert mp.following_error_counts(np.array([10, 20, 30])).tolist() == [-30, 10, 20]
    assert _mapping(fe_sign=-1).following_error_counts(np.array([10, 20, 30])).tolist() == [30, -10, -20]
    assert mp.enable_axes([True, False, False]).tolist() == [False, False, True]
    assert mp.per_axis(mp.per_cable(np.array([7, 8, 9]))).tolist() == [7, 8, 9]


def test_a_set_point_beyond_the_drives_32_bits_is_refused_naming_the_cable():
    with pytest.raises(c.Cia402Error, match=r"cable 2: .*0x607A"):
        _mapping().target_position(np.array([0, 2**31 + 10, 0]))
    with pytest.raises(c.Cia402Error, match="expected 3 values"):
        _mapping().target_position(np.zeros(4, dtype=np.int64))


@pytest.mark.parametrize("change,message", [
    (lambda r: r["axes"][0].update(direction=0), r"axes\[0\]\.direction: expected 1 or -1"),
    (lambda r: r["axes"][0].update(direction=True), r"axes\[0\]\.direction: expected 1 or -1, got True"),
    (lambda r: r["axes"][1].update(axis=3), r"axes: axis numbers must be 1..3, each once \(axis 3 twice\)"),
    (lambda r: r["axes"][1].update(cable=1), "axes: cable numbers must be 1..3"),
    (lambda r: r["axes"][2].update(rated_torque_nm=0),
     r"axes\[2\]\.rated_torque_nm: 0 below the allowed range \(> 0\)"),
    (lambda r: r["axes"][2].update(rated_torque_nm="2"), r"axes\[2\]\.rated_torque_nm: expected a torque in N m > 0"),
    (lambda r: r["axes"][2].update(gear=2), r"axes\[2\]\.gear: unknown key; allowed here: cable, axis, direction"),
    (lambda r: r["axes"][2].pop("axis"), r"axes\[2\]\.axis: missing; expected an integer"),
    (lambda r: r["axes"][0].update(encoder_reference_counts=1.5),
     r"axes\[0\]\.encoder_reference_counts: expected an integer in \(-4.61169e\+18, 4.61169e\+18\), got 1.5"),
    (lambda r: r["axes"][0].update(encoder_reference_counts=2**62), r"axes\[0\]\.encoder_reference_counts: \d+ above"),
    (lambda r: r.update(fe_sign=2), "fe_sign: expected 1 or -1, got 2"),
    (lambda r: r.update(brake="yes"), "brake: expected true or false, got 'yes'"),
    (lambda r: r.update(axes=[]), r"axes: expected a non-empty list, one entry per cable, got \[\]"),
    (lambda r: r.update(speed=1), "speed: unknown key; allowed here: robot, fe_sign, brake, axes, assumptions"),
    (lambda r: r["axes"].__setitem__(1, 5), r"axes\[1\]: expected a mapping, got 5"),
])
def test_bad_mappings_give_one_line_errors(change, message):
    raw = {"axes": [{"cable": i + 1, "axis": i + 1, "direction": 1, "rated_torque_nm": 1.0} for i in range(3)]}
    change(raw)
    with pytest.raises(c.AxisMappingError, match=f"^bad.yaml: {message}") as e:
        c.parse_axis_mapping(raw, "bad.yaml")
    assert "\n" not in str(e.value)


def test_the_packaged_corhda_mapping_and_file_errors(tmp_path):
    mp = c.load_axis_mapping("corhda", num_cables=8)
    assert mp.num_axes == 8 and mp.robot == "corhda" and mp.brake
    assert [a.cable for a in mp.axes] == list(range(1, 9)) and all(a.rated_torque_nm == 2.1 for a in mp.axes)
    with pytest.raises(c.AxisMappingError, match=r"corhda_axes.yaml: axes: 8 axes, the robot has 6 cables$"):
        c.load_axis_mapping("corhda", num_cables=6)
    with pytest.raises(c.AxisMappingError, match="cannot read axis mapping .*none.yaml"):
        c.load_axis_mapping(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("axes: [\n")
    with pytest.raises(c.AxisMappingError, match="bad.yaml: invalid YAML") as e:
        c.load_axis_mapping(bad)
    assert "\n" not in str(e.value)
    bad.write_text("robot: corhda\naxes:\n  - {cable: 1, axis: 1, direction: -2, rated_torque_nm: 2.1}\n")
    with pytest.raises(c.AxisMappingError, match=rf"^{bad}: axes\[0\]\.direction: expected 1 or -1, got -2$"):
        c.load_axis_mapping(bad)


def test_statuswords_map_to_the_drive_state_bits():
    from corhda_drive.drive_io import STATUS_BRAKE_ENGAGED, STATUS_ENABLED, STATUS_FAULT, STATUS_TORQUE_LIMIT
    from corhda_drive.setpoint_queue import STATUS_QUICK_STOP

    words = [c.statusword_of(State.OPERATION_ENABLED, c.SW_INTERNAL_LIMIT), c.statusword_of(State.SWITCHED_ON),
             c.statusword_of(State.FAULT), c.statusword_of(State.QUICK_STOP_ACTIVE)]
    assert c.status_bits(words).tolist() == [STATUS_ENABLED | STATUS_TORQUE_LIMIT, STATUS_BRAKE_ENGAGED,
                                             STATUS_FAULT | STATUS_BRAKE_ENGAGED, STATUS_QUICK_STOP]
    assert c.status_bits(words, brake=False)[1] == 0
