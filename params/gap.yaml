# Sim-to-real gap diagnosis (issue 8): where the gap lies, which effect, how far it shrinks.
/gap_diagnosis:
  ros__parameters:
    # data preparation
    min_thrust_fraction: 0.5        # rows with thrust below this fraction of m g are not airborne (dropped)
    min_height_m: 0.01              # rows lower above the ground plane (m) count as on the ground
    max_contact_fraction: 0.5       # rows with z residual above this fraction of m g rest on the ground (dropped)
    ground_z_m:                     # ground plane height in each source's frame (m)
      neural_swarm: 0.05            # README: z at rest ~0.05 m
      nanobench: 0.05
      imrclab: 0.0
      sim: 0.0
      mcap: 0.0
    # The nominal thrust of these sources (the static thrust model of the commanded PWM) passes through the
    # vehicle type's known motor lag (motor_tau_s, params/vehicles.yaml): a known lag is no unmodelled effect.
    # Not imrclab (thrust from measured rotor speeds), mcap (its loader applies the lag), sim (benchmark logs).
    nominal_lag_sources: [neural_swarm, nanobench]
    # train / held-out split: alternating time blocks, assigned at random (seeded)
    split_block_s: 4.0
    test_fraction: 0.3
    seed: 0
    # where
    region_min_support: 40          # rows in a region before it may be reported
    region_min_magnitude_g: 0.8     # |median - elsewhere median| to report a region (gram-force)
    region_min_z: 4.0               # significance of that difference (robust standard errors)
    max_regions: 12
    region_max_share: 0.7           # a "region" holding more than this share of the rows is not a region
    where_lowpass_s: 0.3            # search on the residual averaged over this window (s): fast zero-mean parts (motor lag) hide brief strong regions
    # structure (library-free detection of a systematic residual)
    structure_bins: 12
    structure_min_support: 30
    significant_gap_fraction: 0.05  # held-out explained fraction of the library-free model that makes a gap "significant"
    significant_gap_rms_g: 0.15     # ... and the structured residual RMS (gram-force) must exceed this
    # which
    penalty_per_effect: 0.02        # held-out explained fraction each extra effect must add
    min_effect_z: 4.0               # fitted gain / its standard error to keep an effect
    max_effects: 3
    unexplained_verdict_fraction: 0.5  # above this share unexplained, the report says nothing explains the gap
    partly_verdict_fraction: 0.2    # above this share unexplained, "partly explained"
    consequence_horizon_s: 0.3      # effects are ranked by how much they cut the open-loop position error over this horizon (s)
    consequence_quantile: 0.99      # ... at this quantile of the start rows: brief strong pushes (a pass under a drone) are what a mean dilutes
    # how far it shrinks
    # On another flight (cross-flight, --eval) a term carries over unless the source flight determines it only in
    # combination with its effect's other terms: below min_effect_z and its variance inflated by them more than this
    # factor (battery voltage and flight time fall together within a flight; gap/transfer.py)
    transfer_max_inflation: 2.0
    horizons_steps: [1, 10, 25]     # k-step open-loop prediction error at these k (samples)
    sim_rerun: true                 # re-run tracked flights in SwarmSim (control rate: timing.yaml) with the fitted effects as external forces
    rerun_margin_s: 1.0             # the re-run flies the span all drones are airborne, less this at each end (s)
    rerun_min_span_s: 2.0           # shorter spans are skipped (the report says why)
    # The re-run's physics rate (a multiple of the 100 Hz control rate). Against timing.yaml's 500 Hz it shifts the
    # dc19 tracking RMS by 0.03-0.05 cm, every effect alike (before - after within 0.012 cm), at 1/5 of the steps:
    # the onboard PID runs at the control rate and its command is held over the period anyway; finer physics steps
    # only refine the rigid-body integration, by the amount measured.
    rerun_physics_rate_hz: 100.0
    # The re-runs (no effects, all, the first-ranked alone) fly at once as copies of the swarm in one simulation, this
    # far apart along x (m): the fitted effects see only their own copy's drones, the simulator's own effects and noise
    # are off and bodies this far apart never touch, so each copy flies what a run of its own would (to rounding;
    # tests/gap/test_gap_simrun.py), at the per-step overhead of one simulation instead of three.
    rerun_copy_spacing_m: 100.0
