"""``lingp demo``: the whole ROS graph as separate processes, a mission, and its report.

Graph (:func:`lingp_mpc_ros.graph.swap_graph`): ``recorder`` (everything to
``runs/<timestamp>/run.mcap``), ``sim_bridge`` (lockstep), ``gp_force_estimator``,
``linearizer``, one ``mpc_controller`` per drone (the lower drone LinMPC, the upper one the
onboard PID on its setpoints) and ``mission``, which
flies a data-collection phase, has the GP fitted, then the swap at ``--dz`` without and
with the GP. The bridge, the linearizer and the controllers share one process as
params/layout.yaml says (``containers: {}`` there: one process per node). Prints the
summary table and writes ``z_tracking.png`` next to the bag.
"""

from __future__ import annotations

import argparse
import os
import time
from datetime import datetime, timezone
from pathlib import Path

from lingp_mpc_ros.errors import LingpError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("demo", help="the main job: collect, fit the GP, fly the swap with and without it")
    parser.add_argument("--preset", choices=["paper", "realistic"], default="realistic", help="downwash model of the simulator")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dz", type=float, default=None, help="height difference of the swap [m] (default: params/planner.yaml swap.dz_m)")
    parser.add_argument("--out", default="runs", help="parent folder of the run folder")
    parser.add_argument("--timeout", type=float, default=170.0, help="wall-clock limit of the mission [s]")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lingp_mpc_ros.roles.fly_params import load_fly_params
    from lingp_mpc_ros.experiments.graph_report import phase_reports, plot_z_tracking, summary_table
    from lingp_mpc_ros.graph import process_args, swap_graph
    from lingp_mpc_ros.launcher import Launcher, group_into_processes, process_layout
    from lingp_mpc_ros.params import params_dir
    from lingp_mpc_ros.planning import load_planner_params

    fly = load_fly_params()
    dz_m = load_planner_params().swap.dz_m if args.dz is None else args.dz
    lower, upper = fly.lower_drone, fly.upper_drone
    run_dir = Path(args.out) / datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    bag = run_dir / "run.mcap"
    env = {}
    if "ROS_DOMAIN_ID" not in os.environ:
        env["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)  # keep concurrent demos apart
    started = time.monotonic()
    print(f"lingp demo: run folder {run_dir} (logs in {run_dir / 'logs'})", flush=True)
    nodes = process_args(swap_graph(str(bag), lower, upper, args.preset, args.seed, dz_m), params_dir())
    mission_exe, mission_args = nodes.pop("mission")
    with Launcher(run_dir / "logs", env) as launch:
        # params/layout.yaml: the lockstep's nodes share one process by default.
        for name, (exe, node_args) in group_into_processes(nodes, process_layout()).items():
            launch.start(name, exe, *node_args)
        mission = launch.start("mission", mission_exe, *mission_args)
        code = launch.wait(mission, args.timeout)
        if code != 0:
            raise LingpError(f"the mission failed (exit code {code}); see {mission.log_path}")
    reports = phase_reports(bag, lower)
    print(summary_table(reports))
    png = plot_z_tracking(reports, run_dir / "z_tracking.png", f"swap at dz = {dz_m} m, preset {args.preset}, seed {args.seed}")
    print(f"bag: {bag}\nplot: {png}\nwall time: {time.monotonic() - started:.1f} s")
    return 0
