# Every tracked rigid body of one motion-capture frame (/poses).
std_msgs/Header header
NamedPose[] poses
uint8 group_mask
uint32 remain_valid_millisecs
