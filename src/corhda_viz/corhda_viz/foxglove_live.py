"""foxglove_live: the running graph in Foxglove, live, over its WebSocket protocol (foxglove-sdk).

- Subscribes raw (rclpy ``raw=True``: the CDR bytes, never decoded here) to the graph's view
  topics and forwards each on a Foxglove channel of encoding ``cdr`` whose ``ros2msg`` schema is
  the type's .msg file and its dependencies' as the ament index installs them (the format rosbag2
  and foxglove_bridge write): the Foxglove app decodes them as it decodes a ROS 2 bag.
- The batched 100 Hz flows (ground truth, controller status, load cells, markers; drive state and
  command, 1 kHz, only when listed) are decimated to at most ``rate_hz`` messages per wall-clock
  second each (whole messages dropped: each one still carries its rows); events (/tf,
  plan_status, pick_poses, /diagnostics) and the latched topics (/tf_static, the URDFs) pass whole.
- Readers are best effort, so a slow or stopped viewer never holds a writer of the graph (no
  acknowledgements, no resends); the latched topics, written once, are read reliable and
  transient local, and their newest messages go again to every client subscribing later.
- Simulation time (``use_sim_time``): the server advertises Foxglove's ``time`` capability and
  sends the ROS time; every message is logged at the ROS time it arrived, so Foxglove's TF and
  plots run on the clock of the stamps.
- Binds ``host`` (default 127.0.0.1; another address only with CORHDA_ALLOW_SUBNET=1, as for DDS
  discovery) and ``port`` (default 8765; 0: a free one), printed as ``foxglove_live: serving
  ws://HOST:PORT`` once the node spins (and handles SIGINT/SIGTERM/SIGHUP: exit 0, server closed).
  It is a process of its own, started niced by ``corhda demo --foxglove``; it is never composed
  with the 1 kHz loops.
"""

from __future__ import annotations

import collections
import functools
import ipaddress
import os
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from corhda_ros import ros_contract as rc

DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"
DEFAULT_RATE_HZ = 50.0
SUBPROTOCOL = "foxglove.sdk.v1"         # the WebSocket subprotocol foxglove-sdk's server speaks
# what a viewer needs (relative names: in the node's namespace); the drive pair's 1 kHz topics are
# left out (FE, tensions and modes come batched in controller/status and sim/ground_truth)
DEFAULT_TOPICS = ("/tf", "/tf_static", "robot_description/frame", "robot_description/ee", "markers",
                  "sim/ground_truth", "controller/status", "sim/load_cells", "plan_status", "pick_poses",
                  "/diagnostics")
VIEWABLE = (*rc.ALL_TOPICS, rc.TF, rc.TF_STATIC, rc.FRAME_DESCRIPTION, rc.EE_DESCRIPTION)
# flows decimated to rate_hz: batched per-tick data and the per-robot markers (never /tf: two
# robots share it, and dropping by arrival could keep one robot's transforms only)
DECIMATED = frozenset(t.topic for t in (rc.GROUND_TRUTH, rc.CONTROLLER_STATUS, rc.LOAD_CELLS, rc.DRIVE_STATE,
                                        rc.DRIVE_COMMAND, rc.MARKERS))
LATCHED_CACHE = rc.TF_STATIC_READER_DEPTH      # newest distinct messages kept per latched topic
SEPARATOR = "=" * 80                           # between the definitions of a ros2msg schema
_PRIMITIVES = frozenset(("bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
                         "uint32", "int64", "uint64", "string", "wstring"))


# --------------------------------------------------------------------------- pure parts

@dataclass(frozen=True)
class ViewTopic:
    """One forwarded topic: its absolute name, its contract spec and how it is read."""
    name: str
    spec: rc.TopicSpec

    @property
    def latched(self) -> bool:
        return self.spec.transient_local

    @property
    def decimated(self) -> bool:
        return self.spec.topic in DECIMATED


def view_topics(names: list[str] | tuple[str, ...], namespace: str) -> list[ViewTopic]:
    """The view topics ``names`` (relative: in ``namespace``) of the contract; ValueError (one line) for
    a name outside it or one listed twice."""
    out: list[ViewTopic] = []
    for n in names:
        if not isinstance(n, str) or not re.fullmatch(r"/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*", n):
            raise ValueError(f"topic {n!r}: not a ROS topic name")
        absolute = rc.resolve(n, namespace)
        spec = next((s for s in VIEWABLE if (absolute == s.topic if s.topic.startswith("/")
                                             else absolute.endswith("/" + s.topic))), None)
        if spec is None:
            known = ", ".join(s.topic for s in VIEWABLE)
            raise ValueError(f"topic {n!r}: not a CORHDA topic (one of: {known})")
        if any(v.name == absolute for v in out):
            raise ValueError(f"topic {n!r}: listed twice")
        out.append(ViewTopic(absolute, spec))
    return out


def check_port(port: object) -> int:
    """A TCP port 0..65535 (0: any free one); ValueError (one line) otherwise."""
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ValueError(f"port must be 0..65535 (0: a free one), got {port!r}")
    return port


def check_host(host: str) -> str:
    """A loopback address, or any address with CORHDA_ALLOW_SUBNET=1; ValueError (one line) otherwise."""
    try:
        loopback = host == "localhost" or ipaddress.ip_address(host).is_loopback
    except ValueError:
        raise ValueError(f"host {host!r}: not an IP address") from None
    if not loopback and os.environ.get("CORHDA_ALLOW_SUBNET") != "1":
        raise ValueError(f"host {host!r}: the live view binds a loopback address (127.0.0.1) unless "
                         "CORHDA_ALLOW_SUBNET=1 (a real robot cell)")
    return host


def _msg_file(type_name: str) -> Path:
    pkg, _, name = type_name.split("/")
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        path = Path(get_package_share_directory(pkg)) / "msg" / f"{name}.msg"
    except (PackageNotFoundError, ValueError):
        raise ValueError(f"{type_name}: package {pkg} not found (is the workspace built and sourced?)") from None
    if not path.is_file():
        raise ValueError(f"{type_name}: no {path}")
    return path


def _full_name(field_type: str, package: str) -> str | None:
    """'pkg/msg/Name' of a field's type as a .msg writes it (None: a primitive)."""
    base = re.sub(r"\[[^\]]*\]$", "", field_type)         # arrays: [], [3], [<=3]
    base = re.sub(r"<=\d+$", "", base)                    # bounded strings
    if base in _PRIMITIVES:
        return None
    parts = base.split("/")
    if len(parts) == 1:
        return f"{package}/msg/{parts[0]}"
    return f"{parts[0]}/msg/{parts[-1]}"


def _dependencies(text: str, package: str) -> list[str]:
    deps: list[str] = []
    for line in text.splitlines():
        words = line.split("#", 1)[0].split()
        if len(words) >= 2 and "=" not in words[0]:
            full = _full_name(words[0], package)
            if full is not None and full not in deps:
                deps.append(full)
    return deps


@functools.cache
def ros2msg_schema(type_name: str) -> str:
    """The ros2msg schema of ``pkg/msg/Name``: its .msg text, then each type it uses (depth first,
    once) after a line of 80 '=' and ``MSG: pkg/Name``, as rosbag2 writes MCAP schemas."""
    seen = {type_name}
    parts: list[str] = []

    def add(name: str, header: bool) -> None:
        text = _msg_file(name).read_text()
        if header:
            pkg, _, short = name.split("/")
            parts.append(f"{SEPARATOR}\nMSG: {pkg}/{short}\n")
        parts.append(text if text.endswith("\n") else text + "\n")
        for dep in _dependencies(text, name.split("/")[0]):
            if dep not in seen:
                seen.add(dep)
                add(dep, True)

    add(type_name, False)
    return "".join(parts)


class Decimator:
    """At most one message per ``period_s`` on average, by arrival time: a message passes once its
    slot on a fixed grid has come (a jittery 100 Hz flow gives 50 Hz at 50 Hz, not 33 Hz); after a
    gap of a period or more the grid restarts at the arrival. ``period_s`` 0: every message passes."""

    def __init__(self, period_s: float) -> None:
        self.period = float(period_s)
        self._next: float | None = None

    def accept(self, now_s: float) -> bool:
        if self.period <= 0.0:
            return True
        if self._next is not None and now_s < self._next:
            return False
        on_grid = self._next is not None and now_s < self._next + self.period
        self._next = self._next + self.period if on_grid else now_s + self.period
        return True


# --------------------------------------------------------------------------- the node

@functools.cache
def _node_class():
    import foxglove
    from foxglove.websocket import Capability, ServerListener
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from corhda_bag.bag import ros_message_class
    from corhda_ros.ros_qos import qos_for

    class _Listener(ServerListener):
        """Runs in the server's thread: only notes which channel got a new subscriber."""

        def __init__(self, pending: collections.deque) -> None:
            self._pending = pending

        def on_subscribe(self, client, channel) -> None:
            self._pending.append(int(channel.id))

    def reader_qos(view: ViewTopic) -> QoSProfile:
        if view.latched:
            q = qos_for(view.spec)
            q.depth = max(q.depth, LATCHED_CACHE if view.spec is rc.TF_STATIC else 1)
            return q
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(1, view.spec.depth),
                          reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)

    class FoxgloveLive(Node):
        def __init__(self, **kwargs) -> None:
            super().__init__(kwargs.pop("node_name", "foxglove_live"), **kwargs)
            self.declare_parameter("port", DEFAULT_PORT, ParameterDescriptor(
                description="TCP port of the Foxglove WebSocket server (0: a free one, printed)",
                integer_range=[IntegerRange(from_value=0, to_value=65535)], read_only=True))
            self.declare_parameter("host", DEFAULT_HOST, ParameterDescriptor(
                description="address to bind: loopback unless CORHDA_ALLOW_SUBNET=1", read_only=True))
            self.declare_parameter("rate_hz", DEFAULT_RATE_HZ, ParameterDescriptor(
                description="most messages per wall-clock second on each batched flow (0: all)",
                floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0)], read_only=True))
            self.declare_parameter("topics", list(DEFAULT_TOPICS), ParameterDescriptor(
                description="topics forwarded (relative: in this namespace); contract topics only",
                read_only=True))
            host = check_host(str(self.get_parameter("host").value))
            port = check_port(self.get_parameter("port").value)
            rate = float(self.get_parameter("rate_hz").value)
            self.views = view_topics(list(self.get_parameter("topics").value), self.get_namespace())
            self._sim_time = bool(self.get_parameter("use_sim_time").value)
            self._fox = foxglove.Context()
            self._channels: dict[str, foxglove.Channel] = {}
            for v in self.views:
                schema = foxglove.Schema(name=v.spec.type_name, encoding="ros2msg",
                                         data=ros2msg_schema(v.spec.type_name).encode())
                self._channels[v.name] = foxglove.Channel(v.name, schema=schema, message_encoding="cdr",
                                                          context=self._fox)
            self._by_channel = {ch.id(): name for name, ch in self._channels.items()}
            self._latched: dict[str, collections.OrderedDict[bytes, None]] = {
                v.name: collections.OrderedDict() for v in self.views if v.latched}
            self._pending: collections.deque[int] = collections.deque()
            self.received = dict.fromkeys(self._channels, 0)
            self.forwarded = dict.fromkeys(self._channels, 0)
            try:
                self._server = foxglove.start_server(
                    name=f"corhda {self.get_namespace()}", host=host, port=port, context=self._fox,
                    server_listener=_Listener(self._pending),
                    capabilities=[Capability.Time] if self._sim_time else [])
            except RuntimeError as exc:
                raise ValueError(f"cannot serve on {host}:{port}: {exc}") from None
            self.port = int(self._server.port)
            self._t0 = time.monotonic()
            # printed from the first timer tick: the node then spins and handles signals (ready)
            self._announce: str | None = (f"foxglove_live: serving ws://{host}:{self.port} ({len(self.views)} "
                                          f"topics, batched flows at <= {rate:g} Hz)")
            for v in self.views:
                dec = Decimator(1.0 / rate if rate > 0 and v.decimated else 0.0)
                self.create_subscription(ros_message_class(v.spec.type_name), v.name,
                                         self._forwarder(v, self._channels[v.name], dec), reader_qos(v), raw=True)
            self.create_timer(0.05, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

        def _now_ns(self) -> int:
            return max(0, self.get_clock().now().nanoseconds)

        def _forwarder(self, view: ViewTopic, channel, dec: Decimator):
            cache = self._latched.get(view.name)

            def on_message(data: bytes) -> None:
                self.received[view.name] += 1
                if cache is not None:
                    cache.pop(data, None)
                    cache[data] = None
                    while len(cache) > LATCHED_CACHE:
                        cache.popitem(last=False)
                if dec.accept(time.monotonic()):
                    channel.log(data, log_time=self._now_ns())
                    self.forwarded[view.name] += 1

            return on_message

        def _tick(self) -> None:
            if self._announce is not None:
                print(self._announce, flush=True)
                self._announce = None
            now = self._now_ns()
            if self._sim_time and now > 0:
                self._server.broadcast_time(now)
            while self._pending:
                name = self._by_channel.get(self._pending.popleft())
                for data in list(self._latched.get(name, ())):      # latched: again for the new subscriber
                    self._channels[name].log(data, log_time=now)

        def summary(self) -> str:
            topics = ", ".join(f"{n} {self.forwarded[n]}/{self.received[n]}" for n in self._channels)
            return (f"foxglove_live: summary forwarded/received {topics}; {time.monotonic() - self._t0:.1f} s, "
                    f"CPU {time.process_time():.2f} s")

        def destroy_node(self) -> None:
            server = getattr(self, "_server", None)
            if server is not None:
                server.stop()
                self._server = None
            super().destroy_node()

    return FoxgloveLive


def __getattr__(name: str):
    if name == "FoxgloveLive":                 # built on first use (rclpy and foxglove imports)
        return _node_class()
    raise AttributeError(name)


def main(args: list[str] | None = None) -> int:
    from corhda_ros.ros_qos import run_node

    return run_node(_node_class(), args)


if __name__ == "__main__":
    sys.exit(main())
