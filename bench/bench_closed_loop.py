"""Real-time factor of the in-process closed loop per controller, against a baseline in the same run.

Baseline: the simulator stepping with the onboard PID flying the same swap, and nothing else
(no bag, no linearizer, no converters). Each controller then flies the full loop
(converters, linearizer at 10 Hz, controllers) with and without recording the MCAP log.
Best of ``--repeats`` per configuration (other processes share this machine).

    .venv/bin/python bench/bench_closed_loop.py [--repeats 3] [--preset realistic] [--gp model.npz]

Without ``--gp``, a collection flight is flown and fitted first (not timed).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np


def _baseline(plan, preset: str, seed: int) -> float:
    """Wall time (s) of the bare simulator flying ``plan`` with the onboard PID."""
    from sim_bridge.commands import SetpointCommand
    from sim_bridge.config import load_sim_config
    from sim_bridge.swarm_sim import Scenario, SwarmSim

    from lingp_mpc_ros.experiments.runner import sim_overrides

    cfg = load_sim_config(overrides=sim_overrides(preset))
    with SwarmSim(cfg) as sim:
        start = {d: tuple(plan.tracks[d].at(0.0)[0, 0:3]) for d in cfg.drone_names}
        sim.reset(Scenario(start_position_m=start, hover_start=True), seed=seed)
        dt = cfg.control_dt_s
        steps = int(round(plan.duration_s / dt))
        t0 = time.perf_counter()
        for k in range(steps):
            cmds = {}
            for d in cfg.drone_names:
                row = plan.tracks[d].at(k * dt)[0]
                cmds[d] = SetpointCommand(row[0:3], row[3:6], float(row[9]))
            sim.step(cmds)
        return time.perf_counter() - t0


def main() -> None:
    from lingp_mpc_ros.experiments.collect import fit_from_bag, fly_collection
    from lingp_mpc_ros.roles.fly_params import load_fly_params
    from lingp_mpc_ros.experiments.plans import swap_plan
    from lingp_mpc_ros.experiments.runner import run_flight
    from lingp_mpc_ros.gp.model import GPModel
    from lingp_mpc_ros.planning import load_planner_params
    from lingp_mpc_ros.timing import load_timing

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--preset", default="realistic")
    ap.add_argument("--gp", default=None)
    args = ap.parse_args()

    fly = load_fly_params()
    planner = load_planner_params()
    plan = swap_plan(planner, planner.swap.dz_m, fly.lower_drone, fly.upper_drone)
    with tempfile.TemporaryDirectory() as tmp:
        if args.gp:
            model = GPModel.load(args.gp)
        else:
            fly_collection(Path(tmp), args.preset, 0)
            model = fit_from_bag(Path(tmp) / "collect.mcap")[0].model
        base = min(_baseline(plan, args.preset, 0) for _ in range(args.repeats))
        rows = [{"config": "baseline: sim + onboard PID only", "wall_s": base, "rtf": plan.duration_s / base,
                 "vs_baseline": 1.0}]
        for controller in ("pid", "linmpc", "linmpc_lingp"):
            for record in (False, True):
                walls, steps = [], []
                for r in range(args.repeats):
                    bag = Path(tmp) / f"{controller}_{r}.mcap" if record else None
                    res = run_flight(plan, controller, args.preset, 0, gp_model=model, bag_path=bag, fly=fly)
                    walls.append(res.metrics.wall_time_s)
                    steps.append(res.metrics.step_time_median_s)
                wall = min(walls)
                rows.append({"config": f"{controller}{' + MCAP' if record else ''}", "wall_s": wall,
                             "rtf": plan.duration_s / wall, "vs_baseline": wall / base,
                             "step_median_s": float(np.min(steps))})
    timing = load_timing()
    print(f"swap of {plan.duration_s:.1f} s sim time, 2 drones, physics {timing.physics_rate_hz:g} Hz, "
          f"control {timing.control_rate_hz:g} Hz, best of {args.repeats}")
    print(f"{'config':<36} {'wall [s]':>9} {'RTF':>7} {'x baseline':>11} {'ctl step median':>16}")
    for r in rows:
        step = f"{r['step_median_s'] * 1e3:.3f} ms" if "step_median_s" in r else ""
        print(f"{r['config']:<36} {r['wall_s']:>9.3f} {r['rtf']:>7.2f} {r['vs_baseline']:>11.2f} {step:>16}")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
