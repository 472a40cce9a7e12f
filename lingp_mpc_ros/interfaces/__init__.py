"""ROS-free converters between numpy/core objects and the message layout of ``msg_defs``.

A message is a plain nested dict with the ``.msg`` field names (what
:meth:`lingp_mpc_ros.bag.BagWriter.write_object` serializes); the ``*_from_msg`` readers
also take attribute-style objects (rclpy messages, mcap_ros2 / rosbags decoded messages).
:func:`fill_ros_message` copies a dict into an rclpy message. The rclpy nodes and the
in-process runner both go message -> numpy -> core -> message through these functions.

Frames: world z-up; Odometry twist in the child (body) frame (see :mod:`.state_msgs`).
Stamps: sim time, ``builtin_interfaces/Time``.
"""

from lingp_mpc_ros.interfaces.command_msgs import (
    motor_command_from_msg, motor_command_msg, position_setpoint_from_msg, position_setpoint_msg,
    trajectory_point, trajectory_point_from_msg,
)
from lingp_mpc_ros.interfaces.fields import fill_ros_message, get, seconds_to_ns, stamp_from_header
from lingp_mpc_ros.interfaces.gp_model_msgs import (
    force_model_from_msg, force_model_msg, gp_model_dict_from_msg, gp_model_from_msg, gp_model_msg,
)
from lingp_mpc_ros.interfaces.lingp_msgs import LinGPTerm, StampedLinGP, lingp_from_msg, lingp_msg, lingp_terms
from lingp_mpc_ros.interfaces.reference_msgs import ReferenceTrack, trajectory_reference_from_msg, trajectory_reference_msg
from lingp_mpc_ros.interfaces.state_msgs import (
    clock_from_msg, clock_msg, odometry_bytes, odometry_from_msg, odometry_from_raw, odometry_from_state, odometry_msg,
    pose_bytes, pose_from_msg, pose_msg, state_from_odometry,
    state_from_raw_odometry,
)
from lingp_mpc_ros.interfaces.status_msgs import (
    FAILSAFE_HOLD, FAILSAFE_LQR, FAILSAFE_NOMINAL_MPC, FAILSAFE_NONE, ControllerStatus, status_from_msg, status_msg,
)
from lingp_mpc_ros.interfaces.topics import CLOCK, GP_MODEL, TYPES, drone_of_topic, drone_topic

__all__ = [
    "CLOCK", "FAILSAFE_HOLD", "FAILSAFE_LQR", "FAILSAFE_NOMINAL_MPC", "FAILSAFE_NONE", "GP_MODEL", "TYPES",
    "ControllerStatus", "LinGPTerm", "ReferenceTrack", "StampedLinGP", "clock_from_msg", "clock_msg",
    "drone_of_topic", "drone_topic", "fill_ros_message", "force_model_from_msg", "force_model_msg", "get", "gp_model_dict_from_msg", "gp_model_from_msg",
    "gp_model_msg", "lingp_from_msg", "lingp_msg", "lingp_terms", "motor_command_from_msg", "motor_command_msg",
    "odometry_bytes", "odometry_from_msg", "odometry_from_raw", "odometry_from_state", "odometry_msg", "pose_bytes", "pose_from_msg", "pose_msg",
    "position_setpoint_from_msg", "position_setpoint_msg",
    "seconds_to_ns", "stamp_from_header", "state_from_odometry", "state_from_raw_odometry", "status_from_msg", "status_msg",
    "trajectory_point", "trajectory_point_from_msg", "trajectory_reference_from_msg", "trajectory_reference_msg",
]
