# Controller configuration of the two-winch test bench (thesis section 5.2): as CORHDA's
# (corhda.yaml here, same winches and drives, L1413) with the bench's constant K_i = 200 (L1417).
# The safety limits are bounded by the bench's physics as CORHDA's are (same f_min, f_max and drives:
# the same bounds, listed in corhda.yaml; corhda_control/params.py safety_bounds).
schema_version: 1
robot: bench2
gains:
  loadcell: {k_hl: 0.0, k_i_min: 200.0, k_i_max: 200.0, t_v_s: 0.0, t_d_s: 0.0}
  dummy: {k_hl: 0.0, k_i_min: 200.0, k_i_max: 200.0, t_v_s: 0.0, t_d_s: 0.0}
baseline_gains: {hcf: 3.0e+4, hctau: 8.0e+5}
parameters:
  blend_delta_rad: 0.053
  k_i_ramp_s: 0.1
  integrator_limit_counts: 40000
  torque_filter_s: 0.005
  fe_error_limit_counts: 20579
  tension_stop_min_n: 5.0
  tension_stop_max_n: 402.5
  limit_debounce_ticks: 20
  slack_debounce_ticks: 5
  watchdog_ticks: 10
  stop_time_s: 0.1
  correction_fade_ticks: 10                # the drive side's stop: the last command's FC correction fades out
  start_notice_ticks: 11                   # a plan from hold: announced this far ahead (> hw_sim's extrapolate_ticks)
  stuck_encoder_ticks: 20
  stuck_encoder_travel_counts: 200.0
  tension_ramp_s: 1.0
  tension_tolerance_counts: 200.0
  tension_settle_ticks: 50
  tension_timeout_s: 10.0
  start_tolerance_m: 0.001
  force_plan_timeout_s: 0.5
  prepare_timeout_s: 3.0                 # realtime: wait this long for a plan's preparation (beside the loop)
