"""Sweep cells: stable keys, the on-disk cache, bad configs named."""

from __future__ import annotations

import json

import pytest

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.sweep import Cell
from lingp_mpc_ros.sweep.cell import cached_result, cell_folder, execute_cell
from tests.sweep.synthetic_cells import calls

FN = "tests.sweep.synthetic_cells:square_cell"


def test_the_key_depends_on_the_config_not_on_its_order():
    a = Cell(FN, {"i": 1, "seed": 0}, "sq")
    assert a.key == Cell(FN, {"seed": 0, "i": 1}, "sq").key
    assert a.key.startswith("sq-") and len(a.key) == len("sq-") + 12
    assert a.key != Cell(FN, {"i": 1, "seed": 1}, "sq").key  # a changed seed is another cell
    assert a.key != Cell(FN.replace("square", "other"), {"i": 1, "seed": 0}, "sq").key


def test_bad_cells_are_named():
    with pytest.raises(ParameterError, match="cell 'sq' config: not JSON-able"):
        Cell(FN, {"i": object()}, "sq")
    with pytest.raises(ParameterError, match="cell 'sq' config: not JSON-able"):
        Cell(FN, {"i": float("nan")}, "sq")
    with pytest.raises(ParameterError, match="cell fn = 'square_cell'"):
        Cell("square_cell", {}, "sq")


def test_a_finished_cell_is_read_back_not_run_again(tmp_path):
    cell = Cell(FN, {"i": 3}, "sq")
    assert cached_result(tmp_path, cell.key) is None
    first = execute_cell(cell.fn, cell.config, cell.key, str(tmp_path))
    again = execute_cell(cell.fn, cell.config, cell.key, str(tmp_path))
    assert first == again == {"i": 3, "square": 9, "pid": first["pid"]}
    assert calls(tmp_path) == [3]
    folder = cell_folder(tmp_path, cell.key)
    assert json.loads((folder / "result.json").read_text()) == first
    assert (folder / "artefact.txt").read_text() == "3"
    assert sorted(p.name for p in folder.iterdir()) == ["artefact.txt", "result.json", "timing.json"]  # no temporary


def test_a_cell_records_its_wall_and_cpu_time(tmp_path):
    cell = Cell(FN, {"i": 1, "sleep_s": 0.3}, "sq")
    result = execute_cell(cell.fn, cell.config, cell.key, str(tmp_path))
    timing = json.loads((cell_folder(tmp_path, cell.key) / "timing.json").read_text())
    assert timing["pid"] == result["pid"]
    assert timing["wall_s"] >= 0.3  # it slept that long
    # Sleeping costs no CPU: the cell's own CPU is well below its wall time (0.2 s of margin for
    # the import and the file writes on a loaded machine) and within its process's.
    assert 0.0 <= timing["cpu_s"] <= timing["process_cpu_s"] + 1e-3 and timing["cpu_s"] < timing["wall_s"] - 0.1


def test_a_bad_worker_count_is_named(capsys):
    from lingp_mpc_ros.cli import main
    from lingp_mpc_ros.sweep import SweepOptions

    with pytest.raises(ParameterError, match="--workers 0: expected an integer >= 1"):
        SweepOptions(workers=0)
    with pytest.raises(SystemExit):
        main(["table", "--quick", "--workers", "two"])
    assert "--workers 'two': expected an integer >= 1" in capsys.readouterr().err


def test_needed_cells_are_part_of_the_key_and_come_first(tmp_path):
    from lingp_mpc_ros.sweep import run_sweep

    a = Cell(FN, {"i": 1}, "sq")
    b = Cell(FN, {"i": 2, "read": a.key}, "sq", needs=(a.key,))
    assert b.key != Cell(FN, {"i": 2, "read": a.key}, "sq").key  # another upstream cell is another cell
    with pytest.raises(ParameterError, match=rf"cell {b.key} needs \['{a.key}'\], later in the sweep"):
        run_sweep([b, a], tmp_path)
    with pytest.raises(ParameterError, match=rf"needs \['{a.key}'\], not in the sweep"):
        run_sweep([b], tmp_path)
    assert run_sweep([a, b], tmp_path)[b.key]["read_i"] == 1
    with pytest.raises(ParameterError, match="needs = 3: expected a tuple of cell keys"):
        Cell(FN, {}, "sq", needs=3)
