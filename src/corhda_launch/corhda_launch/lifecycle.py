"""Lifecycle management of the graph's managed nodes (hw_sim, hybrid_controller) from a tool.

The launcher starts managed nodes with ``autostart: false`` and drives them through
lifecycle_msgs/srv/ChangeState: configure every managed node, then activate them in the
scenario's order (the drive side first, so the controller homes from a running drive), and on
the way down deactivate them in reverse order (the controller's deactivation is its controlled
stop). A managed node is one that offers ``<node>/change_state``. Node names are absolute
("/robot_a/hw_sim") or relative to the default namespace ("hw_sim" is /corhda/hw_sim).
"""

from __future__ import annotations

import time

from corhda_ros.ros_contract import resolve

TRANSITIONS = {"configure": 1, "cleanup": 2, "activate": 3, "deactivate": 4}   # lifecycle_msgs/msg/Transition


class LifecycleError(RuntimeError):
    pass


def is_managed(node, name: str) -> bool:
    """True when ``name`` (a node visible to ``node``) offers a lifecycle change_state service."""
    return any(srv == f"{resolve(name)}/change_state" for srv, _types in node.get_service_names_and_types())


def _call(node, executor, client, request, timeout_s: float):
    if not client.wait_for_service(timeout_sec=timeout_s):
        raise LifecycleError(f"{client.srv_name}: service not available after {timeout_s:.0f} s")
    future = client.call_async(request)
    deadline = time.monotonic() + timeout_s
    while not future.done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    if not future.done():
        raise LifecycleError(f"{client.srv_name}: no answer within {timeout_s:.0f} s")
    return future.result()


def get_state(node, executor, name: str, timeout_s: float = 10.0) -> str:
    from lifecycle_msgs.srv import GetState

    cli = node.create_client(GetState, f"{resolve(name)}/get_state")
    try:
        return str(_call(node, executor, cli, GetState.Request(), timeout_s).current_state.label)
    finally:
        node.destroy_client(cli)


def change_state(node, executor, name: str, transition: str, timeout_s: float = 30.0) -> None:
    """Run one transition of node ``name``; LifecycleError (with the node's state) when it fails."""
    from lifecycle_msgs.srv import ChangeState

    cli = node.create_client(ChangeState, f"{resolve(name)}/change_state")
    try:
        req = ChangeState.Request()
        if transition in TRANSITIONS:
            req.transition.id = TRANSITIONS[transition]
        else:                   # e.g. "shutdown": its id depends on the state, the node resolves the label
            req.transition.label = transition
        ok = _call(node, executor, cli, req, timeout_s).success
    finally:
        node.destroy_client(cli)
    if not ok:
        raise LifecycleError(f"node {name}: {transition} failed (now {get_state(node, executor, name)}); "
                             "its log says why")
