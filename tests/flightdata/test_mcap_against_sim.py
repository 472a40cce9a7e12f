"""The MCAP flight loader against the simulator's TRUE interaction force.

A short in-process flight (the collection sweep at one height: the upper drone passes over the
hovering lower one at d_z = 0.3 m) is logged to MCAP; the loader turns the bag into thrust
(commands through the believed motor lag and kf of params/) and force samples
f_a = m dv/dt - m g - R f_u, which must equal the downwash the simulator applied
(``FlightResult.interaction_force_n``, the mean over each control period). The other effects of
params/sim.yaml are negligible here: ground effect at 1 m height ~0.01 g, rotor drag on a hovering
drone ~0.01 g.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.experiments.plans import collect_plan
from lingp_mpc_ros.experiments.runner import run_flight
from lingp_mpc_ros.flightdata import force_samples, load_flight
from lingp_mpc_ros.planning import load_planner_params
from lingp_mpc_ros.vehicles import load_vehicles
from tests.conftest import vehicles_yaml


@pytest.fixture(scope="module")
def pass_over(tmp_path_factory):
    fly = load_fly_params()
    sweep = dataclasses.replace(fly.collect, heights_m=(0.3,), lateral_offsets_m=(0.0,), sweep_time_s=3.0,
                                hold_before_s=0.5, hold_after_s=0.5)
    planner = load_planner_params()
    plan = collect_plan(sweep, planner.swap.center_m, planner.control_period_s, fly.lower_drone, fly.upper_drone)
    bag = tmp_path_factory.mktemp("pass_over") / "pass_over.mcap"
    return fly, run_flight(plan, "linmpc", "realistic", 0, bag_path=bag, fly=fly), bag, planner.control_period_s


def test_mcap_force_samples_equal_the_simulators_true_force(pass_over):
    fly, result, bag, dt = pass_over
    flights = {f.name: f for f in load_flight(bag)}
    assert set(flights) == set(result.log.names) and all(f.source == "mcap" for f in flights.values())
    i = result.log.names.index(fly.lower_drone)
    samples = force_samples(flights[fly.lower_drone])
    # The truth at control instant t_k: the mean of the periods ending and starting there.
    true = result.interaction_force_n[:, i]
    at_instant = np.vstack([true[:1], 0.5 * (true[1:] + true[:-1])])
    k = np.rint(samples.t_s / dt).astype(int)
    assert np.allclose(k * dt, samples.t_s, atol=1e-9) and k.max() < len(at_instant)
    err = samples.f_a_n - at_instant[k]
    peak = np.max(np.abs(true[:, 2]))
    assert peak > 0.07, "test premise: the pass gives about -9 g"
    # Horizontal: no horizontal interaction and an exact rotation: rounding only.
    assert np.max(np.abs(err[:, 0:2])) < 1e-9
    # Vertical: the Savitzky-Golay derivative (90 ms window) smooths the 50 ms-wide pass. Measured
    # RMS 0.7 % and max 4.4 % of the peak, impulse 2.4 % low; bounds 2 %, 10 %, 5 %.
    assert np.sqrt(np.mean(err[:, 2] ** 2)) < 0.02 * peak
    assert np.max(np.abs(err[:, 2])) < 0.1 * peak
    impulse_true = np.sum(true[:, 2]) * dt
    impulse = np.sum(samples.f_a_n[:, 2]) * dt
    assert impulse == pytest.approx(impulse_true, rel=0.05)


def test_a_drone_the_registry_lists_gets_its_types_belief(pass_over):
    # A mixed-type scenario names each drone's type; the bag's thrust is kf w^2 of that type (kf of
    # vehicles.yaml as the file states it) and its mass the type's; unlisted drones keep mpc.yaml's cf2x.
    fly, _, bag, _ = pass_over
    plain = {f.name: f for f in load_flight(bag)}
    typed = {f.name: f for f in load_flight(bag, registry=load_vehicles().with_drones({fly.upper_drone: "cf21_parrot"}))}
    types = vehicles_yaml()["types"]
    upper, lower = typed[fly.upper_drone], typed[fly.lower_drone]
    assert (upper.vehicle_type, upper.mass_kg) == ("cf21_parrot", types["cf21_parrot"]["mass_kg"])
    ratio = types["cf21_parrot"]["kf_n_per_radps2"] / types["cf2x"]["kf_n_per_radps2"]
    np.testing.assert_allclose(upper.thrust_n, plain[fly.upper_drone].thrust_n * ratio, rtol=1e-12)
    assert (lower.vehicle_type, lower.mass_kg) == ("cf2x", types["cf2x"]["mass_kg"])
    np.testing.assert_array_equal(lower.thrust_n, plain[fly.lower_drone].thrust_n)
