"""Reference planning: minimum-jerk segments, the paper's swap, the pass-through-x* oracle, swarm scenarios."""

from lingp_mpc_ros.planning.min_jerk import MinJerkSegment, PiecewiseTrajectory, ReferenceSamples, quintic_coefficients
from lingp_mpc_ros.planning.planner_params import (
    KOverOneParams,
    PassThroughParams,
    PlannerParams,
    ScenarioParams,
    StackedSwapParams,
    SwapParams,
    load_planner_params,
    planner_params_from_mapping,
)
from lingp_mpc_ros.planning.swap import SwapPlan, plan_swap
from lingp_mpc_ros.planning.pass_through import PassThroughPlan, plan_pass_through
from lingp_mpc_ros.planning.scenarios import SCENARIOS, ScenarioPlan, drone_names, plan_scenario

__all__ = [
    "MinJerkSegment",
    "PiecewiseTrajectory",
    "ReferenceSamples",
    "quintic_coefficients",
    "KOverOneParams",
    "PassThroughParams",
    "ScenarioParams",
    "StackedSwapParams",
    "PlannerParams",
    "SwapParams",
    "load_planner_params",
    "planner_params_from_mapping",
    "SwapPlan",
    "plan_swap",
    "PassThroughPlan",
    "plan_pass_through",
    "SCENARIOS",
    "ScenarioPlan",
    "drone_names",
    "plan_scenario",
]
