"""Vision stand-in node: publishes geometry_msgs/PoseStamped pick poses of the pick point P.

Poses come from a file (CSV/YAML) or are sampled in the bins, at `rate_per_min` paced by ROS
time (so lockstep simulations with /clock are not flooded). The schedule starts only once
`min_subscribers` subscriptions have matched the pick-pose publisher (the topic is volatile:
a pose sent before its reader matched is lost), then waits `start_delay_s`. The real vision
node replaces it by publishing to the same topic. Counts accepted and rejected picks from the
plan status.
"""

from __future__ import annotations

import sys

from corhda_msgs.msg import PlanStatus
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from corhda_kinematics.robot import load_robot
from corhda_ros import ros_contract as rc
from corhda_ros.ros_qos import qos_for, run_node
from corhda_vision.vision import PickPoses, read_pick_file, sample_pick_poses


class PickPosePublisher(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__(kwargs.pop("node_name", "pick_pose_publisher"), **kwargs)
        self.declare_parameter("robot", "corhda", ParameterDescriptor(
            description="robot description (packaged name or YAML path)"))
        self.declare_parameter("source", "sample", ParameterDescriptor(
            description="'sample' (uniform in the bins) or a CSV/YAML file of pick poses"))
        self.declare_parameter("rate_per_min", 100.0, ParameterDescriptor(
            description="pick poses per minute of ROS time",
            floating_point_range=[FloatingPointRange(from_value=0.1, to_value=6000.0)]))
        self.declare_parameter("count", 0, ParameterDescriptor(
            description="number of poses to publish (0: all of the file / unlimited sampling)",
            integer_range=[IntegerRange(from_value=0, to_value=10_000_000)]))
        self.declare_parameter("seed", 0, ParameterDescriptor(description="random seed for sampling"))
        self.declare_parameter("max_tilt_rad", 0.0, ParameterDescriptor(
            description="max tilt of the EE y' axis for sampled picks [rad]",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1.2)]))
        self.declare_parameter("frame_prefix", rc.default_frame_prefix(self.get_namespace()), ParameterDescriptor(
            description="this robot's TF frame prefix (default from the namespace: '' in /corhda)"))
        fixed = rc.frame_name(rc.FIXED_FRAME, str(self.get_parameter("frame_prefix").value))
        self.declare_parameter("frame_id", fixed, ParameterDescriptor(
            description="frame id of the poses (default: the prefixed corhda_frame)"))
        self.declare_parameter("min_subscribers", 1, ParameterDescriptor(
            description="matched pick-pose subscriptions needed before the schedule starts",
            integer_range=[IntegerRange(from_value=0, to_value=1000)]))
        self.declare_parameter("start_delay_s", 0.5, ParameterDescriptor(
            description="ROS-time delay before the first pose, counted from the subscribers' match",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=3600.0)]))

        gp = self.get_parameter
        self._frame_id = gp("frame_id").value
        count = int(gp("count").value)
        source = str(gp("source").value)
        robot = load_robot(gp("robot").value)
        if source == "sample":
            self._poses: PickPoses = sample_pick_poses(robot, count or 100_000, int(gp("seed").value),
                                                       float(gp("max_tilt_rad").value))
        else:
            self._poses = read_pick_file(source)
            if count:
                self._poses = PickPoses(self._poses.positions_m[:count], self._poses.quaternions[:count])
        self._next = 0
        self.published = 0
        self.accepted = 0
        self.rejected = 0
        self._pub = self.create_publisher(PoseStamped, rc.PICK_POSES.topic, qos_for(rc.PICK_POSES))
        self._status_sub = self.create_subscription(PlanStatus, rc.PLAN_STATUS.topic, self._on_status,
                                                    qos_for(rc.PLAN_STATUS))
        self._period = 60.0 / float(gp("rate_per_min").value)
        self._start_delay = float(gp("start_delay_s").value)
        self._min_subscribers = int(gp("min_subscribers").value)
        self._t_start = None
        self._timer = self.create_timer(min(self._period, 0.05), self._tick)
        self.get_logger().info(
            f"publishing {len(self._poses)} pick poses from {source!r} at {60.0 / self._period:.1f}/min "
            f"on {self._pub.topic_name}")

    def _tick(self) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        if self._t_start is None:
            if self._pub.get_subscription_count() < self._min_subscribers:
                return
            self._t_start = now + self._start_delay
        if self._next >= len(self._poses):
            return
        due = self._t_start + self._next * self._period
        if now < due:
            return
        msg = PoseStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self._frame_id
        p = self._poses.positions_m[self._next]
        q = self._poses.quaternions[self._next]
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
        (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
         msg.pose.orientation.w) = (float(v) for v in q)
        self._pub.publish(msg)
        self._next += 1
        self.published += 1

    def _on_status(self, msg: PlanStatus) -> None:
        if msg.status == PlanStatus.ACCEPTED:
            self.accepted += 1
        elif msg.status == PlanStatus.REJECTED:
            self.rejected += 1
            self.get_logger().warning(f"pick rejected: {msg.reason}")

    def summary(self) -> str:
        return f"published={self.published} accepted={self.accepted} rejected={self.rejected}"


def main(args: list[str] | None = None) -> int:
    return run_node(PickPosePublisher, args)


if __name__ == "__main__":
    sys.exit(main())
