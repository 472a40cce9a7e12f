"""The control stream's wire format (interfaces/cdr_control.py) against rclpy's own serialization.

Independent truth: ``rclpy.serialization`` (the rosidl type support DDS uses) of the messages
the nodes built field by field before (:func:`fill_ros_message` of the dict converters).
Frame and text lengths 0..11 put every later field behind 0..7 bytes of alignment padding;
values are random with a fixed seed; NaN must survive the trip (the bridge counts NaN commands).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from lingp_mpc_msgs.msg import ControllerStatus as ControllerStatusMsg
from lingp_mpc_msgs.msg import MotorCommand, PositionSetpoint, VehicleStatus
from rclpy.serialization import deserialize_message, serialize_message

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.interfaces import (
    ControllerStatus, fill_ros_message, motor_command_from_msg, motor_command_msg, position_setpoint_from_msg,
    position_setpoint_msg, status_msg,
)
from lingp_mpc_ros.interfaces.cdr_control import (
    decode_motor_command, decode_position_setpoint, encode_controller_status, encode_motor_command,
    encode_position_setpoint, encode_vehicle_status,
)
from lingp_mpc_ros.interfaces.fields import header

RNG = np.random.default_rng(0)
LENGTHS = range(12)


@pytest.mark.parametrize("n", LENGTHS)
def test_motor_command_and_setpoint_encode_what_rclpy_decodes_and_decode_what_it_encodes(n):
    t_s, frame = RNG.uniform(0.0, 100.0), "c" * n
    u = RNG.uniform(0.0, 1e6, size=4)
    expected = fill_ros_message(MotorCommand(), motor_command_msg(t_s, frame, u))
    assert deserialize_message(encode_motor_command(t_s, frame, u), MotorCommand) == expected
    t_raw, u_raw = decode_motor_command(serialize_message(expected))
    t_msg, u_msg = motor_command_from_msg(expected)
    assert t_raw == t_msg
    np.testing.assert_array_equal(u_raw, u_msg)

    point = RNG.normal(size=10)
    expected = fill_ros_message(PositionSetpoint(), position_setpoint_msg(t_s, point[0:3], point[3:6], point[6:9], point[9]))
    expected.header.frame_id = frame
    assert deserialize_message(encode_position_setpoint(t_s, frame, point), PositionSetpoint) == expected
    t_raw, p_raw = decode_position_setpoint(serialize_message(expected))
    t_msg, p_msg = position_setpoint_from_msg(expected)
    assert t_raw == t_msg
    np.testing.assert_array_equal(p_raw, p_msg)


@pytest.mark.parametrize("n", LENGTHS)
def test_controller_status_encodes_what_rclpy_decodes(n):
    status = ControllerStatus(RNG.uniform(0.0, 100.0), "d" * n, "linmpc_lingp"[:n], RNG.normal(size=3),
                              RNG.uniform(0.0, 1e-2), int(RNG.integers(0, 2**32)), bool(n % 2), "s" * (11 - n),
                              bool(n % 3), RNG.normal(), n % 4, "m" * n)
    expected = fill_ros_message(ControllerStatusMsg(), status_msg(status))
    assert deserialize_message(encode_controller_status(status), ControllerStatusMsg) == expected


@pytest.mark.parametrize("n", LENGTHS)
def test_vehicle_status_encodes_what_rclpy_decodes(n):
    t_s, drone = RNG.uniform(0.0, 100.0), "cf" + "1" * n
    reasons = ["r" * k for k in range(n % 4)]  # 0..3 reasons of lengths 0..2
    counts = [int(c) for c in RNG.integers(0, 2**32, size=len(reasons))]
    rotors, force = RNG.uniform(0.0, 3000.0, size=4), RNG.normal(size=3)
    expected = fill_ros_message(VehicleStatus(), {"header": header(t_s, "world"), "drone": drone, "mode": "ok"[:n % 3],
                                                  "command_source": "motor"[:n], "lockstep_timeouts": 7 * n})
    expected.bad_command_reasons, expected.bad_command_counts = reasons, counts
    expected.rotor_speed_radps = [float(w) for w in rotors]
    expected.interaction_force_n.x, expected.interaction_force_n.y, expected.interaction_force_n.z = (float(v) for v in force)
    raw = encode_vehicle_status(t_s, drone, "ok"[:n % 3], "motor"[:n], reasons, counts, 7 * n, rotors, force)
    assert deserialize_message(raw, VehicleStatus) == expected


def test_nan_survives_and_malformed_bytes_are_named():
    _, u = decode_motor_command(encode_motor_command(1.0, "cf1", [math.nan, 1.0, 2.0, 3.0]))
    assert math.isnan(u[0]) and np.all(np.isfinite(u[1:]))
    raw = encode_motor_command(1.0, "cf1", [0.0] * 4)
    with pytest.raises(DataError, match="/cf1/cmd_motors: 30 bytes are too few for a MotorCommand"):
        decode_motor_command(raw[:30], "/cf1/cmd_motors")
    with pytest.raises(DataError, match="/cf2/cmd_position: encapsulation '00000000': expected '00010000'"):
        decode_position_setpoint(bytes(4) + encode_position_setpoint(1.0, "world", [0.0] * 10)[4:], "/cf2/cmd_position")
    with pytest.raises(DataError, match="VehicleStatus of cf1: 1 bad_command_reasons but 0 bad_command_counts"):
        encode_vehicle_status(1.0, "cf1", "ok", "motor", ["negative"], [], 0, [0.0] * 4, [0.0] * 3)
