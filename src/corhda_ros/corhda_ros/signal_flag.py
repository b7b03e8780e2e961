"""A stop flag that signal handlers may set (no rclpy)."""

from __future__ import annotations

import time


class SignalFlag:
    """Duck-types the part of threading.Event that stop loops use (set, is_set, wait), without a
    lock. threading.Event.set() in a signal handler deadlocks when the signal lands while the same
    thread is inside the Event (in Event.wait, or in the handler of an earlier signal of a burst):
    seen as an hw_sim that outlived its supervisor, stuck in nested handlers (py-spy)."""

    def __init__(self) -> None:
        self._set = False

    def set(self, *_signal_args: object) -> None:
        """Usable as the handler itself: ``signal.signal(SIGTERM, flag.set)``."""
        self._set = True

    def is_set(self) -> bool:
        return self._set

    def wait(self, timeout: float | None = None) -> bool:
        """Poll every 10 ms until set or ``timeout`` seconds passed; returns whether it is set."""
        deadline = None if timeout is None else time.monotonic() + max(float(timeout), 0.0)
        while not self._set:
            left = 0.01 if deadline is None else min(0.01, deadline - time.monotonic())
            if left <= 0.0:
                break
            time.sleep(left)
        return self._set
