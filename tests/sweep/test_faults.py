"""Sweep faults: a worker process killed mid-sweep, a Ctrl-C and a resume (synthetic cheap cells)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from lingp_mpc_ros.sweep import Cell, SweepOptions, run_sweep
from tests.sweep.synthetic_cells import calls

FN = "tests.sweep.synthetic_cells:square_cell"
ENV = ["OPENBLAS_NUM_THREADS", "MALLOC_TRIM_THRESHOLD_"]


def _grid(n: int, **fault) -> list[Cell]:
    return [Cell(FN, {"i": i, **(fault if i == 2 else {})}, f"sq{i}") for i in range(n)]


def _on_disk(out):
    return sorted(json.loads(p.read_text())["i"] for p in (out / "cells").glob("*/result.json"))


def test_a_killed_worker_loses_and_duplicates_nothing(tmp_path):
    cells = _grid(3, kill=True)
    # Cells 3-5 read the artefact of cell 2, the one that kills its worker: they wait for its rerun.
    cells += [Cell(FN, {"i": i, "read": cells[2].key, "env": ENV}, f"sq{i}", needs=(cells[2].key,)) for i in range(3, 6)]
    results = run_sweep(cells, tmp_path, SweepOptions(workers=2))
    assert (tmp_path / "fault-2").exists()  # cell 2 did kill the worker it first ran on
    assert sorted(results) == sorted(c.key for c in cells)
    assert [results[c.key]["square"] for c in cells] == [i * i for i in range(6)]
    assert [results[c.key]["read_i"] for c in cells[3:]] == [2, 2, 2]
    # The workers' environment (options.WORKER_ENV, LOCAL_CLUSTER_CONFIG), the rerun's worker too:
    # one BLAS thread, and no malloc trim threshold (Dask's default one costs a flight ~20% CPU).
    assert all(results[c.key]["env"] == {"OPENBLAS_NUM_THREADS": "1", "MALLOC_TRIM_THRESHOLD_": None}
               for c in cells[3:])
    assert _on_disk(tmp_path) == list(range(6))  # every cell exactly once
    assert calls(tmp_path) == list(range(6))  # and completed exactly once
    assert not list((tmp_path / "cells").glob("*/.*.tmp"))


def test_an_interrupted_sweep_keeps_its_finished_cells_and_resumes(tmp_path):
    cells = _grid(5, interrupt=True)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(cells, tmp_path)
    assert _on_disk(tmp_path) == [0, 1]  # the cells before the Ctrl-C are kept
    results = run_sweep(cells, tmp_path)
    assert [results[c.key]["square"] for c in cells] == [i * i for i in range(5)]
    assert calls(tmp_path) == list(range(5))  # 0 and 1 were not run again
    changed = [Cell(FN, {"i": 1, "seed": 7}, "sq1")] + cells[2:]
    run_sweep(changed, tmp_path)
    assert calls(tmp_path) == [0, 1, 1, 2, 3, 4]  # a changed config runs only that cell again


def test_the_same_cell_twice_in_a_sweep_is_refused(tmp_path):
    from lingp_mpc_ros.errors import ParameterError

    cell = Cell(FN, {"i": 0}, "sq0")
    with pytest.raises(ParameterError, match="cells with the same config"):
        run_sweep([cell, cell], tmp_path)


_SWEEP_SCRIPT = """
import sys
from lingp_mpc_ros.sweep import Cell, SweepOptions, run_sweep
cells = [Cell("tests.sweep.synthetic_cells:square_cell", {"i": i, "sleep_s": 1.0}, f"sq{i}") for i in range(8)]
run_sweep(cells, sys.argv[1], SweepOptions(workers=2))
"""


def _group_exits(pgid: int, wait_s: float = 120.0) -> bool:
    end = time.monotonic() + wait_s  # a hang guard, not a speed limit: generous for a loaded machine
    while time.monotonic() < end:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_a_ctrl_c_on_a_two_worker_sweep_keeps_its_finished_cells_and_resumes(tmp_path):
    # A terminal's Ctrl-C: SIGINT to the whole process group (the sweep and its Dask workers).
    proc = subprocess.Popen([sys.executable, "-c", _SWEEP_SCRIPT, str(tmp_path)], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        while len(_on_disk(tmp_path) if (tmp_path / "cells").is_dir() else []) < 2 and proc.poll() is None:
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode != 0 and b"KeyboardInterrupt" in err, err.decode()[-2000:]
    if not _group_exits(proc.pid):
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError("Dask worker processes outlived the interrupted sweep")
    kept = _on_disk(tmp_path)
    assert 2 <= len(kept) < 8  # interrupted mid-sweep, its finished cells on disk
    called_before = calls(tmp_path)
    cells = [Cell(FN, {"i": i, "sleep_s": 1.0}, f"sq{i}") for i in range(8)]
    results = run_sweep(cells, tmp_path, SweepOptions(workers=2))
    assert [results[c.key]["square"] for c in cells] == [i * i for i in range(8)]
    assert _on_disk(tmp_path) == list(range(8))
    resumed = list(calls(tmp_path))
    for i in called_before:
        resumed.remove(i)
    assert sorted(set(range(8)) - set(kept)) == sorted(resumed)  # the kept cells did not run again
