# In-process closed loop and the per-role cores shared with the nodes (issue 5). SI units.
/fly:
  ros__parameters:
    # The loop's physics, control, mocap and linearizer rates: params/timing.yaml.
    lower_drone: cf1                # the drone under the downwash; tracking metrics are about it
    upper_drone: cf2
    linearizer:
      pose_max_age_s: 0.1           # a neighbour/self pose older than this makes the LinGP invalid
      interaction_radius_m: 1.0     # neighbours farther away get no term
    controller:
      lingp_max_age_s: 0.3          # older LinGP -> nominal MPC (status failsafe NOMINAL_MPC)
      pose_max_age_s: 0.1           # neighbour pose older than this -> the neighbour is ignored
    estimator:
      # The estimator's belief about the rotors (mass and kf come from params/mpc.yaml model).
      motor_tau_s: 0.03             # first-order rotor-speed lag applied to the commands
    collect:
      # Upper drone sweeps laterally over the hovering lower one at each height difference.
      heights_m: [0.15, 0.25, 0.35, 0.45, 0.55]
      lateral_half_range_m: 0.5     # sweep d_x from -this to +this
      lateral_offsets_m: [0.0]      # d_y of the sweeps
      sweep_time_s: 3.0
      climb_time_s: 1.0
      hold_before_s: 1.0
      hold_after_s: 0.5
