# force_distribution_node (corhda_fd): the force plan of every trajectory chunk.
# The force pairs (force_pairs.*) default to corhda_fd/config/<robot>.yaml, as the controller's:
# set them for both nodes or for neither.
/**:
  ros__parameters:
    robot: corhda
    ee: ee1
    use_sim_time: true
