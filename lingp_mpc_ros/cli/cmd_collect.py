"""``lingp collect [--scenario NAME]``: the data-collection flights -> DIR/collect.mcap (and, for a
scenario of mixed vehicle types, one pair-sweep bag per ordered type pair).

Fit the force model with ``lingp gp fit --flight BAG --flight BAG ... --out model.npz``, one
``--flight`` per bag the JSON lists (``--data DIR/collect.mcap`` for a single bag).
"""

from __future__ import annotations

import json

#: Wall time (s) between two progress lines when stderr is not a terminal.
PLAIN_PERIOD_S = 10.0


def _run(args) -> int:
    from pathlib import Path

    from lingp_mpc_ros.experiments.collect import fly_collection
    from lingp_mpc_ros.progress import Progress

    progress = Progress(0, "lingp collect", plain_period_s=PLAIN_PERIOD_S)  # on stderr: stdout is the JSON
    results = fly_collection(Path(args.out), args.preset, args.seed, scenario=args.scenario, progress=progress)
    metrics = [r.metrics for r in results.values()]
    print(json.dumps({"bag": str(next(iter(results))), "bags": [str(b) for b in results], "scenario": args.scenario,
                      "preset": args.preset, "seed": int(args.seed),
                      "duration_s": sum(m.duration_s for m in metrics),
                      "min_separation_m": min(m.min_separation_m for m in metrics),
                      "solver_failures": sum(m.solver_failures for m in metrics),
                      "wall_time_s": sum(m.wall_time_s for m in metrics)}))
    return 0


def register(subparsers) -> None:
    from lingp_mpc_ros.planning.scenarios import SCENARIOS

    parser = subparsers.add_parser("collect", help="fly the data-collection flights in-process, write DIR/collect*.mcap")
    parser.add_argument("--scenario", choices=SCENARIOS, default="swap",
                        help="swap: the sweeps over a hovering drone; a swarm scenario: that scenario (plus pair "
                             "sweeps per ordered vehicle-type pair if it mixes types), nominal LinMPC")
    parser.add_argument("--preset", choices=("paper", "realistic"), default="realistic", help="simulator downwash preset")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (collect.mcap goes there)")
    parser.set_defaults(func=_run)
