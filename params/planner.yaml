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
    # Swarm scenarios (lingp fly/collect/demo --scenario NAME; lingp_mpc_ros/planning/scenarios.py).
    # Drones are cf1 (lowest) .. cfN; vehicles are type names of params/vehicles.yaml, bottom up.
    scenarios:
      swap_sss:                     # three small drones, stacked dz apart, all cross the centre at once
        vehicles: [cf2x, cf2x, cf2x]
        center_m: [0.0, 0.0, 1.0]   # x-y centre of the circle; z of the lowest drone
        radius_m: 0.25              # start circle (diameter = the pair swap's separation)
        heading_rad: 0.0            # start angle of the lowest drone; the others follow at 2 pi / n
        dz_m: 0.3                   # height step between neighbours in the stack
        duration_s: 6.0
        hold_before_s: 1.0
        hold_after_s: 1.0
      swap_sls:                     # small-large-small: the large one in the middle of the stack
        vehicles: [cf2x, cf21_parrot, cf2x]
        center_m: [0.0, 0.0, 1.0]
        radius_m: 0.25
        heading_rad: 0.0
        dz_m: 0.3
        duration_s: 6.0
        hold_before_s: 1.0
        hold_after_s: 1.0
      k_over_one:                   # k drones cross above a hovering one, all over it at mid-move
        k: 2
        lower_vehicle: cf2x
        upper_vehicle: cf2x
        center_m: [0.0, 0.0, 1.0]   # the hovering drone
        half_length_m: 0.6          # each crossing line runs from -L to +L through the centre
        heading_rad: 0.0            # first line's direction; the k lines spread over 180 degrees
        dz_m: 0.3                   # lowest crossing drone above the hovering one
        dz_step_m: 0.2              # between crossing drones
        duration_s: 6.0
        hold_before_s: 1.0
        hold_after_s: 1.0
