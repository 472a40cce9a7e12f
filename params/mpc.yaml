# Linear MPC with LinGP (issue 5). Units: SI; rotor speed in rad/s.
# The "model" block is the controller's BELIEF about the vehicle (a type of params/vehicles.yaml,
# cf2x by default); the simulator's truth lives in its own file.
/mpc_controller:
  ros__parameters:
    # control_period_s: 1 / control_rate_hz of params/timing.yaml
    horizon: 20                   # prediction steps N
    backend: admm                 # admm | osqp: the QP solver of every LinMPC (nodes, lingp fly, lingp table)
    model:
      vehicle: cf2x               # a type of params/vehicles.yaml: mass, inertia, kf, km, arm, rotor limits
      gravity_mps2: 9.81          # further keys override single values of the type
    weights:
      # Stage cost on state deviations (SI units of the state).
      q_position: [100.0, 100.0, 200.0]
      q_attitude: [2.0, 2.0, 2.0]
      q_velocity: [4.0, 4.0, 8.0]
      q_rates: [0.05, 0.05, 0.05]
      # Stage cost on inputs, per rotor, in units of the hover input (u / u_hover - 1).
      r_input: 2.0
    constraints:
      tilt_max_rad: 0.5             # |roll|, |pitch| box
      min_separation_m: 0.1         # collision half-spaces n_k^T (p_k - p_nb_k) >= r_min
      collision_activation_m: 0.6   # half-spaces only while the neighbour is predicted closer than this
    osqp:
      eps_abs: 1.0e-4
      eps_rel: 1.0e-4
      max_iter: 400
      rho: 0.01
      sigma: 1.0e-6
      alpha: 1.6
      adaptive_rho: false          # a rho change refactorizes the KKT matrix
      check_termination: 5
      polishing: false
    admm:
      # Fixed penalties (the Riccati factorization is cached for them): input slacks,
      # roll/pitch box slacks, position (collision half-space) slacks.
      rho: 3.0
      rho_tilt: 3.0
      rho_position: 100.0
      alpha: 1.0                   # over-relaxation (1.6 helps heavily constrained solves, slows tracking)
      max_iter: 200
      eps_primal: 1.0e-4
      eps_dual: 1.0e-4
      check_every: 1
    fallback:
      accept_inaccurate: true      # use a max-iter/inaccurate solution (clamped) instead of LQR
