"""``lingp demo``: the whole ROS graph as separate processes, a mission, and its report.

Graph (:func:`lingp_mpc_ros.graph.swarm_graph`): ``recorder`` (everything to
``runs/<timestamp>/run.mcap``), ``sim_bridge`` (lockstep), ``gp_force_estimator``,
``linearizer``, one ``mpc_controller`` per drone and ``mission``, which flies a
data-collection phase, has the GP fitted, then the swap without and with the GP. Without
``--scenario`` (the pair ``swap``): the lower drone flies LinMPC, the upper one the onboard
PID on its setpoints, the collection is the sweeps of params/fly.yaml, the swap is at
``--dz``. With ``--scenario swap_sss`` (or ``swap_sls``, ``k_over_one``): every drone of the
scenario flies LinMPC with every other one as a neighbour, the collection is the scenario
flown with nominal LinMPC (see the mission node), and the summary has every drone and the
worst one per phase. The bridge, the linearizer and the controllers share one process as
params/layout.yaml says (``containers: {}`` there: one process per node). Prints the summary
table and writes ``z_tracking.png`` (the lower drone; a swarm: the worst drone of the last swap)
next to the bag.
"""

from __future__ import annotations

import argparse
import os
import re
import time
from datetime import datetime, timezone
from pathlib import Path

from lingp_mpc_ros.errors import LingpError

#: The mission node's log lines that mark its progress (nodes/mission.py): a phase starts, the
#: GP refit after a collection ends (with a model or without), the mission ends.
MISSION_EVENT = re.compile(r"\]: (phase \S+ with .*|GP model version .*|GP refit failed.*|/gp/refit is not available.*"
                           r"|mission done .*)$")


def register(subparsers: argparse._SubParsersAction) -> None:
    from lingp_mpc_ros.planning.scenarios import SCENARIOS

    parser = subparsers.add_parser("demo", help="the main job: collect, fit the GP, fly the swap with and without it")
    parser.add_argument("--scenario", choices=SCENARIOS, default="swap",
                        help="the pair swap (default) or a swarm scenario of params/planner.yaml")
    parser.add_argument("--preset", choices=["paper", "realistic"], default="realistic", help="downwash model of the simulator")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--interface", choices=["native", "crazyswarm2"], default="native",
                        help="what the graph speaks to the drones: our topics, or Crazyswarm2's and the mocap's (README 'On real Crazyflies')")
    parser.add_argument("--dz", type=float, default=None,
                        help="height step of the scenario [m] (default: params/planner.yaml swap.dz_m or scenarios.<name>.dz_m)")
    parser.add_argument("--out", default="runs", help="parent folder of the run folder")
    parser.add_argument("--timeout", type=float, default=170.0, help="wall-clock limit of the mission [s]")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lingp_mpc_ros.experiments.graph_report import phase_reports, plot_z_tracking, summary_table
    from lingp_mpc_ros.graph import process_args, swarm_graph
    from lingp_mpc_ros.launcher import Launcher, group_into_processes, process_layout
    from lingp_mpc_ros.params import params_dir
    from lingp_mpc_ros.planning import load_planner_params
    from lingp_mpc_ros.planning.scenarios import scenario_dz_m
    from lingp_mpc_ros.progress import Progress

    dz_m = scenario_dz_m(args.scenario, load_planner_params()) if args.dz is None else args.dz
    run_dir = Path(args.out) / datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    bag = run_dir / "run.mcap"
    env = {}
    if "ROS_DOMAIN_ID" not in os.environ:
        env["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)  # keep concurrent demos apart
    started = time.monotonic()
    print(f"lingp demo: run folder {run_dir} (logs in {run_dir / 'logs'})", flush=True)
    graph = swarm_graph(str(bag), args.scenario, args.preset, args.seed, dz_m, interface=args.interface)
    drones = list(graph["sim_bridge"].params["lockstep_drones"])
    nodes = process_args(graph, params_dir())
    mission_exe, mission_args = nodes.pop("mission")
    with Launcher(run_dir / "logs", env) as launch:
        # params/layout.yaml: the lockstep's nodes share one process by default.
        for name, (exe, node_args) in group_into_processes(nodes, process_layout()).items():
            launch.start(name, exe, *node_args)
        mission = launch.start("mission", mission_exe, *mission_args)
        progress = Progress(mission_steps(graph["mission"].params), "lingp demo")
        mission_log = MissionLog(mission.log_path, progress)
        try:
            code = launch.wait(mission, args.timeout, mission_log.poll)
        except KeyboardInterrupt:
            mission_log.poll()  # the progress shows what the mission did up to the Ctrl-C
            raise
        if code != 0:
            raise LingpError(f"the mission failed (exit code {code}); see {mission.log_path}")
    title = f"{args.scenario} at dz = {dz_m} m, preset {args.preset}, seed {args.seed}"
    if args.scenario == "swap":
        plotted = drones[0]
        reports = phase_reports(bag, plotted)
        print(summary_table(reports))
    else:
        by_drone = {d: phase_reports(bag, d) for d in drones}
        for d, drone_reports in by_drone.items():
            print(f"{d}:\n{summary_table(drone_reports)}")
        worst = worst_drone_reports(by_drone)
        print("worst drone per phase:\n" + "\n".join(f"{name:<14} {d:<6} RMS z error {rms * 100:.2f} cm"
                                                     for name, d, rms in worst))
        plotted = worst[-1][1]
        reports = by_drone[plotted]
    png = plot_z_tracking(reports, run_dir / "z_tracking.png", title, plotted)
    print(f"bag: {bag}\nplot: {png}\nwall time: {time.monotonic() - started:.1f} s")
    return 0


def worst_drone_reports(by_drone: dict) -> list[tuple[str, str, float]]:
    """(phase name, the drone with the largest RMS z error in it, that error in m) per phase, in order."""
    names = [r.name for r in next(iter(by_drone.values()))]
    out = []
    for name in names:
        rms = {d: next(r.rms_z_error_m for r in reports if r.name == name)
               for d, reports in by_drone.items() if any(r.name == name for r in reports)}
        drone = max(rms, key=rms.get)
        out.append((name, drone, rms[drone]))
    return out


def mission_steps(mission_params) -> int:
    """How many :data:`MISSION_EVENT` lines the mission logs: one per phase, one per refit, its end.

    ``mission_params``: the mission's parameters set on top of params/nodes.yaml's."""
    from lingp_mpc_ros.params import node_params

    params = {**node_params("nodes.yaml", "mission"), **mission_params}
    kinds = [str(p).split(":")[0] for p in params["phases"]]
    refits = kinds.count("collect") if params["refit_after_collect"] else 0
    return len(kinds) + refits + 1


class MissionLog:
    """Follows the mission node's log file; each :data:`MISSION_EVENT` line advances ``progress``."""

    def __init__(self, path: Path, progress) -> None:
        self.path = Path(path)
        self.progress = progress
        self._offset = 0

    def poll(self) -> None:
        """Handle the complete lines written since the last poll."""
        try:
            with self.path.open("rb") as log:
                log.seek(self._offset)
                chunk = log.read()
        except FileNotFoundError:
            return
        complete = chunk[:chunk.rfind(b"\n") + 1]
        self._offset += len(complete)
        for line in complete.decode(errors="replace").splitlines():
            event = MISSION_EVENT.search(line)
            if event:
                self.progress.advance(event.group(1))
