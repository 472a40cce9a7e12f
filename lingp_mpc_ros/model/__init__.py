"""Quadrotor model: parameters, nonlinear dynamics, hover linearization, ZOH discretization.

Pure numpy/scipy; the controller's belief about the vehicle, never the simulator's truth.
"""

from lingp_mpc_ros.model.quad_params import QuadrotorParams, load_quadrotor_params
from lingp_mpc_ros.model.dynamics import NX, NU, state_derivative, rk4_step
from lingp_mpc_ros.model.linearization import HoverLinearization, hover_jacobians, discretize_zoh, DiscreteModel, discretize_hover

__all__ = [
    "QuadrotorParams",
    "load_quadrotor_params",
    "NX",
    "NU",
    "state_derivative",
    "rk4_step",
    "HoverLinearization",
    "hover_jacobians",
    "discretize_zoh",
    "DiscreteModel",
    "discretize_hover",
]
