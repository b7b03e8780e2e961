# Positioning accuracy and repeatability of thesis section 5.3.2 (L2066-2133, Table 5.38): 71
# points of the pick point P on 3 layers, each approached 3 consecutive times, EE-2, R = I.
# The thesis's errors come from an uncalibrated (CAD) geometry (L2115-2124). The plant here is
# the thesis_like profile with a declared, larger frame-anchor perturbation; compare the
# repeatability and HC-e vs IKC, not the absolute error.
section: accuracy
ee: ee2
profile: thesis_like
perturbation:                 # replaces the profile's geometry_offsets_m.frame_anchors [m]
  frame_anchors:              # seeded N(0, 3 mm) per coordinate (numpy default_rng(2024)), listed here
    - [0.0031, 0.0049, 0.0034]
    - [-0.0029, -0.0042, 0.0002]
    - [0.0026, 0.0015, 0.0054]
    - [0.0023, 0.0019, -0.0022]
    - [-0.0033, 0.0045, 0.0001]
    - [0.0024, -0.0041, -0.0013]
    - [-0.0039, -0.0023, 0.0027]
    - [-0.0044, -0.0016, 0.0005]
layers:                       # P grid: height y_P [m], nx x nz points over x_range, z_range
  - {y_m: 0.88, nx: 5, nz: 5}
  - {y_m: 0.93, nx: 5, nz: 5}
  - {y_m: 0.98, nx: 7, nz: 3}
x_range_m: [0.30, 0.90]
z_range_m: [0.55, 1.25]
approach:
  retract_m: 0.03             # each approach comes down from 30 mm above the point (+y)
  move_s: 0.3                 # 3-4-5 law for the approach and the retract
  dwell_s: 0.4                # at the point; P is averaged over the last average_s
  average_s: 0.1
  transfer_v_mps: 0.5         # to the next point: T = max(0.3 s, 1.875 d / v)
  repetitions: 3
controllers: [hce, ikc]
quick:
  points: 6
  repetitions: 2
assumptions:
  grid: "Fig. 5.63 is only a drawing: 25 + 25 + 21 = 71 points on three layers 50 mm apart inside the task workspace (bins and conveyor in x, z), P = O' + R P' with P' = (0, -0.15, 0)"
  approach: "'approached 3 consecutive times' (L2098): three descents from 30 mm above, the first one after the transfer from the previous point"
  error: "error = true P - commanded P per axis; repeatability = standard deviation of the 3 measured P per axis; xyz = Euclidean norm (of the error, of the per-axis deviations)"
  perturbation: "frame anchors off by sigma 3 mm (the thesis's CAD-vs-built error is unknown); the other thesis_like mismatches stay (pulley radius 21 mm, EA -20 %, EE anchor errors)"
