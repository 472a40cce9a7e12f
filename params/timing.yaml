# The graph's timing (issue 17): the ONE place for the rates. Every other file derives from it
# at load (lingp_mpc_ros/timing.py): the simulator's physics, control and mocap rates (sim.yaml),
# the MPC's and the planner's control_period_s (mpc.yaml, planner.yaml), the linearizer's rate
# (fly.yaml). A file that sets one of them anyway must agree, or the load fails naming both.
# physics / control, physics / mocap and control / linearizer must be whole numbers.
#
# Why 500 Hz physics: the controller runs at 100 Hz, so the physics rate must be a multiple of
# 100; 500 Hz is the Crazyflie's own attitude-loop rate (DESIGN.md) and gives 5 sub-steps per
# control period. It is also the standalone simulator's rate (sim.yaml
# used to say 240/120 Hz, gym-pybullet-drones' convention, which nothing here flies), so a
# number measured on SwarmSim alone holds for the graph and `lingp fly`.
/timing:
  ros__parameters:
    physics_rate_hz: 500.0
    control_rate_hz: 100.0       # MPC, /clock and /cfN/odom ticks, reference sampling (0.01 s)
    mocap_rate_hz: 100.0         # /cfN/pose
    linearizer_rate_hz: 10.0     # /cfN/lingp, re-linearization on sim time
