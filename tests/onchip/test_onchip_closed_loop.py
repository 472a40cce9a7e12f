"""Closed loop through the host C step: the swap flown with the C step tracks like the Python one.

The oracle controller (LinMPC with the simulator's true force of the last period as c, D = 0)
needs no GP model, so the test stays self-contained; the affine-term path through C is the same
as with a LinGP (D, c). Truth: the same flight with the Python ADMM controller.
"""

from __future__ import annotations

from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.experiments.plans import scenario_plan
from lingp_mpc_ros.experiments.runner import run_flight
from lingp_mpc_ros.onchip.host import CLinMpcController
from lingp_mpc_ros.planning import load_planner_params
from lingp_mpc_ros.roles.fly_params import load_fly_params


def test_swap_rms_z_through_c_within_5_percent_of_python():
    fly = load_fly_params()
    plan = scenario_plan("swap", load_planner_params(), 0.3, fly.lower_drone, fly.upper_drone)
    params = load_mpc_params()
    python = run_flight(plan, "oracle", "realistic", 0, fly=fly, mpc_params=params).metrics
    c = run_flight(plan, "oracle", "realistic", 0, fly=fly, mpc_params=params,
                   linmpc_factory=lambda drone, p: CLinMpcController(p)).metrics
    assert python.solver_failures == 0 and c.solver_failures == 0
    assert abs(c.rms_z_error_m - python.rms_z_error_m) <= 0.05 * python.rms_z_error_m
