"""Run a sweep's cells: in this process (one worker) or on Dask (a LocalCluster or a scheduler).

A sweep is a list of :class:`~lingp_mpc_ros.sweep.cell.Cell` in dependency order: a cell that
reads another's artefacts (a flight that flies a fitted GP) names it in ``needs`` and comes
after it. On Dask a cell is submitted as soon as the cells it needs have finished, so cells
that need nothing run alongside the long ones others wait for (no barrier between stages).
Order among the cells ready to run: first those many others wait for, then those that waited
for others (they could not start earlier), last the ones that need nothing (they fill the
gaps, and being the short flights they end the sweep evenly on every worker). Every cell is seeded by its own config, never by the
worker, so the results do not depend on the worker count or the order. Finished cells are
found on disk and not run again (resume after Ctrl-C or a crash). A worker process that dies
takes its running cell with it; Dask runs that cell again on another worker, and since a
result is written atomically and keyed by the config, every cell ends up exactly once.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Callable, Optional, Sequence

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.sweep.cell import Cell, cached_result, execute_cell
from lingp_mpc_ros.sweep.options import LOCAL_CLUSTER_CONFIG, WORKER_ENV, SweepOptions
from lingp_mpc_ros.progress import Progress

Describe = Callable[[Cell, dict], str]


def _describe_default(cell: Cell, _result: dict) -> str:
    return cell.key


@contextlib.contextmanager
def _dask_client(options: SweepOptions):
    import dask
    from dask.distributed import Client, LocalCluster

    if options.scheduler:
        with Client(options.scheduler) as client:
            yield client
        return
    # dashboard_address ":0": the scheduler's HTTP server on a free port (with None it still takes
    # 8787 and warns when another sweep holds it, which pytest makes an error).
    with dask.config.set(LOCAL_CLUSTER_CONFIG), \
            LocalCluster(n_workers=int(options.workers), threads_per_worker=1, processes=True,
                         dashboard_address=":0", env=dict(WORKER_ENV)) as cluster, Client(cluster) as client:
        yield client


def _check_order(cells: Sequence[Cell], label: str) -> None:
    keys = [c.key for c in cells]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise ParameterError(f"sweep {label}: cells with the same config (keys {dup}); expected distinct cells")
    seen: set[str] = set()
    for cell in cells:
        late = [k for k in cell.needs if k not in seen]
        if late:
            where = "later in the sweep" if set(late) <= set(keys) else "not in the sweep"
            raise ParameterError(f"sweep {label}: cell {cell.key} needs {late}, {where}; expected every "
                                 "needed cell before the cells that need it")
        seen.add(cell.key)


def _priorities(cells: Sequence[Cell]) -> dict[str, int]:
    """Per cell its Dask priority (higher first): twice the number of cells waiting for it
    (directly or through others), plus one if it needed others (see the module docstring)."""
    below: dict[str, set[str]] = {c.key: set() for c in cells}
    for cell in reversed(cells):  # dependency order: a cell's dependents are complete when it is reached
        for need in cell.needs:
            if need in below:  # a finished cell is not in the list
                below[need] |= {cell.key} | below[cell.key]
    return {c.key: 2 * len(below[c.key]) + int(bool(c.needs)) for c in cells}


def run_sweep(cells: Sequence[Cell], out_dir: Path, options: SweepOptions = SweepOptions(),
              label: str = "sweep", describe: Optional[Describe] = None,
              progress: Optional[Progress] = None) -> dict[str, dict]:
    """Run the cells (skipping finished ones), return ``{cell.key: result}``.

    Parameters
    ----------
    cells
        In dependency order: every key in a cell's ``needs`` is an earlier cell's.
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
    _check_order(cells, label)
    progress = progress or Progress(len(cells), label)
    results: dict[str, dict] = {}
    todo = []
    for cell in cells:
        done = cached_result(Path(out), cell.key)
        if done is None:
            todo.append(cell)
        else:
            results[cell.key] = done
            progress.advance(f"{describe(cell, done)} (cached)")
    if not todo:
        return results
    if options.scheduler is None and int(options.workers) == 1:
        for cell in todo:
            results[cell.key] = execute_cell(cell.fn, cell.config, cell.key, out)
            progress.advance(describe(cell, results[cell.key]))
        return results
    _run_on_dask(todo, out, options, results, lambda cell: progress.advance(describe(cell, results[cell.key])))
    return results


def _run_on_dask(todo: list[Cell], out: str, options: SweepOptions, results: dict[str, dict],
                 finished: Callable[[Cell], None]) -> None:
    """Submit each cell once the cells it needs are in ``results``; fill ``results`` as they finish."""
    from dask.distributed import as_completed

    priority = _priorities(todo)
    blocked = {c.key: {k for k in c.needs if k not in results} for c in todo}
    dependents: dict[str, list[Cell]] = {}
    for cell in todo:
        for need in blocked[cell.key]:
            dependents.setdefault(need, []).append(cell)
    with _dask_client(options) as client:
        by_future = {}
        running = as_completed()

        def submit(cell: Cell) -> None:
            future = client.submit(execute_cell, cell.fn, cell.config, cell.key, out, key=f"cell-{cell.key}",
                                   pure=False, priority=priority[cell.key])
            by_future[future] = cell
            running.add(future)

        for cell in todo:
            if not blocked[cell.key]:
                submit(cell)
        for future in running:
            cell = by_future.pop(future)
            results[cell.key] = future.result()
            finished(cell)
            for waiting in dependents.get(cell.key, ()):
                blocked[waiting.key].discard(cell.key)
                if not blocked[waiting.key]:
                    submit(waiting)
