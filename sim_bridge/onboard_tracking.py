"""Full-state tracking controller like the Crazyflie firmware's Mellinger controller: what flies ``cmd_full_state``.

The Crazyflie takes Crazyswarm2's ``FullState`` setpoint (position, velocity, acceleration,
attitude, body rates) and tracks it with its onboard controller (``stabilizer.controller``: 2 =
Mellinger, 4 = Brescianini; PID ignores the acceleration). This module stands in for it,
geometric tracking on SO(3) (Lee, Leok, McClamroch 2010; Mellinger, Kumar 2011), SI throughout:

1. acceleration  a = a_ff + g e_z - Kp e_p - Ki int(e_p) - Kd e_v,  e_p = p - p_sp, e_v = v - v_sp
2. thrust        F = m a . b_z (the current body z axis)
3. attitude      b_z,sp = a / |a| (tilt limited to ``max_tilt_rad``), heading from the setpoint's
                 yaw; R_sp = [b_x,sp  b_y,sp  b_z,sp]
4. torque        tau = J (-Kr e_R - Kw (omega - omega_sp)),  e_R = vee(R_sp^T R - R^T R_sp) / 2
5. rotors        u = M^-1 [F, tau], clipped to [w_min^2, w_max^2]

The acceleration feed-forward carries what the sender wants the rotors to produce beyond
gravity (``cmd_full_state``'s ``acc``): a sender that compensates a known disturbance (the MPC's
LinGP term) puts the compensation there, and the feedback only corrects what it did not
predict. The controller uses the vehicle's nominal parameters and the onboard estimate.
"""

from __future__ import annotations

import math
import numpy as np

from lingp_mpc_ros.rotation import rpy_to_matrix

from sim_bridge.commands import FullStateCommand
from sim_bridge.config import GRAVITY_MPS2, DroneParams, TrackingGains
from sim_bridge.rotors import RotorAllocation


def _vee(m: np.ndarray) -> np.ndarray:
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


class OnboardTracking:
    """The tracking controller of one quadrotor (see the module docstring).

    Parameters
    ----------
    gains
        The ``onboard_tracking`` block of params/sim.yaml.
    vehicle
        Nominal vehicle parameters (mass, kf, km, arm, inertia, rotor-speed limits).
    dt_s
        Period at which :meth:`step` is called (s).
    """

    def __init__(self, gains: TrackingGains, vehicle: DroneParams, dt_s: float) -> None:
        if not dt_s > 0:
            raise ValueError(f"OnboardTracking: dt_s = {dt_s!r}; expected > 0 s")
        self.gains = gains
        self.vehicle = vehicle
        self.dt_s = float(dt_s)
        self._allocate = RotorAllocation.of_vehicle(vehicle)
        self._inertia = np.asarray(vehicle.inertia_kgm2, dtype=float)
        self._kp = np.asarray(gains.position_kp_per_s2, dtype=float)
        self._ki = np.asarray(gains.position_ki_per_s3, dtype=float)
        self._i_lim = np.asarray(gains.position_integral_limit_m_s, dtype=float)
        self._kd = np.asarray(gains.velocity_kd_per_s, dtype=float)
        self._kr = np.asarray(gains.attitude_kr_per_s2, dtype=float)
        self._kw = np.asarray(gains.rate_kw_per_s, dtype=float)
        self.reset()

    def reset(self) -> None:
        """Clear the position integral."""
        self._int_p = np.zeros(3)

    def step(self, x: np.ndarray, sp: FullStateCommand) -> np.ndarray:
        """(4,) squared rotor speeds ((rad/s)^2) for the 12-state ``x`` [p, rpy, v (world), omega (body)]."""
        x = np.asarray(x, dtype=float)
        p, rpy, v, w = x[0:3], x[3:6], x[6:9], x[9:12]
        e_p = p - sp.position_m
        e_v = v - sp.velocity_mps
        self._int_p = np.clip(self._int_p + e_p * self.dt_s, -self._i_lim, self._i_lim)
        acc = sp.acceleration_mps2 + np.array([0.0, 0.0, GRAVITY_MPS2]) - self._kp * e_p - self._ki * self._int_p - self._kd * e_v
        acc[2] = max(acc[2], 0.1 * GRAVITY_MPS2)  # never ask for thrust downwards
        # Tilt limit: keep the vertical part, shorten the horizontal one.
        horizontal = math.hypot(acc[0], acc[1])
        max_horizontal = acc[2] * math.tan(self.gains.max_tilt_rad)
        if horizontal > max_horizontal:
            acc[0:2] *= max_horizontal / horizontal

        rot = rpy_to_matrix(rpy)
        thrust = self.vehicle.mass_kg * max(float(acc @ rot[:, 2]), 0.0)
        z_sp = acc / np.linalg.norm(acc)
        heading = np.array([math.cos(sp.yaw_rad), math.sin(sp.yaw_rad), 0.0])
        y_sp = np.cross(z_sp, heading)
        y_sp /= np.linalg.norm(y_sp)
        rot_sp = np.column_stack([np.cross(y_sp, z_sp), y_sp, z_sp])
        e_r = 0.5 * _vee(rot_sp.T @ rot - rot.T @ rot_sp)
        torque = self._inertia * (-self._kr * e_r - self._kw * (w - sp.angular_velocity_body_radps))

        return self._allocate(thrust, torque)[0]
