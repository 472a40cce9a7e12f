"""``lingp fly``: one scenario (the pair swap by default) in the in-process closed loop, logged to
MCAP like the ROS graph.

Tracking metric: ``rms_z_error_m`` is the RMS of the LOWER drone's z error (true z minus
reference z) over the swap, from the start of the exchange to the end of the final hold,
sampled at the control rate (see :class:`lingp_mpc_ros.experiments.metrics.FlightMetrics`);
``rms_z_error_by_drone_m`` has every drone's and ``worst_rms_z_error_m`` the worst one's.
"""

from __future__ import annotations

import json
import time

_ORDER = ("rms_z_error_m", "worst_rms_z_error_m", "max_abs_z_error_m", "mean_pos_error_m", "step_time_median_s", "step_time_p95_s",
          "solver_failures", "lqr_fallbacks", "nominal_fallbacks", "hold_steps", "min_separation_m",
          "max_tilt_rad", "real_time_factor")


def _run(args) -> int:
    from pathlib import Path

    from lingp_mpc_ros.roles.fly_params import load_fly_params
    from lingp_mpc_ros.experiments.plans import scenario_plan
    from lingp_mpc_ros.experiments.runner import run_flight
    from lingp_mpc_ros.gp.swarm_model import SwarmForceModel
    from lingp_mpc_ros.planning import load_planner_params
    from lingp_mpc_ros.planning.scenarios import scenario_dz_m

    fly = load_fly_params()
    planner = load_planner_params()
    plan = scenario_plan(args.scenario, planner, args.dz, fly.lower_drone, fly.upper_drone)
    dz_m = scenario_dz_m(args.scenario, planner) if args.dz is None else args.dz
    model = SwarmForceModel.load(args.gp) if args.gp else None
    out = Path(args.out) if args.out else Path("runs") / time.strftime("fly-%Y%m%d-%H%M%S")
    bag = out / "fly.mcap"
    result = run_flight(plan, args.controller, args.preset, args.seed, gp_model=model, bag_path=bag, fly=fly,
                        linmpc_factory=_linmpc_factory(args.backend))
    summary = {"controller": args.controller, "preset": args.preset, "dz_m": float(dz_m), "seed": int(args.seed),
               "gp": args.gp, "backend": args.backend, "bag": str(bag), **result.metrics.to_dict(), "scenario": args.scenario}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"lingp fly: {args.scenario}, {args.controller} on preset {args.preset}, dz = {dz_m} m, seed {args.seed}; "
              f"log {bag}")
        for key in _ORDER:
            value = summary[key]
            print(f"  {key:<20} {value:.6g}" if isinstance(value, float) else f"  {key:<20} {value}")
    return 0


def _linmpc_factory(backend):
    """The LinMPC constructor for ``--backend`` (None: params/mpc.yaml's backend)."""
    if backend is None:
        return None
    if backend == "c":
        from lingp_mpc_ros.onchip.host import CLinMpcController

        return lambda drone, params: CLinMpcController(params)
    from lingp_mpc_ros.control import LinMpcController

    return lambda drone, params: LinMpcController(params, backend=backend)


def register(subparsers) -> None:
    from lingp_mpc_ros.planning.scenarios import SCENARIOS

    parser = subparsers.add_parser("fly", help="fly a scenario in-process (simulator + controllers), log MCAP, print metrics")
    parser.add_argument("--controller", choices=("pid", "linmpc", "linmpc_lingp"), default="linmpc")
    parser.add_argument("--scenario", choices=SCENARIOS, default="swap",
                        help="swap (the paper's pair), swap_sss, swap_sls, k_over_one (params/planner.yaml scenarios)")
    parser.add_argument("--dz", type=float, default=None,
                        help="height difference of the swap, or height step of a swarm scenario "
                             "(m; default: params/planner.yaml)")
    parser.add_argument("--preset", choices=("paper", "realistic"), default="realistic", help="simulator downwash preset")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gp", default=None, metavar="MODEL.npz", help="GP force model (required for linmpc_lingp)")
    parser.add_argument("--backend", choices=("admm", "osqp", "c"), default=None,
                        help="QP solver of the LinMPC controllers: admm, osqp, or c (the exported C step built for "
                             "the host, `lingp export c`); default: params/mpc.yaml's backend")
    parser.add_argument("--json", action="store_true", help="print one JSON object with the metrics")
    parser.add_argument("--out", default=None, metavar="DIR", help="output directory for fly.mcap (default runs/fly-<time>)")
    parser.set_defaults(func=_run)
