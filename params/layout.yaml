# Which nodes of the lockstep graph share a process, as `lingp demo`, the node tests and
# bench/bench_graph.py start them: each container is one `node_container` process hosting the
# listed roles, the same node classes with their own names, namespaces and parameters, talking
# over the same topics. Roles: sim_bridge, linearizer, controllers (every drone's mpc_controller,
# however many drones the scenario has); a role in no container runs in a process of its own
# (`containers: {}`: one process per node). The estimator, the mission and the recorder always
# have their own (they are batched and niced).
#
# Why one process: the lockstep is a chain (bridge -> controllers -> bridge) that cannot run in
# parallel anyway, and on 2 cores every process it wakes costs ~0.3-0.4 ms of CPU per message
# (bench/bench_executor.py). bench/bench_graph.py on the 2-core VM (LeanExecutor, before #17; the
# README has the EventsExecutor rounds): 2.8-3.3x real time and a median
# odom -> command latency of 1.2-1.5 ms with this container; 1.4-1.9x and 2.4-2.9 ms with one
# process per node.
containers:
  lockstep: [sim_bridge, linearizer, controllers]
