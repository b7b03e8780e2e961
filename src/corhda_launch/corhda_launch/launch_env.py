"""The ROS environment of a graph's processes: a reserved domain id, the child's environment,
polling until a condition holds. Production code (launcher, demo) uses it; tests import the same
names through corhda_testing.helpers.

No rclpy import, and no import of the launcher or of corhda_testing.helpers.
"""

from __future__ import annotations

import contextlib
import os
import random
import socket
import time
from collections.abc import Callable, Iterator

from corhda_ros.transport import with_transport_profile

_PORT_BASE = 32768  # same reservation scheme as ament's domain_coordinator, on loopback only


@contextlib.contextmanager
def reserved_domain_id(low: int = 1, high: int = 100) -> Iterator[int]:
    """A ROS_DOMAIN_ID no other cooperating process on this machine holds, for the with-block.

    Refused where CORHDA_NO_DDS is set (its value says why: the root conftest sets it in tests not
    marked `ros`, so their children start no DDS participant either)."""
    if os.environ.get("CORHDA_NO_DDS"):
        raise RuntimeError(f"no ROS domain here (CORHDA_NO_DDS): {os.environ['CORHDA_NO_DDS']}")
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
    with_transport_profile(env)             # user data over UDPv4, not shared memory (corhda_ros.transport)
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
