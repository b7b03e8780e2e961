# Maximum-dynamics tests of thesis section 5.3.3 (L2135-2162): EE-1, FC pair 7,8, a segment on
# the symmetry plane x = 0.6 m, 6.8 m/s / 153 m/s^2 up to 8.8 m/s / 255 m/s^2. The thesis
# recorded only motor torques (Figs. 5.67-5.68): compare desired vs actual torque on the FC
# cables and check the "cables always taut" claim (L18) with the simulator's true tensions.
section: max_dynamics
ee: ee1
profile: thesis_like
start: [0.60, 1.15, 0.67, 0.0, 0.0, 0.0]
end:   [0.60, 1.15, 1.13, 0.0, 0.0, 0.0]
stroke_m: 0.46
jerk_fraction: 0.18181818
cycles: 2
runs:                         # [v_max m/s, a_max m/s^2]; the middle run is an interpolation
  - [6.8, 153.0]
  - [7.8, 204.0]
  - [8.8, 255.0]
controllers: [hce, hce_thesis, ikc]
quick:
  runs: [[8.8, 255.0]]
  cycles: 1
assumptions:
  path: "the thesis only says 'similar to paths 1 and 2 but on the symmetry plane' (L2141): path 1's segment moved to x = 0.6 m; on the plane the pair selector picks 7,8 as in the thesis"
  runs: "only the end points 6.8/153 and 8.8/255 are given (L2143); the number of runs in between is not, one is added"
