# hybrid_controller (corhda_control): HC-e, the hybrid position/force controller without load cells.
# Its gains (per end-effector, Table 3.8), safety limits and tensioning are parameters whose
# defaults come from the controller configuration corhda_control/config/<robot>.yaml (or the file
# `controller_config` names); the force pairs (force_pairs.*) from corhda_fd/config/<robot>.yaml.
# Any of them can be set here by name, e.g. `k_i_max: 400.0` (`ros2 param list` shows them all).
/**:
  ros__parameters:
    robot: corhda
    ee: ee1
    controller: hce
    use_sim_time: true
