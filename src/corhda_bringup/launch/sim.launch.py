"""The CORHDA graph in simulation without a pick source: hw_sim (lockstep, thesis-like plant),
hybrid_controller, force distribution, trajectory, TF and markers. Pick poses come from outside
(geometry_msgs/PoseStamped on <namespace>/pick_poses)."""

from corhda_bringup.graph import graph


def generate_launch_description():
    return graph(["hw_sim", "hybrid_controller", "force_distribution_node", "trajectory_node", "tf_publisher",
                  "marker_publisher"])
