"""PyBullet Crazyflie swarm simulator: the stand-in for Crazyswarm2 and Optitrack.

The core modules are pure Python (pybullet, numpy, scipy) and never import rclpy; only
:mod:`sim_bridge.bridge_node` does. Nothing here imports the controller side.

In-process use (no ROS)::

    from sim_bridge.config import load_sim_config
    from sim_bridge.swarm_sim import SwarmSim, Scenario
    from sim_bridge.commands import MotorCommand, SetpointCommand

    sim = SwarmSim(load_sim_config())                  # params/sim.yaml (+ overrides=...)
    states = sim.reset(Scenario(hover_start=True), seed=1)
    result = sim.step({"cf1": MotorCommand(u_rad2ps2),  # squared rotor speeds (rad/s)^2
                       "cf2": SetpointCommand(p_m)})    # flown by the onboard PID
    result.states, result.estimates, result.mocap, result.interaction_force_n, result.failsafe

Modules, one concept each:

- :mod:`.config`: frozen parameter dataclasses, ``params/sim.yaml`` loader, timing rules;
- :mod:`.swarm_sim`: :class:`~sim_bridge.swarm_sim.SwarmSim` (reset/step, external forces);
- :mod:`.rotors`: rotor layout, mixer, motor lag; :mod:`.rotation`: quaternion/Euler helpers;
- :mod:`.downwash`: the ``paper`` and ``realistic`` interaction presets;
- :mod:`.effects`: ground effect, rotor drag, thrust scale / battery sag (reference formulas);
- :mod:`.mocap`: mocap samples with rate, noise, dropouts, latency; :mod:`.noise`: block-drawn noise;
- :mod:`.onboard_pid`: the Crazyflie-like cascaded PID (also the project's PID baseline);
- :mod:`.commands`: command types and bad-input sanitation with per-drone counts;
- :mod:`.failsafe`: the command-timeout state machine; :mod:`.state`: the swarm state record.
- :mod:`.pybullet_quiet`: the one import of ``pybullet``, without its build-time banner on stderr.
"""
