# tf_publisher (corhda_viz): world -> corhda_frame (static), corhda_frame -> ee. The EE pose is
# the ground truth in simulation; hardware.launch.py sets source: controller (its reference pose).
/**:
  ros__parameters:
    robot: corhda
    use_sim_time: true
