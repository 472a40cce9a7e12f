"""The BO over the node graph (issue 7): bo_supervisor requests episodes, episode_runner flies them
through the lockstep simulator, the refitted /gp/model reaches the linearizer and the controller.

One short run (three episodes of a shortened pass-through) serves every check; the bad-request
checks call the runner's service from the test after the BO is done.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from lingp_mpc_msgs.msg import ControllerStatus, EpisodeRequest, EpisodeResult, ForceSample, LinearizedGP, VehicleStatus
from lingp_mpc_msgs.msg import GPForceModel as GPModelMsg
from lingp_mpc_msgs.srv import RunEpisode
from rclpy.qos import QoSProfile

from lingp_mpc_ros.bo import load_bo_params
from lingp_mpc_ros.launcher import ros_args
from lingp_mpc_ros.nodes.bo_supervisor import RELIABLE_HISTORY_QOS
from lingp_mpc_ros.nodes.common import LOCKSTEP_QOS
from lingp_mpc_ros.params import load_yaml, params_dir
from lingp_mpc_ros.planning import load_planner_params
from tests.harness import PATIENCE_S, RosGraph
from tests.nodes.graph import LOWER, PATIENT_WAITS, UPPER, swap_start_sim_config

N_EPISODES = 3          # bo.yaml: the first two are seeded random, the third is UCB
BO_TIMEOUT_S = 150.0    # wall time for the whole BO (measured 36-50 s here, under load)
# A short pass-through (3 s instead of 7 s) keeps the test fast; J's window (1 s before x* to the
# end of the hold) stays inside it.
PASS_THROUGH = {"approach_time_s": 1.5, "hold_s": 0.5, "return_time_s": 1.0}
TRANSITION_S = 1.0      # the runner's move from where the drones are to the episode's start


def short_planner_config(tmp_path: Path) -> Path:
    data = load_yaml(params_dir() / "planner.yaml")
    data["/planner"]["ros__parameters"]["pass_through"].update(PASS_THROUGH)
    path = tmp_path / "planner_short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def dump_force_samples(samples: list[ForceSample], path: Path) -> None:
    """Keep the samples of a failed BO run beside the nodes' logs, to refit its models offline."""
    rows = [(s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec, *s.relative_positions_m[0:3], s.force_n.z)
            for s in samples if s.drone == LOWER]
    np.savetxt(path, np.array(rows).reshape(-1, 5), delimiter=",", header="t_s,dx_m,dy_m,dz_m,f_z_n")


@pytest.fixture(scope="module")
def bo_run(tmp_path_factory):
    """Run the BO over the graph once; returns what the test probe saw, and the runner's answers to bad requests."""
    tmp_path = tmp_path_factory.mktemp("bo_graph")
    graph = RosGraph(log_dir=tmp_path)
    try:
        probe = graph.probe
        node = probe.node
        seen = {"request": [], "result": [], "sample": [], "model": [], "lingp": [], "status": [], "sim_status": []}
        node.create_subscription(EpisodeRequest, "/bo/request", seen["request"].append, RELIABLE_HISTORY_QOS)
        node.create_subscription(EpisodeResult, "/bo/result", seen["result"].append, RELIABLE_HISTORY_QOS)
        node.create_subscription(ForceSample, "/bo/force_samples", seen["sample"].append, RELIABLE_HISTORY_QOS)
        # Volatile with a deep queue: every model version published while the test listens.
        node.create_subscription(GPModelMsg, "/gp/model", seen["model"].append, QoSProfile(depth=100))
        node.create_subscription(LinearizedGP, f"/{LOWER}/lingp", seen["lingp"].append, LOCKSTEP_QOS)
        node.create_subscription(ControllerStatus, f"/{LOWER}/status", seen["status"].append, QoSProfile(depth=1000))
        for drone in (LOWER, UPPER):
            node.create_subscription(VehicleStatus, f"/{drone}/sim_status", seen["sim_status"].append, QoSProfile(depth=10))

        nodes_yaml = params_dir() / "nodes.yaml"
        summary = tmp_path / "bo_summary.json"
        procs = {
            "sim_bridge": graph.start("sim_bridge", *ros_args([params_dir() / "bridge.yaml"], {
                "sim_config": str(swap_start_sim_config(tmp_path)), "hover_start": True, "seed": 0,
                "downwash_preset": "realistic", "lockstep_drones": [LOWER, UPPER],
                "lockstep_timeout_s": PATIENT_WAITS["lockstep_timeout_s"]})),
            "linearizer": graph.start("linearizer", *ros_args([nodes_yaml])),
            "mpc_lower": graph.start("mpc_controller", *ros_args([nodes_yaml], {
                "drone": LOWER, "neighbours": [UPPER], "controller": "linmpc",
                "neighbour_wait_s": PATIENT_WAITS["neighbour_wait_s"]}, namespace=f"/{LOWER}")),
            "mpc_upper": graph.start("mpc_controller", *ros_args([nodes_yaml], {
                "drone": UPPER, "neighbours": [""], "controller": "pid"}, namespace=f"/{UPPER}")),
            "episode_runner": graph.start("episode_runner", *ros_args([nodes_yaml], {
                "planner_config": str(short_planner_config(tmp_path)), "transition_s": TRANSITION_S})),
        }
        # Subscribed before the supervisor exists, so the probe sees every model version.
        probe.wait_for_topic("/bo/force_samples")
        procs["bo_supervisor"] = graph.start("bo_supervisor", *ros_args(params={
            "n_episodes": N_EPISODES, "seed": 0, "strategy": "ucb", "summary_path": str(summary)}))
        try:
            probe.spin_until(lambda: len(seen["result"]) >= N_EPISODES and summary.exists(), BO_TIMEOUT_S,
                             f"{N_EPISODES} BO episodes over the graph")
        except AssertionError:
            dump_force_samples(seen["sample"], tmp_path / "force_samples.csv")
            raise
        # The samples and the results are different topics: the last samples may still be on their way.
        announced = sum(r.n_force_samples for r in seen["result"])
        probe.spin_until(lambda: sum(s.drone == LOWER for s in seen["sample"]) >= announced, 60.0,
                         f"the {announced} force samples the results announce")
        last_version = max(m.version for m in seen["model"])
        probe.spin_until(lambda: any(m.valid and m.model_version == last_version for m in seen["lingp"]), PATIENCE_S,
                         f"a valid /{LOWER}/lingp of model version {last_version}")

        client = node.create_client(RunEpisode, "/bo/run_episode")
        bad = {}
        for name, x in {"nan": (math.nan, 0.0, 0.3), "outside": (0.0, 0.0, 2.0)}.items():
            req = RunEpisode.Request()
            req.episode.episode = 99
            t = req.episode.target_relative_position_m
            t.x, t.y, t.z = x
            future = client.call_async(req)
            probe.spin_until(future.done, PATIENCE_S, f"the runner's answer to a bad request ({name})")
            bad[name] = future.result().result
        for name, proc in procs.items():
            assert proc.running, f"{name} died:\n{proc.output()}"
        codes = {name: proc.stop() for name, proc in procs.items()}
        assert all(c == 0 for c in codes.values()), {n: (c, procs[n].output()[-2000:]) for n, c in codes.items() if c}
        yield seen, bad, json.loads(summary.read_text())
    finally:
        graph.close()


def test_every_episode_gets_a_result_with_finite_cost_and_samples(bo_run):
    seen, _, summary = bo_run
    results = seen["result"]
    assert [r.episode for r in results] == list(range(N_EPISODES))
    assert [q.episode for q in seen["request"]] == list(range(N_EPISODES))
    region = load_bo_params().region
    for q, r in zip(seen["request"], results):
        assert r.success, r.message
        assert r.target_relative_position_m == q.target_relative_position_m
        x = np.array([r.target_relative_position_m.x, r.target_relative_position_m.y, r.target_relative_position_m.z])
        assert np.all(x >= np.array(region.min_m)) and np.all(x <= np.array(region.max_m))
        # Finite and positive only: how well an episode flies with a GP fitted from one or two episodes
        # varies between runs (graph timing changes the samples); this test is about the plumbing.
        assert math.isfinite(r.tracking_cost) and r.tracking_cost > 0
        assert r.rms_z_error_m == pytest.approx(math.sqrt(r.tracking_cost), rel=1e-9)
        assert r.rms_z_error_m <= r.max_abs_z_error_m
        assert 0 < r.min_separation_m < 1.0
        # At least the hold (0.5 s) at 100 Hz, of the lower drone against the upper one.
        assert r.n_force_samples >= 50
    samples = [s for s in seen["sample"] if s.drone == LOWER]
    assert len(samples) == sum(r.n_force_samples for r in results)
    assert all(s.neighbours == [UPPER] and len(s.relative_positions_m) == 3 for s in samples)
    assert all(math.isfinite(s.force_n.z) for s in samples)
    # summary["success"] is whether every force-GP optimisation converged: that depends on the samples,
    # which the graph's timing varies (seen false in one CI run under load), so it is not asserted here.
    assert isinstance(summary["success"], bool)
    assert summary["tracking_cost"] == pytest.approx([r.tracking_cost for r in results])


def test_refitted_models_reach_the_linearizer_and_the_controller(bo_run):
    seen, _, _ = bo_run
    versions = [m.version for m in seen["model"]]
    assert versions == list(range(1, N_EPISODES + 1)), versions
    valid = [m for m in seen["lingp"] if m.valid]
    assert {m.model_version for m in valid} >= set(versions[:-1]) | {versions[-1]}
    assert not any(m.valid and m.model_version == 0 for m in seen["lingp"])
    # Episode 0 flew nominal LinMPC (no model yet); the later ones LinMPC-LinGP with the LinGP in use.
    controllers = {s.controller for s in seen["status"]}
    assert {"linmpc", "linmpc_lingp"} <= controllers
    assert any(s.controller == "linmpc_lingp" and s.lingp_used for s in seen["status"])


def test_bad_requests_are_answered_with_failure_and_a_message(bo_run):
    _, bad, _ = bo_run
    assert not bad["nan"].success and "finite" in bad["nan"].message
    assert not bad["outside"].success and "outside the interaction region" in bad["outside"].message
    assert bad["nan"].n_force_samples == 0 and math.isnan(bad["outside"].tracking_cost)


def test_every_episode_keeps_every_tick_of_its_window(bo_run):
    # The runner read the stream on a multi-threaded executor and fell up to 3 s of sim time behind
    # it: it lost samples (344-401 of 401 per episode) and scheduled episodes from stale odometry,
    # so they started in the sim's past (one such run lost the drone: J = 0.029 m^2). Independent
    # truth: one sample per control tick over the recorded window, the transition and the pass-through.
    seen, _, _ = bo_run
    period_s = load_planner_params().control_period_s
    ticks = round((TRANSITION_S + sum(PASS_THROUGH.values())) / period_s) + 1
    assert [r.n_force_samples for r in seen["result"]] == [ticks] * N_EPISODES


def test_patient_lockstep_never_steps_without_an_answer(bo_run):
    seen, _, _ = bo_run
    last = {s.drone: s.lockstep_timeouts for s in seen["sim_status"]}
    assert set(last) == {LOWER, UPPER}, sorted(last)
    assert all(n == 0 for n in last.values()), last
