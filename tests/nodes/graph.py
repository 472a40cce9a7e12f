"""Start the whole node graph for a node-level test: the demo's graph (lingp_mpc_ros.graph) with a
short swap (the pair's, or a swarm scenario's) from a fitted model, on the test's private domain
(tests/harness.py)."""

from __future__ import annotations

from pathlib import Path

import yaml

from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.experiments.mission import Phase, schedule
from lingp_mpc_ros.experiments.plans import FlightPlan, scenario_plan, swap_plan
from lingp_mpc_ros.graph import controller_role, process_args, swarm_graph
from lingp_mpc_ros.launcher import group_into_processes, process_layout, process_of
from lingp_mpc_ros.params import load_yaml, params_dir
from lingp_mpc_ros.planning import load_planner_params

FLY = load_fly_params()
PLANNER = load_planner_params()
LOWER, UPPER = FLY.lower_drone, FLY.upper_drone
DZ_M = 0.3
LEAD_S = 0.5
TRANSITION_S = 1.0


def swap_start_sim_config(tmp_path: Path) -> Path:
    """params/sim.yaml with the drones placed at the swap's start (the in-process runner's start)."""
    data = load_yaml(params_dir() / "sim.yaml")
    plan = swap_plan(PLANNER, DZ_M, LOWER, UPPER)
    for drone, track in plan.tracks.items():
        data["/sim_bridge"]["ros__parameters"]["drones"][drone]["start_position_m"] = [float(v) for v in track.points[0, 0:3]]
    path = tmp_path / "sim_swap_start.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def mission_plan(scenario: str = "swap") -> FlightPlan:
    """The flight the mission node flies with these settings, as an in-process FlightPlan."""
    plan = swap_plan(PLANNER, DZ_M, LOWER, UPPER) if scenario == "swap" else scenario_plan(scenario, PLANNER)
    start = {d: track.points[0, 0:3] for d, track in plan.tracks.items()}
    sched = schedule(Phase("swap", "linmpc_lingp"), plan, start, LEAD_S, TRANSITION_S, PLANNER.control_period_s)
    return FlightPlan(scenario, sched.tracks, sched.t_end_s, sched.metric_window_s, plan.vehicles)


#: Wall-time waits (s) no machine, however busy, runs into: with these every tick waits for its
#: inputs, so the flight is a pure function of the seed (the bridge's lockstep timeout outlasts
#: the controllers' waits so that a slow controller is waited for, not stepped past).
PATIENT_WAITS = {"lingp_wait_s": 30.0, "neighbour_wait_s": 30.0, "lockstep_timeout_s": 60.0}


def start_graph(ros_graph, tmp_path: Path, model: Path, bag: Path, seed: int = 0,
                layout: dict[str, tuple[str, ...]] | None = None, waits: dict[str, float] | None = None,
                scenario: str = "swap"):
    """All processes of one swap flight of ``scenario`` with LinMPC-LinGP from a fitted model,
    grouped as ``layout`` says (default: params/layout.yaml; ``{}``: one process per node);
    returns them by process name (:func:`~lingp_mpc_ros.launcher.process_of` finds a role's).

    ``waits`` (e.g. :data:`PATIENT_WAITS`) replaces the params files' wall-time waits
    (``lingp_wait_s``, ``neighbour_wait_s`` of every controller, the bridge's ``lockstep_timeout_s``).
    The drones start at the flight's start (a swarm scenario's bridge places them there itself).
    """
    waits = dict(waits or {})
    controller_waits = {k: waits[k] for k in ("lingp_wait_s", "neighbour_wait_s") if k in waits}
    bridge = {k: waits[k] for k in ("lockstep_timeout_s",) if k in waits}
    drones = list(mission_plan(scenario).tracks)
    flown = [LOWER] if scenario == "swap" else drones  # the pair's upper drone keeps the onboard PID
    if scenario == "swap":
        bridge["sim_config"] = str(swap_start_sim_config(tmp_path))
    graph = swarm_graph(str(bag), scenario, "realistic", seed, DZ_M if scenario == "swap" else None, overrides={
        "recorder": {"exclude": ["/rosout", "/parameter_events"]},
        "sim_bridge": {"hover_start": True, **bridge},
        "gp_force_estimator": {"initial_model": str(model)},
        "linearizer": {"publish_without_model": False},
        **{controller_role(d): {**({"controller": "linmpc_lingp"} if d in flown else {}), **controller_waits}
           for d in drones},
        "mission": {"phases": ["swap:linmpc_lingp"], "lead_s": LEAD_S, "transition_s": TRANSITION_S,
                    "refit_after_collect": False},
    })
    nodes = process_args(graph, params_dir())
    layout = process_layout() if layout is None else layout
    return {name: ros_graph.start(exe, *args) for name, (exe, args) in group_into_processes(nodes, layout).items()}


def stop_recording(procs, layout: dict[str, tuple[str, ...]] | None = None) -> int:
    """Stop the bridge's process (the stream ends), then the recorder, which first stores what it
    was sent; returns the recorder's exit code."""
    procs[process_of("sim_bridge", process_layout() if layout is None else layout)].stop()
    return procs["recorder"].stop()
