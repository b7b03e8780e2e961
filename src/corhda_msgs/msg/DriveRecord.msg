# The drive side's own record of N consecutive cycles (hw_sim, a servo bridge), batched like the
# ground truth (100 Hz: 10 cycles per message): what the drives measured and where each cycle's
# command came from. DriveState carries the same per cycle for the controller (1 kHz, newest
# first); this is for recorders and reports: a recorder that can take 100 messages a second loses
# none of it (writer history 1000 messages: 10 s of a stalled recorder). With setpoint_counts it is the
# whole drive stream: a realtime recording takes it in place of the 1 kHz drive/state and drive/command
# (one reader fewer on each: docs/realtime.md).
std_msgs/Header header           # stamp: time of first_tick
uint64 epoch                     # the drive run (DriveState.epoch)
uint64 first_tick
uint32 num_ticks                 # N
uint8 num_cables                 # m
int64[] position_counts          # N*m, as DriveState
int32[] following_error_counts   # N*m
float64[] torque_nm              # N*m
float64[] velocity_counts_per_s  # N*m
uint16[] status_word             # N*m, DriveState.STATUS_* bits
uint8[] command_source           # N, DriveState.COMMAND_*
uint32[] command_round_trip_us   # N
int32[] command_margin_us        # N
uint32[] late_commands           # N, running counts as in DriveState
uint32[] starved_ticks           # N
int64[] setpoint_counts          # N*m, the position set-point the drive followed in the cycle that ended
                                 # with this state (the command's, the drive path's, extrapolated or held);
                                 # last, so a bag of the older definition fails to read instead of misreading
