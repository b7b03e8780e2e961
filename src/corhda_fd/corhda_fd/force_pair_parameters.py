"""The force pairs as ROS parameters (``force_pairs.*``), one declaration for every node that
needs them (the FD node plans with them, the controller holds with them: the same defaults, the
robot's force-pair file, so both agree unless a launch overrides one of them alone)."""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import ParameterDescriptor

from corhda_fd.force_pairs import AXES, ForcePairs, load_force_pairs, make_force_pairs


def declare_force_pair_parameters(node: Any, robot: Any) -> ForcePairs:
    """Declare ``force_pairs_file`` and ``force_pairs.*`` (read-only) on ``node`` and return the
    validated pairs (raises :class:`~corhda_fd.force_pairs.ForcePairsError` naming the parameter)."""
    d = node.declare_parameter
    d("force_pairs_file", "", ParameterDescriptor(
        description="force-pair file (empty: corhda_fd/config/<robot name>.yaml); force_pairs.* default to it",
        read_only=True))
    fp = load_force_pairs(robot, node.get_parameter("force_pairs_file").value or None)
    size = len(fp.pairs[0])
    ro = dict(read_only=True)
    d("force_pairs.cables", [c for p in fp.pairs for c in p], ParameterDescriptor(
        description="force-controlled cables (1-based), consecutive groups of force_pairs.cables_per_pair",
        **ro))
    d("force_pairs.cables_per_pair", size, ParameterDescriptor(description="cables per force pair", **ro))
    d("force_pairs.split_axis", AXES[fp.split_axis], ParameterDescriptor(
        description="axis of the split plane between the pairs' sides: x, y or z", **ro))
    d("force_pairs.split_m", fp.split_m, ParameterDescriptor(description="split plane coordinate [m]", **ro))
    d("force_pairs.hysteresis_m", fp.hysteresis_m, ParameterDescriptor(
        description="a pair switch needs the EE this far past the split plane [m]", **ro))
    d("force_pairs.low_side_pair", list(fp.low_side_pair), ParameterDescriptor(
        description="the pair below the split plane (when the side is not taken from the FD index)", **ro))
    gp = node.get_parameter
    cables = [int(c) for c in gp("force_pairs.cables").value]
    size = int(gp("force_pairs.cables_per_pair").value)
    if size < 1 or len(cables) % size:
        raise ValueError(f"force_pairs.cables: {len(cables)} cables are not groups of {size}")
    return make_force_pairs([cables[i:i + size] for i in range(0, len(cables), size)],
                            str(gp("force_pairs.split_axis").value), float(gp("force_pairs.split_m").value),
                            float(gp("force_pairs.hysteresis_m").value),
                            [int(c) for c in gp("force_pairs.low_side_pair").value], robot.num_cables,
                            where="force_pairs")

