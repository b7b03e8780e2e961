"""The CORHDA node graph as launch_ros actions, shared by the launch files of corhda_bringup.

Each node's package, executable and lifecycle (managed or not) are the graph table's (this package's
``config/graph.yaml``, read through corhda_launch.scenario.graph_table: the same table the project's
launcher and its scenarios read).
Each node loads its params file from this package's ``config/`` (the same files the project's
launcher reads for `corhda launch` and `make demo`), in the namespace given by the launch argument
``namespace`` (default ``corhda``: topics /corhda/...). The managed nodes (hw_sim,
hybrid_controller) start with ``autostart: false`` and are driven like the project's launcher
drives them: configure hw_sim, configure the controller, activate hw_sim, activate the controller
(the controller homes from a running drive).

Each node also gets the remap rule ``/clock:=<clock>`` with ``<clock>`` the graph's clock
(ros_contract.clock_topic of the namespace, as the project's launcher gives it): ``/robot_b/clock``
in ``namespace:=robot_b``, so two simulated robots on one domain keep their times apart; in the
default namespace the rule is ``/clock:=/clock``, which changes nothing (the launcher adds none).
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription, Substitution
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler, SetEnvironmentVariable
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration
from launch.utilities import normalize_to_list_of_substitutions, perform_substitutions
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition

from corhda_launch.scenario import GRAPH_TABLE, GraphNode, graph_table
from corhda_ros import ros_contract as rc
from corhda_ros.transport import PROFILES_ENV, default_profile_path

DEFAULT_NAMESPACE = "corhda"


def table_node(name: str) -> GraphNode:
    """The graph table's node ``name`` (package, executable, managed); ValueError naming the table."""
    table = graph_table()
    if name not in table:
        raise ValueError(f"node {name!r} is not in the graph table ({GRAPH_TABLE}): {', '.join(table)}")
    return table[name]


class ClockTopic(Substitution):
    """The clock topic of the graph in ``namespace`` (a substitution, resolved when the node starts)."""

    def __init__(self, namespace) -> None:
        super().__init__()
        self.namespace = normalize_to_list_of_substitutions(namespace)

    def describe(self) -> str:
        return f"ClockTopic({' + '.join(s.describe() for s in self.namespace)})"

    def perform(self, context: LaunchContext) -> str:
        return rc.clock_topic(perform_substitutions(context, self.namespace))


def params_file(node_name: str) -> str:
    return os.path.join(get_package_share_directory("corhda_bringup"), "config", f"{node_name}.yaml")


def _node(name: str, namespace, overrides: dict):
    entry = table_node(name)
    parameters = [params_file(name)]
    if entry.managed:
        overrides = {**overrides, "autostart": False}      # driven by the transitions below
    if overrides:
        parameters.append(overrides)
    cls = LifecycleNode if entry.managed else Node
    return cls(package=entry.package, executable=entry.executable, name=name, namespace=namespace,
               parameters=parameters, remappings=[(rc.CLOCK.topic, ClockTopic(namespace))], output="screen")


def _transition(node, transition_id: int):
    return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node), transition_id=transition_id))


def _lifecycle_sequence(managed: list) -> list:
    """Configure every managed node, then activate them in order: each step on the previous one's
    state transition (never on time)."""
    steps = [(n, Transition.TRANSITION_CONFIGURE, "configuring", "inactive") for n in managed]
    steps += [(n, Transition.TRANSITION_ACTIVATE, "activating", "active") for n in managed]
    actions = [_transition(steps[0][0], steps[0][1])]
    for (node, _tid, via, goal), (next_node, next_tid, _v, _g) in zip(steps[:-1], steps[1:], strict=True):
        # once, and only on the transition this step asked for (a later deactivation also ends in
        # "inactive": it must not configure the next node again)
        actions.append(RegisterEventHandler(OnStateTransition(
            target_lifecycle_node=node, start_state=via, goal_state=goal, handle_once=True,
            entities=[_transition(next_node, next_tid)])))
    return actions


def graph(names: list[str], overrides: dict[str, dict] | None = None) -> LaunchDescription:
    """A launch description of ``names`` (nodes of the graph table, in start order: the drive side first)."""
    namespace = LaunchConfiguration("namespace")
    nodes = [_node(n, namespace, (overrides or {}).get(n, {})) for n in names]
    managed = [node for n, node in zip(names, nodes, strict=True) if table_node(n).managed]
    # user data over UDPv4, never through Fast DDS's shared-memory ports (corhda_ros/transport.py),
    # unless the environment names a Fast DDS profile file of its own
    profile = ([SetEnvironmentVariable(PROFILES_ENV, str(default_profile_path()))]
               if not os.environ.get(PROFILES_ENV) else [])
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value=DEFAULT_NAMESPACE,
                              description="namespace of every node and its topics (two robots: two namespaces)"),
        *profile,
        *nodes,
        *(_lifecycle_sequence(managed) if managed else []),
    ])
