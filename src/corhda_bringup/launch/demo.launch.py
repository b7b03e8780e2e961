"""`make demo`'s graph: sim.launch.py plus the vision stand-in (100 picks/min, 20 picks)."""

from corhda_bringup.graph import graph


def generate_launch_description():
    return graph(["hw_sim", "hybrid_controller", "force_distribution_node", "trajectory_node",
                  "pick_pose_publisher", "tf_publisher", "marker_publisher"])
