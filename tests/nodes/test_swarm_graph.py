"""The node graph for N drones (issue 13 item 6): a three-drone swap_sss through separate processes.

One module-scoped flight: every drone of the scenario runs its own mpc_controller (LinMPC-LinGP,
the other two drones as neighbours) in the lockstep with PATIENT_WAITS, from the pair model of
the in-process collection (session fixture ``collected``; the scenario's drones are all of one
type, so the pair model is every pair's component). The truth for the tracking is the in-process
runner flying the same scheduled plan with the same model.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lingp_mpc_ros.bag import bag_info, read_messages
from lingp_mpc_ros.bag.reader import decode_messages
from lingp_mpc_ros.experiments.runner import run_flight
from lingp_mpc_ros.graph import controller_role
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel
from lingp_mpc_ros.interfaces import force_model_from_msg, lingp_from_msg, odometry_from_msg
from lingp_mpc_ros.launcher import process_layout, process_of
from tests.harness import RosGraph
from tests.nodes.graph import PATIENT_WAITS, mission_plan, start_graph, stop_recording

SCENARIO = "swap_sss"
PLAN = mission_plan(SCENARIO)
DRONES = list(PLAN.tracks)
MISSION_TIMEOUT_S = 300.0


@pytest.fixture(scope="module")
def swarm_bag(collected, tmp_path_factory) -> Path:
    _, model, _ = collected
    tmp_path = tmp_path_factory.mktemp("swarm_graph")
    graph = RosGraph(log_dir=tmp_path)
    bag = tmp_path / "swarm.mcap"
    try:
        procs = start_graph(graph, tmp_path, model, bag, waits=PATIENT_WAITS, scenario=SCENARIO)
        code = procs["mission"].popen.wait(timeout=MISSION_TIMEOUT_S)
        assert code == 0, procs["mission"].output()
        for proc in procs.values():
            assert proc.running or proc is procs["mission"], f"{proc.exe} died:\n{proc.output()}"
        assert stop_recording(procs) == 0
        for d in DRONES:  # with patient waits no controller gave up on an input
            controller = procs[process_of(controller_role(d), process_layout())]
            assert "going on with the last one" not in controller.output(), controller.output()[-2000:]
    finally:
        graph.close()
    return bag


def test_three_drones_fly_and_the_bag_holds_every_drones_topics(swarm_bag):
    assert len(DRONES) == 3
    info = bag_info(swarm_bag)
    assert info.complete
    for d in DRONES:
        for kind in ("odom", "pose", "cmd_motors", "lingp", "status", "sim_status", "reference"):
            topic = f"/{d}/{kind}"
            assert topic in info.topics and info.topics[topic].count > 0, topic
    assert info.topics["/gp/model"].type_name == "lingp_mpc_msgs/msg/GPForceModel"
    (_, model_msg), = list(decode_messages(read_messages(swarm_bag, topics=["/gp/model"])))[-1:]
    assert isinstance(force_model_from_msg(model_msg), SwarmForceModel)


def test_the_lockstep_over_all_drones_never_stepped_without_an_answer(swarm_bag):
    for d in DRONES:
        status = [msg for _, msg in decode_messages(read_messages(swarm_bag, topics=[f"/{d}/sim_status"]))]
        assert status and status[-1].lockstep_timeouts == 0, (d, status[-1].lockstep_timeouts if status else None)


def test_each_drones_lingp_has_one_term_per_neighbour_in_range(swarm_bag):
    # swap_sss: the drones are 0.3 m apart in height and at most 0.5 m apart in x-y; every other
    # drone is inside the interaction radius in the swap's middle (the column), so the lowest
    # drone's LinGP has two terms there, one per drone above it.
    for d in DRONES:
        values = [lingp_from_msg(m) for _, m in decode_messages(read_messages(swarm_bag, topics=[f"/{d}/lingp"]))]
        valid = [v for v in values if v.valid]
        assert valid, d
        for v in valid:
            names = [t.neighbour for t in v.terms]
            assert len(names) == len(set(names)) and set(names) <= set(DRONES) - {d}, (d, names)
    lowest = [lingp_from_msg(m) for _, m in decode_messages(read_messages(swarm_bag, topics=[f"/{DRONES[0]}/lingp"]))]
    assert max(len(v.terms) for v in lowest if v.valid) == 2


def _rms_z_error_m(bag: Path, drone: str) -> float:
    w0, w1 = PLAN.metric_window_s
    ref = PLAN.tracks[drone]
    errs = []
    for _, msg in decode_messages(read_messages(bag, topics=[f"/{drone}/odom"])):
        t_s, p, *_ = odometry_from_msg(msg)
        if w0 - 1e-9 <= t_s <= w1 + 1e-9:
            errs.append(p[2] - ref.at(t_s)[0, 2])
    assert errs, drone
    return math.sqrt(np.mean(np.square(errs)))


def test_worst_drone_tracks_as_in_the_in_process_runner(swarm_bag, collected):
    _, model, _ = collected
    inproc = run_flight(PLAN, "linmpc_lingp", "realistic", seed=0, gp_model=SwarmForceModel.load(model))
    truth = inproc.metrics.rms_z_error_by_drone_m
    graph = {d: _rms_z_error_m(swarm_bag, d) for d in DRONES}
    # The in-process runner feeds the neighbour positions from the mocap stream and the graph
    # from the odometry of the previous tick (the controllers' only neighbour input): the same
    # controllers on slightly different inputs. Bound: the pair graph test's 5 % of the in-process
    # figure, doubled for the three drones' interactions (measured: 1.39 vs 1.45 cm, 4 %).
    worst = max(graph.values())
    assert abs(worst - inproc.metrics.worst_rms_z_error_m) <= 0.10 * inproc.metrics.worst_rms_z_error_m, (graph, truth)
