"""The PLC side's Structured Text (src/corhda_bridge/plc): the data types and globals are the
bridge's layout (generated, equal to the files), and every file parses as IEC 61131-3 (blark)."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from corhda_bridge.plc_layout import structured_text

PLC = Path(__file__).resolve().parents[1] / "plc"


def test_the_plc_types_and_globals_are_the_bridges_layout():
    for name, text in structured_text().items():
        assert (PLC / name).read_text() == text, (
            f"plc/{name} differs from corhda_bridge.plc_layout: regenerate it with "
            "python -c \"from corhda_bridge.plc_layout import structured_text as s; "
            "[open('src/corhda_bridge/plc/'+k,'w').write(v) for k, v in s().items()]\"")


def _blark() -> list[str] | None:
    """blark's command line: CORHDA_BLARK (a blark executable), blark on PATH, or the module here."""
    exe = os.environ.get("CORHDA_BLARK") or shutil.which("blark")
    if exe:
        return [exe]
    return [sys.executable, "-m", "blark"] if importlib.util.find_spec("blark") else None


@pytest.mark.parametrize("path", sorted(PLC.glob("*.st")), ids=lambda p: p.name)
def test_the_structured_text_parses(path):
    cmd = _blark()
    if cmd is None:
        pytest.skip("blark is not installed (pip install blark==0.8.3 in its own venv: it needs lark 1.x, the ROS "
                    "venv pins lark-parser 0.12; CORHDA_BLARK=<that venv>/bin/blark)")
    r = subprocess.run([*cmd, "parse", str(path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"{path.name} does not parse:\n{(r.stdout + r.stderr)[-3000:]}"
