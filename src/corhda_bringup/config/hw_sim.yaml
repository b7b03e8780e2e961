# hw_sim, the plant simulator (corhda_hw_sim): what `make demo`, `corhda launch` and
# demo/sim.launch.py run. It owns time in lockstep (publishes /clock), so it runs on the wall clock.
/**:
  ros__parameters:
    ee: ee1
    profile: thesis_like          # the declared plant mismatch profile (never the controller's model)
    mode: lockstep                # lockstep: paced by the controller's commands; realtime: wall clock
    use_sim_time: false
