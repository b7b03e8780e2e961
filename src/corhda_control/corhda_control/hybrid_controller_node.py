"""hybrid_controller: the HC-e controller (or a baseline) between the plans and the drives.

`ros2 run corhda_control hybrid_controller --ros-args -p controller:=hc_e`

Executed once per DriveState (1 kHz, event-driven like a PLC cycle): converts the state,
runs ControllerCore.tick (pure library), publishes the DriveCommand for the same tick.
Plans: TrajectoryChunk + ForcePlanChunk by plan id, started only once the trajectory node
reports the plan ACCEPTED (so a rejected pick never moves the robot); executed back to back;
the last pose is held with the hold FD when idle. Start-up: homing from the first drive
state at the home pose, then the tensioning phase. Publishes ControllerStatus (decimated),
PlanStatus EXECUTING/DONE/ABORTED and /diagnostics; offers an enable service (SetBool).
Same node and topics for every controller kind: hc_e, hc_e_thesis, hc_e_no_friction, ikc, ikc_rigid, hc_f,
hc_tau.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from corhda_msgs.msg import (
    ControllerStatus,
    DriveCommand,
    DriveState,
    ForcePlanChunk,
    LoadCells,
    PlanStatus,
    TrajectoryChunk,
)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_srvs.srv import SetBool

from corhda_control.core import ControllerCore
from corhda_control.interfaces import DriveState as CoreDriveState
from corhda_control.params import (
    PARAMETER_SPECS,
    ControllerParamsError,
    controller_params,
    replace_params,
)
from corhda_control.plans import executable_plan, hold_reference, hold_tensions
from corhda_control.safety import ControllerStateError
from corhda_fd.pair_selection import PairSelector
from corhda_kinematics import ros_contract as rc
from corhda_kinematics.msg_conv import (
    MessageError,
    drive_state_from_msg,
    fill_drive_command_msg,
    force_plan_from_msg,
    to_seq,
    trajectory_from_msg,
)
from corhda_kinematics.robot import load_robot
from corhda_kinematics.ros_qos import qos_for, run_node

# ROS parameter value of `controller` -> ControllerParams.kind
KINDS = {"hc_e": "hce", "hc_e_thesis": "hce_thesis", "hc_e_no_friction": "hce_nofriction", "ikc": "ikc",
         "ikc_rigid": "ikc_rigid", "hc_f": "hcf", "hc_tau": "hctau"}
_MODE = {"PC": ControllerStatus.MODE_POSITION, "FC": ControllerStatus.MODE_FORCE}
_STATE = {"disabled": ControllerStatus.STATE_DISABLED, "tensioning": ControllerStatus.STATE_TENSIONING,
          "active": ControllerStatus.STATE_HOLD, "disabling": ControllerStatus.STATE_STOPPING,
          "fault": ControllerStatus.STATE_FAULT}
_EVENTS = {"started": PlanStatus.EXECUTING, "finished": PlanStatus.DONE, "rejected": PlanStatus.ABORTED,
           "aborted": PlanStatus.ABORTED, "stopped": PlanStatus.ABORTED}


class HybridControllerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__(kwargs.pop("node_name", "hybrid_controller"), **kwargs)
        d = self.declare_parameter
        d("robot", "corhda", ParameterDescriptor(description="robot description (name or YAML path)",
                                                 read_only=True))
        d("ee", "", ParameterDescriptor(description="end-effector (gains of Table 3.8 follow it)", read_only=True))
        d("controller", "hc_e", ParameterDescriptor(
            description="controller kind: " + ", ".join(KINDS), read_only=True))
        d("home_pose", [0.0] * 0, ParameterDescriptor(
            description="O' pose held at start-up (empty: the description's task.home_pose)", read_only=True))
        d("homing_tensions", "hold", ParameterDescriptor(
            description="tensions assumed at homing: 'hold' (plant pre-tensioned at the hold FD) or 'zero'",
            read_only=True))
        d("auto_enable", True, ParameterDescriptor(description="enable (start tensioning) after homing"))
        d("lockstep", True, ParameterDescriptor(
            description="the plant advances on our commands (no wall-clock watchdog ticks)"))
        d("status_every_ticks", 10, ParameterDescriptor(
            description="ControllerStatus decimation", integer_range=[IntegerRange(from_value=1, to_value=10000)]))
        gp = self.get_parameter
        self.robot = load_robot(gp("robot").value)
        self._ee = gp("ee").value or None
        kind_name = str(gp("controller").value)
        if kind_name not in KINDS:
            raise ValueError(f"controller must be one of {sorted(KINDS)}, got {kind_name!r}")
        self.kind_name = kind_name
        # lookahead_ticks 0 until the drive side queues stamped commands (issue R1): today's hw_sim
        # applies a command when it arrives
        base = controller_params(self.robot, KINDS[kind_name], ee=self._ee,
                                 status_fault_mask=int(DriveState.STATUS_FAULT), lookahead_ticks=0)
        for name, (desc, lo, hi) in PARAMETER_SPECS.items():
            val = getattr(base, name)
            desc_ = ParameterDescriptor(description=desc)
            if isinstance(val, bool):
                pass
            elif isinstance(val, int):
                desc_.integer_range = [IntegerRange(from_value=int(lo if lo is not None else -2**31),
                                                    to_value=int(hi if hi is not None else 2**31 - 1))]
            else:
                desc_.floating_point_range = [FloatingPointRange(from_value=float(lo if lo is not None else -1e300),
                                                                 to_value=float(hi if hi is not None else 1e300))]
            d(name, val, desc_)
        overrides = {n: gp(n).value for n in PARAMETER_SPECS if gp(n).value != getattr(base, n)}
        for n, v in overrides.items():
            self.get_logger().info(f"parameter override: {n} = {v} (description: {getattr(base, n)})")
        self.params = replace_params(base, **overrides) if overrides else base
        self.add_on_set_parameters_callback(self._on_set_parameters)

        home = list(gp("home_pose").value)
        self.home_pose = np.asarray(home, dtype=float) if home else np.asarray(self.robot.home_pose)
        if self.home_pose.shape != (6,):
            raise ValueError("home_pose must have 6 values")
        self.selector = PairSelector.from_robot(self.robot, use_index=False)
        self.core = ControllerCore(self.robot, self.params, hold_fd=self._hold_fd)
        hold = hold_reference(self.robot, self._ee, self.selector, self.home_pose)
        self._hold_tensions = hold.tensions_n
        self.core.set_hold(hold.pose, hold.lengths_m, hold.tensions_n, hold.fc_mask)
        self._homing_tensions = str(gp("homing_tensions").value)
        if self._homing_tensions not in ("hold", "zero"):
            raise ValueError("homing_tensions must be 'hold' or 'zero'")
        self._homed = False
        self._auto_enable = bool(gp("auto_enable").value)
        self._lockstep = bool(gp("lockstep").value)
        self._status_every = int(gp("status_every_ticks").value)

        self._trajectories: dict[int, TrajectoryChunk] = {}
        self._force_plans: dict[int, ForcePlanChunk] = {}
        self._accepted: set[int] = set()
        self._pick_requests: dict[int, PlanStatus] = {}
        self._load_cells: np.ndarray | None = None
        self._last_state_wall = time.monotonic()
        self._last_state_name = ""
        self.ticks = 0

        self._cmd_pub = self.create_publisher(DriveCommand, rc.DRIVE_COMMAND.name, qos_for(rc.DRIVE_COMMAND))
        self._status_pub = self.create_publisher(ControllerStatus, rc.CONTROLLER_STATUS.name,
                                                 qos_for(rc.CONTROLLER_STATUS))
        self._plan_status_pub = self.create_publisher(PlanStatus, rc.PLAN_STATUS.name, qos_for(rc.PLAN_STATUS))
        self._diag_pub = self.create_publisher(DiagnosticArray, rc.DIAGNOSTICS.name, qos_for(rc.DIAGNOSTICS))
        self.create_subscription(DriveState, rc.DRIVE_STATE.name, self._on_state, qos_for(rc.DRIVE_STATE))
        self.create_subscription(TrajectoryChunk, rc.PLAN.name, self._on_trajectory, qos_for(rc.PLAN))
        self.create_subscription(ForcePlanChunk, rc.FORCE_PLAN.name, self._on_force_plan, qos_for(rc.FORCE_PLAN))
        self.create_subscription(PlanStatus, rc.PLAN_STATUS.name, self._on_plan_status, qos_for(rc.PLAN_STATUS))
        if self.params.kind == "hcf":
            self.create_subscription(LoadCells, rc.LOAD_CELLS.name, self._on_load_cells, qos_for(rc.LOAD_CELLS))
        self.create_service(SetBool, rc.ENABLE_SERVICE, self._on_enable)
        self.create_timer(0.01, self._wall_watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"{kind_name} on {self.robot.name} ({self._ee or self.robot.default_ee}), hold at "
            f"{np.round(self.home_pose, 4).tolist()}, hold tensions {np.round(self._hold_tensions, 1).tolist()} N")

    # -- model helpers -------------------------------------------------------------------
    def _hold_fd(self, pose) -> np.ndarray:
        return hold_tensions(self.robot, self._ee, pose)

    # -- the 1 kHz cycle -----------------------------------------------------------------
    def _on_state(self, msg: DriveState) -> None:
        try:
            s = drive_state_from_msg(msg, self.robot.num_cables)
        except MessageError as exc:
            self.get_logger().error(f"malformed drive state (tick {msg.tick}) dropped: {exc}",
                                    throttle_duration_sec=1.0)
            return
        self._last_state_wall = time.monotonic()
        state = CoreDriveState.of(s, load_cells_n=self._load_cells)
        first = not self._homed
        if first:
            self._home(state)
        cmd = self.core.tick(state)
        if first and self._auto_enable:
            self._enable(True)   # after the first tick: the core has a fresh drive state
        if cmd is not None:
            out = fill_drive_command_msg(DriveCommand(), s.tick, cmd.enable, cmd.position_counts,
                                         cmd.velocity_ff_counts_per_s)
            out.header.stamp = msg.header.stamp
            self._cmd_pub.publish(out)
        self.ticks += 1
        self._after_tick(msg)

    def _home(self, state: CoreDriveState) -> None:
        tensions = self._hold_tensions if self._homing_tensions == "hold" else 0.0
        offs = self.core.home_from_state(state, tensions_n=tensions)
        self._homed = True
        self.get_logger().info(f"homed at tick {state.tick}: offsets {np.round(offs).astype(int).tolist()}")

    def _after_tick(self, state_msg: DriveState) -> None:
        for ev in self.core.pop_events():
            self._publish_plan_event(ev)
        st = self.core.status()
        if st.state != self._last_state_name:
            self.get_logger().info(f"state {self._last_state_name or '-'} -> {st.state}"
                                   + (f" ({'; '.join(st.faults)})" if st.faults else ""))
            self._last_state_name = st.state
            self._publish_status(st, state_msg)
        elif self.ticks % self._status_every == 0:
            self._publish_status(st, state_msg)
        if self.ticks % 1000 == 0:
            self._publish_diagnostics(st, state_msg)

    def _wall_watchdog(self) -> None:
        """Realtime mode: missing drive states tick the core with None (watchdog -> fault, hold)."""
        if self._lockstep or not self._homed:
            return
        missed = int((time.monotonic() - self._last_state_wall) / self.params.period_s)
        if missed > self.params.watchdog_ticks:
            for _ in range(min(missed, 2 * self.params.watchdog_ticks)):
                self.core.tick(None)
            self._last_state_wall = time.monotonic()
            for ev in self.core.pop_events():
                self._publish_plan_event(ev)

    # -- plans ---------------------------------------------------------------------------
    def _on_trajectory(self, msg: TrajectoryChunk) -> None:
        self._trajectories[int(msg.plan_id)] = msg
        self._try_submit(int(msg.plan_id))

    def _on_force_plan(self, msg: ForcePlanChunk) -> None:
        self._force_plans[int(msg.plan_id)] = msg
        self._try_submit(int(msg.plan_id))

    def _on_plan_status(self, msg: PlanStatus) -> None:
        if msg.status == PlanStatus.ACCEPTED and msg.plan_id:
            self._accepted.add(int(msg.plan_id))
            self._pick_requests[int(msg.plan_id)] = msg
            self._try_submit(int(msg.plan_id))
        elif msg.status == PlanStatus.REJECTED and msg.plan_id:
            self._trajectories.pop(int(msg.plan_id), None)
            self._force_plans.pop(int(msg.plan_id), None)

    def _try_submit(self, plan_id: int) -> None:
        if plan_id not in self._accepted or plan_id not in self._trajectories or plan_id not in self._force_plans:
            return
        tmsg = self._trajectories.pop(plan_id)
        fmsg = self._force_plans.pop(plan_id)
        self._accepted.discard(plan_id)
        m = self.robot.num_cables
        try:
            traj = trajectory_from_msg(tmsg, m)
            force = force_plan_from_msg(fmsg, m)
            if force.num_samples != traj.num_samples:
                raise MessageError(f"force plan has {force.num_samples} samples, trajectory {traj.num_samples}")
            tp, fp = executable_plan(str(plan_id), traj.pose, traj.lengths_m, traj.rates_mps, traj.accels_mps2,
                                     force.tensions_n, force.sample_feasible, force.fc_cables, force.reason)
        except (MessageError, ValueError) as exc:
            self._plan_status(plan_id, PlanStatus.ABORTED, f"malformed plan: {exc}")
            return
        ok_t = self.core.submit_trajectory(tp)
        ok_f = self.core.submit_force_plan(fp)
        for ev in self.core.pop_events():
            self._publish_plan_event(ev)
        if not (ok_t and ok_f):
            self.get_logger().warning(f"plan {plan_id} not queued")

    def _publish_plan_event(self, ev) -> None:
        status = _EVENTS.get(ev.status)
        if status is None:
            return
        self._plan_status(int(ev.plan_id), status, ev.reason)

    def _plan_status(self, plan_id: int, status: int, reason: str) -> None:
        st = PlanStatus()
        st.header.stamp = self.get_clock().now().to_msg()
        st.header.frame_id = rc.FIXED_FRAME
        st.plan_id = plan_id
        st.status = status
        st.reason = reason
        req = self._pick_requests.get(plan_id)
        if req is not None:
            st.pick_pose = req.pick_pose
            st.duration_s = req.duration_s
            if status in (PlanStatus.DONE, PlanStatus.ABORTED):
                self._pick_requests.pop(plan_id, None)
        self._plan_status_pub.publish(st)
        if status == PlanStatus.ABORTED:
            self.get_logger().warning(f"plan {plan_id} aborted: {reason}")

    # -- status --------------------------------------------------------------------------
    def _publish_status(self, st, state_msg: DriveState) -> None:
        m = self.robot.num_cables
        msg = ControllerStatus()
        msg.header.stamp = state_msg.header.stamp
        msg.tick = int(state_msg.tick)
        msg.controller = self.kind_name
        msg.state = _STATE.get(st.state, ControllerStatus.STATE_FAULT)
        if st.state == "active" and st.moving:
            msg.state = ControllerStatus.STATE_EXECUTING
        msg.active_plan_id = int(st.plan_id) if st.plan_id else 0
        msg.plan_sample = int(st.sample)
        msg.num_cables = m
        msg.mode = to_seq(np.array([_MODE.get(x, ControllerStatus.MODE_BLENDING) for x in st.mode]), np.uint8)
        msg.blend_h = to_seq(st.h, np.float64)
        msg.fe_set_counts = to_seq(st.fe_set_counts, np.float64)
        msg.fe_actual_counts = to_seq(np.rint(st.fe_act_counts), np.int32)
        msg.integral_gain = to_seq(np.where(np.asarray(st.h) > 0, st.k_i, 0.0) * np.ones(m), np.float64)
        msg.desired_tension_n = to_seq(st.tension_des_n, np.float64)
        msg.estimated_tension_n = to_seq(st.tension_est_n, np.float64)
        msg.delta_theta_counts = to_seq(st.delta_theta_counts, np.float64)
        msg.faults = list(st.faults)
        self._status_pub.publish(msg)

    def _publish_diagnostics(self, st, state_msg: DriveState) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = state_msg.header.stamp
        ds = DiagnosticStatus()
        ds.name = f"{self.get_name()}: {self.kind_name}"
        ds.hardware_id = self.robot.name
        ds.level = DiagnosticStatus.ERROR if st.state == "fault" else DiagnosticStatus.OK
        ds.message = st.state + (": " + "; ".join(st.faults) if st.faults else "")
        ds.values = [KeyValue(key="tick", value=str(state_msg.tick)),
                     KeyValue(key="plan_id", value=str(st.plan_id or 0)),
                     KeyValue(key="queued_plans", value=str(st.queued)),
                     KeyValue(key="watchdog_total_missed", value=str(st.watchdog_total_missed)),
                     KeyValue(key="k_i", value=f"{st.k_i:.1f}"),
                     KeyValue(key="min_estimated_tension_n", value=f"{np.min(st.tension_est_n):.1f}")]
        arr.status = [ds]
        self._diag_pub.publish(arr)

    # -- services and parameters ---------------------------------------------------------
    def _on_load_cells(self, msg: LoadCells) -> None:
        vals = np.asarray(msg.tension_n, dtype=float)
        if vals.size == self.robot.num_cables and np.all(np.isfinite(vals)):
            self._load_cells = vals

    def _enable(self, on: bool) -> tuple[bool, str]:
        try:
            if on:
                self.core.enable()
            else:
                self.core.disable()
        except ControllerStateError as exc:
            self.get_logger().error(f"{'enable' if on else 'disable'} refused: {exc}")
            return False, str(exc)
        return True, "tensioning" if on else "stopping"

    def _on_enable(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        if not self._homed:
            resp.success, resp.message = False, "no drive state yet (not homed)"
            return resp
        resp.success, resp.message = self._enable(bool(req.data))
        return resp

    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in PARAMETER_SPECS}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            new = replace_params(self.params, **changes)
            self.core.update_params(new)
        except (ControllerParamsError, ControllerStateError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.params = new
        return SetParametersResult(successful=True)


def main(args: list[str] | None = None) -> int:
    return run_node(HybridControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
