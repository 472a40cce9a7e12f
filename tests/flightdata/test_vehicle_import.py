"""Importers type each logged drone from the registry: a Parrot-frame log gets its 67 g and its motor model.

Independent truth for the thrust model: on the airborne rows of a real log the drone hovers on
average, so the median total thrust is close to m g; the right polynomial (the authors'
parrot_frame.txt, parsed here) gets it within a few %, the stock one is far off.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from lingp_mpc_ros.flightdata import PwmBatteryPolynomial, load_flight
from lingp_mpc_ros.vehicles import UnknownVehicleError

ORDER = ("00", "10", "01", "20", "11")


def _polynomial(path) -> PwmBatteryPolynomial:
    found = dict(re.findall(r"^C_(\d\d) = (\S+)$", path.read_text(), flags=re.MULTILINE))
    return PwmBatteryPolynomial(*(float(found[k]) for k in ORDER), vbat_ref_v=4.2)


def _airborne_thrust_n(path, polynomial):
    cols = np.genfromtxt(path, delimiter=",", names=True)
    pwm = np.stack([cols[f"pwm{i}"] for i in range(1, 5)], axis=1)
    air = cols["z_m"] > cols["z_m"].min() + 0.1  # at rest z is ~0.05 m (README)
    return float(np.median(polynomial.rotor_thrust_n(pwm, cols["vbat_V"]).sum(axis=1)[air]))


def test_parrot_log_gets_67_g_and_the_parrot_polynomial(real_data_dir):
    ns = real_data_dir / "neural-swarm"
    path = ns / "dc20_random_walk_ssl_04_cf101.csv"
    flight = load_flight(path)[0]
    assert flight.name == "cf101" and flight.vehicle_type == "cf21_parrot" and flight.mass_kg == 0.067
    parrot, stock = _polynomial(ns / "parrot_frame.txt"), _polynomial(ns / "defaultcf.txt")
    cols = np.genfromtxt(path, delimiter=",", names=True)
    keep = np.concatenate([[True], np.diff(cols["t_s"]) > 0])  # the importer drops repeated timestamps
    pwm = np.stack([cols[f"pwm{i}"] for i in range(1, 5)], axis=1)[keep]
    np.testing.assert_allclose(flight.thrust_n, parrot.rotor_thrust_n(pwm, cols["vbat_V"][keep]).sum(axis=1), rtol=1e-12)
    weight_n = 0.067 * 9.81
    # measured: 0.955 m g (the small drones above it push it down at times); 6 % covers that
    air = flight.position_m[:, 2] > flight.position_m[:, 2].min() + 0.1
    assert np.median(flight.thrust_n[air]) == pytest.approx(weight_n, rel=0.06)
    assert abs(_airborne_thrust_n(path, stock) / weight_n - 1.0) > 0.3  # premise: the stock model cannot pass


def test_small_log_keeps_the_stock_model(real_data_dir):
    path = real_data_dir / "neural-swarm" / "dc20_random_walk_ssl_04_cf50.csv"
    flight = load_flight(path)[0]
    assert flight.vehicle_type == "cf21_stock" and flight.mass_kg == 0.032
    air = flight.position_m[:, 2] > flight.position_m[:, 2].min() + 0.1
    assert np.median(flight.thrust_n[air]) == pytest.approx(0.032 * 9.81, rel=0.06)  # measured 1.012 m g


def test_logs_without_drone_id_get_their_sources_default_type(real_data_dir):
    nb = load_flight(real_data_dir / "nanobench" / "B3_figure8_slow_rep1.csv")[0]
    imrc = load_flight(real_data_dir / "imrclab" / "flights" / "brushed_jana00_figure8_h0.7.csv")[0]
    # README: NanoBench 27 g take-off weight, IMRCLab 34.7 g, kf ~ 2.0e-8 N/(rad/s)^2 measured
    assert (nb.vehicle_type, nb.mass_kg) == ("cf21_nanobench", 0.027)
    assert (imrc.vehicle_type, imrc.mass_kg) == ("cf21_rpm", 0.0347)
    omega = imrc.rpm * 2 * np.pi / 60
    np.testing.assert_allclose(imrc.rotor_thrust_n, 2.0e-8 * omega ** 2, rtol=1e-12)


def test_unknown_drone_id_in_the_file_name(real_data_dir, tmp_path):
    copy = tmp_path / "dc19_random_walk_small_small_cf7_04.csv"
    copy.write_bytes((real_data_dir / "neural-swarm" / "dc19_random_walk_small_small_cf51_04.csv").read_bytes())
    with pytest.raises(UnknownVehicleError, match=r"drone id 'cf7' is not in the vehicle registry .*vehicles\.yaml"):
        load_flight(copy)
