# Crazyswarm2's full-state setpoint (/<cf>/cmd_full_state): position, attitude, rates, acceleration. World frame.
std_msgs/Header header
geometry_msgs/Pose pose
geometry_msgs/Twist twist
geometry_msgs/Vector3 acc
