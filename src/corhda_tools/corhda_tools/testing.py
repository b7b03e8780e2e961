"""Helpers for running real ROS graphs in tests and tools: isolated domains, readiness waits.

No rclpy import at module level, so pure-library tests can import it cheaply.
"""

from __future__ import annotations

import contextlib
import os
import random
import socket
import time
from collections.abc import Callable, Iterator

_PORT_BASE = 32768  # same reservation scheme as ament's domain_coordinator, on loopback only


@contextlib.contextmanager
def reserved_domain_id(low: int = 1, high: int = 100) -> Iterator[int]:
    """A ROS_DOMAIN_ID no other cooperating process on this machine holds, for the with-block."""
    ids = list(range(low, high + 1))
    random.shuffle(ids)
    for dom in ids:
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            sock.bind(("127.0.0.1", _PORT_BASE + dom))
        except OSError:
            sock.close()
            continue
        try:
            yield dom
        finally:
            sock.close()
        return
    raise RuntimeError(f"no free ROS domain id in [{low}, {high}]")


def ros_env(domain_id: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for a child process on an isolated, localhost-only domain."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_LOG_DIR", os.path.join(os.environ.get("CORHDA_ROOT", os.getcwd()), "log", "ros"))
    env["PYTHONUNBUFFERED"] = "1"
    return env


def wait_until(predicate: Callable[[], bool], timeout_s: float, spin: Callable[[], None] | None = None,
               poll_s: float = 0.02) -> bool:
    """Poll predicate (optionally spinning an executor between polls) until true or timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        if spin is not None:
            spin()
        else:
            time.sleep(poll_s)
    return predicate()


class ProcessDidNotExit(RuntimeError):
    pass


def stop_process(proc, sig: int | None = None, timeout_s: float = 15.0) -> tuple[int, str]:
    """Send ``sig`` (default SIGINT) to a Popen with text stdout, wait; (exit code, output).

    Raises ProcessDidNotExit (after killing it) when it ignores the signal.
    """
    import signal
    import subprocess

    sig = signal.SIGINT if sig is None else sig
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        raise ProcessDidNotExit(f"process did not exit on signal {sig}:\n{out}") from None
    return proc.returncode, out or ""


def bag_drive_state(store, tick: int, *, num_cables: int = 8, stamp_ns: int | None = None, rng=None, **fields):
    """A rosbags DriveState message with every contract field set (tests writing bags directly).

    ``rng`` (numpy Generator) fills positions, FE, torques and velocities with random values
    (else zeros); keyword arguments override any field.
    """
    import numpy as np

    from corhda_kinematics import ros_contract as rc

    T = store.types
    ns = int(tick) * 1_000_000 if stamp_ns is None else int(stamp_ns)
    m = num_cables
    rand = rng is not None
    values = dict(
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000,
                                                                              nanosec=ns % 1_000_000_000),
                                        frame_id=""),
        epoch=1, tick=int(tick), num_cables=m,
        position_counts=rng.integers(-2**40, 2**40, m) if rand else np.zeros(m, np.int64),
        following_error_counts=(rng.integers(-5000, 5000, m) if rand else np.zeros(m)).astype(np.int32),
        torque_nm=rng.normal(size=m) if rand else np.zeros(m),
        velocity_counts_per_s=rng.normal(size=m) * 1e6 if rand else np.zeros(m),
        status_word=np.zeros(m, np.uint16), command_source=1, command_round_trip_us=0, command_margin_us=0,
        queue_depth=0, starved_ticks=0, late_commands=0, rejected_commands=0)
    values.update(fields)
    return T[rc.DRIVE_STATE.type_name](**values)
