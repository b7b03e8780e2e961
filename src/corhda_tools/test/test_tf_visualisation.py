"""TF and visualisation: the tf2_msgs fallback has Jazzy's type hash and steps aside for an installed
tf2_msgs; a short demo bag carries /tf_static (corhda +y = world +z), /tf equal to the ground truth,
and markers that bag_view renders."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from corhda_bag import bag as cb
from corhda_kinematics.quaternion import matrix_from_quaternion
from corhda_kinematics.rotation import rotation_matrix
from corhda_ros import ros_contract as rc
from corhda_ros.msg_conv import ground_truth_from_msg

# tf2_msgs/msg/TFMessage as ROS 2 Jazzy publishes it (the type hash in every Jazzy /tf endpoint,
# e.g. rmw_zenoh's liveliness tokens "tf2_msgs::msg::dds_::TFMessage_/RIHS01_e369...")
JAZZY_TFMESSAGE = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
SRC = Path(__file__).resolve().parents[2] / "tf2_msgs"


def test_tf2_msgs_type_hash_is_jazzys():
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory("tf2_msgs"))
    generated = json.loads((share / "msg" / "TFMessage.json").read_text())["type_hashes"][0]["hash_string"]
    from rosbags.typesys import Stores, get_typestore

    official = get_typestore(Stores.ROS2_JAZZY)     # rosbags' copy of the official Jazzy definitions
    assert generated == JAZZY_TFMESSAGE == official.hash_rihs01("tf2_msgs/msg/TFMessage")
    err = json.loads((share / "msg" / "TF2Error.json").read_text())["type_hashes"][0]["hash_string"]
    assert err == official.hash_rihs01("tf2_msgs/msg/TF2Error")


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not found")
def test_tf2_msgs_fallback_builds_nothing_where_tf2_msgs_is_installed(tmp_path):
    other = tmp_path / "opt_ros"
    (other / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (other / "share" / "ament_index" / "resource_index" / "packages" / "tf2_msgs").write_text("")
    env = {**os.environ, "AMENT_PREFIX_PATH": f"{other}:{os.environ.get('AMENT_PREFIX_PATH', '')}"}
    res = subprocess.run(["cmake", "-S", str(SRC), "-B", str(tmp_path / "build"),
                          f"-DCMAKE_INSTALL_PREFIX={tmp_path / 'install'}"], env=env, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"tf2_msgs is provided by {other}: this fallback builds nothing" in res.stdout


@pytest.fixture(scope="module")
def demo_bag(tmp_path_factory):
    from corhda_launch.scenario import load_scenario
    from corhda_tools.demo import configure, run_demo

    out = tmp_path_factory.mktemp("tfdemo") / "bag"
    demo = Path(__file__).resolve().parents[3] / "scenarios" / "demo.yaml"
    sc = configure(load_scenario(demo), picks=1, rate_per_min=40.0, cycle_time_s=1.0)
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
    from corhda_tools.bag_view import main, read_view

    view = read_view(demo_bag)
    assert len(view["ee_path"]) > 10 and {mk.ns for mk in view["markers"].markers} >= {"frame", "task", "cables", "ee"}
    assert main([str(demo_bag), str(tmp_path / "v.png")]) == 0
    assert 10_000 < (tmp_path / "v.png").stat().st_size < 500_000


def _two_robot_bag(path: Path) -> None:
    """A bag of two robots on one /tf: the default one and robot_a (frames under 'robot_a/')."""
    from geometry_msgs.msg import Point, TransformStamped
    from rclpy.serialization import serialize_message
    from visualization_msgs.msg import Marker, MarkerArray

    from tf2_msgs.msg import TFMessage

    def tf(parent: str, child: str, x: float) -> TransformStamped:
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id = parent, child
        t.transform.translation.x, t.transform.rotation.w = x, 1.0
        return t

    w = cb.open_writer(path, "mcap")
    conn = {name: w.add_connection(name, spec.type_name, typestore=cb.typestore())
            for name, spec in ((rc.TF_STATIC.name, rc.TF_STATIC), (rc.TF.name, rc.TF),
                               (rc.MARKERS.name, rc.MARKERS), (rc.MARKERS.in_namespace("robot_a"), rc.MARKERS))}
    t0 = 10**18
    w.write(conn[rc.TF_STATIC.name], t0, serialize_message(TFMessage(transforms=[tf(rc.WORLD_FRAME, rc.FIXED_FRAME,
                                                                                      0.0)])))
    w.write(conn[rc.TF_STATIC.name], t0 + 1, serialize_message(TFMessage(transforms=[
        tf(rc.WORLD_FRAME, "robot_a/corhda_frame", 5.0)])))
    for k in range(3):
        w.write(conn[rc.TF.name], t0 + 10 + k, serialize_message(TFMessage(transforms=[
            tf(rc.FIXED_FRAME, rc.EE_FRAME, 0.1 * k), tf("robot_a/corhda_frame", "robot_a/ee", 1.0 + 0.1 * k)])))
    for topic, frame in ((rc.MARKERS.name, rc.FIXED_FRAME),
                         (rc.MARKERS.in_namespace("robot_a"), "robot_a/corhda_frame")):
        mk = Marker(type=Marker.LINE_LIST, ns="frame", points=[Point(x=0.0), Point(x=1.0)])
        mk.header.frame_id = frame
        w.write(conn[topic], t0 + 20, serialize_message(MarkerArray(markers=[mk])))
    w.close()


def test_bag_view_reads_the_robot_of_a_namespace(tmp_path):
    from corhda_tools.bag_view import main, read_view

    _two_robot_bag(tmp_path / "b")
    a = read_view(tmp_path / "b", namespace="robot_a")
    assert a["fixed"] == "robot_a/corhda_frame" and a["static"][1][0] == 5.0
    np.testing.assert_allclose(a["ee_path"][:, 0], [1.0, 1.1, 1.2])            # robot_a's EE only
    assert [mk.header.frame_id for mk in a["markers"].markers] == ["robot_a/corhda_frame"]
    d = read_view(tmp_path / "b")                                              # the default robot
    assert d["fixed"] == rc.FIXED_FRAME and d["static"][1][0] == 0.0
    np.testing.assert_allclose(d["ee_path"][:, 0], [0.0, 0.1, 0.2])
    assert main([str(tmp_path / "b"), str(tmp_path / "a.png"), "--namespace", "robot_a"]) == 0
    assert main([str(tmp_path / "b"), str(tmp_path / "x.png"), "--frame-prefix", "/bad"]) == 1
    assert main([str(tmp_path / "b"), str(tmp_path / "x.png"), "--namespace", "robot_b"]) == 1
