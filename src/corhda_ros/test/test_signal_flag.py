"""SignalFlag: the stop flag signal handlers set (threading.Event.set in a handler can deadlock)."""

from __future__ import annotations

import os
import signal
import time

from corhda_ros.signal_flag import SignalFlag


def test_a_signal_sets_it_and_wait_returns_at_once():
    flag = SignalFlag()
    old = signal.signal(signal.SIGUSR1, flag.set)
    try:
        assert not flag.is_set() and flag.wait(0.02) is False
        for _ in range(200):                     # a burst: the handler takes no lock, nothing can hang
            os.kill(os.getpid(), signal.SIGUSR1)
        assert flag.wait(5.0) is True and flag.is_set()
    finally:
        signal.signal(signal.SIGUSR1, old)


def test_wait_times_out_without_a_signal():
    flag = SignalFlag()
    t0 = time.monotonic()
    assert flag.wait(0.05) is False
    assert time.monotonic() - t0 >= 0.05          # it did wait (no upper bound: a busy machine is slow)
    assert flag.wait(-1.0) is False              # a negative timeout does not wait
