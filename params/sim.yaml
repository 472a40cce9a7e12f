# PyBullet Crazyflie swarm simulator (sim_bridge, issue 3). SI units; rotor speed in rad/s.
# This file is the simulator's TRUTH; the controllers' belief lives in their own files.
# Timing: physics_rate_hz, control_rate_hz and mocap.rate_hz come from params/timing.yaml (500,
# 100, 100 Hz); a simulator file that sets them must agree with it.
/sim_bridge:
  ros__parameters:
    ground_plane: true
    on_unknown_drone: raise        # raise | report (report: listed in StepResult.unknown_drones)
    physics_kernel: auto           # auto | c | numpy: effects compiled (sim_bridge/c) or in numpy (the
                                   # reference; auto = c if the host has `cc`, or $LINGP_SIM_KERNEL)

    # Each drone is a vehicle type of params/vehicles.yaml (`model:`) and may override single
    # keys of it (mass_kg, kf_n_per_radps2, ...).
    drones:
      cf1:
        model: cf2x
        start_position_m: [0.0, 0.0, 0.0]
        start_yaw_rad: 0.0
      cf2:
        model: cf2x
        start_position_m: [0.5, 0.0, 0.0]
        start_yaw_rad: 0.0

    effects:
      downwash:
        enabled: true
        preset: realistic          # paper | realistic
        paper:                     # gym-pybullet-drones: Fz = -alpha exp(-0.5 (dxy/beta)^2)
          coeff_1: 2267.18         # alpha = coeff_1 (r_prop / (4 dz))^2   [N]
          coeff_2_per_m: 0.16      # beta = coeff_2 dz + coeff_3           [m]
          coeff_3_m: -0.11
          beta_min_m: 0.01         # |beta| floored here: beta changes sign at dz = 0.6875 m
          dz_min_m: 0.05           # alpha uses max(dz, dz_min_m): alpha ~ 1/dz^2 is singular at 0
          max_lateral_m: 10.0      # pairs farther apart laterally are ignored (as gym-pybullet-drones)
        realistic:                 # fitted by tools/calibrate_downwash.py on neural-swarm dc19 (cf50/cf51);
                                   # data cover dz 0.25-0.56 m, outside that the fitted form extrapolates
          amplitude_n: 0.2058
          rise_m: 0.01403
          decay_m: 0.4846
          width_0_m: 0.03172
          width_slope: 0.05027
          reference_vehicle: cf21_stock  # type of the upper drone in the calibration flight (cf50/cf51):
                                         # its mass is the reference_mass_kg of s_ij = m_j / m_ref
          pair_gains:               # s_ij of the vehicle-type pairs the mixed real flights calibrate
                                   # (tools/calibrate_downwash.py --pairs, on dc19 large_small_02 and dc20
                                   # ssl_04 with the two- and three-small-drone flights; support 1991 and
                                   # 415 rows in the jet). The stock pair is the shape's own fit (s = 1;
                                   # the joint fit gives 0.97). Pairs not listed (the simulator's cf2x, two
                                   # Parrot frames: no real flight) assume s_ij = m_j / m_ref.
            receivers: [cf21_parrot, cf21_stock]
            sources: [cf21_stock, cf21_parrot]
            gains: [1.557, 1.376]
      ground_effect:
        enabled: true
        coeff: 11.37
        h_min_m: 0.025             # ~ gym-pybullet-drones' clip 0.25 r sqrt(15 C T_hover/T_max) for cf2x
      rotor_drag:
        enabled: true
        coeff_xy: 9.1785e-7        # N per (rad/s) per (m/s)
        coeff_z: 10.311e-7
      thrust_scale:
        enabled: false
        scale: 1.0
        scale_std: 0.0             # per-drone relative spread, drawn from the seed
        sag_per_s: 0.0             # battery sag: relative kf loss per second of flight
        min_factor: 0.5
      mass_offset:
        enabled: false
        offset_kg: 0.0
        offset_std_kg: 0.0
      wind:
        enabled: false
        velocity_mps: [0.0, 0.0, 0.0]
        frame_drag_n_per_mps: 0.0

    mocap:
      enabled: true
      latency_s: 0.012             # rounded to whole physics steps (6 steps at 500 Hz)
      position_std_m: 0.0005
      angle_std_rad: 0.002
      dropout_prob: 0.0

    onboard_estimate:
      position_std_m: 0.0
      velocity_std_mps: 0.0
      attitude_std_rad: 0.0
      rate_std_radps: 0.0

    failsafe:
      enabled: true
      timeout_s: 0.5
      hold_s: 1.0
      action: land                 # land | cut
      land_speed_mps: 0.3
      landed_height_m: 0.05

    onboard_pid:                   # cascaded position -> velocity -> attitude -> rate (per axis x, y, z)
      position_kp_per_s: [2.0, 2.0, 2.5]
      position_ki_per_s2: [0.0, 0.0, 0.0]
      velocity_kp_per_s: [3.0, 3.0, 6.0]
      velocity_ki_per_s2: [1.0, 1.0, 3.0]
      velocity_integral_limit_mps2: [2.0, 2.0, 3.0]
      max_velocity_mps: 1.5
      max_tilt_rad: 0.5
      attitude_kp_per_s: [8.0, 8.0, 3.0]
      rate_kp_per_s: [30.0, 30.0, 10.0]
      rate_ki_per_s2: [0.0, 0.0, 0.0]

    onboard_tracking:              # full-state tracking (Mellinger-like) for cmd_full_state (sim_bridge/onboard_tracking.py)
      # Position loop: the firmware's Mellinger defaults over its mass 0.027 kg (kp_xy 0.4, kp_z 1.25 N/m,
      # kd_xy 0.2, kd_z 0.4 N s/m, ki 0.05 N/(m s), i_range_xy 2.0, i_range_z 0.4 m s).
      position_kp_per_s2: [14.8, 14.8, 46.3]
      position_ki_per_s3: [1.85, 1.85, 1.85]
      position_integral_limit_m_s: [2.0, 2.0, 0.4]
      velocity_kd_per_s: [7.4, 7.4, 14.8]
      max_tilt_rad: 0.5
      attitude_kr_per_s2: [240.0, 240.0, 30.0]
      rate_kw_per_s: [30.0, 30.0, 10.0]
