"""marker_publisher: RViz markers of the robot (frame, task boxes, cables, EE) from ground truth.

For people who have RViz: add a MarkerArray display on /corhda/markers (share/corhda_viz/rviz/corhda.rviz
has it). Markers are in `corhda_frame` under the parameter `frame_prefix` (default from the
namespace: "" in /corhda, "robot_a/" in /robot_a). Cables are drawn from their pulley exit points
A_i to B_i (swivel-pulley IK of the measured pose), red when slack; the EE box is the URDF's
(robot_urdf.ee_box: the anchors' bounding box).
"""

from __future__ import annotations

import sys

import numpy as np
from corhda_msgs.msg import GroundTruth
from geometry_msgs.msg import Point
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from visualization_msgs.msg import Marker, MarkerArray

from corhda_kinematics.ik import inverse_kinematics
from corhda_kinematics.quaternion import quaternion_from_matrix
from corhda_kinematics.robot import Box, load_robot
from corhda_ros import ros_contract as rc
from corhda_ros.msg_conv import MessageError, ground_truth_from_msg
from corhda_ros.ros_qos import qos_for, run_node
from corhda_viz.robot_urdf import ee_box


def box_edges(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(24, 3) endpoints of the 12 edges of an axis-aligned box (LINE_LIST order)."""
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    pairs = [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
    return np.array([c[k] for p in pairs for k in p])


def _points(arr: np.ndarray) -> list[Point]:
    return [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in arr]


class MarkerPublisher(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__(kwargs.pop("node_name", "marker_publisher"), **kwargs)
        self.declare_parameter("robot", "corhda", ParameterDescriptor(description="robot description"))
        self.declare_parameter("rate_hz", 20.0, ParameterDescriptor(
            description="marker rate (ROS time)", floating_point_range=[FloatingPointRange(from_value=0.1,
                                                                                          to_value=100.0)]))
        self.declare_parameter("frame_prefix", rc.default_frame_prefix(self.get_namespace()), ParameterDescriptor(
            description="this robot's TF frame prefix (default from the namespace: '' in /corhda)"))
        self.frame_id = rc.frame_name(rc.FIXED_FRAME, str(self.get_parameter("frame_prefix").value))
        self.robot = load_robot(self.get_parameter("robot").value)
        self._ee_centre, self._ee_size = ee_box(self.robot.geometry)
        self._truth = None          # the newest ground-truth row: (pose (6,), true tensions (m,))
        self._pub = self.create_publisher(MarkerArray, rc.MARKERS.topic, qos_for(rc.MARKERS))
        self.create_subscription(GroundTruth, rc.GROUND_TRUTH.topic, self._on_truth, qos_for(rc.GROUND_TRUTH))
        self.create_timer(1.0 / float(self.get_parameter("rate_hz").value), self._publish)

    def _on_truth(self, msg: GroundTruth) -> None:
        try:
            b = ground_truth_from_msg(msg, self.robot.num_cables)
        except MessageError as exc:
            self.get_logger().error(f"malformed ground truth dropped: {exc}", throttle_duration_sec=1.0)
            return
        self._truth = (b.pose[-1], b.true_tension_n[-1])

    def _marker(self, mid: int, kind: int, ns: str, rgba: tuple[float, float, float, float]) -> Marker:
        mk = Marker()
        mk.header.frame_id = self.frame_id
        mk.header.stamp = self.get_clock().now().to_msg()
        mk.ns, mk.id, mk.type, mk.action = ns, mid, kind, Marker.ADD
        mk.color.r, mk.color.g, mk.color.b, mk.color.a = rgba
        mk.pose.orientation.w = 1.0
        mk.scale.x = mk.scale.y = mk.scale.z = 0.004
        return mk

    def _publish(self) -> None:
        g = self.robot.geometry
        arr = MarkerArray()
        frame = self._marker(0, Marker.LINE_LIST, "frame", (0.6, 0.6, 0.6, 1.0))
        frame.points = _points(box_edges(g.frame_min_m, g.frame_max_m))
        arr.markers.append(frame)
        for k, b in enumerate((*self.robot.bins, *self.robot.conveyor)):
            assert isinstance(b, Box)
            box = self._marker(10 + k, Marker.LINE_LIST, "task", (0.2, 0.4, 1.0, 1.0))
            box.points = _points(box_edges(b.min_m, b.max_m))
            arr.markers.append(box)
        if self._truth is not None:
            pose, tens = self._truth
            ik = inverse_kinematics(g, pose)
            slack = tens <= 0.0
            for i in range(self.robot.num_cables):
                c = self._marker(100 + i, Marker.LINE_STRIP, "cables",
                                 (1.0, 0.1, 0.1, 1.0) if slack[i] else (0.1, 0.9, 0.2, 1.0))
                c.points = _points(np.stack([ik.exit_points_m[0, i], ik.anchor_world_m[0, i]]))
                arr.markers.append(c)
            ee = self._marker(200, Marker.CUBE, "ee", (0.9, 0.6, 0.1, 0.8))
            q = quaternion_from_matrix(ik.rotation[0])
            centre = pose[:3] + ik.rotation[0] @ self._ee_centre
            ee.pose.position.x, ee.pose.position.y, ee.pose.position.z = (float(v) for v in centre)
            (ee.pose.orientation.x, ee.pose.orientation.y, ee.pose.orientation.z,
             ee.pose.orientation.w) = (float(v) for v in q)
            ee.scale.x, ee.scale.y, ee.scale.z = (float(v) for v in self._ee_size)
            arr.markers.append(ee)
        self._pub.publish(arr)


def main(args: list[str] | None = None) -> int:
    return run_node(MarkerPublisher, args)


if __name__ == "__main__":
    sys.exit(main())
