# Force-controlled cable pairs of CORHDA: which two cables the hybrid controller (HC-e) force-
# controls, on which side of the split plane (thesis section 3.4, Fig. 3.14, L796). A parameter
# of the force distribution and of the controller (their ROS parameters force_pairs.* default
# to this file; corhda_fd/force_pairs.py), not of the robot description (geometry and physics).
schema_version: 1
robot: corhda
force_pairs:
  pairs: [[5, 6], [7, 8]]                 # cable numbers (1-based, Table 4.1)
  split_axis: x
  split_m: 0.6                            # symmetry plane of Table 4.1
  hysteresis_m: 0.01
  low_side_pair: [5, 6]                   # pair used for x < split (cables 5,6 exit at x = 84.5 mm)
assumptions:
  force_pairs.split_m: "Fig. 3.14 only; x = 600 mm is the symmetry plane of Table 4.1 (control.md 2.2)"
  force_pairs.hysteresis_m: "no hysteresis given; 10 mm (control.md 7.2)"
  force_pairs.low_side_pair: "which side gets which pair is only in Fig. 3.14; checked by the FD sensitivity map of corhda_fd"
