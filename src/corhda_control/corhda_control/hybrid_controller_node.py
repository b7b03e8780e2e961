"""hybrid_controller: the HC-e controller (or a baseline) between the plans and the drives.

`ros2 run corhda_control hybrid_controller --ros-args -p controller:=hce`

Executed once per DriveState (1 kHz, event-driven like a PLC cycle): converts the state,
runs ControllerCore.tick (pure library) and publishes the DriveCommand for tick k + d
(`lookahead_ticks` d; docs/realtime.md): the drive side queues it and applies it when tick k + d
comes, so the DDS round trip has d ms instead of one period. Exactly one command per tick: the
first state of a drive run (its epoch) primes ticks k..k+d; a duplicated or older state is
ignored; a gap (states lost) is filled with watchdog ticks so no tick goes without a command.
A state of another epoch (the drive restarted) or a drive-side quick stop faults the
controller. Liveness: no new state for `state_timeout_s` (realtime) / `lockstep_liveness_s`
(lockstep) is a fault.
Plans: TrajectoryChunk + ForcePlanChunk by plan id, started only once the trajectory node
reports the plan ACCEPTED (so a rejected pick never moves the robot); executed back to back;
the last pose is held with the hold FD when idle. Start-up: homing from the first drive
state at the home pose, then the tensioning phase. Publishes ControllerStatus (every tick,
batched `status_batch_ticks` rows per message), PlanStatus EXECUTING/DONE/ABORTED and
/diagnostics; offers an enable service (SetBool).
Same node and topics for every controller kind (`controller`, corhda_control.params.KINDS): hce,
hce_thesis, hce_nofriction, ikc, ikc_rigid, hcf, hctau. `mode` (lockstep | realtime) says how the
drive side is paced, as hw_sim's `mode` does.
"""

from __future__ import annotations

import queue
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from builtin_interfaces.msg import Time
from corhda_msgs.msg import (
    ControllerStatus,
    DriveCommand,
    DrivePath,
    DriveState,
    ForcePlanChunk,
    LoadCells,
    PlanStatus,
    TrajectoryChunk,
)
from corhda_msgs.srv import ReReferenceCable
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import State as LifecycleState
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from std_srvs.srv import SetBool, Trigger

from corhda_control.core import ControllerCore
from corhda_control.drive_link import DriveLink, LinkCommand
from corhda_control.executor import prepare_plan
from corhda_control.homing import check_homing, reference_offsets
from corhda_control.interfaces import DriveState as CoreDriveState
from corhda_control.params import (
    FIFO_LOOKAHEAD_TICKS,
    KINDS,
    NORMAL_SCHEDULING_LOOKAHEAD_TICKS,
    PARAMETER_SPECS,
    ControllerParamsError,
    controller_params,
    load_controller_config,
    realtime_lookahead_ticks,
    replace_params,
)
from corhda_control.plan_authority import PlanAuthority
from corhda_control.plans import executable_plan, hold_reference, hold_tensions
from corhda_control.safety import ControllerStateError, State
from corhda_fd.force_pair_parameters import declare_force_pair_parameters
from corhda_fd.pair_selection import PairSelector
from corhda_kinematics.robot import load_robot
from corhda_ros import ros_contract as rc
from corhda_ros.drive_wire import DriveCommandWriter, DriveStateReader, stamp_of
from corhda_ros.lifecycle import ManagedNode
from corhda_ros.msg_conv import (
    STATUS_CABLE_FIELDS,
    STATUS_ROW_FIELDS,
    MessageError,
    TickBatch,
    fill_drive_path_msg,
    force_plan_from_msg,
    to_seq,
    trajectory_from_msg,
)
from corhda_ros.process import worker_process_pool
from corhda_ros.ros_qos import (
    background_thread,
    declare_process_parameters,
    drive_reader_qos,
    fifo_allowed,
    freeze_heap,
    optional_parameter,
    qos_for,
    run_node,
)

#: the plan-preparing worker's niceness under normal scheduling (prepare_niceness -1)
PREPARE_NICENESS_NORMAL = 10
#: what the plan-preparing worker process imports before its first plan
_PREPARE_MODULES = ("corhda_control.executor", "corhda_control.hce", "corhda_control.pretension",
                    "corhda_fd.force_distribution")

#: the `controller` values of old (the node took its own names until [U6]) -> the kind that replaced them
RENAMED_KINDS = {"hc_e": "hce", "hc_e_thesis": "hce_thesis", "hc_e_no_friction": "hce_nofriction",
                 "hc_f": "hcf", "hc_tau": "hctau"}
#: parameters the node no longer has -> what replaced them (a launch file still setting one is refused)
REMOVED_PARAMETERS = {"lockstep": "mode (lockstep | realtime)"}
_MODE = {"PC": ControllerStatus.MODE_POSITION, "FC": ControllerStatus.MODE_FORCE}
_STATE = {"disabled": ControllerStatus.STATE_DISABLED, "tensioning": ControllerStatus.STATE_TENSIONING,
          "active": ControllerStatus.STATE_HOLD, "disabling": ControllerStatus.STATE_STOPPING,
          "fault": ControllerStatus.STATE_FAULT}
_EVENTS = {"started": PlanStatus.EXECUTING, "finished": PlanStatus.DONE, "rejected": PlanStatus.ABORTED,
           "aborted": PlanStatus.ABORTED, "stopped": PlanStatus.ABORTED}



class HybridControllerNode(ManagedNode):
    def __init__(self, **kwargs) -> None:
        super().__init__(kwargs.pop("node_name", "hybrid_controller"), **kwargs)
        for old, new in REMOVED_PARAMETERS.items():
            if old in self._parameter_overrides:       # rclpy: launch arguments, parameter files, overrides
                raise ValueError(f"parameter '{old}' was removed: set {new} instead")
        d = self.declare_parameter
        declare_process_parameters(self)
        d("robot", "corhda", ParameterDescriptor(description="robot description (name or YAML path)",
                                                 read_only=True))
        d("ee", "", ParameterDescriptor(description="end-effector (gains of Table 3.8 follow it)", read_only=True))
        d("controller", "hce", ParameterDescriptor(
            description="controller kind: " + ", ".join(KINDS), read_only=True))
        d("home_pose", Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
            description="O' pose held at start-up (unset: the description's task.home_pose)", read_only=True))
        d("homing_tensions", "hold", ParameterDescriptor(
            description="tensions assumed at homing: 'hold' (plant pre-tensioned at the hold FD) or 'zero'",
            read_only=True))
        d("auto_enable", True, ParameterDescriptor(description="enable (start tensioning) after homing"))
        d("absolute_encoders", True, ParameterDescriptor(
            description="the drives report absolute positions referenced at commissioning: homing is checked "
                        "against that reference and refused when the EE is elsewhere", read_only=True))
        d("encoder_reference_pose", Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
            description="pose [x y z ex ey ez] of the encoder reference (unset: the description's task.home_pose)",
            read_only=True))
        d("encoder_reference_counts", Parameter.Type.INTEGER_ARRAY, ParameterDescriptor(
            description="encoder counts per cable at the reference pose with taut cables at 0 N (unset: 0)",
            read_only=True))
        d("homing_tolerance_m", 0.01, ParameterDescriptor(
            description="largest cable-length disagreement between homing and the encoder reference [m]",
            floating_point_range=[FloatingPointRange(from_value=1e-4, to_value=1.0)], read_only=True))
        d("mode", "lockstep", ParameterDescriptor(
            description="lockstep | realtime (lockstep: the plant advances on our commands, no wall-clock "
                        "watchdog ticks)", read_only=True))
        d("status_batch_ticks", 10, ParameterDescriptor(
            description="ControllerStatus rows (one per tick) per message; flushed early on state changes",
            integer_range=[IntegerRange(from_value=1, to_value=1000)], read_only=True))
        d("lookahead_ticks", -1, ParameterDescriptor(
            description=f"d: the command computed from the drive state of tick k is for tick k + d; -1: "
                        f"0 in lockstep (the plant waits); in realtime {FIFO_LOOKAHEAD_TICKS} under "
                        f"SCHED_FIFO, {NORMAL_SCHEDULING_LOOKAHEAD_TICKS} without (docs/realtime.md)",
            integer_range=[IntegerRange(from_value=-1, to_value=20)], read_only=True))
        d("prepare_niceness", -1, ParameterDescriptor(
            description="realtime: how much lower (nice) the plan-preparing worker process runs than this "
                        "one (0..19), so its bursts never take the CPU from the 1 kHz loops under normal "
                        "scheduling; -1: 10 under normal scheduling, 0 where the loops run SCHED_FIFO (no "
                        "normal process preempts them; niced, the worker lost to every other normal process "
                        "and plans were 'not prepared after 0.5 s' on a slow day)",
            integer_range=[IntegerRange(from_value=-1, to_value=19)], read_only=True))
        d("state_timeout_s", 0.05, ParameterDescriptor(
            description="realtime: newest drive state older than this -> fault (liveness); at most stop_time_s "
                        "(a longer silence could not be told from a drive side that stopped)",
            floating_point_range=[FloatingPointRange(from_value=0.002, to_value=1.0)], read_only=True))
        d("lockstep_liveness_s", 5.0, ParameterDescriptor(
            description="lockstep: no new drive state for this long after our commands -> fault (plant gone)",
            floating_point_range=[FloatingPointRange(from_value=0.1, to_value=600.0)]))
        d("controller_config", "", ParameterDescriptor(
            description="controller configuration: gains per end-effector, safety limits, tensioning (empty: "
                        "corhda_control/config/<robot name>.yaml); the parameters below default to it",
            read_only=True))
        gp = self.get_parameter
        kind_name = str(gp("controller").value)
        if kind_name in RENAMED_KINDS:
            raise ValueError(f"controller {kind_name!r} is now {RENAMED_KINDS[kind_name]!r}")
        if kind_name not in KINDS:
            raise ValueError(f"controller must be one of {', '.join(KINDS)}, got {kind_name!r}")
        self.kind_name = kind_name
        self.mode = str(gp("mode").value)
        if self.mode not in rc.DRIVE_MODES:
            raise ValueError(f"mode must be 'lockstep' or 'realtime', got {self.mode!r}")
        self.robot = load_robot(gp("robot").value)
        force_pairs = declare_force_pair_parameters(self, self.robot)
        config = load_controller_config(self.robot, gp("controller_config").value or None)
        self._ee = gp("ee").value or None
        # the core runs its reference lookahead_ticks ahead: the same d as the stamps of _send
        lookahead = int(gp("lookahead_ticks").value)
        if lookahead < 0 and self.mode == "lockstep":
            lookahead = 0
        elif lookahead < 0:
            prio = int(gp("sched_priority").value)
            lookahead = realtime_lookahead_ticks(prio > 0 and fifo_allowed(prio))
        base = controller_params(self.robot, kind_name, ee=self._ee, config=config,
                                 status_fault_mask=int(DriveState.STATUS_FAULT | DriveState.STATUS_QUICK_STOP),
                                 lookahead_ticks=lookahead)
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

        home = list(optional_parameter(self, "home_pose", []))
        self.home_pose = np.asarray(home, dtype=float) if home else np.asarray(self.robot.home_pose)
        if self.home_pose.shape != (6,):
            raise ValueError("home_pose must have 6 values")
        self.selector = PairSelector.from_robot(self.robot, use_index=False, force_pairs=force_pairs)
        self.core = ControllerCore(self.robot, self.params, hold_fd=self._hold_fd, ee=self._ee)
        hold = hold_reference(self.robot, self._ee, self.selector, self.home_pose)
        self._hold_tensions = hold.tensions_n
        self.core.set_hold(hold.pose, hold.lengths_m, hold.tensions_n, hold.fc_mask)
        self._homing_tensions = str(gp("homing_tensions").value)
        if self._homing_tensions not in ("hold", "zero"):
            raise ValueError("homing_tensions must be 'hold' or 'zero'")
        self._absolute = bool(gp("absolute_encoders").value)
        ref_pose = list(optional_parameter(self, "encoder_reference_pose", [])) or list(self.robot.home_pose)
        ref_counts = list(optional_parameter(self, "encoder_reference_counts", [])) or [0]
        if len(ref_pose) != 6 or len(ref_counts) not in (1, self.robot.num_cables):
            raise ValueError(f"encoder_reference_pose needs 6 values and encoder_reference_counts 1 or "
                             f"{self.robot.num_cables}")
        self._reference_offsets = reference_offsets(self.robot, self.params, ref_pose, ref_counts)
        self._homing_tol = float(gp("homing_tolerance_m").value)
        self._auto_enable = bool(gp("auto_enable").value)
        self._lockstep = self.mode == "lockstep"
        # realtime: a plan is prepared beside the loop (worker thread, tens of ms) and starts once it
        # is, never inside a tick; lockstep may compute it inline (the plant waits, the timing stays
        # independent of the machine's load)
        self.core.executor.external_prepare = not self._lockstep
        self.lookahead = lookahead
        self._state_timeout_s = float(gp("state_timeout_s").value)
        if self._state_timeout_s > self.params.stop_time_s:
            raise ValueError(f"state_timeout_s {self._state_timeout_s:g} s: at most stop_time_s "
                             f"({self.params.stop_time_s:g} s), the liveness limit may not outlast the stop")
        self._liveness_s = float(gp("lockstep_liveness_s").value)
        # states missing in a row before the controller faults: in lockstep watchdog_ticks (the
        # plant waits for us, a missing state is a lost one); in realtime the drive side is fed
        # ahead (lookahead + its own extrapolation) and says so in its status bits, so a run of
        # missing states faults only once it spans state_timeout_s (the age judge)
        self._gap_limit = 2 * self.params.watchdog_ticks
        if not self._lockstep:
            span = int(round(self._state_timeout_s / self.params.period_s))
            self.core.set_watchdog_floor(span)
            self._gap_limit = max(self._gap_limit, span)
        m = self.robot.num_cables
        self._status_rows = TickBatch(int(gp("status_batch_ticks").value),
                                      {**{f: ((), dt) for f, dt in STATUS_ROW_FIELDS.items()},
                                       **{f: ((m,), dt) for f, dt in STATUS_CABLE_FIELDS.items()}})
        self._status_stamp = None
        self._status_msg = ControllerStatus()
        self._state_wire = DriveStateReader(m)        # the 1 kHz pair as bytes (corhda_ros.drive_wire)
        self._command_wire = DriveCommandWriter(m)
        self._path_msg = DrivePath()
        # sequencing, liveness and recovery of the command stream: the pure drive link the harness runs too
        self.link = DriveLink(self.core, lookahead, lockstep=self._lockstep, gap_limit=self._gap_limit,
                              home=self._home, auto_enable=self._auto_enable, fault=self._fault_now,
                              log=self._log, before_answer=self._install_prepared)
        self.link.active = False

        self.authority = PlanAuthority()           # which plans may move the robot
        self._session_future = None
        self._pick_requests: dict[int, PlanStatus] = {}
        self._load_cells: np.ndarray | None = None
        self._last_state_name = ""
        self._last_faults: tuple[str, ...] = ()
        self.ticks = 0

        self._active = False
        self._entities: list = []
        self.configure_error = ""
        if self._lockstep:
            self._prep_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="plan_prepare",
                                                 initializer=background_thread)
            self._prep_pool.submit(int).result()     # the worker exists (and is background) before any plan
        else:
            # realtime: plans are prepared in a worker process (niced). A worker thread shares the
            # GIL: preempted while holding it (normal scheduling, a busy machine), it stalls the loop
            # for the time slices of whatever runs instead (measured 10-20 ms, the drives starved)
            nice = int(gp("prepare_niceness").value)
            if nice < 0:
                prio = int(gp("sched_priority").value)
                nice = 0 if prio > 0 and fifo_allowed(prio) else PREPARE_NICENESS_NORMAL
            self._prep_pool = worker_process_pool(nice, _PREPARE_MODULES)
            # the first FD in a fresh process builds its caches (~0.5 s): not in the first plan's preparation
            # (a drive path's rest FD), which has force_plan_timeout_s
            self._prep_pool.submit(hold_tensions, self.robot, self._ee, self.home_pose).result()
        self._prepared: queue.SimpleQueue = queue.SimpleQueue()
        sys.setswitchinterval(0.0005)       # the worker's Python never holds the GIL from the loop long
        self.get_logger().info(
            f"{kind_name} on {self.robot.name} ({self._ee or self.robot.default_ee}), hold at "
            f"{np.round(self.home_pose, 4).tolist()}, hold tensions {np.round(self._hold_tensions, 1).tolist()} N")

    # -- lifecycle (docs/safety.md) ------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Topics, services and timers; nothing is commanded until active."""
        keep = self._entities.append
        self._cmd_pub = self.create_publisher(DriveCommand, rc.DRIVE_COMMAND.topic,
                                              qos_for(rc.DRIVE_COMMAND, writer=True))
        self._path_pub = self.create_publisher(DrivePath, rc.DRIVE_PATH.topic, qos_for(rc.DRIVE_PATH))
        self._status_pub = self.create_publisher(ControllerStatus, rc.CONTROLLER_STATUS.topic,
                                                 qos_for(rc.CONTROLLER_STATUS, writer=True))
        self._plan_status_pub = self.create_publisher(PlanStatus, rc.PLAN_STATUS.topic, qos_for(rc.PLAN_STATUS))
        self._diag_pub = self.create_publisher(DiagnosticArray, rc.DIAGNOSTICS.topic, qos_for(rc.DIAGNOSTICS))
        for e in (self._cmd_pub, self._path_pub, self._status_pub, self._plan_status_pub, self._diag_pub):
            keep(e)
        state_qos = drive_reader_qos(rc.DRIVE_STATE, self._lockstep)
        if not self._lockstep:
            # realtime: only the newest state is worth answering. After a hiccup the controller must
            # not work through a backlog at the rate it arrives (every command late, for good): it
            # answers the newest state and fills the ticks in between cheaply (the gap fill)
            state_qos.depth = 1
        keep(self.create_subscription(DriveState, rc.DRIVE_STATE.topic, self._on_state, state_qos, raw=True))
        keep(self.create_subscription(TrajectoryChunk, rc.PLAN.topic, self._on_trajectory, qos_for(rc.PLAN)))
        keep(self.create_subscription(ForcePlanChunk, rc.FORCE_PLAN.topic, self._on_force_plan,
                                      qos_for(rc.FORCE_PLAN)))
        keep(self.create_subscription(PlanStatus, rc.PLAN_STATUS.topic, self._on_plan_status,
                                      qos_for(rc.PLAN_STATUS)))
        if self.params.kind == "hcf":
            keep(self.create_subscription(LoadCells, rc.LOAD_CELLS.topic, self._on_load_cells,
                                          qos_for(rc.LOAD_CELLS)))
        keep(self.create_service(SetBool, rc.ENABLE_SERVICE, self._on_enable))
        keep(self.create_service(ReReferenceCable, rc.REREFERENCE_SERVICE, self._on_rereference))
        self._session_cli = self.create_client(Trigger, rc.TRAJECTORY_SESSION_SERVICE)
        keep(self._session_cli)
        keep(self.create_timer(0.01, self._wall_watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME)))
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drive states are taken from now on: homing from the first one, then enable (auto_enable)."""
        self._active = self.link.active = True
        # states were not taken while inactive: the stream starts afresh with the next one, and
        # enable follows with the one after it (as at start-up), from the measured state
        self.link.resync()
        self.get_logger().info("active: homing from the next drive state" if not self.link.homed
                               else "active: re-syncing with the next drive state")
        freeze_heap()              # no full garbage collection of what configure built, mid-cycle
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Controlled stop along the path, FC cables to position control, then drives disabled; the
        states keep being answered until the controller is DISABLED, then no command goes out."""
        self._active = self.link.active = False
        self.core.disable()
        for ev in self.core.pop_events():
            self._publish_plan_event(ev)
        self.get_logger().warning("inactive: controlled stop, then the drives are disabled")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.destroy_entities(self._entities)
        self.link.forget()                                             # the next run re-homes
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = self.link.active = False
        return TransitionCallbackReturn.SUCCESS

    # -- model helpers -------------------------------------------------------------------
    def _hold_fd(self, pose) -> np.ndarray:
        return hold_tensions(self.robot, self._ee, pose)

    # -- the 1 kHz cycle -----------------------------------------------------------------
    def _on_state(self, data: bytes) -> None:
        """One serialized DriveState (the subscription is raw: corhda_ros.drive_wire parses it: the cable
        count, the sequences and finiteness checked, without a message object)."""
        if not self._active and (not self.link.homed or self.core.state is State.DISABLED):
            return          # inactive and stopped: no command goes out (drive enable tied to activation)
        try:
            s, fields = self._state_wire.state(data, load_cells_n=self._load_cells)
        except MessageError as exc:
            self.get_logger().error(f"malformed drive state (tick {self._state_wire.tick_of(data)}) dropped: {exc}",
                                    throttle_duration_sec=1.0)
            return
        answered = self.link.on_state(s, fields["epoch"], time.monotonic())
        stamp = stamp_of(data)
        self._publish_outbox(stamp)
        if answered:
            self.ticks += 1
            self._after_tick(s.tick, stamp)

    def _publish_outbox(self, stamp: tuple[int, int]) -> None:
        """What the drive link sends, in order: each drive path before the first command on it; the
        commands stamped with the state they answer (``stamp``: sec, nanosec)."""
        epoch = self.link.epoch or 0
        wire = self._command_wire
        for item in self.link.pop_outbox():
            if isinstance(item, LinkCommand):
                c = item.command
                wire.fill(c.tick, bool(np.all(c.enable)), c.position_counts, c.velocity_ff_counts_per_s, epoch=epoch,
                          source_tick=item.source_tick, path_id=c.path_id, path_sample=c.path_sample,
                          path_rate=c.path_rate, next_path_id=c.next_path_id)
                wire.set_stamp(*stamp)
                self._cmd_pub.publish(wire.payload())
            else:
                self._path_pub.publish(fill_drive_path_msg(self._path_msg, item, epoch=epoch))

    def _log(self, level: str, text: str) -> None:
        log = self.get_logger()          # one call site per severity (rclpy refuses to mix them)
        if level == "error":
            log.error(text)
        elif level == "warning":
            log.warning(text)
        else:
            log.info(text)

    def _home(self, state: CoreDriveState) -> str:
        """Homing from the measured state: offsets at the assumed home pose, checked against the
        absolute encoder reference (homing.py); returns why every enable is refused ("" if not)."""
        tensions = self._hold_tensions if self._homing_tensions == "hold" else 0.0
        offs = self.core.home_from_state(state, tensions_n=tensions)
        check = check_homing(self.robot, offs, self._reference_offsets, self._homing_tol)
        worst = float(np.max(np.abs(check.deviation_m)))
        if self._absolute and not check.ok:
            self.get_logger().error(f"homing at tick {state.tick} refused: {check.reason()}")
            return check.reason()
        self.get_logger().info(f"homed at tick {state.tick} of drive epoch {self.link.epoch:#x} "
                               f"({worst * 1e3:.2f} mm from the encoder reference): offsets "
                               f"{np.round(offs).astype(int).tolist()}")
        return ""

    def _after_tick(self, tick: int, stamp: tuple[int, int]) -> None:
        for ev in self.core.pop_events():
            self._publish_plan_event(ev)
        st = self.core.status()
        changed = st.state != self._last_state_name or st.faults != self._last_faults
        if changed and self._status_rows.n:
            self._flush_status()
        self._add_status_row(st, int(tick) + self.lookahead, stamp)
        if changed:
            self.get_logger().info(f"state {self._last_state_name or '-'} -> {st.state}"
                                   + (f" ({'; '.join(st.faults)})" if st.faults else ""))
            self._last_state_name = st.state
            self._last_faults = st.faults
            self._flush_status()
        if changed or self.ticks % 1000 == 0:
            # on every state change too, so a bag ends with the link's final counters (the report
            # tells the ticks the controller filled, which have no status row, from recorder losses)
            self._publish_diagnostics(st, stamp)

    def _wall_watchdog(self) -> None:
        """Liveness: the newest drive state is too old (realtime), or the plant went silent (lockstep)."""
        if self.authority.waiting:
            self._expire_unauthorised()
        elif self.authority.session is None:
            # ask before the first plan, so its ACCEPTED needs no round trip (in realtime the first
            # plan's wait for the session was ~1 s: picks queued up behind it)
            self._ask_session()
        limit = self._liveness_s if self._lockstep else self._state_timeout_s
        reason = self.link.check_liveness(time.monotonic(), limit)
        if reason:
            self.get_logger().error(reason)

    def _fault_now(self, reason: str) -> None:
        """A fault found between drive states (no tick to report it with): fault the core (its
        controlled stop follows with the next states), publish the events, an event-only status
        (no rows) and the diagnostics at once."""
        self.core._fault(reason)          # recorded also when already faulted or disabled
        for ev in self.core.pop_events():
            self._publish_plan_event(ev)
        st = self.core.status()
        self._flush_status()
        msg = self._status_msg
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.controller = self.kind_name
        msg.first_tick = int(self.link.last_tick or 0) + self.lookahead + 1
        msg.num_ticks = 0
        msg.lookahead_ticks = self.lookahead
        msg.num_cables = self.robot.num_cables
        msg.state = _STATE.get(st.state, ControllerStatus.STATE_FAULT)
        msg.active_plan_id = int(st.plan_id) if st.plan_id else 0
        msg.faults = list(st.faults)
        msg.queued_plans = int(st.queued)
        ref = self.core.ref or self.core.executor.hold
        msg.reference_pose = np.asarray(ref.pose if ref is not None else self.home_pose, dtype=np.float64)
        for f, dt in {**STATUS_ROW_FIELDS, **STATUS_CABLE_FIELDS}.items():
            setattr(msg, f, to_seq(np.zeros(0), dt))
        self._status_pub.publish(msg)
        self._publish_diagnostics(st, None)

    # -- plans ---------------------------------------------------------------------------
    def _on_trajectory(self, msg: TrajectoryChunk) -> None:
        self.authority.add_half("trajectory", int(msg.plan_id), msg)
        self._try_submit(int(msg.plan_id))

    def _on_force_plan(self, msg: ForcePlanChunk) -> None:
        self.authority.add_half("force plan", int(msg.plan_id), msg)
        self._try_submit(int(msg.plan_id))

    def _on_plan_status(self, msg: PlanStatus) -> None:
        if msg.status == PlanStatus.ACCEPTED and msg.plan_id:
            pid = int(msg.plan_id)
            verdict = self.authority.accept(pid, time.monotonic())
            if verdict == "refused":
                self._log_refused(pid, rc.plan_session(pid))
                return
            self._pick_requests[pid] = msg
            if verdict == "ok":
                self._try_submit(pid)
            else:
                self._ask_session()
        elif msg.status == PlanStatus.REJECTED and msg.plan_id:
            self.authority.reject(int(msg.plan_id))

    # -- plan authority (corhda_control.plan_authority): this graph's trajectory node session --------
    def _ask_session(self) -> None:
        """Ask the trajectory node for its session (answered later in _on_session_reply)."""
        if self._session_future is not None or not self._session_cli.service_is_ready():
            return
        self._session_future = self._session_cli.call_async(Trigger.Request())
        self._session_future.add_done_callback(self._on_session_reply)

    def _on_session_reply(self, future) -> None:
        self._session_future = None
        try:
            resp = future.result()
            session = int(resp.message) if resp is not None and resp.success else None
        except (ValueError, TypeError, Exception):  # noqa: BLE001 - a broken reply authorises nothing
            session = None
        if session is None:
            return
        changed, refused = self.authority.on_session(session)
        if changed:
            self.get_logger().info(f"plans authorised from trajectory session {session:#x}")
        for pid, s in refused:
            self._log_refused(pid, s)
        for pid in self.authority.ready():
            self._try_submit(pid)

    def _log_refused(self, plan_id: int, session: int) -> None:
        self._pick_requests.pop(plan_id, None)
        self.get_logger().error(
            f"plan {plan_id:#x} refused: session {session:#x} is not this graph's trajectory node "
            f"(session {self.authority.session or 0:#x}); a replayed or foreign plan never moves the robot",
            throttle_duration_sec=1.0)

    def _expire_unauthorised(self) -> None:
        """Accepted plans whose session could not be confirmed in time are refused; an accepted plan
        still incomplete here after a second is reported (which half never arrived)."""
        out = self.authority.expire(time.monotonic())
        for pid, age, missing in out.incomplete:
            self.get_logger().warning(f"plan {pid:#x} accepted {age:.1f} s ago: its "
                                      f"{' and '.join(missing)} never arrived here")
        for pid, s in out.refused:
            self._log_refused(pid, s)
        if out.ask_session:
            self._ask_session()

    def _try_submit(self, plan_id: int) -> None:
        halves = self.authority.take(plan_id)
        if halves is None:
            return
        tmsg, fmsg = halves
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
            return
        # the plan's pretension and model terms take ~6-15 ms: computed beside the 1 kHz loop (a
        # worker thread in lockstep, a worker process in realtime), installed between ticks when ready
        executor = self.core.executor
        try:
            future = self._prep_pool.submit(prepare_plan, executor.ff, executor.period, tp, fp, executor.ee,
                                            executor.lead_for(tp.plan_id))
        except RuntimeError as exc:          # e.g. the worker process was killed: the plan is refused
            executor.prepare_failed(tp.plan_id, f"{type(exc).__name__}: {exc}")
            for ev in self.core.pop_events():
                self._publish_plan_event(ev)
            return
        future.add_done_callback(lambda f, pid=tp.plan_id, ex=executor: self._prepared.put((ex, pid, f)))

    def _install_prepared(self) -> None:
        """Hand the plans prepared beside the loop to the executor that queued them (between ticks)."""
        while not self._prepared.empty():
            executor, pid, future = self._prepared.get_nowait()
            if executor is not self.core.executor or pid not in executor.queue:
                continue
            exc = future.exception()
            if exc is None:
                executor.prepared[pid] = future.result()
            else:
                executor.prepare_failed(pid, f"{type(exc).__name__}: {exc}")
                for ev in self.core.pop_events():
                    self._publish_plan_event(ev)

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
        elif status == PlanStatus.EXECUTING:
            self.get_logger().info(f"plan {plan_id} executing")

    # -- status --------------------------------------------------------------------------
    def _add_status_row(self, st, command_tick: int, stamp: tuple[int, int]) -> None:
        """One ControllerStatus row per tick; a full batch is published."""
        rows = self._status_rows
        if not rows.follows(command_tick):
            self._flush_status()
        if rows.n == 0:
            self._status_stamp = Time(sec=stamp[0], nanosec=stamp[1])
        state = _STATE.get(st.state, ControllerStatus.STATE_FAULT)
        if st.state == "active" and st.moving:
            state = ControllerStatus.STATE_EXECUTING
        h = np.asarray(st.h)
        full = rows.append(
            command_tick, row_state=state, plan_id=int(st.plan_id) if st.plan_id else 0, plan_sample=int(st.sample),
            integral_gain=st.k_i if np.any(h > 0) else 0.0,
            mode=[_MODE.get(x, ControllerStatus.MODE_BLENDING) for x in st.mode], blend_h=h,
            fe_set_counts=st.fe_set_counts, fe_actual_counts=np.rint(st.fe_act_counts),
            desired_tension_n=st.tension_des_n, estimated_tension_n=st.tension_est_n,
            delta_theta_counts=st.delta_theta_counts)
        self._status_faults = st.faults
        self._status_queued = st.queued
        ref = self.core.ref or self.core.executor.hold
        self._status_pose = ref.pose if ref is not None else self.home_pose
        if full:
            self._flush_status()

    def _flush_status(self) -> None:
        rows = self._status_rows
        if rows.n == 0:
            return
        msg = self._status_msg
        msg.header.stamp = self._status_stamp
        msg.controller = self.kind_name
        msg.first_tick = int(rows.first_tick)
        msg.num_ticks = int(rows.n)
        msg.lookahead_ticks = self.lookahead
        msg.num_cables = self.robot.num_cables
        msg.state = int(rows["row_state"][-1])
        msg.active_plan_id = int(rows["plan_id"][-1])
        msg.faults = list(getattr(self, "_status_faults", ()))
        msg.queued_plans = int(self._status_queued)
        msg.reference_pose = np.asarray(self._status_pose, dtype=np.float64)
        for f, dt in {**STATUS_ROW_FIELDS, **STATUS_CABLE_FIELDS}.items():
            setattr(msg, f, to_seq(rows[f], dt))
        self._status_pub.publish(msg)
        rows.clear()

    def _publish_diagnostics(self, st, stamp: tuple[int, int] | None) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = Time(sec=stamp[0], nanosec=stamp[1]) if stamp is not None \
            else self.get_clock().now().to_msg()
        ds = DiagnosticStatus()
        ds.name = f"{self.get_name()}: {self.kind_name}"
        ds.hardware_id = self.robot.name
        refused = self.link.homing_refused
        ds.level = DiagnosticStatus.ERROR if st.state == "fault" or refused else DiagnosticStatus.OK
        ds.message = st.state + (": " + "; ".join(st.faults) if st.faults else "") + \
            (f"; homing refused: {refused}" if refused else "")
        ds.values = [KeyValue(key="tick", value=str(self.link.last_tick)),
                     KeyValue(key="drive_epoch", value=f"{self.link.epoch or 0:#x}"),
                     KeyValue(key="lookahead_ticks", value=str(self.lookahead)),
                     *[KeyValue(key=k, value=str(v)) for k, v in self.link.counters().items()],
                     KeyValue(key="refused_plans", value=str(self.authority.refused)),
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

    def _on_enable(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        resp.success, resp.message = self.link.enable(bool(req.data))
        return resp

    def _on_rereference(self, req: ReReferenceCable.Request, resp: ReReferenceCable.Response
                        ) -> ReReferenceCable.Response:
        try:
            resp.success, resp.message = True, self.core.request_rereference(int(req.cable))
            self.get_logger().warning(resp.message)
        except ControllerStateError as exc:
            resp.success, resp.message = False, str(exc)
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


    def destroy_node(self) -> None:
        self._prep_pool.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()

    def finish(self, executor, timeout_s: float | None = None) -> None:
        """On the way out (SIGINT/SIGTERM/SIGHUP): a controlled stop, answered state by state, until
        the drives are disabled (or the drive side is gone: then its own stop takes over, and there is
        nothing to wait for: the launcher deactivates the drive side right after this node, and the full
        wait cost every graph's stop ~2 s)."""
        if not self.link.homed or self.core.state is State.DISABLED or self.link.drive_silent:
            return
        self._active = self.link.active = False
        self.core.disable()
        deadline = time.monotonic() + (timeout_s if timeout_s is not None else self.params.stop_time_s + 2.0)
        while self.core.state is not State.DISABLED and not self.link.drive_silent and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        self.get_logger().info(f"stopped: controller {self.core.state.value} at tick {self.link.last_tick}")

    def summary(self) -> str:
        c = self.link.counters()
        return (f"hybrid_controller: ticks={self.ticks} epoch={self.link.epoch or 0:#x} "
                f"state={self.core.state.value} duplicate_states={c['duplicate_states']} "
                f"foreign_states={c['foreign_states']} filled_ticks={c['filled_ticks']} "
                f"refused_plans={self.authority.refused}")


def main(args: list[str] | None = None) -> int:
    return run_node(HybridControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
