"""Everything but hw_sim, for real servo drives behind a bridge that speaks the drive topics
(src/corhda_msgs/README.md, "Replacing hw_sim"): wall clock, no lockstep, the EE pose on TF from
the controller's reference pose.

``bridge:=ads`` also starts the ADS servo bridge to the cell's TwinCAT PLC (corhda_bridge,
docs/bridge.md; ``plc_address:=`` / ``ams_net_id:=`` the PLC's, else config/ads_bridge.yaml's): a
managed node like hw_sim, configured and activated before the controller. On Ctrl-C ros2 launch
signals every node at once: the controller makes its controlled stop and the bridge keeps answering
it until the drives are disabled (its drain, docs/safety.md's stop order), then ends the stream.
``bridge:=none`` (the default): the drive side is started elsewhere.
"""

from corhda_bringup.graph import graph
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch.utilities import perform_substitutions

WALL_CLOCK = {"use_sim_time": False}
BRIDGES = ("none", "ads")


def _graph(context, *args, **kwargs):
    bridge = perform_substitutions(context, [LaunchConfiguration("bridge")])
    if bridge not in BRIDGES:
        raise ValueError(f"bridge:={bridge}: expected one of {', '.join(BRIDGES)}")
    names = ["hybrid_controller", "force_distribution_node", "trajectory_node", "tf_publisher", "marker_publisher"]
    overrides = {"hybrid_controller": {**WALL_CLOCK, "mode": "realtime"},
                 "force_distribution_node": WALL_CLOCK, "trajectory_node": WALL_CLOCK,
                 "tf_publisher": {**WALL_CLOCK, "source": "controller"}, "marker_publisher": WALL_CLOCK}
    if bridge == "ads":
        plc = {k: perform_substitutions(context, [LaunchConfiguration(k)]) for k in ("plc_address", "ams_net_id")}
        names.insert(0, "ads_bridge")            # the drive side first: configured and activated before
        overrides["ads_bridge"] = {**WALL_CLOCK, **{k: v for k, v in plc.items() if v}}
    return [graph(names, overrides=overrides)]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("bridge", default_value="none", choices=list(BRIDGES),
                              description="the drive side this launch starts: none (elsewhere) | ads (ADS to TwinCAT)"),
        DeclareLaunchArgument("plc_address", default_value="", description="bridge:=ads: the PLC's IPv4 address"),
        DeclareLaunchArgument("ams_net_id", default_value="", description="bridge:=ads: the PLC's AMS net id"),
        OpaqueFunction(function=_graph),
    ])
