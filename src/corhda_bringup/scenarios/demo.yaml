# The main job (`make demo`): the full CORHDA graph in simulation, lockstep.
# Stand-in vision at 100 picks/min; the plant is the declared thesis-like mismatch profile
# (never identical to the controller's model). Each node's parameters are its params file in
# corhda_bringup/config/, the same file `ros2 launch corhda_bringup demo.launch.py` loads; its package,
# executable and lifecycle are the graph table's (config/graph.yaml, by node name); topic names are
# relative to the namespace (default corhda: /corhda/drive/state).
name: demo
description: full graph, HC-e, EE-1, 100 picks/min pick-and-place from the bins to the conveyor
composed: false
nodes:
  - name: hw_sim
    params_file: corhda_bringup/config/hw_sim.yaml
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
    required: false                # it may finish; the graph goes on
  - name: tf_publisher               # world -> corhda_frame (static), corhda_frame -> ee (ground truth)
    params_file: corhda_bringup/config/tf_publisher.yaml
  - name: marker_publisher           # RViz markers of frame, task boxes, cables, EE
    params_file: corhda_bringup/config/marker_publisher.yaml
record:                            # relative names: in the graph's namespace
  storage: mcap
  topics:
    - pick_poses
    - plan
    - force_plan
    - plan_status
    - drive/command
    - drive/state
    - drive/record                 # the drive side's batched record: every cycle, lossless (the report's drives)
    - controller/status
    - sim/load_cells
    - sim/ground_truth
    - /diagnostics
    - /tf
    - /tf_static
    - markers
stop:
  picks: 20
  timeout_s: 600
