"""The PLC side's Structured Text (src/corhda_bridge/plc): the generated files are the Python's (the ADS
layout, the drive side's numbers), every unit of the hand-written ST names its Python mirror and the
mirror names it back, every GVL reference exists, and every file parses as IEC 61131-3 (blark)."""

from __future__ import annotations

import importlib.util
import inspect
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from corhda_bridge import plc_source
from corhda_bridge.plc_source import MIRRORS, NOT_MIRRORED, generated, resolve, split_target, st_units

PLC = plc_source.PLC_DIR
ROOT = Path(__file__).resolve().parents[3]
SOURCES = sorted(PLC.glob("*.st"))
HAND_WRITTEN = [p for p in SOURCES if p.name not in generated()]


def test_the_generated_files_are_the_pythons():
    for name, text in generated().items():
        assert (PLC / name).read_text() == text, (
            f"plc/{name} differs from corhda_bridge.plc_source.generated(): regenerate it with "
            "python -m corhda_bridge.plc_source")


def test_the_hand_written_st_is_there():
    assert {p.name for p in HAND_WRITTEN} >= {"MAIN.st", "FB_SetpointQueue.st", "FB_Ax8000Axis.st",
                                              "FB_Cia402Master.st"}


def test_every_st_unit_has_its_python_mirror_and_names_it():
    units = {}
    for path in HAND_WRITTEN:
        for unit in st_units(path.read_text()):
            assert unit not in units, f"{unit} in {path.name} and {units[unit]}"
            units[unit] = path
    declared = set(MIRRORS) | set(NOT_MIRRORED)
    assert set(units) - declared == set(), "ST units without a mirror in plc_source.MIRRORS"
    assert declared - set(units) == set(), "plc_source.MIRRORS names ST units that do not exist"
    for unit, target in MIRRORS.items():
        resolve(target)                                     # the Python it mirrors exists
        short = split_target(target)[1]
        lines = [ln for ln in units[unit].read_text().splitlines() if re.search(rf"\b{re.escape(unit)}\b", ln)]
        assert any(short in ln for ln in lines), f"{units[unit].name}: no comment line names {unit} with {short}"


def test_the_python_mirrors_name_their_st_unit():
    """Both ways: the bridge's own Python names the ST unit it is mirrored by (hw_sim's queue and numpy
    are not this package's: plc_source.MIRRORS is their side)."""
    for unit, target in MIRRORS.items():
        if not target.startswith("corhda_bridge."):
            continue
        source = inspect.getsource(resolve(target))
        assert unit in source, f"{target} does not name its ST unit {unit}"


def _declared(text: str) -> set[str]:
    return set(re.findall(r"^\s+(\w+)\s*(?:AT\s+%\S+\s*)?:", re.sub(r"\(\*.*?\*\)", "", text, flags=re.S), re.M))


def test_every_gvl_reference_is_declared():
    gvls = {p.stem: _declared(p.read_text()) for p in SOURCES if p.stem.startswith("GVL_")}
    assert set(gvls) == {"GVL_Bridge", "GVL_DriveSide"}
    for path in HAND_WRITTEN:
        for gvl, name in re.findall(r"\b(GVL_\w+)\.(\w+)", re.sub(r"\(\*.*?\*\)", "", path.read_text(), flags=re.S)):
            if gvl == "GVL_Emulator":
                pytest.fail(f"{path.name}: GVL_Emulator is the emulator's own (fault injection)")
            assert name in gvls[gvl], f"{path.name}: {gvl}.{name} is not declared in plc/{gvl}.st"


def test_st_units_reads_methods_as_their_function_blocks():
    text = ("(* FUNCTION_BLOCK Hidden *)\nFUNCTION_BLOCK FB_A\nEND_FUNCTION_BLOCK\nMETHOD M_x\nEND_METHOD\n"
            "FUNCTION F_b : BOOL\nEND_FUNCTION\nPROGRAM P\nEND_PROGRAM\nMETHOD M_y\nEND_METHOD\n")
    assert st_units(text) == ["FB_A", "FB_A.M_x", "F_b", "P", "P.M_y"]
    with pytest.raises(ValueError, match="outside"):
        st_units("METHOD M_z\nEND_METHOD\n")


def _blark() -> list[str] | None:
    """blark's command line: CORHDA_BLARK, the venv of tools/setup_blark.sh, blark on PATH, or the module here."""
    for exe in (os.environ.get("CORHDA_BLARK"), str(ROOT / ".venv" / "blark" / "bin" / "blark"), shutil.which("blark")):
        if exe and os.access(exe, os.X_OK):
            return [exe]
    return [sys.executable, "-m", "blark"] if importlib.util.find_spec("blark") else None


def _parse(path: Path) -> subprocess.CompletedProcess:
    cmd = _blark()
    if cmd is None:
        pytest.skip("blark is not installed (tools/setup_blark.sh makes .venv/blark: it needs lark 1.x, the ROS "
                    "venv pins lark-parser 0.12; or CORHDA_BLARK=<a blark executable>)")
    return subprocess.run([*cmd, "parse", str(path)], capture_output=True, text=True, timeout=300)


@pytest.mark.slow  # a blark process per file: ~17 s in all
@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.name)
def test_the_structured_text_parses(path):
    r = _parse(path)
    assert r.returncode == 0, f"{path.name} does not parse:\n{(r.stdout + r.stderr)[-3000:]}"


@pytest.mark.slow  # a blark process: ~2 s
def test_the_parser_refuses_broken_structured_text(tmp_path):
    """The parse test can fail: MAIN with one statement broken does not parse."""
    text = (PLC / "MAIN.st").read_text().replace("nTick := nTick + 1;", "nTick := nTick + ;", 1)
    bad = tmp_path / "MAIN.st"
    bad.write_text(text)
    r = _parse(bad)
    assert r.returncode != 0 and "MAIN" in (r.stdout + r.stderr)


#: ST_Setpoint fields the PLC program does not take from its ring slot, and why
NOT_READ_FROM_THE_SLOT = {"aTorqueOffset": "0x60B2 is 0 today (FB_Ax8000Axis.M_Command nTorque := 0)"}


def test_every_field_of_a_ring_slot_reaches_the_plcs_queue_in_st_and_in_its_mirror():
    """A field added to ST_Setpoint (the layout) is read by MAIN.st and by its mirror PlcProgram.cycle,
    as nNextPathId (plans back to back) is: a slot field one of them drops is a PLC that ignores it."""
    from corhda_bridge import plc_layout as pl
    from corhda_bridge.plc_emulator import PlcProgram

    main = re.sub(r"\(\*.*?\*\)", "", (PLC / "MAIN.st").read_text(), flags=re.S)
    mirror = inspect.getsource(PlcProgram.cycle)
    for field in pl.setpoint_dtype().names:
        if field in NOT_READ_FROM_THE_SLOT:
            continue
        assert re.search(rf"\bstSlot\.{field}\b", main), f"MAIN.st does not read stSlot.{field}"
        assert f'slot["{field}"]' in mirror, f"PlcProgram.cycle does not read slot[{field!r}]"
    queue = (PLC / "FB_SetpointQueue.st").read_text()
    assert re.search(r"\bnNextPathId\s*:\s*UDINT;", queue), "ST_QueueCommand has no nNextPathId"


def _method(text: str, name: str) -> str:
    """The body of METHOD ``name`` without its comments."""
    m = re.search(rf"^METHOD {name}\b.*?^END_METHOD", text, flags=re.S | re.M)
    assert m, f"no METHOD {name}"
    return re.sub(r"\(\*.*?\*\)", "", m.group(0), flags=re.S)


def test_the_plcs_branch_keeps_an_announced_plan_at_rest_as_its_mirror_does():
    """The rule of a sample < 0 (a plan from rest, announced: 6f1433c) in the ST the emulator does not run:
    M_Advance, braking at a negative sample, is at rest at once without the stop law touching the rate or
    the sample (_Branch.advance); M_Setpoint clamps the sample to [0, N-1] (DrivePath._where), so the
    announced plan's set-point is its sample 0."""
    queue = (PLC / "FB_SetpointQueue.st").read_text()
    adv = _method(queue, "M_Advance")
    guard = re.search(r"IF\s+bBraking\s+AND\s+fBrSample\s*<\s*0\.0\s+THEN\s+bBrAtRest\s*:=\s*TRUE;\s+ELSE\b", adv)
    assert guard, "M_Advance: no 'braking at a sample < 0: at rest' branch first"
    law = adv.index("fBrRate := MAX(fBrRate - fPeriod")
    assert guard.end() < law, "M_Advance: the stop law is not in the ELSE of the negative-sample rule"
    setpoint = _method(queue, "M_Setpoint")
    assert re.search(r"fS\s*:=\s*MIN\(MAX\(fSample,\s*0\.0\),\s*INT_TO_LREAL\(nLast\)\);", setpoint), \
        "M_Setpoint does not clamp the sample to [0, N-1] as DrivePath._where does"
