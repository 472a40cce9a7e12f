"""The swarm state handed out by the simulator (true state, onboard estimate, hook input)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lingp_mpc_ros.rotation import quaternion_to_rpy

from sim_bridge.errors import SimBridgeError


class UnknownDroneError(SimBridgeError, KeyError):
    """A drone name that is not in the swarm; the message lists the known names."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0]) if self.args else ""


class SwarmState(NamedTuple):
    """State of all drones at one instant, world frame (docs/CONVENTIONS.md). Immutable record.

    Attributes
    ----------
    names
        Drone names, in row order.
    t_s
        Simulation time (s).
    position_m
        (N, 3) positions (m).
    quaternion_xyzw
        (N, 4) attitudes body -> world (x, y, z, w).
    velocity_mps
        (N, 3) linear velocities (m/s), world frame.
    angular_velocity_body_radps
        (N, 3) body rates (rad/s), body frame.
    """

    names: tuple[str, ...]
    t_s: float
    position_m: np.ndarray
    quaternion_xyzw: np.ndarray
    velocity_mps: np.ndarray
    angular_velocity_body_radps: np.ndarray

    @property
    def rpy_rad(self) -> np.ndarray:
        """(N, 3) roll, pitch, yaw (rad), ZYX."""
        return quaternion_to_rpy(self.quaternion_xyzw)

    @property
    def x(self) -> np.ndarray:
        """(N, 12) states [p, rpy, v, omega_body] as in docs/CONVENTIONS.md."""
        return np.concatenate([self.position_m, self.rpy_rad, self.velocity_mps,
                               self.angular_velocity_body_radps], axis=1)

    def index(self, name: str) -> int:
        """Row of drone ``name``; raises :class:`UnknownDroneError` if absent."""
        try:
            return self.names.index(name)
        except ValueError:
            raise UnknownDroneError(f"unknown drone {name!r}; the swarm has {list(self.names)}") from None

    def x_of(self, name: str) -> np.ndarray:
        """(12,) state of drone ``name``."""
        return self.x[self.index(name)]
