# Crazyswarm2's hover setpoint (/<cf>/cmd_hover): body-frame vx, vy, yaw_rate and the height z_distance, in the units Crazyswarm2 defines.
std_msgs/Header header
float32 vx
float32 vy
float32 yaw_rate
float32 z_distance
