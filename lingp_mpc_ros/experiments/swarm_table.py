"""Swarm tables (``lingp table --scenario swap_sss|swap_sls``): nominal LinMPC vs LinMPC-LinGP vs
MPC-FullGP on a swarm scenario, per drone and for the worst drone, over seeds.

The table is a grid of cells. A cell (:class:`SwarmCell`) is (scenario, row, seed, preset, dz)
plus the planner parameters (carried in the cell's config, so a cell flies the planner it is
given and a changed planner is a new cell); :func:`run_swarm_cell` is a pure function of it that writes its
artefacts into ``<out>/cells/<cell.key>/`` and returns a JSON-able dict. Two kinds of row:

- ``collect``: the collection flights of ``lingp collect --scenario`` (nominal LinMPC; pair
  sweeps too for mixed types) and the GP fitted from them as ``lingp gp fit --flight`` does
  (one flight per bag) -> ``model.npz``;
- a flown row of :data:`SWARM_ROWS`: the scenario with EVERY drone on the row's controller,
  the GP rows reading the ``model.npz`` of the collect cell of the same (scenario, seed,
  preset, dz) (:attr:`SwarmCell.model_cell`) -> ``trace.npz`` (z and z_ref of every drone).

:func:`swarm_cells` lists the grid with every collect cell before the cells that read its
model; :func:`merge_swarm_cells` turns the cells' dicts into the table. :func:`run_swarm_table`
runs the grid through :mod:`lingp_mpc_ros.sweep` (a GP row starts once its collect cell has
finished, nominal rows at once; in this process or on Dask workers; finished cells are reused).

Tracking metric: per drone, the RMS of z - z_ref over the scenario's metric window (start of
the exchange to the end of the final hold; true positions at the control rate), m; the worst
drone is the largest of them in a flight. Mean +- sample std over seeds.
"""

from __future__ import annotations

import dataclasses
import json
import time
import warnings
from pathlib import Path
from typing import Optional

import numpy as np

from lingp_mpc_ros.errors import DataError, ParameterError
from lingp_mpc_ros.experiments.table import seed_stats
from lingp_mpc_ros.params import build_nested_dataclass
from lingp_mpc_ros.planning import PlannerParams
from lingp_mpc_ros.sweep import Cell, SweepOptions, run_sweep
from lingp_mpc_ros.sweep.cell import execute_cell, params_fingerprint

COLLECT = "collect"

#: The parameter files a swarm cell reads (the planner is in its config instead).
SWARM_READS = ("fly.yaml", "gp.yaml", "mpc.yaml", "nmpc.yaml", "sim.yaml", "timing.yaml",
               "vehicles.yaml")


@dataclasses.dataclass(frozen=True)
class SwarmRow:
    """One row of a swarm table: key, label, every drone's controller, whether it needs the GP."""

    key: str
    label: str
    controller: str
    uses_gp: bool


SWARM_ROWS = (
    SwarmRow("linmpc", "nominal LinMPC", "linmpc", False),
    SwarmRow("linmpc_lingp", "LinMPC-LinGP", "linmpc_lingp", True),
    SwarmRow("mpc_fullgp", "MPC-FullGP", "mpc_fullgp", True),
)
_ROW = {r.key: r for r in SWARM_ROWS}


@dataclasses.dataclass(frozen=True)
class SwarmCell:
    """One cell of the grid: ``row`` is ``"collect"`` or a key of :data:`SWARM_ROWS`; ``dz_m`` (m)
    replaces the scenario's height step in ``planner``; ``seed`` seeds the simulator."""

    scenario: str
    row: str
    seed: int
    preset: str
    dz_m: float
    planner: PlannerParams

    def __post_init__(self) -> None:
        if self.row != COLLECT and self.row not in _ROW:
            raise ParameterError(f"swarm cell row = {self.row!r}: expected {COLLECT!r} or one of {tuple(_ROW)}")

    def sweep_cell(self) -> Cell:
        """This cell in the sweep layer: its identity, its planner and the fingerprint of the
        parameter files it reads (:data:`SWARM_READS`); a GP row needs its collect cell."""
        planner = json.loads(json.dumps(dataclasses.asdict(self.planner)))
        model = self.model_cell
        config = {**_identity(self), "planner": planner, "params": params_fingerprint(SWARM_READS),
                  "model_cell": model.key if model is not None else None}
        return Cell(f"{__name__}:swarm_sweep_cell", config,
                    f"{self.scenario}_dz{self.dz_m:g}_{self.preset}_seed{self.seed}_{self.row}",
                    needs=(model.key,) if model is not None else ())

    @property
    def key(self) -> str:
        """Folder name of the cell's artefacts: readable identity + hash of the config."""
        return self.sweep_cell().key

    @property
    def model_cell(self) -> Optional["SwarmCell"]:
        """The collect cell whose GP this cell flies (None: the row needs no GP)."""
        if self.row == COLLECT or not _ROW[self.row].uses_gp:
            return None
        return dataclasses.replace(self, row=COLLECT)

    def scenario_planner(self) -> PlannerParams:
        """``planner`` with the scenario's height step set to ``dz_m``."""
        scenarios = self.planner.scenarios
        params = dataclasses.replace(getattr(scenarios, self.scenario), dz_m=float(self.dz_m))
        return dataclasses.replace(self.planner, scenarios=dataclasses.replace(scenarios, **{self.scenario: params}))


def swarm_cells(scenario: str, n_seeds: int, dz_m, preset: str, planner: PlannerParams) -> list[SwarmCell]:
    """The grid of one swarm table, seeds 0..n_seeds-1: per (dz, seed) its collect cell, then one
    cell per row."""
    return [SwarmCell(scenario, row, seed, preset, float(dz), planner)
            for dz in dz_m for seed in range(n_seeds) for row in (COLLECT,) + tuple(_ROW)]


def _identity(cell: SwarmCell) -> dict:
    return {"scenario": cell.scenario, "row": cell.row, "seed": int(cell.seed), "preset": cell.preset,
            "dz_m": float(cell.dz_m)}


def _collect_cell(cell: SwarmCell, folder: Path) -> dict:
    from lingp_mpc_ros.experiments.collect import fly_collection
    from lingp_mpc_ros.flightdata import load_flightdata_params
    from lingp_mpc_ros.gp.config import load_gp_config
    from lingp_mpc_ros.gp.training import fit_force_model, samples_from_flights

    flights = fly_collection(folder, cell.preset, cell.seed, planner=cell.scenario_planner(), scenario=cell.scenario)
    samples = samples_from_flights([[str(bag)] for bag in flights], load_flightdata_params())
    with warnings.catch_warnings():
        # Optimizer non-convergence is reported as the fit's success flag, not as a flood.
        warnings.simplefilter("ignore", RuntimeWarning)
        fit = fit_force_model(samples, load_gp_config())
    fit.swarm.save(folder / "model.npz")
    return {"bags": [bag.name for bag in flights], "model": "model.npz", "samples": len(samples),
            "min_separation_m": min(r.metrics.min_separation_m for r in flights.values()),
            "solver_failures": sum(r.metrics.solver_failures for r in flights.values()), "fit": fit.report()}


def _flown_cell(cell: SwarmCell, model_cell: Optional[str], folder: Path, out_dir: Path) -> dict:
    from lingp_mpc_ros.experiments.plans import scenario_plan
    from lingp_mpc_ros.experiments.runner import run_flight
    from lingp_mpc_ros.gp.swarm_model import SwarmForceModel

    row = _ROW[cell.row]
    model = None
    if model_cell is not None:
        path = Path(out_dir) / "cells" / model_cell / "model.npz"
        if not path.is_file():
            raise DataError(f"swarm cell {folder.name}: no GP at {path}; run its collect cell {model_cell} first")
        model = SwarmForceModel.load(path)
    plan = scenario_plan(cell.scenario, cell.scenario_planner())
    res = run_flight(plan, row.controller, cell.preset, cell.seed, gp_model=model)
    log = res.log
    np.savez(folder / "trace.npz", t_s=log.t_s, names=np.array(log.names), z_m=log.position_m[:, :, 2],
             z_ref_m=log.reference_m[:, :, 2], metric_window_s=np.array(plan.metric_window_s))
    by_drone = res.metrics.rms_z_error_by_drone_m
    return {"controller": row.controller, "vehicles": dict(plan.vehicles), "trace": "trace.npz",
            "worst_drone": max(by_drone, key=by_drone.get), **res.metrics.to_dict()}


def swarm_sweep_cell(config: dict, folder: Path, out_dir: Path) -> dict:
    """The sweep layer's cell function: one cell's artefacts into ``folder``, its result (JSON-able)."""
    planner = build_nested_dataclass(PlannerParams, config["planner"], "swarm cell config planner")
    cell = SwarmCell(config["scenario"], config["row"], config["seed"], config["preset"], config["dz_m"], planner)
    t0 = time.perf_counter()
    body = (_collect_cell(cell, folder) if cell.row == COLLECT else
            _flown_cell(cell, config["model_cell"], folder, Path(out_dir)))
    return {**_identity(cell), "key": folder.name, **body, "cell_wall_time_s": time.perf_counter() - t0}


def run_swarm_cell(cell: SwarmCell, out_dir: Path) -> dict:
    """Run one cell in this process, write its artefacts and ``result.json`` into
    ``<out_dir>/cells/<key>/``, return the result (JSON-able)."""
    sc = cell.sweep_cell()
    return execute_cell(sc.fn, sc.config, sc.key, str(out_dir))


def merge_swarm_cells(results: list[dict], min_separation_constraint_m: float) -> dict:
    """The swarm table (``table_<scenario>.json``) from the results of one grid's cells.

    Per row and dz column: per drone and worst-drone RMS z error (mean, sample std and the
    values over seeds, m), the smallest separation over seeds (m), the median of the flights'
    median step times (s; every drone's steps) and the summed solver failures; per collect cell
    its fit report. ``worst_reduction_vs_nominal``: 1 - mean worst(row) / mean worst(nominal).
    """
    if not results:
        raise DataError("merge_swarm_cells: no cell results")
    scenario, preset = results[0]["scenario"], results[0]["preset"]
    mixed = sorted({(r["scenario"], r["preset"]) for r in results} - {(scenario, preset)})
    if mixed:
        raise DataError(f"merge_swarm_cells: cells of {scenario}/{preset} and {mixed}: expected one table's cells")
    dzs = sorted({r["dz_m"] for r in results}, reverse=True)
    seeds = sorted({r["seed"] for r in results})
    flown = {(r["row"], r["dz_m"], r["seed"]): r for r in results if r["row"] != COLLECT}
    missing = [(row.key, dz, s) for row in SWARM_ROWS for dz in dzs for s in seeds if (row.key, dz, s) not in flown]
    if missing:
        raise DataError(f"merge_swarm_cells: missing cells (row, dz_m, seed) {missing}")
    vehicles = next(iter(flown.values()))["vehicles"]
    rows = {}
    for row in SWARM_ROWS:
        columns = {}
        for dz in dzs:
            cells = [flown[(row.key, dz, s)] for s in seeds]
            columns[f"{dz:g}"] = {
                "rms_z_error_by_drone_m": {d: seed_stats([c["rms_z_error_by_drone_m"][d] for c in cells]) for d in vehicles},
                "worst_rms_z_error_m": seed_stats([c["worst_rms_z_error_m"] for c in cells]),
                "worst_drone": [c["worst_drone"] for c in cells],
                "min_separation_m": min(c["min_separation_m"] for c in cells),
                "step_time_median_s": float(np.median([c["step_time_median_s"] for c in cells])),
                "solver_failures": int(sum(c["solver_failures"] for c in cells)),
                "cells": [c["key"] for c in cells],
            }
        rows[row.key] = {"label": row.label, "controller": row.controller,
                         "force_model": "GP from the collect cell" if row.uses_gp else "none", "columns": columns}
    nominal = rows["linmpc"]["columns"]
    reduction = {key: {dz: 1.0 - col["worst_rms_z_error_m"]["mean"] / nominal[dz]["worst_rms_z_error_m"]["mean"]
                       for dz, col in row["columns"].items()} for key, row in rows.items() if key != "linmpc"}
    fits = [{"dz_m": r["dz_m"], "seed": r["seed"], "samples": r["samples"], "success": r["fit"]["success"],
             "components": r["fit"]["components"]} for r in results if r["row"] == COLLECT]
    return {"scenario": scenario, "preset": preset, "n_seeds": len(seeds), "seeds": seeds, "dz_m": dzs,
            "vehicles": vehicles, "min_separation_constraint_m": float(min_separation_constraint_m),
            "metric": "rms_z_error_m: RMS of each drone's z - z_ref over the scenario's metric window (m); worst: "
                      "the largest per flight; mean and sample std over seeds. Every drone flies the row's controller",
            "rows": rows, "worst_reduction_vs_nominal": reduction, "fits": sorted(fits, key=lambda f: (f["dz_m"], f["seed"])),
            "wall_time_s": float(sum(r["cell_wall_time_s"] for r in results))}


def _describe(cell: Cell, res: dict) -> str:
    what = (f"fit on {res['samples']} samples" if res["row"] == COLLECT else
            f"worst RMS z {res['worst_rms_z_error_m'] * 1e3:.2f} mm ({res['worst_drone']})")
    return f"{cell.name}: {what}, {res['cell_wall_time_s']:.0f} s"


def run_swarm_table(scenario: str, n_seeds: int, dz_m, preset: str, out_dir: Path,
                    options: SweepOptions = SweepOptions()) -> dict:
    """Run the grid as a sweep (a GP row after its collect cell; finished cells are reused) and
    merge it (see the module docstring)."""
    from lingp_mpc_ros.control import load_mpc_params
    from lingp_mpc_ros.planning import load_planner_params

    grid = swarm_cells(scenario, n_seeds, dz_m, preset, load_planner_params())
    results = run_sweep([c.sweep_cell() for c in grid], out_dir, options, label="lingp table", describe=_describe)
    return merge_swarm_cells([results[c.key] for c in grid], load_mpc_params().constraints.min_separation_m)


def _mm(stats: dict) -> str:
    return f"{stats['mean'] * 1e3:.2f} +- {stats['std'] * 1e3:.2f}"


def swarm_table_markdown(table: dict) -> str:
    """``table_<scenario>.md``: per dz column, one line per row (mm, mean +- std over seeds)."""
    vehicles = table["vehicles"]
    lines = [f"# Swarm table `{table['scenario']}`: preset `{table['preset']}`, {table['n_seeds']} seed(s)", "",
             "RMS z tracking error per drone (bottom up, vehicle type) and of the worst drone, mm, mean +- std over "
             "seeds; every drone flies the row's controller. Min separation: smallest over seeds "
             f"(constraint {table['min_separation_constraint_m']:g} m). Step time: median over every drone's steps.", ""]
    for dz in table["dz_m"]:
        col = f"{dz:g}"
        lines += [f"## dz = {col} m", "",
                  "| method | " + " | ".join(f"{d} ({t})" for d, t in vehicles.items())
                  + " | worst drone | vs nominal | min separation | step time (median) | solver failures |",
                  "|---" * (len(vehicles) + 6) + "|"]
        for key, row in table["rows"].items():
            c = row["columns"][col]
            cut = table["worst_reduction_vs_nominal"].get(key, {}).get(col)
            lines.append(f"| {row['label']} | " + " | ".join(_mm(c["rms_z_error_by_drone_m"][d]) for d in vehicles)
                         + f" | {_mm(c['worst_rms_z_error_m'])} | " + ("-" if cut is None else f"{-cut * 100:+.0f} %")
                         + f" | {c['min_separation_m']:.3f} m | {c['step_time_median_s'] * 1e3:.2f} ms"
                         + f" | {c['solver_failures']} |")
        lines.append("")
    failed = [f"seed {f['seed']} dz {f['dz_m']:g}" for f in table["fits"] if not f["success"]]
    if failed:
        lines += [f"GP fit did not converge for: {', '.join(failed)} (the rows flew the returned model).", ""]
    lines += [f"Cells' summed wall time {table['wall_time_s']:.0f} s.", ""]
    return "\n".join(lines)


def write_swarm_table(table: dict, out_dir: Path) -> dict[str, Path]:
    """Write table_<scenario>.md, .json and .png (z error of every drone, seed 0) into ``out_dir``."""
    from lingp_mpc_ros.experiments.table_plots import plot_swarm_tracking

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"table_{table['scenario']}"
    paths = {"md": out / f"{stem}.md", "json": out / f"{stem}.json", "plot": out / f"{stem}.png"}
    paths["md"].write_text(swarm_table_markdown(table), encoding="utf-8")
    paths["json"].write_text(json.dumps(table, indent=1), encoding="utf-8")
    dz = f"{table['dz_m'][0]:g}"
    traces = {row["label"]: dict(np.load(out / "cells" / row["columns"][dz]["cells"][0] / "trace.npz"))
              for row in table["rows"].values()}
    plot_swarm_tracking(traces, f"{table['scenario']}, preset {table['preset']}, dz = {dz} m, seed {table['seeds'][0]}",
                        paths["plot"])
    return paths
