"""ads_bridge: the drive side of the contract in place of hw_sim, over ADS to a TwinCAT PLC.

A thin adapter: subscribes drive/command and drive/path, publishes drive/state (one per PLC cycle,
in tick order), /diagnostics (1 Hz) and, in deterministic mode on a sim-time graph, /clock. The
rules are elsewhere: the queue (corhda_drive.setpoint_queue via corhda_bridge.core), the cycle
over the PLC link (corhda_bridge.bridge_loop), the protocol (corhda_bridge.ads_transport), CiA 402
and the axis mapping (corhda_bridge.cia402). Managed node like hw_sim: configure connects to the
PLC and checks its symbols (a wrong AMS address, an unreachable PLC or another layout fail it with
one line), activate starts a drive run (a new epoch), deactivate ends the stream (the PLC's own
queue then stops along the drive path if the drives are still enabled). docs/bridge.md.

Stop order (docs/safety.md): the drive side stops after the controller's controlled stop, never
with it. A deactivation or a SIGINT/SIGTERM/SIGHUP while the drives are enabled does not cut the
stream: the bridge keeps answering the controller (which makes its controlled stop on its own
deactivation or signal) until the drives are disabled, the controller is gone (no publisher of
drive/command), no command came for ``drain_silence_s``, the link faulted, or ``drain_timeout_s``
passed; then the stream ends (and with drives still enabled, the PLC's queue stops along the path).
"""

from __future__ import annotations

import secrets
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from corhda_msgs.msg import DriveCommand, DrivePath, DriveState
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import State as LifecycleState
from rclpy.lifecycle import TransitionCallbackReturn
from rosgraph_msgs.msg import Clock as ClockMsg

from corhda_bridge import cia402
from corhda_bridge.ads_transport import AdsLink, AdsLinkError
from corhda_bridge.bridge_loop import BridgeLoop
from corhda_bridge.core import BridgeCore, BridgeError
from corhda_drive import drive_io
from corhda_drive.setpoint_queue import DEFAULT_EXTRAPOLATE_TICKS, DEFAULT_HOLD_TICKS
from corhda_kinematics.robot import load_robot
from corhda_ros import ros_contract as rc
from corhda_ros.drive_wire import DriveCommandReader, DriveStateWriter
from corhda_ros.lifecycle import ManagedNode
from corhda_ros.msg_conv import MessageError, drive_path_from_msg
from corhda_ros.ros_qos import declare_process_parameters, drive_reader_qos, freeze_heap, qos_for, run_node
from corhda_ros.sample_window import SampleWindow


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class AdsBridgeNode(ManagedNode):
    """See the module docstring. ``autostart`` (default true) runs configure + activate at start-up."""

    def __init__(self, **kwargs) -> None:
        super().__init__(kwargs.pop("node_name", "ads_bridge"), **kwargs)
        d = self.declare_parameter
        declare_process_parameters(self)
        ro = {"read_only": True}
        d("robot", "corhda", ParameterDescriptor(description="robot description (name or YAML): cables, drive "
                                                             "limits", **ro))
        d("axes", "corhda", ParameterDescriptor(description="per-axis mapping: robot name (config/<robot>_axes.yaml) "
                                                            "or YAML path", **ro))
        d("plc_address", "127.0.0.1", ParameterDescriptor(
            description="the PLC's IPv4 address (loopback here; a real cell's needs CORHDA_ALLOW_SUBNET=1)", **ro))
        d("ams_net_id", "", ParameterDescriptor(description="the PLC's AMS net id (empty: <plc_address>.1.1)", **ro))
        d("ams_port", 851, ParameterDescriptor(description="the PLC runtime's AMS port (TwinCAT 3 PLC 1: 851)",
                                               integer_range=[IntegerRange(from_value=1, to_value=65535)], **ro))
        d("mode", "realtime", ParameterDescriptor(
            description="realtime (the PLC's 1 ms cycle runs on its own) | deterministic (the PLC waits for its "
                        "set-point, as hw_sim's lockstep: the emulator)", **ro))
        d("connect_timeout_s", 10.0, ParameterDescriptor(
            description="configure: keep trying an unreachable PLC this long (a PLC or emulator still starting); a "
                        "wrong AMS address or layout fails at once",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=600.0)], **ro))
        d("ads_timeout_ms", 100, ParameterDescriptor(description="ADS request timeout",
                                                     integer_range=[IntegerRange(from_value=5, to_value=10000)], **ro))
        d("extrapolate_ticks", DEFAULT_EXTRAPOLATE_TICKS, ParameterDescriptor(
            description="starved: cycles the motion is continued before the stop along the path latches",
            integer_range=[IntegerRange(from_value=0, to_value=100)], **ro))
        d("hold_ticks", DEFAULT_HOLD_TICKS, ParameterDescriptor(
            description="starved: cycles held at rest after the stop before the brakes close",
            integer_range=[IntegerRange(from_value=0, to_value=10000)], **ro))
        d("queue_capacity_ticks", 32, ParameterDescriptor(
            description="commands accepted at most this many ticks ahead",
            integer_range=[IntegerRange(from_value=1, to_value=60)], **ro))
        d("lead_ticks", 2, ParameterDescriptor(
            description="realtime: a tick this close to the PLC's next one without its command is taken without it "
                        "(extrapolation, the stop along the path)",
            integer_range=[IntegerRange(from_value=1, to_value=30)], **ro))
        d("plc_timeout_s", 0.05, ParameterDescriptor(
            description="realtime: the PLC's heartbeat unchanged this long is a fault",
            floating_point_range=[FloatingPointRange(from_value=0.005, to_value=10.0)], **ro))
        d("deterministic_timeout_s", 2.0, ParameterDescriptor(
            description="deterministic: a set-point written and not taken this long is a fault",
            floating_point_range=[FloatingPointRange(from_value=0.1, to_value=60.0)], **ro))
        d("lockstep_resend_s", 0.2, ParameterDescriptor(
            description="deterministic: re-send the present state when no command for it came for this long",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=10.0)]))
        d("publish_clock", False, ParameterDescriptor(
            description="publish /clock from the PLC's ticks (deterministic graphs on sim time only)", **ro))
        d("clock_every_ticks", 10, ParameterDescriptor(
            description="/clock period in ticks", integer_range=[IntegerRange(from_value=1, to_value=1000)], **ro))
        d("drain_timeout_s", 10.0, ParameterDescriptor(
            description="deactivate / signal with the drives enabled: answer the controller's controlled stop at most "
                        "this long before the stream ends (docs/safety.md's stop order)",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=120.0)], **ro))
        d("drain_silence_s", 0.5, ParameterDescriptor(
            description="while draining: no command for this long ends the stream (the controller stopped sending)",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=60.0)], **ro))
        d("start_time_s", 1.0, ParameterDescriptor(
            description="deterministic: sim time of tick 0 (as hw_sim's lockstep)",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e6)], **ro))
        self.mode = str(self.get_parameter("mode").value)
        self._wall = time.monotonic
        self.configure_error = ""
        self._active = False
        self._entities: list = []
        self.loop: BridgeLoop | None = None
        self.epoch = 0
        self.rejected_paths = 0
        self.resent_states = 0
        self._fault_logged = ""
        self._path_fault_logged = ""
        self._drain_until = 0.0         # > 0: draining (deactivated or signalled, the stream still answered)
        self._last_command = 0.0
        self._drain_checked = 0.0
        self.drain_end = ""             # why the last drain ended

    # -- lifecycle -------------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self._configure()
        except (ValueError, AdsLinkError, BridgeError, OSError) as exc:
            self.configure_error = str(exc).splitlines()[0]
            self.get_logger().error(f"configure failed: {self.configure_error}")
            self._teardown()
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.epoch = secrets.randbits(63) | 1
        try:
            self.loop.start(self.epoch)
        except AdsLinkError as exc:
            self.configure_error = str(exc).splitlines()[0]
            self.get_logger().error(f"activate failed: {self.configure_error}")
            return TransitionCallbackReturn.FAILURE
        self._k0 = self.loop.next_state
        self._stamp0_ns = (int(round(float(self.get_parameter("start_time_s").value) * 1e9))
                           + self._k0 * self._period_ns) if self.mode == "deterministic" \
            else self.get_clock().now().nanoseconds
        self._fault_logged = ""
        self._last_state_msg = None
        self._last_status = None
        self._last_progress = self._wall()
        self._active = True
        self.get_logger().info(f"active: drive run epoch {self.epoch:#x} on {self.link.target}, PLC at tick "
                               f"{self.loop.next_state}")
        freeze_heap()
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._active and self._drives_enabled():
            self._start_drain("inactive")
        else:
            self._end_stream("inactive")
        return TransitionCallbackReturn.SUCCESS

    # -- the stop order: drain, then end the stream -----------------------------------------------
    def _drives_enabled(self) -> bool:
        return self._active and self._last_status is not None and \
            bool(np.any(self._last_status & DriveState.STATUS_ENABLED))

    def _start_drain(self, why: str) -> None:
        if self._drain_until:
            return
        now = self._wall()
        self._drain_until = now + float(self.get_parameter("drain_timeout_s").value)
        self._last_command = max(self._last_command, now)
        self.get_logger().warning(f"{why}: the drives are enabled: answering the controller's controlled stop "
                                  "before the set-point stream ends")

    def _end_stream(self, why: str) -> None:
        self._active = False
        self._drain_until = 0.0
        tick = self.loop.next_write if self.loop is not None else 0
        self.get_logger().warning(f"{why}: set-point stream ended at tick {tick} "
                                  "(the PLC's queue stops along the drive path if the drives were enabled)")

    def _drain_done(self) -> str:
        """Why the drain ends now ("" while it goes on); checked every cycle, the graph every 50 ms."""
        now = self._wall()
        if self.loop is None or self.loop.fault or not self.loop.reading:
            return f"the link faulted ({self.loop.fault if self.loop else 'no link'})"
        if not self._drives_enabled():
            return "the drives are disabled (the controller's stop ended)"
        if now - self._last_command > float(self.get_parameter("drain_silence_s").value):
            return f"no command for {now - self._last_command:.2f} s"
        if now > self._drain_until:
            return f"drain_timeout_s ({float(self.get_parameter('drain_timeout_s').value):.1f} s) passed"
        if now - self._drain_checked > 0.05:
            self._drain_checked = now
            if self.count_publishers(rc.DRIVE_COMMAND.topic) == 0:
                return "the controller is gone (no publisher of drive/command)"
        return ""

    def finish(self, executor, timeout_s: float | None = None) -> None:
        """On the way out (SIGINT/SIGTERM/SIGHUP): with the drives enabled, answer the controller's
        controlled stop first (the drain), then end the stream."""
        if not self._active:
            return
        if not self._drives_enabled():
            self._end_stream("stopping")
            return
        self._start_drain("stopping")
        if timeout_s is not None:
            self._drain_until = min(self._drain_until, self._wall() + timeout_s)
        import rclpy

        self.spin_bridge(executor, lambda: not self._active or not rclpy.ok(context=executor.context))

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        return TransitionCallbackReturn.SUCCESS

    def _teardown(self) -> None:
        self.destroy_entities(self._entities)
        if self.loop is not None:
            self.loop.link.close()

    def _configure(self) -> None:
        gp = self.get_parameter
        if self.mode not in ("realtime", "deterministic"):
            raise ValueError(f"mode must be 'realtime' or 'deterministic', got {self.mode!r}")
        robot = load_robot(str(gp("robot").value))
        self.m = int(robot.num_cables)
        self.period_s = float(robot.period_s)
        self._period_ns = int(round(self.period_s * 1e9))
        mapping = cia402.load_axis_mapping(str(gp("axes").value), self.m)
        core = BridgeCore(mapping, robot, self.period_s, int(gp("extrapolate_ticks").value),
                          int(gp("hold_ticks").value), int(gp("queue_capacity_ticks").value))
        self.link = AdsLink(str(gp("plc_address").value), str(gp("ams_net_id").value), int(gp("ams_port").value),
                            int(gp("ads_timeout_ms").value), self.m)
        deadline = time.monotonic() + float(gp("connect_timeout_s").value)
        while True:
            try:
                self.link.connect()
                break
            except AdsLinkError as exc:
                if exc.kind != "connection" or time.monotonic() >= deadline:
                    raise
                time.sleep(0.2)
        self.loop = BridgeLoop(core, self.link, mode=self.mode, period_s=self.period_s,
                               lead_ticks=int(gp("lead_ticks").value), plc_timeout_s=float(gp("plc_timeout_s").value),
                               deterministic_timeout_s=float(gp("deterministic_timeout_s").value))
        self._resend_s = float(gp("lockstep_resend_s").value)
        self._publish_clock = bool(gp("publish_clock").value)
        self._clock_every = int(gp("clock_every_ticks").value)
        self._latency = SampleWindow()
        self._busy = SampleWindow()
        self._cpu_ns = 0
        self._cycles = 0
        self._commands_received = 0
        self._state_wire = DriveStateWriter(self.m)      # the 1 kHz pair as bytes (corhda_ros.drive_wire)
        self._command_wire = DriveCommandReader(self.m)
        keep = self._entities.append
        self._state_pub = self.create_publisher(DriveState, rc.DRIVE_STATE.topic, qos_for(rc.DRIVE_STATE, writer=True))
        self._clock_pub = self.create_publisher(ClockMsg, rc.CLOCK.topic, qos_for(rc.CLOCK))
        self._diag_pub = self.create_publisher(DiagnosticArray, rc.DIAGNOSTICS.topic, qos_for(rc.DIAGNOSTICS))
        for e in (self._state_pub, self._clock_pub, self._diag_pub):
            keep(e)
        keep(self.create_subscription(DriveCommand, rc.DRIVE_COMMAND.topic, self._on_command,
                                      drive_reader_qos(rc.DRIVE_COMMAND, self.mode == "deterministic"), raw=True))
        keep(self.create_subscription(DrivePath, rc.DRIVE_PATH.topic, self._on_path, qos_for(rc.DRIVE_PATH)))
        keep(self.create_timer(1.0, self._publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME)))
        self.get_logger().info(f"{self.mode} bridge to {self.link.target}: {self.m} axes ({mapping.source}), PLC "
                               f"symbol version {self.link.symbol_version}")

    # -- the contract in ---------------------------------------------------------------------------
    def _on_command(self, data: bytes) -> None:
        """One serialized DriveCommand (raw subscription, parsed by corhda_ros.drive_wire with the drive's
        own rules, as hw_sim does)."""
        self._commands_received += 1
        if not self._active:
            return
        now = self._wall()
        self._last_command = now
        try:
            cmd, fields = self._command_wire.command(data)
            if fields["epoch"] != self.epoch:
                raise MessageError(f"epoch {fields['epoch']:#x} is not this drive run's ({self.epoch:#x})")
        except (MessageError, drive_io.DriveCommandError) as exc:
            self.loop.rejected += 1
            tick = self._command_wire.tick_of(data)
            self.get_logger().error(f"drive command{'' if tick is None else f' for tick {tick}'} refused: {exc}",
                                    throttle_duration_sec=1.0)
            return
        self.loop.push(fields["tick"], cmd, fields["source_tick"], now)

    def _on_path(self, msg: DrivePath) -> None:
        if not self._active:
            return
        try:
            if int(msg.epoch) != self.epoch:
                raise MessageError(f"epoch {int(msg.epoch):#x} is not this drive run's ({self.epoch:#x})")
            self.loop.add_path(drive_path_from_msg(msg, self.m))
        except (MessageError, ValueError) as exc:
            self.rejected_paths += 1
            self.get_logger().error(f"drive path {msg.path_id} refused: {exc}", throttle_duration_sec=1.0)
        if self.loop.path_fault != self._path_fault_logged:
            self._path_fault_logged = self.loop.path_fault
            self.get_logger().warning(self.loop.path_fault)

    # -- the cycle ---------------------------------------------------------------------------------
    def _publish(self, states) -> None:
        wire = self._state_wire
        for s in states:
            wire.fill(s.state, epoch=self.epoch, late_commands=s.late_commands, command_source=s.command_source,
                      command_round_trip_us=s.command_round_trip_us, command_margin_us=s.command_margin_us,
                      queue_depth=s.queue_depth, starved_ticks=s.starved_ticks, rejected_commands=s.rejected_commands)
            tick = int(s.state.tick)
            ns = self._stamp0_ns + (tick - self._k0) * self._period_ns
            wire.set_stamp(ns // 1_000_000_000, ns % 1_000_000_000)
            msg = wire.payload()
            self._state_pub.publish(msg)
            self.loop.note_published(tick, self._wall())
            if s.command_round_trip_us:
                self._latency.add(s.command_round_trip_us)
            if self._publish_clock and tick % self._clock_every == 0:
                self._clock_pub.publish(ClockMsg(clock=_stamp(ns)))
            self._last_state_msg = msg                  # the serialized sample (re-sent as it is)
            self._last_status = wire.status_word.copy()
            self._last_progress = self._wall()

    def _take_arrived(self, executor) -> None:
        """Handle the commands already received before writing (a drive reads its mailbox every cycle)."""
        for _ in range(self.loop.core.queue.capacity_ticks):
            before = self._commands_received
            executor.spin_once(timeout_sec=0.0)
            if self._commands_received == before:
                return

    def _log_fault(self) -> None:
        fault = self.loop.fault or self.loop.core.fault
        if fault != self._fault_logged:
            self._fault_logged = fault
            if fault:
                self.get_logger().error(f"drive side fault: {fault}; "
                                        + ("the PLC's own queue stops along the drive path" if self.loop.fault
                                           else "stopping along the drive path"))
                self._publish_diagnostics()

    def spin_bridge(self, executor, stop) -> None:
        """The bridge's loop (both modes): read the PLC, publish its new states, take the commands that
        arrived, write. Realtime: paced by the PLC's ticks (the next state due one period after the
        last); deterministic: waits for the command of the PLC's next tick, re-sends the present state
        when it does not come for lockstep_resend_s."""
        clock, cpu = self._wall, time.thread_time_ns
        while not stop():
            loop = self.loop
            if not self._active or loop is None or not loop.reading:
                executor.spin_once(timeout_sec=0.05)
                if loop is not None and self._active:
                    self._log_fault()
                continue
            if self._drain_until:
                why = self._drain_done()
                if why:
                    self.drain_end = why
                    self._end_stream(f"drained: {why}")
                    continue
            t0, c0 = clock(), cpu()
            states = loop.poll(t0)
            self._publish(states)
            self._take_arrived(executor)
            written = loop.pump()
            self._log_fault()
            self._cycles += 1
            self._cpu_ns += cpu() - c0
            self._busy.add((clock() - t0) * 1e6)
            if self.mode == "realtime":
                due = t0 + self.period_s
                while not stop() and clock() < due:
                    executor.spin_once(timeout_sec=max(due - clock(), 0.0))
                continue
            if written or states:
                executor.spin_once(timeout_sec=0.0002)      # the PLC cycles: its next state soon
                continue
            executor.spin_once(timeout_sec=0.002)           # waiting for the controller's command
            if self._last_state_msg is not None and clock() - self._last_progress > self._resend_s \
                    and not loop.core.queue.has(loop.next_write):
                self.resent_states += 1
                self._last_progress = clock()
                self._state_pub.publish(self._last_state_msg)

    @property
    def spin_loop(self):
        return self.spin_bridge

    # -- diagnostics -------------------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        if self.loop is None:
            return
        loop, q = self.loop, self.loop.core.queue
        c = q.counters
        p50, p99, mx, n = self._latency.take()
        b50, b99, bmx, _ = self._busy.take()
        fault = loop.fault or q.fault
        stopped = q.in_quick_stop
        level = DiagnosticStatus.ERROR if (loop.fault or stopped) else (
            DiagnosticStatus.WARN if c.starved else DiagnosticStatus.OK)
        if loop.fault:
            message = f"ADS link fault ({loop.fault_kind}): {loop.fault}"
        elif stopped:
            how = "along the drive path" if q.stopping_along_path else "per axis"
            message = f"stop latched ({how}): {fault or 'starved'}"
        else:
            message = f"{self.mode}, tick {loop.next_state}, {c.starved} starved ticks"
        values = {"epoch": f"{self.epoch:#x}", "tick": str(loop.next_state), "mode": self.mode,
                  "plc": self.link.target, "symbol_version": str(self.link.symbol_version),
                  "link_fault": loop.fault, "link_fault_kind": loop.fault_kind, "drive_fault": q.fault,
                  "starved_ticks": str(c.starved), "starved_writes": str(loop.starved_writes),
                  "quick_stops": str(c.quick_stops), "path_stops": str(c.path_stops), "axis_stops": str(c.axis_stops),
                  "refused_setpoints": str(c.refused), "late_commands": str(c.late),
                  "rejected_commands": str(loop.rejected + c.conflicts + c.too_early + c.ignored_in_stop),
                  "duplicate_commands": str(c.duplicates), "rejected_paths": str(self.rejected_paths),
                  "paths_not_in_plc": str(loop.path_refused), "lost_states": str(loop.lost_states),
                  "resent_states": str(self.resent_states), "ads_reads": str(self.link.reads),
                  "ads_writes": str(self.link.writes), "round_trip_p50_us": f"{p50:.0f}",
                  "round_trip_p99_us": f"{p99:.0f}", "round_trip_max_us": f"{mx:.0f}", "round_trip_samples": str(n),
                  "cycle_busy_p50_us": f"{b50:.0f}", "cycle_busy_p99_us": f"{b99:.0f}",
                  "cycle_busy_max_us": f"{bmx:.0f}",
                  "cycle_cpu_mean_us": f"{self._cpu_ns / max(self._cycles, 1) / 1e3:.0f}"}
        if loop.header is not None:
            h = loop.header
            values |= {"plc_cycle": str(int(h["nCycle"])), "plc_read_tick": str(int(h["nReadTick"])),
                       "plc_underruns": str(int(h["nUnderruns"])), "plc_fault_code": str(int(h["nFaultCode"])),
                       "plc_fault": bytes(h["sFault"]).split(b"\0", 1)[0].decode(errors="replace")}
        ds = DiagnosticStatus(name=f"{self.get_name()}: drives", hardware_id=f"ads_bridge/{self.link.ams_net_id}",
                              level=level, message=message,
                              values=[KeyValue(key=k, value=v) for k, v in values.items()])
        arr = DiagnosticArray(status=[ds])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)

    def summary(self) -> str:
        if self.loop is None:
            return f"ads_bridge: not configured{': ' + self.configure_error if self.configure_error else ''}"
        cpu = self._cpu_ns / max(self._cycles, 1) / 1e3
        return (f"ads_bridge: epoch={self.epoch:#x} {self.loop.summary()} resent_states={self.resent_states} "
                f"cycles={self._cycles} cycle_cpu_mean_us={cpu:.0f}"
                + (f" drained: {self.drain_end}" if self.drain_end else ""))

    def destroy_node(self) -> None:
        if self.loop is not None:
            self.loop.link.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(AdsBridgeNode, args)


if __name__ == "__main__":
    sys.exit(main())

