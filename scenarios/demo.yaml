# The main job (`make demo`): the full CORHDA graph in simulation, lockstep.
# Stand-in vision at 100 picks/min; the plant is the declared thesis-like mismatch profile
# (never identical to the controller's model).
name: demo
description: full graph, HC-e, EE-1, 100 picks/min pick-and-place from the bins to the conveyor
composed: false
common_parameters:
  robot: corhda
  ee: ee1
  use_sim_time: true
nodes:
  - name: hw_sim
    package: corhda_hw_sim
    executable: hw_sim
    parameters:
      use_sim_time: false          # it owns time: publishes /clock
      profile: thesis_like
      mode: lockstep
    wait_for: [/corhda/drive/state]
  - name: hybrid_controller
    package: corhda_control
    executable: hybrid_controller
    parameters:
      controller: hc_e
    wait_for: [/corhda/drive/command]
  - name: force_distribution_node
    package: corhda_fd
    executable: force_distribution_node
    wait_for: [/corhda/force_plan]
  - name: trajectory_node
    package: corhda_trajectory
    executable: trajectory_node
    parameters:
      cycle_time_s: 0.6
    wait_for: [/corhda/plan]
  - name: pick_pose_publisher
    package: corhda_tools
    executable: pick_pose_publisher
    parameters:
      rate_per_min: 100.0
      count: 20
      seed: 1
      min_subscribers: 2            # trajectory_node and the recorder matched before the first pose
      start_delay_s: 3.0            # sim time after that match: tensioning is done
    required: false                # it may finish; the graph goes on
  - name: tf_publisher               # world -> corhda_frame (static), corhda_frame -> ee (ground truth)
    package: corhda_tools
    executable: tf_publisher
  - name: marker_publisher           # RViz markers of frame, task boxes, cables, EE
    package: corhda_tools
    executable: marker_publisher
record:
  storage: mcap
  topics:
    - /corhda/pick_poses
    - /corhda/plan
    - /corhda/force_plan
    - /corhda/plan_status
    - /corhda/drive/command
    - /corhda/drive/state
    - /corhda/controller/status
    - /corhda/sim/load_cells
    - /corhda/sim/ground_truth
    - /diagnostics
    - /tf
    - /tf_static
    - /corhda/markers
stop:
  picks: 20
  timeout_s: 600
