# Crazyswarm2's position setpoint (/<cf>/cmd_position): x, y, z [m, world] and yaw, in the units Crazyswarm2 defines.
std_msgs/Header header
float32 x
float32 y
float32 z
float32 yaw
