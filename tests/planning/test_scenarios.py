"""Swarm scenarios: the geometry each one promises, checked on the sampled references."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.planning import SCENARIOS, load_planner_params, plan_scenario
from lingp_mpc_ros.planning.planner_params import KOverOneParams, StackedSwapParams, planner_params_from_mapping

PLANNER = load_planner_params()


def position(traj, t_s: float) -> np.ndarray:
    """The reference position (m) at ``t_s``, a multiple of 10 ms, from the sampled trajectory."""
    samples = traj.sample(0.01).as_array()
    k = int(round((t_s - traj.t_start_s) / 0.01))
    return samples[k, 0:3]


@pytest.mark.parametrize("name", ["swap_sss", "swap_sls"])
def test_stacked_swap_puts_every_drone_over_the_centre_at_mid_move(name):
    params: StackedSwapParams = getattr(PLANNER.scenarios, name)
    plan = plan_scenario(name, PLANNER)
    n = len(params.vehicles)
    assert list(plan.trajectories) == [f"cf{i + 1}" for i in range(n)]
    assert list(plan.vehicles.values()) == list(params.vehicles)
    centre = np.array(params.center_m)
    t_mid = params.hold_before_s + 0.5 * params.duration_s
    for i, (drone, traj) in enumerate(plan.trajectories.items()):
        angle = params.heading_rad + 2 * np.pi * i / n
        start = centre + [params.radius_m * np.cos(angle), params.radius_m * np.sin(angle), i * params.dz_m]
        goal = centre + [-params.radius_m * np.cos(angle), -params.radius_m * np.sin(angle), i * params.dz_m]
        np.testing.assert_allclose(position(traj, 0.0), start, atol=1e-12, err_msg=drone)
        np.testing.assert_allclose(position(traj, plan.duration_s), goal, atol=1e-12, err_msg=drone)
        # A minimum-jerk rest-to-rest move is symmetric: halfway in time is halfway in space.
        np.testing.assert_allclose(position(traj, t_mid), centre + [0, 0, i * params.dz_m], atol=1e-9, err_msg=drone)
    assert plan.metric_window_s == (params.hold_before_s, plan.duration_s)


def test_stacked_swap_keeps_each_pair_at_least_its_height_difference_apart():
    plan = plan_scenario("swap_sss", PLANNER)
    paths = [traj.sample(0.01).as_array()[:, 0:3] for traj in plan.trajectories.values()]
    dz = PLANNER.scenarios.swap_sss.dz_m
    for i in range(len(paths)):
        for j in range(i + 1, len(paths)):
            gap = np.linalg.norm(paths[i] - paths[j], axis=1)
            assert gap.min() >= (j - i) * dz - 1e-9
            assert gap.min() == pytest.approx((j - i) * dz, abs=1e-6)  # reached at the centre


def test_k_over_one_brings_every_crossing_drone_over_the_hovering_one_at_once():
    params = dataclasses.replace(PLANNER.scenarios.k_over_one, k=3)
    planner = dataclasses.replace(PLANNER, scenarios=dataclasses.replace(PLANNER.scenarios, k_over_one=params))
    plan = plan_scenario("k_over_one", planner)
    assert list(plan.trajectories) == ["cf1", "cf2", "cf3", "cf4"]
    centre = np.array(params.center_m)
    hover = plan.trajectories["cf1"].sample(0.01).as_array()[:, 0:3]
    np.testing.assert_allclose(hover, np.broadcast_to(centre, hover.shape), atol=1e-12)
    t_mid = params.hold_before_s + 0.5 * params.duration_s
    headings = []
    for j, drone in enumerate(["cf2", "cf3", "cf4"]):
        traj = plan.trajectories[drone]
        np.testing.assert_allclose(position(traj, t_mid), centre + [0, 0, params.dz_m + j * params.dz_step_m], atol=1e-9)
        direction = position(traj, plan.duration_s) - position(traj, 0.0)
        assert np.linalg.norm(direction) == pytest.approx(2 * params.half_length_m)
        headings.append(np.arctan2(direction[1], direction[0]))
    np.testing.assert_allclose(np.diff(headings), np.pi / 3, atol=1e-12)


def test_a_given_height_step_replaces_the_scenarios():
    params = PLANNER.scenarios.swap_sss
    plan = plan_scenario("swap_sss", PLANNER, dz_m=0.4)
    t_mid = params.hold_before_s + 0.5 * params.duration_s
    heights = [position(traj, t_mid)[2] for traj in plan.trajectories.values()]
    np.testing.assert_allclose(np.diff(heights), 0.4, atol=1e-9)


def test_bad_scenario_input_names_the_field():
    with pytest.raises(ParameterError, match="scenario = 'swap_xyz'"):
        plan_scenario("swap_xyz", PLANNER)
    with pytest.raises(ParameterError, match="scenario = 'swap'"):
        plan_scenario("swap", PLANNER)  # the pair swap is planning.swap.plan_swap
    assert set(SCENARIOS) == {"swap", "swap_sss", "swap_sls", "k_over_one"}
    with pytest.raises(ParameterError, match="StackedSwapParams.vehicles"):
        StackedSwapParams(vehicles=("cf2x",))
    with pytest.raises(ParameterError, match="KOverOneParams.k = 0"):
        KOverOneParams(k=0)
    with pytest.raises(ParameterError, match="scenarios/swap_sss"):
        planner_params_from_mapping({"scenarios": {"swap_sss": {"radius": 0.3}}}, "planner.yaml:/planner")
