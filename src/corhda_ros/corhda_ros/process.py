"""Child processes that never outlive their parent (plain Python, no rclpy)."""

from __future__ import annotations

import ctypes
import importlib
import multiprocessing
import os
import signal
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor


def _find_prctl():
    try:
        return ctypes.CDLL("libc.so.6", use_errno=True).prctl
    except (OSError, AttributeError):   # not Linux/glibc: the parent's own signal handling remains
        return None


_PRCTL = _find_prctl()        # resolved here, not in the forked child


def die_with_parent() -> None:
    """preexec_fn: PR_SET_PDEATHSIG = SIGTERM, so a child never outlives the process that started it."""
    if _PRCTL is not None:
        _PRCTL(1, int(signal.SIGTERM))        # 1 = PR_SET_PDEATHSIG


def _worker_init(niceness: int, modules: Sequence[str]) -> None:
    die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # a terminal's Ctrl-C is the parent's to handle
    for name in modules:          # imported now (at the parent's priority), not in the first piece of work
        importlib.import_module(name)
    if niceness > 0:
        os.nice(niceness)


def worker_process_pool(niceness: int = 0, modules: Sequence[str] = ()) -> ProcessPoolExecutor:
    """One worker process (spawned: no thread of this process, e.g. a DDS participant's, is
    forked) that dies with this process, ignores SIGINT, runs ``niceness`` lower and has imported
    ``modules``; it has started when this returns. Its work holds no GIL of this process, so a
    1 kHz loop beside it never waits for it, whatever the scheduler does meanwhile."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")      # inherited by the spawned worker
    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_init, initargs=(int(niceness), tuple(modules)))
    pool.submit(int).result()
    return pool
