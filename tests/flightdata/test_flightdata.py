"""Flight-data structure, thrust models, force and interaction samples, residual bins."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata import (
    FlightData,
    FlightDataParams,
    PwmBatteryPolynomial,
    binned_residual_medians,
    first_order_lag,
    force_samples,
    interaction_samples,
    load_flight,
    load_flightdata_params,
)

G = 9.81


def _synthetic_flight(name, t_s, pos_fn, vel_fn, acc_fn, f_a_fn, mass_kg=0.03, rng=None, logged=False):
    """A tilted drone whose thrust is chosen so that the residual is exactly f_a_fn(t)."""
    rng = rng or np.random.default_rng(0)
    rot = Rotation.from_euler("xyz", np.stack([0.1 * np.sin(t_s), 0.05 * np.cos(2 * t_s), 0.3 * t_s], 1))
    quat = rot.as_quat()  # scalar last, (x, y, z, w)
    body_z = rot.as_matrix()[:, :, 2]
    acc = acc_fn(t_s)
    f_a = f_a_fn(t_s)
    # m a = m g + R f_u + f_a, with f_u along body z: choose the thrust magnitude along body_z
    # that balances the z row; the x, y rows then define what f_a must be in x, y.
    need = mass_kg * (acc + np.array([0, 0, G])) - f_a
    thrust = need[:, 2] / body_z[:, 2]
    f_a_true = mass_kg * (acc + np.array([0, 0, G])) - body_z * thrust[:, None]
    fd = FlightData(name=name, t_s=t_s, position_m=pos_fn(t_s), quaternion_xyzw=quat, velocity_mps=vel_fn(t_s),
                    mass_kg=mass_kg, thrust_n=thrust,
                    acceleration_mps2=(acc + np.array([0, 0, G])) if logged else None, source="synthetic",
                    vehicle_type="cf2x")
    return fd, f_a_true


def _circle(radius=0.5, omega=1.5, z0=1.0):
    pos = lambda t: np.stack([radius * np.cos(omega * t), radius * np.sin(omega * t), z0 + 0.1 * np.sin(t)], 1)
    vel = lambda t: np.stack([-radius * omega * np.sin(omega * t), radius * omega * np.cos(omega * t), 0.1 * np.cos(t)], 1)
    acc = lambda t: np.stack([-radius * omega**2 * np.cos(omega * t), -radius * omega**2 * np.sin(omega * t),
                              -0.1 * np.sin(t)], 1)
    return pos, vel, acc


def test_polynomial_hand_value():
    poly = PwmBatteryPolynomial()
    u, v = 42000 / 65536, 3.8 / 4.2
    grams = 11.093358483549203 - 39.08104165843915 * u - 9.525647087583181 * v + 20.573302305476638 * u * u \
        + 38.42885066644033 * u * v
    got = poly.rotor_thrust_n(np.full((1, 4), 42000.0), np.array([3.8]))
    np.testing.assert_allclose(got, grams * 9.80665e-3, rtol=1e-12)
    # hover of a 32 g Neural-Swarm drone: four motors near 8 g each (a sanity fact, 10 % band)
    assert 4 * grams == pytest.approx(32.0, rel=0.1)
    assert np.all(poly.rotor_thrust_n(np.zeros((1, 4)), np.array([3.8])) == 0.0)


def test_lag_matches_authors_recursion():
    rng = np.random.default_rng(2)
    cmd = rng.uniform(0, 0.1, 200)
    t = np.arange(200) * 0.01
    ref = np.empty_like(cmd)
    ref[0] = cmd[0]
    for k in range(1, 200):
        ref[k] = 0.84 * ref[k - 1] + 0.16 * cmd[k - 1]
    np.testing.assert_allclose(first_order_lag(cmd, t, -0.01 / np.log(0.84)), ref, rtol=1e-10)


@pytest.mark.parametrize("logged", [False, True])
def test_force_samples_recover_known_force(logged):
    t = np.arange(0, 8, 0.01)
    pos, vel, acc = _circle()
    f_fn = lambda t: np.stack([0.002 * np.sin(t), 0 * t, -0.08 * np.exp(-((t - 4) ** 2) / 0.5)], 1)
    fd, f_true = _synthetic_flight("cf1", t, pos, vel, acc, f_fn, logged=logged)
    fs = force_samples(fd, FlightDataParams())
    assert fs.method == ("logged" if logged else "savgol")
    truth = f_true[np.isin(t, fs.t_s)]
    # Savitzky-Golay (9 samples, order 2) on an analytic velocity: bias ~ m * v''' h^2, well below 0.1 mN
    tol = 1e-12 if logged else 1e-4
    np.testing.assert_allclose(fs.f_a_n, truth, atol=tol)


def test_savgol_does_not_cross_gaps():
    t = np.concatenate([np.arange(0, 1, 0.01), np.arange(2, 3, 0.01)])
    pos, vel, acc = _circle()
    fd, f_true = _synthetic_flight("cf1", t, pos, vel, acc, lambda t: np.zeros((t.size, 3)))
    fs = force_samples(fd, FlightDataParams(max_gap_s=0.05))
    np.testing.assert_allclose(fs.f_a_n, f_true, atol=1e-4)  # a derivative across the 1 s jump would be off by ~N


def test_from_rotor_speeds():
    t = np.arange(0, 1, 0.01)
    w2 = np.full((t.size, 4), 2500.0**2)
    fd = FlightData.from_rotor_speeds("cf3", t, np.zeros((t.size, 3)), np.tile([0, 0, 0, 1.0], (t.size, 1)),
                                      np.zeros((t.size, 3)), w2, 2.0e-8, 0.027)
    np.testing.assert_allclose(fd.thrust_n, 4 * 2.0e-8 * 2500.0**2)
    assert fd.rotor_thrust_n.shape == (t.size, 4) and fd.source == "mcap"


def _pair(offset_z):
    t = np.arange(0, 4, 0.01)
    pos, vel, acc = _circle()
    a, _ = _synthetic_flight("lower", t, pos, vel, acc, lambda t: np.zeros((t.size, 3)))
    b, _ = _synthetic_flight("upper", t, lambda t: pos(t) + [0.02, 0, offset_z], vel, acc,
                             lambda t: np.zeros((t.size, 3)))
    return a, b


def test_interaction_roles_from_data_not_order():
    a, b = _pair(0.3)
    s1 = interaction_samples([a, b])
    s2 = interaction_samples([b, a])
    for s in (s1, s2):
        lower = s.self_name == "lower"
        np.testing.assert_allclose(s.pair_d_m[lower], np.tile([0.02, 0, 0.3], (lower.sum(), 1)), atol=1e-9)
        np.testing.assert_allclose(s.pair_d_m[~lower], np.tile([-0.02, 0, -0.3], ((~lower).sum(), 1)), atol=1e-9)
    key = lambda s: sorted(zip(s.self_name, np.round(s.t_s, 6)))
    assert key(s1) == key(s2)


def test_three_drones_neighbours_permutation_invariant_set():
    a, b = _pair(0.3)
    _, c = _pair(0.5)
    c = FlightData(**{**c.__dict__, "name": "third"})
    s1 = interaction_samples([a, b, c], selves=["lower"])
    s2 = interaction_samples([a, c, b], selves=["lower"])
    assert s1.d_m.shape[1] == 2
    np.testing.assert_allclose(np.sort(s1.d_m[:, :, 2], axis=1), np.sort(s2.d_m[:, :, 2], axis=1))


def test_binned_medians_closed_form():
    d = np.array([[0.01, 0, 0.2], [0, 0.02, 0.3], [0.07, 0, 0.2], [0.3, 0, 0.2], [0, 0, -0.2], [0, 0, 0.7]])
    fz = np.array([-8.0, -10.0, -4.0, -0.5, -0.4, -0.6]) * 9.80665e-3
    med = binned_residual_medians(d, fz)
    assert med["below_5cm"].count == 2 and med["below_5cm"].median_g == pytest.approx(-9.0)
    assert med["lateral_5_10cm"].median_g == pytest.approx(-4.0)
    assert med["elsewhere"].count == 3 and med["elsewhere"].median_g == pytest.approx(-0.5)


@pytest.mark.parametrize("field,value,match", [
    ("position_m", "nan", "non-finite"),
    ("velocity_mps", "shape", "expected shape"),
    ("t_s", "backwards", "strictly increasing"),
])
def test_structure_errors(field, value, match):
    n = 10
    kw = dict(name="x", t_s=np.arange(n) * 0.01, position_m=np.zeros((n, 3)), quaternion_xyzw=np.tile([0, 0, 0, 1.0], (n, 1)),
              velocity_mps=np.zeros((n, 3)), mass_kg=0.03)
    if value == "nan":
        kw[field] = kw[field].copy()
        kw[field][3, 1] = np.nan
    elif value == "shape":
        kw[field] = np.zeros((n, 2))
    else:
        kw[field] = kw[field][::-1].copy()
    with pytest.raises(DataError, match=match):
        FlightData(**kw)


def test_load_errors(tmp_path):
    bad = tmp_path / "x.csv"
    bad.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(DataError, match="unknown CSV flight-log schema"):
        load_flight(bad)
    with pytest.raises(DataError, match="no flight-log reader"):
        load_flight(tmp_path / "x.bag")
    with pytest.raises(DataError, match="interaction_samples: expected at least 2"):
        interaction_samples([_pair(0.3)[0]])


def test_real_neural_swarm_medians_match_readme(real_data_dir):
    # The loaders' constants as the CLI reads them (params/gp.yaml): mass, thrust polynomial, lag.
    params = load_flightdata_params()
    ns = real_data_dir / "neural-swarm"
    flights = [load_flight(ns / f"dc19_random_walk_small_small_{n}_04.csv", params)[0] for n in ("cf50", "cf51")]
    assert [f.name for f in flights] == ["cf50", "cf51"]
    s = interaction_samples(flights, params)
    med = binned_residual_medians(s.d_m, s.f_a_n[:, 2])
    # README: about -7.6 to -10 g directly below, about -4 g at 5-10 cm, about -0.5 g elsewhere
    assert -10.0 <= med["below_5cm"].median_g <= -7.5
    assert med["lateral_5_10cm"].median_g == pytest.approx(-4.0, abs=1.0)
    assert med["elsewhere"].median_g == pytest.approx(-0.5, abs=0.5)
    assert med["below_5cm"].count > 300


def test_real_imrclab_and_nanobench_thrust_models(real_data_dir):
    # kf * omega^2 from the measured RPM should leave a near-zero mean residual in free flight
    params = load_flightdata_params()
    fd = load_flight(real_data_dir / "imrclab" / "flights" / "brushed_jana00_figure8_h0.7.csv", params)[0]
    assert fd.source == "imrclab" and fd.rpm is not None
    fs = force_samples(fd, params)
    assert fs.method == "savgol"
    assert abs(np.median(fs.f_a_n[:, 2])) / 9.80665e-3 < 1.0  # grams
    nb = load_flight(real_data_dir / "nanobench" / "B3_figure8_slow_rep1.csv", params)[0]
    fs = force_samples(nb, params)
    air = fs.position_m[:, 2] > 0.2
    assert abs(np.median(fs.f_a_n[air, 2])) / 9.80665e-3 < 1.0
