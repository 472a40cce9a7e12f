"""Experiment drivers on top of the per-role cores (:mod:`lingp_mpc_ros.roles`); no rclpy here.

- :mod:`.plans`, :mod:`.mission`: the swap and the collection sweeps as reference tracks; phases on sim time.
- :mod:`.runner`: the in-process closed loop with the simulator (imports sim_bridge lazily).
- :mod:`.metrics`: tracking, timing and safety metrics.
- :mod:`.collect`: the collection flight and the GP fit from its bag.
- :mod:`.episodes`: the BO's pass-through episodes (in process and over the graph).
- :mod:`.table`, :mod:`.table_params`, :mod:`.table_plots`: the paper's Table I.
- :mod:`.graph_report`: the report of a flight over the graph (``lingp demo``).
"""
