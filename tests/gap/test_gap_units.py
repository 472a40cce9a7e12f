"""Unit checks of the diagnosis pieces against independent truths (synthetic rows, fixed seeds)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.signal import StateSpace, lsim

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.flightdata import FlightData
from lingp_mpc_ros.gap import build_gap_data, diagnose, load_gap_params, locate_regions
from lingp_mpc_ros.gap.effects import BodyDrag, ConstantBias, Downwash, MotorLag
from lingp_mpc_ros.gap.effects.downwash import type_pairs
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


def _moving_flight(name, t, pos, m=0.03, force_fn=None, vehicle_type="", seed=0):
    """A level drone logged along ``pos`` (n, 3), its acceleration log that of thrust plus the world force
    ``force_fn(pos, vel)`` (N) it does not know about: the nominal residual is that force (plus 1e-5 N noise).
    (The logged acceleration is not the second derivative of ``pos``: only the residual rows are used.)"""
    rng = np.random.default_rng(seed)
    vel = np.gradient(pos, t, axis=0)
    force = np.zeros_like(pos) if force_fn is None else force_fn(pos, vel)
    thrust = m * 9.81 * (1.0 + 0.02 * np.sin(2 * np.pi * 0.7 * t))
    spec = (force + np.outer(thrust, [0.0, 0.0, 1.0]) + rng.normal(0, 1e-5, pos.shape)) / m
    return FlightData(name, t, pos, np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1)), vel, m, thrust_n=thrust,
                      acceleration_mps2=spec, source="sim", vehicle_type=vehicle_type)


def test_body_drag_recovered():
    """f = -c v |v| on a drone flying a horizontal circle at 1.5 m/s with a vertical bob: c_xy, c_z back to 1 %."""
    t = np.arange(0.0, 20.0, 0.01)
    pos = np.stack([0.8 * np.cos(1.9 * t), 0.8 * np.sin(1.9 * t), 0.6 + 0.2 * np.sin(1.3 * t)], axis=1)
    c_xy, c_z = 0.004, 0.009

    def drag(p, v):
        speed = np.linalg.norm(v, axis=1)[:, None]
        return -np.array([c_xy, c_xy, c_z]) * v * speed

    data = build_gap_data([_moving_flight("cf9", t, pos, force_fn=drag)])
    fit = BodyDrag().fit(data, data.residual_n, data.train)
    assert fit.params()["c_xy_n_per_mps2"] == pytest.approx(c_xy, rel=0.01)
    assert fit.params()["c_z_n_per_mps2"] == pytest.approx(c_z, rel=0.01)


def _jet(d):
    """The library's downwash form written out for one neighbour offset d (3,), w0 = 0.04, s = 0.1, L = 0.7."""
    dz = max(d[2], 0.0)
    w = 0.04 + 0.1 * dz
    return -np.tanh(dz / 0.05) * np.exp(-dz / 0.7) * np.exp(-0.5 * (d[0] ** 2 + d[1] ** 2) / w ** 2)


def test_downwash_one_amplitude_per_type_pair_summed_over_neighbours():
    """Three hovering drones: cf1 (type a) below cf2 (type a) and cf3 (type b). The basis has one column per
    ordered pair the flight holds, each the sum of the jets of the neighbours of that pair (hand-written)."""
    t = np.arange(0.0, 2.0, 0.01)
    spots = {"cf1": (0.0, 0.0, 0.4), "cf2": (0.02, 0.0, 0.7), "cf3": (-0.03, 0.01, 0.9)}
    types = {"cf1": "a", "cf2": "a", "cf3": "b"}
    flights = [_moving_flight(n, t, np.tile(p, (t.size, 1)), vehicle_type=types[n]) for n, p in spots.items()]
    data = build_gap_data(flights)
    pairs = type_pairs(data)
    assert pairs == (("a", "a"), ("a", "b"), ("b", "a"))
    basis = Downwash(pairs).basis(data, (0.04, 0.1, 0.7), {})
    row = int(np.flatnonzero(data.drone == 0)[0])  # cf1
    off = {n: np.subtract(spots[n], spots["cf1"]) for n in spots}
    np.testing.assert_allclose(basis[row, 2], [_jet(off["cf2"]), 0.0, _jet(off["cf3"])], rtol=1e-9)
    np.testing.assert_allclose(basis[row, :2], 0.0)
    # cf3, the highest, has nobody above it
    np.testing.assert_allclose(basis[np.flatnonzero(data.drone == 2)[0]], 0.0, atol=1e-12)


def test_where_finds_a_brief_pass_under_the_other_drone_behind_a_fast_residual():
    """cf1 passes under cf2 for 0.6 s of every 6 s (-8 g there) while a fast zero-mean +-6 g ripple (a motor
    lag's kind of residual, 7 Hz) runs the whole flight: the first region is below the other drone, -8 g."""
    t = np.arange(0.0, 60.0, 0.01)
    phase = (t % 6.0) / 6.0
    x1 = 0.5 * np.cos(2 * np.pi * phase)  # passes x = 0.5 (under cf2) once per period
    pos1 = np.stack([x1, np.zeros_like(t), np.full_like(t, 0.4)], axis=1)
    pos2 = np.tile([0.5, 0.0, 0.7], (t.size, 1))
    gram = 9.80665e-3

    def push(p, v):
        f = np.zeros_like(p)
        f[:, 2] = np.where(np.abs(p[:, 0] - 0.5) < 0.04, -8.0 * gram, 0.0) + 6.0 * gram * np.sin(2 * np.pi * 7 * t)
        return f

    data = build_gap_data([_moving_flight("cf1", t, pos1, force_fn=push, vehicle_type="a"),
                           _moving_flight("cf2", t, pos2, vehicle_type="a")])
    top = locate_regions(data, load_gap_params())[0]
    assert top.label.startswith("below the other drone (a under a)") and top.channel == "force_z"
    # the window's edges smear part of each pass; on the raw residual the ripple drags the median to -6.9 g
    assert top.magnitude_g == pytest.approx(-8.0, abs=1.0)


def test_cross_flight_unexplained_share_is_measured():
    """Fit on a hover with a constant bias; evaluate on a flight that also has a lateral force no candidate
    models (f_y = A sin(2 pi x / 0.5 m)): its systematic part is found and reported unexplained (was always 0)."""
    t = np.arange(0.0, 40.0, 0.01)
    bias = np.array([0.003, 0.0, 0.0])
    fit_on = _moving_flight("cf9", t, np.tile([0.0, 0.0, 0.5], (t.size, 1)), force_fn=lambda p, v: np.tile(bias, (len(p), 1)))

    def gust(p, v):
        f = np.tile(bias, (len(p), 1))
        f[:, 1] = 0.04 * np.sin(2 * np.pi * p[:, 0] / 0.5)
        return f

    pos = np.stack([0.6 * np.sin(0.4 * t), np.zeros_like(t), np.full_like(t, 0.5)], axis=1)
    diag = diagnose([fit_on], eval_flights=[_moving_flight("cf9", t, pos, force_fn=gust, seed=1)])
    assert diag.unexplained_fraction > 0.5


def test_nominal_thrust_passes_through_the_registry_motor_lag():
    """A Neural-Swarm stock CF2.1 whose rotors follow the PWM thrust through the authors' lag
    (thrust[k+1] = 0.84 thrust[k] + 0.16 cmd[k] at 100 Hz, data README): with that lag in the nominal model
    the residual nearly vanishes; the same flight read as IMRCLab (thrust from measured rotor speeds, which
    already lag) gets no lag. Tolerance 5 %: the registry's 0.057 s rounds the authors' -0.01/ln(0.84) = 0.0574 s
    (measured 0.3 %); a doubled or halved lag leaves 36 % or 30 %."""
    rng = np.random.default_rng(3)
    n, m = 3000, 0.032
    t = np.arange(n) * 0.01
    cmd = m * 9.81 * (1.0 + 0.1 * np.sin(2 * np.pi * 1.7 * t) + 0.05 * rng.standard_normal(n))
    true = np.empty(n)
    true[0] = cmd[0]
    for k in range(n - 1):
        true[k + 1] = 0.84 * true[k] + 0.16 * cmd[k]
    acc = np.zeros((n, 3))
    acc[:, 2] = true / m

    def residual_rms_n(source):
        data = build_gap_data([FlightData("cf50", t, np.tile([0.0, 0.0, 0.5], (n, 1)),
                                          np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), np.zeros((n, 3)), m, thrust_n=cmd,
                                          acceleration_mps2=acc, source=source, vehicle_type="cf21_stock")])
        return data.nominal_lag_s, float(np.sqrt(np.mean(data.residual_n[:, 2] ** 2)))

    (lag,), lagged = residual_rms_n("neural_swarm")
    (none,), unlagged = residual_rms_n("imrclab")
    assert lag == pytest.approx(0.057) and none == 0.0
    assert unlagged == pytest.approx(float(np.sqrt(np.mean((true - cmd) ** 2))), rel=0.05)
    assert lagged < 0.05 * unlagged


def _battery_flight(vbat_v, k0, k_per_v, seed=0):
    """Hover with a thrust factor that depends on the battery voltage: m a = T (1 + k0 + k_v (V - 3.65 V)),
    plus 1 mN of white force noise (the residual's noise floor of a real log, ~0.1 g)."""
    rng = np.random.default_rng(seed)
    n = vbat_v.size
    t = np.arange(n) * 0.01
    m = 0.03
    thrust = m * 9.81 * (1 + 0.05 * np.sin(2 * np.pi * 1.3 * t))
    acc = np.zeros((n, 3))
    acc[:, 2] = (thrust * (1 + k0 + k_per_v * (vbat_v - 3.65)) + rng.normal(0, 1e-3, n)) / m
    return FlightData("cf9", t, np.tile([0.0, 0.0, 0.5], (n, 1)), np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), np.zeros((n, 3)),
                      m, thrust_n=thrust, acceleration_mps2=acc, vbat_v=vbat_v, source="sim")


def test_transfer_leaves_out_the_terms_a_flight_determines_only_together():
    """Within one flight the battery voltage falls with the flight time: the thrust factor's voltage and time
    terms then trade off (each undetermined, together determined) and another flight, whose voltage follows
    another path, is not predicted by their split: both are left out and the constant factor is refit alone
    (truth: the least-squares factor of the residual along body z, by hand). Where the voltage varies on its
    own (a load ripple), its term is determined and carries over unchanged; a small bias component on its own
    axis is undetermined only by its size, not traded off, and carries over too."""
    from lingp_mpc_ros.gap.effects import ThrustScale
    from lingp_mpc_ros.gap.transfer import traded_off_gains, transferable

    params = load_gap_params()
    t = np.arange(6000) * 0.01
    rng = np.random.default_rng(1)
    draining = build_gap_data([_battery_flight(3.75 - 0.2 * t / 60 + rng.normal(0, 1e-3, t.size), -0.01, 0.1)])
    fit = ThrustScale().fit(draining, draining.residual_n, draining.train)
    assert fit.gain_z() >= params.min_effect_z, "test premise: the effect is selected as a whole"
    assert traded_off_gains(fit, draining, params.min_effect_z, params.transfer_max_inflation).tolist() == \
        [False, True, True]
    (carried,) = transferable([fit], draining, params)
    rows = draining.train
    k0 = np.sum(draining.thrust_n[rows] * draining.residual_n[rows, 2]) / np.sum(draining.thrust_n[rows] ** 2)
    assert carried.params()["k_per_v"] == carried.params()["k_per_s"] == 0.0
    assert carried.params()["k0"] == pytest.approx(k0, rel=1e-9)
    ripple = build_gap_data([_battery_flight(3.65 + 0.05 * np.sin(2 * np.pi * 0.37 * t), -0.01, 0.1)])
    fit = ThrustScale().fit(ripple, ripple.residual_n, ripple.train)
    assert fit.params()["k_per_v"] == pytest.approx(0.1, rel=0.1)
    assert transferable([fit], ripple, params)[0] is fit
    flight = _hover_flight(bias_n=(1e-5, 0.0, 0.003))
    noisy = flight.acceleration_mps2 + np.random.default_rng(2).normal(0, 1e-3, (len(flight), 3)) / flight.mass_kg
    hover = build_gap_data([dataclasses.replace(flight, acceleration_mps2=noisy)])
    bias = ConstantBias().fit(hover, hover.residual_n, hover.train)
    assert abs(bias.gains[0]) / bias.gain_std[0] < params.min_effect_z, "test premise: b_x is undetermined"
    assert not traded_off_gains(bias, hover, params.min_effect_z, params.transfer_max_inflation).any()
    assert transferable([bias], hover, params)[0] is bias
