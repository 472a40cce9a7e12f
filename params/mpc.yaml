# Linear MPC with LinGP (issue 5). Units: SI; rotor speed in rad/s.
# The "model" block is the controller's BELIEF about the vehicle (cf2x defaults,
# docs/CONVENTIONS.md); the simulator's truth lives in its own file.
/mpc_controller:
  ros__parameters:
    # control_period_s: 1 / control_rate_hz of params/timing.yaml
    horizon: 20                   # prediction steps N
    backend: admm                 # admm | osqp: the QP solver of every LinMPC (nodes, lingp fly, lingp table)
    model:
      mass_kg: 0.027
      inertia_kgm2: [1.4e-5, 1.4e-5, 2.17e-5]   # body-frame diagonal Ixx, Iyy, Izz
      kf_n_per_radps2: 2.882e-8                  # thrust per rotor = kf w^2
      km_nm_per_radps2: 7.241e-10                # yaw reaction torque per rotor = km w^2
      arm_m: 0.0397                              # centre to rotor axis
      rotor_speed_min_radps: 0.0
      rotor_speed_max_radps: 2274.0              # thrust-to-weight 2.25 at kf above
      gravity_mps2: 9.81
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
