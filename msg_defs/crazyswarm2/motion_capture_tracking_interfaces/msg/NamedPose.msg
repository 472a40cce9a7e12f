# One rigid body of the motion-capture system, by name. World frame.
string name
geometry_msgs/Pose pose
