"""The controller's and the FD node's parameters: gains, safety limits and force pairs are ROS
parameters whose defaults come from the controller configuration and the force-pair file."""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

from corhda_control.hybrid_controller_node import HybridControllerNode
from corhda_fd.force_distribution_node import ForceDistributionNode

pytestmark = pytest.mark.ros      # every test constructs nodes on an rclpy context


def _values(node, names):
    return {n: node.get_parameter(n).value for n in names}


def test_the_controller_declares_its_configuration_as_parameters(ros_context):
    ctx, _ = ros_context
    node = HybridControllerNode(context=ctx, parameter_overrides=[Parameter("ee", value="ee2")])
    try:
        got = _values(node, ["k_i_min", "k_i_max", "fe_error_limit_counts", "watchdog_ticks", "stop_time_s",
                             "force_pairs.cables", "force_pairs.low_side_pair", "force_pairs.split_m"])
        assert got["k_i_min"] == 100.0 and got["k_i_max"] == 200.0            # Table 3.8, EE-2
        assert got["fe_error_limit_counts"] == 20579.0 and got["watchdog_ticks"] == 10 and got["stop_time_s"] == 0.1
        assert list(got["force_pairs.cables"]) == [5, 6, 7, 8] and list(got["force_pairs.low_side_pair"]) == [5, 6]
        assert got["force_pairs.split_m"] == 0.6
        assert node.params.k_i_max == 200.0 and node.selector.pairs == ((5, 6), (7, 8))
    finally:
        node.destroy_node()


def test_a_launch_override_reaches_the_gains_and_the_pairs(ros_context):
    ctx, _ = ros_context
    node = HybridControllerNode(context=ctx, parameter_overrides=[
        Parameter("k_i_max", value=300.0), Parameter("force_pairs.low_side_pair", value=[7, 8]),
        Parameter("force_pairs.split_m", value=0.65)])
    try:
        assert node.params.k_i_max == 300.0
        assert node.selector.low_pair == (7, 8) and node.selector.high_pair == (5, 6)
        assert node.selector.split_m == 0.65
    finally:
        node.destroy_node()


def test_bad_force_pairs_are_refused_by_name(ros_context):
    ctx, _ = ros_context
    with pytest.raises(ValueError, match="force_pairs.low_side_pair"):
        ForceDistributionNode(context=ctx, parameter_overrides=[Parameter("force_pairs.low_side_pair",
                                                                          value=[1, 2])])
    with pytest.raises(ValueError, match="force_pairs.cables: 3 cables are not groups of 2"):
        ForceDistributionNode(context=ctx, parameter_overrides=[Parameter("force_pairs.cables", value=[5, 6, 7])])


def test_the_controller_takes_the_library_kind_names_and_refuses_the_old_ones(ros_context):
    """One vocabulary ([U6]): `controller` takes corhda_control.params.KINDS; an old node name is
    refused in one line naming its new name, before anything is built."""
    from corhda_control.hybrid_controller_node import RENAMED_KINDS
    from corhda_control.params import KINDS

    ctx, _ = ros_context
    node = HybridControllerNode(context=ctx)
    try:
        assert node.get_parameter("controller").value == "hce" and node.kind_name == node.params.kind == "hce"
        assert node.get_parameter("mode").value == "lockstep" and node.lookahead == 0
        assert not node.has_parameter("lockstep")
    finally:
        node.destroy_node()
    node = HybridControllerNode(context=ctx, parameter_overrides=[Parameter("controller", value="hcf")])
    try:
        assert node.params.kind == "hcf"
    finally:
        node.destroy_node()
    assert set(RENAMED_KINDS.values()) <= set(KINDS) and not set(RENAMED_KINDS) & set(KINDS)
    for old, new in RENAMED_KINDS.items():
        with pytest.raises(ValueError, match=rf"^controller '{old}' is now '{new}'$"):
            HybridControllerNode(context=ctx, parameter_overrides=[Parameter("controller", value=old)])
    with pytest.raises(ValueError, match=r"^controller must be one of hce, hce_thesis, .*, got 'pid'$"):
        HybridControllerNode(context=ctx, parameter_overrides=[Parameter("controller", value="pid")])


def test_the_controller_takes_mode_as_hw_sim_does_and_refuses_the_old_lockstep_flag(ros_context):
    ctx, _ = ros_context
    node = HybridControllerNode(context=ctx, parameter_overrides=[Parameter("mode", value="realtime"),
                                                                   Parameter("sched_priority", value=0)])
    try:
        assert node.mode == "realtime" and not node.link.lockstep and node.lookahead > 0
        assert node.core.executor.external_prepare
    finally:
        node.destroy_node()
    with pytest.raises(ValueError, match=r"^mode must be 'lockstep' or 'realtime', got 'Lockstep'$"):
        HybridControllerNode(context=ctx, parameter_overrides=[Parameter("mode", value="Lockstep")])
    for old in (True, False):
        with pytest.raises(ValueError, match=r"^parameter 'lockstep' was removed: set mode \(lockstep \| "
                                             r"realtime\) instead$"):
            HybridControllerNode(context=ctx, parameter_overrides=[Parameter("lockstep", value=old)])
