# The demo graph with the drive side over ADS (docs/bridge.md): ads_bridge in place of hw_sim, talking
# to the PLC emulator (pyads' ADS test server around hw_sim's plant and CiA 402 drive models) on
# 127.0.0.1, deterministic (the emulated PLC waits for each set-point, as hw_sim's lockstep: the
# physics does not depend on machine load). `corhda launch src/corhda_bridge/scenarios/ads_demo.yaml`.
# On a real cell: no plc_emulator, ads_bridge with mode realtime, the PLC's address (CORHDA_ALLOW_SUBNET=1)
# and every node on the wall clock (use_sim_time false, publish_clock false). Each node's package and
# executable are the graph table's (corhda_bringup/config/graph.yaml, by node name).
name: ads_demo
description: full graph, HC-e, EE-1, 100 picks/min, the drives behind the emulated PLC over ADS
composed: false
nodes:
  - name: plc_emulator             # the PLC (listed first: stopped last, after the bridge)
    parameters: {address: 127.0.0.1, mode: deterministic, profile: thesis_like, ee: ee1, axes: corhda}
  - name: ads_bridge
    parameters: {plc_address: 127.0.0.1, mode: deterministic, axes: corhda, publish_clock: true,
                 use_sim_time: false, ee: ee1}
    wait_for: [drive/state]
  - name: hybrid_controller
    params_file: corhda_bringup/config/hybrid_controller.yaml
    wait_for: [drive/command]
  - name: force_distribution_node
    params_file: corhda_bringup/config/force_distribution_node.yaml
    wait_for: [force_plan]
  - name: trajectory_node
    params_file: corhda_bringup/config/trajectory_node.yaml
    wait_for: [plan]
  - name: pick_pose_publisher
    params_file: corhda_bringup/config/pick_pose_publisher.yaml
    parameters: {min_subscribers: 1}   # the trajectory node (corhda launch records nothing)
    required: false
record:
  storage: mcap
  topics: [pick_poses, plan, force_plan, plan_status, drive/command, drive/path, drive/state, controller/status,
           sim/load_cells, sim/ground_truth, /diagnostics]
stop:
  picks: 20
