# BO sampling supervisor (issue 7), the paper's Algorithm 1. SI units; relative positions
# x* = d = p_upper - p_lower (m, world, z up), seen from the lower drone.
/bo_supervisor:
  ros__parameters:
    strategy: ucb                   # ucb (Algorithm 1) | random (the same budget, uniform over the candidates)
    n_episodes: 12                  # episode budget
    n_initial_random: 2             # seeded random episodes before UCB (the performance GP needs data)
    seed: 0
    delta: 0.1                      # GP-UCB confidence: beta_t = 2 log(|D| t^2 pi^2 / (6 delta))
    region:                         # the interaction region N, discretized into the candidate set D
      min_m: [-0.2, -0.2, 0.2]
      max_m: [0.2, 0.2, 0.5]
      grid_points: [5, 5, 4]
    acquisition:
      # mu* = mu_perf + force_scale * mu_force. J is a cost (bigger = worse tracking); the
      # downwash on the lower drone is negative (downwards), so a negative scale makes a strong
      # interaction raise mu*. Units: units of J per N.
      force_scale_per_n: -1.0
      force_prior_std_n: 0.05       # sigma_force before the force GP has min_points samples (N)
    performance_gp:                 # exact GP on standardized J, fixed hyper-parameters
      lengthscales_m: [0.1, 0.1, 0.1]
      noise_ratio: 0.01             # noise variance / signal variance of standardized J
      min_scale: 1.0e-6             # floor of the J standard deviation used for standardizing
    force_gp:                       # lingp_mpc_ros.gp.GPConfig fields (params/gp.yaml documents them)
      kernel: rational_quadratic
      method: sparse
      num_inducing: 30
      inducing_method: kmeans
      restarts: 0
      seed: 0
      max_iter: 100
      jitter: 1.0e-8
      max_opt_points: 400
      exact_likelihood_max_points: 1000   # one or two episodes: hyper-parameters from the exact likelihood (gp.yaml)
      min_points: 5
      log_lengthscale_bounds: [-5.0, 2.0]   # ln m
      log_variance_bounds: [-16.0, 0.0]     # ln N^2
      log_alpha_bounds: [-3.0, 5.0]
      log_noise_bounds: [-20.0, 0.0]        # ln N^2
      output_component: 2
