# Controller configuration of CORHDA: the defaults of the hybrid_controller's parameters. Every
# name under `parameters` and the gains of the node's end-effector (`ee`) are ROS parameters of
# the node (`ros2 param list /corhda/hybrid_controller`, ranges in corhda_control/params.py);
# a params file (corhda_bringup/config/hybrid_controller.yaml) or `--ros-args -p` overrides
# them. Every library harness (closed-loop runs, validation, commissioning) reads this file too.
# The robot description (corhda_kinematics/config/corhda.yaml) is geometry and physics only; the
# force-controlled pairs are in corhda_fd/config/corhda.yaml. Thesis lines: Lnnn as there.
schema_version: 1
robot: corhda
gains:                                    # Table 3.8 (L838-842): integral-only PID_HL, per end-effector
  ee1: {k_hl: 0.0, k_i_min: 100.0, k_i_max: 500.0, t_v_s: 0.0, t_d_s: 0.0}
  ee2: {k_hl: 0.0, k_i_min: 100.0, k_i_max: 200.0, t_v_s: 0.0, t_d_s: 0.0}
baseline_gains:                           # HC-f, HC-tau integral gains (docs/controller.md "Baseline gains")
  hcf: 3.0e+4                             # counts/(N s)
  hctau: 8.0e+5                           # counts/(N m s)
parameters:
  blend_delta_rad: 0.053                  # delta of Eq. 3.9 (L1587)
  k_i_ramp_s: 0.1                         # K_i transition K_iMin <-> K_iMax
  integrator_limit_counts: 40000          # anti-windup clamp on |delta_theta + FE_set|
  torque_filter_s: 0.005                  # HC-tau measured-torque filter (thesis: "filtered", L1193)
  # safety layer (docs/safety.md): limits and their debounce, each chosen inside the bounds the
  # robot's physics sets (corhda_control/params.py safety_bounds; refused outside): tension stops
  # min in [f_min/20, f_min] = [1, 20] N, max in [f_max, min(1.5 f_max, tau_max/r_D)] = [350, 455] N,
  # FE limit in [c'_f r_D f_min, c'_f tau_max] = [2058, 46817] counts, watchdog and debounces in
  # [1, stop_time_s / 1 ms] ticks (stop_time_s <= 1 s)
  fe_error_limit_counts: 20579            # |FE_act - FE_set|: round(c'_f r 200 N), 200 N of cable force
  tension_stop_min_n: 5.0                 # estimated tension below: slack or broken cable
  tension_stop_max_n: 402.5               # halfway between f_max (350 N) and the motor's 9.1 N m / r
  limit_debounce_ticks: 20
  slack_debounce_ticks: 5
  watchdog_ticks: 10                      # drive states missing -> fault + hold
  stop_time_s: 0.1                        # controlled stop: deceleration time along the path
  correction_fade_ticks: 10                # the drive side's stop: the last command's FC correction fades out
  start_notice_ticks: 11                   # a plan from hold: announced this far ahead (> hw_sim's extrapolate_ticks)
  stuck_encoder_ticks: 20                 # docs/safety.md "Stuck encoder"
  stuck_encoder_travel_counts: 200.0
  # start-up tensioning (control.md 7.2 "Initial tensioning")
  tension_ramp_s: 1.0
  tension_tolerance_counts: 200.0
  tension_settle_ticks: 50
  tension_timeout_s: 10.0
  # plans
  start_tolerance_m: 0.001                # a plan must start within this of the held lengths
  force_plan_timeout_s: 0.5               # wait this long for a missing force plan, then reject
  prepare_timeout_s: 3.0                 # realtime: wait this long for a plan's preparation (beside the loop)
assumptions:
  parameters.k_i_ramp_s: "the K_i transition law is not given (L844); sin^2 ramp over 100 ms (models.md 6 #11)"
  parameters.integrator_limit_counts: "anti-windup not described; clamp ~ 20 mm of cable (control.md 7.2)"
  baseline_gains.hcf: "not thesis Table 3.7 (IPAnema): tuned in simulation on CORHDA, best FC id2, unstable at ~16x"
  baseline_gains.hctau: "tuned in simulation on CORHDA: FC id2 flattens out above 8e5 (the knee)"
  parameters.fe_error_limit_counts: "no safety layer in the thesis; far beyond the HC-e errors of Tables 5.18-5.37 (< 60 N), well inside the torque limit"
  parameters.tension_stop_min_n: "a cable below 5 N is slack or broken (f_min = 20 N is only a target)"
  parameters.tension_stop_max_n: "halfway between f_max and the motor limit"
  parameters.slack_debounce_ticks: "with the velocity-loop term in the tension estimate a few ticks reject a noisy sample; a broken cable is stopped within 5 ms"
  parameters.stuck_encoder_ticks: "1 count = 0.48 um of cable: 20 identical readings in motion are rare but possible; the travel condition is the proof (docs/safety.md)"
