"""rclpy-side helpers for the topic contract: QoS profiles and the executor (imports rclpy)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .ros_contract import TopicSpec


def qos_for(spec: TopicSpec) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if spec.keep_all else HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE,
    )


def make_executor():
    """EventsExecutor where available (~110 us per 1 kHz callback vs ~350 us for the default)."""
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()


def spin(executor, loop=None) -> None:
    """Spin until SIGINT/SIGTERM/SIGHUP or shutdown, handling one event at a time.

    EventsExecutor.spin() blocks Python signal handling in this rclpy, and rclpy's own SIGINT
    handler raises inside whatever callback is running; here a signal only sets a flag that
    the loop checks between callbacks, so nodes stop cleanly. ``loop(executor, stop)``, when
    given (a node's ``spin_loop``, e.g. hw_sim in realtime mode), replaces the plain loop; it
    must return once ``stop()`` is true.
    """
    import signal
    import threading

    import rclpy

    flag = threading.Event()
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            previous[sig] = signal.signal(sig, lambda *_: flag.set())

    def stop() -> bool:
        return flag.is_set() or not rclpy.ok(context=executor.context)

    try:
        if loop is not None:
            loop(executor, stop)
        else:
            while not stop():
                executor.spin_once(timeout_sec=0.1)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def spin_loop_of(nodes) -> object | None:
    """The one custom spin loop among ``nodes`` (None: plain spinning); two are refused."""
    loops = [lp for lp in (getattr(n, "spin_loop", None) for n in nodes) if lp is not None]
    if len(loops) > 1:
        raise ValueError("two nodes in one process each need their own spin loop (two realtime drives)")
    return loops[0] if loops else None


def optional_parameter(node, name: str, default=None):
    """Value of a parameter declared by type without a default (e.g. Parameter.Type.DOUBLE_ARRAY):
    ``default`` while nobody set it. (Declaring an array parameter with ``[]`` as its default would
    give it a type no array value can be set to.)"""
    from rclpy.exceptions import ParameterUninitializedException

    try:
        value = node.get_parameter(name).value
    except ParameterUninitializedException:
        return default
    return default if value is None else value


def declare_process_parameters(node, managed: bool = True) -> None:
    """The parameters every 1 kHz node shares: ``autostart`` (managed nodes) and the optional
    real-time scheduling of its process (``sched_priority``, ``cpu_affinity``)."""
    from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
    from rclpy.parameter import Parameter

    if managed:
        node.declare_parameter("autostart", True, ParameterDescriptor(
            description="configure and activate at start-up (false: wait for a lifecycle manager, e.g. the "
                        "launcher)", read_only=True))
    node.declare_parameter("sched_priority", 0, ParameterDescriptor(
        description="optional SCHED_FIFO priority of this process (1..98; 0: normal scheduling; needs root)",
        integer_range=[IntegerRange(from_value=0, to_value=98)], read_only=True))
    node.declare_parameter("cpu_affinity", Parameter.Type.INTEGER_ARRAY, ParameterDescriptor(
        description="optional CPUs to pin this process to (unset: all)", read_only=True))


def configure_scheduling(node) -> None:
    """Apply ``sched_priority`` / ``cpu_affinity`` of ``node`` (declare_process_parameters) to its
    process, once the executor exists (its threads get the policy too) and again once a second
    (DDS creates some threads later, when peers match)."""
    from rclpy.clock import Clock, ClockType

    if not node.has_parameter("sched_priority"):
        return
    prio = int(node.get_parameter("sched_priority").value)
    cpus = list(optional_parameter(node, "cpu_affinity", []))
    if prio or cpus:
        node.get_logger().info(f"scheduling: {apply_scheduling(prio, cpus)}")
        node.create_timer(1.0, lambda: apply_scheduling(prio, cpus), clock=Clock(clock_type=ClockType.STEADY_TIME))


def apply_scheduling(priority: int, cpus=()) -> str:
    """Optional real-time scheduling of this whole process (every thread that exists now):
    SCHED_FIFO at ``priority`` (1..98; 0 leaves the normal scheduler) and CPU affinity ``cpus``
    (empty: unchanged). Needs CAP_SYS_NICE (root) and Linux; where refused it changes nothing
    and says so. Returns a one-line description for the node's log."""
    import os

    done = []
    if cpus:
        try:
            os.sched_setaffinity(0, set(int(c) for c in cpus))
            for tid in os.listdir("/proc/self/task"):
                os.sched_setaffinity(int(tid), set(int(c) for c in cpus))
            done.append(f"CPUs {sorted(set(int(c) for c in cpus))}")
        except (OSError, AttributeError, ValueError) as exc:
            done.append(f"CPU affinity refused ({exc})")
    if priority > 0:
        try:
            param = os.sched_param(int(priority))
            for tid in os.listdir("/proc/self/task"):
                os.sched_setscheduler(int(tid), os.SCHED_FIFO, param)
            done.append(f"SCHED_FIFO priority {int(priority)}")
        except (OSError, AttributeError) as exc:
            done.append(f"SCHED_FIFO refused ({exc}); normal scheduling")
    return ", ".join(done) if done else "normal scheduling"


def freeze_heap() -> None:
    """Collect once, then move every object alive now (robot model, maps, plans so far) out of the
    garbage collector's view: a full collection of them takes tens of ms, longer than the 1 kHz
    loop may stall. Later objects are collected as usual (they are few)."""
    import gc

    gc.collect()
    gc.freeze()


def autostart(node) -> bool:
    """A managed (lifecycle) node with parameter ``autostart`` true goes to ACTIVE now (configure,
    activate). False (printed as one line, the node's ``configure_error``) when configuring failed.
    Plain nodes and managed nodes waiting for a lifecycle manager: True, unchanged."""
    import sys

    from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

    if not isinstance(node, LifecycleNode) or not node.has_parameter("autostart") \
            or not node.get_parameter("autostart").value:
        return True
    if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
        print(f"{node.get_name()}: {getattr(node, 'configure_error', '') or 'configure failed'}", file=sys.stderr,
              flush=True)
        return False
    return node.trigger_activate() == TransitionCallbackReturn.SUCCESS


def run_node(factory, args: list[str] | None = None) -> int:
    """main() of every CORHDA node: init, construct, spin (EventsExecutor), clean shutdown.

    A configuration error while constructing (bad parameter value or type, unreadable robot
    description: any ValueError or rclpy parameter exception) is printed as one line and gives
    exit code 2; SIGINT/SIGTERM/SIGHUP exit 0.
    A node's ``summary()`` (if it has one) is printed on the way out.
    """
    import sys

    import rclpy
    from rclpy.exceptions import NameValidationException, ParameterException
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        if not autostart(node):
            code = 2
            return code
        freeze_heap()
        executor = make_executor()
        executor.add_node(node)
        configure_scheduling(node)      # after the executor exists: its threads get the policy too
        spin(executor, spin_loop_of([node]))
        finish = getattr(node, "finish", None)
        if callable(finish):
            finish(executor)     # e.g. the controller brings the robot to a controlled stop first
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException, NameValidationException) as exc:
        # configuration errors (bad parameter value or type, unreadable description): one line
        print(f"{getattr(factory, '__name__', 'node')}: {exc}".splitlines()[0], file=sys.stderr, flush=True)
        code = 2
    finally:
        if node is not None:
            summary = getattr(node, "summary", None)
            if callable(summary):
                print(summary(), flush=True)
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code
