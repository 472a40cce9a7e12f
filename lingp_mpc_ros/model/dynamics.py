"""Nonlinear rigid-body dynamics of the quadrotor, x = [p, rpy, v, omega], u = squared rotor speeds.

Frames per docs/CONVENTIONS.md: p, v in the world frame (z up), rpy are ZYX Euler angles
(R = Rz(yaw) Ry(pitch) Rx(roll), body -> world), omega in the body frame.
"""

from __future__ import annotations

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.model.quad_params import QuadrotorParams
from lingp_mpc_ros.rotation import euler_rate_matrix, rpy_to_matrix

NX = 12
NU = 4


def _check(name: str, value: np.ndarray, size: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise DataError(f"{name}: expected shape ({size},), got {arr.shape}")
    return arr


def state_derivative(
    x: np.ndarray, u_sq: np.ndarray, params: QuadrotorParams, force_world_n: np.ndarray | None = None
) -> np.ndarray:
    """Time derivative f(x, u) of the 12-state.

    Parameters
    ----------
    x
        State [p (m, world), rpy (rad), v (m/s, world), omega (rad/s, body)], shape (12,).
    u_sq
        Squared rotor speeds [w0^2..w3^2] ((rad/s)^2), shape (4,).
    params
        Vehicle parameters.
    force_world_n
        Optional external force (N, world frame), e.g. downwash, shape (3,).

    Returns
    -------
    numpy.ndarray
        dx/dt, shape (12,), in the units of x per second.
    """
    x = _check("x", x, NX)
    u_sq = _check("u_sq", u_sq, NU)
    rpy, v, omega = x[3:6], x[6:9], x[9:12]
    wrench = params.mixer @ u_sq
    inertia = np.asarray(params.inertia_kgm2)
    rot = rpy_to_matrix(rpy)
    accel = rot[:, 2] * (wrench[0] / params.mass_kg)
    accel[2] -= params.gravity_mps2
    if force_world_n is not None:
        accel = accel + _check("force_world_n", force_world_n, 3) / params.mass_kg
    # Euler's equation with a diagonal inertia: J omega_dot = tau - omega x (J omega).
    omega_dot = (wrench[1:] - np.cross(omega, inertia * omega)) / inertia
    return np.concatenate([v, euler_rate_matrix(rpy) @ omega, accel, omega_dot])


def rk4_step(
    x: np.ndarray,
    u_sq: np.ndarray,
    params: QuadrotorParams,
    dt_s: float,
    force_world_n: np.ndarray | None = None,
) -> np.ndarray:
    """Advance the state by ``dt_s`` seconds with classical RK4, input and force held constant."""
    k1 = state_derivative(x, u_sq, params, force_world_n)
    k2 = state_derivative(x + 0.5 * dt_s * k1, u_sq, params, force_world_n)
    k3 = state_derivative(x + 0.5 * dt_s * k2, u_sq, params, force_world_n)
    k4 = state_derivative(x + dt_s * k3, u_sq, params, force_world_n)
    return x + (dt_s / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
