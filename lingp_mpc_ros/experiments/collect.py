"""The data-collection flights and the GP fit from a bag (what ``lingp collect`` and the tests use)."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path
from typing import Optional

from lingp_mpc_ros.roles.fly_params import FlyParams, load_fly_params
from lingp_mpc_ros.experiments.plans import FlightPlan, collect_plan, scenario_plan
from lingp_mpc_ros.experiments.runner import FlightResult, run_flight
from lingp_mpc_ros.planning import PlannerParams, load_planner_params
from lingp_mpc_ros.progress import Progress

COLLECT_BAG = "collect.mcap"


def collection_plans(scenario: str, fly: FlyParams, planner: PlannerParams) -> dict[str, FlightPlan]:
    """The flights of ``lingp collect --scenario``, by bag name.

    ``swap``: the sweeps of params/fly.yaml ``collect`` of the upper drone over the lower one
    hovering at the swap's centre (params/planner.yaml ``swap.center_m``). A swarm scenario:
    the scenario itself, and, when it mixes vehicle types, the same sweeps for every ordered
    pair of its types (``collect_<receiver>_under_<source>.mcap``). Why the sweeps: in the
    scenario the lowest drone always has all the others above it at once, so its data fix only
    the sum of the pairs' forces, not each type pair's share (measured on swap_sls: two
    components cancelling at +0.52 and -0.57 N, and a LinGP flight worse than nominal); a pair
    sweep shows one pair alone.
    """
    sweep = collect_plan(fly.collect, planner.swap.center_m, planner.control_period_s, fly.lower_drone, fly.upper_drone)
    if scenario == "swap":
        return {COLLECT_BAG: sweep}
    plan = scenario_plan(scenario, planner)
    plans = {COLLECT_BAG: plan}
    types = sorted(set(plan.vehicles.values()))
    if len(types) > 1:
        for receiver, source in itertools.product(types, types):
            plans[f"collect_{receiver}_under_{source}.mcap"] = dataclasses.replace(
                sweep, vehicles={fly.lower_drone: receiver, fly.upper_drone: source})
    return plans


def fly_collection(out_dir: Path, preset: str = "realistic", seed: int = 0, fly: Optional[FlyParams] = None,
                   planner: Optional[PlannerParams] = None, scenario: str = "swap",
                   progress: Optional[Progress] = None) -> dict[Path, FlightResult]:
    """Fly the collection flights (:func:`collection_plans`) with nominal LinMPC into ``out_dir``.

    Nominal LinMPC (not the PID) flies them because the force samples need the motor
    commands (``/cfN/cmd_motors``), exactly as in the ROS graph. Returns bag path -> result;
    every bag is one flight (``lingp gp fit --flight BAG --flight BAG ...``), and names its
    drones' vehicle types. ``progress`` (its total is set here) advances per simulated second.
    """
    fly = fly or load_fly_params()
    planner = planner or load_planner_params()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plans = collection_plans(scenario, fly, planner)
    if progress is not None:
        progress.total = sum(int(plan.duration_s) for plan in plans.values())  # a step per simulated second
    results = {}
    for name, plan in plans.items():
        on_second = None if progress is None else (lambda t_s, name=name: progress.advance(f"{name} t = {t_s:.0f} s"))
        results[out / name] = run_flight(plan, "linmpc", preset, seed, bag_path=out / name, fly=fly, on_second=on_second)
    return results


def fit_from_bag(bag_path: Path, params_file: str = "gp.yaml"):
    """Fit the force GP from a collection bag exactly as ``lingp gp fit --data BAG`` does."""
    from lingp_mpc_ros.flightdata import load_flightdata_params
    from lingp_mpc_ros.gp.config import load_gp_config
    from lingp_mpc_ros.gp.training import fit_force_model, samples_from_files

    samples = samples_from_files([str(bag_path)], load_flightdata_params(params_file))
    return fit_force_model(samples, load_gp_config(params_file)), len(samples)
