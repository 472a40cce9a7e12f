# Vehicle registry (issue 13): every vehicle type once, and which type each drone id is.
# Read by the flight-log importers (mass, thrust model), the simulator (params/sim.yaml
# drones.cfN.model names a type here), the controller's belief (params/mpc.yaml model.vehicle)
# and, through the importers, the gap diagnosis. SI units; rotor speed in rad/s.
# A type may start from another with `like: <type>` and set only the keys that differ.
# thrust_poly_g: per-motor thrust in grams c00 + c10 u + c01 v + c20 u^2 + c11 u v,
# u = pwm/65536, v = vbat/4.2 (Neural-Swarm's fitted motor model); null where none is known.
/vehicles:
  ros__parameters:
    types:
      cf2x:                        # Crazyflie 2.x simulator defaults (docs/CONVENTIONS.md)
        mass_kg: 0.027
        arm_m: 0.0397
        inertia_kgm2: [1.4e-5, 1.4e-5, 2.17e-5]
        prop_radius_m: 0.0231
        km_nm_per_radps2: 7.241e-10
        kf_n_per_radps2: 2.882e-8  # 3.16e-10 N/RPM^2
        thrust_to_weight: 2.25
        motor_tau_s: 0.03
        rotor_speed_min_radps: 0.0
        body_half_extents_m: [0.046, 0.046, 0.015]
        thrust_poly_g: null
      cf21_stock:                  # Neural-Swarm small: stock CF2.1, 32 g, defaultcf.txt
        like: cf2x
        mass_kg: 0.032
        inertia_kgm2: [1.66e-5, 1.66e-5, 2.93e-5]
        km_nm_per_radps2: 5.0e-10
        kf_n_per_radps2: 2.0e-8    # measured on the IMRCLab thrust stand, ~30 % below cf2x's
        thrust_to_weight: 1.9
        motor_tau_s: 0.057         # authors' thrust[k+1] = 0.84 thrust[k] + 0.16 cmd[k] at 100 Hz
        thrust_poly_g: [11.093358483549203, -39.08104165843915, -9.525647087583181, 20.573302305476638, 38.42885066644033]
      cf21_parrot:                 # Neural-Swarm large: CF2.1 on a Parrot frame, 67 g, parrot_frame.txt.
        like: cf21_stock           # mass and polynomial are the authors'; geometry, inertia, kf, km and
        mass_kg: 0.067             # the lag are assumed (bigger props, a heavier frame), not measured
        arm_m: 0.046
        inertia_kgm2: [3.5e-5, 3.5e-5, 6.2e-5]
        prop_radius_m: 0.0325
        km_nm_per_radps2: 1.1e-9
        kf_n_per_radps2: 4.5e-8
        thrust_to_weight: 2.0
        motor_tau_s: 0.04
        body_half_extents_m: [0.055, 0.055, 0.02]
        thrust_poly_g: [44.10386631845999, -122.51151800146272, -36.18484254283743, 53.10772568607133, 107.6819263349139]
      cf21_nanobench:              # NanoBench CF2.1 brushed, 27 g take-off weight. It ships no thrust model:
        like: cf2x                 # the stock polynomial is used with a per-flight hover gain
        thrust_poly_g: [11.093358483549203, -39.08104165843915, -9.525647087583181, 20.573302305476638, 38.42885066644033]
      cf21_rpm:                    # IMRCLab CF2.1 brushed + RPM deck, 34.7 g; thrust kf w^2 from measured RPM
        like: cf21_stock
        mass_kg: 0.0347
        thrust_poly_g: null

    drones:                        # the type of each drone id (the id is in the log's file name)
      - type: cf21_stock
        ids: [cf50, cf51, cf52]
      - type: cf21_parrot
        ids: [cf100, cf101, cf102]

    # Sources whose file names carry no drone id: every drone of that source is this type.
    default_type:
      nanobench: cf21_nanobench
      imrclab: cf21_rpm
