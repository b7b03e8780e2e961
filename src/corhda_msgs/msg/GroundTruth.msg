# Simulated ground-truth EE state (EVALUATION ONLY) in the fixed frame O-xyz (+y up), batched:
# num_ticks consecutive 1 ms samples starting at first_tick (every sample of the run is in
# exactly one message).

std_msgs/Header header           # stamp: time of first_tick; frame_id: fixed frame name
uint64 first_tick
uint32 num_ticks                 # N
uint8 num_cables                 # m
float64[] pose                   # N*6: [x, y, z, ex, ey, ez] of O' per tick (m, rad), R = Rx Ry Rz
float64[] twist                  # N*6: [p_dot, omega] per tick (m/s, rad/s)
float64[] true_tension_n         # N*m: noise-free cable tensions [N]
