# Force-controlled cable of the two-winch test bench (thesis section 5.2): the lower cable (L1419).
schema_version: 1
robot: bench2
force_pairs:
  pairs: [[2]]
  split_axis: x
  split_m: 0.0
  hysteresis_m: 0.0
  low_side_pair: [2]
