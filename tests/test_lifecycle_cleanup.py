"""cleanup gives back what configure made, on every managed node (corhda_ros.lifecycle.ManagedNode.destroy_entities):
configure -> cleanup -> configure twice leaves the node with the entities it had before the first configure."""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros


def _counts(node) -> tuple[int, ...]:
    return tuple(len(list(x)) for x in (node.publishers, node.subscriptions, node.services, node.timers, node.clients))


@pytest.mark.parametrize("which", ["hw_sim", "hybrid_controller"])
def test_cleanup_destroys_every_entity_configure_made(ros_context, which):
    from corhda_control.hybrid_controller_node import HybridControllerNode
    from corhda_hw_sim.hw_sim_node import HwSimNode

    ctx, _ = ros_context
    cls = {"hw_sim": HwSimNode, "hybrid_controller": HybridControllerNode}[which]
    node = cls(context=ctx, parameter_overrides=[Parameter("autostart", value=False)])
    try:
        before = _counts(node)
        for _ in range(2):
            node.trigger_configure()
            configured = _counts(node)
            assert configured[0] > before[0] and configured[1] > before[1], (before, configured)
            node.trigger_cleanup()
            assert _counts(node) == before, (which, before, _counts(node))
            assert node._state_machine.current_state[1] == "unconfigured"
    finally:
        node.destroy_node()
