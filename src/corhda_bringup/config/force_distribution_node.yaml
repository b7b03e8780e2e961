# force_distribution_node (corhda_fd): the force plan of every trajectory chunk.
/**:
  ros__parameters:
    robot: corhda
    ee: ee1
    use_sim_time: true
