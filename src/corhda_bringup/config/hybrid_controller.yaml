# hybrid_controller (corhda_control): HC-e, the hybrid position/force controller without load cells.
/**:
  ros__parameters:
    robot: corhda
    ee: ee1
    controller: hc_e
    use_sim_time: true
