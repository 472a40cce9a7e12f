"""The mocap state filter against trajectories whose velocity and body rates are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.roles.mocap_state import MocapFilterParams, MocapStateFilter
from lingp_mpc_ros.rotation import quaternion_multiply, quaternion_to_rpy

DT_S = 0.01  # params/timing.yaml mocap_rate_hz: 100


def _rotvec_quaternion(v: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(v)
    axis = v / angle if angle > 0 else np.zeros(3)
    return np.concatenate([np.sin(angle / 2) * axis, [np.cos(angle / 2)]])


def test_constant_velocity_and_body_rate_are_recovered_exactly():
    # An alpha-beta filter tracks a ramp with no steady-state error; a rotation about a fixed
    # body axis has a constant body rate, which the quaternion difference gives exactly.
    v_true = np.array([0.4, -0.2, 0.1])
    w_body = np.array([0.3, -0.5, 1.2])
    q0 = _rotvec_quaternion(np.array([0.1, 0.05, 0.4]))
    f = MocapStateFilter()
    for k in range(300):
        t = k * DT_S
        f.update(t, np.array([1.0, 2.0, 0.5]) + v_true * t, quaternion_multiply(q0, _rotvec_quaternion(w_body * t)))
    x = f.state()
    t_end = 299 * DT_S
    np.testing.assert_allclose(x[0:3], np.array([1.0, 2.0, 0.5]) + v_true * t_end, atol=1e-9)
    np.testing.assert_allclose(x[6:9], v_true, atol=1e-9)
    np.testing.assert_allclose(x[9:12], w_body, atol=1e-6)  # the low pass converges geometrically
    np.testing.assert_allclose(x[3:6], quaternion_to_rpy(quaternion_multiply(q0, _rotvec_quaternion(w_body * t_end))))


def test_noisy_curved_flight_velocity_error_is_small_and_below_plain_finite_differences():
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 6.0, DT_S)
    p = np.column_stack([0.3 * np.sin(2 * t), 0.2 * np.cos(1.5 * t), 1.0 + 0.1 * np.sin(3 * t)])
    v = np.column_stack([0.6 * np.cos(2 * t), -0.3 * np.sin(1.5 * t), 0.3 * np.cos(3 * t)])
    z = p + 0.0005 * rng.standard_normal(p.shape)  # params/sim.yaml mocap position_std_m
    f = MocapStateFilter()
    est = []
    for tk, zk in zip(t, z):
        f.update(tk, zk, np.array([0.0, 0.0, 0.0, 1.0]))
        est.append(f.state()[6:9])
    est = np.array(est)[100:]  # after 1 s: the start from v = 0 has died out
    rms = np.sqrt(np.mean(np.sum((est - v[100:]) ** 2, axis=1)))
    fd = np.diff(z, axis=0) / DT_S
    rms_fd = np.sqrt(np.mean(np.sum((fd[99:] - 0.5 * (v[99:-1] + v[100:])) ** 2, axis=1)))
    # Plain finite differences amplify 0.5 mm noise to ~0.1 m/s; the filter trades that for a
    # small lag on accelerations of up to 1.2 m/s^2: a few cm/s (measured 0.03 m/s).
    assert rms < 0.05
    assert rms < 0.5 * rms_fd


def test_out_of_order_and_non_finite_samples_are_ignored_and_a_gap_restarts():
    f = MocapStateFilter(MocapFilterParams(max_gap_s=0.1))
    assert f.update(0.0, np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    assert f.update(0.01, np.array([0.01, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))
    before = f.state()
    assert not f.update(0.005, np.ones(3), np.array([0.0, 0.0, 0.0, 1.0]))
    assert not f.update(0.02, np.array([np.nan, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))
    np.testing.assert_array_equal(f.state(), before)
    assert f.update(0.5, np.array([3.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))
    np.testing.assert_array_equal(f.state()[6:12], np.zeros(6))
    assert np.all(np.isnan(MocapStateFilter().state()))


@pytest.mark.parametrize("field,value", [("alpha", 0.0), ("alpha", 1.5), ("beta", 2.0), ("max_gap_s", 0.0)])
def test_bad_gains_name_the_field(field, value):
    with pytest.raises(ParameterError, match=field):
        MocapFilterParams(**{field: value})
