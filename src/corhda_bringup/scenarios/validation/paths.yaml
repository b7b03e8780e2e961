# CORHDA force-tracking tests of thesis Table 5.16 (section 5.3.1, L1541-1579): HC-e vs IKC.
# v_max / a_max per test come from thesis_tables.yaml (table_5_16), the thesis's own numbers
# per cable from thesis_tables.yaml (corhda_tests, Tables 5.18-5.37).
# Read by corhda_eval.validation (in-process lockstep runs, corhda_eval.closed_loop); these
# are not launcher scenarios (the ROS graph of scenarios/*.yaml is another tool).
#
# The thesis gives the paths only as drawings (Figs. 5.19-5.57); the geometry here is an
# ASSUMPTION, written down under `assumptions`.
section: paths
ee: ee2                       # the load-cell EE, 1.58 kg (L1549)
profile: thesis_like          # declared plant mismatch (corhda_hw_sim/config/plant_thesis_like.yaml)
cycles: 2                     # "each test is 2 cycles" (L1547)
hold_after_s: 0.2
stroke_m: 0.46                # rectilinear paths
jerk_fraction: 0.18181818     # t_j / t_a of the bench law (2/11, control.md 4.2)
paths:
  "1":
    title: rectilinear pure translation in the region of pair 7,8
    type: line
    start: [0.80, 1.15, 0.67, 0.0, 0.0, 0.0]
    end:   [0.80, 1.15, 1.13, 0.0, 0.0, 0.0]
    tests: ["11", "12", "13", "14", "15"]
  "2":
    title: rectilinear pure translation in the region of pair 5,6 (mirror of path 1)
    type: line
    start: [0.40, 1.15, 0.67, 0.0, 0.0, 0.0]
    end:   [0.40, 1.15, 1.13, 0.0, 0.0, 0.0]
    tests: ["21", "22", "23", "24"]
  "3":
    title: rectilinear pure translation crossing x = 0.6 m (pair switch 5,6 <-> 7,8)
    type: line
    start: [0.37, 1.15, 0.90, 0.0, 0.0, 0.0]
    end:   [0.83, 1.15, 0.90, 0.0, 0.0, 0.0]
    tests: ["31", "32", "33"]
  "4":
    title: elliptical pure translation crossing x = 0.6 m (pair switch), two revolutions
    type: ellipse
    centre: [0.60, 1.15, 0.90]
    semi_axes_xz_m: [0.22, 0.30]
    revolutions: 2
    law: {t_a: 0.25, t_j: 0.05}
    tests: ["41", "42", "43", "44"]
  "5":
    title: rectilinear rototranslation in the region of pair 5,6
    type: line
    start: [0.40, 1.15, 0.67, -0.25, 0.0, -0.15]
    end:   [0.40, 1.15, 1.13, 0.25, 0.0, 0.15]
    tests: ["51", "52", "53", "54"]
quick:
  tests: ["11", "21", "31", "51"]
  cycles: 1
table_5_17:                   # IKC with f'_min = 50 N (indices still with f_min = 20 N), L1592-1605
  tests: ["31", "32"]
  fd_f_min_n: 50.0
assumptions:
  paths.1: "a 0.46 m segment along z at x = 0.80 m, y = 1.15 m (R = I): inside the 7,8 region, away from the workspace border"
  paths.2: "the mirror of path 1 about x = 0.6 m (L1581: mirror setups)"
  paths.3: "0.46 m along x through the split plane at the frame centre (y = 1.15, z = 0.90)"
  paths.4: "ellipse in the plane y = 1.15 m, semi-axes 0.22 m (x) and 0.30 m (z); the angle follows one double-S (t_a = 0.25, t_j = 0.05 in units of T) over both revolutions, so v^2/a_max = 0.300 m as Table 5.16 tests 41 and 44 (0.300); T is set from v_max, a_max follows"
  paths.5: "path 2's segment with eps_x -0.25 -> +0.25 rad and eps_z -0.15 -> +0.15 rad along the same law (L1543)"
  stroke_m: "v_max^2/a_max = 0.30 m for paths 1-3 with the bench law gives 0.46 m (control.md 4.3.1 [ASSUMPTION]); every rectilinear test is a double-S (jerk fraction of the bench law) whose peaks are exactly the Table 5.16 v_max and a_max on this stroke (DoubleS.from_peaks)"
  cycles: "a cycle is there and back (rectilinear) or one revolution (ellipse); each run is 2 cycles, rest to rest, no dwell at the ends"
  start: "each test starts at rest at its first point: homing at the home pose with slack cables, EE at the start pose with straight slack cables, start-up tensioning, 0.1 s hold"
