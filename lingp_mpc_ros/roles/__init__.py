"""The per-role cores the rclpy nodes and the in-process closed loop share (no rclpy here).

One core per role of the graph, each fed with numpy arrays and returning them; the nodes in
:mod:`lingp_mpc_ros.nodes` only convert messages, the in-process runner
(:mod:`lingp_mpc_ros.experiments.runner`) calls the same cores directly.

- :mod:`.fly_params`: params/fly.yaml (loop timing, which drone is lower/upper, the cores' parameters).
- :mod:`.drone_controller`: one drone's LinMPC(-LinGP) with LinGP freshness and state checks.
- :mod:`.tick_gate`: the lockstep's input gate of a controller (which inputs a tick waits for).
- :mod:`.linearizer`: latest GP model + poses -> LinGP per drone at 10 Hz of sim time.
- :mod:`.force_estimator`: online force samples from odometry, commands and poses; refit.
"""
