# pick_pose_publisher (corhda_vision): the vision stand-in of the demo.
/**:
  ros__parameters:
    robot: corhda
    rate_per_min: 100.0
    count: 20
    seed: 1
    min_subscribers: 2            # trajectory_node and the recorder matched before the first pose
    start_delay_s: 3.0            # sim time after that match: tensioning is done
    use_sim_time: true
