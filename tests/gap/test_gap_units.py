"""Unit checks of the diagnosis pieces against independent truths (synthetic rows, fixed seeds)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import StateSpace, lsim

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.flightdata import FlightData
from lingp_mpc_ros.gap import build_gap_data, load_gap_params
from lingp_mpc_ros.gap.effects import ConstantBias, MotorLag
from lingp_mpc_ros.gap.openloop import kstep_position_error_m


def _hover_flight(n=2000, dt=0.01, bias_n=(0.0, 0.0, 0.0), seed=0):
    """A drone hovering with thrust m g; a constant world force shows as a constant acceleration."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    m = 0.03
    thrust = m * 9.81 * (1 + 0.05 * np.sin(2 * np.pi * 1.3 * t)) + rng.normal(0, 2e-4, n)
    acc = np.zeros((n, 3))
    acc[:, 2] = thrust / m
    acc += np.asarray(bias_n) / m
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    pos = np.tile([0.0, 0.0, 0.5], (n, 1))
    return FlightData("cf9", t, pos, q, np.zeros((n, 3)), m, thrust_n=thrust, acceleration_mps2=acc, source="sim")


def test_bias_recovered_with_uncertainty():
    truth = np.array([0.004, -0.002, 0.001])
    data = build_gap_data([_hover_flight(bias_n=truth)])
    fit = ConstantBias().fit(data, data.residual_n, data.train)
    assert np.allclose(fit.gains, truth, atol=1e-5)  # noise-free in x, y; 2e-4 N thrust noise in z


def _first_order_lag(t_s, u, tau_s):
    """Truth: the continuous lag tau y' = u - y, y(t_0) = u_0, simulated by scipy with the input held
    over each sample step (the thrust command is piecewise constant)."""
    system = StateSpace([[-1.0 / tau_s]], [[1.0 / tau_s]], [[1.0]], [[0.0]])
    _, y, _ = lsim(system, u, t_s - t_s[0], X0=[u[0]], interp=False)
    return y


def test_motor_lag_time_constant_recovered():
    base = _hover_flight()
    data = build_gap_data([base])
    tau = 0.05
    lagged = np.empty_like(data.thrust_n)
    for seg in data.segment_slices():
        lagged[seg] = _first_order_lag(data.t_s[seg], data.thrust_n[seg], tau)
    target = data.body_z * (lagged - data.thrust_n)[:, None]
    fit = MotorLag().fit(data, target, data.train)
    assert fit.params()["tau_s"] == pytest.approx(tau, rel=0.02)
    assert fit.params()["gain"] == pytest.approx(1.0, rel=0.02)


def test_kstep_error_is_zero_for_consistent_log_and_grows_with_force():
    dt, n, m = 0.01, 300, 0.03
    t = np.arange(n) * dt
    force = 0.003  # N along x, unmodelled
    a = force / m
    pos = np.stack([0.5 * a * t ** 2, np.zeros(n), np.full(n, 0.5)], axis=1)
    vel = np.stack([a * t, np.zeros(n), np.zeros(n)], axis=1)
    acc = np.tile([a, 0.0, 9.81], (n, 1))
    fl = FlightData("cf9", t, pos, np.tile([0, 0, 0, 1.0], (n, 1)), vel, m, thrust_n=np.full(n, m * 9.81),
                    acceleration_mps2=acc, source="sim")
    data = build_gap_data([fl])
    k = 20
    err = kstep_position_error_m(data, k)
    assert np.allclose(err, 0.5 * a * (k * dt) ** 2, rtol=1e-6)  # closed form of the missed force
    err_fixed = kstep_position_error_m(data, k, force_n=data.residual_n)
    assert np.max(err_fixed) < 1e-9


def test_params_validation():
    with pytest.raises(ParameterError):
        load_gap_params(overrides={"test_fraction": 1.5})
    with pytest.raises(ParameterError):
        load_gap_params(overrides={"no_such_key": 1})
