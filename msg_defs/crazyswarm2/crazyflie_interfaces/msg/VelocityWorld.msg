# Crazyswarm2's velocity setpoint (/<cf>/cmd_velocity_world): vel [m/s, world] and yaw_rate, in the units Crazyswarm2 defines.
std_msgs/Header header
geometry_msgs/Vector3 vel
float32 yaw_rate
