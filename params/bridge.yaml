# The sim_bridge node (issue 3): how the simulator is served over ROS 2. The simulator's
# physics and effects are in the file named by sim_config (params/sim.yaml by default).
/sim_bridge:
  ros__parameters:
    sim_config: sim.yaml          # simulator truth: a file in params/ or a path
    downwash_preset: ""           # "" = as in sim_config; "paper" | "realistic" overrides it
    scenario: ""                  # "" = the drones of sim_config; a swarm scenario of planner.yaml (swap_sss, ...):
                                  # its drones, each of its vehicle type, at the scenario's start
    # The physics, control and mocap rates are the graph's: params/timing.yaml.
    seed: 0                       # seed of every random draw of the simulator
    interface: native             # native: /cfN/odom, cmd_motors, our PositionSetpoint | crazyswarm2: exactly Crazyswarm2's
                                  # and the mocap's topics and types (/poses, cmd_full_state, cmd_position; bridge_node.py)
    mode: lockstep                # lockstep: step when every gated drone answered the tick | realtime: wall clock
    lockstep_timeout_s: 0.5       # lockstep: wall time to wait for the answers before stepping anyway (counted)
    lockstep_drones: [""]         # drones whose answer (cmd_motors or cmd_position stamped with the tick) gates a step;
                                  # [""] = every drone that has sent a motor command. Listed drones are awaited
                                  # without timeout until their first answer (deterministic start).
    real_time_factor: 1.0         # realtime mode: sim seconds per wall second
    hover_start: false            # start with the rotors at hover speed (drones in the air) instead of at rest
    warn_throttle_s: 1.0          # at most one warning per drone and reason in this wall time
    cpus: ""                      # cores this process may run on, taskset style ("0", "0,1"); "" = any
