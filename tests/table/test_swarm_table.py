"""lingp table --scenario: the swarm table's --quick run on swap_sss, its merge, its parameters.

The quick budget is one seed and the scenario's own dz (params/table.yaml swarm.quick): the
smallest that still flies the whole scenario: a 4 s swap instead of 6 s saved no CPU (53 s vs
47 s measured for the four cells, under load) and made the LinGP's top drone the worst one
(9.4 mm). Measured on seed 0: worst RMS z 19.5 mm nominal, 3.0 mm LinMPC-LinGP, 1.6 mm
MPC-FullGP; the module costs ~65 s of CPU.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from lingp_mpc_ros.cli import main
from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.errors import DataError, ParameterError
from lingp_mpc_ros.experiments.swarm_table import (
    COLLECT, SWARM_ROWS, SwarmCell, merge_swarm_cells, run_swarm_cell, swarm_cells,
)
from lingp_mpc_ros.experiments.table_params import load_table_params, table_params_from_mapping
from lingp_mpc_ros.planning import load_planner_params


@pytest.fixture(scope="module")
def quick_sss(tmp_path_factory):
    out = tmp_path_factory.mktemp("swarm_table")
    assert main(["table", "--scenario", "swap_sss", "--quick", "--out", str(out)]) == 0
    return out, json.loads((out / "table_swap_sss.json").read_text())


def _cells(out):
    return {r["key"]: r for r in (json.loads(p.read_text()) for p in (out / "cells").glob("*/result.json"))}


def test_the_table_is_the_merge_of_its_cells(quick_sss):
    out, table = quick_sss
    cells = _cells(out)
    grid = swarm_cells("swap_sss", 1, [0.3], "realistic", load_planner_params())
    assert sorted(cells) == sorted(c.key for c in grid)  # one result per cell of the grid, nothing else
    assert grid[0].row == COLLECT and all(c.model_cell in (None, grid[0]) for c in grid)
    assert table["vehicles"] == dict.fromkeys(("cf1", "cf2", "cf3"), "cf2x")
    for row in SWARM_ROWS:
        col = table["rows"][row.key]["columns"]["0.3"]
        (key,) = col["cells"]
        cell = cells[key]
        assert cell["controller"] == row.controller
        for drone, rms in cell["rms_z_error_by_drone_m"].items():
            assert col["rms_z_error_by_drone_m"][drone] == {"mean": rms, "std": 0.0, "values": [rms]}
        assert col["worst_rms_z_error_m"]["mean"] == max(cell["rms_z_error_by_drone_m"].values())
        assert cell["rms_z_error_by_drone_m"][col["worst_drone"][0]] == col["worst_rms_z_error_m"]["mean"]
        assert col["min_separation_m"] == cell["min_separation_m"] and col["step_time_median_s"] > 0
    nominal = table["rows"]["linmpc"]["columns"]["0.3"]["worst_rms_z_error_m"]["mean"]
    lingp = table["rows"]["linmpc_lingp"]["columns"]["0.3"]["worst_rms_z_error_m"]["mean"]
    assert table["worst_reduction_vs_nominal"]["linmpc_lingp"]["0.3"] == pytest.approx(1.0 - lingp / nominal, rel=1e-12)
    (fit,) = table["fits"]
    assert fit["success"] and fit["samples"] == cells[grid[0].key]["samples"] > 0


def test_lingp_beats_nominal_on_the_worst_drone_without_breaking_separation(quick_sss):
    _, table = quick_sss
    worst = {k: r["columns"]["0.3"]["worst_rms_z_error_m"]["mean"] for k, r in table["rows"].items()}
    # Measured 3.0 vs 19.5 mm (ratio 0.16): the claim (<= 50 %) holds with a 3x margin.
    assert worst["linmpc_lingp"] <= 0.5 * worst["linmpc"], worst
    assert worst["mpc_fullgp"] <= 0.5 * worst["linmpc"], worst
    r_min = load_mpc_params().constraints.min_separation_m
    for key, row in table["rows"].items():
        col = row["columns"]["0.3"]
        assert col["min_separation_m"] >= r_min and col["solver_failures"] == 0, (key, col)


def test_the_outputs_round_trip_and_render(quick_sss):
    out, table = quick_sss
    assert json.loads(json.dumps(table)) == table
    md = (out / "table_swap_sss.md").read_text()
    for row in SWARM_ROWS:
        assert f"| {row.label} |" in md
    assert "cf1 (cf2x)" in md
    assert (out / "table_swap_sss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    trace = np.load(out / "cells" / table["rows"]["linmpc"]["columns"]["0.3"]["cells"][0] / "trace.npz")
    assert trace["z_m"].shape == trace["z_ref_m"].shape == (trace["t_s"].size, 3)


def test_merge_names_missing_and_foreign_cells(quick_sss):
    out, _ = quick_sss
    results = list(_cells(out).values())
    r_min = load_mpc_params().constraints.min_separation_m
    flown = [r for r in results if r["row"] == "mpc_fullgp"]
    with pytest.raises(DataError, match=r"missing cells.*mpc_fullgp"):
        merge_swarm_cells([r for r in results if r["row"] != "mpc_fullgp"], r_min)
    with pytest.raises(DataError, match="swap_sls"):
        merge_swarm_cells(results + [{**flown[0], "scenario": "swap_sls"}], r_min)


def test_a_gp_cell_without_its_collect_cell_is_named(tmp_path):
    cell = SwarmCell("swap_sss", "linmpc_lingp", 0, "realistic", 0.3, load_planner_params())
    with pytest.raises(DataError, match="run its collect cell swap_sss_dz0.3_realistic_seed0_collect"):
        run_swarm_cell(cell, tmp_path)
    with pytest.raises(ParameterError, match="row = 'pid'"):
        SwarmCell("swap_sss", "pid", 0, "realistic", 0.3, load_planner_params())


def test_a_bad_scenario_is_one_line_and_writes_nothing(tmp_path, capsys):
    assert main(["table", "--scenario", "swap_xyz", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["lingp table: error: --scenario 'swap_xyz': expected one of ['swap_sss', 'swap_sls'] "
                   "(table.yaml swarm.scenarios)"]
    assert not (tmp_path / "out").exists()


def test_swarm_parameters():
    params = load_table_params()
    assert params.swarm.scenarios == ("swap_sss", "swap_sls") and params.swarm.n_seeds == 3
    assert params.for_quick().swarm.n_seeds == params.swarm.quick.n_seeds == 1
    with pytest.raises(ParameterError, match=r"table.swarm.scenarios = \('swap',\): expected"):
        table_params_from_mapping({"swarm": {"scenarios": ["swap"]}}, "t")
    with pytest.raises(ParameterError, match="table.swarm.n_seeds = 0"):
        table_params_from_mapping({"swarm": {"n_seeds": 0}}, "t")
