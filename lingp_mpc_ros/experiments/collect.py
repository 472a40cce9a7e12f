"""The data-collection flight and the GP fit from its bag (what ``lingp collect`` and the tests use)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from lingp_mpc_ros.roles.fly_params import FlyParams, load_fly_params
from lingp_mpc_ros.experiments.plans import collect_plan, scenario_plan
from lingp_mpc_ros.experiments.runner import FlightResult, run_flight
from lingp_mpc_ros.planning import PlannerParams, load_planner_params

COLLECT_BAG = "collect.mcap"


def fly_collection(out_dir: Path, preset: str = "realistic", seed: int = 0, fly: Optional[FlyParams] = None,
                   planner: Optional[PlannerParams] = None, scenario: str = "swap") -> FlightResult:
    """Fly the collection flight with nominal LinMPC and write ``out_dir/collect.mcap``.

    Nominal LinMPC (not the PID) flies it because the force samples need the motor
    commands (``/cfN/cmd_motors``), exactly as in the ROS graph. For the pair ``swap`` the
    flight is the sweeps of params/fly.yaml ``collect`` over the lower drone hovering at the
    swap's centre (params/planner.yaml ``swap.center_m``); for a swarm scenario it is the
    scenario itself, every drone's force against all the others (the bag names their types).
    """
    fly = fly or load_fly_params()
    planner = planner or load_planner_params()
    if scenario == "swap":
        plan = collect_plan(fly.collect, planner.swap.center_m, planner.control_period_s, fly.lower_drone,
                            fly.upper_drone)
    else:
        plan = scenario_plan(scenario, planner)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return run_flight(plan, "linmpc", preset, seed, bag_path=out / COLLECT_BAG, fly=fly)


def fit_from_bag(bag_path: Path, params_file: str = "gp.yaml"):
    """Fit the force GP from a collection bag exactly as ``lingp gp fit --data BAG`` does."""
    from lingp_mpc_ros.flightdata import load_flightdata_params
    from lingp_mpc_ros.gp.config import load_gp_config
    from lingp_mpc_ros.gp.training import fit_force_model, samples_from_files

    samples = samples_from_files([str(bag_path)], load_flightdata_params(params_file))
    return fit_force_model(samples, load_gp_config(params_file)), len(samples)
