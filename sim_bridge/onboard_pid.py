"""Cascaded PID like the Crazyflie firmware: position -> velocity -> attitude -> body rate -> rotors.

This is the onboard controller of the simulated drones and the project's PID baseline.
It is SI throughout (the firmware's gains are in PWM and degrees, these are not):

1. velocity setpoint  v_sp = v_ff + Kp_p (p_sp - p) + Ki_p int(p_sp - p), |v_sp| <= max_velocity_mps
2. acceleration       a = Kp_v (v_sp - v) + Ki_v int(v_sp - v) + g e_z (integral clamped per axis)
3. thrust             F = m a . b_z (the current body z axis), attitude from the direction of a
                      in the yaw frame, tilt limited to max_tilt_rad
4. rate setpoint      w_sp = Kp_att (rpy_sp - rpy) (yaw error wrapped to [-pi, pi))
5. torque             tau = J (Kp_w (w_sp - w) + Ki_w int(w_sp - w))
6. rotors             u = M^-1 [F, tau], clipped to [w_min^2, w_max^2] (M: :func:`sim_bridge.rotors.mixer_matrix`)

Step 4 treats Euler-angle rates as body rates, as the firmware does (fine for small tilt).
The controller uses the vehicle's *nominal* parameters; it knows nothing about effects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from sim_bridge.config import GRAVITY_MPS2, DroneParams, PidGains
from sim_bridge.rotors import RotorAllocation


@dataclass(frozen=True)
class PidOutput:
    """Result of one PID step: squared rotor speeds and the intermediate targets (for logging)."""

    rotor_speed_sq_radps2: np.ndarray
    thrust_n: float
    rpy_setpoint_rad: np.ndarray
    rate_setpoint_radps: np.ndarray
    saturated: bool


class OnboardPid:
    """Cascaded position PID for one quadrotor.

    Parameters
    ----------
    gains
        The ``onboard_pid`` block of params/sim.yaml.
    vehicle
        Nominal vehicle parameters (mass, kf, km, arm, inertia, rotor-speed limits).
    dt_s
        Period at which :meth:`step` is called (s).
    """

    def __init__(self, gains: PidGains, vehicle: DroneParams, dt_s: float) -> None:
        if not dt_s > 0:
            raise ValueError(f"OnboardPid: dt_s = {dt_s!r}; expected > 0 s")
        self.gains = gains
        self.vehicle = vehicle
        self.dt_s = float(dt_s)
        self._allocate = RotorAllocation.of_vehicle(vehicle)
        self._inertia = np.asarray(vehicle.inertia_kgm2, dtype=float)
        self._kp_p = np.asarray(gains.position_kp_per_s, dtype=float)
        self._ki_p = np.asarray(gains.position_ki_per_s2, dtype=float)
        self._kp_v = np.asarray(gains.velocity_kp_per_s, dtype=float)
        self._ki_v = np.asarray(gains.velocity_ki_per_s2, dtype=float)
        self._i_lim_v = np.asarray(gains.velocity_integral_limit_mps2, dtype=float)
        self._kp_att = np.asarray(gains.attitude_kp_per_s, dtype=float)
        self._kp_w = np.asarray(gains.rate_kp_per_s, dtype=float)
        self._ki_w = np.asarray(gains.rate_ki_per_s2, dtype=float)
        self.reset()

    @property
    def hover_rotor_speed_sq_radps2(self) -> float:
        return self.vehicle.hover_rotor_speed_radps ** 2

    def reset(self) -> None:
        """Clear the integrators."""
        self._int_p = np.zeros(3)
        self._int_v = np.zeros(3)
        self._int_w = np.zeros(3)

    def step(self, x: np.ndarray, position_sp_m: np.ndarray, velocity_ff_mps: Optional[np.ndarray] = None,
             yaw_sp_rad: float = 0.0) -> PidOutput:
        """One control step from the 12-state to squared rotor speeds.

        Parameters
        ----------
        x
            (12,) state [p (m, world), rpy (rad), v (m/s, world), omega (rad/s, body)].
        position_sp_m
            (3,) position setpoint (m, world).
        velocity_ff_mps
            (3,) velocity feed-forward (m/s, world), default 0.
        yaw_sp_rad
            Yaw setpoint (rad).
        """
        g = self.gains
        x = np.asarray(x, dtype=float)
        p, rpy, v, w = x[0:3], x[3:6], x[6:9], x[9:12]
        dt = self.dt_s
        v_ff = np.zeros(3) if velocity_ff_mps is None else np.asarray(velocity_ff_mps, dtype=float)

        e_p = np.asarray(position_sp_m, dtype=float) - p
        self._int_p += e_p * dt
        v_sp = v_ff + self._kp_p * e_p + self._ki_p * self._int_p
        speed = np.linalg.norm(v_sp)
        if speed > g.max_velocity_mps:
            v_sp *= g.max_velocity_mps / speed

        e_v = v_sp - v
        self._int_v = np.clip(self._int_v + self._ki_v * e_v * dt, -self._i_lim_v, self._i_lim_v)
        acc = self._kp_v * e_v + self._int_v + np.array([0.0, 0.0, GRAVITY_MPS2])
        # Never ask for downward thrust: keep a small positive vertical component.
        acc[2] = max(acc[2], 0.1 * GRAVITY_MPS2)

        yaw = rpy[2]
        cy, sy = math.cos(yaw), math.sin(yaw)
        ax_y = cy * acc[0] + sy * acc[1]
        ay_y = -sy * acc[0] + cy * acc[1]
        pitch_sp = math.atan2(ax_y, acc[2])
        roll_sp = math.atan2(-ay_y, math.hypot(ax_y, acc[2]))
        tilt = g.max_tilt_rad
        rpy_sp = np.array([min(max(roll_sp, -tilt), tilt), min(max(pitch_sp, -tilt), tilt), yaw_sp_rad])

        cr, sr = math.cos(rpy[0]), math.sin(rpy[0])
        cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
        body_z = np.array([cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr])
        thrust = self.vehicle.mass_kg * max(float(acc @ body_z), 0.0)

        e_att = rpy_sp - rpy
        e_att[2] = (e_att[2] + math.pi) % (2 * math.pi) - math.pi
        w_sp = self._kp_att * e_att
        e_w = w_sp - w
        self._int_w += e_w * dt
        torque = self._inertia * (self._kp_w * e_w + self._ki_w * self._int_w)

        u, saturated = self._allocate(thrust, torque)
        return PidOutput(u, thrust, rpy_sp, w_sp, saturated)
