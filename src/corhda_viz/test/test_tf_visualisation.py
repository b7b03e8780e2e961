"""TF and visualisation: the tf2_msgs fallback has Jazzy's type hash and steps aside for an installed
tf2_msgs; bag_view reads the robot of a namespace (a demo bag's TF and its rendering:
tests/test_tf_demo_ros.py, which runs corhda_tools' demo)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from corhda_bag import bag as cb
from corhda_ros import ros_contract as rc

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
    from corhda_viz.bag_view import main, read_view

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
