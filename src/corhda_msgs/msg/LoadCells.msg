# Simulated load cells at the EE attachment points B_i (what thesis EE-2 carried, L1090),
# batched: num_ticks consecutive 1 ms samples starting at first_tick; every sample of the run is
# in exactly one message (<= 100 Hz on the wire, 1 kHz in the data).
# EVALUATION ONLY: no controller except the HC-f baseline may subscribe to this.

std_msgs/Header header           # stamp: time of first_tick
uint64 first_tick
uint32 num_ticks                 # N
uint8 num_cables                 # m
float64[] tension_n              # N*m row-major: tension_n[k*m + i] = cable i+1 at tick first_tick + k,
                                 # measured incl. sensor noise [N]
bool[] slack                     # N*m: true tension is zero (simulation truth)
