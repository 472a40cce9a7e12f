"""A cell's key fingerprints only the parameter files its kind reads: editing another file keeps the
cache, editing a read one (or a GapParams value in params/gap.yaml) makes new cells."""

from __future__ import annotations

import dataclasses
import shutil

import pytest

from lingp_mpc_ros.experiments.swarm_table import swarm_cells
from lingp_mpc_ros.experiments.table_params import load_table_params
from lingp_mpc_ros.gap.benchmark import benchmark_cells
from lingp_mpc_ros.gap.config import load_gap_params
from lingp_mpc_ros.params import params_dir
from lingp_mpc_ros.planning import load_planner_params


@pytest.fixture
def params_copy(tmp_path, monkeypatch):
    folder = tmp_path / "params"
    shutil.copytree(params_dir(), folder)
    monkeypatch.setenv("LINGP_PARAMS_DIR", str(folder))
    return folder


def _keys() -> dict[str, list[str]]:
    from lingp_mpc_ros.experiments.table_cells import table_cells

    table = table_cells(dataclasses.replace(load_table_params().for_quick(), dz_m=(0.3,)), "realistic")
    swarm = [c.sweep_cell() for c in swarm_cells("swap_sss", 1, (0.3,), "realistic", load_planner_params())]
    return {"bo": [c.key for c in table if c.fn.endswith(":bo_cell")],
            "gp_flight": [c.key for c in table if c.needs],
            "flight": [c.key for c in table if not c.needs and not c.fn.endswith(":bo_cell")],
            "swarm": [c.key for c in swarm],
            "gap_case": [c.key for c in benchmark_cells(3, 0, 20.0, load_gap_params())]}


def _changed(before: dict, after: dict) -> set[str]:
    for kind in before:
        assert len(before[kind]) == len(after[kind]) > 0
        # a kind's cells change all together or not at all
        assert {a == b for a, b in zip(before[kind], after[kind])} in ({True}, {False}), kind
    return {kind for kind in before if before[kind] != after[kind]}


@pytest.mark.parametrize("name, changed", [
    ("onchip.yaml", set()),  # read by no cell
    ("table.yaml", set()),  # the table's settings are in the cells' configs
    ("planner.yaml", {"bo", "gp_flight", "flight"}),  # the swarm cells carry their planner instead
    ("gp.yaml", {"bo", "gp_flight", "swarm"}),  # the GP rows' flights need the supervisor runs
    ("sim.yaml", {"bo", "gp_flight", "flight", "swarm", "gap_case"}),
])
def test_editing_a_params_file_changes_the_cells_that_read_it(params_copy, name, changed):
    before = _keys()
    with open(params_copy / name, "a", encoding="utf-8") as f:
        f.write("# edited\n")  # a comment: the bytes change, the values do not
    assert _changed(before, _keys()) == changed


def test_a_changed_gap_parameter_makes_new_benchmark_cells(params_copy, tmp_path):
    from lingp_mpc_ros.gap.benchmark import run_benchmark

    out = tmp_path / "bench"
    first = run_benchmark(1, 0, 10.0, load_gap_params(), out_dir=out)
    (done,) = (out / "cells").glob("*/result.json")
    stamp = done.stat().st_mtime_ns
    again = run_benchmark(1, 0, 10.0, load_gap_params(), out_dir=out)
    assert again["cases"] == first["cases"]  # the cached cell
    assert done.stat().st_mtime_ns == stamp and len(list((out / "cells").iterdir())) == 1
    text = (params_copy / "gap.yaml").read_text(encoding="utf-8")
    assert "    region_max_share: 0.7 " in text
    (params_copy / "gap.yaml").write_text(text.replace("    region_max_share: 0.7 ", "    region_max_share: 0.6 "))
    assert load_gap_params().region_max_share == 0.6
    run_benchmark(1, 0, 10.0, load_gap_params(), out_dir=out)
    assert len(list((out / "cells").glob("*/result.json"))) == 2  # a new cell, the old one kept
    assert done.stat().st_mtime_ns == stamp
