"""ManagedNode: rclpy's LifecycleNode as a managed node should behave (rclcpp's LifecycleNode does).

rclpy (Jazzy) triggers a requested transition without checking it is valid from the current
state: a ``change_state`` request for, e.g., ``cleanup`` of an active node raises RCLError in
the service callback and the whole process dies. Here such a request is refused the standard
way, ``success = false`` with a logged reason, and nothing changes. A node that reached
``finalized`` (the ``shutdown`` transition) sets :attr:`ManagedNode.finalized`; ``run_node``
then lets the process exit, so a launcher notices it.
"""

from __future__ import annotations

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.lifecycle.node import LifecycleNodeMixin

#: lifecycle_msgs/msg/State.PRIMARY_STATE_FINALIZED
STATE_FINALIZED = 4


class ManagedNode(LifecycleNode):
    """A LifecycleNode that refuses transitions invalid from its current state and exits when finalized."""

    finalized = False

    # rclpy's LifecycleNodeMixin.__change_state (name-mangled), which its change_state service and trigger_*() call
    def _LifecycleNodeMixin__change_state(self, transition_id: int) -> TransitionCallbackReturn:  # noqa: N802
        state_id, state_label = self._state_machine.current_state
        valid = {t[0]: t[1] for t in self._state_machine.available_transitions}
        if transition_id not in valid:
            self.get_logger().warning(
                f"transition {transition_id} refused: not valid from state '{state_label}' (valid: "
                + (", ".join(f"{label} ({tid})" for tid, label in sorted(valid.items())) or "none") + ")")
            return TransitionCallbackReturn.FAILURE
        result = LifecycleNodeMixin._LifecycleNodeMixin__change_state(self, transition_id)
        if self._state_machine.current_state[0] == STATE_FINALIZED:
            self.finalized = True
        return result

    def destroy_entities(self, entities: list) -> None:
        """Destroy what a transition made (publishers, subscriptions, services, clients, timers: each
        by the destroyer that knows it), best effort on the way down, and empty ``entities``."""
        for e in entities:
            for destroy in (self.destroy_publisher, self.destroy_subscription, self.destroy_service,
                            self.destroy_client, self.destroy_timer):
                try:
                    if destroy(e):
                        break
                except Exception:  # noqa: BLE001 - not this kind of entity, or the context is gone
                    continue
        entities.clear()
