"""TF and visualisation of a short demo: its bag carries /tf_static (corhda +y = world +z), /tf equal to
the ground truth, and markers that bag_view renders (corhda_viz's own tests: src/corhda_viz/test)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from corhda_bag import bag as cb
from corhda_kinematics.quaternion import matrix_from_quaternion
from corhda_kinematics.rotation import rotation_matrix
from corhda_ros import ros_contract as rc
from corhda_ros.msg_conv import ground_truth_from_msg


@pytest.fixture(scope="module")
def demo_bag(tmp_path_factory):
    from corhda_launch.scenario import load_scenario
    from corhda_tools.demo import configure, run_demo

    out = tmp_path_factory.mktemp("tfdemo") / "bag"
    demo = Path(__file__).resolve().parents[1] / "scenarios" / "demo.yaml"
    sc = configure(load_scenario(demo), picks=1, rate_per_min=40.0, cycle_time_s=1.0, start_delay_s=0.5)
    res = run_demo(sc, out, timeout_s=240, progress=False, report=False)
    assert res.dead_node is None and not res.timed_out and res.done == 1
    return out


@pytest.mark.ros
@pytest.mark.slow
def test_demo_bag_tf_is_the_ground_truth_in_an_upright_world(demo_bag):
    counts = {t.name: t.count for t in cb.info(demo_bag).topics}
    assert counts[rc.TF_STATIC.name] == 1 and counts[rc.TF.name] > 10 and counts[rc.MARKERS.name] > 0
    static = [t for _, _, m in cb.read_messages(demo_bag, [rc.TF_STATIC.name]) for t in m.transforms]
    assert [(t.header.frame_id, t.child_frame_id) for t in static] == [(rc.WORLD_FRAME, rc.FIXED_FRAME)]
    q = static[0].transform.rotation
    w_r_c = matrix_from_quaternion(np.array([q.x, q.y, q.z, q.w]))
    np.testing.assert_allclose(w_r_c @ [0, 1, 0], [0, 0, 1], atol=1e-12)     # corhda +y is world up
    np.testing.assert_allclose(w_r_c @ [1, 0, 0], [1, 0, 0], atol=1e-12)

    truth: dict[int, np.ndarray] = {}
    for _, _, m in cb.read_messages(demo_bag, [rc.GROUND_TRUTH.name]):
        b = ground_truth_from_msg(m, 8)
        t0 = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        for k in range(b.pose.shape[0]):
            truth[t0 + k * 1_000_000] = b.pose[k]
    stamps = []
    for _, _, m in cb.read_messages(demo_bag, [rc.TF.name]):
        for t in m.transforms:
            assert (t.header.frame_id, t.child_frame_id) == (rc.FIXED_FRAME, rc.EE_FRAME)
            ns = t.header.stamp.sec * 10**9 + t.header.stamp.nanosec
            stamps.append(ns)
            pose = truth[ns]                                   # stamped with the row it carries
            tr = t.transform.translation
            p = np.array([tr.x, tr.y, tr.z])
            np.testing.assert_allclose(p, pose[:3], atol=1e-12)
            np.testing.assert_allclose(w_r_c @ p, [pose[0], -pose[2], pose[1]], atol=1e-12)   # in world
            r = t.transform.rotation
            np.testing.assert_allclose(matrix_from_quaternion(np.array([r.x, r.y, r.z, r.w])),
                                       rotation_matrix(pose[3:6]), atol=1e-9)
    assert len(stamps) > 10 and np.min(np.diff(stamps)) >= 10_000_000          # <= 100 Hz of ROS time


@pytest.mark.ros
@pytest.mark.slow
def test_bag_view_renders_the_demo_bag(demo_bag, tmp_path):
    from corhda_viz.bag_view import main, read_view

    view = read_view(demo_bag)
    assert len(view["ee_path"]) > 10 and {mk.ns for mk in view["markers"].markers} >= {"frame", "task", "cables", "ee"}
    assert main([str(demo_bag), str(tmp_path / "v.png")]) == 0
    assert 10_000 < (tmp_path / "v.png").stat().st_size < 500_000
