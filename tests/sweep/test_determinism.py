"""Real Table I cells give byte-identical results on one worker and on a two-process Dask cluster."""

from __future__ import annotations

import dataclasses

import numpy as np

from lingp_mpc_ros.experiments.table_cells import FLIGHT_READS, table_cells
from lingp_mpc_ros.experiments.table_params import load_table_params
from lingp_mpc_ros.sweep import SweepOptions, run_sweep
from lingp_mpc_ros.sweep.cell import cell_folder
from tests.sweep.params_reads import params_files_read


def test_real_cells_are_the_same_for_one_and_two_workers(tmp_path):
    params = dataclasses.replace(load_table_params(), n_seeds=1, dz_m=(0.3,))
    # Cells that need no fitted GP (a BO run costs minutes): the nominal evaluation (the linmpc
    # swap) and the pid and oracle swaps; the GP rows run the same flight function.
    cells = [c for c in table_cells(params, "realistic")
             if c.fn.endswith(("nominal_eval_cell", "flight_cell")) and not c.needs and c.config.get("row") != "linmpc"]
    assert len(cells) == 3
    with params_files_read() as read:
        one = run_sweep(cells, tmp_path / "one", SweepOptions(workers=1))
    # The cells' keys fingerprint FLIGHT_READS only: they must open no other parameter file.
    assert read and read <= set(FLIGHT_READS), read
    # Reversed submission order as well as another process per cell.
    two = run_sweep(cells[::-1], tmp_path / "two", SweepOptions(workers=2))
    assert one == two
    for cell in cells:
        a = (cell_folder(tmp_path / "one", cell.key) / "result.json").read_bytes()
        assert a == (cell_folder(tmp_path / "two", cell.key) / "result.json").read_bytes()
        if cell.config.get("trace"):  # seed 0 flights keep the lower drone's z trace
            a, b = (np.load(cell_folder(tmp_path / d, cell.key) / "trace.npz") for d in ("one", "two"))
            for name in ("t_s", "z_m", "z_ref_m"):
                np.testing.assert_array_equal(a[name], b[name])
    assert all(one[c.key].get("rms_z_error_m", 1.0) > 0 for c in cells)
