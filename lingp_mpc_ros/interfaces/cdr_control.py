"""The 100 Hz control stream (MotorCommand, PositionSetpoint, ControllerStatus, VehicleStatus)
straight to and from its wire format.

Every tick of the lockstep the controllers publish a command and a status and the bridge a
status per drone, all in one process (params/layout.yaml). Building rclpy's message objects
and converting them to C for the middleware cost ~25-40 us per message here (a third of each
publish); the bridge's command subscriptions paid as much again to build the message objects
it reads four or ten floats from. These functions write and read the serialized form, as
:mod:`.cdr_state` does for the state stream (same format: little-endian plain CDR, each field
aligned to its own size counted from the end of the 4-byte encapsulation header).
tests/foundation/test_cdr_control.py checks every function against rclpy's own serialization.
"""

from __future__ import annotations

import struct
from typing import Sequence

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.interfaces.cdr_state import ENCAPSULATION_LE, _padding, _stamp_bytes, _string_bytes, header_and_doubles
from lingp_mpc_ros.interfaces.status_msgs import ControllerStatus

_UINT32 = struct.Struct("<I")
_DOUBLES_3 = struct.Struct("<3d")
_DOUBLES_4 = struct.Struct("<4d")
_DOUBLES_10 = struct.Struct("<10d")  # TrajectoryPoint: position, velocity, acceleration, yaw


class _Writer:
    """A CDR body under construction: fields appended in declaration order, each aligned."""

    def __init__(self, t_s: float, frame_id: str) -> None:
        self.out = bytearray(_stamp_bytes(t_s))  # std_msgs/Header
        self.string(frame_id)

    def string(self, text: str) -> None:
        self.out += _string_bytes(text, len(self.out))

    def doubles(self, layout: struct.Struct, values) -> None:
        self.out += _padding(len(self.out), 8)
        self.out += layout.pack(*(float(v) for v in values))

    def double(self, value: float) -> None:
        self.out += _padding(len(self.out), 8)
        self.out += struct.pack("<d", float(value))

    def uint32(self, value: int) -> None:
        self.out += _padding(len(self.out), 4)
        self.out += _UINT32.pack(int(value))

    def uint8(self, value: int) -> None:
        self.out.append(int(value))

    def finish(self) -> bytes:
        return ENCAPSULATION_LE + bytes(self.out)


def encode_motor_command(t_s: float, frame_id: str, omega_sq_rad2_s2) -> bytes:
    """Serialized ``lingp_mpc_msgs/MotorCommand``: stamp (s), the drone's body frame, squared rotor speeds (4,) ((rad/s)^2)."""
    w = _Writer(t_s, frame_id)
    w.doubles(_DOUBLES_4, np.asarray(omega_sq_rad2_s2, dtype=float).reshape(4))
    return w.finish()


def encode_position_setpoint(t_s: float, frame_id: str, point) -> bytes:
    """Serialized ``lingp_mpc_msgs/PositionSetpoint`` of a (10,) [p (m), v (m/s), a (m/s^2), yaw (rad)] (world)."""
    w = _Writer(t_s, frame_id)
    w.doubles(_DOUBLES_10, np.asarray(point, dtype=float).reshape(10))
    return w.finish()


def encode_controller_status(s: ControllerStatus) -> bytes:
    """Serialized ``lingp_mpc_msgs/ControllerStatus`` (what :func:`~.status_msgs.status_msg` holds), frame ``world``."""
    w = _Writer(s.t_s, "world")
    w.string(s.drone)
    w.string(s.controller)
    w.doubles(_DOUBLES_3, np.asarray(s.tracking_error_m, dtype=float).reshape(3))
    w.double(s.solve_time_s)
    w.uint32(s.iterations)
    w.uint8(bool(s.solver_success))
    w.string(str(s.solver_status))
    w.uint8(bool(s.lingp_used))
    w.double(s.lingp_age_s)
    w.uint8(s.failsafe)
    w.string(s.message)
    return w.finish()


def encode_vehicle_status(t_s: float, drone: str, mode: str, command_source: str, bad_command_reasons: Sequence[str],
                          bad_command_counts: Sequence[int], lockstep_timeouts: int, rotor_speed_radps,
                          interaction_force_n) -> bytes:
    """Serialized ``lingp_mpc_msgs/VehicleStatus`` (field meanings: msg_defs/msg/VehicleStatus.msg), frame ``world``."""
    if len(bad_command_reasons) != len(bad_command_counts):
        raise DataError(f"VehicleStatus of {drone}: {len(bad_command_reasons)} bad_command_reasons but "
                        f"{len(bad_command_counts)} bad_command_counts; expected one count per reason")
    w = _Writer(t_s, "world")
    w.string(drone)
    w.string(mode)
    w.string(command_source)
    w.uint32(len(bad_command_reasons))
    for reason in bad_command_reasons:
        w.string(reason)
    w.uint32(len(bad_command_counts))
    for count in bad_command_counts:
        w.uint32(count)
    w.uint32(lockstep_timeouts)
    w.doubles(_DOUBLES_4, np.asarray(rotor_speed_radps, dtype=float).reshape(4))
    w.doubles(_DOUBLES_3, np.asarray(interaction_force_n, dtype=float).reshape(3))
    return w.finish()


def decode_motor_command(data: bytes, what: str = "MotorCommand") -> tuple[float, np.ndarray]:
    """(stamp s, squared rotor speeds (4,) ((rad/s)^2)) of a serialized MotorCommand; values are not sanitized."""
    t_s, _frame, values = header_and_doubles(data, _DOUBLES_4, what, "MotorCommand")
    return t_s, np.array(values)


def decode_position_setpoint(data: bytes, what: str = "PositionSetpoint") -> tuple[float, np.ndarray]:
    """(stamp s, (10,) [p, v, a, yaw]) of a serialized PositionSetpoint."""
    t_s, _frame, values = header_and_doubles(data, _DOUBLES_10, what, "PositionSetpoint")
    return t_s, np.array(values)
