# marker_publisher (corhda_viz): RViz markers of frame, task boxes, cables, EE.
/**:
  ros__parameters:
    robot: corhda
    use_sim_time: true
