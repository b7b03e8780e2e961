"""hw_sim: the plant behind the same topics a real servo bridge serves.

Per 1 ms tick it publishes DriveState (the only 1 kHz flow up) and applies, from its set-point
queue (corhda_drive.setpoint_queue), the DriveCommand stamped for that tick (the only 1 kHz
flow down); commands arrive `lookahead` ticks early. Everything else is batched: LoadCells and
GroundTruth carry `truth_batch_ticks` ticks per message (every 1 ms sample is kept), /clock is
published every `clock_every_ticks` ticks, /diagnostics once per second. Modes:

- lockstep: the plant advances through every tick whose command is queued (deterministic, as
  fast as the graph allows; with lookahead d the plant runs up to d ticks ahead of the
  controller, so the round trip overlaps the physics). Whenever the command for the present tick
  has not come for `lockstep_resend_s` (subscribers not matched yet at start-up, or a message
  lost), the present state is published again; the controller answers a repeated state by
  re-sending its commands, so no lost message stalls the loop.
- realtime: paced by the wall clock in one thread (executor spun between ticks, no second
  thread fighting for the GIL), exactly as a bridge is paced by its fieldbus: a command that is
  not there when its tick is due is not waited for; the queue extrapolates, holds, quick-stops.

Each run has an epoch (random, new at every start) in DriveState; commands of another epoch are
refused. Fault injection through the inject_fault service (corhda_msgs/InjectFault).
"""

from __future__ import annotations

import secrets
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from corhda_msgs.msg import DriveCommand, DrivePath, DriveRecord, DriveState, GroundTruth, LoadCells
from corhda_msgs.srv import InjectFault
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import State as LifecycleState
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg

from corhda_drive import drive_io
from corhda_drive.setpoint_queue import (
    COMMAND_SOURCE,
    DEFAULT_EXTRAPOLATE_TICKS,
    DEFAULT_HOLD_TICKS,
    QUEUED,
    SetpointQueue,
    drive_limits,
)
from corhda_hw_sim.openloop import static_tensions
from corhda_hw_sim.plant import Plant, PlantError
from corhda_ros import ros_contract as rc
from corhda_ros.drive_wire import DriveCommandReader, DriveStateWriter
from corhda_ros.lifecycle import ManagedNode
from corhda_ros.msg_conv import (
    MessageError,
    TickBatch,
    drive_path_from_msg,
    drive_record_row,
    drive_record_rows,
    fill_drive_record_msg,
    fill_ground_truth_msg,
    fill_load_cells_msg,
)
from corhda_ros.ros_qos import (
    declare_process_parameters,
    drive_reader_qos,
    freeze_heap,
    optional_parameter,
    qos_for,
    run_node,
)
from corhda_ros.sample_window import SampleWindow

_RING = 4096      # ticks of publish times kept for the round-trip measurement
_HIST_US = 2      # per-tick cost histograms of the run: 2 us bins ...
_HIST_BINS = 5000  # ... up to 10 ms (the last bin holds everything beyond)


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _hist_quantiles(hist: np.ndarray, qs: tuple[float, ...]) -> list[float]:
    """Quantiles [us] of a _HIST_US-bin histogram (the upper edge of the bin reaching each one)."""
    n = int(hist.sum())
    if n == 0:
        return [float("nan")] * len(qs)
    cum = np.cumsum(hist)
    return [float((int(np.searchsorted(cum, q * n)) + 1) * _HIST_US) for q in qs]


class CycleMonitor:
    """The drive loop's own timing. Per cycle: its lateness against the schedule (a cycle starting
    more than one period after it was due is late: the plant did not keep up; realtime only) and
    its cost, the loop thread's CPU from one cycle start to the next (the cycle's own work and the
    callbacks spun before the next one) and the wall time from its start until its state is
    simulated. Windows (taken by the 1 Hz diagnostics) and run totals (the summary). A re-anchored
    schedule (far behind: the sim clock slips against the wall clock) is counted with its slip."""

    def __init__(self, period_s: float, window: int = 2048) -> None:
        self.period_s = float(period_s)
        self.cycles = 0
        self.late_cycles = 0              # run total: started > one period behind schedule
        self.max_lateness_s = 0.0
        self.reanchors = 0
        self.slip_s = 0.0                 # total time the schedule was moved back (sim clock slipped)
        self.cpu_ns_total = 0             # loop-thread CPU of the measured cycles
        self.cpu_cycles = 0
        self._size = int(window)
        self._cpu = np.zeros(self._size)      # this window's per-cycle CPU [us]
        self._busy = np.zeros(self._size)     # ... and busy wall time [us]
        self._n = 0
        self._nb = 0
        self._late_w = 0
        self._max_late_w = 0.0
        self._cpu_hist = np.zeros(_HIST_BINS + 1, dtype=np.int64)
        self._busy_hist = np.zeros(_HIST_BINS + 1, dtype=np.int64)
        self._cpu_prev = -1

    def start(self, lateness_s: float, cpu_ns: int) -> None:
        """A cycle starts ``lateness_s`` after it was due; ``cpu_ns``: the loop thread's CPU clock."""
        self.cycles += 1
        if lateness_s > self.period_s:
            self.late_cycles += 1
            self._late_w += 1
            if lateness_s > self._max_late_w:
                self._max_late_w = lateness_s
                if lateness_s > self.max_lateness_s:
                    self.max_lateness_s = lateness_s
        prev, self._cpu_prev = self._cpu_prev, cpu_ns
        if prev >= 0:
            d = cpu_ns - prev
            self.cpu_ns_total += d
            self.cpu_cycles += 1
            if self._n == self._size:
                self._fold()
            self._cpu[self._n] = d * 1e-3
            self._n += 1

    def done(self, busy_s: float) -> None:
        """The cycle's state is simulated ``busy_s`` after the cycle started."""
        if self._nb < self._size:
            self._busy[self._nb] = busy_s * 1e6
            self._nb += 1

    def pause(self) -> None:
        """No cycle for a while (deactivated): the next start measures no cost across the gap."""
        self._cpu_prev = -1

    def reanchored(self, slip_s: float) -> None:
        self.reanchors += 1
        self.slip_s += slip_s

    def _fold(self) -> None:
        """Move the window's samples into the run histograms."""
        for v, h, n in ((self._cpu, self._cpu_hist, self._n), (self._busy, self._busy_hist, self._nb)):
            if n:
                idx = np.minimum((v[:n] / _HIST_US).astype(np.int64), _HIST_BINS)
                h += np.bincount(idx, minlength=_HIST_BINS + 1)
        self._n = self._nb = 0

    def take_window(self) -> dict[str, float]:
        """p50/p99/max [us] of the cycles since the last call, their late count and worst lateness."""
        out: dict[str, float] = {"window_cycles": float(self._n), "window_late_cycles": float(self._late_w),
                                 "window_max_lateness_us": self._max_late_w * 1e6}
        for key, v, n in (("cpu", self._cpu, self._n), ("busy", self._busy, self._nb)):
            if n:
                p50, p99 = np.percentile(v[:n], (50.0, 99.0))
                out |= {f"tick_{key}_p50_us": float(p50), f"tick_{key}_p99_us": float(p99),
                        f"tick_{key}_max_us": float(v[:n].max())}
            else:
                out |= {f"tick_{key}_p50_us": float("nan"), f"tick_{key}_p99_us": float("nan"),
                        f"tick_{key}_max_us": float("nan")}
        self._fold()
        self._late_w = 0
        self._max_late_w = 0.0
        return out

    def run_stats(self) -> dict[str, float]:
        """Run totals: late cycles, worst lateness, slip, and the per-cycle cost's mean/p50/p99/max [us]."""
        self._fold()
        out = {"cycles": float(self.cycles), "late_cycles": float(self.late_cycles),
               "max_lateness_us": self.max_lateness_s * 1e6, "reanchors": float(self.reanchors),
               "clock_slip_ms": self.slip_s * 1e3,
               "tick_cpu_mean_us": self.cpu_ns_total / self.cpu_cycles * 1e-3 if self.cpu_cycles else float("nan")}
        for key, h in (("cpu", self._cpu_hist), ("busy", self._busy_hist)):
            p50, p99, mx = _hist_quantiles(h, (0.5, 0.99, 1.0))
            out |= {f"tick_{key}_p50_us": p50, f"tick_{key}_p99_us": p99, f"tick_{key}_max_us": mx}
        return out


class HwSimNode(ManagedNode):
    """Managed node: configure builds the plant, activate starts the drive cycle (a new epoch each
    time), deactivate stops it (the simulated drives hold still with their brakes), cleanup drops
    the plant. `autostart` (default true) runs configure + activate at start-up."""

    def __init__(self, **kwargs) -> None:
        super().__init__(kwargs.pop("node_name", "hw_sim"), **kwargs)
        d = self.declare_parameter
        declare_process_parameters(self)
        d("profile", "thesis_like", ParameterDescriptor(description="plant profile (truth): name or YAML path",
                                                        read_only=True))
        d("ee", "", ParameterDescriptor(description="end-effector of the truth robot (empty: profile default)",
                                        read_only=True))
        d("mode", "lockstep", ParameterDescriptor(description="lockstep | realtime", read_only=True))
        d("initial_pose", Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
            description="O' pose at start (unset: the profile's home pose)", read_only=True))
        d("initial_tensions_n", Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
            description="pretension per cable at start (unset: a static distribution holding the EE; "
                        "[0.0]: slack, straight cables)", read_only=True))
        d("truth_batch_ticks", 10, ParameterDescriptor(
            description="ticks per LoadCells / GroundTruth message (every tick is published, batched)",
            integer_range=[IntegerRange(from_value=1, to_value=1000)], read_only=True))
        d("publish_clock", True, ParameterDescriptor(
            description="publish /clock (sim time for nodes with use_sim_time; off on wall-clock graphs)",
            read_only=True))
        d("clock_every_ticks", 10, ParameterDescriptor(
            description="/clock period in ticks (10: 100 Hz)",
            integer_range=[IntegerRange(from_value=1, to_value=1000)], read_only=True))
        d("extrapolate_ticks", DEFAULT_EXTRAPOLATE_TICKS, ParameterDescriptor(
            description="starved drive: cycles the motion is continued (along the drive path, else with the "
                        "last velocity feed-forward) before the stop along the path latches",
            integer_range=[IntegerRange(from_value=0, to_value=100)], read_only=True))
        d("hold_ticks", DEFAULT_HOLD_TICKS, ParameterDescriptor(
            description="starved drive: cycles held at rest after the stop before the brakes close",
            integer_range=[IntegerRange(from_value=0, to_value=10000)], read_only=True))
        d("queue_capacity_ticks", 32, ParameterDescriptor(
            description="commands accepted at most this many ticks ahead",
            integer_range=[IntegerRange(from_value=1, to_value=1000)], read_only=True))
        d("lockstep_resend_s", 0.2, ParameterDescriptor(
            description="lockstep: re-send the present state when no command for it came for this long "
                        "(subscribers not matched yet, or a message lost)",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=10.0)]))
        d("start_time_s", 1.0, ParameterDescriptor(
            description="lockstep: sim time of tick 0 (time 0 means 'no clock yet' to ROS tools)",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e6)], read_only=True))
        d("max_ticks", 0, ParameterDescriptor(description="stop simulating after N ticks (0: never)",
                                              integer_range=[IntegerRange(from_value=0, to_value=2**62)]))
        self.mode = str(self.get_parameter("mode").value)
        self._wall = time.monotonic            # the drive cycle's schedule (tests inject a fake one)
        self._thread_cpu = time.thread_time_ns   # the loop thread's CPU time
        self.configure_error = ""
        self._active = False
        self._entities: list = []
        self._command_sub = None
        self.plant: Plant | None = None

    # -- lifecycle ---------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self._configure()
        except (ValueError, PlantError, OSError) as exc:
            self.configure_error = str(exc).splitlines()[0]
            self.get_logger().error(f"configure failed: {self.configure_error}")
            self._destroy_entities()
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._activations:
            # a new drive run: new epoch, empty queue; the controller must re-home from measured state
            self.epoch = secrets.randbits(63) | 1
            self.queue.reset(self.state.tick, self.plant.hold_command())
            self._arrival.clear()
        self._activations += 1
        self._active = True
        self._last_step_wall = time.monotonic()
        if self.mode == "lockstep":
            self._publish_state()
        self.get_logger().info(f"active: drive cycle running, epoch {self.epoch:#x}")
        freeze_heap()              # no full garbage collection of what configure built, mid-cycle
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        self._flush_truth()
        mon = self.cycle_monitor
        late = (f"; {mon.late_cycles} of {mon.cycles} cycles started late (worst {mon.max_lateness_s * 1e3:.1f} ms, "
                f"schedule slipped {mon.slip_s * 1e3:.0f} ms)" if mon.late_cycles else "")
        self.get_logger().warning(f"inactive: drive cycle stopped at tick {self.state.tick} "
                                  f"(drives hold still, brakes closed){late}")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._destroy_entities()
        self.plant = None
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        return TransitionCallbackReturn.SUCCESS

    def _destroy_entities(self) -> None:
        self._command_sub = None
        self.destroy_entities(self._entities)

    @property
    def subscriptions(self):
        """What an executor serves: in realtime not the drive command, which the drive loop takes
        itself once per cycle (_take_arrived_commands)."""
        direct = self._command_sub if self.mode == "realtime" else None
        return (s for s in super().subscriptions if s is not direct)

    def _configure(self) -> None:
        gp = self.get_parameter
        if self.mode not in rc.DRIVE_MODES:
            raise ValueError(f"mode must be 'lockstep' or 'realtime', got {self.mode!r}")
        self.plant = Plant(gp("profile").value, ee=gp("ee").value or None)
        self.m = self.plant.m
        self.period_s = float(self.plant.profile.period_s)
        pose = list(optional_parameter(self, "initial_pose", []))
        pose = np.asarray(pose, dtype=float) if pose else np.asarray(self.plant.profile.encoder.home_pose)
        tens = list(optional_parameter(self, "initial_tensions_n", []))
        if not tens:
            tensions = static_tensions(self.plant.robot, self.plant.body, pose)
        elif len(tens) == 1 and tens[0] == 0.0:
            tensions = None
        elif len(tens) == self.m:
            tensions = np.asarray(tens, dtype=float)
        else:
            raise ValueError(f"initial_tensions_n: expected 0, 1 or {self.m} values")
        self.plant.reset(pose, tensions)
        self.plant.step(self.plant.hold_command())     # loads/compiles the kernel now, not in tick 1
        self.state = self.plant.reset(pose, tensions)
        self.epoch = secrets.randbits(63) | 1
        # the drive's checks: plausibility (the axis's speed and acceleration) and the following-error window
        self.queue = SetpointQueue(self.m, self.period_s, int(gp("extrapolate_ticks").value),
                                   int(gp("hold_ticks").value), int(gp("queue_capacity_ticks").value),
                                   **drive_limits(self.plant.robot, self.period_s))
        self._fault_logged = ""
        self.rejected_paths = 0
        self.queue.reset(self.state.tick, self.plant.hold_command())
        self._max_ticks = int(gp("max_ticks").value)
        self._publish_clock = bool(gp("publish_clock").value)
        self._clock_every = int(gp("clock_every_ticks").value)
        self.rejected_commands = 0
        self.dropped_states = 0
        self.resent_states = 0
        self.sim_overruns = 0
        self.cycle_monitor = CycleMonitor(self.period_s)
        self._late_logged = (0.0, 0)          # (clock, late cycles) of the last lateness warning
        self._latency = SampleWindow(2048)   # round trips [us] of the applied commands
        self._pub_wall = np.zeros(_RING)          # monotonic publish time of each state tick (ring)
        self._arrival: dict[int, tuple[float, int]] = {}   # tick -> (arrival, round trip us)
        # (source, round trip us, margin us, position set-point) of the last cycle
        self._applied = (0, 0, 0, np.asarray(self.state.position_counts, np.int64))
        self._t0_wall = time.monotonic()
        self._k0 = self.state.tick
        if self.mode == "lockstep":
            self._stamp0_ns = int(round(float(gp("start_time_s").value) * 1e9))
        else:
            self._stamp0_ns = self.get_clock().now().nanoseconds
        self._period_ns = int(round(self.period_s * 1e9))
        batch = int(gp("truth_batch_ticks").value)
        m = self.m
        self._cells = TickBatch(batch, {"tension_n": ((m,), np.float64), "slack": ((m,), bool)})
        self._truth = TickBatch(batch, {"p": ((3,), np.float64), "rot": ((3, 3), np.float64),
                                        "v": ((3,), np.float64), "wb": ((3,), np.float64),
                                        "true_tension_n": ((m,), np.float64)})
        self._state_wire = DriveStateWriter(m)          # the 1 kHz pair as bytes (corhda_ros.drive_wire)
        self._command_wire = DriveCommandReader(m)
        self._drive_rec = drive_record_rows(m, batch)      # every published state, batched for recorders
        self._drive_rec_msg = DriveRecord()
        self._cells_msg = LoadCells()
        self._truth_msg = GroundTruth()
        self._truth_msg.header.frame_id = rc.FIXED_FRAME

        self._activations = 0
        keep = self._entities.append
        self._clock_pub = self.create_publisher(ClockMsg, rc.CLOCK.topic, qos_for(rc.CLOCK))
        self._state_pub = self.create_publisher(DriveState, rc.DRIVE_STATE.topic, qos_for(rc.DRIVE_STATE, writer=True))
        self._cells_pub = self.create_publisher(LoadCells, rc.LOAD_CELLS.topic, qos_for(rc.LOAD_CELLS, writer=True))
        self._truth_pub = self.create_publisher(GroundTruth, rc.GROUND_TRUTH.topic,
                                                qos_for(rc.GROUND_TRUTH, writer=True))
        self._record_pub = self.create_publisher(DriveRecord, rc.DRIVE_RECORD.topic,
                                                 qos_for(rc.DRIVE_RECORD, writer=True))
        self._diag_pub = self.create_publisher(DiagnosticArray, rc.DIAGNOSTICS.topic, qos_for(rc.DIAGNOSTICS))
        for e in (self._clock_pub, self._state_pub, self._cells_pub, self._truth_pub, self._record_pub,
                  self._diag_pub):
            keep(e)
        # raw: parsed by drive_wire, no message object per command. In realtime the drive loop takes the
        # commands itself before each cycle (_take_arrived_commands), so the executor does not see this
        # subscription (the `subscriptions` property below): no executor call per command
        self._command_sub = self.create_subscription(DriveCommand, rc.DRIVE_COMMAND.topic, self._on_command,
                                                     drive_reader_qos(rc.DRIVE_COMMAND, self.mode == "lockstep"),
                                                     raw=True)
        keep(self._command_sub)
        keep(self.create_subscription(DrivePath, rc.DRIVE_PATH.topic, self._on_path, qos_for(rc.DRIVE_PATH)))
        keep(self.create_service(InjectFault, rc.FAULT_SERVICE, self._on_fault))
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        keep(self.create_timer(1.0, self._publish_diagnostics, clock=wall))
        self._record_truth()
        self._last_step_wall = time.monotonic()
        self._resend_s = float(gp("lockstep_resend_s").value)
        if self.mode == "lockstep":
            keep(self.create_timer(self._resend_s / 2.0, self._lockstep_resend, clock=wall))
        self.get_logger().info(
            f"{self.mode} plant '{self.plant.profile.name}' ({self.plant.backend}), {self.m} cables, epoch "
            f"{self.epoch:#x}, EE at {np.round(pose, 4).tolist()}, pretension "
            f"{np.round(self.plant.tensions_n, 1).tolist()} N")

    # -- publishing ----------------------------------------------------------------------
    def _stamp_of(self, tick: int) -> Time:
        return _stamp(self._stamp0_ns + (tick - self._k0) * self._period_ns)

    def _publish_state(self) -> None:
        st = self.state
        q = self.queue
        c = q.counters
        source, rtt_us, margin_us, setpoint = self._applied
        wire = self._state_wire
        wire.fill(st, epoch=self.epoch, late_commands=c.late, command_source=source, command_round_trip_us=rtt_us,
                  command_margin_us=margin_us, queue_depth=q.depth, starved_ticks=c.starved,
                  rejected_commands=self.rejected_commands + c.conflicts + c.too_early + c.ignored_in_stop)
        ns = self._stamp0_ns + (st.tick - self._k0) * self._period_ns
        wire.set_stamp(ns // 1_000_000_000, ns % 1_000_000_000)
        self._pub_wall[st.tick % _RING] = self._wall()
        self._state_pub.publish(wire.payload())
        rec = self._drive_rec
        if not rec.follows(st.tick):
            self._flush_drive_record()
        if rec.append(st.tick, **drive_record_row(wire, setpoint)):
            self._flush_drive_record()
        if self._publish_clock and st.tick % self._clock_every == 0:
            self._clock_pub.publish(ClockMsg(clock=_stamp(ns)))

    def _record_truth(self) -> None:
        """Add this tick's truth to the batches; publish a batch when it is full."""
        tick = int(self.state.tick)
        if not self._cells.follows(tick):
            self._flush_truth()
        # raw rows (the plant's arrays: the batch copies them); poses at flush, batched
        p, rot, v, wb, tensions, slack = self.plant.truth_rows(copy=False)
        full = self._cells.append(tick, tension_n=self.plant.load_cells(), slack=slack)
        self._truth.append(tick, p=p, rot=rot, v=v, wb=wb, true_tension_n=tensions)
        if full:
            self._flush_truth()

    def _flush_drive_record(self) -> None:
        rec = self._drive_rec
        if rec.n == 0:
            return
        out = fill_drive_record_msg(self._drive_rec_msg, rec, self.epoch, self.m)
        out.header.stamp = self._stamp_of(rec.first_tick)
        self._record_pub.publish(out)
        rec.clear()

    def _flush_truth(self) -> None:
        self._flush_drive_record()        # its last partial batch too (deactivation, exit)
        if self._cells.n == 0:
            return
        stamp = self._stamp_of(self._cells.first_tick)
        cells = fill_load_cells_msg(self._cells_msg, self._cells.first_tick, self._cells["tension_n"],
                                    self._cells["slack"])
        cells.header.stamp = stamp
        self._cells_pub.publish(cells)
        tb = self._truth
        pose, twist = self.plant.truth_pose_twist(tb["p"], tb["rot"], tb["v"], tb["wb"])
        truth = fill_ground_truth_msg(self._truth_msg, tb.first_tick, pose, twist, tb["true_tension_n"])
        truth.header.stamp = stamp
        self._truth_pub.publish(truth)
        self._cells.clear()
        self._truth.clear()

    # -- stepping ------------------------------------------------------------------------
    def _simulate_cycle(self):
        """Apply the queue's command for the current tick and simulate that cycle: the next state
        (with the queue's status bits), not yet published; the truth of its tick is recorded."""
        tick = int(self.state.tick)
        cmd, event = self.queue.take(tick)
        arrival = self._arrival.pop(tick, None)
        margin_us = 0
        if arrival is not None and self.mode == "realtime":
            # cycle `tick` starts (and its command is taken) when the state of `tick` is due
            margin_us = int((self._t0_wall + (tick - self._k0) * self.period_s - arrival[0]) * 1e6)
        if arrival is not None:
            self._latency.add(arrival[1])
        try:
            state = self.plant.step(cmd)
        except PlantError as exc:
            self.get_logger().fatal(f"plant failed at tick {self.plant.tick}: {exc}")
            raise
        state = self.queue.with_status(state, event)
        if self.queue.fault != self._fault_logged:
            self._fault_logged = self.queue.fault
            if self.queue.fault:
                self.get_logger().error(f"drive fault: {self.queue.fault}; stopping "
                                        + ("along the drive path" if self.queue.stopping_along_path else "per axis"))
        self.state = state
        self._record_truth()
        return state, (COMMAND_SOURCE[event], arrival[1] if arrival else 0, margin_us, cmd.position_counts)

    def _step(self) -> None:
        """Lockstep: simulate one cycle and publish its state; a dropped state (fault injection) is
        not published and the plant goes on to the next tick at once."""
        self._last_step_wall = time.monotonic()
        self.cycle_monitor.start(0.0, self._thread_cpu())      # lockstep: cost only, no schedule
        state, applied = self._simulate_cycle()
        while state.dropped:
            self.dropped_states += 1
            state, applied = self._simulate_cycle()
        self._applied = applied
        self._publish_state()

    def _to_arrays(self, data: bytes) -> tuple[drive_io.DriveCommand, dict] | None:
        """A serialized command's arrays and scalars, checked by the drive's own rules (drive_wire:
        DriveCommand.make); the epoch here."""
        try:
            cmd, fields = self._command_wire.command(data)
            if fields["epoch"] != self.epoch:
                raise MessageError(f"epoch {fields['epoch']:#x} is not this drive run's ({self.epoch:#x})")
            return cmd, fields
        except (MessageError, drive_io.DriveCommandError) as exc:
            self.rejected_commands += 1
            tick = self._command_wire.tick_of(data)
            self.get_logger().error(f"drive command{'' if tick is None else f' for tick {tick}'} refused: {exc}",
                                    throttle_duration_sec=1.0)
            return None

    def _on_path(self, msg: DrivePath) -> None:
        """A drive path from the controller: kept for the stop along it (bridge rule 4)."""
        if not self._active:
            return
        try:
            if int(msg.epoch) != self.epoch:
                raise MessageError(f"epoch {int(msg.epoch):#x} is not this drive run's ({self.epoch:#x})")
            self.queue.add_path(drive_path_from_msg(msg, self.m))
        except (MessageError, ValueError) as exc:
            self.rejected_paths += 1
            self.get_logger().error(f"drive path {msg.path_id} refused: {exc}", throttle_duration_sec=1.0)

    def _on_command(self, data: bytes) -> None:
        if not self._active:
            return                     # no drive cycle: commands are not for us to apply
        now = self._wall()
        parsed = self._to_arrays(data)
        if parsed is None:
            return
        cmd, fields = parsed
        tick = fields["tick"]
        if self.queue.push(tick, cmd) == QUEUED:
            src = fields["source_tick"]
            rtt = (now - self._pub_wall[src % _RING]) * 1e6 if 0 <= tick - src < _RING else 0.0
            self._arrival[tick] = (now, int(max(rtt, 0.0)))
        if self.mode == "lockstep":
            self._advance_queued()

    def _advance_queued(self) -> None:
        """Lockstep: simulate every tick whose command is already queued."""
        while self.queue.has(int(self.state.tick)):
            if self._max_ticks and self.state.tick >= self._max_ticks:
                return
            self._step()

    def _lockstep_resend(self) -> None:
        """Lockstep liveness: waiting for the command of the present tick too long -> publish the state
        again (the controller answers a repeated state by re-sending its commands). Counted."""
        if not self._active or time.monotonic() - self._last_step_wall < self._resend_s \
                or self.queue.has(int(self.state.tick)):
            return
        if self._max_ticks and self.state.tick >= self._max_ticks:
            return
        self.resent_states += 1
        self._last_step_wall = time.monotonic()
        self._publish_state()

    def spin_realtime(self, executor, stop) -> None:
        """Realtime mode, paced like a fieldbus cycle: at the start of cycle k (wall time t0 + k T) the
        state of tick k is published and the command stamped k is taken; cycle k is then simulated
        and its resulting state waits for the start of cycle k+1. Between cycles the executor runs
        (commands arrive). So the controller has exactly d cycles from state k to command k + d.

        A plant that does not keep up says so: every cycle starting more than one period after it
        was due is counted (late_cycles, the worst lateness; the catch-up cycles run back to back),
        and far behind (50 periods) the schedule is moved to now, the slip counted (clock_slip_ms,
        sim_overruns) and logged: the sim clock then runs behind the wall clock by that much."""
        while not stop() and not self._active:          # the cycle starts with activation
            executor.spin_once(timeout_sec=0.05)
            self._take_arrived_commands()
        if stop():
            return
        clock, cpu, mon = self._wall, self._thread_cpu, self.cycle_monitor     # built by configure
        limit = 50 * self.period_s
        self._t0_wall = clock()
        self._k0 = int(self.state.tick)
        self._stamp0_ns = self.get_clock().now().nanoseconds
        mon.start(0.0, cpu())
        self._publish_state()                 # tick k0, at t0
        pending, self._applied = self._simulate_cycle()
        mon.done(clock() - self._t0_wall)
        waited = True
        while not stop():
            if not self._active:
                # deactivated: no cycle; on re-activation the cycle goes on from the pending state
                mon.pause()
                executor.spin_once(timeout_sec=0.05)
                self._take_arrived_commands()
                if self._active:        # re-anchor the wall clock (and the stamps) at the pending tick
                    self._t0_wall, self._k0 = clock(), int(pending.tick)
                    self._stamp0_ns = self.get_clock().now().nanoseconds
                continue
            due = self._t0_wall + (int(pending.tick) - self._k0) * self.period_s
            now = clock()
            if now < due:
                # wait for the cycle, handling what arrives; stop() is asked once per cycle (a few us)
                while now < due and self._active:
                    executor.spin_once(timeout_sec=due - now)
                    now = clock()
                waited = True
                continue
            if self._max_ticks and pending.tick >= self._max_ticks:
                mon.pause()
                executor.spin_once(timeout_sec=0.05)
                self._take_arrived_commands()
                continue
            mon.start(now - due, cpu())
            if now - due > limit:
                # the simulator itself fell behind (a real drive never does): re-anchor, count it
                self.sim_overruns += 1
                mon.reanchored(now - due)
                self._t0_wall = now - (int(pending.tick) - self._k0) * self.period_s
                self.get_logger().warning(
                    f"the plant fell {(now - due) * 1e3:.0f} ms behind its 1 ms schedule at tick {pending.tick}: "
                    f"schedule moved to now (sim clock {mon.slip_s * 1e3:.0f} ms behind the wall clock in all, "
                    f"{mon.reanchors} times)", throttle_duration_sec=1.0)
            if pending.dropped:
                self.dropped_states += 1
            else:
                self._publish_state()
            if not waited:
                # a cycle run straight after the last one (behind schedule): the executor gets one turn
                # anyway, for this node's paths and services and, composed, the other nodes (the controller)
                executor.spin_once(timeout_sec=0.0)
            waited = False
            self._take_arrived_commands()
            pending, self._applied = self._simulate_cycle()
            mon.done(clock() - now)
            if mon.late_cycles != self._late_logged[1] and now - self._late_logged[0] >= 5.0:
                self._log_lateness(now)

    def _log_lateness(self, now: float) -> None:
        """At most every 5 s while cycles start late: how many, and the worst lateness."""
        mon = self.cycle_monitor
        self.get_logger().warning(
            f"plant behind its schedule: {mon.late_cycles - self._late_logged[1]} cycles started more than one "
            f"period late since the last report ({mon.late_cycles} of {mon.cycles} in all, worst "
            f"{mon.max_lateness_s * 1e3:.1f} ms)")
        self._late_logged = (now, mon.late_cycles)

    def _take_arrived_commands(self) -> None:
        """Before a cycle takes its command: take every command received since (a drive reads its
        mailbox every cycle), straight from the subscription's reader. Behind its schedule (preempted)
        the loop runs cycles back to back without waiting, and the commands sitting in the reader
        reach the queue all the same. The reader is not the executor's in realtime: one take per
        command (~1 us when empty) instead of an executor call per command."""
        sub = self._command_sub
        if sub is None:
            return
        take = sub.handle.take_message
        for _ in range(2 * self.queue.capacity_ticks):      # bounded; the reader keeps fewer
            got = take(DriveCommand, True)
            if got is None:
                return
            self._on_command(got[0])

    # -- diagnostics ---------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        if self.plant is None:
            return
        level, message, values = self._diagnostic_status()
        ds = DiagnosticStatus()
        ds.name = f"{self.get_name()}: drives"
        ds.hardware_id = f"hw_sim/{self.plant.profile.name}"
        ds.level, ds.message = level, message
        ds.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self._stamp_of(int(self.state.tick))
        arr.status = [ds]
        self._diag_pub.publish(arr)

    def _diagnostic_status(self) -> tuple[bytes, str, dict[str, str]]:
        """(level, message, key/values) of the 1 Hz diagnostics; takes the windows of the last second.
        The drive loop's own timing: late cycles (run total and this window) with the worst lateness,
        the schedule's slip, and the per-tick cost of the loop thread (tick_cpu_*: CPU from one cycle
        start to the next; tick_busy_*: wall time from the start until the state is simulated) over
        this window and over the run (run_tick_*)."""
        c = self.queue.counters
        p50, p99, mx, n = self._latency.take()
        mon = self.cycle_monitor
        win = mon.take_window()
        run = mon.run_stats()
        stopped = self.queue.in_quick_stop
        late = int(win["window_late_cycles"])
        level = DiagnosticStatus.ERROR if stopped else (
            DiagnosticStatus.WARN if c.starved or late else DiagnosticStatus.OK)
        how = "along the drive path" if self.queue.stopping_along_path else "per axis"
        message = (f"stop latched ({how}): {self.queue.fault or 'starved'}" if stopped
                   else f"{self.mode}, tick {self.state.tick}, {c.starved} starved ticks")
        if late:
            message += (f"; plant behind its schedule: {late} cycles started late in the last second "
                        f"(worst {win['window_max_lateness_us'] / 1e3:.1f} ms)")
        values = {"epoch": f"{self.epoch:#x}", "tick": str(self.state.tick), "mode": self.mode,
                  "starved_ticks": str(c.starved), "extrapolated_ticks": str(c.extrapolated),
                  "held_ticks": str(c.held), "quick_stop_ticks": str(c.quick_stop_ticks),
                  "quick_stops": str(c.quick_stops), "path_stops": str(c.path_stops),
                  "axis_stops": str(c.axis_stops), "refused_setpoints": str(c.refused),
                  "drive_fault": self.queue.fault, "rejected_paths": str(self.rejected_paths),
                  "late_commands": str(c.late),
                  "rejected_commands": str(self.rejected_commands + c.conflicts + c.too_early + c.ignored_in_stop),
                  "duplicate_commands": str(c.duplicates), "queue_depth": str(self.queue.depth),
                  "round_trip_p50_us": f"{p50:.0f}", "round_trip_p99_us": f"{p99:.0f}",
                  "round_trip_max_us": f"{mx:.0f}", "round_trip_samples": str(n),
                  "sim_overruns": str(self.sim_overruns), "dropped_states": str(self.dropped_states),
                  "resent_states": str(self.resent_states),
                  "late_cycles": str(mon.late_cycles), "max_lateness_us": f"{run['max_lateness_us']:.0f}",
                  "clock_slip_ms": f"{run['clock_slip_ms']:.1f}", "cycles": str(mon.cycles)}
        values |= {k: (str(int(v)) if k.endswith("cycles") else f"{v:.1f}") for k, v in win.items()}
        values |= {f"run_{k}": f"{run[k]:.1f}" for k in run if k.startswith("tick_")}
        return level, message, values

    # -- faults --------------------------------------------------------------------------
    def _on_fault(self, req: InjectFault.Request, resp: InjectFault.Response) -> InjectFault.Response:
        try:
            if req.fault == InjectFault.Request.FAULT_CLEAR:
                for i in range(1, self.m + 1):
                    for kind in ("cable_break", "drive_fault", "stuck_encoder"):
                        self.plant.inject_fault(kind, i, active=False)
                self.plant.inject_fault("drop_states", active=False)
            elif req.fault == InjectFault.Request.FAULT_DROP_STATES:
                self.plant.inject_fault("drop_states", count=int(req.count))
            else:
                self.plant.inject_fault(req.fault, int(req.cable), active=True)
        except ValueError as exc:
            resp.success, resp.message = False, str(exc)
            return resp
        resp.success, resp.message = True, f"{req.fault} injected at tick {self.state.tick}"
        self.get_logger().warning(resp.message + (f" (cable {req.cable})" if req.cable else ""))
        return resp

    def summary(self) -> str:
        if self.plant is None:
            return f"hw_sim: not configured{': ' + self.configure_error if self.configure_error else ''}"
        c = self.queue.counters
        return (f"hw_sim: ticks={self.state.tick} epoch={self.epoch:#x} starved_ticks={c.starved} "
                f"late_commands={c.late} rejected_commands={self.rejected_commands + c.conflicts + c.too_early} "
                f"duplicate_commands={c.duplicates} quick_stops={c.quick_stops} path_stops={c.path_stops} "
                f"axis_stops={c.axis_stops} refused_setpoints={c.refused} sim_overruns={self.sim_overruns} "
                + self._timing_summary())

    def _timing_summary(self) -> str:
        """The drive loop's own timing over the run, key=value (the summary line's tail)."""
        r = self.cycle_monitor.run_stats()
        return " ".join([f"late_cycles={int(r['late_cycles'])}", f"max_lateness_us={r['max_lateness_us']:.0f}",
                         f"clock_slip_ms={r['clock_slip_ms']:.1f}"]
                        + [f"{k}={r[k]:.0f}" for k in ("tick_cpu_mean_us", "tick_cpu_p50_us", "tick_cpu_p99_us",
                                                        "tick_cpu_max_us", "tick_busy_p50_us", "tick_busy_p99_us",
                                                        "tick_busy_max_us")])

    @property
    def spin_loop(self):
        """The loop run_node / the composed runner use instead of plain spinning (realtime only)."""
        return self.spin_realtime if self.mode == "realtime" else None

    def destroy_node(self) -> None:
        try:
            if self.plant is not None:
                self._flush_truth()      # the last partial batch: every tick reaches the bag
        except Exception:  # noqa: BLE001 - the context may already be shut down
            pass
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(HwSimNode, args)


if __name__ == "__main__":
    sys.exit(main())
