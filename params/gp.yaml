# GP force model, LinGP and the flight-data pipeline (issue 4).
/gp_force_estimator:
  ros__parameters:
    flight_data:
      max_gap_s: 0.05                # split logs at longer steps (no derivative / interpolation across)
      savgol_window_s: 0.09          # Savitzky-Golay derivative window where no trusted acceleration
      savgol_polyorder: 2
      acceleration_source: auto      # auto | logged | savgol
      # Neighbours farther than this (|p_j - p_i|) get no slot in a sample row. 1.0 m: the downwash
      # measured in the shared flights reaches 0.6 m above, and no pair in them is farther than
      # 0.97 m apart, so no real row loses a neighbour; the same radius as fly.yaml's linearizer.
      interaction_radius_m: 1.0
      # Mass and thrust model of each logged drone: its type in params/vehicles.yaml.
      neural_swarm_vbat_ref_v: 4.2   # v = vbat / this in the PWM + battery polynomials
      neural_swarm_motor_lag_s: 0.0  # 0.0574 reproduces the authors' 0.84/0.16 lag; off matches their published medians
      nanobench_hover_calibrate: true  # scale the polynomial per flight to m g at hover (no published model)
    gp:
      kernel: rational_quadratic     # the paper's choice; 'squared_exponential' or 'a+b' sums also work
      method: sparse                 # sparse (DTC) | exact
      num_inducing: 30
      inducing_method: kmeans        # kmeans | greedy_variance
      restarts: 1                    # extra seeded starts (the optimum rarely moves; each costs ~1 s at N=10k)
      seed: 0
      max_iter: 200
      jitter: 1.0e-8
      max_opt_points: 2000           # hyper-parameters on a seeded subset; weights use all points
      exact_likelihood_max_points: 1000  # sparse: hyper-parameters from the exact likelihood for data sets up to this many points (DTC's overfits small path-like sets)
      min_points: 5
      log_lengthscale_bounds: [-5.0, 2.0]   # ln m
      log_variance_bounds: [-16.0, 0.0]     # ln N^2
      log_alpha_bounds: [-3.0, 5.0]
      log_noise_bounds: [-20.0, 0.0]        # ln N^2
      output_component: 2            # z only is learned
