"""Model tests: equilibrium, rotor layout, Jacobians vs finite differences, ZOH vs integration."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.model import (
    QuadrotorParams,
    discretize_hover,
    discretize_zoh,
    hover_jacobians,
    rk4_step,
    state_derivative,
)

PARAMS = QuadrotorParams()


def test_hover_is_an_equilibrium():
    lin = hover_jacobians(PARAMS, yaw_rad=0.4)
    xdot = state_derivative(lin.x_hover, lin.u_hover_sq, PARAMS)
    np.testing.assert_allclose(xdot, 0.0, atol=1e-12)


def test_rotor_layout_signs_follow_conventions():
    # Spinning the two left rotors (2, 3) faster must roll right-side-down: +tau_x.
    u = np.full(4, PARAMS.hover_input_radps2)
    u_left = u * np.array([1.0, 1.0, 1.1, 1.1])
    assert state_derivative(np.zeros(12), u_left, PARAMS)[9] > 0
    # Back rotors (1, 2) faster: +tau_y, which pitches the nose down.
    u_back = u * np.array([1.0, 1.1, 1.1, 1.0])
    assert state_derivative(np.zeros(12), u_back, PARAMS)[10] > 0
    # Clockwise rotors (0, 2) faster: reaction torque +z.
    u_cw = u * np.array([1.1, 1.0, 1.1, 1.0])
    assert state_derivative(np.zeros(12), u_cw, PARAMS)[11] > 0


def _fd_jacobian(fun, x0, eps):
    cols = []
    for i in range(x0.size):
        step = np.zeros_like(x0)
        step[i] = eps[i]
        cols.append((fun(x0 + step) - fun(x0 - step)) / (2 * eps[i]))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0])
def test_jacobians_match_central_differences(yaw):
    lin = hover_jacobians(PARAMS, yaw_rad=yaw)
    a_fd = _fd_jacobian(lambda x: state_derivative(x, lin.u_hover_sq, PARAMS), lin.x_hover, np.full(12, 1e-6))
    b_fd = _fd_jacobian(lambda u: state_derivative(lin.x_hover, u, PARAMS), lin.u_hover_sq, np.full(4, 1.0))
    g_fd = _fd_jacobian(
        lambda f: state_derivative(lin.x_hover, lin.u_hover_sq, PARAMS, force_world_n=f), np.zeros(3), np.full(3, 1e-4)
    )
    # Central differences of smooth trig functions: error O(eps^2), tolerance 1e-6 relative to entries ~10.
    np.testing.assert_allclose(lin.a_c, a_fd, atol=1e-6)
    np.testing.assert_allclose(lin.b_c, b_fd, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(lin.g_c, g_fd, rtol=1e-8, atol=1e-9)


def test_zoh_matches_integrated_linear_system():
    lin = hover_jacobians(PARAMS)
    dt = 0.01
    a_d, b_d = discretize_zoh(lin.a_c, lin.b_c, dt)
    rng = np.random.default_rng(0)
    x0 = rng.normal(size=12) * 0.1
    u = rng.normal(size=4) * 1e4
    sol = solve_ivp(lambda t, x: lin.a_c @ x + lin.b_c @ u, (0, dt), x0, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a_d @ x0 + b_d @ u, sol.y[:, -1], rtol=1e-9, atol=1e-12)


def test_force_map_is_dt_over_m_and_half_dt_squared_over_m():
    dt = 0.01
    model = discretize_hover(PARAMS, dt)
    m = PARAMS.mass_kg
    np.testing.assert_allclose(model.g[6:9], np.eye(3) * dt / m, rtol=1e-12)
    np.testing.assert_allclose(model.g[0:3], np.eye(3) * dt**2 / (2 * m), rtol=1e-12)
    np.testing.assert_allclose(model.g[3:6], 0.0, atol=1e-15)
    np.testing.assert_allclose(model.g[9:12], 0.0, atol=1e-15)


def test_linear_model_tracks_nonlinear_for_small_deviation():
    dt = 0.01
    model = discretize_hover(PARAMS, dt)
    lin = model.linearization
    dx = np.zeros(12)
    dx[3], dx[10] = 0.01, 0.02
    du = np.array([1.0, -1.0, 0.5, -0.5]) * 1e3
    x_nl = rk4_step(lin.x_hover + dx, lin.u_hover_sq + du, PARAMS, dt)
    x_lin = model.a @ dx + model.b @ du
    # Second-order terms in the 1e-2 rad deviation: allow 1e-5 absolute.
    np.testing.assert_allclose(x_nl - lin.x_hover, x_lin, atol=1e-5)


def test_bad_parameters_name_the_field():
    with pytest.raises(ParameterError, match="mass_kg"):
        QuadrotorParams(mass_kg=-1.0)
    with pytest.raises(ParameterError, match="inertia_kgm2"):
        QuadrotorParams(inertia_kgm2=(1.0, 2.0))
    with pytest.raises(ParameterError, match="rotor_speed_max_radps"):
        QuadrotorParams(rotor_speed_max_radps=100.0)
