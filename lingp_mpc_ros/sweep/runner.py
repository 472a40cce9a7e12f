"""Run a sweep's cells: in this process (one worker) or on Dask (a LocalCluster or a scheduler).

A sweep is a list of stages, each a list of :class:`~lingp_mpc_ros.sweep.cell.Cell`; a stage
starts when the previous one has finished (a later stage reads the artefacts of an earlier
one, e.g. the flights that need a fitted GP). Inside a stage the cells run in any order on any
worker: each is seeded by its own config, never by the worker, so the results do not depend on
the worker count or the order. Finished cells are found on disk and not run again (resume
after Ctrl-C or a crash). A worker process that dies takes its running cell with it; Dask
runs that cell again on another worker, and since a result is written atomically and keyed
by the config, every cell ends up exactly once.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Callable, Optional, Sequence

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.sweep.cell import Cell, cached_result, execute_cell
from lingp_mpc_ros.sweep.options import WORKER_ENV, SweepOptions
from lingp_mpc_ros.progress import Progress

Describe = Callable[[Cell, dict], str]


def _describe_default(cell: Cell, _result: dict) -> str:
    return cell.key


@contextlib.contextmanager
def _dask_client(options: SweepOptions):
    from dask.distributed import Client, LocalCluster

    if options.scheduler:
        with Client(options.scheduler) as client:
            yield client
        return
    with LocalCluster(n_workers=int(options.workers), threads_per_worker=1, processes=True,
                      dashboard_address=None, env=dict(WORKER_ENV)) as cluster, Client(cluster) as client:
        yield client


def run_sweep(stages: Sequence[Sequence[Cell]], out_dir: Path, options: SweepOptions = SweepOptions(),
              label: str = "sweep", describe: Optional[Describe] = None,
              progress: Optional[Progress] = None) -> dict[str, dict]:
    """Run every stage's cells (skipping finished ones), return ``{cell.key: result}``.

    Parameters
    ----------
    stages
        Cells per stage; a stage runs once the previous one has finished.
    out_dir
        Output folder: cell ``k`` lives in ``out_dir/cells/k/``.
    options
        Worker count or scheduler address.
    label, describe
        Progress line prefix; ``describe(cell, result)`` says what a finished cell gave.
    progress
        An existing progress display to advance (default: a new one over all cells).
    """
    out = str(Path(out_dir).resolve())  # absolute: a worker may run in another folder or on another host
    describe = describe or _describe_default
    cells = [c for stage in stages for c in stage]
    keys = [c.key for c in cells]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise ParameterError(f"sweep {label}: cells with the same config (keys {dup}); expected distinct cells")
    progress = progress or Progress(len(cells), label)
    results: dict[str, dict] = {}
    pending = []
    for stage in stages:
        todo = []
        for cell in stage:
            done = cached_result(Path(out), cell.key)
            if done is None:
                todo.append(cell)
            else:
                results[cell.key] = done
                progress.advance(f"{describe(cell, done)} (cached)")
        pending.append(todo)
    if not any(pending):
        return results
    if options.scheduler is None and int(options.workers) == 1:
        for todo in pending:
            for cell in todo:
                results[cell.key] = execute_cell(cell.fn, cell.config, cell.key, out)
                progress.advance(describe(cell, results[cell.key]))
        return results
    from dask.distributed import as_completed

    with _dask_client(options) as client:
        for todo in pending:
            if not todo:
                continue
            by_future = {client.submit(execute_cell, c.fn, c.config, c.key, out, key=f"cell-{c.key}", pure=False): c
                         for c in todo}
            for future in as_completed(by_future):
                cell = by_future[future]
                results[cell.key] = future.result()
                progress.advance(describe(cell, results[cell.key]))
    return results
