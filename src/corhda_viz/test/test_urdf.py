"""The URDFs (frame, EE) are the robot description's, urdfdom and urdf_parser_py accept them, the RViz
config shows them, and tf_publisher latches them beside its (prefixed) TF frames."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from corhda_kinematics.robot import load_robot
from corhda_ros import ros_contract as rc
from corhda_viz import robot_urdf as ru

PKG = Path(__file__).resolve().parents[1]
URDF_DIR = PKG / "urdf"
ROBOT = load_robot("corhda")


def _check_urdf(path: Path) -> subprocess.CompletedProcess:
    exe = shutil.which("check_urdf")
    assert exe, "check_urdf not on PATH (urdfdom: test_depend of corhda_viz; the venv has cmeel-urdfdom)"
    return subprocess.run([exe, str(path)], capture_output=True, text=True, timeout=60)


def _rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx                                     # URDF: fixed-axis roll, pitch, yaw


def test_packaged_urdfs_are_the_descriptions_output():
    assert sorted(p.name for p in URDF_DIR.glob("*.urdf")) == ["corhda_ee.urdf", "corhda_frame.urdf"]
    assert ru.stale_urdfs(ROBOT, URDF_DIR) == [], "regenerate: python -m corhda_viz.robot_urdf --out-dir " \
        "src/corhda_viz/urdf"
    assert ru.main(["--check", str(URDF_DIR)]) == 0


@pytest.mark.parametrize(("name", "root"), [("corhda_frame.urdf", rc.FIXED_FRAME), ("corhda_ee.urdf", rc.EE_FRAME)])
def test_urdfdom_check_urdf_accepts_each(name, root):
    res = _check_urdf(URDF_DIR / name)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Successfully Parsed XML" in res.stdout and f"root Link: {root} has 0 child(ren)" in res.stdout


def test_check_urdf_refuses_frame_and_ee_in_one_description(tmp_path):
    """The former single file (two links, no joint): the checker used above does reject it."""
    ee_link = ru.ee_urdf(ROBOT).split("<link", 1)[1].rsplit("</robot>", 1)[0]
    both = ru.frame_urdf(ROBOT).replace("</robot>", "<link" + ee_link + "</robot>")
    (tmp_path / "both.urdf").write_text(both)
    res = _check_urdf(tmp_path / "both.urdf")
    assert res.returncode != 0 and "Two root links found" in res.stdout + res.stderr


def test_urdf_parser_py_reads_the_geometry_of_the_description():
    from urdf_parser_py.urdf import URDF

    g = ROBOT.geometry
    frame = URDF.from_xml_string((URDF_DIR / "corhda_frame.urdf").read_text())
    assert frame.get_root() == rc.FIXED_FRAME and not frame.joints and len(frame.links) == 1
    visuals = frame.links[0].visuals                       # the 12 edges, then the pulleys in cable order
    assert len(visuals) == 12 + ROBOT.num_cables
    edges = visuals[:12]
    lo = np.min([np.asarray(v.origin.xyz) - np.asarray(v.geometry.size) / 2 + ru.EDGE_M / 2 for v in edges], axis=0)
    hi = np.max([np.asarray(v.origin.xyz) + np.asarray(v.geometry.size) / 2 - ru.EDGE_M / 2 for v in edges], axis=0)
    np.testing.assert_allclose(lo, g.frame_min_m, atol=1e-12)
    np.testing.assert_allclose(hi, g.frame_max_m, atol=1e-12)
    for i in range(ROBOT.num_cables):
        v = visuals[12 + i]
        np.testing.assert_allclose(v.origin.xyz, g.frame_anchors_m[i], atol=1e-12)       # at A_0,i
        assert v.geometry.radius == pytest.approx(g.pulley_radius_m[i])
        np.testing.assert_allclose(_rpy_matrix(v.origin.rpy)[:, 2], g.swivel_axis[i], atol=1e-12)   # its swivel axis

    ee = URDF.from_xml_string((URDF_DIR / "corhda_ee.urdf").read_text())
    assert ee.get_root() == rc.EE_FRAME and not ee.joints and len(ee.links) == 1
    visuals = ee.links[0].visuals                          # body, the anchors in cable order, the pick point
    assert len(visuals) == 2 + ROBOT.num_cables
    for i in range(ROBOT.num_cables):
        np.testing.assert_allclose(visuals[1 + i].origin.xyz, g.ee_anchors_m[i], atol=1e-12)
    np.testing.assert_allclose(visuals[-1].origin.xyz, g.pick_offset_m, atol=1e-12)
    body = visuals[0]
    lo, hi = np.asarray(body.origin.xyz) - np.asarray(body.geometry.size) / 2, \
        np.asarray(body.origin.xyz) + np.asarray(body.geometry.size) / 2
    np.testing.assert_allclose(lo, g.ee_anchors_m.min(axis=0), atol=1e-12)   # spans the B_i
    np.testing.assert_allclose(hi, g.ee_anchors_m.max(axis=0), atol=1e-12)


def test_generator_cli_bad_robot_is_one_line(capsys, tmp_path):
    assert ru.main(["--robot", str(tmp_path / "nope.yaml"), "--out-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("robot_urdf: ") and "\n" not in err


def test_rviz_config_shows_both_robot_models_and_the_markers():
    cfg = yaml.safe_load((PKG / "rviz" / "corhda.rviz").read_text())
    displays = cfg["Visualization Manager"]["Displays"]
    models = [d for d in displays if d["Class"] == "rviz_default_plugins/RobotModel"]
    assert all(d["Enabled"] and d["Description Source"] == "Topic" for d in models)
    topics = {d["Description Topic"]["Value"] for d in models}
    assert topics == {rc.FRAME_DESCRIPTION.name, rc.EE_DESCRIPTION.name}
    assert all(d["Description Topic"]["Durability Policy"] == "Transient Local" for d in models)   # latched
    assert [d["Topic"]["Value"] for d in displays if d["Class"].endswith("/MarkerArray")] == [rc.MARKERS.name]
    assert cfg["Visualization Manager"]["Global Options"]["Fixed Frame"] == rc.WORLD_FRAME


@pytest.mark.ros
def test_tf_publisher_latches_the_urdfs_and_prefixes_its_frames(ros_context):
    """In /robot_a: the URDFs on /robot_a/robot_description/{frame,ee} (late joiners get them) and
    world -> robot_a/corhda_frame on /tf_static."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String

    from corhda_launch.launch_env import wait_until
    from corhda_ros.ros_qos import qos_for
    from corhda_viz.tf_publisher import TfPublisher
    from tf2_msgs.msg import TFMessage

    ctx, _dom = ros_context
    ex = SingleThreadedExecutor(context=ctx)
    tf = TfPublisher(context=ctx, namespace="/robot_a")
    probe = Node("urdf_probe", context=ctx)
    got: dict[str, str] = {}
    static: list = []
    try:
        ex.add_node(tf)
        ex.add_node(probe)
        for spec in (rc.FRAME_DESCRIPTION, rc.EE_DESCRIPTION):
            probe.create_subscription(String, spec.in_namespace("robot_a"),
                                      lambda m, s=spec: got.__setitem__(s.topic, m.data), qos_for(spec))
        probe.create_subscription(TFMessage, rc.TF_STATIC.topic, lambda m: static.extend(m.transforms),
                                  qos_for(rc.TF_STATIC))
        assert wait_until(lambda: len(got) == 2 and static, 30.0, lambda: ex.spin_once(timeout_sec=0.05)), (got, static)
    finally:
        ex.shutdown()
        tf.destroy_node()
        probe.destroy_node()
    assert got[rc.FRAME_DESCRIPTION.topic] == ru.frame_urdf(ROBOT)
    assert got[rc.EE_DESCRIPTION.topic] == ru.ee_urdf(ROBOT)
    assert [(t.header.frame_id, t.child_frame_id) for t in static] == [(rc.WORLD_FRAME, "robot_a/corhda_frame")]
    assert (tf.fixed_frame, tf.ee_frame) == ("robot_a/corhda_frame", "robot_a/ee")
