"""MCAP bags in the ROS 2 profile: schemas, writing, reading (with recovery), summaries.

Pure Python (mcap, mcap-ros2-support): no rclpy, so analysis tools and in-process
experiments read and write the same files as the recorder node.
"""

from lingp_mpc_ros.bag.errors import BagError
from lingp_mpc_ros.bag.msgdefs import message_definition
from lingp_mpc_ros.bag.reader import BagInfo, BagMessage, bag_info, read_messages, read_metadata
from lingp_mpc_ros.bag.writer import BagWriter

__all__ = ["BagError", "BagInfo", "BagMessage", "BagWriter", "bag_info", "message_definition", "read_messages", "read_metadata"]
