"""Swarm scenarios end to end through the CLI: collect, fit, fly (issue 13).

The claim of the issue for ``swap_sss`` (three drones stacked over the centre at once):
LinMPC-LinGP with a GP from ``lingp collect`` of the same scenario cuts the worst drone's RMS z
error by at least 50 % against nominal LinMPC, without a separation below the constraint.
Measured (seed 0): 19.5 mm nominal, 3.0 mm with the LinGP (the lowest drone, under two others).
One seed here (the CI budget); the closing note of #13 has the seeds.
"""

from __future__ import annotations

import contextlib
import io
import json

import pytest

from lingp_mpc_ros.bag import read_metadata
from lingp_mpc_ros.cli import main
from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.flightdata import load_flight
from lingp_mpc_ros.planning import load_planner_params
from lingp_mpc_ros.vehicles import load_vehicles


def _run(argv: list[str]) -> dict:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return json.loads(buf.getvalue().strip().splitlines()[-1])


@pytest.fixture(scope="module")
def swap_sss(tmp_path_factory):
    root = tmp_path_factory.mktemp("swap_sss")
    _run(["collect", "--scenario", "swap_sss", "--seed", "0", "--out", str(root / "collect")])
    fit = _run(["gp", "fit", "--data", str(root / "collect" / "collect.mcap"), "--out", str(root / "model.npz")])
    flights = {c: _run(["fly", "--scenario", "swap_sss", "--controller", c, "--seed", "0", "--gp", str(root / "model.npz"),
                        "--json", "--out", str(root / c)]) for c in ("linmpc", "linmpc_lingp")}
    return root, fit, flights


def test_lingp_halves_the_worst_drones_error_on_swap_sss(swap_sss):
    _, _, flights = swap_sss
    nominal, lingp = flights["linmpc"], flights["linmpc_lingp"]
    assert set(nominal["rms_z_error_by_drone_m"]) == {"cf1", "cf2", "cf3"}
    # The drone with two others above is the worst one under nominal MPC.
    assert nominal["worst_rms_z_error_m"] == nominal["rms_z_error_by_drone_m"]["cf1"]
    assert lingp["worst_rms_z_error_m"] <= 0.5 * nominal["worst_rms_z_error_m"], (nominal, lingp)
    r_min = load_mpc_params().constraints.min_separation_m
    for run in (nominal, lingp):
        assert run["min_separation_m"] >= r_min and run["solver_failures"] == 0, run


def test_the_collection_bag_types_every_drone_and_the_fit_sees_two_neighbours(swap_sss):
    root, fit, _ = swap_sss
    bag = root / "collect" / "collect.mcap"
    assert read_metadata(bag)["vehicles"] == dict.fromkeys(("cf1", "cf2", "cf3"), "cf2x")
    flights = load_flight(str(bag))
    cf2x = load_vehicles().vehicle("cf2x")
    assert {f.name: (f.vehicle_type, f.mass_kg) for f in flights} == dict.fromkeys(("cf1", "cf2", "cf3"),
                                                                                    ("cf2x", cf2x.mass_kg))
    # Every row of a three-drone flight has both others within the interaction radius: 2 slots per row.
    (component,) = fit["components"]
    assert (component["receiver_type"], component["source_type"]) == ("cf2x", "cf2x")
    assert component["neighbour_slots"] == 2 * component["rows"]


def test_a_mixed_scenario_flies_each_drone_as_its_own_type(tmp_path):
    # swap_sls: the middle drone is the 67 g Parrot frame; its controller believes that mass.
    run = _run(["fly", "--scenario", "swap_sls", "--controller", "linmpc", "--json", "--out", str(tmp_path)])
    assert read_metadata(tmp_path / "fly.mcap")["vehicles"] == {"cf1": "cf2x", "cf2": "cf21_parrot", "cf3": "cf2x"}
    # Bounds: a wrong belief (27 g for a 67 g drone) sags by decimetres; nominal tracks within 2 cm.
    assert run["rms_z_error_by_drone_m"]["cf2"] < 0.02, run
    assert run["min_separation_m"] >= load_mpc_params().constraints.min_separation_m
    planner = load_planner_params()
    assert run["dz_m"] == planner.scenarios.swap_sls.dz_m


def test_a_mixed_scenario_is_collected_with_a_sweep_per_ordered_type_pair():
    from lingp_mpc_ros.experiments.collect import COLLECT_BAG, collection_plans
    from lingp_mpc_ros.roles.fly_params import load_fly_params

    fly, planner = load_fly_params(), load_planner_params()
    assert list(collection_plans("swap_sss", fly, planner)) == [COLLECT_BAG]  # one type: the scenario suffices
    assert list(collection_plans("swap", fly, planner)) == [COLLECT_BAG]
    plans = collection_plans("swap_sls", fly, planner)
    assert plans[COLLECT_BAG].vehicles == {"cf1": "cf2x", "cf2": "cf21_parrot", "cf3": "cf2x"}
    sweeps = {name: plan.vehicles for name, plan in plans.items() if name != COLLECT_BAG}
    types = ("cf21_parrot", "cf2x")
    assert sweeps == {f"collect_{r}_under_{s}.mcap": {fly.lower_drone: r, fly.upper_drone: s}
                      for r in types for s in types}
    # Each sweep is today's pair sweep: the lower drone hovers, the upper one passes over it.
    for name in sweeps:
        tracks = plans[name].tracks
        lower = tracks[fly.lower_drone].points[:, 0:3]
        upper = tracks[fly.upper_drone].points[:, 0:3]
        assert float(lower.max(axis=0)[2] - lower.min(axis=0)[2]) == 0.0
        assert float((upper[:, 2] - lower[:, 2]).min()) > 0.0
