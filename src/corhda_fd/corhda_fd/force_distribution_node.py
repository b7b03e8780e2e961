"""force_distribution_node: planned trajectory chunks in, force plans (and verdicts) out.

For every TrajectoryChunk: IK structure matrix + EE dynamics (Eq. 2.43) + the
feasible-polygon minimum-norm distribution (Eqs. 2.50-2.54) per sample, the force-controlled
pair per sample (PairSelector with hysteresis, continuing from the previous plan), and a
ForcePlanChunk with the same plan id: tensions, per-sample feasibility and margins, and a
verdict with the reason when infeasible (surfaced by the trajectory node's plan status).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from corhda_msgs.msg import ForcePlanChunk, TrajectoryChunk
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node

from corhda_fd.force_distribution import plan_distribution
from corhda_fd.force_pair_parameters import declare_force_pair_parameters
from corhda_fd.pair_selection import PairSelector
from corhda_kinematics.robot import load_robot
from corhda_ros import ros_contract as rc
from corhda_ros.msg_conv import MessageError, fill_force_plan_msg, trajectory_from_msg
from corhda_ros.ros_qos import qos_for, run_node


class ForceDistributionNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__(kwargs.pop("node_name", "force_distribution_node"), **kwargs)
        d = self.declare_parameter
        d("robot", "corhda", ParameterDescriptor(description="robot description (name or YAML path)"))
        d("ee", "", ParameterDescriptor(description="end-effector name (empty: the description's default)"))
        d("payload_kg", 0.0, ParameterDescriptor(description="payload at the pick point P",
                                                 floating_point_range=[FloatingPointRange(from_value=0.0,
                                                                                          to_value=20.0)]))
        d("f_min_n", 0.0, ParameterDescriptor(
            description="FD lower limit (0: the description's f'_min; 50 N gives the IKC variant of Table 5.17)",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0)]))
        d("method", "min_norm", ParameterDescriptor(description="min_norm | weighted | centroid"))
        d("pair_side_from_index", True, ParameterDescriptor(
            description="assign the force-controlled pairs to the sides of the split plane by the FD "
                        "sensitivity index (false: force_pairs.low_side_pair)"))
        gp = self.get_parameter
        self.robot = load_robot(gp("robot").value)
        force_pairs = declare_force_pair_parameters(self, self.robot)
        self._ee = gp("ee").value or None
        self._payload = float(gp("payload_kg").value)
        self._method = str(gp("method").value)
        fmin = float(gp("f_min_n").value)
        self._f_min = fmin if fmin > 0 else self.robot.tension.f_min_fd_n
        t0 = time.monotonic()
        self.selector = PairSelector.from_robot(self.robot, use_index=bool(gp("pair_side_from_index").value),
                                              force_pairs=force_pairs)
        self._last_pair: tuple[int, int] | None = None
        self._pub = self.create_publisher(ForcePlanChunk, rc.FORCE_PLAN.topic, qos_for(rc.FORCE_PLAN))
        self.create_subscription(TrajectoryChunk, rc.PLAN.topic, self._on_plan, qos_for(rc.PLAN))
        self.plans = 0
        self.get_logger().info(
            f"FD on {self.robot.name}: f_min={self._f_min} N, f_max={self.robot.tension.f_max_n} N, "
            f"pairs low={self.selector.low_pair} high={self.selector.high_pair} "
            f"(set up in {time.monotonic() - t0:.2f} s)")

    def _on_plan(self, msg: TrajectoryChunk) -> None:
        out = ForcePlanChunk()
        out.header = msg.header
        try:
            traj = trajectory_from_msg(msg, self.robot.num_cables)
        except MessageError as exc:
            self.get_logger().error(f"rejecting malformed plan {msg.plan_id}: {exc}")
            n, m = 1, self.robot.num_cables
            fill_force_plan_msg(out, msg.plan_id, np.zeros((n, m)), np.zeros(n, bool), np.zeros(n), np.zeros(n),
                                np.ones((n, 2), np.uint8), self._f_min, self.robot.tension.f_max_n,
                                reason=f"malformed trajectory: {exc}")
            self._pub.publish(out)
            return
        t0 = time.perf_counter()
        try:
            fd = plan_distribution(self.robot, traj.pose, traj.twist, traj.accel, ee=self._ee,
                                   payload_kg=self._payload, method=self._method, f_min=self._f_min)
        except ValueError as exc:
            n, m = traj.num_samples, self.robot.num_cables
            fill_force_plan_msg(out, traj.plan_id, np.zeros((n, m)), np.zeros(n, bool), np.zeros(n),
                                np.zeros(n), np.ones((n, 2), np.uint8), self._f_min, self.robot.tension.f_max_n,
                                reason=f"force distribution failed: {exc}")
            self._pub.publish(out)
            return
        pairs = self.selector.select(traj.pose, initial=self._last_pair)
        reason = "" if fd.all_feasible else fd.summary()
        tensions = np.where(np.isfinite(fd.tensions_n), fd.tensions_n, 0.0)
        fill_force_plan_msg(out, traj.plan_id, tensions, fd.feasible, fd.margin_min_n, fd.margin_max_n,
                            pairs, fd.f_min_n, fd.f_max_n, reason=reason, chunk_index=traj.chunk_index,
                            last_chunk=traj.last_chunk)
        if fd.all_feasible:
            self._last_pair = (int(pairs[-1, 0]), int(pairs[-1, 1]))
        self._pub.publish(out)
        self.plans += 1
        self.get_logger().info(f"plan {traj.plan_id}: {fd.summary()} ({(time.perf_counter() - t0) * 1e3:.1f} ms)")


def main(args: list[str] | None = None) -> int:
    return run_node(ForceDistributionNode, args)


if __name__ == "__main__":
    sys.exit(main())
