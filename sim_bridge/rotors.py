"""Rotor geometry, the force/torque mixer and the first-order motor lag.

Layout (docs/CONVENTIONS.md, Crazyflie "X"): rotor i at body (x, y) = a * (sx_i, sy_i),
a = arm / sqrt(2), with (sx, sy) = (+,-), (-,-), (-,+), (+,+) and yaw reaction signs
(+, -, +, -). For squared rotor speeds u (rad/s)^2::

    F_z   = kf * sum(u)
    tau_x = kf a (-u0 - u1 + u2 + u3)
    tau_y = kf a (-u0 + u1 + u2 - u3)
    tau_z = km (u0 - u1 + u2 - u3)
"""

from __future__ import annotations

import math

import numpy as np

ROTOR_SIGN_X = np.array([1.0, -1.0, -1.0, 1.0])
"""Sign of each rotor's body-x position."""
ROTOR_SIGN_Y = np.array([-1.0, -1.0, 1.0, 1.0])
"""Sign of each rotor's body-y position."""
ROTOR_YAW_SIGN = np.array([1.0, -1.0, 1.0, -1.0])
"""Sign of each rotor's yaw reaction torque on the body."""


def rotor_positions_body_m(arm_m: float) -> np.ndarray:
    """Rotor positions (4, 3) in the body frame (m); rotor plane at body z = 0."""
    a = arm_m / math.sqrt(2.0)
    return np.stack([a * ROTOR_SIGN_X, a * ROTOR_SIGN_Y, np.zeros(4)], axis=1)


def mixer_matrix(kf_n_per_radps2: float, km_nm_per_radps2: float, arm_m: float) -> np.ndarray:
    """Matrix M (4, 4) with [F_z (N), tau_x, tau_y, tau_z (N m)] = M @ u, u squared rotor speeds (rad/s)^2."""
    a = arm_m / math.sqrt(2.0)
    return np.stack([
        kf_n_per_radps2 * np.ones(4),
        kf_n_per_radps2 * a * ROTOR_SIGN_Y,
        -kf_n_per_radps2 * a * ROTOR_SIGN_X,
        km_nm_per_radps2 * ROTOR_YAW_SIGN,
    ])


def motor_lag_gain(dt_s: float, tau_s: np.ndarray | float) -> np.ndarray:
    """Per-step gain g of the exact discretization w += g (w_cmd - w) of dw/dt = (w_cmd - w) / tau.

    A time constant of 0 gives g = 1 (no lag).
    """
    tau = np.asarray(tau_s, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(tau > 0.0, -np.expm1(-dt_s / np.where(tau > 0.0, tau, 1.0)), 1.0)


class RotorAllocation:
    """Collective thrust and body torques -> squared rotor speeds, clipped to one vehicle's limits.

    The last step of every onboard controller (:mod:`sim_bridge.onboard_pid`,
    :mod:`sim_bridge.onboard_tracking`): u = M^-1 [F, tau] with the vehicle's nominal mixer M.
    """

    def __init__(self, kf_n_per_radps2: float, km_nm_per_radps2: float, arm_m: float,
                 rotor_speed_min_radps: float, rotor_speed_max_radps: float) -> None:
        self._mixer_inv = np.linalg.inv(mixer_matrix(kf_n_per_radps2, km_nm_per_radps2, arm_m))
        self.u_min = rotor_speed_min_radps ** 2
        self.u_max = rotor_speed_max_radps ** 2

    @classmethod
    def of_vehicle(cls, vehicle) -> "RotorAllocation":
        """The allocation of ``vehicle`` (a :class:`sim_bridge.config.DroneParams`: kf, km, arm, rotor-speed limits)."""
        return cls(vehicle.kf_n_per_radps2, vehicle.km_nm_per_radps2, vehicle.arm_m,
                   vehicle.rotor_speed_min_radps, vehicle.rotor_speed_max_radps)

    def __call__(self, thrust_n: float, torque_nm: np.ndarray) -> tuple[np.ndarray, bool]:
        """(4,) squared rotor speeds ((rad/s)^2) and whether any had to be clipped."""
        u = self._mixer_inv @ np.concatenate([[thrust_n], torque_nm])
        saturated = bool(np.any(u < self.u_min) or np.any(u > self.u_max))
        return np.clip(u, self.u_min, self.u_max), saturated
