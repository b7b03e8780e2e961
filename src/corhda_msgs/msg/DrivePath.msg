# The set-points of one planned motion, per 1 ms plan sample, that the drive side brakes along when
# the DriveCommand stream ends (starvation, a dead controller, a lost link, a refused set-point):
# the controlled stop of the msgs README (bridge rule 4), IEC 60204-1 stop category 2. Published by
# the controller once per executed plan, before its first command lies on it; a DriveCommand names
# its path (path_id) and where on it it is (path_sample, path_rate). Arrays are row-major (N*m).
#
# Stop law (the controller's own controlled stop): from the last applied command (sample s, rate
# rho, its set-point p), delta = p - setpoint(s, rho) (its closed-loop correction); at branch tick
# j = 1, 2, ...: rho -= T / stop_time_s (>= 0; not while still within extrapolate_ticks),
# s += rho (<= N-1); apply setpoint(s, rho) + max(1 - j / correction_fade_ticks, 0) delta
# with velocity offset rho * velocity_ff(s), where setpoint(s, rho) = static(s) + rho * (position(s) - static(s)),
# interpolated linearly between samples; at rho = 0 (or s = N-1) the EE is at rest on its path.

std_msgs/Header header           # stamp: when it was published; frame_id unused
uint64 epoch                     # the drive run (DriveState.epoch) it belongs to; others are refused
uint32 path_id                   # > 0, new for every plan the controller executes
uint8 num_cables
uint32 num_samples               # N
float64 stop_time_s              # the path rate falls from the branch's rate to 0 in this time [s]
uint32 correction_fade_ticks     # the branch's closed-loop correction fades out over this many ticks
int64[] position_counts          # N*m set-points at the plan's speed, without feedback [counts]
int64[] static_position_counts   # N*m each pose at rest: model angle and FE_set of its hold FD [counts]
float64[] velocity_ff_counts_per_s  # N*m velocity offsets at the plan's speed [counts/s]
