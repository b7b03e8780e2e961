"""tf_publisher: the robot on TF, for RViz and every tf2 user.

- /tf_static: `world` (REP 103: z up) -> `corhda_frame` (the thesis frame, +y up), a rotation of
  +90 deg about x (corhda +y = world +z, corhda +z = world -y), no translation: RViz with fixed
  frame `world` shows the robot upright.
- /tf: `corhda_frame` -> `ee`, the EE pose [x y z ex ey ez] (R = Rx Ry Rz). Source `ground_truth`
  (simulation: the batched GroundTruth, its newest row) or `controller` (otherwise: the
  controller's ControllerStatus.reference_pose). At most `rate_hz` (<= 100) transforms per second
  of ROS time, each stamped with the time of the row it carries.
- Frames per robot: `corhda_frame` and `ee` carry the parameter `frame_prefix` (default from the
  node's namespace: "" in /corhda, "robot_a/" in /robot_a; ros_contract.default_frame_prefix);
  `world` is shared, so two robots on one domain are two subtrees of one TF tree.
- robot_description/frame and robot_description/ee (latched std_msgs/String): the URDFs of the frame
  and of the EE (corhda_viz.robot_urdf) for RViz's RobotModel displays (their TF Prefix: the
  frame prefix). Parameter `publish_description` (default true).

Pure maths in `static_world_transform` / `ee_transform` (numpy, used by the tests and the bag
renderer); the node is a thin adapter.
"""

from __future__ import annotations

import functools
import sys

import numpy as np

from corhda_kinematics.quaternion import quaternion_from_matrix
from corhda_kinematics.rotation import rotation_matrix
from corhda_ros import ros_contract as rc

SOURCES = ("ground_truth", "controller")
TICK_S = 1e-3                                  # one row of a batched message per 1 ms drive cycle
# world <- corhda_frame: columns are corhda's x, y, z axes in world coordinates (Rx(+90 deg))
WORLD_R_CORHDA = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def static_world_transform() -> tuple[np.ndarray, np.ndarray]:
    """(translation (3,), quaternion [x y z w]) of corhda_frame in world."""
    return np.zeros(3), quaternion_from_matrix(WORLD_R_CORHDA)


def ee_transform(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(translation (3,), quaternion [x y z w]) of the EE frame in corhda_frame from a pose row."""
    pose = np.asarray(pose, dtype=float)
    return pose[:3].copy(), quaternion_from_matrix(rotation_matrix(pose[3:6]))


def _transform_msg(parent: str, child: str, stamp, translation: np.ndarray, quat: np.ndarray):
    from geometry_msgs.msg import TransformStamped

    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id, t.child_frame_id = parent, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(v) for v in translation)
    (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
     t.transform.rotation.w) = (float(v) for v in quat)
    return t


@functools.cache
def _tf_node_class():
    from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
    from rclpy.node import Node
    from rclpy.time import Time

    from corhda_kinematics.robot import load_robot
    from corhda_ros.msg_conv import MessageError, controller_status_from_msg, ground_truth_from_msg
    from corhda_ros.ros_qos import qos_for
    from tf2_msgs.msg import TFMessage

    class TfPublisher(Node):
        def __init__(self, **kwargs) -> None:
            super().__init__(kwargs.pop("node_name", "tf_publisher"), **kwargs)
            self.declare_parameter("robot", "corhda", ParameterDescriptor(description="robot description"))
            self.declare_parameter("source", "ground_truth", ParameterDescriptor(
                description="EE pose source: ground_truth (simulation) or controller (reference_pose)"))
            self.declare_parameter("rate_hz", 100.0, ParameterDescriptor(
                description="most /tf transforms per second of ROS time (the drive loop is 1 kHz; RViz "
                            "needs far less)", floating_point_range=[FloatingPointRange(from_value=1.0,
                                                                                       to_value=100.0)]))
            self.declare_parameter("frame_prefix", rc.default_frame_prefix(self.get_namespace()),
                                   ParameterDescriptor(description="prefix of this robot's TF frames "
                                                       "(default from the namespace; '' for none)"))
            self.declare_parameter("publish_description", True, ParameterDescriptor(
                description="latch the frame and EE URDFs on robot_description/frame and /ee"))
            source = str(self.get_parameter("source").value)
            if source not in SOURCES:
                raise ValueError(f"parameter source must be one of {', '.join(SOURCES)}, got '{source}'")
            prefix = str(self.get_parameter("frame_prefix").value)
            self.fixed_frame = rc.frame_name(rc.FIXED_FRAME, prefix)      # ValueError: one line
            self.ee_frame = rc.frame_name(rc.EE_FRAME, prefix)
            robot = load_robot(self.get_parameter("robot").value)
            self._num_cables = robot.num_cables
            self._min_period_ns = int(1e9 / float(self.get_parameter("rate_hz").value))
            self._last_ns: int | None = None
            self._tf = self.create_publisher(TFMessage, rc.TF.topic, qos_for(rc.TF))
            self._static = self.create_publisher(TFMessage, rc.TF_STATIC.topic, qos_for(rc.TF_STATIC))
            trans, quat = static_world_transform()
            self._static.publish(TFMessage(transforms=[_transform_msg(
                rc.WORLD_FRAME, self.fixed_frame, self.get_clock().now().to_msg(), trans, quat)]))
            if self.get_parameter("publish_description").value:
                from std_msgs.msg import String

                from corhda_viz.robot_urdf import ee_urdf, frame_urdf

                self._descriptions = []
                for spec, text in ((rc.FRAME_DESCRIPTION, frame_urdf(robot)), (rc.EE_DESCRIPTION, ee_urdf(robot))):
                    pub = self.create_publisher(String, spec.topic, qos_for(spec))
                    pub.publish(String(data=text))
                    self._descriptions.append(pub)
            if source == "ground_truth":
                self.create_subscription(type(self)._gt_type(), rc.GROUND_TRUTH.topic, self._on_truth,
                                         qos_for(rc.GROUND_TRUTH))
            else:
                self.create_subscription(type(self)._cs_type(), rc.CONTROLLER_STATUS.topic, self._on_status,
                                         qos_for(rc.CONTROLLER_STATUS))

        @staticmethod
        def _gt_type():
            from corhda_msgs.msg import GroundTruth

            return GroundTruth

        @staticmethod
        def _cs_type():
            from corhda_msgs.msg import ControllerStatus

            return ControllerStatus

        def _publish(self, stamp_ns: int, pose: np.ndarray) -> None:
            if self._last_ns is not None and stamp_ns - self._last_ns < self._min_period_ns:
                return
            self._last_ns = stamp_ns
            trans, quat = ee_transform(pose)
            self._tf.publish(TFMessage(transforms=[_transform_msg(
                self.fixed_frame, self.ee_frame, Time(nanoseconds=stamp_ns).to_msg(), trans, quat)]))

        def _on_truth(self, msg) -> None:
            try:
                b = ground_truth_from_msg(msg, self._num_cables)
            except MessageError as exc:
                self.get_logger().error(f"malformed ground truth dropped: {exc}", throttle_duration_sec=1.0)
                return
            if b.pose.shape[0] == 0:
                return
            stamp = Time.from_msg(msg.header.stamp).nanoseconds + int(round((b.pose.shape[0] - 1) * TICK_S * 1e9))
            self._publish(stamp, b.pose[-1])

        def _on_status(self, msg) -> None:
            try:
                controller_status_from_msg(msg, self._num_cables)
            except MessageError as exc:
                self.get_logger().error(f"malformed controller status dropped: {exc}", throttle_duration_sec=1.0)
                return
            pose = np.asarray(msg.reference_pose, dtype=float)
            if pose.shape == (6,) and np.all(np.isfinite(pose)):
                self._publish(Time.from_msg(msg.header.stamp).nanoseconds, pose)

    return TfPublisher


def __getattr__(name: str):
    if name == "TfPublisher":                   # composable class, built on first use (rclpy imports)
        return _tf_node_class()
    raise AttributeError(name)


def main(args: list[str] | None = None) -> int:
    from corhda_ros.ros_qos import run_node

    return run_node(_tf_node_class(), args)


if __name__ == "__main__":
    sys.exit(main())
