# Plant population of `corhda robustness` (issue R3): truth plants the controller's model
# (src/corhda_kinematics/config/corhda.yaml) does not know, sampled around it. Read by
# corhda_eval.robustness; docs/robustness.md is generated from this file and the sweep's
# results (no number in that document is typed into its generator).
section: robustness
base_profile: nominal            # every sampled plant starts from plant_nominal.yaml (truth = model) ...
population:                      # ... and changes these (independent draws per plant)
  cable_ea_factor:       {dist: uniform, low: 0.5, high: 1.5, key: robot_overrides.cable.axial_stiffness_n,
                          reason: "EA of the 3 mm Dyneema is not given; control.md 7.1 range 5e4-1.5e5 N"}
  cable_damping_s:       {dist: loguniform, low: 3.0e-4, high: 3.0e-3, key: robot_overrides.cable.damping_time_s,
                          reason: "no damping data; Kelvin-Voigt time 0.3-3 ms"}
  winch_inertia_kgm2:    {dist: uniform, low: 195.0e-6, high: 400.0e-6, key: robot_overrides.winch.inertia_kgm2,
                          reason: "195.3 kg mm^2 (all parts, L1051) to rotor 173 + drum 195.3 (models.md 3.6 ambiguity)"}
  friction_scale:        {dist: uniform, low: 0.7, high: 1.5, key: friction.scale,
                          reason: "identified on one winch and applied to all (L658-665); plant = model x (0.7-1.5)"}
  stiction_nm:           {dist: uniform, low: 0.0, high: 0.04, key: friction.stiction_nm,
                          reason: "the controller models no static friction (L613, control.md 7.1)"}
  fe_gain_factor:        {dist: uniform, low: 0.9, high: 1.1, key: drive,
                          reason: "c'_f +-10 % through the drive gains: K_pos and K_v share the factor (split drawn)"}
  pulley_radius_offset_m: {dist: uniform, low: -1.0e-3, high: 1.0e-3, per_cable: true,
                          key: robot_overrides.geometry.pulley_radius_m,
                          reason: "pulley radius not given (L1057); +-1 mm per pulley"}
  frame_anchor_sigma_m:  {dist: normal_sigma, value: 1.5e-3, per_cable: 3, key: geometry_offsets_m.frame_anchors,
                          reason: "uncalibrated geometry dominates the thesis accuracy (L2115-2124)"}
  ee_anchor_sigma_m:     {dist: normal_sigma, value: 3.0e-4, per_cable: 3, key: geometry_offsets_m.ee_anchors,
                          reason: "printed EE tolerances"}
  ee_mass_factor:        {dist: uniform, low: 0.9, high: 1.1, key: ee_mass,
                          reason: "EE mass +-10 % (gripper, screws, cable ends)"}
  torque_noise_nm:       {dist: uniform, low: 0.02, high: 0.05, key: noise.torque_nm,
                          reason: "torque noise sigma 0.02-0.05 N m (control.md 7.1)"}
  fe_noise_counts:       {dist: uniform, low: 20.0, high: 50.0, key: noise.fe_counts,
                          reason: "FE noise 20-50 counts, cleaner than torque (L710, control.md 7.1)"}
  current_time_constant_s: {dist: uniform, low: 1.0e-4, high: 4.0e-4, key: drive.current_time_constant_s,
                          reason: "current loop not given; 0.1-0.4 ms first-order lag"}
  # the EE's random disturbance wrench (hw_sim: first-order Gauss-Markov per axis, stationary sigma; issue U4)
  disturbance_force_n:   {dist: uniform, low: 0.0, high: 3.0, key: disturbance.random_force_n, stream: 1,
                          reason: "EE-2's power cable pulls on the EE (thesis L1581); sigma per axis 0-3 N (issue U4)"}
  disturbance_moment_nm: {dist: uniform, low: 0.0, high: 0.3, key: disturbance.random_moment_nm, stream: 1,
                          reason: "the same cable's moment about G: sigma per axis 0-0.3 N m (issue U4)"}
  disturbance_correlation_s: {dist: loguniform, low: 0.01, high: 1.0, key: disturbance.correlation_time_s, stream: 1,
                          reason: "no data: from a cable's swing within a pick stroke (10 ms) to a slow drag over cycles (1 s)"}
fixed:                           # the same for every plant
  noise.load_cell_n: 0.5
scenarios:
  benchmark:                     # the 100 picks/min cycle (planner.benchmark_cycle), EE-1
    ee: ee1
    cycles: 2
  paths:                         # thesis tests on EE-2 (paths.yaml): a slow one on path 1 and the pair switch of path 3
    ee: ee2
    tests: ["11", "31"]
    cycles: 1
  max_dynamics:                  # EE-1 on the symmetry plane at 8.8 m/s, 255 m/s^2 (max_dynamics.yaml)
    ee: ee1
    run: [8.8, 255.0]
    cycles: 1
pass:                            # a run passes when every true tension stays >= f_min and FC id2 <= this
  f_min_n: 20.0                  # L667
  fc_id2_max_pct: 10.0           # thesis: HC-e id2 < 10 % on the FC cables (L1581)
  fc_min_share: 0.1              # a cable counts as FC in a run when force-controlled for >= 10 % of its samples
  fc_min_share_reason: "A cable that is force-controlled only for the few samples of a pair handover (a plan starting in the hysteresis band of the split plane hands the hold pair over within a few ms) has no meaningful tracking index; the thesis computes id2 for the FC pair of each test."
targets:                         # issue R3
  kind: hce_commissioned
  scenario: benchmark
  pass_rate_min: 0.95
hard_corner:                     # corhda robustness --hard-corner (issue U4)
  parameters: [cable_damping_s, winch_inertia_kgm2, friction_scale]   # low cable damping, heavy winches, friction
  share: 0.1                     # the worst 10 % of the population by the composite score
calibration:                     # kind hce_calibrated (--calibrate): corhda calibrate over the commissioning
  ee: ee1
  poses: 60                      # held poses (corhda calibrate's default)
kinds:                           # reported side by side
  hce_calibrated: "improved HC-e on the commissioned and self-calibrated model (corhda commission, corhda calibrate)"
  hce_commissioned: "improved HC-e on the commissioned model (corhda commission)"
  hce_commissioned_floor0: "hce_commissioned without the constant pretension floor (pretension_floor_n 0; the dynamic margin kept)"
  hce: "improved HC-e on the nominal model"
  hce_thesis: "HC-e as written in the thesis, nominal model"
  ikc: "IKC with the elastic model, nominal model"
