# Two-winch test bench of thesis section 5.2 (L1411-1537): two opposite CORHDA winches,
# vertical motion. Cable 1 (upper) is length-controlled, cable 2 (lower) is force-controlled
# with HC-e. Same winch, friction and drive models as CORHDA (L1413). The EE moves along y
# only (dof: 1); orientation is fixed. SI units.

schema_version: 1
name: bench2
num_cables: 2
dof: 1                                      # translation along y only
gravity_mps2: [0.0, -9.81, 0.0]

geometry:
  frame_anchors_m:
    - [0.0, 2.60, 0.0]                      # upper pulley exit
    - [0.0, 0.00, 0.0]                      # lower pulley exit
  ee_anchors_m:
    - [0.0, 0.02, 0.0]
    - [0.0, -0.02, 0.0]
  pulley_radius_m: [0.0, 0.0]               # cables run straight and vertical: point anchors
  swivel_axis:
    - [0.0, 1.0, 0.0]
    - [0.0, -1.0, 0.0]
  pulley_reference_point_m: [1.0, 1.3, 0.0]
  cable_diameter_m: 0.003
  drum_to_pulley_length_m: 1.288
  pick_offset_m: [0.0, 0.0, 0.0]
  frame_box_m:
    min: [-0.5, 0.0, -0.5]
    max: [0.5, 2.6, 0.5]

end_effectors:
  default: loadcell
  loadcell:                                 # Laumas SA 60 kg load cell as the EE (L1415)
    mass_kg: 0.4
    com_m: [0.0, 0.0, 0.0]
    inertia_kgm2:
      - [1.0e-4, 0.0, 0.0]
      - [0.0, 1.0e-4, 0.0]
      - [0.0, 0.0, 1.0e-4]
    payload_kg: 0.0
  dummy:                                    # same size, no load cell (L1415)
    mass_kg: 0.4
    com_m: [0.0, 0.0, 0.0]
    inertia_kgm2:
      - [1.0e-4, 0.0, 0.0]
      - [0.0, 1.0e-4, 0.0]
      - [0.0, 0.0, 1.0e-4]
    payload_kg: 0.0

tension:
  f_min_n: 20.0
  f_min_fd_n: 30.0
  f_max_n: 350.0

cable:
  axial_stiffness_n: 1.0e5
  damping_time_s: 1.0e-3

winch:
  drum_radius_m: 0.020
  inertia_kgm2: 195.3e-6
  encoder_counts_per_rev: 262144
  torque_nominal_nm: 2.1
  torque_max_nm: 9.1
  speed_max_rpm: 9000.0

friction:
  v_low_mps: 0.05
  v_high_mps: 15.0
  positive: [-1.86e-2, 5.14e-4, -3.38e-4, -3.02e-2]
  negative: [-1.64e-2, -5.18e-4, 3.86e-4, 5.55e-2]

drive:
  fe_per_torque_counts_per_nm: 5144.71
  velocity_gain: 0.081
  position_gain_per_s: 100.0
  period_s: 0.001

task:
  home_pose: [0.0, 1.3, 0.0, 0.0, 0.0, 0.0]
  bins: []
  conveyor: []

assumptions:
  geometry.frame_anchors_m: "bench height not given; 2.6 m leaves room for the 1.5 m fast moves (L1526)"
  geometry.ee_anchors_m: "two attachments on the load cell (L1415), 40 mm apart"
  geometry.pulley_radius_m: "vertical straight cables: point-anchor model"
  end_effectors.loadcell.mass_kg: "m_EE of Eq. 5.6 not given; ~0.4 kg for a 60 kg S-beam (control.md 7.1)"
  end_effectors.dummy.mass_kg: "same size as the load cell (L1415)"
  cable.axial_stiffness_n: "as corhda.yaml"
  task.home_pose: "mid-height of the assumed bench"
