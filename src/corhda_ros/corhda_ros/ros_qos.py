"""rclpy-side helpers for the topic contract: QoS profiles and the executor (imports rclpy)."""

from __future__ import annotations

import ctypes
import os

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .ros_contract import TopicSpec


def qos_for(spec: TopicSpec, writer: bool = False) -> QoSProfile:
    """The contract's QoS of a topic; ``writer``: a publisher's (its history ``writer_depth`` deep)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if spec.keep_all else HistoryPolicy.KEEP_LAST,
        depth=max(spec.depth, spec.writer_depth or 0) if writer else spec.depth,
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE,
    )


def drive_reader_qos(spec: TopicSpec, lockstep: bool) -> QoSProfile:
    """A reader of the 1 kHz pair (DRIVE_STATE, DRIVE_COMMAND). In lockstep as deep as its writer:
    nothing may be dropped there (the plant waits for every command), and with a lookahead d the
    plant runs d states ahead and a resent state is answered with up to 2 (d + 1) commands, more than
    the contract's 10 (a reader that dropped them left the plant waiting for its resend, again and
    again: lockstep at d = 10 ran at a fraction of d = 0's speed). In realtime the contract's depth."""
    qos = qos_for(spec)
    if lockstep:
        qos.depth = max(spec.depth, spec.writer_depth or 0)
    return qos


def make_executor():
    """EventsExecutor where available (~110 us per 1 kHz callback vs ~350 us for the default)."""
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()


def spin(executor, loop=None, done=None) -> None:
    """Spin until SIGINT/SIGTERM/SIGHUP or shutdown, handling one event at a time.

    EventsExecutor.spin() blocks Python signal handling in this rclpy, and rclpy's own SIGINT
    handler raises inside whatever callback is running; here a signal only sets a flag that
    the loop checks between callbacks, so nodes stop cleanly. ``loop(executor, stop)``, when
    given (a node's ``spin_loop``, e.g. hw_sim in realtime mode), replaces the plain loop; it
    must return once ``stop()`` is true. ``done()``, when given, also ends it (a finalized managed node).
    """
    import signal
    import threading

    import rclpy

    from .signal_flag import SignalFlag

    flag = SignalFlag()
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            previous[sig] = signal.signal(sig, flag.set)

    def stop() -> bool:
        return flag.is_set() or not rclpy.ok(context=executor.context) or (done is not None and done())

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
    node.declare_parameter("sched_slice_us", 0, ParameterDescriptor(
        description="normal scheduling (sched_priority 0): the time slice [us] every thread of this process "
                    "asks the kernel's EEVDF scheduler for (Linux >= 6.12, no privilege needed; a short slice "
                    "lets a woken thread preempt a CPU-bound one); 0: the kernel's default",
        integer_range=[IntegerRange(from_value=0, to_value=100000)], read_only=True))


def configure_scheduling(node) -> None:
    """Apply ``sched_priority`` / ``cpu_affinity`` of ``node`` (declare_process_parameters) to its
    process, once the executor exists (its threads get the policy too) and again once a second
    (DDS creates some threads later, when peers match)."""
    from rclpy.clock import Clock, ClockType

    if not node.has_parameter("sched_priority"):
        return
    prio = int(node.get_parameter("sched_priority").value)
    cpus = list(optional_parameter(node, "cpu_affinity", []))
    slice_us = int(optional_parameter(node, "sched_slice_us", 0))
    if prio or cpus or slice_us:
        node.get_logger().info(f"scheduling: {apply_scheduling(prio, cpus, slice_us)}")
        node.create_timer(1.0, lambda: apply_scheduling(prio, cpus, slice_us),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))


_BACKGROUND_TIDS: set[int] = set()


def background_thread() -> None:
    """Mark the calling thread as background work beside a 1 kHz loop (e.g. a plan-preparing worker;
    use it as a ThreadPoolExecutor initializer). Under :func:`apply_scheduling` with a FIFO priority
    P it runs at FIFO P - 2: below the loop (P) and the middleware (P - 1), so it never holds the CPU
    from them, yet above every normal process, so it is never preempted while holding the GIL the
    loop waits for (a normally scheduled worker is: the loop then stalls for whole time slices of
    other processes, hundreds of ms on a busy machine)."""
    import threading

    _BACKGROUND_TIDS.add(threading.get_native_id())


#: SCHED_FIFO priority of the drive pair's loops in realtime mode where the OS allows it
DEFAULT_REALTIME_PRIORITY = 50


def fifo_allowed(priority: int = DEFAULT_REALTIME_PRIORITY) -> bool:
    """Whether this user may put threads under SCHED_FIFO at ``priority`` (root, or RLIMIT_RTPRIO);
    a container may still refuse it, and the node then says so in its log."""
    import resource

    if not hasattr(os, "sched_setscheduler"):
        return False
    if os.geteuid() == 0:
        return True
    soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
    return soft == resource.RLIM_INFINITY or soft >= int(priority)


def apply_scheduling(priority: int, cpus=(), slice_us: int = 0) -> str:
    """Optional real-time scheduling of this whole process (every thread that exists now):
    SCHED_FIFO at ``priority`` (1..98; 0 leaves the normal scheduler) and CPU affinity ``cpus``
    (empty: unchanged). Needs CAP_SYS_NICE (root) and Linux; where refused it changes nothing
    and says so. Under normal scheduling (``priority`` 0), ``slice_us`` > 0 asks for that EEVDF
    time slice for every thread (:func:`set_time_slice`). Returns a one-line description for the
    node's log.

    The calling thread is the loop's (it runs the executor): it gets ``priority``; the process's
    other threads (the middleware's receive and discovery threads) get one less, so discovery
    work when peers join never holds the CPU from the loop (FIFO threads of equal priority do not
    preempt each other), while received set-points are still handled before any normal process."""
    import os
    import threading

    done = []
    if cpus:
        try:
            for tid in _live_tids():
                os.sched_setaffinity(tid, set(int(c) for c in cpus))
            done.append(f"CPUs {sorted(set(int(c) for c in cpus))}")
        except (OSError, AttributeError, ValueError) as exc:
            done.append(f"CPU affinity refused ({exc})")
    if priority > 0:
        try:
            loop_tid = threading.get_native_id()
            helpers = os.sched_param(max(1, int(priority) - 1))
            for tid in _foreground_tids():
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(int(priority)) if tid == loop_tid else helpers)
            for tid in _BACKGROUND_TIDS & _live_tids():
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(max(1, int(priority) - 2)))
            done.append(f"SCHED_FIFO priority {int(priority)} (the middleware's threads "
                        f"{max(1, int(priority) - 1)}, background workers {max(1, int(priority) - 2)})")
        except (OSError, AttributeError) as exc:
            done.append(f"SCHED_FIFO refused ({exc}); normal scheduling")
    elif slice_us > 0:
        try:
            for tid in _live_tids():
                set_time_slice(tid, int(slice_us))
            done.append(f"normal scheduling, time slice {int(slice_us)} us")
        except OSError as exc:
            done.append(f"time slice refused ({exc}); normal scheduling")
    return ", ".join(done) if done else "normal scheduling"


#: sched_setattr / sched_getattr system call numbers by machine (Linux)
_SCHED_ATTR_SYSCALLS = {"x86_64": (314, 315), "aarch64": (274, 275), "riscv64": (274, 275)}


class _SchedAttr(ctypes.Structure):
    """struct sched_attr, its first version (48 bytes)."""

    _fields_ = [("size", ctypes.c_uint32), ("policy", ctypes.c_uint32), ("flags", ctypes.c_uint64),
                ("nice", ctypes.c_int32), ("priority", ctypes.c_uint32), ("runtime", ctypes.c_uint64),
                ("deadline", ctypes.c_uint64), ("period", ctypes.c_uint64)]


def _sched_attr_syscalls() -> tuple[int, int]:
    import platform

    calls = _SCHED_ATTR_SYSCALLS.get(platform.machine())
    if calls is None:
        raise OSError(f"sched_setattr: unknown system call number on {platform.machine()}")
    return calls


def _syscall(number: int, name: str, *args) -> None:
    if ctypes.CDLL(None, use_errno=True).syscall(number, *args) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"{name}: {os.strerror(err)}")


def _sched_getattr(tid: int) -> _SchedAttr:
    attr = _SchedAttr()
    _syscall(_sched_attr_syscalls()[1], "sched_getattr", int(tid), ctypes.byref(attr), ctypes.sizeof(attr), 0)
    return attr


def time_slice_us(tid: int = 0) -> int:
    """The EEVDF time slice thread ``tid`` (0: the caller) runs with [us] (sched_attr.sched_runtime)."""
    return int(_sched_getattr(tid).runtime) // 1000


def set_time_slice(tid: int, slice_us: int) -> None:
    """Ask the kernel's EEVDF scheduler (Linux >= 6.12) for a time slice of ``slice_us`` for thread
    ``tid`` (0: the caller) under SCHED_OTHER: sched_attr.sched_runtime, no privilege needed. A
    woken thread with a shorter slice than the running one may preempt it, so a 1 kHz loop need
    not wait for the whole slice of a CPU-bound process (bench/bench_time_slice.py measures it).
    Threads under another policy are left alone; older kernels ignore the value.
    Raises OSError where the call is unavailable or refused."""
    attr = _sched_getattr(tid)
    if attr.policy != os.SCHED_OTHER:
        return
    attr.size, attr.flags, attr.runtime = ctypes.sizeof(attr), 0, int(slice_us) * 1000
    _syscall(_sched_attr_syscalls()[0], "sched_setattr", int(tid), ctypes.byref(attr), 0)


def _live_tids() -> set[int]:
    import os

    return {int(t) for t in os.listdir("/proc/self/task")}


def _foreground_tids() -> list[int]:
    return sorted(_live_tids() - _BACKGROUND_TIDS)


def single_threaded_blas() -> int:
    """Limit every OpenBLAS loaded in this process to one thread; returns how many libraries were
    limited. A 1 kHz node gains nothing from BLAS threads on its small matrices, and under
    SCHED_FIFO they are harmful: the loop thread busy-waits for BLAS workers that run at a lower
    priority on the same CPU (stalls of hundreds of ms were measured). Also set by the launcher as
    OPENBLAS_NUM_THREADS=1; this covers processes started otherwise (e.g. by `ros2 launch`)."""
    import ctypes

    done = 0
    try:
        paths = {ln.split()[-1] for ln in open("/proc/self/maps") if "openblas" in ln.lower() and ".so" in ln}
    except OSError:
        return 0
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads64_", "openblas_set_num_threads"):
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(ctypes.c_int(1))
                done += 1
                break
    return done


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
        single_threaded_blas()
        freeze_heap()
        executor = make_executor()
        executor.add_node(node)
        configure_scheduling(node)      # after the executor exists: its threads get the policy too
        spin(executor, spin_loop_of([node]), done=lambda: bool(getattr(node, "finalized", False)))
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
