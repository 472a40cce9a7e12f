# Which core each process of the lockstep graph runs on (the node parameter `cpus`), as set by
# `lingp demo` and the node tests / bench_graph.py when `enabled`. The lockstep's critical path is
# bridge -> controllers -> bridge: the bridge and the GP-using (lower) controller each keep a core
# of their own, the PID drone's controller and the linearizer share them, and the recorder, the
# estimator and the mission float. Values index this process's usable cores (0 = the first one);
# with fewer than `min_cores` usable cores nothing is pinned.
# Off by default: on the 2-core test VM it raised bench_graph from ~1.4x to 1.5-1.8x real time,
# but 3 of ~10 lockstep run pairs with it gave bags that differ (none of 4+ without it); the
# cause is not found yet (see issue #6).
enabled: false
min_cores: 2
cores:
  sim_bridge: 0
  upper_controller: 0
  lower_controller: 1
  linearizer: 1
