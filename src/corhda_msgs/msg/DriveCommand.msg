# Per-winch set-points for a servo drive in cyclic synchronous position mode (CSP) for ONE
# 1 ms drive cycle, stamped with the cycle it is for. Published by the controller `lookahead`
# ticks ahead (computed from the drive state of tick `source_tick`), consumed by hw_sim or a
# real servo bridge, which queues it and applies it during cycle `tick` (msgs README, "Replacing
# hw_sim"; docs/realtime.md). Arrays have one entry per cable, cable i at index i-1 (Table 4.1
# order); their length must equal num_cables or the receiver rejects the message.
# Sign convention: motor angle (counts) increases as the cable PAYS OUT.

std_msgs/Header header           # stamp: time of the drive state it was computed from; frame_id unused
uint64 epoch                     # the drive run (DriveState.epoch) this command belongs to; others are ignored
uint64 tick                      # the drive cycle k this command is for
uint64 source_tick               # the DriveState tick it was computed from (tick - source_tick = lookahead)
bool enable                      # false: drives torque-free, holding brakes closed
uint8 num_cables
int64[] position_counts          # motor position set-point [counts], 262144 counts/rev
float64[] velocity_ff_counts_per_s  # velocity feed-forward [counts/s] (CSP velocity offset, CiA 402 0x60B1)
# Where this set-point lies on the drive path the controller published on drive/path (DrivePath):
# the drive side brakes along that path when the stream ends (msgs README, bridge rule 4).
uint32 path_id                   # DrivePath.path_id; 0: on no path (the EE at rest: hold, tensioning)
float64 path_sample              # the path sample of this set-point (fractional; < 0: the plan is announced and
                                 # starts moving that many ticks later, the EE at rest at its sample 0 until then)
float64 path_rate                # path samples per tick: 1 along the plan, < 1 while the controller stops
uint32 next_path_id              # the drive path that follows path_id at its end (plans back to back; 0: none):
                                 # the drive side, extrapolating past path_id's last sample, carries on along it
