# State of every winch drive, one message per 1 ms drive cycle. Published by hw_sim or a real
# servo bridge; consumed by the controller. Arrays: one entry per cable (Table 4.1 order).
# FE = actual - commanded [counts], > 0 under tension; statically FE = c'_f * tau (Eq. 3.8).
# The sample of tick k is taken at the end of cycle k-1, after the command stamped k-1 was applied;
# the fields command_* describe that command.

uint16 STATUS_ENABLED = 1            # bit 0: operation enabled, torque on
uint16 STATUS_FAULT = 2              # bit 1: drive fault latched, torque off
uint16 STATUS_TORQUE_LIMIT = 4       # bit 2: torque saturated at tau_max during the cycle
uint16 STATUS_SPEED_LIMIT = 8        # bit 3: velocity saturated during the cycle
uint16 STATUS_BRAKE_ENGAGED = 16     # bit 4: holding brake closed (torque off)
uint16 STATUS_SETPOINT_EXTRAPOLATED = 32  # bit 5: no command for the cycle: last set-point extrapolated
uint16 STATUS_QUICK_STOP = 64        # bit 6: the stream ended: stop latched (along the drive path, hold, brakes)
uint16 STATUS_SETPOINT_REFUSED = 128 # bit 7: a set-point failed the plausibility check: refused, stop latched
uint16 STATUS_SIM_CABLE_BROKEN = 256   # bit 8, simulation only: cable broken by fault injection
uint16 STATUS_SIM_ENCODER_STUCK = 512  # bit 9, simulation only: reported position frozen
uint16 STATUS_SIM_STATE_DROPPED = 1024 # bit 10, simulation only (such states are not published)
# A real servo bridge maps its drive status word onto bits 0-4, sets 5-7 from its set-point
# queue (the same rules as hw_sim) and leaves bits 8-10 at 0.

uint8 COMMAND_IDLE = 0           # no command applied yet since start (drives as they were)
uint8 COMMAND_APPLIED = 1        # the command stamped for the cycle
uint8 COMMAND_EXTRAPOLATED = 2   # starved: last set-point + v_ff T
uint8 COMMAND_HELD = 3           # starved too long: held at zero velocity (quick stop, torque on)
uint8 COMMAND_QUICK_STOP = 4     # quick stop with brakes (torque off)
uint8 COMMAND_STOPPING = 5       # starved: braking along the drive path (DrivePath), all axes consistent

std_msgs/Header header           # stamp: time of the sample (sim time in lockstep, wall time in realtime)
uint64 epoch                     # run identity: random per drive start; changes on every restart
uint64 tick                      # tick number of this sample (cycles completed since start)
uint8 num_cables
int64[] position_counts          # actual motor position [counts]
int32[] following_error_counts   # FE = actual - commanded (interpolated set-point) [counts]
float64[] torque_nm              # measured motor torque, tensioning sense positive [N m]
float64[] velocity_counts_per_s  # actual motor velocity [counts/s]
uint16[] status_word             # bit field, STATUS_* above
uint8 command_source             # COMMAND_* of the cycle that ended with this sample
uint32 command_round_trip_us     # applied command: arrival time - publish time of its source state [us]
int32 command_margin_us          # applied command: its cycle's start - its arrival time [us] (> 0: early)
uint16 queue_depth               # commands queued for later cycles after this sample
uint32 starved_ticks             # cycles without their own command so far (extrapolated, held, stopped)
uint32 late_commands             # commands that arrived after their cycle so far (dropped)
uint32 rejected_commands         # commands refused so far (other epoch, malformed, conflicting, too early)
