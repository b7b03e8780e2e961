"""trajectory_node: pick poses in, planned pick-and-place cycles out (one chunk per cycle).

Subscribes geometry_msgs/PoseStamped pick poses (vision), validates what geometry can tell
(frame id, finite values, inside the task boxes, reachable, positive lengths, no cable-cable
interference: the planner checks the whole path), plans the cycle from the end state of the
last ACCEPTED plan and publishes it. The verdict on force feasibility comes from the
force-distribution node (ForcePlanChunk with the same plan id); the plan status (accepted /
rejected with reason) is published once that verdict is in, or rejected after a bounded
timeout. One plan awaits its verdict at a time; further picks wait in a bounded queue and
are rejected with a clear reason when it is full: every request gets exactly one verdict (the pick
topic is reliable KEEP_ALL, so a flood is slowed down, not dropped). A rejected pose causes no
motion: the controller only executes plans whose status is ACCEPTED.

Where a plan starts: at the end of the last accepted plan while plans are outstanding; once the
controller is idle with nothing outstanding (ControllerStatus), at the controller's reference
pose. After an ABORTED plan (a controlled stop somewhere along the path) no pick is planned until
the controller is idle again, and then from where it stopped.

Nothing is planned before the controller reports that it holds (a plan published to a controller
that is not listening yet, still tensioning or faulted would be lost or start from a pose nobody
measured): picks wait in the queue meanwhile. An accepted plan the controller still does not know
(neither queued nor executing) `lost_plan_timeout_s` after its acceptance is reported ABORTED
("never reached the controller") and planning restarts from the controller's pose.
"""

from __future__ import annotations

import secrets
import sys
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
from corhda_msgs.msg import ControllerStatus, ForcePlanChunk, PlanStatus, TrajectoryChunk
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from corhda_kinematics.planner import (
    BENCHMARK_PLACE_P,
    PHASES,
    PlanningError,
    PlanState,
    cable_profiles,
    plan_pick_and_place,
)
from corhda_kinematics.quaternion import matrix_from_quaternion
from corhda_kinematics.robot import load_robot
from corhda_kinematics.rotation import rotation_to_euler
from corhda_ros import ros_contract as rc
from corhda_ros.msg_conv import MessageError, fill_trajectory_msg, force_plan_from_msg
from corhda_ros.ros_qos import optional_parameter, qos_for, run_node


@dataclass
class _Pending:
    plan_id: int
    request: PoseStamped
    end_state: PlanState
    duration_s: float
    sent_wall_s: float


def _fp(lo: float, hi: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=lo, to_value=hi)]


def pose_from_msg(msg: PoseStamped) -> np.ndarray:
    """PoseStamped -> [x, y, z, ex, ey, ez] (R = Rx Ry Rz). Raises ValueError on bad values."""
    p = msg.pose.position
    q = msg.pose.orientation
    vals = np.array([p.x, p.y, p.z, q.x, q.y, q.z, q.w], dtype=float)
    if not np.all(np.isfinite(vals)):
        raise ValueError("pose contains non-finite values")
    if abs(np.linalg.norm(vals[3:]) - 1.0) > 1e-3:
        raise ValueError(f"orientation quaternion is not unit (norm {np.linalg.norm(vals[3:]):.4f})")
    eps = rotation_to_euler(matrix_from_quaternion(vals[3:]))
    return np.concatenate([vals[:3], np.asarray(eps).reshape(3)])


class TrajectoryNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__(kwargs.pop("node_name", "trajectory_node"), **kwargs)
        d = self.declare_parameter
        d("robot", "corhda", ParameterDescriptor(description="robot description (name or YAML path)"))
        d("frame_prefix", rc.default_frame_prefix(self.get_namespace()), ParameterDescriptor(
            description="this robot's TF frame prefix (default from the namespace: '' in /corhda)"))
        fixed = rc.frame_name(rc.FIXED_FRAME, str(self.get_parameter("frame_prefix").value))   # ValueError: one line
        d("frame_id", fixed, ParameterDescriptor(description="required frame id of pick poses "
                                                 "(default: the prefixed corhda_frame)"))
        d("home_pose", Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
            description="O' pose [x y z ex ey ez] held at start (unset: the robot description's task.home_pose)"))
        d("place_pose", list(BENCHMARK_PLACE_P), ParameterDescriptor(
            description="P pose [x y z ex ey ez] of the place point on the conveyor"))
        d("cycle_time_s", 0.6, ParameterDescriptor(description="duration of one pick-and-place cycle",
                                                    floating_point_range=_fp(0.1, 60.0)))
        d("dwell_pick_s", 0.1, ParameterDescriptor(description="dwell at the pick pose",
                                                    floating_point_range=_fp(0.0, 10.0)))
        d("dwell_place_s", 0.1, ParameterDescriptor(description="dwell at the place pose",
                                                     floating_point_range=_fp(0.0, 10.0)))
        d("lift_height_m", 0.10, ParameterDescriptor(description="approach/lift height above pick and place",
                                                      floating_point_range=_fp(0.0, 0.5)))
        d("verdict_timeout_s", 5.0, ParameterDescriptor(
            description="wall-clock wait for the force-distribution verdict before rejecting",
            floating_point_range=_fp(0.1, 120.0)))
        d("max_queue", 5, ParameterDescriptor(description="pick requests waiting for planning",
                                              integer_range=[IntegerRange(from_value=1, to_value=1000)]))
        d("lost_plan_timeout_s", 6.0, ParameterDescriptor(
            description="an accepted plan the holding controller neither queues nor executes this long "
                        "(wall clock) after acceptance is reported ABORTED as lost (longer than the "
                        "controller's 5 s wait for plan authority)",
            floating_point_range=_fp(0.1, 60.0)))
        gp = self.get_parameter
        self.robot = load_robot(gp("robot").value)
        home = list(optional_parameter(self, "home_pose", []))
        if home and len(home) != 6:
            raise ValueError("home_pose must have 6 values or be empty")
        self._state = PlanState.at_rest(np.array(home, dtype=float) if home else self.robot.home_pose)
        self._place = np.asarray(gp("place_pose").value, dtype=float)
        self._frame_id = str(gp("frame_id").value)
        self._timeout_s = float(gp("verdict_timeout_s").value)
        self._queue: deque[PoseStamped] = deque()
        self._max_queue = int(gp("max_queue").value)
        self._pending: _Pending | None = None
        self.session = secrets.randbits(rc.PLAN_SESSION_BITS) | 1
        self._next_seq = 1
        self._outstanding: dict[int, float] = {}  # accepted, not yet DONE/ABORTED: wall time of acceptance
        self._outstanding_requests: dict[int, PoseStamped] = {}
        self._lost_timeout_s = float(gp("lost_plan_timeout_s").value)
        self.lost = 0
        self._rebase = False                      # an abort happened: re-plan from the controller's pose
        self._controller: ControllerStatus | None = None
        self.accepted = 0
        self.rejected = 0
        self.rebased = 0

        self._plan_pub = self.create_publisher(TrajectoryChunk, rc.PLAN.topic, qos_for(rc.PLAN))
        self._status_pub = self.create_publisher(PlanStatus, rc.PLAN_STATUS.topic, qos_for(rc.PLAN_STATUS))
        self.create_subscription(PoseStamped, rc.PICK_POSES.topic, self._on_pick, qos_for(rc.PICK_POSES))
        self.create_subscription(ForcePlanChunk, rc.FORCE_PLAN.topic, self._on_force_plan, qos_for(rc.FORCE_PLAN))
        self.create_subscription(PlanStatus, rc.PLAN_STATUS.topic, self._on_plan_status, qos_for(rc.PLAN_STATUS))
        self.create_subscription(ControllerStatus, rc.CONTROLLER_STATUS.topic, self._on_controller,
                                 qos_for(rc.CONTROLLER_STATUS))
        self.create_service(Trigger, rc.TRAJECTORY_SESSION_SERVICE, self._on_session)
        self.create_timer(0.02, self._service, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"planning {self.robot.name} cycles of {gp('cycle_time_s').value} s from "
                               f"{np.round(self._state.pose, 4).tolist()}")

    def _on_session(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        resp.success, resp.message = True, str(self.session)
        return resp

    def summary(self) -> str:
        return f"trajectory_node: accepted={self.accepted} rejected={self.rejected} lost={self.lost}"

    # -- requests ------------------------------------------------------------------------
    def _on_pick(self, msg: PoseStamped) -> None:
        if len(self._queue) >= self._max_queue:
            self._reject(msg, 0, f"queue full ({self._max_queue} picks waiting); pick dropped")
            return
        self._queue.append(msg)
        self._service()

    def _on_plan_status(self, msg: PlanStatus) -> None:
        if msg.status in (PlanStatus.DONE, PlanStatus.ABORTED):
            self._outstanding.pop(int(msg.plan_id), None)
            self._outstanding_requests.pop(int(msg.plan_id), None)
            if msg.status == PlanStatus.ABORTED:
                self._rebase = True

    def _on_controller(self, msg: ControllerStatus) -> None:
        self._controller = msg
        self._service()

    def _controller_holds(self) -> bool:
        """The controller is there and holds or executes (not absent, disabled, tensioning, faulted)."""
        c = self._controller
        return c is not None and c.state in (ControllerStatus.STATE_HOLD, ControllerStatus.STATE_EXECUTING)

    def _expire_lost(self) -> None:
        """Accepted plans the holding controller does not know after lost_plan_timeout_s: ABORTED."""
        c = self._controller
        if not self._outstanding or c is None or c.state != ControllerStatus.STATE_HOLD or c.queued_plans \
                or c.active_plan_id:
            return
        now = time.monotonic()
        for pid, t in list(self._outstanding.items()):
            if now - t > self._lost_timeout_s:
                req = self._outstanding_requests.pop(pid)
                del self._outstanding[pid]
                self.lost += 1
                self._rebase = True
                reason = (f"plan never reached the controller (holding with nothing queued "
                          f"{now - t:.1f} s after acceptance)")
                self.get_logger().error(f"plan {pid:#x} aborted: {reason}")
                self._status(req, pid, PlanStatus.ABORTED, reason, 0.0)

    def _controller_idle_pose(self) -> np.ndarray | None:
        """The controller's reference pose when it holds with nothing queued, else None."""
        c = self._controller
        if c is None or c.queued_plans or c.state in (ControllerStatus.STATE_EXECUTING,
                                                      ControllerStatus.STATE_STOPPING):
            return None
        pose = np.asarray(c.reference_pose, dtype=float)
        return pose if pose.shape == (6,) and np.all(np.isfinite(pose)) else None

    def _rebase_if_idle(self) -> bool:
        """Plan from the controller's pose when nothing is outstanding; False: wait (after an abort)."""
        if self._outstanding or self._pending is not None:
            return not self._rebase
        pose = self._controller_idle_pose()
        if pose is None:
            return not self._rebase
        if self._rebase or np.max(np.abs(pose - self._state.pose)) > 1e-6:
            if self._rebase or np.max(np.abs(pose[:3] - self._state.pose[:3])) > 1e-4:
                self.get_logger().info(f"planning from the controller's pose {np.round(pose, 4).tolist()}")
            self._state = PlanState.at_rest(pose)
            self.rebased += 1
        self._rebase = False
        return True

    def _service(self) -> None:
        if self._pending is not None:
            if time.monotonic() - self._pending.sent_wall_s > self._timeout_s:
                p, self._pending = self._pending, None
                self._reject(p.request, p.plan_id,
                             f"no force-distribution verdict within {self._timeout_s:.1f} s")
            else:
                return
        self._expire_lost()
        while self._pending is None and self._queue and self._controller_holds() and self._rebase_if_idle():
            self._plan(self._queue.popleft())

    def _plan(self, req: PoseStamped) -> None:
        if req.header.frame_id != self._frame_id:
            self._reject(req, 0, f"frame_id {req.header.frame_id!r}, expected {self._frame_id!r}")
            return
        try:
            pick = pose_from_msg(req)
        except ValueError as exc:
            self._reject(req, 0, f"invalid pose: {exc}")
            return
        gp = self.get_parameter
        try:
            plan = plan_pick_and_place(
                self.robot, pick, self._place, start=self._state,
                dwell_pick_s=gp("dwell_pick_s").value, dwell_place_s=gp("dwell_place_s").value,
                cycle_time_s=gp("cycle_time_s").value, lift_height_m=gp("lift_height_m").value)
        except PlanningError as exc:
            self._reject(req, 0, f"not plannable: {exc}")
            return
        prof = cable_profiles(plan, self.robot.geometry)
        if self._next_seq >= 1 << rc.PLAN_SEQ_BITS:
            self._reject(req, 0, "plan sequence exhausted for this session; restart the trajectory node")
            return
        plan_id = (self.session << rc.PLAN_SEQ_BITS) | self._next_seq
        self._next_seq += 1
        msg = TrajectoryChunk()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self._frame_id
        phase = np.array([PHASES.index(ph) + 1 if ph in PHASES else TrajectoryChunk.PHASE_OTHER
                          for ph in plan.phase], dtype=np.uint8) if plan.phase.dtype.kind in "OUS" \
            else plan.phase.astype(np.uint8)
        fill_trajectory_msg(msg, plan_id, plan.period_s, plan.pose, plan.twist, plan.accel,
                            prof.lengths_m, prof.rates_mps, prof.accels_mps2, phase)
        msg.pick_pose = req.pose
        self._pending = _Pending(plan_id, req, plan.end_state, float(plan.duration_s), time.monotonic())
        self._plan_pub.publish(msg)

    # -- verdicts ------------------------------------------------------------------------
    def _on_force_plan(self, msg: ForcePlanChunk) -> None:
        p = self._pending
        if p is None or msg.plan_id != p.plan_id:
            return
        try:
            fp = force_plan_from_msg(msg, self.robot.num_cables)
        except MessageError as exc:
            self.get_logger().error(f"malformed force plan for plan {msg.plan_id}: {exc}")
            return
        self._pending = None
        if fp.feasible:
            self._state = p.end_state
            self._outstanding[p.plan_id] = time.monotonic()
            self._outstanding_requests[p.plan_id] = p.request
            self.accepted += 1
            self._status(p.request, p.plan_id, PlanStatus.ACCEPTED, "", p.duration_s)
        else:
            self._reject(p.request, p.plan_id, f"force distribution infeasible: {fp.reason}")
        self._service()

    def _reject(self, req: PoseStamped, plan_id: int, reason: str) -> None:
        self.rejected += 1
        self.get_logger().warning(f"pick rejected: {reason}")
        self._status(req, plan_id, PlanStatus.REJECTED, reason, 0.0)

    def _status(self, req: PoseStamped, plan_id: int, status: int, reason: str, duration: float) -> None:
        st = PlanStatus()
        st.header.stamp = self.get_clock().now().to_msg()
        st.header.frame_id = self._frame_id
        st.plan_id = int(plan_id)
        st.status = status
        st.reason = reason
        st.pick_pose = req
        st.duration_s = float(duration)
        self._status_pub.publish(st)


def main(args: list[str] | None = None) -> int:
    return run_node(TrajectoryNode, args)


if __name__ == "__main__":
    sys.exit(main())
