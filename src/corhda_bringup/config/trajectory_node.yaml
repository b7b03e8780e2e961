# trajectory_node (corhda_trajectory): pick poses in, planned cycles out.
/**:
  ros__parameters:
    robot: corhda
    cycle_time_s: 0.6             # planned pick-and-place cycle: 100 picks/min
    use_sim_time: true
