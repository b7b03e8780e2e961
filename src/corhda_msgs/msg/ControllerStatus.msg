# Hybrid controller status, batched: one row per control tick, num_ticks rows per message
# (default 10, i.e. 100 Hz on the wire), flushed early on every state change. Row k describes
# the command the controller sent for drive tick first_tick + k: its reference (mode, h, FE_set,
# desired tension, Delta_theta) is for that tick; fe_actual_counts and estimated_tension_n were
# measured in the drive state of tick first_tick + k - lookahead_ticks.
# Per-cable arrays are row-major N*m (entry [k*m + i] is cable i+1 in row k).

uint8 STATE_DISABLED = 0
uint8 STATE_TENSIONING = 1       # start-up: slack -> hold force distribution
uint8 STATE_HOLD = 2             # holding the last pose with the hold FD
uint8 STATE_EXECUTING = 3        # executing a plan
uint8 STATE_STOPPING = 4         # controlled stop after a limit violation or a disable
uint8 STATE_FAULT = 5

uint8 MODE_POSITION = 0          # length-controlled: theta - FE_set
uint8 MODE_FORCE = 1             # force-controlled through the following error (h = 1)
uint8 MODE_BLENDING = 2          # 0 < h < 1

std_msgs/Header header           # stamp: time of the drive state of the first row
string controller                # kind (corhda_control.params.KINDS): hce, hce_thesis, hce_nofriction,
                                 # ikc, ikc_rigid, hcf, hctau
uint64 first_tick                # command tick of row 0
uint32 num_ticks                 # N rows
uint32 lookahead_ticks           # d: command tick - measured drive tick
uint8 num_cables                 # m
uint8 state                      # state after the last row (STATE_*)
uint64 active_plan_id            # plan of the last row (0 when holding)
uint32 queued_plans              # plans waiting behind the active one after the last row
float64[6] reference_pose        # pose [x y z ex ey ez] of the controller's reference after the last row:
                                 # the held pose when idle, where a stop ended after an abort (plan from here)
string[] faults                  # active fault descriptions after the last row
uint8[] row_state                # N: STATE_* per row
uint64[] plan_id                 # N: active plan per row (0 when holding)
uint32[] plan_sample             # N: sample index inside the active plan
float64[] integral_gain          # N: current K_i [1/s] (0 where no cable is force-controlled)
uint8[] mode                     # N*m MODE_*
float64[] blend_h                # N*m h of Eq. 3.9, 0..1
float64[] fe_set_counts          # N*m desired following error [counts]
int32[] fe_actual_counts         # N*m measured following error [counts]
float64[] desired_tension_n      # N*m planned tension [N]
float64[] estimated_tension_n    # N*m tension estimated from FE through Eqs. 3.8, 3.1 [N]
float64[] delta_theta_counts     # N*m PID_HL output Delta_theta of Eq. 3.10 [counts]
