"""Mocap latency: the logged pose is ``tau`` late relative to the commands.

The residual then compares the thrust of ``t - tau`` (which produced the logged
acceleration) with the thrust of ``t``: ``f = k (T(t - tau) - T(t))`` along body z.
"""

from __future__ import annotations

from lingp_mpc_ros.gap.effects.base import CandidateEffect, body_z_force
from lingp_mpc_ros.gap.effects.signals import delayed


class MocapLatency(CandidateEffect):
    name = "mocap_latency"
    summary = "pose late by tau: f = k (T(t - tau) - T(t)) along body z"
    shape_names = ("latency_s",)
    gain_names = ("gain",)
    shape_grid = ((0.005, 0.01, 0.02, 0.035, 0.06),)
    shape_bounds = ((0.001, 0.2),)
    gain_bounds = ((0.0, 2.0),)  # a late pose, never an early one
    memoryless = False  # a delay along each segment

    def basis(self, data, shape, constants):
        (tau,) = shape
        return body_z_force(data, delayed(data, data.thrust_n, tau) - data.thrust_n)[:, :, None]
