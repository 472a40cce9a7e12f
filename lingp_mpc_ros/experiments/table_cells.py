"""Table I as sweep cells (:mod:`lingp_mpc_ros.sweep`): what one seed's runs and flights are.

Per seed: the two supervisor runs (``ucb``, ``random``), each writing its final GP as
``model.npz``; the nominal evaluation (the swap at ``eval_dz_m``, no model); per (dz, row) the
swap flown by the row's controller for the lower drone. A GP row's flight needs the run whose
GP it reads; every other cell needs nothing, so on two workers it runs alongside the
supervisor runs. Every cell is seeded by its config's seed only.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np

from lingp_mpc_ros.sweep import Cell
from lingp_mpc_ros.sweep.cell import cell_folder, params_fingerprint

MODEL_FILE = "model.npz"

#: The parameter files a flight or nominal evaluation cell reads (the rest of its settings are in
#: its config); its key fingerprints these only. tests/sweep checks them against what it opens.
FLIGHT_READS = ("fly.yaml", "mpc.yaml", "nmpc.yaml", "planner.yaml", "sim.yaml", "timing.yaml", "vehicles.yaml")
#: The parameter files a supervisor run reads: a flight's and the BO's and GP fit's own.
BO_READS = FLIGHT_READS + ("bo.yaml", "gp.yaml")


def _bo_config(params, preset: str, seed: int, files: dict) -> dict:
    return {"preset": preset, "seed": int(seed), "n_episodes": int(params.n_episodes),
            "eval_dz_m": float(params.eval_dz_m), "episode": dataclasses.asdict(params.episode), "params": files}


def table_cells(params, preset: str) -> list[Cell]:
    """The cells of Table I in dependency order: per seed the supervisor runs, the nominal
    evaluation, the flights (a GP row's flight needs the run it reads)."""
    from lingp_mpc_ros.experiments.table import ROWS

    flight_files, bo_files = params_fingerprint(FLIGHT_READS), params_fingerprint(BO_READS)
    cells = []
    for seed in range(params.n_seeds):
        base = _bo_config(params, preset, seed, bo_files)
        bo = {s: Cell(f"{__name__}:bo_cell", {**base, "strategy": s}, f"seed{seed}_{s}") for s in ("ucb", "random")}
        cells += list(bo.values())
        nominal = {"preset": preset, "seed": int(seed), "eval_dz_m": float(params.eval_dz_m), "params": flight_files}
        cells.append(Cell(f"{__name__}:nominal_eval_cell", nominal, f"seed{seed}_nominal_eval"))
        for dz in params.dz_m:
            for spec in ROWS:
                model = bo[spec.model_from].key if spec.model_from else None
                config = {"preset": preset, "seed": int(seed), "dz_m": float(dz), "row": spec.key,
                          "controller": spec.controller, "upper_controller": params.upper_controller,
                          "model_cell": model, "trace": seed == 0, "params": flight_files}
                cells.append(Cell(f"{__name__}:flight_cell", config, f"seed{seed}_dz{dz:g}_{spec.key}",
                                  needs=(model,) if model else ()))
    return cells


def nominal_eval_cell(config: dict, folder: Path, out_dir: Path) -> dict:
    """The swap's RMS z error at ``eval_dz_m`` with no force model (episode 0 of the BO curve)."""
    from lingp_mpc_ros.experiments.episodes import SwapEvaluation
    from lingp_mpc_ros.planning import load_planner_params
    from lingp_mpc_ros.roles.fly_params import load_fly_params

    rms = SwapEvaluation(config["preset"], config["seed"], config["eval_dz_m"], load_fly_params(),
                         load_planner_params())(None)
    return {"seed": config["seed"], "eval_rms_z_error_m": float(rms)}


def bo_cell(config: dict, folder: Path, out_dir: Path) -> dict:
    """One supervisor run (``strategy`` ucb or random); its final GP -> ``model.npz``."""
    from lingp_mpc_ros.bo import BoSupervisor, load_bo_params, run_episodes
    from lingp_mpc_ros.experiments.episodes import EpisodeParams, PassThroughEpisode, SwapEvaluation
    from lingp_mpc_ros.planning import load_planner_params
    from lingp_mpc_ros.roles.fly_params import load_fly_params

    fly, planner = load_fly_params(), load_planner_params()
    seed, preset = config["seed"], config["preset"]
    sup = BoSupervisor(dataclasses.replace(load_bo_params(), strategy=config["strategy"], seed=seed,
                                           n_episodes=config["n_episodes"]))
    episode = PassThroughEpisode(preset, seed, EpisodeParams(**config["episode"]), fly, planner)
    evaluate = SwapEvaluation(preset, seed, config["eval_dz_m"], fly, planner)
    with warnings.catch_warnings():
        # GP optimizer non-convergence is reported per episode (force_fit_success), not as a flood.
        warnings.simplefilter("ignore", RuntimeWarning)
        result = run_episodes(sup, episode, evaluate=evaluate)
    if result.force_model is not None:
        result.force_model.save(folder / MODEL_FILE)
    return {"seed": seed, "strategy": config["strategy"], "x_star_m": result.x_stars_m.tolist(),
            "tracking_cost_m2": result.tracking_costs.tolist(), "eval_rms_z_error_m": result.eval_costs.tolist(),
            "n_force_samples": result.n_force_samples.tolist(), "success": bool(result.success),
            "model": MODEL_FILE if result.force_model is not None else None}


def _model(config: dict, out_dir: Path):
    from lingp_mpc_ros.gp.model import GPModel

    if config["model_cell"] is None:
        return None
    path = cell_folder(out_dir, config["model_cell"]) / MODEL_FILE
    return GPModel.load(path) if path.is_file() else None


def flight_cell(config: dict, folder: Path, out_dir: Path) -> dict:
    """The swap at ``dz_m`` with the row's controller for the lower drone: its z-error metrics;
    the lower drone's step times -> ``step_time_s.npy``, its z trace -> ``trace.npz`` (``trace``)."""
    from lingp_mpc_ros.experiments.plans import swap_plan
    from lingp_mpc_ros.experiments.runner import run_flight
    from lingp_mpc_ros.planning import load_planner_params
    from lingp_mpc_ros.roles.fly_params import load_fly_params

    fly = load_fly_params()
    model = _model(config, out_dir)
    controller = config["controller"]
    fallback = model is None and config["model_cell"] is not None
    if fallback:
        controller = "linmpc"  # no GP could be fitted: the row falls back to nominal, and says so
    plan = swap_plan(load_planner_params(), config["dz_m"], fly.lower_drone, fly.upper_drone)
    res = run_flight(plan, controller, config["preset"], config["seed"], gp_model=model, fly=fly,
                     upper_controller=config["upper_controller"])
    log = res.log
    j = log.names.index(fly.lower_drone)
    sel = (log.t_s >= plan.metric_window_s[0] - 1e-9) & (log.t_s <= plan.metric_window_s[1] + 1e-9)
    ez = log.position_m[sel, j, 2] - log.reference_m[sel, j, 2]
    np.save(folder / "step_time_s.npy", log.step_time_s[:, j])
    if config["trace"]:
        np.savez(folder / "trace.npz", t_s=log.t_s, z_m=log.position_m[:, j, 2], z_ref_m=log.reference_m[:, j, 2])
    return {"seed": config["seed"], "dz_m": config["dz_m"], "row": config["row"], "flown_controller": controller,
            "fallback_to_nominal": fallback, "rms_z_error_m": float(np.sqrt(np.mean(ez**2))),
            "max_abs_z_error_m": float(np.max(np.abs(ez))), "mean_abs_z_error_m": float(np.mean(np.abs(ez))),
            "solver_failures": int(res.metrics.solver_failures)}

