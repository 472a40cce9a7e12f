"""The paper's Table I measured in our simulator (``lingp table``).

Per seed s:

1. two supervisor runs with the same episode budget and the same episode callable
   (:class:`~lingp_mpc_ros.experiments.episodes.PassThroughEpisode`): Algorithm 1 (``ucb``)
   and random sampling; after every episode the refitted model is evaluated on the swap at
   ``eval_dz_m`` (``bo_curve.png``; episode 0 is the nominal controller, no model);
2. for every dz column, the swap flown by each row's controller for the LOWER drone (the
   upper drone flies ``upper_controller`` in every row):

   =========================  ================  ==========================
   row                        controller        force model
   =========================  ================  ==========================
   LinMPC-LinGP+BO            ``linmpc_lingp``  BO run's final GP
   LinMPC-LinGP (random)      ``linmpc_lingp``  random run's final GP
   PID                        ``pid``           none
   MPC-LinGP                  ``mpc_lingp``     BO run's final GP
   MPC-FullGP                 ``mpc_fullgp``    BO run's final GP
   nominal LinMPC             ``linmpc``        none
   oracle LinMPC              ``oracle``        simulator's TRUE force (upper bound)
   =========================  ================  ==========================

Tracking metric (the table's number): RMS over the swap window (start of the exchange to the
end of the final hold) of the lower drone's z error z - z_ref, true positions at the control
rate, in m; mean +- sample std over seeds. Also recorded: the max |z error| and the mean |z
error| over the same window. Step time: median wall time of the lower drone's controller
step over every step of every flight of the row.

The runs and flights are sweep cells (:mod:`.table_cells`, :mod:`lingp_mpc_ros.sweep`): each
seeded by its own seed, cached under ``<out>/cells/``, run in this process or on Dask workers;
the numbers do not depend on the worker count (only the timing fields do: ``wall_time_s`` and
the step times).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Optional

import numpy as np

from lingp_mpc_ros.experiments.table_params import TableParams
from lingp_mpc_ros.sweep import Cell, SweepOptions, run_sweep
from lingp_mpc_ros.sweep.cell import cell_folder


@dataclasses.dataclass(frozen=True)
class RowSpec:
    """One row of Table I: key, label, the lower drone's controller, and whose GP it uses."""

    key: str
    label: str
    controller: str
    model_from: Optional[str]


ROWS = (
    RowSpec("linmpc_lingp_bo", "LinMPC-LinGP+BO", "linmpc_lingp", "ucb"),
    RowSpec("linmpc_lingp_random", "LinMPC-LinGP (random sampling)", "linmpc_lingp", "random"),
    RowSpec("pid", "PID", "pid", None),
    RowSpec("mpc_lingp", "MPC-LinGP", "mpc_lingp", "ucb"),
    RowSpec("mpc_fullgp", "MPC-FullGP", "mpc_fullgp", "ucb"),
    RowSpec("linmpc", "nominal LinMPC", "linmpc", None),
    RowSpec("oracle", "oracle LinMPC (true force; upper bound)", "oracle", None),
)

#: The paper's reported step times (s per control step), for the side-by-side table.
PAPER_STEP_TIME_S = {"linmpc_lingp_bo": 0.009, "mpc_lingp": 0.3, "mpc_fullgp": 0.87, "pid": 0.0002}


def seed_stats(values) -> dict:
    """Mean, sample std (0 for one seed) and the values over seeds, as plain floats."""
    v = np.asarray(values, dtype=float)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0, "values": v.tolist()}


@dataclasses.dataclass(frozen=True)
class CellResult:
    """One (row, dz) cell over seeds.

    Attributes
    ----------
    rms_z_m, max_abs_z_m, mean_abs_z_m
        Per seed (n_seeds,), m.
    step_time_median_s
        Median controller step time (s) of the lower drone over the cell's flights.
    solver_failures
        Summed over seeds (lower and upper drone).
    """

    rms_z_m: np.ndarray
    max_abs_z_m: np.ndarray
    mean_abs_z_m: np.ndarray
    step_time_median_s: float
    solver_failures: int

    def to_dict(self) -> dict:
        rms = seed_stats(self.rms_z_m)
        return {"mean": rms["mean"], "std": rms["std"], "n_seeds": int(self.rms_z_m.size), "values": rms["values"],
                "max_abs_z_error_m": seed_stats(self.max_abs_z_m), "mean_abs_z_error_m": seed_stats(self.mean_abs_z_m),
                "step_time_median_s": self.step_time_median_s, "solver_failures": self.solver_failures}


@dataclasses.dataclass(frozen=True)
class TableResult:
    """Everything ``lingp table`` writes.

    Attributes
    ----------
    params, preset
        What was run.
    cells
        ``cells[row_key][dz]`` -> :class:`CellResult`.
    step_time_median_s
        Per row: median lower-drone step time over all its flights (s).
    bo_runs
        ``bo_runs[strategy]`` -> one :class:`BoSummary` per seed.
    nominal_eval_m
        Per seed: the swap's RMS z error at ``eval_dz_m`` before any episode (no model).
    z_traces
        ``z_traces[dz][row_key]`` -> (t (K,), z (K,), z_ref (K,)) of the lower drone, seed 0.
    wall_time_s
        Total wall time (s).
    """

    params: TableParams
    preset: str
    cells: dict
    step_time_median_s: dict
    bo_runs: dict
    nominal_eval_m: np.ndarray
    z_traces: dict
    wall_time_s: float

    def to_dict(self) -> dict:
        rows = {}
        for spec in ROWS:
            rows[spec.key] = {
                "label": spec.label, "controller": spec.controller, "force_model": spec.model_from or "none",
                "step_time_median_s": self.step_time_median_s[spec.key],
                "paper_step_time_s": PAPER_STEP_TIME_S.get(spec.key),
                "columns": {f"{dz:g}": self.cells[spec.key][dz].to_dict() for dz in self.params.dz_m},
            }
        bo = {}
        for strategy, runs in self.bo_runs.items():
            bo[strategy] = [{"seed": s, "x_star_m": r.x_stars_m.tolist(), "tracking_cost_m2": r.tracking_costs.tolist(),
                             "eval_rms_z_error_m": [float(self.nominal_eval_m[s])] + r.eval_costs.tolist(),
                             "n_force_samples": r.n_force_samples.tolist(), "success": r.success}
                            for s, r in enumerate(runs)]
        return {"preset": self.preset, "n_seeds": self.params.n_seeds, "dz_m": list(self.params.dz_m),
                "n_episodes": self.params.n_episodes, "eval_dz_m": self.params.eval_dz_m,
                "upper_controller": self.params.upper_controller,
                "metric": "rms_z_error_m: RMS of the lower drone's z - z_ref over the swap window (m); "
                          "mean and sample std over seeds",
                "rows": rows, "bo_curve": bo, "wall_time_s": self.wall_time_s}


@dataclasses.dataclass(frozen=True)
class BoSummary:
    """What Table I keeps of one supervisor run (arrays over episodes)."""

    x_stars_m: np.ndarray
    tracking_costs: np.ndarray
    eval_costs: np.ndarray
    n_force_samples: np.ndarray
    success: bool

    @classmethod
    def from_cell(cls, result: dict) -> "BoSummary":
        return cls(np.array(result["x_star_m"]), np.array(result["tracking_cost_m2"]),
                   np.array(result["eval_rms_z_error_m"]), np.array(result["n_force_samples"]), bool(result["success"]))


def run_table(params: TableParams, preset: Optional[str] = None, out_dir: Path = Path("results"),
              options: SweepOptions = SweepOptions()) -> TableResult:
    """Measure Table I (see the module docstring) as a sweep (:mod:`.table_cells`): the cells'
    artefacts and cached results go to ``out_dir/cells/``; ``preset`` overrides ``params.preset``."""
    from lingp_mpc_ros.experiments.table_cells import table_cells

    preset = preset or params.preset
    t_start = time.perf_counter()
    sweep = table_cells(params, preset)
    results = run_sweep(sweep, out_dir, options, label="lingp table", describe=_describe)
    bo_runs: dict = {"ucb": [], "random": []}
    nominal_eval = []
    values = {spec.key: {dz: [] for dz in params.dz_m} for spec in ROWS}
    steps = {spec.key: {dz: [] for dz in params.dz_m} for spec in ROWS}
    failures = {spec.key: {dz: 0 for dz in params.dz_m} for spec in ROWS}
    traces: dict = {dz: {} for dz in params.dz_m}
    for cell in sweep:  # seed by seed: the lists over seeds are in seed order
        res = results[cell.key]
        if "strategy" in res:
            bo_runs[res["strategy"]].append(BoSummary.from_cell(res))
            continue
        if "row" not in res:
            nominal_eval.append(res["eval_rms_z_error_m"])
            continue
        row, dz = res["row"], next(d for d in params.dz_m if float(d) == res["dz_m"])
        values[row][dz].append((res["rms_z_error_m"], res["max_abs_z_error_m"], res["mean_abs_z_error_m"]))
        steps[row][dz].append(np.load(cell_folder(out_dir, cell.key) / "step_time_s.npy"))
        failures[row][dz] += res["solver_failures"]
        if cell.config["trace"]:
            trace = np.load(cell_folder(out_dir, cell.key) / "trace.npz")
            traces[dz][row] = (trace["t_s"], trace["z_m"], trace["z_ref_m"])
    cells = {}
    row_steps = {}
    for spec in ROWS:
        cells[spec.key] = {}
        for dz in params.dz_m:
            v = np.array(values[spec.key][dz])
            cells[spec.key][dz] = CellResult(v[:, 0], v[:, 1], v[:, 2], float(np.median(np.concatenate(steps[spec.key][dz]))),
                                             int(failures[spec.key][dz]))
        row_steps[spec.key] = float(np.median(np.concatenate([np.concatenate(steps[spec.key][dz]) for dz in params.dz_m])))
    return TableResult(params, preset, cells, row_steps, bo_runs, np.array(nominal_eval), traces,
                       time.perf_counter() - t_start)


def _describe(cell: Cell, res: dict) -> str:
    if "strategy" in res:
        return (f"seed {res['seed']}: {res['strategy']} {len(res['x_star_m'])} episodes, eval RMS z after the last "
                f"{res['eval_rms_z_error_m'][-1] * 1e3:.2f} mm")
    if "row" not in res:
        return f"seed {res['seed']}: nominal swap {res['eval_rms_z_error_m'] * 1e3:.2f} mm"
    note = " (no force model: flew nominal LinMPC)" if res["fallback_to_nominal"] else ""
    return f"seed {res['seed']}: dz = {res['dz_m']:g} m {res['row']} {res['rms_z_error_m'] * 1e3:.2f} mm RMS z{note}"


def table_markdown(result: TableResult) -> str:
    """``table1.md``: mean +- std (mm) per row and dz, and the median step time."""
    p = result.params
    head = "| method | " + " | ".join(f"dz = {dz:g} m" for dz in p.dz_m) + " | step time (median) |"
    sep = "|---" * (len(p.dz_m) + 2) + "|"
    lines = [f"# Table I (ours): preset `{result.preset}`, {p.n_seeds} seed(s), {p.n_episodes} episodes per BO run", "",
             "RMS z tracking error of the lower drone over the swap (mm, mean +- std over seeds).", "", head, sep]
    for spec in ROWS:
        cells = [f"{c.rms_z_m.mean() * 1e3:.2f} +- {(np.std(c.rms_z_m, ddof=1) if c.rms_z_m.size > 1 else 0.0) * 1e3:.2f}"
                 for c in (result.cells[spec.key][dz] for dz in p.dz_m)]
        lines.append(f"| {spec.label} | " + " | ".join(cells) + f" | {result.step_time_median_s[spec.key] * 1e3:.3f} ms |")
    lines += ["", "Max |z error| of the lower drone over the same window (mm, mean +- std over seeds).", "",
              head.replace(" step time (median) |", ""), "|---" * (len(p.dz_m) + 1) + "|"]
    for spec in ROWS:
        cells = []
        for dz in p.dz_m:
            v = result.cells[spec.key][dz].max_abs_z_m
            cells.append(f"{v.mean() * 1e3:.2f} +- {(np.std(v, ddof=1) if v.size > 1 else 0.0) * 1e3:.2f}")
        lines.append(f"| {spec.label} | " + " | ".join(cells) + " |")
    lines += ["", f"Wall time {result.wall_time_s:.0f} s.", ""]
    return "\n".join(lines)


def write_table(result: TableResult, out_dir: Path) -> dict[str, Path]:
    """Write table1.md, table1.json, tracking.png and bo_curve.png into ``out_dir``."""
    from lingp_mpc_ros.experiments.table_plots import plot_bo_curve, plot_tracking

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "table1.md", "json": out / "table1.json", "tracking": out / "tracking.png",
             "bo_curve": out / "bo_curve.png"}
    paths["md"].write_text(table_markdown(result), encoding="utf-8")
    paths["json"].write_text(json.dumps(result.to_dict(), indent=1), encoding="utf-8")
    plot_tracking(result, paths["tracking"])
    plot_bo_curve(result, paths["bo_curve"])
    return paths
