"""A swarm cell flies the planner it is given (carried in its config), not params/planner.yaml."""

from __future__ import annotations

import dataclasses

import numpy as np

from lingp_mpc_ros.experiments.plans import scenario_plan
from lingp_mpc_ros.experiments.swarm_table import SWARM_READS, SwarmCell, run_swarm_cell
from lingp_mpc_ros.params import build_nested_dataclass
from lingp_mpc_ros.planning import PlannerParams, load_planner_params
from tests.sweep.params_reads import params_files_read


def test_a_swarm_cell_flies_the_planner_it_is_given(tmp_path):
    default = load_planner_params()
    sss = default.scenarios.swap_sss
    planner = dataclasses.replace(default, scenarios=dataclasses.replace(
        default.scenarios, swap_sss=dataclasses.replace(sss, hold_before_s=sss.hold_before_s + 0.5)))
    cell = SwarmCell("swap_sss", "linmpc", 0, "realistic", 0.3, planner)
    plain = SwarmCell("swap_sss", "linmpc", 0, "realistic", 0.3, default)
    assert cell.key != plain.key  # another planner is another cell
    assert build_nested_dataclass(PlannerParams, cell.sweep_cell().config["planner"], "config") == planner
    with params_files_read() as read:
        run_swarm_cell(cell, tmp_path)
    # Only the declared files (the key fingerprints those), and not the planner's file.
    assert read and read <= set(SWARM_READS) and "planner.yaml" not in read, read
    window = np.load(tmp_path / "cells" / cell.key / "trace.npz")["metric_window_s"]
    want = scenario_plan("swap_sss", cell.scenario_planner()).metric_window_s
    np.testing.assert_allclose(window, want)
    assert not np.allclose(want, scenario_plan("swap_sss", plain.scenario_planner()).metric_window_s)
