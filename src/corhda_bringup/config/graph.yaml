# The CORHDA graph table: every node the graph starts, by node name. The one source of each node's
# package, executable and lifecycle:
# - the launch files (corhda_bringup.graph) start these names with these packages and executables,
#   a managed node as a LifecycleNode driven through configure and activate;
# - the project's launcher (`corhda launch`, `corhda demo`: corhda_launch.launcher) starts a managed
#   node with autostart false and drives it the same way, and composes a node by its `composable` class;
# - a scenario's node of one of these names may leave out package and executable (they are taken
#   from here); a scenario stating them otherwise is refused (corhda_launch.scenario).
# Read through corhda_launch.scenario.graph_table (installed to share/corhda_bringup/config/).
#
# managed: a lifecycle node (started with autostart false, configured and activated by its launcher,
#   the drive side first). composable: module:Class of the node for composed mode (`composed: true`);
#   absent: it runs only as a process of its own.
nodes:
  hw_sim:                          # the simulated drive side (plant, drives, load cells)
    package: corhda_hw_sim
    executable: hw_sim
    managed: true
    composable: corhda_hw_sim.hw_sim_node:HwSimNode
  plc_emulator:                    # the emulated TwinCAT PLC behind ads_bridge (corhda demo --bridge ads)
    package: corhda_bridge
    executable: plc_emulator
  ads_bridge:                      # the drive side over ADS, in place of hw_sim (docs/bridge.md)
    package: corhda_bridge
    executable: ads_bridge
    managed: true
  hybrid_controller:
    package: corhda_control
    executable: hybrid_controller
    managed: true
    composable: corhda_control.hybrid_controller_node:HybridControllerNode
  force_distribution_node:
    package: corhda_fd
    executable: force_distribution_node
    composable: corhda_fd.force_distribution_node:ForceDistributionNode
  trajectory_node:
    package: corhda_trajectory
    executable: trajectory_node
    composable: corhda_trajectory.trajectory_node:TrajectoryNode
  pick_pose_publisher:             # the vision stand-in
    package: corhda_vision
    executable: pick_pose_publisher
    composable: corhda_vision.pick_pose_publisher:PickPosePublisher
  tf_publisher:
    package: corhda_viz
    executable: tf_publisher
    composable: corhda_viz.tf_publisher:TfPublisher
  marker_publisher:
    package: corhda_viz
    executable: marker_publisher
    composable: corhda_viz.marker_publisher:MarkerPublisher
  foxglove_live:                   # the Foxglove live view (corhda demo --foxglove)
    package: corhda_viz
    executable: foxglove_live
