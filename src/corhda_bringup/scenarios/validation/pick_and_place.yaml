# Pick-and-place cycles: the 100 picks/min benchmark (thesis section 4.1, L902-921;
# corhda_kinematics.planner.benchmark_cycle, EE-1), the limits sweep (fastest cycle at which
# every cable stays >= 20 N), and the in-process replay of the live ROS demo
# (scenarios/demo.yaml) whose HC-e faulted with "cable 6 slack or broken".
section: pick_and_place
ee: ee1
profile: thesis_like
benchmark:
  cycles: 3                   # back to back, closed cycle (starts and ends above the place)
  controllers: [hce, hce_thesis, ikc]
limits:
  cycle_times_s: [0.6, 0.7, 0.8, 0.9, 1.0, 1.2, 1.5, 2.0]
  cycles: 2
  controllers: [hce, hce_thesis, ikc]
  f_limit_n: 20.0
plants:                       # the benchmark cycle on the exact plant and with one truth parameter changed
  cycles: 2
  kinds: [hce, hce_before_r3, hce_thesis]
  mismatch: thesis_like       # the plant the exact one is compared with in the text
  profiles:
    nominal: {base: nominal, changes: {}}
    thesis_like: {base: thesis_like, changes: {}}
    damping_1.5ms: {base: nominal, changes: {robot_overrides.cable.damping_time_s: 1.5e-3}}
    damping_0.3ms: {base: nominal, changes: {robot_overrides.cable.damping_time_s: 3.0e-4}}
    ea_0.8: {base: nominal, changes: {robot_overrides.cable.axial_stiffness_n: 8.0e+4}}
    ea_1.5: {base: nominal, changes: {robot_overrides.cable.axial_stiffness_n: 1.5e+5}}
    inertia_368: {base: nominal, changes: {robot_overrides.winch.inertia_kgm2: 368.3e-6}}
demo:                         # what scenarios/demo.yaml runs through DDS
  seed: 1                     # pick_pose_publisher seed (uniform in the bins, no tilt)
  publisher_count: 5          # poses drawn by the publisher (the draw depends on it; 5: the live demo's run)
  demo_yaml_count: 20         # scenarios/demo.yaml draws 20: checked too
  picks: 5
  dwell_s: 0.1                # trajectory_node dwell_pick_s / dwell_place_s defaults
  lift_m: 0.1
  cycle_times_s: [0.6, 0.7, 0.8, 0.9, 1.0, 1.2]
  homing: pretensioned        # hw_sim starts pretensioned (static_tensions), the controller homes with the hold FD
  tension_ramp_s: 1.0         # controller default
quick:
  limits_cycle_times_s: [0.6, 1.0, 1.5]
  cycles: 1
  demo_cycle_times_s: [0.6, 1.0]
  demo_picks: 2
assumptions:
  scaling: "limits: the benchmark cycle scaled in time (cycle and dwell x T/0.6 s, same path and law), so peak speed ~ 1/T and peak acceleration ~ 1/T^2"
  slack_stops: "the runs of the limits and the demo sweep disarm the controller's stops to see the true tensions; whether the armed estimate stop would trip is computed from the recorded estimate with the controller's threshold and debounce"
  plants: "one parameter at a time from the exact plant: the two of thesis_like that differ most in the dynamics (cable damping and EA) each way, and the natural reading of the thesis's winch text (rotor 173 + drum 195.3 kg mm^2)"
