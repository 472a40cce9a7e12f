"""The vehicle registry against the data's own documents, and the cf2x numbers against their pre-registry values.

Truths: the authors' motor-model files (defaultcf.txt, parrot_frame.txt) and the data README,
parsed here by the test (not by the product); the literal parameter values the simulator and
the controller used before the registry existed (params/sim.yaml ``models`` and params/mpc.yaml
``model`` of main at 3f2d2be), written out below.
"""

from __future__ import annotations

import math
import re

import pytest

from lingp_mpc_ros.errors import DataError, ParameterError
from lingp_mpc_ros.model.quad_params import QuadrotorParams, load_quadrotor_params, quadrotor_params_for
from lingp_mpc_ros.vehicles import UnknownVehicleError, load_vehicles, registry_from_mapping
from sim_bridge.config import DroneParams, load_sim_config

ORDER = ("00", "10", "01", "20", "11")  # thrust_poly_g = (c00, c10, c01, c20, c11)


def _polynomial(path) -> tuple[float, ...]:
    text = path.read_text()
    found = dict(re.findall(r"^C_(\d\d) = (\S+)$", text, flags=re.MULTILINE))
    return tuple(float(found[k]) for k in ORDER)


def test_neural_swarm_types_match_the_authors_files(real_data_dir):
    ns = real_data_dir / "neural-swarm"
    registry = load_vehicles()
    parrot_text = (ns / "parrot_frame.txt").read_text()
    parrot_mass_kg = float(re.search(r"^mass: (\d+)g$", parrot_text, flags=re.MULTILINE).group(1)) * 1e-3
    parrot_ids = re.search(r"^(cf\d+(?:, cf\d+)*)$", parrot_text, flags=re.MULTILINE).group(1).split(", ")
    readme = (real_data_dir / "README.md").read_text()
    small = re.search(r"Small = stock CF2\.1 \(([^)]*)\), (\d+) g, `defaultcf\.txt`", readme)
    small_ids, small_mass_kg = small.group(1).split(", "), float(small.group(2)) * 1e-3
    assert parrot_ids == ["cf100", "cf101", "cf102"] and small_ids == ["cf50", "cf51", "cf52"]  # premise
    for drone in parrot_ids:
        vehicle = registry.type_of(drone)
        assert vehicle.mass_kg == pytest.approx(parrot_mass_kg, abs=1e-12)
        assert vehicle.thrust_poly_g == _polynomial(ns / "parrot_frame.txt")
    for drone in small_ids:
        vehicle = registry.type_of(drone)
        assert vehicle.mass_kg == pytest.approx(small_mass_kg, abs=1e-12)
        assert vehicle.thrust_poly_g == _polynomial(ns / "defaultcf.txt")
    assert registry.type_name_of("cf101") == "cf21_parrot" and registry.type_name_of("cf50") == "cf21_stock"
    assert registry.type_of("cf50").kf_n_per_radps2 == 2.0e-8


def test_unknown_id_or_type_names_it_and_the_file():
    registry = load_vehicles()
    with pytest.raises(UnknownVehicleError, match=r"'cf7'.*params/vehicles\.yaml") as info:
        registry.type_of("cf7")
    assert isinstance(info.value, DataError)
    with pytest.raises(UnknownVehicleError, match=r"'cf9x'.*vehicles\.yaml"):
        registry.vehicle("cf9x")


FULL = {"mass_kg": 0.03, "arm_m": 0.04, "inertia_kgm2": [1e-5, 1e-5, 2e-5], "prop_radius_m": 0.02,
        "km_nm_per_radps2": 1e-10, "kf_n_per_radps2": 2e-8, "thrust_to_weight": 2.0, "motor_tau_s": 0.0,
        "rotor_speed_min_radps": 0.0, "body_half_extents_m": [0.04, 0.04, 0.01]}
NO_MASS = {k: v for k, v in FULL.items() if k != "mass_kg"}


@pytest.mark.parametrize("mapping, match", [
    ({"types": {"a": {"like": "b"}, "b": {"like": "a"}}}, "cycle a -> b -> a"),
    ({"types": {"a": {"like": "nope"}}}, "like = 'nope'"),
    ({"types": {"a": {"like": "cf"}, "cf": NO_MASS}}, "types/a: cannot build VehicleType.*mass_kg"),
    ({"types": {"cf": {**FULL, "mass_kg": -1.0}}}, "mass_kg = -1.0"),
    ({"types": {"cf": {**FULL, "thrust_poly_g": [1.0, 2.0]}}}, "thrust_poly_g.*expected 5 coefficients"),
    ({"types": {}}, "'types' is empty"),
    ({"types": {"cf": FULL}, "drones": [{"type": "cf2x", "ids": ["cf1"]}]}, r"drones\[0\]: type 'cf2x' is not in 'types'"),
    ({"types": {"cf": FULL}, "drones": [{"type": "cf", "ids": ["cf1"]}, {"type": "cf", "ids": ["cf1"]}]},
     r"drones\[1\]: id 'cf1' is already of type 'cf'"),
    ({"types": {"cf": FULL}, "drones": {"cf1": "cf"}}, r"drones\[0\] = 'cf1': expected a mapping with 'type' and 'ids'"),
    ({"types": {"cf": FULL}, "default_type": {"nanobench": "cf9"}}, r"default_type/nanobench: type 'cf9'"),
    ({"types": {"cf": FULL}, "colour": "red"}, r"unknown key\(s\) \['colour'\]"),
])
def test_bad_registry_names_the_field(mapping, match):
    with pytest.raises(ParameterError, match=match):
        registry_from_mapping(mapping, "test")


def test_like_takes_every_key_the_type_does_not_set():
    registry = registry_from_mapping({"types": {"cf": FULL, "b": {"like": "cf", "mass_kg": 0.05}}}, "test")
    assert registry.vehicle("b").mass_kg == 0.05
    assert {k: v for k, v in registry.vehicle("b").physical().items() if k != "mass_kg"} == \
        {k: v for k, v in registry.vehicle("cf").physical().items() if k != "mass_kg"}


# Pre-registry literals (params/sim.yaml models cf2x / cf21_real / cf_heavy, params/mpc.yaml model).
SIM_BEFORE = {
    "cf2x": dict(mass_kg=0.027, arm_m=0.0397, kf_n_per_radps2=2.882e-8, km_nm_per_radps2=7.241e-10,
                 inertia_kgm2=(1.4e-5, 1.4e-5, 2.17e-5), prop_radius_m=0.0231, thrust_to_weight=2.25,
                 motor_tau_s=0.03, rotor_speed_min_radps=0.0, body_half_extents_m=(0.046, 0.046, 0.015)),
    "cf21_stock": dict(mass_kg=0.032, arm_m=0.0397, kf_n_per_radps2=2.0e-8, km_nm_per_radps2=5.0e-10,
                       inertia_kgm2=(1.66e-5, 1.66e-5, 2.93e-5), prop_radius_m=0.0231, thrust_to_weight=1.9,
                       motor_tau_s=0.057, rotor_speed_min_radps=0.0, body_half_extents_m=(0.046, 0.046, 0.015)),
    "cf21_parrot": dict(mass_kg=0.067, arm_m=0.046, kf_n_per_radps2=4.5e-8, km_nm_per_radps2=1.1e-9,
                        inertia_kgm2=(3.5e-5, 3.5e-5, 6.2e-5), prop_radius_m=0.0325, thrust_to_weight=2.0,
                        motor_tau_s=0.04, rotor_speed_min_radps=0.0, body_half_extents_m=(0.055, 0.055, 0.02)),
}


def test_simulator_builds_the_same_vehicles_as_before():
    cfg = load_sim_config(overrides={"drones": {"cf1": {"model": "cf2x"}, "cf2": {"model": "cf21_stock"},
                                                "cf3": {"model": "cf21_parrot"}, "cf4": {"model": "cf2x", "mass_kg": 0.03}}})
    by_name = {d.name: d for d in cfg.drones}
    for drone, model in (("cf1", "cf2x"), ("cf2", "cf21_stock"), ("cf3", "cf21_parrot")):
        assert by_name[drone].params == DroneParams(**SIM_BEFORE[model])
        assert by_name[drone].vehicle_type == model
    assert by_name["cf4"].params == DroneParams(**{**SIM_BEFORE["cf2x"], "mass_kg": 0.03})  # a single key overridden
    assert load_sim_config().drones[0].params == DroneParams(**SIM_BEFORE["cf2x"])  # params/sim.yaml's swarm


def test_controller_belief_is_the_cf2x_of_before():
    belief = load_quadrotor_params()
    before = dict(mass_kg=0.027, inertia_kgm2=(1.4e-5, 1.4e-5, 2.17e-5), kf_n_per_radps2=2.882e-8,
                  km_nm_per_radps2=7.241e-10, arm_m=0.0397, rotor_speed_min_radps=0.0, gravity_mps2=9.81)
    for key, value in before.items():
        assert getattr(belief, key) == value, key
    # Before: 2274.0, the same thrust-to-weight 2.25 rounded to whole rad/s; now the unrounded
    # value, equal to the simulator's own maximum (0.014 % lower, 0.03 % less maximum thrust).
    assert belief.rotor_speed_max_radps == pytest.approx(2274.0, abs=0.5)
    assert belief.rotor_speed_max_radps == DroneParams(**SIM_BEFORE["cf2x"]).rotor_speed_max_radps
    assert belief == QuadrotorParams()


def test_each_type_gets_its_own_belief():
    parrot = quadrotor_params_for("cf21_parrot")
    assert parrot.mass_kg == 0.067 and parrot.kf_n_per_radps2 == 4.5e-8 and parrot.arm_m == 0.046
    # four rotors at the maximum speed give thrust_to_weight times the weight (hand formula)
    assert 4 * parrot.kf_n_per_radps2 * parrot.rotor_speed_max_radps ** 2 == pytest.approx(2.0 * 0.067 * 9.81, rel=1e-12)
    heavier = quadrotor_params_for("cf21_stock", {"mass_kg": 0.035})
    assert heavier.mass_kg == 0.035
    assert heavier.rotor_speed_max_radps == quadrotor_params_for("cf21_stock").rotor_speed_max_radps
    assert math.isclose(heavier.rotor_speed_max_radps, math.sqrt(1.9 * 0.032 * 9.81 / (4 * 2.0e-8)), rel_tol=1e-12)


def test_downwash_reference_mass_is_its_vehicles_and_an_unknown_one_is_named():
    from sim_bridge.errors import SimConfigError

    assert load_sim_config().effects.downwash.realistic.reference_mass_kg == load_vehicles().vehicle("cf21_stock").mass_kg
    heavy = load_sim_config(overrides={"effects": {"downwash": {"realistic": {"reference_vehicle": "cf21_parrot"}}}})
    assert heavy.effects.downwash.realistic.reference_mass_kg == 0.067
    with pytest.raises(SimConfigError, match=r"reference_vehicle' = 'cf9'"):
        load_sim_config(overrides={"effects": {"downwash": {"realistic": {"reference_vehicle": "cf9"}}}})
    with pytest.raises(SimConfigError, match=r"drones.cf1: parameter 'model' = 'cf9'.*vehicles\.yaml"):
        load_sim_config(overrides={"drones": {"cf1": {"model": "cf9"}}})


def test_with_drones_adds_ids_and_rejects_an_unknown_type():
    registry = load_vehicles().with_drones({"cf2": "cf21_parrot"})
    assert registry.type_name_of("cf2") == "cf21_parrot" and registry.type_name_of("cf50") == "cf21_stock"
    assert "cf2" not in load_vehicles().drones
    with pytest.raises(UnknownVehicleError, match=r"'cf9x'.*vehicles\.yaml"):
        load_vehicles().with_drones({"cf2": "cf9x"})
