"""The benches' load generator leaves nothing running: not after its block, not when the process
that started it is killed by a signal."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from corhda_testing.helpers import busy_loops

CHILD = """
import signal, sys, time
from corhda_testing.helpers import busy_loops
for sig in (signal.SIGTERM, signal.SIGHUP):    # their default action, even under nohup
    signal.signal(sig, signal.SIG_DFL)
with busy_loops(2) as procs:
    print(" ".join(str(p.pid) for p in procs), flush=True)
    time.sleep(600)
"""


def _gone(pid: int, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().split(") ")[1].startswith("Z"):    # a zombie of a parent that is gone too
                    return True
        except FileNotFoundError:
            return True
        time.sleep(0.05)
    return False


def test_the_loops_end_with_their_block():
    with busy_loops(1) as procs:
        assert procs[0].poll() is None
    assert procs[0].poll() is not None


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGKILL])
def test_the_loops_die_with_a_signalled_parent(sig):
    parent = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, text=True)
    pids = [int(p) for p in parent.stdout.readline().split()]
    assert len(pids) == 2
    os.kill(parent.pid, sig)
    parent.wait(timeout=30)
    assert all(_gone(pid, 30.0) for pid in pids), pids
