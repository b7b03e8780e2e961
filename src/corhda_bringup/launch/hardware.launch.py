"""Everything but hw_sim, for real servo drives behind a bridge that speaks the drive topics
(src/corhda_msgs/README.md, "Replacing hw_sim"): wall clock, no lockstep, the EE pose on TF from
the controller's reference pose."""

from corhda_bringup.graph import graph

WALL_CLOCK = {"use_sim_time": False}


def generate_launch_description():
    return graph(["hybrid_controller", "force_distribution_node", "trajectory_node", "tf_publisher",
                  "marker_publisher"],
                 overrides={"hybrid_controller": {**WALL_CLOCK, "lockstep": False},
                            "force_distribution_node": WALL_CLOCK, "trajectory_node": WALL_CLOCK,
                            "tf_publisher": {**WALL_CLOCK, "source": "controller"},
                            "marker_publisher": WALL_CLOCK})
