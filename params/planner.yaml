# Reference planners (issue 5): the paper's swap and the BO's "pass through x*" oracle.
# Positions in m (world, z up), times in s.
/planner:
  ros__parameters:
    # References are sampled at the control period of params/timing.yaml.
    swap:
      center_m: [0.0, 0.0, 1.0]     # midpoint of the two drones' x-y positions; z of the lower drone
      separation_m: 0.5             # x-y distance between the drones
      heading_rad: 0.0              # direction of the line joining them in the x-y plane
      dz_m: 0.3                     # the upper drone flies dz above the lower one (lingp fly/demo --dz, mission -p swap.dz_m)
      duration_s: 6.0               # time for the exchange (minimum-jerk, rest to rest)
      hold_before_s: 1.0
      hold_after_s: 1.0
    pass_through:
      center_m: [0.0, 0.0, 1.0]     # where the pair's midpoint sits when d = p_upper - p_lower = x*
      approach_time_s: 3.0
      hold_s: 1.0
      return_time_s: 3.0
