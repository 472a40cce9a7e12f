"""Motor lag: the thrust follows the command through a first-order lag of time constant tau.

``f = k (lag_tau(T) - T)`` along body z (k ~ 1 for a pure lag).
"""

from __future__ import annotations

from lingp_mpc_ros.gap.effects.base import CandidateEffect, body_z_force
from lingp_mpc_ros.gap.effects.signals import lowpass


class MotorLag(CandidateEffect):
    name = "motor_lag"
    summary = "thrust through a first-order lag: f = k (lag_tau(T) - T) along body z"
    shape_names = ("tau_s",)
    gain_names = ("gain",)
    shape_grid = ((0.01, 0.02, 0.04, 0.07, 0.12),)
    shape_bounds = ((0.002, 0.3),)
    gain_bounds = ((0.0, 2.0),)  # a lag delays the thrust, it never leads it
    memoryless = False  # a filter along each segment

    def basis(self, data, shape, constants):
        (tau,) = shape
        return body_z_force(data, lowpass(data, data.thrust_n, tau) - data.thrust_n)[:, :, None]
