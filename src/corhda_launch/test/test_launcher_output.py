"""The launcher's own lines and its children's forwarded output share stderr from different
threads: every line must arrive whole (tests parse "logs in DIR" out of it)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import threading

from corhda_launch import launcher


def test_own_lines_and_forwarded_child_lines_never_interleave(monkeypatch, tmp_path) -> None:
    # stderr as the nodes' environment makes it (PYTHONUNBUFFERED, launch_env.ros_env) on a pipe:
    # every write is a system call that releases the GIL
    rfd, wfd = os.pipe()
    stderr = io.TextIOWrapper(open(wfd, "wb", buffering=0), encoding="utf-8", write_through=True)
    received: list[bytes] = []
    reader = threading.Thread(target=lambda: received.extend(iter(lambda: os.read(rfd, 65536), b"")), daemon=True)
    reader.start()
    monkeypatch.setattr(sys, "stderr", stderr)
    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)          # threads switch as often as they can, as on a busy day
    n = 5000
    try:
        proc = subprocess.Popen([sys.executable, "-c", f"for i in range({n}): print('child line', i, flush=True)"],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        child = launcher._Child("node", proc, tmp_path / "node.log", echo=True)
        mine = 0
        while proc.poll() is None or mine < n:
            launcher.say(f"[launch] own line {mine}; logs in {tmp_path}")
            mine += 1
        proc.wait()
        child.join(10.0)
    finally:
        sys.setswitchinterval(switch)
        monkeypatch.undo()
        stderr.close()
        reader.join(10.0)
        os.close(rfd)
    lines = b"".join(received).decode().splitlines()
    forwarded = [ln for ln in lines if ln.startswith("[node] ")]
    own = [ln for ln in lines if ln.startswith("[launch] ")]
    assert len(forwarded) == n and len(own) == mine == len(lines) - n
    assert all(ln == f"[node] child line {i}" for i, ln in enumerate(forwarded))
    assert all(ln == f"[launch] own line {i}; logs in {tmp_path}" for i, ln in enumerate(own))
