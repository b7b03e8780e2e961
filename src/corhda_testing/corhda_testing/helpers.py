"""Test helpers for running real ROS graphs: probes, pick senders, stopping processes, load.

Only tests (and benchmarks) import this; production code must not (tests/test_import_graph.py).
The domain reservation, child environment and wait_until are production code: corhda_launch.launch_env.
No rclpy import at module level, so pure-library tests can import it cheaply.
"""

from __future__ import annotations

import contextlib
import subprocess
import sys
from collections.abc import Callable, Iterator

from corhda_launch.launch_env import wait_until
from corhda_ros.process import die_with_parent


class ProcessDidNotExit(RuntimeError):
    pass


def stop_process(proc, sig: int | None = None, timeout_s: float = 15.0) -> tuple[int, str]:
    """Send ``sig`` (default SIGINT) to a Popen with text stdout, wait; (exit code, output).

    Raises ProcessDidNotExit (after killing it) when it ignores the signal.
    """
    import signal
    import subprocess

    sig = signal.SIGINT if sig is None else sig
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        raise ProcessDidNotExit(f"process did not exit on signal {sig}:\n{out}") from None
    return proc.returncode, out or ""


#: reader queue of the probe's per-tick topics: 100 s of 100 Hz batches (or 10 s of drive states)
PROBE_QUEUE_DEPTH = 10000


class GraphProbe:
    """An in-test rclpy node on a graph's domain that records what came out of it: ground truth
    (batched rows, per tick), controller status rows, plan statuses and /diagnostics values, of
    the graph in ``namespace`` (default: corhda).

        with GraphProbe(domain) as probe:
            probe.spin_until(lambda: probe.truth_rows > 100, 30)
            pose = probe.truth_pose()          # (N, 6), every tick received
    """

    def __init__(self, domain_id: int, num_cables: int = 8, namespace: str | None = None) -> None:
        from corhda_ros.ros_contract import DEFAULT_NAMESPACE

        self.domain_id = int(domain_id)
        self.namespace = DEFAULT_NAMESPACE if namespace is None else namespace
        self.m = int(num_cables)
        self.truth_ticks: list = []
        self.truth_poses: list = []
        self.truth_twists: list = []
        self.truth_tensions: list = []
        self.status: list = []          # ControllerStatus messages
        self.plan_status: list = []     # PlanStatus messages
        self.diagnostics: dict[str, dict[str, str]] = {}   # status name -> key -> value (latest)
        self.diagnostic_levels: dict[str, int] = {}
        self.drive_states: list = []    # (epoch, tick) of every DriveState received

    def __enter__(self) -> GraphProbe:
        import rclpy
        from corhda_msgs.msg import ControllerStatus, DriveState, GroundTruth, PlanStatus
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        from corhda_ros import ros_contract as rc
        from corhda_ros.msg_conv import ground_truth_from_msg
        from corhda_ros.ros_qos import qos_for

        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=self.domain_id)
        self.node = rclpy.create_node("corhda_test_probe", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

        def on_truth(msg) -> None:
            b = ground_truth_from_msg(msg, self.m)
            self.truth_ticks.extend(b.ticks.tolist())
            self.truth_poses.extend(b.pose)
            self.truth_twists.extend(b.twist)
            self.truth_tensions.extend(b.true_tension_n)

        def on_diag(msg) -> None:
            for st in msg.status:
                self.diagnostics[st.name] = {kv.key: kv.value for kv in st.values} | {"message": st.message}
                self.diagnostic_levels[st.name] = int.from_bytes(st.level, "little") \
                    if isinstance(st.level, bytes) else int(st.level)

        def every_sample(spec):
            # the probe wants every row: a reader queue deep enough that a test process starved by a
            # busy machine takes its samples late instead of losing them (keep-last would drop)
            q = qos_for(spec)
            q.depth = max(q.depth, PROBE_QUEUE_DEPTH)
            return q

        n = self.node
        ns = self.namespace
        n.create_subscription(GroundTruth, rc.GROUND_TRUTH.in_namespace(ns), on_truth, every_sample(rc.GROUND_TRUTH))
        n.create_subscription(ControllerStatus, rc.CONTROLLER_STATUS.in_namespace(ns), self.status.append,
                              every_sample(rc.CONTROLLER_STATUS))
        n.create_subscription(PlanStatus, rc.PLAN_STATUS.in_namespace(ns), self.plan_status.append,
                              qos_for(rc.PLAN_STATUS))
        n.create_subscription(DiagnosticArray, rc.DIAGNOSTICS.name, on_diag, qos_for(rc.DIAGNOSTICS))
        n.create_subscription(DriveState, rc.DRIVE_STATE.in_namespace(ns),
                              lambda m: self.drive_states.append((int(m.epoch), int(m.tick))),
                              every_sample(rc.DRIVE_STATE))
        return self

    def __exit__(self, *exc) -> None:
        import rclpy

        self.executor.remove_node(self.node)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        return wait_until(predicate, timeout_s, lambda: self.executor.spin_once(timeout_sec=0.02))

    def spin_for(self, seconds: float) -> None:
        """Keep recording for a while (only to observe that nothing happens, never to synchronise)."""
        wait_until(lambda: False, seconds, lambda: self.executor.spin_once(timeout_sec=0.02))

    @property
    def truth_rows(self) -> int:
        return len(self.truth_ticks)

    def truth_pose(self, since: int = 0):
        import numpy as np

        return np.asarray(self.truth_poses[since:]).reshape(-1, 6)

    def max_speed_mps(self, since: int = 0) -> float:
        import numpy as np

        tw = np.asarray(self.truth_twists[since:]).reshape(-1, 6)
        return float(np.max(np.linalg.norm(tw[:, :3], axis=1))) if len(tw) else 0.0

    def max_displacement_m(self, since: int = 0) -> float:
        import numpy as np

        p = self.truth_pose(since)
        return float(np.max(np.linalg.norm(p[:, :3] - p[0, :3], axis=1))) if len(p) else 0.0

    def controller_state(self) -> int | None:
        return int(self.status[-1].state) if self.status else None

    def controller_faults(self) -> list[str]:
        return list(self.status[-1].faults) if self.status else []

    def diag(self, prefix: str) -> dict[str, str]:
        """Latest diagnostics values of the status whose name starts with ``prefix``."""
        for name, vals in self.diagnostics.items():
            if name.startswith(prefix):
                return vals
        return {}


class PickSender:
    """Publishes pick poses into a graph from a probe's node (the vision side), on the probe's
    namespace; waits until the trajectory node is matched."""

    def __init__(self, probe: GraphProbe, timeout_s: float = 60.0) -> None:
        from geometry_msgs.msg import PoseStamped

        from corhda_ros import ros_contract as rc
        from corhda_ros.ros_qos import qos_for

        self.probe = probe
        self.cls = PoseStamped
        self.frame = rc.FIXED_FRAME
        self.pub = probe.node.create_publisher(PoseStamped, rc.PICK_POSES.in_namespace(probe.namespace),
                                               qos_for(rc.PICK_POSES))
        assert probe.spin_until(lambda: self.pub.get_subscription_count() > 0, timeout_s), \
            "trajectory node not matched"

    def send(self, x: float = 0.45, y: float = 1.0, z: float = 0.6) -> None:
        msg = self.cls()
        msg.header.frame_id = self.frame
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
        msg.pose.orientation.w = 1.0
        self.pub.publish(msg)


@contextlib.contextmanager
def busy_loops(n: int) -> Iterator[list[subprocess.Popen]]:
    """``n`` spin-loop processes (a loaded machine) for the block: killed when it ends, and by
    the kernel when this process dies on a signal (PR_SET_PDEATHSIG)."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"], preexec_fn=die_with_parent)
             for _ in range(n)]
    try:
        yield procs
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()


def realtime_run_problems(summary: dict, picks_requested: int, done: int, controller_fault: str) -> list[str]:
    """What a realtime run must never show, on any machine and any day (empty: none): a cable
    below f_min in truth (the drive side's stop along the path keeps them taut even when the
    link starves), a run short of its picks with neither a named fault nor a named reason for
    each pick not done, a starvation that was not counted. Whether every pick completed and how
    many ticks starved is a speed target, printed by bench/bench_realtime.py, not asserted here."""
    out = []
    f_min = summary["tensions"]["f_min_n"]
    true_min = summary.get("ee", {}).get("true_tension_min_n", {}).get("all")
    if not true_min:
        out.append("no ground-truth tension in the bag")
    else:
        low = [(i + 1, v) for i, v in enumerate(true_min) if v is None or v < f_min]
        if low:
            out.append(f"true tension below f_min = {f_min:g} N on cable(s) {low}")
    dr = summary.get("drive", {})
    if "starved_ticks" not in dr:
        out.append("the drive states carry no starvation counter")
    elif done < picks_requested:
        reasons = summary.get("cycles", {}).get("reject_abort_reasons") or []
        if not controller_fault and not reasons:
            out.append(f"{done} of {picks_requested} picks done and no fault or abort reason named")
        if dr.get("quick_stop_ticks", 0) and not dr["starved_ticks"]["total"]:
            out.append("a drive stop without a starved tick counted")
    return out
