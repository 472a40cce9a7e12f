# lingp table (issue 7): the paper's Table I measured in our simulator. SI units.
# Every row flies the paper's swap (params/planner.yaml swap) at each dz; only the LOWER
# drone's controller differs between rows (the upper drone flies upper_controller).
/table:
  ros__parameters:
    preset: realistic               # default simulator downwash preset (--preset overrides)
    n_seeds: 5                      # seeds 0..n_seeds-1 (--seeds overrides)
    dz_m: [0.5, 0.4, 0.3, 0.2]      # the table's columns: height difference of the swap (m)
    n_episodes: 12                  # BO and random-sampling episode budget per seed (the same for both)
    eval_dz_m: 0.3                  # bo_curve.png: swap tracking error at this dz after every episode
    upper_controller: linmpc        # the upper drone's controller in every row (it feels no downwash)
    episode:
      start_separation_m: 0.5       # x-y distance of the drones at an episode's start (m)
      cost_lead_s: 1.0              # J = mean squared z error from this long before x* to the end of the hold
    quick:                          # lingp table --quick
      n_seeds: 1
      n_episodes: 4
      dz_m: [0.5, 0.4, 0.3, 0.2]
    swarm:                          # lingp table --scenario NAME (issue 13): every drone flies the row's
                                    # controller; the GP rows use the GP fitted from lingp collect of the
                                    # same scenario, seed and dz
      scenarios: [swap_sss, swap_sls]   # accepted --scenario values (params/planner.yaml scenarios)
      n_seeds: 3                    # seeds 0..n_seeds-1 (--seeds overrides)
      dz_m: [0.3]                   # the table's columns: the scenario's height step (m)
      quick:                        # lingp table --scenario NAME --quick
        n_seeds: 1
        dz_m: [0.3]
