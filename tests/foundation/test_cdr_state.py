"""The state stream's wire format (interfaces/cdr_state.py) against rclpy's own serialization.

Independent truth: ``rclpy.serialization`` (the rosidl type support DDS uses). Frame names of
every length 0..11 put the doubles after 0..7 bytes of alignment padding; values are random
with a fixed seed, and NaN must survive the trip (the controller's NaN-odometry failsafe).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.interfaces import (
    clock_msg, fill_ros_message, odometry_bytes, odometry_from_msg, odometry_from_raw, odometry_msg, pose_bytes, pose_msg,
    state_from_odometry, state_from_raw_odometry,
)
from lingp_mpc_ros.interfaces.cdr_state import (
    decode_odometry, decode_pose_stamped, encode_clock, encode_odometry, encode_pose_stamped, stamp_of,
)
from lingp_mpc_ros.rotation import rotate_by_quaternion

RNG = np.random.default_rng(0)
FRAME_LENGTHS = range(12)  # 5 is "world", the frame odometry_bytes / pose_bytes write


def random_state():
    q = RNG.normal(size=4)
    return RNG.uniform(0.0, 100.0), RNG.normal(size=3), q / np.linalg.norm(q), RNG.normal(size=3), RNG.normal(size=3)


def rclpy_odometry(t_s, frame, child, p, q, v_world, w) -> Odometry:
    fields = odometry_msg(t_s, child, p, q, v_world, w)
    fields["header"]["frame_id"] = frame
    return fill_ros_message(Odometry(), fields)


@pytest.mark.parametrize("n", FRAME_LENGTHS)
def test_odometry_encodes_what_rclpy_decodes_and_decodes_what_rclpy_encodes(n):
    t_s, p, q, v_world, w = random_state()
    frame, child = ("world" if n == 5 else "w" * n), "c" * (11 - n)
    expected = rclpy_odometry(t_s, frame, child, p, q, v_world, w)
    v_body = rotate_by_quaternion(q, v_world, inverse=True)
    # Padding bytes are not compared: rclpy leaves whatever was in its buffer there.
    assert deserialize_message(encode_odometry(t_s, frame, child, p, q, v_body, w), Odometry) == expected
    fields = decode_odometry(serialize_message(expected))
    assert (fields.frame_id, fields.child_frame_id) == (frame, child)
    assert fields.t_s == pytest.approx(t_s, abs=1e-9)
    np.testing.assert_array_equal(fields.position_m, p)
    np.testing.assert_array_equal(fields.quaternion_xyzw, q)
    np.testing.assert_array_equal(fields.velocity_body_mps, v_body)
    np.testing.assert_array_equal(fields.angular_velocity_body_radps, w)
    if frame == "world":
        assert deserialize_message(odometry_bytes(t_s, child, p, q, v_world, w), Odometry) == expected
    # The package's two readers agree on the state, to the bit.
    raw = serialize_message(expected)
    for a, b in zip(odometry_from_raw(raw), odometry_from_msg(expected)):
        np.testing.assert_array_equal(a, b)
    t_raw, x_raw = state_from_raw_odometry(raw)
    t_msg, x_msg = state_from_odometry(expected)
    assert t_raw == t_msg
    np.testing.assert_array_equal(x_raw, x_msg)


@pytest.mark.parametrize("n", FRAME_LENGTHS)
def test_pose_stamped_and_clock_round_trip_through_rclpy(n):
    t_s, p, q, _, _ = random_state()
    expected = fill_ros_message(PoseStamped(), pose_msg(t_s, p, q))
    expected.header.frame_id = "f" * n
    assert deserialize_message(encode_pose_stamped(t_s, "f" * n, p, q), PoseStamped) == expected
    if n == 5:
        fresh = fill_ros_message(PoseStamped(), pose_msg(t_s, p, q))
        assert deserialize_message(pose_bytes(t_s, p, q), PoseStamped) == fresh
    fields = decode_pose_stamped(serialize_message(expected))
    assert fields.frame_id == "f" * n and fields.position_m == tuple(p) and fields.quaternion_xyzw == tuple(q)
    clock = fill_ros_message(Clock(), clock_msg(t_s))
    assert deserialize_message(encode_clock(t_s), Clock) == clock
    assert stamp_of(serialize_message(clock)) == pytest.approx(t_s, abs=1e-9)
    assert stamp_of(serialize_message(expected)) == fields.t_s


def test_nan_survives_and_a_bad_state_is_nan_filled():
    raw = encode_odometry(1.0, "world", "cf1", [math.nan, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0], [0.0] * 3, [0.0] * 3)
    _, x = state_from_raw_odometry(raw)
    assert math.isnan(x[0]) and np.all(np.isfinite(x[1:]))
    raw = encode_odometry(1.0, "world", "cf1", [0.0] * 3, [0.0] * 4, [1.0] * 3, [0.0] * 3)  # no attitude
    _, x = state_from_raw_odometry(raw)
    assert np.all(np.isnan(x[3:9])) and np.all(np.isfinite(x[0:3]))


def test_malformed_bytes_are_named():
    raw = encode_odometry(1.0, "world", "cf1", [0.0] * 3, [0.0, 0.0, 0.0, 1.0], [0.0] * 3, [0.0] * 3)
    with pytest.raises(DataError, match="/cf1/odom: 100 bytes are too few for an Odometry"):
        decode_odometry(raw[:100], "/cf1/odom")
    with pytest.raises(DataError, match="/cf1/odom: encapsulation '00000000': expected '00010000'"):
        decode_odometry(bytes(4) + raw[4:], "/cf1/odom")
    broken = raw[:12] + (10_000).to_bytes(4, "little") + raw[16:]  # frame_id length beyond the end
    with pytest.raises(DataError, match=r"/cf1/odom.header.frame_id: string of length 10000"):
        decode_odometry(broken, "/cf1/odom")
    with pytest.raises(DataError, match="/cf1/pose: 40 bytes are too few for a PoseStamped"):
        decode_pose_stamped(encode_pose_stamped(1.0, "world", [0.0] * 3, [0.0, 0.0, 0.0, 1.0])[:40], "/cf1/pose")
    with pytest.raises(DataError, match="/clock: 6 bytes are too few for a stamp"):
        stamp_of(encode_clock(1.0)[:6], "/clock")
    with pytest.raises(DataError, match="stamp t_s = -1.0: expected >= 0"):
        encode_clock(-1.0)
