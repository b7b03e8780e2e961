"""A stand-in for ros2cli on platforms without it (ROS 2 from PyPI wheels).

Each verb keeps the real ros2cli (Jazzy) flag names, meanings and output layout; a real flag this
fallback does not implement is refused by name ("<flag> is not supported by the CORHDA fallback",
exit code 2), never ignored:
  ros2 run [--prefix PREFIX] <package> <executable> [args...] [--ros-args ...]
  ros2 bag record|play|info|reindex ...        (corhda_bag.bag)
  ros2 topic list|echo|hz|info ...             ros2 node list
  ros2 param list|get|set ...                  (the nodes' rcl_interfaces parameter services)
  ros2 interface show <type>                   (the .msg/.srv text from share/<pkg>/)
  ros2 launch <file> | <package> <file>       (refused: the command that runs its graph here)
  ros2 pkg prefix <package>

Where the real ros2cli is installed it shadows this (tools/setup.sh only writes the `ros2`
wrapper when `import ros2cli` fails). Having no daemon, the graph verbs wait for discovery to
complete and settle (settle_graph) rather than for --spin-time alone. `ros2 bag record|play` keep
rosbag2's defaults where `corhda bag` differs (bag_parser).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import shlex
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from corhda_bag.bag import refuse_flags, run_parser, unsupported
from corhda_launch.ament_lookup import (  # shared with the launcher
    PackageLookupError,
    package_prefix,
    resolve_executable,
)
from corhda_ros.signal_flag import SignalFlag

USAGE = """usage: ros2 <verb> ...
  run [--prefix PREFIX] <package> <executable> [args...] [--ros-args ...]
  bag {record,play,info,reindex} ...
  topic {list,echo,hz,info} ...
  node list
  param {list,get,set} ...
  interface show <type>
  launch <file> | <package> <file>   (refused, naming the command that runs it here)
  pkg prefix <package>
(CORHDA fallback for ros2cli: only these verbs exist here)"""

NODE_NAME_PREFIX = "_ros2cli"          # ros2cli's own prefix: its nodes are hidden
DEFAULT_SPIN_TIME = 0.5                # ros2cli.node.direct.DEFAULT_TIMEOUT
# Without ros2cli's daemon (a long-lived node that has seen the graph), a fixed spin time misses
# participants still being discovered on a busy machine (1 `ros2 node list` in 5 came back empty).
# After --spin-time the CLI node goes on spinning until the graph it sees is complete and settled:
# - every DDS participant of the domain on this machine seen: as many participants (GUID prefixes of
#   the endpoints; every rclpy node has a /parameter_events publisher) as RTPS metatraffic unicast
#   ports are bound here for the domain (the RTPS well-known port mapping: 7400 + 250 d + 10 + 2 i;
#   discovery is localhost-only here), where /proc/net/udp tells;
# - every endpoint's node known (one whose participant has not sent its node list yet shows as
#   UNKNOWN_NODE);
# - nothing changed for GRAPH_SETTLE_S; at most GRAPH_MAX_S (then: what is there by then).
GRAPH_SETTLE_S = 0.5
GRAPH_MAX_S = 15.0
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"   # rmw_dds_common's name for such an endpoint's node
RTPS_PORT_BASE, RTPS_DOMAIN_GAIN, RTPS_PARTICIPANT_GAIN, RTPS_META_UNICAST = 7400, 250, 2, 10


class Ros2FallbackError(RuntimeError):
    """A verb's own failure (a bad interface name). A package or executable not found is
    ament_lookup.PackageLookupError (package_prefix, resolve_executable are imported from there)."""


# --------------------------------------------------------------------------- run / pkg

def cmd_run(argv: list[str]) -> int:
    prefix_cmd: list[str] = []
    if argv and argv[0].startswith("--prefix"):
        if "=" in argv[0]:
            prefix_cmd = shlex.split(argv[0].split("=", 1)[1])
            argv = argv[1:]
        elif len(argv) > 1:
            prefix_cmd = shlex.split(argv[1])
            argv = argv[2:]
    if len(argv) < 2:
        print("usage: ros2 run [--prefix PREFIX] <package> <executable> [args...] [--ros-args ...]",
              file=sys.stderr)
        return 2
    package, executable, rest = argv[0], argv[1], argv[2:]
    try:
        exe = resolve_executable(package, executable)
    except PackageLookupError as exc:
        print(f"ros2 run: {exc}", file=sys.stderr)
        return 1
    cmd = [*prefix_cmd, str(exe), *rest]
    sys.stdout.flush()
    sys.stderr.flush()
    os.execvp(cmd[0], cmd)
    return 0  # pragma: no cover


# --------------------------------------------------------------------------- the CLI node

def _add_node_arguments(parser: argparse.ArgumentParser) -> None:
    """ros2cli's NodeStrategy/DirectNode arguments (no daemon here: --no-daemon is what happens)."""
    parser.add_argument("--spin-time", type=float, default=DEFAULT_SPIN_TIME,
                        help="Spin time in seconds to wait for discovery (default %(default)s; here at "
                             "least that, then until the graph has settled)")
    parser.add_argument("-s", "--use-sim-time", action="store_true", help="Enable ROS simulation time")
    parser.add_argument("--no-daemon", action="store_true",
                        help="Do not spawn nor use an already running daemon (this fallback has none)")


def local_participants(domain_id: int, proc_net: Sequence[str] = ("/proc/net/udp", "/proc/net/udp6")) -> int | None:
    """DDS participants of `domain_id` on this machine: bound RTPS metatraffic unicast ports (each
    participant binds its own, 7400 + 250 d + 10 + 2 i). None where no /proc/net/udp is readable."""
    base = RTPS_PORT_BASE + RTPS_DOMAIN_GAIN * domain_id + RTPS_META_UNICAST
    ports: set[int] = set()
    readable = False
    for path in proc_net:
        try:
            lines = Path(path).read_text().splitlines()[1:]
        except OSError:
            continue
        readable = True
        for ln in lines:
            fields = ln.split()
            if len(fields) > 1 and ":" in fields[1]:
                port = int(fields[1].rsplit(":", 1)[1], 16)
                if base <= port < base + RTPS_DOMAIN_GAIN - RTPS_META_UNICAST and \
                        (port - base) % RTPS_PARTICIPANT_GAIN == 0:
                    ports.add(port)
    return len(ports) if readable else None


def graph_snapshot(node, expected_participants: int | None = None) -> tuple:
    """What the node sees of the graph: nodes, topics, services (with types), and how much is still
    pending: endpoints whose node is not known yet plus participants not seen yet (of
    `expected_participants`, this one included)."""
    topics = sorted((n, tuple(t)) for n, t in node.get_topic_names_and_types())
    unknown = 0
    prefixes: set[bytes] = set()
    for n, _t in topics:
        for info in (*node.get_publishers_info_by_topic(n), *node.get_subscriptions_info_by_topic(n)):
            unknown += info.node_name == UNKNOWN_NODE
            prefixes.add(bytes(info.endpoint_gid[:12]))          # the GUID prefix: its participant
    missing = max(0, expected_participants - len(prefixes)) if expected_participants is not None else 0
    return (tuple(sorted(node.get_node_names_and_namespaces())), tuple(topics),
            tuple(sorted((n, tuple(t)) for n, t in node.get_service_names_and_types())), unknown + missing)


def settle_graph(spin_once, snapshot, min_s: float, settle_s: float = GRAPH_SETTLE_S,
                 max_s: float = GRAPH_MAX_S, clock=time.monotonic) -> bool:
    """Spin for `min_s`, then until `snapshot()` (its last item: what is still pending) has been
    unchanged, with nothing pending, for `settle_s`; True if it settled within `max(max_s, min_s)`."""
    t0 = clock()
    t_min, t_max = t0 + max(0.0, min_s), t0 + max(max_s, min_s)
    last, since = None, t0
    while True:
        now = clock()
        snap = snapshot()
        if snap != last:
            last, since = snap, now
        elif now >= t_min and now - since >= settle_s and not snap[-1]:
            return True
        if now >= t_max:
            return False
        spin_once(max(0.0, min(0.05, (t_min if now < t_min else t_max) - now)))


@contextlib.contextmanager
def cli_node(args: argparse.Namespace, name: str = "direct") -> Iterator[Any]:
    """A hidden rclpy node on its own context (ROS_DOMAIN_ID from the environment) that has spun
    `--spin-time` seconds for discovery, like ros2cli's DirectNode, and then until the graph has
    settled (settle_graph: there is no daemon here that would already know it)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    ctx = Context()
    rclpy.init(args=[], context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if getattr(args, "use_sim_time", False) \
            else []
        node = rclpy.create_node(f"{NODE_NAME_PREFIX}_{name}_{os.getpid()}", context=ctx,
                                 parameter_overrides=overrides, start_parameter_services=False,
                                 enable_rosout=False)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        node.cli_executor = ex
        domain = ctx.get_domain_id()

        def snapshot() -> tuple:
            return graph_snapshot(node, local_participants(domain))   # re-read: participants come and go

        settle_graph(lambda t: ex.spin_once(timeout_sec=t), snapshot, float(getattr(args, "spin_time",
                                                                                    DEFAULT_SPIN_TIME)))
        yield node
    finally:
        # the executor first: collected after the context's shutdown, its guard condition printed an
        # "Exception ignored ... InvalidHandle" traceback on stderr
        if node is not None:
            with contextlib.suppress(Exception):
                node.cli_executor.shutdown()
            with contextlib.suppress(Exception):
                node.destroy_node()
        with contextlib.suppress(Exception):
            rclpy.shutdown(context=ctx)


def _is_hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/") if part)


def _topics(node, include_hidden: bool) -> list[tuple[str, list[str]]]:
    return [(n, t) for n, t in node.get_topic_names_and_types() if include_hidden or not _is_hidden(n)]


@contextlib.contextmanager
def _stop_on_signals() -> Iterator[SignalFlag]:
    stop = SignalFlag()
    old = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, stop.set)
    try:
        yield stop
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _fail(text: str) -> int:
    """ros2cli prints what a verb's main() returns on stderr and exits 1."""
    print(text, file=sys.stderr)
    return 1


def _message_class(msgtype: str):
    from corhda_bag.bag import BagError, ros_message_class

    try:
        return ros_message_class(msgtype)
    except BagError:
        return None


# --------------------------------------------------------------------------- message -> YAML

def _plain_value(value: Any, truncate: int | None, no_arr: bool, no_str: bool) -> Any:
    """rosidl_runtime_py.convert._convert_value: bytes/str/sequences truncated with '...'."""
    import array

    import numpy as np

    if isinstance(value, bytes):
        text = "".join(chr(c) for c in value)
        return text[:truncate] + "..." if truncate is not None and len(value) > truncate else text
    if isinstance(value, str):
        return value[:truncate] + "..." if truncate is not None and len(value) > truncate else value
    if isinstance(value, (array.array, np.ndarray, list, tuple)):
        seq = list(value)
        cut = truncate is not None and len(seq) > truncate
        out = [_plain_value(v, truncate, no_arr, no_str) for v in (seq[:truncate] if cut else seq)]
        return out + ["..."] if cut else out
    if isinstance(value, np.generic):
        return value.item()
    if hasattr(value, "get_fields_and_field_types"):
        return message_to_ordereddict(value, truncate, no_arr, no_str)
    return value


def message_to_ordereddict(msg, truncate: int | None = 128, no_arr: bool = False, no_str: bool = False):
    from collections import OrderedDict

    out = OrderedDict()
    for name, ftype in msg.get_fields_and_field_types().items():
        is_seq = ftype.startswith("sequence<") or ftype.endswith("]")
        if no_arr and is_seq:
            continue
        if no_str and ("string" in ftype) and not is_seq:
            continue
        out[name] = _plain_value(getattr(msg, name), truncate, no_arr, no_str)
    return out


def message_to_yaml(msg, truncate: int | None = 128, no_arr: bool = False, no_str: bool = False,
                    flow_style: bool = False) -> str:
    """YAML of a message as `ros2 topic echo` prints it (rosidl_runtime_py.message_to_yaml)."""
    from collections import OrderedDict

    import yaml

    class Dumper(yaml.Dumper):
        pass

    Dumper.add_representer(OrderedDict, lambda d, data: yaml.nodes.MappingNode(
        "tag:yaml.org,2002:map", [(d.represent_data(k), d.represent_data(v)) for k, v in data.items()]))
    return yaml.dump(message_to_ordereddict(msg, truncate, no_arr, no_str), Dumper=Dumper, allow_unicode=True,
                     width=sys.maxsize, default_flow_style=flow_style)


# --------------------------------------------------------------------------- ros2 topic

def _echo_qos(node, topic: str):
    """ros2cli's choose_qos: the sensor_data profile, made reliable / transient local when every
    publisher offers it."""
    from rclpy.qos import DurabilityPolicy, QoSPresetProfiles, ReliabilityPolicy

    qos = QoSPresetProfiles.get_from_short_key("sensor_data")
    infos = node.get_publishers_info_by_topic(topic)
    if infos:
        qos.reliability = (ReliabilityPolicy.RELIABLE if all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                                                             for i in infos) else ReliabilityPolicy.BEST_EFFORT)
        qos.durability = (DurabilityPolicy.TRANSIENT_LOCAL
                          if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
                          else DurabilityPolicy.VOLATILE)
    return qos


def _topic_type(node, topic: str, given: str | None, stop: threading.Event, t_end: float | None) -> str | None:
    """The topic's type: given, or from the graph. Without a daemon the graph fills in as discovery
    goes, so this waits for the topic (until Ctrl-C or `t_end`), warning once as ros2cli does."""
    if given:
        return given
    warned = False
    while not stop.is_set() and (t_end is None or time.monotonic() < t_end):
        types = dict(node.get_topic_names_and_types()).get(topic)
        if types:
            return types[0]
        if not warned:
            print(f"WARNING: topic [{topic}] does not appear to be published yet", file=sys.stderr, flush=True)
            warned = True
        node.cli_executor.spin_once(timeout_sec=0.05)
    return None


def cmd_topic_list(args: argparse.Namespace) -> int:
    with cli_node(args) as node:
        topics = _topics(node, args.include_hidden_topics)
        counts = {n: (node.count_publishers(n), node.count_subscribers(n)) for n, _ in topics} if args.verbose else {}
    if args.count_topics:
        print(len(topics))
    elif topics and args.verbose:
        for pub in (True, False):
            text = ("Published" if pub else "Subscribed") + " topics:\n"
            for n, types in topics:
                c = counts[n][0 if pub else 1]
                if c:
                    text += (f" * {n} [{', '.join(types)}] {c} {'publisher' if pub else 'subscriber'}"
                             f"{'s' if c > 1 else ''}\n")
            print(text)
    else:
        for n, types in topics:
            print(f"{n} [{', '.join(types)}]" if args.show_types else n)
    return 0


def cmd_topic_echo(args: argparse.Namespace) -> int:
    if args.field is not None and not [f for f in args.field.split(".") if f]:
        return _fail(f"Invalid field value '{args.field}'")
    with cli_node(args, "echo") as node, _stop_on_signals() as stop:
        t_end = None if args.timeout is None else time.monotonic() + args.timeout
        msgtype = _topic_type(node, args.topic_name, args.message_type, stop, t_end)
        if msgtype is None:
            return _fail("Could not determine the type for the passed topic") if not stop.is_set() else 0
        cls = _message_class(msgtype)
        if cls is None:
            return _fail("The passed message type is invalid")
        field = [f for f in (args.field or "").split(".") if f]
        truncate = None if args.full_length else args.truncate_length
        done = threading.Event()
        errors: list[str] = []

        def on_msg(msg) -> None:
            sub = msg
            for f in field:
                if not hasattr(sub, f):
                    errors.append(f"Invalid field '{'.'.join(field)}': '{type(sub).__name__}' object has no "
                                  f"attribute '{f}'")
                    done.set()
                    return
                sub = getattr(sub, f)
            if hasattr(sub, "get_fields_and_field_types"):
                text = message_to_yaml(sub, truncate, args.no_arr, args.no_str, args.flow_style)
            else:                       # ros2topic echo prints a non-message field as Python prints it
                text = f"{sub}\n"
            sys.stdout.write(text + "---\n")
            sys.stdout.flush()
            if args.once:
                done.set()

        node.create_subscription(cls, args.topic_name, on_msg, _echo_qos(node, args.topic_name))
        while not (done.is_set() or stop.is_set()) and (t_end is None or time.monotonic() < t_end):
            node.cli_executor.spin_once(timeout_sec=0.05)
    return _fail(errors[0]) if errors else 0


class TopicHz:
    """ros2topic's ROSTopicHz for one topic: receive times in a window, printed once a second."""

    def __init__(self, window: int) -> None:
        self.window = window
        self.times: list[int] = []
        self.msg_t0 = -1
        self.msg_tn = 0
        self.last_printed_tn = 0

    def on_message(self, now_ns: int) -> None:
        if now_ns == 0:
            return
        if self.msg_t0 < 0 or self.msg_t0 > now_ns:
            self.msg_t0, self.msg_tn, self.times = now_ns, now_ns, []
            return
        self.times.append(now_ns - self.msg_tn)
        self.msg_tn = now_ns
        if len(self.times) > self.window:
            self.times.pop(0)

    def get_hz(self) -> tuple[float, float, float, float, int] | None:
        if not self.times:
            return None
        if self.last_printed_tn == 0:
            self.last_printed_tn = self.msg_tn
            return None
        if self.msg_tn < self.last_printed_tn + 1e9:
            return None
        n = len(self.times)
        mean = sum(self.times) / n
        rate = 1.0 / mean if mean > 0.0 else 0.0
        std_dev = math.sqrt(sum((x - mean) ** 2 for x in self.times) / n)
        self.last_printed_tn = self.msg_tn
        return rate, min(self.times), max(self.times), std_dev, n

    def text(self) -> str | None:
        r = self.get_hz()
        if r is None:
            return None
        rate, lo, hi, sd, n = r
        return (f"average rate: {rate * 1e9:.3f}\n\tmin: {lo * 1e-9:.3f}s max: {hi * 1e-9:.3f}s "
                f"std dev: {sd * 1e-9:.5f}s window: {n}")


def cmd_topic_hz(args: argparse.Namespace) -> int:
    with cli_node(args, "hz") as node, _stop_on_signals() as stop:
        msgtype = _topic_type(node, args.topic_name, None, stop, None)
        if msgtype is None:
            return 0
        cls = _message_class(msgtype)
        if cls is None:
            return _fail(f"The message type '{msgtype}' is invalid")
        hz = TopicHz(args.window_size)
        clock = node.get_clock()

        def on_msg(_raw) -> None:
            hz.on_message(time.time_ns() if args.wall_time else clock.now().nanoseconds)

        from rclpy.qos import qos_profile_sensor_data

        node.create_subscription(cls, args.topic_name, on_msg, qos_profile_sensor_data, raw=True)
        next_print = time.monotonic() + 1.0
        while not stop.is_set():
            node.cli_executor.spin_once(timeout_sec=0.05)
            if time.monotonic() >= next_print:
                next_print += 1.0
                line = hz.text()
                if line:
                    print(line, flush=True)
    return 0


def _endpoint_text(info) -> str:
    """rclpy's TopicEndpointInfo as ros2cli prints it (`print(info)`)."""
    return str(info)


def cmd_topic_info(args: argparse.Namespace) -> int:
    with cli_node(args) as node:
        types = dict(_topics(node, True)).get(args.topic_name)
        if types is None:
            return _fail(f"Unknown topic '{args.topic_name}'")
        end = "\n\n" if args.verbose else "\n"
        print(f"Type: {types[0] if len(types) == 1 else types}", end=end)
        print(f"Publisher count: {node.count_publishers(args.topic_name)}", end=end)
        if args.verbose:
            for info in node.get_publishers_info_by_topic(args.topic_name):
                print(_endpoint_text(info), end=end)
        print(f"Subscription count: {node.count_subscribers(args.topic_name)}", end=end)
        if args.verbose:
            for info in node.get_subscriptions_info_by_topic(args.topic_name):
                print(_endpoint_text(info), end=end)
    return 0


# --------------------------------------------------------------------------- ros2 node

def _node_names(node, include_hidden: bool) -> list[str]:
    out = []
    for name, ns in node.get_node_names_and_namespaces():
        full = ns.rstrip("/") + "/" + name
        if include_hidden or not _is_hidden(full):
            out.append(full)
    return out


def cmd_node_list(args: argparse.Namespace) -> int:
    with cli_node(args) as node:
        names = sorted(_node_names(node, args.all))
    if args.count_nodes:
        print(len(names))
    elif names:
        if len(set(names)) != len(names):
            print("WARNING: Be aware that there are nodes in the graph that share an exact name, which can have "
                  "unintended side effects.", file=sys.stderr)
        print(*names, sep="\n")
    return 0


# --------------------------------------------------------------------------- ros2 param

def _absolute(node_name: str) -> str:
    return node_name if node_name.startswith("/") else "/" + node_name


def _wait_for_node(node, name: str, include_hidden: bool, timeout_s: float) -> bool:
    t_end = time.monotonic() + timeout_s
    while True:
        if name in _node_names(node, include_hidden):
            return True
        if time.monotonic() >= t_end:
            return False
        node.cli_executor.spin_once(timeout_sec=0.05)


def _call(node, srv_type, service: str, request, timeout_s: float = 5.0):
    """Call a service from the CLI node; None when it is not available within `timeout_s`."""
    client = node.create_client(srv_type, service)
    try:
        if not client.wait_for_service(timeout_sec=timeout_s):
            return None
        future = client.call_async(request)
        t_end = time.monotonic() + timeout_s
        while not future.done() and time.monotonic() < t_end:
            node.cli_executor.spin_once(timeout_sec=0.05)
        return future.result() if future.done() else None
    finally:
        node.destroy_client(client)


_TYPE_NAMES = {1: "boolean", 2: "integer", 3: "double", 4: "string", 5: "byte array", 6: "boolean array",
               7: "integer array", 8: "double array", 9: "string array", 0: "not set"}


def cmd_param_list(args: argparse.Namespace) -> int:
    from rcl_interfaces.srv import DescribeParameters, ListParameters

    with cli_node(args, "param") as node:
        names = _node_names(node, args.include_hidden_nodes)
        if args.node_name:
            want = _absolute(args.node_name)
            if not _wait_for_node(node, want, args.include_hidden_nodes, args.timeout):
                return _fail("Node not found")
            names = [want]
        regex = re.compile(args.filter) if args.filter else None
        for full in sorted(names):
            req = ListParameters.Request()
            req.prefixes = list(args.param_prefixes)
            resp = _call(node, ListParameters, f"{full}/list_parameters", req)
            if resp is None:
                print(f"Wait for service timed out waiting for parameter services for node {full}")
                continue
            params = sorted(resp.result.names)
            if regex is not None:
                params = [p for p in params if regex.match(p)]
            if not args.node_name and params:
                print(f"{full}:")
            types = {}
            if args.param_type and params:
                d = DescribeParameters.Request()
                d.names = params
                dresp = _call(node, DescribeParameters, f"{full}/describe_parameters", d)
                types = {x.name: _TYPE_NAMES.get(x.type, str(x.type)) for x in (dresp.descriptors if dresp else [])}
            for p in params:
                print(f"  {p} (type: {types.get(p, 'unknown')})" if args.param_type else f"  {p}")
    return 0


def _value_label(v) -> tuple[str, Any] | None:
    """ros2param get's label and value for an rcl_interfaces ParameterValue."""
    table = {1: ("Boolean value is:", v.bool_value), 2: ("Integer value is:", v.integer_value),
             3: ("Double value is:", v.double_value), 4: ("String value is:", v.string_value),
             5: ("Byte values are:", list(v.byte_array_value)), 6: ("Boolean values are:", list(v.bool_array_value)),
             7: ("Integer values are:", list(v.integer_array_value)),
             8: ("Double values are:", list(v.double_array_value)),
             9: ("String values are:", list(v.string_array_value)), 0: ("Parameter not set.", None)}
    return table.get(v.type)


def cmd_param_get(args: argparse.Namespace) -> int:
    from rcl_interfaces.srv import GetParameters

    with cli_node(args, "param") as node:
        full = _absolute(args.node_name)
        if not _wait_for_node(node, full, args.include_hidden_nodes, args.timeout):
            return _fail("Node not found")
        req = GetParameters.Request()
        req.names = [args.parameter_name]
        resp = _call(node, GetParameters, f"{full}/get_parameters", req)
    if resp is None:
        return _fail(f"Wait for service timed out waiting for parameter services for node {full}")
    if not resp.values:
        return _fail("Parameter not set")
    got = _value_label(resp.values[0])
    if got is None:
        return _fail(f"Unknown parameter type '{resp.values[0].type}'")
    label, value = got
    if args.hide_type:
        print(value)
    elif value is None:
        print(label)
    else:
        print(label, value)
    return 0


def cmd_param_set(args: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import get_parameter_value

    with cli_node(args, "param") as node:
        full = _absolute(args.node_name)
        if not _wait_for_node(node, full, args.include_hidden_nodes, args.timeout):
            return _fail("Node not found")
        p = Parameter()
        p.name = args.parameter_name
        p.value = get_parameter_value(string_value=args.value)
        req = SetParameters.Request()
        req.parameters = [p]
        resp = _call(node, SetParameters, f"{full}/set_parameters", req)
    if resp is None:
        return _fail(f"Wait for service timed out waiting for parameter services for node {full}")
    result = resp.results[0]
    if result.successful:
        print("Set parameter successful" + (f": {result.reason}" if result.reason else ""))
        return 0
    print("Setting parameter failed" + (f": {result.reason}" if result.reason else ""), file=sys.stderr)
    return 0              # ros2param set reports the failure on stderr and exits 0


# --------------------------------------------------------------------------- ros2 bag

# rosbag2's ros2bag record refuses a command line that names nothing to record (record.py,
# check_necessary_argument); `corhda bag record` keeps its default contract topics
RECORD_NOTHING = ("[ERROR] [ros2bag]: Need to specify at least one option out of --all, --all-topics, "
                  "--all-services, --services, --topics, --topic-types or --regex")


def bag_parser() -> argparse.ArgumentParser:
    """corhda_bag.bag's record|play|info|reindex parser with rosbag2's defaults where the CORHDA
    tools differ: record needs topics or --all, play starts at once (no --wait-for-subscribers)."""
    from corhda_bag.bag import add_bag_verbs

    parser = argparse.ArgumentParser(prog="ros2 bag", description="rosbag2 verbs (CORHDA fallback on rosbags)")
    add_bag_verbs(parser)
    verbs = parser._subparsers._group_actions[0].choices
    record, play = verbs["record"], verbs["play"]
    record_handler = record.get_default("handler")

    def record_something(args: argparse.Namespace) -> int:
        if not (args.all or args.all_topics or args.topics or args.topics_positional):
            return _fail(RECORD_NOTHING)
        return record_handler(args)

    record.set_defaults(handler=record_something)
    for action in record._actions:
        if action.dest == "topics":
            action.help = "Space-delimited list of topics to record."
    play.set_defaults(wait_for_subscribers=0.0)
    for action in play._actions:
        if action.dest == "wait_for_subscribers":
            action.help = ("wait up to S seconds for every topic to have a subscriber (a CORHDA addition; "
                           "default 0: rosbag2 plays at once)")
    return parser


def cmd_bag(argv: list[str]) -> int:
    from corhda_bag.bag import ros2_bag_main

    if argv and argv[0] in ("record", "play"):
        return run_parser(bag_parser(), argv)
    return ros2_bag_main(argv)


# --------------------------------------------------------------------------- ros2 interface

def interface_path(identifier: str) -> Path:
    """share/<pkg>/<msg|srv|action>/<Name>.<ext> through the ament index (rosidl_runtime_py's rule)."""
    parts = identifier.split("/")
    if len(parts) != 3:
        raise Ros2FallbackError(f"Invalid name '{identifier}'. Expected three parts separated by '/'")
    pkg, kind, name = parts
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        share = Path(get_package_share_directory(pkg))
    except (PackageNotFoundError, ValueError, LookupError):
        raise Ros2FallbackError(f"Unknown package '{pkg}'") from None
    path = share / kind / f"{name}.{kind}"
    if not path.is_file():
        raise Ros2FallbackError(f"Could not find the interface '{path}'")
    return path


def interface_lines(identifier: str, show_comments: bool, nested_comments: bool, indent: int = 0) -> list[str]:
    """ros2interface show: the file's lines (comments and blank lines only with `show_comments`), every
    nested message expanded below its field, one tab deeper (rosidl_adapter parses each line)."""
    from rosidl_adapter.parser import (
        ACTION_REQUEST_RESPONSE_SEPARATOR,
        SERVICE_REQUEST_RESPONSE_SEPARATOR,
        parse_message_string,
    )

    pkg, _, name = identifier.split("/")
    out: list[str] = []
    for raw in interface_path(identifier).read_text().splitlines():
        text = raw.rstrip()
        spec = None
        if text not in (SERVICE_REQUEST_RESPONSE_SEPARATOR, ACTION_REQUEST_RESPONSE_SEPARATOR):
            spec = parse_message_string(pkg_name=pkg, msg_name=name, message_string=text)
        field = spec.fields[0] if spec is not None and spec.fields else None
        const = spec.constants[0] if spec is not None and spec.constants else None
        if not show_comments:
            if not text or (spec is not None and spec.annotations.get("comment")):
                continue
            trailing = (field.annotations.get("comment") if field is not None else None) or \
                       (const.annotations.get("comment") if const is not None else None)
            if trailing:                 # cut at the '#' that opens the trailing comment
                start = text.rfind(trailing[0])
                text = text[:text.rfind("#", 0, start)].rstrip()
        out.append("\t" * indent + text if text else "")
        if field is not None and "/" in str(field.type):
            nested = str(field.type)
            if field.type.is_array:
                nested = nested[:nested.find("[")]
            out += interface_lines(nested.replace("/", "/msg/"), nested_comments, nested_comments, indent + 1)
    return out


def cmd_interface_show(args: argparse.Namespace) -> int:
    ident = args.type
    if ident == "-":
        ident = sys.stdin.readline().strip()
    try:
        lines = interface_lines(ident, not args.no_comments, args.all_comments)
    except Ros2FallbackError as exc:
        return _fail(str(exc))
    except Exception as exc:  # noqa: BLE001 - a .msg rosidl_adapter cannot parse
        return _fail(f"cannot parse '{ident}': {exc}")
    print("\n".join(lines))
    return 0


# --------------------------------------------------------------------------- ros2 launch

# corhda_bringup's launch files (launch_ros is not on PyPI) and the command that runs their graph here
LAUNCH_EQUIVALENTS = {
    "demo.launch.py": "corhda launch scenarios/demo.yaml [--namespace NS] (the same nodes and params files)",
}


def launch_equivalent(path: Path) -> str:
    """What to run instead of a Python/XML launch file here (one clause for the refusal)."""
    if path.name in LAUNCH_EQUIVALENTS:
        return f"run its graph with: {LAUNCH_EQUIVALENTS[path.name]}"
    return ("a CORHDA graph runs with: corhda launch SCENARIO.yaml (scenarios/demo.yaml is demo.launch.py's "
            "graph)")


def is_scenario(path: Path) -> bool:
    """A CORHDA scenario YAML (a mapping with ``nodes:``), not a launch_yaml file (``launch:``)."""
    import yaml

    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError):
        return False
    return isinstance(raw, dict) and "nodes" in raw and "launch" not in raw


def cmd_launch(args: argparse.Namespace) -> int:
    """Refuse every file with one line naming the command that runs its graph here: launch_ros is not
    on PyPI, and a scenario YAML is not a launch file (a real ros2cli would read it as launch_yaml)."""
    if args.launch_file_name and Path(args.package_name).is_file():   # `ros2 launch FILE args...`
        args.launch_arguments = [args.launch_file_name, *args.launch_arguments]
        args.launch_file_name = None
    if args.launch_file_name:
        try:
            path = package_prefix(args.package_name) / "share" / args.package_name / args.launch_file_name
        except PackageLookupError as exc:
            return _fail(f"ros2 launch: {exc}")
        if not path.is_file():
            matches = sorted((path.parent).rglob(args.launch_file_name)) if path.parent.is_dir() else []
            if len(matches) != 1:
                return _fail(f"ros2 launch: file '{args.launch_file_name}' was not found in the share directory "
                             f"of package '{args.package_name}'")
            path = matches[0]
    else:
        path = Path(args.package_name)
        if not path.is_file():
            return _fail(f"ros2 launch: file '{path}' not found (the CORHDA fallback takes a file, or a package "
                         "and a file in its share directory)")
    if path.suffix in (".yaml", ".yml") and is_scenario(path):
        print(f"ros2 launch: {path} is a CORHDA scenario, not a launch file (ros2 launch would read it as "
              f"launch_yaml): run it with: corhda launch {shlex.quote(str(path))}", file=sys.stderr)
        return 2
    if args.launch_arguments:
        print(f"ros2 launch: {unsupported('launch arguments (' + ' '.join(args.launch_arguments) + ')')}",
              file=sys.stderr)
        return 2
    kind = "launch_yaml" if path.suffix in (".yaml", ".yml") else "Python/XML"
    print(f"ros2 launch: {unsupported(f'the launch file {path} ({kind})')}; {launch_equivalent(path)}",
          file=sys.stderr)
    return 2


# --------------------------------------------------------------------------- parsers

def _nonneg_int(text: str) -> int:
    v = int(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def _pos_float(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return v


def _pos_int(text: str) -> int:
    v = int(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {v}")
    return v


_QOS_FLAGS = ((("--qos-profile",), True), (("--qos-depth",), True), (("--qos-history",), True),
              (("--qos-reliability",), True), (("--qos-durability",), True), (("--qos-liveliness",), True),
              (("--qos-liveliness-lease-duration-seconds",), True))


def topic_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ros2 topic", description="Various topic related sub-commands")
    verbs = parser.add_subparsers(dest="verb", metavar="{list,echo,hz,info}")
    verbs.required = True
    p = verbs.add_parser("list", help="Output a list of available topics")
    _add_node_arguments(p)
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the topic type")
    p.add_argument("-c", "--count-topics", action="store_true", help="Only display the number of topics discovered")
    p.add_argument("--include-hidden-topics", action="store_true", help="Consider hidden topics as well")
    p.add_argument("-v", "--verbose", action="store_true", help="List full details about each topic")
    p.set_defaults(handler=cmd_topic_list)
    p = verbs.add_parser("echo", help="Output messages from a topic")
    _add_node_arguments(p)
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("message_type", nargs="?", help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    p.add_argument("--field", default=None, help="Echo a selected field of a message. Use '.' to select sub-fields.")
    p.add_argument("--full-length", "-f", action="store_true", help="Output all elements for arrays, bytes, strings")
    p.add_argument("--truncate-length", "-l", type=_nonneg_int, default=128,
                   help="The length to truncate arrays, bytes, and string to (default: %(default)s)")
    p.add_argument("--no-arr", action="store_true", help="Don't print array fields of messages")
    p.add_argument("--no-str", action="store_true", help="Don't print string fields of messages")
    p.add_argument("--flow-style", action="store_true", help="Print collections in the flow style")
    p.add_argument("--once", action="store_true", help="Print the first message received and then exit.")
    p.add_argument("--timeout", type=_pos_float, default=None, metavar="N",
                   help="Set a timeout in seconds for waiting")
    p.add_argument("--include-hidden-topics", action="store_true", help="Consider hidden topics as well")
    refuse_flags(p, (*_QOS_FLAGS, (("--csv",), False), (("--raw",), False), (("--filter",), True),
                     (("--include-message-info", "-i"), False), (("--no-lost-messages",), False)))
    p.set_defaults(handler=cmd_topic_echo)
    p = verbs.add_parser("hz", help="Print the average publishing rate to screen")
    _add_node_arguments(p)
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("--window", "-w", dest="window_size", type=_pos_int, default=10000,
                   help="window size, in # of messages, for calculating rate (default: %(default)s)")
    p.add_argument("--wall-time", action="store_true",
                   help="calculates rate using wall time which can be helpful when clock is not published")
    refuse_flags(p, ((("--filter",), True),))
    p.set_defaults(handler=cmd_topic_hz)
    p = verbs.add_parser("info", help="Print information about a topic")
    _add_node_arguments(p)
    p.add_argument("topic_name", help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument("--verbose", "-v", action="store_true",
                   help="Prints detailed information like the node name, node namespace, topic type, GUID and QoS")
    p.set_defaults(handler=cmd_topic_info)
    return parser


def node_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ros2 node", description="Various node related sub-commands")
    verbs = parser.add_subparsers(dest="verb", metavar="{list}")
    verbs.required = True
    p = verbs.add_parser("list", help="Output a list of available nodes")
    _add_node_arguments(p)
    p.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
    p.add_argument("-c", "--count-nodes", action="store_true", help="Only display the number of nodes discovered")
    p.set_defaults(handler=cmd_node_list)
    return parser


def param_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ros2 param", description="Various param related sub-commands")
    verbs = parser.add_subparsers(dest="verb", metavar="{list,get,set}")
    verbs.required = True

    def common(p, node_required: bool) -> None:
        _add_node_arguments(p)
        p.add_argument("node_name", nargs=None if node_required else "?", help="Name of the ROS node")
        p.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")
        p.add_argument("--timeout", metavar="N", type=int, default=1,
                       help="Wait for N seconds until node becomes available (default %(default)s sec)")

    p = verbs.add_parser("list", help="Output a list of available parameters")
    common(p, False)
    p.add_argument("--filter", default=None, help="Only list parameters matching this regular expression")
    p.add_argument("--param-prefixes", nargs="+", default=[], help="Only list parameters with the provided prefixes")
    p.add_argument("--param-type", action="store_true", help="Print parameter types with parameter names")
    p.set_defaults(handler=cmd_param_list)
    p = verbs.add_parser("get", help="Get parameter")
    common(p, True)
    p.add_argument("parameter_name", help="Name of the parameter")
    p.add_argument("--hide-type", action="store_true", help="Hide the type information")
    p.set_defaults(handler=cmd_param_get)
    p = verbs.add_parser("set", help="Set parameter")
    common(p, True)
    p.add_argument("parameter_name", help="Name of the parameter")
    p.add_argument("value", help="Value of the parameter")
    p.set_defaults(handler=cmd_param_set)
    return parser


def interface_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ros2 interface", description="Show information about ROS interfaces")
    verbs = parser.add_subparsers(dest="verb", metavar="{show}")
    verbs.required = True
    p = verbs.add_parser("show", help="Output the interface definition")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--all-comments", action="store_true",
                   help="Show all comments, including for nested interface definitions")
    g.add_argument("--no-comments", action="store_true", help="Show no comments or whitespace")
    p.add_argument("type", help="Show an interface definition (e.g. 'example_interfaces/msg/String'); '-' reads stdin")
    p.set_defaults(handler=cmd_interface_show)
    return parser


def launch_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ros2 launch", description="Refuses a launch file (launch_ros is not here) or "
                                "a CORHDA scenario, naming the command that runs its graph (corhda launch)")
    p.add_argument("package_name", help="a launch file's path, or the package whose share/ holds launch_file_name")
    p.add_argument("launch_file_name", nargs="?", help="launch file in the package's share directory")
    p.add_argument("launch_arguments", nargs="*", help="'<name>:=<value>' (not supported by the CORHDA fallback)")
    refuse_flags(p, ((("-n", "--noninteractive"), False), (("-d", "--debug"), False), (("-p", "--print",
                     "--print-description"), False), (("-s", "--show-args", "--show-arguments"), False),
                     (("-a", "--show-all-subprocesses-output"), False), (("--launch-prefix",), True),
                     (("--launch-prefix-filter",), True)))
    p.set_defaults(handler=cmd_launch)
    return p


_PARSERS = {"topic": topic_parser, "node": node_parser, "param": param_parser, "interface": interface_parser,
            "launch": launch_parser}
_VERBS_OF = {"topic": {"list", "echo", "hz", "info", "bw", "delay", "find", "pub", "type"},
             "node": {"list", "info"}, "param": {"list", "get", "set", "delete", "describe", "dump", "load"},
             "interface": {"show", "list", "package", "packages", "proto"}}


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(USAGE)
        return 0 if args else 2
    verb, rest = args[0], args[1:]
    if verb == "run":
        return cmd_run(rest)
    if verb == "bag":
        return cmd_bag(rest)
    if verb == "pkg" and len(rest) == 2 and rest[0] == "prefix":
        try:
            print(package_prefix(rest[1]))
        except PackageLookupError as exc:
            print(f"ros2 pkg: {exc}", file=sys.stderr)
            return 1
        return 0
    if verb in _PARSERS:
        sub = rest[0] if rest else ""
        if sub in _VERBS_OF.get(verb, set()) and sub not in _PARSERS[verb]()._subparsers._group_actions[0].choices:
            print(f"ros2 {verb}: {unsupported(repr(f'ros2 {verb} {sub}'))}", file=sys.stderr)
            return 2
        return run_parser(_PARSERS[verb](), rest)
    print(f"ros2: verb '{verb}' is not available in the CORHDA fallback\n{USAGE}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
