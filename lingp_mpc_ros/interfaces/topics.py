"""Topic names and message types of the ROS graph (docs: /work DESIGN data-flow table).

The in-process runner logs exactly these, so every analysis tool reads both kinds of bag.
"""

from __future__ import annotations

CLOCK = "/clock"
GP_MODEL = "/gp/model"

TYPES = {
    "clock": "rosgraph_msgs/msg/Clock",
    "pose": "geometry_msgs/msg/PoseStamped",
    "odom": "nav_msgs/msg/Odometry",
    "cmd_motors": "lingp_mpc_msgs/msg/MotorCommand",
    "cmd_position": "lingp_mpc_msgs/msg/PositionSetpoint",
    "reference": "lingp_mpc_msgs/msg/TrajectoryReference",
    "lingp": "lingp_mpc_msgs/msg/LinearizedGP",
    "status": "lingp_mpc_msgs/msg/ControllerStatus",
    "gp_model": "lingp_mpc_msgs/msg/GPForceModel",
}


def drone_topic(drone: str, kind: str) -> str:
    """``/cfN/<kind>`` for a per-drone topic kind (pose, odom, cmd_motors, ...)."""
    if kind not in TYPES or kind in ("clock", "gp_model"):
        raise KeyError(f"per-drone topic kind {kind!r} unknown; expected one of "
                       f"{sorted(k for k in TYPES if k not in ('clock', 'gp_model'))}")
    return f"/{drone}/{kind}"


def drone_of_topic(topic: str) -> tuple[str, str]:
    """Split ``/cfN/kind`` into (drone, kind)."""
    parts = topic.strip("/").split("/")
    if len(parts) != 2:
        raise KeyError(f"topic {topic!r} is not a per-drone topic /cfN/<kind>")
    return parts[0], parts[1]
