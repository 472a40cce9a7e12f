"""``lingp collect [--scenario NAME]``: the data-collection flight -> DIR/collect.mcap.

Fit the force model from it with ``lingp gp fit --data DIR/collect.mcap --out model.npz``.
"""

from __future__ import annotations

import json


def _run(args) -> int:
    from pathlib import Path

    from lingp_mpc_ros.experiments.collect import fly_collection

    result = fly_collection(Path(args.out), args.preset, args.seed, scenario=args.scenario)
    m = result.metrics
    print(json.dumps({"bag": str(result.bag_path), "scenario": args.scenario, "preset": args.preset, "seed": int(args.seed),
                      "duration_s": m.duration_s, "min_separation_m": m.min_separation_m,
                      "solver_failures": m.solver_failures, "wall_time_s": m.wall_time_s}))
    return 0


def register(subparsers) -> None:
    from lingp_mpc_ros.planning.scenarios import SCENARIOS

    parser = subparsers.add_parser("collect", help="fly the data-collection flight in-process, write DIR/collect.mcap")
    parser.add_argument("--scenario", choices=SCENARIOS, default="swap",
                        help="swap: the sweeps over a hovering drone; a swarm scenario: that scenario, nominal LinMPC")
    parser.add_argument("--preset", choices=("paper", "realistic"), default="realistic", help="simulator downwash preset")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (collect.mcap goes there)")
    parser.set_defaults(func=_run)
