"""Clock, PoseStamped and Odometry <-> numpy.

Odometry follows REP 105 / nav_msgs: ``header.frame_id = "world"``, ``child_frame_id`` =
the drone's body frame (its name, e.g. ``"cf1"``); the pose is the body in the world frame,
the twist is expressed in the CHILD (body) frame: linear = R^T v_world (m/s), angular =
omega_body (rad/s). The core's state x = [p, rpy, v_world, omega_body] (docs/CONVENTIONS.md)
is recovered with v_world = R twist.linear.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.interfaces.cdr_state import decode_odometry, encode_odometry, encode_pose_stamped
from lingp_mpc_ros.interfaces.fields import (
    get, header, quaternion, quaternion_from_msg, seconds_to_ns, stamp_from_header, time_from_msg, vector3,
    vector3_from_msg,
)
from lingp_mpc_ros.rotation import quaternion_to_rpy, rotate_by_quaternion, rpy_to_quaternion

WORLD_FRAME = "world"


def clock_msg(t_s: float) -> dict:
    """``rosgraph_msgs/Clock`` at sim time ``t_s`` (s)."""
    t_ns = seconds_to_ns(t_s)
    return {"clock": {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}}


def clock_from_msg(msg: Any) -> float:
    """Sim time (s) of a Clock message."""
    return time_from_msg(get(msg, "clock"))


def pose_msg(t_s: float, position_m: np.ndarray, quaternion_xyzw: np.ndarray) -> dict:
    """``geometry_msgs/PoseStamped`` in the world frame (mocap pose of one drone)."""
    return {"header": header(t_s, WORLD_FRAME),
            "pose": {"position": vector3(position_m), "orientation": quaternion(quaternion_xyzw)}}


def pose_from_msg(msg: Any) -> tuple[float, np.ndarray, np.ndarray]:
    """(stamp s, position (3,) m world, quaternion (4,) x y z w) of a PoseStamped."""
    pose = get(msg, "pose")
    return stamp_from_header(msg), vector3_from_msg(get(pose, "position")), quaternion_from_msg(get(pose, "orientation"))


def odometry_msg(t_s: float, drone: str, position_m: np.ndarray, quaternion_xyzw: np.ndarray,
                 velocity_world_mps: np.ndarray, angular_velocity_body_radps: np.ndarray) -> dict:
    """``nav_msgs/Odometry`` of one drone; the twist goes into the body frame (module docstring).

    The covariances are left at their default (zeros: not estimated).
    """
    v_body = rotate_by_quaternion(quaternion_xyzw, velocity_world_mps, inverse=True)
    return {"header": header(t_s, WORLD_FRAME), "child_frame_id": str(drone),
            "pose": {"pose": {"position": vector3(position_m), "orientation": quaternion(quaternion_xyzw)}},
            "twist": {"twist": {"linear": vector3(v_body), "angular": vector3(angular_velocity_body_radps)}}}


def odometry_bytes(t_s: float, drone: str, position_m: np.ndarray, quaternion_xyzw: np.ndarray,
                   velocity_world_mps: np.ndarray, angular_velocity_body_radps: np.ndarray) -> bytes:
    """:func:`odometry_msg`, serialized (:mod:`.cdr_state`; for a publisher of raw bytes)."""
    v_body = rotate_by_quaternion(quaternion_xyzw, velocity_world_mps, inverse=True)
    return encode_odometry(t_s, WORLD_FRAME, str(drone), position_m, quaternion_xyzw, v_body, angular_velocity_body_radps)


def pose_bytes(t_s: float, position_m: np.ndarray, quaternion_xyzw: np.ndarray) -> bytes:
    """:func:`pose_msg`, serialized (:mod:`.cdr_state`; for a publisher of raw bytes)."""
    return encode_pose_stamped(t_s, WORLD_FRAME, position_m, quaternion_xyzw)


def odometry_from_state(t_s: float, drone: str, x: np.ndarray) -> dict:
    """Odometry from a 12-state [p, rpy, v_world, omega_body]."""
    x = np.asarray(x, dtype=float).reshape(12)
    return odometry_msg(t_s, drone, x[0:3], rpy_to_quaternion(x[3:6]), x[6:9], x[9:12])


def odometry_from_msg(msg: Any) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(stamp s, p (3,) world, q (4,), v_world (3,), omega_body (3,)) of an Odometry."""
    pose = get(get(msg, "pose"), "pose")
    twist = get(get(msg, "twist"), "twist")
    return _odometry_in_world(stamp_from_header(msg), vector3_from_msg(get(pose, "position")),
                              quaternion_from_msg(get(pose, "orientation")), vector3_from_msg(get(twist, "linear")),
                              vector3_from_msg(get(twist, "angular")))


def odometry_from_raw(data: bytes) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`odometry_from_msg` of a serialized Odometry (a ``raw`` subscription's bytes)."""
    f = decode_odometry(data)
    return _odometry_in_world(f.t_s, np.array(f.position_m), np.array(f.quaternion_xyzw), f.velocity_body_mps,
                              np.array(f.angular_velocity_body_radps))


def _odometry_in_world(t_s: float, p: np.ndarray, q: np.ndarray, v_body, w: np.ndarray):
    if np.all(np.isfinite(q)) and np.linalg.norm(q) > 1e-9:
        v_world = np.array(rotate_by_quaternion(q, v_body))
    else:
        v_world = np.full(3, np.nan)  # unusable attitude: let the consumer's finiteness check catch it
    return t_s, p, q, v_world, w


def state_from_odometry(msg: Any) -> tuple[float, np.ndarray]:
    """(stamp s, x (12,)) of an Odometry; x is NaN-filled where the message is not finite."""
    return _state(*odometry_from_msg(msg))


def state_from_raw_odometry(data: bytes) -> tuple[float, np.ndarray]:
    """:func:`state_from_odometry` of a serialized Odometry (a ``raw`` subscription's bytes)."""
    return _state(*odometry_from_raw(data))


def _state(t_s: float, p: np.ndarray, q: np.ndarray, v: np.ndarray, w: np.ndarray) -> tuple[float, np.ndarray]:
    try:
        rpy = quaternion_to_rpy(q)
    except DataError:
        rpy = np.full(3, np.nan)
    return t_s, np.concatenate([p, rpy, v, w])
