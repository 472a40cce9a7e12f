# The rclpy nodes of the graph (issue 6). Physics, models and algorithm parameters stay in
# their own files (sim.yaml, mpc.yaml, gp.yaml, fly.yaml, planner.yaml, bo.yaml); these are the
# per-node wiring choices. One section per node name. These values are also the nodes' defaults
# (nodes/common.py declare_parameters): a node started without --params-file behaves as written
# here; --params-file and -p name:=value override. The bridge's section is in bridge.yaml.
/**/mpc_controller:          # one node per drone, in the drone's namespace (/cf1/mpc_controller)
  ros__parameters:
    drone: cf1                 # the drone this controller flies (one node per drone)
    vehicle: ""                # its vehicle type (params/vehicles.yaml): the MPC's model belief ("" = params/mpc.yaml's model)
    neighbours: [cf2]          # drones whose planned motion predicts their d_k, K >= 0 ([""] = none)
    controller: linmpc_lingp   # linmpc_lingp | linmpc | pid (pid: the onboard PID flies the reference)
    lingp_wait_s: 0.2          # at a LinGP tick, wall time to wait for that tick's LinGP before going on
    neighbour_wait_s: 0.2      # wall time to wait for the neighbours' odometry of the previous tick before going on
    startup_wait_s: 5.0        # first answer: wall time to wait for the first LinGP and the neighbours' references
    cpus: ""                   # cores this process may run on, taskset style ("1", "0,1"); "" = any
    interface: native          # native (/cfN/odom in, cmd_motors / our cmd_position out) | crazyswarm2 (/poses in,
                               # cmd_full_state / Crazyswarm2's cmd_position out; nodes/mpc_controller.py)
    full_state_lead_steps: 2   # crazyswarm2: cmd_full_state is the MPC's plan this many periods ahead (the mocap latency)
    mocap_alpha: 0.6           # crazyswarm2: state from /poses, alpha-beta filter gains (roles/mocap_state.py)
    mocap_beta: 0.25
    mocap_max_gap_s: 0.1       # a longer gap between poses restarts the filter
/linearizer:
  ros__parameters:
    drones: [cf1, cf2]         # every drone whose position enters a relative position
    vehicles: [""]             # vehicle type of each drone (params/vehicles.yaml), picks each pair's GP ([""] = untyped "*")
    controlled: [cf1]          # drones that get a /cfN/lingp
    publish_without_model: true  # false: publish nothing before the first /gp/model (when one is given at start)
    cpus: ""                   # as /mpc_controller
/gp_force_estimator:
  ros__parameters:
    drones: [cf1, cf2]         # drones whose odometry, commands and poses are collected
    vehicles: [""]             # as /linearizer: one GP component per type pair ([""] = one shared "*" component)
    initial_model: ""          # .npz model to publish at start ("" = none until the first refit)
    command_topic: cmd_motors  # /cfN/<this>: the rotor commands that give f_u (crazyswarm2 interface: mpc_motors, the MPC's plan)
    refit_period_s: 0.0        # sim time between automatic refits (0 = only on /gp/refit)
    refit_data_wait_s: 10.0    # a /gp/refit up to until_s waits at most this long (wall s) for the streams to be read that far
    callback_batch_period_s: 0.02  # off the lockstep's critical path: wake at most this often (wall s), take all that arrived (0 = every message)
    niceness: 10               # added to the process's nice value (0..19): the bridge and the controllers get the CPU first
    cpus: ""                   # as /mpc_controller
/mission:                    # also takes planner.yaml's section (-p swap.dz_m:=0.4: the swaps' height difference)
  ros__parameters:
    scenario: swap             # swap (the pair) | swap_sss | swap_sls | k_over_one (params/planner.yaml scenarios)
    phases: [collect, "swap:linmpc", "swap:linmpc_lingp"]   # kind[:controller of the flown drones], flown in order
    transition_s: 3.0          # minimum-jerk move from where the drones are to each plan's start
    lead_s: 0.5                # a phase starts this much sim time after it is announced
    refit_after_collect: true  # call /gp/refit after a collect phase and wait for the model
    recorder_node: recorder    # wait (up to recorder_wait_s) until this node records every topic ("" = do not wait)
    recorder_wait_s: 30.0
    answer_topics: [cmd_motors, cmd_position]  # /cfN/<these> every controller publishes (crazyswarm2: cmd_full_state, cmd_position)
    callback_batch_period_s: 0.02  # as /mpc_controller
    niceness: 10
    cpus: ""
/episode_runner:             # serves /bo/run_episode: flies bo_supervisor's pass-through episodes through the graph
  ros__parameters:
    episode_service: /bo/run_episode
    samples_topic: /bo/force_samples   # the lower drone's interaction samples of each episode (ForceSample)
    model_topic: /gp/model     # once a model arrived here, episodes fly linmpc_lingp (linmpc before)
    planner_config: ""         # planner YAML for the pass-through timing ("" = params/planner.yaml)
    transition_s: 2.0          # minimum-jerk move from where the drones are to the episode's start (s)
    lead_s: 0.5                # an episode starts this much sim time after its request (s)
    episode_timeout_s: 300.0   # wall time allowed to reach the episode's end in sim time (s)
    lingp_wait_s: 10.0         # wall time to wait for a valid /cfN/lingp of the newest model before flying (s)
    cpus: ""                   # as /mpc_controller
/bo_supervisor:              # Algorithm 1 over the graph; the BO itself (strategy, n_episodes, seed, ...) is in bo.yaml
  ros__parameters:
    episode_service: /bo/run_episode   # the episode runner's RunEpisode service
    samples_topic: /bo/force_samples   # ForceSample of each episode; the lower drone's (fly.yaml lower_drone) are learned
    model_topic: /gp/model     # where the refitted force GP is published ("" = do not publish)
    service_timeout_s: 600.0   # wall time to wait for an episode's answer (s)
    samples_wait_s: 2.0        # wall time to wait for the episode's samples after the answer (s)
    summary_path: ""           # JSON of the run when done ("" = none)
    cpus: ""                   # as /mpc_controller
/recorder:
  ros__parameters:
    output: ""                 # .mcap path ("" = runs/<UTC timestamp>/run.mcap)
    exclude: [""]              # topics not to record ([""] = none)
    discovery_period_s: 0.2    # how often the graph is searched for new topics (wall s)
    flush_period_s: 0.5        # longest time a received message stays only in memory (wall s)
    callback_batch_period_s: 0.02  # as /gp_force_estimator
    niceness: 0                # not niced: a starved recorder falls behind the writers' history and loses samples
    cpus: ""                   # as /mpc_controller
/replayer:
  ros__parameters:
    bag: ""                    # the .mcap file (required)
    rate: 1.0                  # playback speed factor (2.0 = twice as fast)
    topics: [""]               # only these topics ([""] = every recorded topic but /rosout, /parameter_events)
    loop: false                # start again at the end
    wait_for_subscribers_s: 3.0  # before the first message, wait up to this long (wall s) for a subscriber on every topic
