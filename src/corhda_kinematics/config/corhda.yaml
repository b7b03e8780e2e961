# CORHDA robot description: the CONTROLLER's model of the robot.
# SI units throughout (m, kg, N, s, rad) except encoder counts (*_counts).
# Thesis line numbers: ../shared/seed/corhda_thesis.md (Lnnn). Every value that the
# thesis does not give is listed under `assumptions:` at the end with its reasoning;
# the loader refuses a file whose assumption list names a key that does not exist.
# The simulator's truth lives in corhda_hw_sim plant profiles, not here.
# Geometry and physics only: the controller's gains and safety limits are its parameters
# (corhda_control/config/corhda.yaml), the force-controlled pairs the FD's (corhda_fd/config/corhda.yaml).

schema_version: 1
name: corhda
num_cables: 8
gravity_mps2: [0.0, -9.81, 0.0]          # +y up (L1070, L884); g value assumed

geometry:
  # Table 4.1 (L888-898): A_0,i in the fixed frame O-xyz [m]
  frame_anchors_m:
    - [0.0500, 1.4500, 0.1245]
    - [0.0500, 1.4500, 1.6755]
    - [1.1500, 1.4500, 1.6755]
    - [1.1500, 1.4500, 0.1245]
    - [0.0845, 0.9500, 0.0500]
    - [0.0845, 0.9500, 1.7500]
    - [1.1155, 0.9500, 1.7500]
    - [1.1155, 0.9500, 0.0500]
  # Table 4.1: B_i in the EE frame O'-x'y'z' [m]
  ee_anchors_m:
    - [-0.0600, 0.0000, -0.0155]
    - [-0.0600, 0.0000, 0.0155]
    - [0.0600, 0.0000, 0.0155]
    - [0.0600, 0.0000, -0.0155]
    - [-0.0155, 0.1000, -0.0600]
    - [-0.0155, 0.1000, 0.0600]
    - [0.0155, 0.1000, 0.0600]
    - [0.0155, 0.1000, -0.0600]
  # Swivel pulleys (L1057, L1070): swivel axes parallel to gravity.
  pulley_radius_m: [0.02, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02]
  swivel_axis:                              # j_fp,i: direction the cable travels into the pulley
    - [0.0, 1.0, 0.0]
    - [0.0, 1.0, 0.0]
    - [0.0, 1.0, 0.0]
    - [0.0, 1.0, 0.0]
    - [0.0, -1.0, 0.0]
    - [0.0, -1.0, 0.0]
    - [0.0, -1.0, 0.0]
    - [0.0, -1.0, 0.0]
  # i_fp,i (swivel angle phi = 0) points horizontally from A_0,i towards this point
  pulley_reference_point_m: [0.6, 1.2, 0.9]
  cable_diameter_m: 0.003                   # L1055
  drum_to_pulley_length_m: 1.288            # L1063 (quoted value; see assumptions)
  pick_offset_m: [0.0, -0.15, 0.0]          # P' in the EE frame; |P O'| = 150 mm (L886)
  frame_box_m:                              # frame footprint 1200 x 1800 (L884)
    min: [0.0, 0.0, 0.0]
    max: [1.2, 1.6, 1.8]

end_effectors:
  default: ee1
  ee1:                                      # light prototype, no gripper (L1088)
    mass_kg: 0.65
    com_m: [0.0, 0.05, 0.0]                 # d: O' -> G, in the EE frame
    inertia_kgm2:                           # about G, EE frame
      - [1.3217e-3, 0.0, 0.0]
      - [0.0, 1.5600e-3, 0.0]
      - [0.0, 0.0, 1.3217e-3]
    payload_kg: 0.0                         # optional payload carried at P
  ee2:                                      # with load cells (L1104)
    mass_kg: 1.58
    com_m: [0.0, 0.05, 0.0]
    inertia_kgm2:
      - [3.2127e-3, 0.0, 0.0]
      - [0.0, 3.7920e-3, 0.0]
      - [0.0, 0.0, 3.2127e-3]
    payload_kg: 0.0

tension:
  f_min_n: 20.0                             # true slack limit (L667)
  f_min_fd_n: 30.0                          # f'_min used by the force distribution (L923, L1579)
  f_max_n: 350.0                            # L923

cable:
  axial_stiffness_n: 1.0e5                  # k of Eq. 2.55 (= EA)
  damping_time_s: 1.0e-3                    # Kelvin-Voigt: c = damping_time * k / l

winch:
  drum_radius_m: 0.020                      # L1026
  inertia_kgm2: 195.3e-6                    # J_D, all moving parts on the shaft (L1051)
  encoder_counts_per_rev: 262144            # L747
  torque_nominal_nm: 2.1                    # L1026
  torque_max_nm: 9.1                        # L1026
  speed_max_rpm: 9000.0                     # L1026

friction:                                   # Eq. 3.3, Table 3.6 (L697-701): f [N], v [m/s], tau [Nm]
  v_low_mps: 0.05                           # L682
  v_high_mps: 15.0                          # L682
  positive: [-1.86e-2, 5.14e-4, -3.38e-4, -3.02e-2]   # c1p..c4p (v > 0: paying out)
  negative: [-1.64e-2, -5.18e-4, 3.86e-4, 5.55e-2]    # c1n..c4n (v < 0: reeling in)

drive:
  fe_per_torque_counts_per_nm: 5144.71      # c'_f of Eq. 3.8 (L747)
  velocity_gain: 0.081                      # K_p of the pure-P velocity loop (L743), N m s/rad
  position_gain_per_s: 100.0                # K_pos so that K_pos*K_p*counts/rad matches c'_f
  period_s: 0.001                           # drive cycle: one CSP set-point per cable per 1 ms (L739)


task:
  home_pose: [0.6, 1.1, 0.9, 0.0, 0.0, 0.0]   # O' pose held at start-up and when idle [m, rad]
  # Layout (docs/task_layout.md): the bins' 300 mm side along x, side by side, their 420 mm
  # side along z towards the belt; the belt runs along x at z = 1.00-1.20; 80 mm gap between
  # the bin walls and the belt. 900 mm = bin bottom and belt surface; boxes bound the pick point P.
  bins:                                     # two bins 420 x 300 x 100 mm at 900 mm (L872)
    - {min: [0.30, 0.90, 0.50], max: [0.60, 1.00, 0.92]}
    - {min: [0.60, 0.90, 0.50], max: [0.90, 1.00, 0.92]}
  conveyor:                                 # 200 mm wide belt (L872); its central 600 mm (L886)
    - {min: [0.30, 0.90, 1.00], max: [0.90, 1.00, 1.20]}

assumptions:
  gravity_mps2: "g = 9.81 m/s^2 is not stated; +y up follows from the pulley heights (models.md 1.2)"
  geometry.pulley_radius_m: "not given (L1057); 20 mm ~ 7x the 3 mm rope, same order as the drum (models.md 6 #1)"
  geometry.swivel_axis: "only 'parallel to gravity' is given (L1070); +y upper / -y lower gives the 90-180 deg wraps of L658 (models.md 1.3 #5)"
  geometry.pulley_reference_point_m: "pulley mounting frames not given; phi = 0 faces the frame centre (models.md 6 #2)"
  geometry.drum_to_pulley_length_m: "Eq. 4.4 gives 644 mm but the text quotes 1288 mm (control.md 8 #12); used only as extra free cable length"
  geometry.pick_offset_m: "150 mm is given (L886), the direction -y' (below the EE) is from L2080-2082"
  geometry.frame_box_m: "FRS origin on the floor at a frame corner (models.md 6 #6)"
  end_effectors.ee1.com_m: "CoM at the centroid of the B_i, as the thesis did for its optimisation (L960)"
  end_effectors.ee1.inertia_kgm2: "solid box 120x100x120 mm spanning the B_i (models.md 6 #4)"
  end_effectors.ee2.com_m: "as ee1"
  end_effectors.ee2.inertia_kgm2: "ee1 box scaled by 1.58/0.65"
  end_effectors.ee1.payload_kg: "the prototype has no gripper (L1074)"
  end_effectors.ee2.payload_kg: "no payload in the validation tests"
  cable.axial_stiffness_n: "k not given; < 1 % working stretch and 950 kg break imply EA ~ 1e5 N (control.md 7.1)"
  cable.damping_time_s: "no damping data; small Kelvin-Voigt term (control.md 7.1)"
  winch.inertia_kgm2: "195.3 kg mm^2 read as the total including the rotor (models.md 3.6 ambiguity)"
  drive.velocity_gain: "units of K_p = 0.081 not given; read as N m s/rad (control.md 3.4.2)"
  drive.position_gain_per_s: "drive internals not given; K_pos*K_p = 8.11 N m/rad reproduces c'_f (control.md 7.1)"
  task.home_pose: "not in the thesis; the centre of the frame between the pulley layers (models.md 3.2 sanity pose)"
  task.bins: "layout only in Fig. 4.1 (models.md 6 #7); chosen inside the statically wrench-feasible region (R = I) and symmetric about x = 0.6 m, 300 mm side along x; 900 mm read as the bin bottom (docs/task_layout.md)"
  task.conveyor: "belt along x, 200 mm in z, 80 mm beyond the bins; its central 600 mm (the bins' x span) is the task workspace part; y 0.90-1.00 = belt surface + 100 mm for P (docs/task_layout.md)"
