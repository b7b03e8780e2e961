"""Repository-wide pytest fixtures: isolated ROS domains and an in-test rclpy context.

The `ros` marker is kept true (pytest.ini): a test that starts a DDS participant carries it, so
`-m "not ros"` (make test-fast) starts none. Two checks enforce it:
- at collection, a test using the `ros_domain`/`ros_context` fixtures without the marker is an error;
- at run time, a test without the marker may not initialise an rclpy context in this process, and its
  child processes get ROS_DOMAIN_ID set to a non-number (rcl refuses to initialise) and CORHDA_NO_DDS
  (corhda_launch.launch_env.reserved_domain_id refuses, e.g. in a `corhda demo` child).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

import pytest

#: fixtures that put a test on a ROS domain: a test using one must be marked `ros`
ROS_FIXTURES = ("ros_domain", "ros_context")
#: ROS_DOMAIN_ID of a test without the marker: not a number, so rcl_init fails in any child
NO_DDS_DOMAIN = "none_this_test_is_not_marked_ros"


def _why(nodeid: str) -> str:
    return f"{nodeid} is not marked @pytest.mark.ros but starts a DDS participant: mark it `ros`"


@pytest.hookimpl(tryfirst=True)      # before -m deselects: every collected test is checked
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    bad = [it.nodeid for it in items
           if it.get_closest_marker("ros") is None and set(ROS_FIXTURES) & set(getattr(it, "fixturenames", ()))]
    if bad:
        raise pytest.UsageError(f"tests using {'/'.join(ROS_FIXTURES)} without the `ros` marker "
                                f"(pytest.ini):\n  " + "\n  ".join(bad))


@contextlib.contextmanager
def _no_dds(item: pytest.Item) -> Iterator[None]:
    """For a test not marked `ros`: no rclpy context in this process, no ROS domain for its children."""
    if item.get_closest_marker("ros") is not None:
        yield
        return
    why = _why(item.nodeid)
    from rclpy.context import Context

    def refuse(self, *args, **kwargs):
        raise RuntimeError(f"rclpy context init refused: {why}")

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_DOMAIN_ID", NO_DDS_DOMAIN)
        mp.setenv("CORHDA_NO_DDS", why)
        mp.setattr(Context, "init", refuse)
        yield


# hooks, not an autouse fixture: module- and session-scoped fixtures (a demo bag) are guarded too
@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item: pytest.Item):
    with _no_dds(item):
        yield


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item: pytest.Item):
    with _no_dds(item):
        yield


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item: pytest.Item):
    with _no_dds(item):
        yield


@pytest.fixture
def ros_domain():
    """A free ROS_DOMAIN_ID for this test (localhost-only discovery is enforced by the env);
    CORHDA_TEST_DOMAINS=LOW-HIGH narrows the range (default 1-100)."""
    from corhda_launch.launch_env import reserved_domain_id

    with reserved_domain_id(*domain_range_from_env(os.environ.get("CORHDA_TEST_DOMAINS", "1-100"))) as dom:
        yield dom


def domain_range_from_env(text: str) -> tuple[int, int]:
    """CORHDA_TEST_DOMAINS' LOW-HIGH (0 <= LOW <= HIGH <= 232, Fast DDS's domain ids on one host)."""
    low, sep, high = text.partition("-")
    try:
        lo, hi = int(low), int(high)
    except ValueError:
        lo = hi = -1
    if not sep or not 0 <= lo <= hi <= 232:
        pytest.exit(f"CORHDA_TEST_DOMAINS={text!r}: expected LOW-HIGH, 0 <= LOW <= HIGH <= 232", returncode=4)
    return lo, hi


@pytest.fixture
def ros_context(ros_domain):
    """An rclpy Context initialised on the test's own domain; yields (context, domain_id)."""
    import rclpy
    from rclpy.context import Context

    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") in ("LOCALHOST", "OFF")
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    try:
        yield ctx, ros_domain
    finally:
        rclpy.shutdown(context=ctx)
