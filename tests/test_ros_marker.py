"""The `ros` marker selects: a test without it starts no DDS participant (the root conftest.py's
checks), so `-m "not ros"` (make test-fast) runs none."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _root_conftest():
    spec = importlib.util.spec_from_file_location("corhda_root_conftest", ROOT / "conftest.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _item(nodeid: str, fixtures: tuple[str, ...], ros: bool) -> SimpleNamespace:
    return SimpleNamespace(nodeid=nodeid, fixturenames=list(fixtures),
                           get_closest_marker=lambda name: object() if ros and name == "ros" else None)


def test_a_test_on_the_ros_fixtures_without_the_marker_is_refused_at_collection():
    hook = _root_conftest().pytest_collection_modifyitems
    hook(None, [_item("t.py::marked", ("ros_context", "ros_domain"), True), _item("t.py::plain", ("tmp_path",), False)])
    with pytest.raises(pytest.UsageError, match=r"without the `ros` marker[^\n]*\n  t\.py::unmarked$"):
        hook(None, [_item("t.py::marked", ("ros_domain",), True), _item("t.py::unmarked", ("ros_domain",), False)])


def test_a_test_without_the_marker_initialises_no_rclpy_context_here_or_in_a_child():
    import rclpy
    from rclpy.context import Context

    from corhda_launch.launch_env import reserved_domain_id

    with pytest.raises(RuntimeError, match=r"test_ros_marker\.py::.* is not marked @pytest.mark.ros"):
        rclpy.init(context=Context())
    with pytest.raises(RuntimeError, match=r"no ROS domain here \(CORHDA_NO_DDS\)"), reserved_domain_id():
        pass
    child = subprocess.run([sys.executable, "-c", "import rclpy; from rclpy.context import Context; "
                            "rclpy.init(context=Context()); print('initialised')"],
                           capture_output=True, text=True, timeout=120)
    assert child.returncode != 0 and "initialised" not in child.stdout, child.stdout + child.stderr
    assert "ROS_DOMAIN_ID is not an integral number" in child.stderr, child.stderr
