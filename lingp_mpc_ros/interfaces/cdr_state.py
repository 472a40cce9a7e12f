"""The 100 Hz state stream (Clock, PoseStamped, Odometry) straight to and from its wire format.

Every node of the lockstep reads the odometry of every control period, and the bridge
writes it; rclpy's generated message classes cost tens of microseconds per message to build
and to convert (nested Python objects, two 36-element covariance arrays), several times that
on a loaded machine. These functions read and write the serialized form that DDS carries
(subscriptions and publishers with ``raw`` bytes) with precompiled ``struct`` layouts.

The format is CDR as ROS 2 serializes it: a 4-byte encapsulation header (``00 01 00 00``:
little-endian plain CDR), then the fields in declaration order, each aligned to its own size
counted from the end of the header; a string is a uint32 length that includes the
terminating NUL, then its bytes. tests/foundation/test_cdr_state.py checks every function
against rclpy's own serialization.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

from lingp_mpc_ros.errors import DataError

ENCAPSULATION_LE = b"\x00\x01\x00\x00"
_HEADER_LEN = len(ENCAPSULATION_LE)
_STAMP = struct.Struct("<iI")
_UINT32 = struct.Struct("<I")
_POSE = struct.Struct("<7d")                # position xyz, orientation xyzw
_TWIST = struct.Struct("<6d")               # linear xyz, angular xyz
_COVARIANCE_LEN = 36 * 8
_ZERO_COVARIANCE = bytes(_COVARIANCE_LEN)
NS_PER_S = 1_000_000_000


class OdometryFields(NamedTuple):
    """What the package reads from a ``nav_msgs/Odometry`` (frames: module docstring of state_msgs)."""

    t_s: float
    frame_id: str
    child_frame_id: str
    position_m: tuple[float, float, float]
    quaternion_xyzw: tuple[float, float, float, float]
    velocity_body_mps: tuple[float, float, float]
    angular_velocity_body_radps: tuple[float, float, float]


def _stamp_bytes(t_s: float) -> bytes:
    t_ns = int(round(float(t_s) * NS_PER_S))
    if t_ns < 0:
        raise DataError(f"stamp t_s = {t_s!r}: expected >= 0 (sim time)")
    return _STAMP.pack(t_ns // NS_PER_S, t_ns % NS_PER_S)


def _string_bytes(text: str, offset: int) -> bytes:
    """A CDR string that starts at ``offset`` (relative to the data start), with its alignment padding."""
    data = text.encode() + b"\x00"
    return bytes(-offset % 4) + _UINT32.pack(len(data)) + data


def _padding(offset: int, alignment: int) -> bytes:
    return bytes(-offset % alignment)


def encode_clock(t_s: float) -> bytes:
    """Serialized ``rosgraph_msgs/Clock`` at sim time ``t_s`` (s)."""
    return ENCAPSULATION_LE + _stamp_bytes(t_s)


def encode_pose_stamped(t_s: float, frame_id: str, position_m, quaternion_xyzw) -> bytes:
    """Serialized ``geometry_msgs/PoseStamped``: stamp (s), frame, position (3,) m, quaternion (x, y, z, w)."""
    out = bytearray(_stamp_bytes(t_s))
    out += _string_bytes(frame_id, len(out))
    out += _padding(len(out), 8)
    out += _POSE.pack(*(float(v) for v in position_m), *(float(v) for v in quaternion_xyzw))
    return ENCAPSULATION_LE + bytes(out)


def encode_odometry(t_s: float, frame_id: str, child_frame_id: str, position_m, quaternion_xyzw,
                    velocity_body_mps, angular_velocity_body_radps) -> bytes:
    """Serialized ``nav_msgs/Odometry`` with zero covariances (not estimated); the twist is in the child frame."""
    out = bytearray(_stamp_bytes(t_s))
    out += _string_bytes(frame_id, len(out))
    out += _string_bytes(child_frame_id, len(out))
    out += _padding(len(out), 8)
    out += _POSE.pack(*(float(v) for v in position_m), *(float(v) for v in quaternion_xyzw))
    out += _ZERO_COVARIANCE
    out += _TWIST.pack(*(float(v) for v in velocity_body_mps), *(float(v) for v in angular_velocity_body_radps))
    out += _ZERO_COVARIANCE
    return ENCAPSULATION_LE + bytes(out)


class PoseFields(NamedTuple):
    """A ``geometry_msgs/PoseStamped``: stamp (s), frame, position (m), orientation (x, y, z, w)."""

    t_s: float
    frame_id: str
    position_m: tuple[float, float, float]
    quaternion_xyzw: tuple[float, float, float, float]


def _read_string(data: bytes, offset: int, field: str) -> tuple[str, int]:
    offset += -offset % 4
    (length,) = _UINT32.unpack_from(data, _HEADER_LEN + offset)
    start = _HEADER_LEN + offset + 4
    if length == 0 or start + length > len(data) or data[start + length - 1] != 0:
        raise DataError(f"{field}: string of length {length} at byte {start} does not fit a {len(data)}-byte message")
    return data[start:start + length - 1].decode(errors="replace"), offset + 4 + length


def _read_header(data: bytes, what: str) -> tuple[float, str, int]:
    """The leading ``std_msgs/Header``: (stamp s, frame_id, offset of the next field)."""
    if data[:2] != ENCAPSULATION_LE[:2]:
        raise DataError(f"{what}: encapsulation {data[:4].hex()!r}: expected {ENCAPSULATION_LE.hex()!r} (little-endian CDR)")
    sec, nanosec = _STAMP.unpack_from(data, _HEADER_LEN)
    frame_id, offset = _read_string(data, 8, f"{what}.header.frame_id")
    return sec + nanosec * 1e-9, frame_id, offset


def decode_odometry(data: bytes, what: str = "Odometry") -> OdometryFields:
    """The fields of a serialized ``nav_msgs/Odometry`` (covariances skipped); DataError names what is wrong."""
    data = bytes(data)
    try:
        t_s, frame_id, offset = _read_header(data, what)
        child_frame_id, offset = _read_string(data, offset, f"{what}.child_frame_id")
        offset += -offset % 8
        pose = _POSE.unpack_from(data, _HEADER_LEN + offset)
        twist = _TWIST.unpack_from(data, _HEADER_LEN + offset + _POSE.size + _COVARIANCE_LEN)
    except struct.error:
        raise DataError(f"{what}: {len(data)} bytes are too few for an Odometry") from None
    return OdometryFields(t_s, frame_id, child_frame_id, pose[0:3], pose[3:7], twist[0:3], twist[3:6])


def header_and_doubles(data: bytes, layout: struct.Struct, what: str, kind: str) -> tuple[float, str, tuple[float, ...]]:
    """(stamp s, frame_id, the doubles) of a serialized message of type ``kind`` that is a
    ``std_msgs/Header`` followed by ``layout``'s float64 fields; DataError names what is wrong."""
    data = bytes(data)
    try:
        t_s, frame_id, offset = _read_header(data, what)
        values = layout.unpack_from(data, _HEADER_LEN + offset + (-offset % 8))
    except struct.error:
        raise DataError(f"{what}: {len(data)} bytes are too few for a {kind}") from None
    return t_s, frame_id, values


def decode_pose_stamped(data: bytes, what: str = "PoseStamped") -> PoseFields:
    """The fields of a serialized ``geometry_msgs/PoseStamped``; DataError names what is wrong."""
    t_s, frame_id, pose = header_and_doubles(data, _POSE, what, "PoseStamped")
    return PoseFields(t_s, frame_id, pose[0:3], pose[3:7])


def stamp_of(data: bytes, what: str = "message") -> float:
    """Stamp (s) of a serialized message whose first field is a ``builtin_interfaces/Time``
    (``header.stamp`` or ``Clock.clock``), without decoding the rest."""
    try:
        sec, nanosec = _STAMP.unpack_from(data, _HEADER_LEN)
    except struct.error:
        raise DataError(f"{what}: {len(data)} bytes are too few for a stamp") from None
    return sec + nanosec * 1e-9
