"""The ROS topic contract, in one place (plain data, no rclpy).

Every node and tool takes topic names and QoS from here; src/corhda_msgs/README.md is the
human-readable table of the same contract. A real servo bridge replacing hw_sim publishes
DRIVE_STATE and subscribes to DRIVE_COMMAND with exactly these QoS settings.

Nodes use the relative names (``spec.topic``, e.g. "drive/state"), resolved in the namespace they
are started in (``__ns:=``, launch's ``namespace``; the project's launcher: ``corhda`` unless told
otherwise), so two robots run side by side as /robot_a/... and /robot_b/.... /diagnostics, /tf and
/tf_static stay global (ROS conventions); /clock too in the default namespace, per graph elsewhere
(clock_topic). Tools outside the namespace use ``spec.name``
(the name in the default namespace, the one bags carry) or ``spec.in_namespace(ns)``.
"""

from __future__ import annotations

from dataclasses import dataclass

# TF frames. Per robot, FIXED_FRAME and EE_FRAME carry the graph's frame prefix (frame_name: "" in the
# default namespace, "robot_a/" in /robot_a); WORLD_FRAME is shared: every robot's
# world -> <prefix>corhda_frame hangs off it (tf_publisher), so one RViz shows them all.
FIXED_FRAME = "corhda_frame"
WORLD_FRAME = "world"          # REP 103 (z up); world -> corhda_frame is a static transform (tf_publisher)
EE_FRAME = "ee"


DEFAULT_NAMESPACE = "corhda"
#: how a drive side is paced: the `mode` parameter of hw_sim, a servo bridge and the controller
DRIVE_MODES = ("lockstep", "realtime")


def resolve(name: str, namespace: str = DEFAULT_NAMESPACE) -> str:
    """Absolute name of a topic or service ``name`` for a node in ``namespace`` (absolute names stay)."""
    if name.startswith("/"):
        return name
    ns = namespace.strip("/")
    return f"/{ns}/{name}" if ns else f"/{name}"


def node_namespace(namespace: str) -> str:
    """``namespace`` as rclpy/launch take it ("/corhda"; "" or "/" is the root)."""
    ns = namespace.strip("/")
    return f"/{ns}" if ns else "/"


def default_frame_prefix(namespace: str) -> str:
    """The TF frame prefix of a graph in ``namespace``: "" in the default namespace (/corhda) and the
    root (today's frame names), else the namespace without its leading slash plus "/" (/robot_a:
    "robot_a/"), as robot_state_publisher's frame_prefix is used for several robots."""
    ns = namespace.strip("/")
    return "" if ns in ("", DEFAULT_NAMESPACE) else ns + "/"


def clock_topic(namespace: str) -> str:
    """The sim-time clock of a graph in ``namespace``: "/clock" in the default namespace (/corhda) and
    the root (one robot: every ROS tool's default), else "/<ns>/clock" (/robot_a: "/robot_a/clock"), so
    two lockstep graphs on one domain keep their times apart. Nodes read it as /clock under the remap
    rule ``/clock:=<clock_topic>`` (rclpy's TimeSource subscribes to the absolute /clock), which the
    project's launcher gives every node of such a graph, hw_sim's publisher included."""
    ns = namespace.strip("/")
    return CLOCK.topic if ns in ("", DEFAULT_NAMESPACE) else f"/{ns}{CLOCK.topic}"


def check_frame_prefix(prefix: str) -> str:
    """``prefix`` normalised to end in "/" ("" stays ""); ValueError for one tf2 cannot take."""
    if prefix == "":
        return ""
    p = prefix if prefix.endswith("/") else prefix + "/"
    parts = p[:-1].split("/")
    if p.startswith("/") or not all(part and all(c.isalnum() or c == "_" for c in part) for part in parts):
        raise ValueError(f"frame_prefix {prefix!r}: expected names of letters, digits and '_' separated "
                         "by '/', no leading '/' (e.g. 'robot_a/'), or '' for none")
    return p


def frame_name(frame: str, prefix: str = "") -> str:
    """A robot's frame under its prefix: frame_name(FIXED_FRAME, "robot_a/") = "robot_a/corhda_frame".
    WORLD_FRAME is shared and never prefixed."""
    return frame if frame == WORLD_FRAME else check_frame_prefix(prefix) + frame


@dataclass(frozen=True)
class TopicSpec:
    topic: str                  # the node-side name: relative, or absolute for the global topics
    type_name: str              # ROS 2 type, e.g. "corhda_msgs/msg/DriveState"
    reliable: bool = True
    transient_local: bool = False
    depth: int = 10
    keep_all: bool = False          # KEEP_ALL history: nothing dropped, the writer is slowed instead
    #: the publishers' history depth when deeper than ``depth``: what a reliable reader that stalls
    #: (a recorder starved of CPU) still gets re-sent; a stall longer than writer_depth / rate loses
    #: messages, which the recorder hears of (DDS SAMPLE_LOST) and the report names
    writer_depth: int | None = None

    @property
    def name(self) -> str:
        """The topic's name in the default namespace (/corhda/...): what bags and tools use."""
        return resolve(self.topic)

    def in_namespace(self, namespace: str) -> str:
        return resolve(self.topic, namespace)


# Requests and their verdicts are never dropped (every pick request gets exactly one verdict):
# reliable KEEP_ALL, so a flood slows the sender down instead of losing requests.
PICK_POSES = TopicSpec("pick_poses", "geometry_msgs/msg/PoseStamped", depth=50, keep_all=True)
PLAN = TopicSpec("plan", "corhda_msgs/msg/TrajectoryChunk", depth=20)
FORCE_PLAN = TopicSpec("force_plan", "corhda_msgs/msg/ForcePlanChunk", depth=20)
PLAN_STATUS = TopicSpec("plan_status", "corhda_msgs/msg/PlanStatus", depth=50, keep_all=True)
DRIVE_COMMAND = TopicSpec("drive/command", "corhda_msgs/msg/DriveCommand", depth=10, writer_depth=1000)
DRIVE_STATE = TopicSpec("drive/state", "corhda_msgs/msg/DriveState", depth=10, writer_depth=1000)
# one per executed plan (~0.1 MB): the drive side keeps the newest few (setpoint_queue.MAX_PATHS)
DRIVE_PATH = TopicSpec("drive/path", "corhda_msgs/msg/DrivePath", depth=4)
# the drive side's batched record of its cycles (for recorders: 100 Hz, nothing lost to a stall)
DRIVE_RECORD = TopicSpec("drive/record", "corhda_msgs/msg/DriveRecord", depth=100, writer_depth=1000)
# <= 100 Hz, read by normally scheduled nodes: 1 s of unacknowledged messages before a writer waits
CONTROLLER_STATUS = TopicSpec("controller/status", "corhda_msgs/msg/ControllerStatus", depth=100, writer_depth=1000)
LOAD_CELLS = TopicSpec("sim/load_cells", "corhda_msgs/msg/LoadCells", depth=100, writer_depth=1000)
GROUND_TRUTH = TopicSpec("sim/ground_truth", "corhda_msgs/msg/GroundTruth", depth=100, writer_depth=1000)
CLOCK = TopicSpec("/clock", "rosgraph_msgs/msg/Clock", reliable=False, depth=1)
DIAGNOSTICS = TopicSpec("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", depth=10)
MARKERS = TopicSpec("markers", "visualization_msgs/msg/MarkerArray", depth=2)
# TF with tf2's broadcaster QoS (dynamic: reliable, depth 100; static: transient local, depth 1)
TF = TopicSpec("/tf", "tf2_msgs/msg/TFMessage", depth=100)
TF_STATIC = TopicSpec("/tf_static", "tf2_msgs/msg/TFMessage", transient_local=True, depth=1)
# ... read as tf2_ros's StaticListenerQoS does: every robot's tf_publisher latches its own message on
# the one keyless topic, and a depth-1 reader keeps only the last writer's
TF_STATIC_READER_DEPTH = 100
# The URDFs of the frame and of the EE (corhda_viz.robot_urdf), latched like robot_state_publisher's
# robot_description; RViz RobotModel displays read them (Description Source: Topic)
FRAME_DESCRIPTION = TopicSpec("robot_description/frame", "std_msgs/msg/String", transient_local=True, depth=1)
EE_DESCRIPTION = TopicSpec("robot_description/ee", "std_msgs/msg/String", transient_local=True, depth=1)

ALL_TOPICS = (PICK_POSES, PLAN, FORCE_PLAN, PLAN_STATUS, DRIVE_COMMAND, DRIVE_STATE, DRIVE_PATH, DRIVE_RECORD,
              CONTROLLER_STATUS, LOAD_CELLS, GROUND_TRUTH, CLOCK, DIAGNOSTICS, MARKERS)


def spec_for(name: str) -> TopicSpec | None:
    """The contract topic an absolute topic name is, in whatever namespace (/robot_a/drive/state:
    DRIVE_STATE); None for a name outside the contract."""
    for spec in (*ALL_TOPICS, TF, TF_STATIC):
        if spec.topic.startswith("/"):
            if name == spec.topic:
                return spec
        elif name.startswith("/") and name.endswith("/" + spec.topic):
            return spec
    return None

# Plan ids carry the session of the trajectory node that made them (random per start): plan_id =
# session << PLAN_SEQ_BITS | sequence number. The controller executes a plan only if the
# trajectory node it asks through TRAJECTORY_SESSION_SERVICE has that session (a service call is
# never in a bag, so a replayed plan cannot pass).
PLAN_SEQ_BITS = 23
PLAN_SESSION_BITS = 40


def plan_session(plan_id: int) -> int:
    return int(plan_id) >> PLAN_SEQ_BITS


# Services (relative like the topics: resolve(name, namespace) for a client outside the namespace)
ENABLE_SERVICE = "controller/enable"        # std_srvs/srv/SetBool
REREFERENCE_SERVICE = "controller/rereference_cable"   # corhda_msgs/srv/ReReferenceCable
TRAJECTORY_SESSION_SERVICE = "trajectory/session"   # std_srvs/srv/Trigger: message = session id
FAULT_SERVICE = "sim/inject_fault"           # corhda_msgs/srv/InjectFault
