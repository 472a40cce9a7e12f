"""The bo_supervisor node over ROS 2: episodes requested through RunEpisode, results and the GP
published, and the same x* sequence as the in-process core fed the same episodes."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
from lingp_mpc_msgs.msg import EpisodeRequest, EpisodeResult, ForceSample
from lingp_mpc_msgs.msg import GPForceModel as GPModelMsg
from lingp_mpc_msgs.srv import RunEpisode

from lingp_mpc_ros.bo import BoSupervisor, EpisodeOutcome, load_bo_params
from lingp_mpc_ros.nodes.bo_supervisor import RELIABLE_HISTORY_QOS
from lingp_mpc_ros.nodes.common import LATCHED_QOS

N_EPISODES = 4


def synthetic_episode(x_star: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """A known field sampled on a small cross around x* (not the simulator), and a cost J (m^2)."""
    offsets = np.array([[dx, dy, 0.0] for dx in (-0.04, 0.0, 0.04) for dy in (-0.04, 0.0, 0.04)])
    d = x_star + offsets
    f_z = -0.08 * np.exp(-(d[:, 0] ** 2 + d[:, 1] ** 2) / (2 * 0.05**2)) * np.exp(-d[:, 2] / 0.4)
    cost = float(1e-4 * (1.0 + 10.0 * abs(f_z[4])))
    return d, f_z, cost


def test_node_drives_episodes_and_matches_the_core(ros_graph):
    probe = ros_graph.probe
    node = probe.node
    sample_pub = node.create_publisher(ForceSample, "/bo/force_samples", RELIABLE_HISTORY_QOS)
    served: list[np.ndarray] = []

    def run_episode(request: RunEpisode.Request, response: RunEpisode.Response) -> RunEpisode.Response:
        target = request.episode.target_relative_position_m
        x_star = np.array([target.x, target.y, target.z])
        served.append(x_star)
        d, f_z, cost = synthetic_episode(x_star)
        for row, f in zip(d, f_z):
            msg = ForceSample(drone="cf1", neighbours=["cf2"], relative_positions_m=[float(v) for v in row])
            msg.force_n.z = float(f)
            sample_pub.publish(msg)
        # A sample of the upper drone must be ignored (the supervisor learns the lower drone's f_z).
        sample_pub.publish(ForceSample(drone="cf2", neighbours=["cf1"], relative_positions_m=[0.0, 0.0, -0.3]))
        response.result.success = True
        response.result.tracking_cost = cost
        response.result.n_force_samples = len(f_z) + 1
        return response

    node.create_service(RunEpisode, "/bo/run_episode", run_episode)
    requests: list = []
    results: list = []
    models: list = []
    node.create_subscription(EpisodeRequest, "/bo/request", requests.append, RELIABLE_HISTORY_QOS)
    node.create_subscription(EpisodeResult, "/bo/result", results.append, RELIABLE_HISTORY_QOS)
    node.create_subscription(GPModelMsg, "/gp/model", models.append, LATCHED_QOS)
    ros_graph.start("bo_supervisor", "--ros-args", "-p", f"n_episodes:={N_EPISODES}", "-p", "strategy:=ucb",
                    "-p", "seed:=0")
    probe.spin_until(lambda: len(results) >= N_EPISODES and len(models) >= 1, timeout_s=90,
                     what=f"{N_EPISODES} episode results")
    probe.spin_for(0.5)
    assert [r.episode for r in results] == list(range(N_EPISODES))
    assert [q.episode for q in requests] == list(range(N_EPISODES))
    for q, r, x in zip(requests, results, served):
        t = q.target_relative_position_m
        assert np.allclose([t.x, t.y, t.z], x) and r.target_relative_position_m == t
        assert r.n_force_samples == 9  # the cf2 sample was dropped
    assert models[-1].n_samples == 9 * N_EPISODES

    # Independent truth: the in-process core, fed the same synthetic episodes, picks the same x*.
    core = BoSupervisor(dataclasses.replace(load_bo_params(), strategy="ucb", seed=0, n_episodes=N_EPISODES))
    expected = []
    for _ in range(N_EPISODES):
        prop = core.propose()
        expected.append(prop.x_star_m)
        d, f_z, cost = synthetic_episode(prop.x_star_m)
        core.observe(EpisodeOutcome(d, f_z, cost))
    assert np.allclose(np.array(served), np.array(expected), atol=1e-12)


def test_a_failed_episode_stops_the_bo_with_the_runners_reason(ros_graph, tmp_path):
    # The runner's answer to a failed episode carries J = NaN; the supervisor's thread used to die
    # on it with a traceback (seen in a BO-graph run), leaving no summary and no result.
    probe = ros_graph.probe
    node = probe.node
    sample_pub = node.create_publisher(ForceSample, "/bo/force_samples", RELIABLE_HISTORY_QOS)
    calls: list[int] = []

    def run_episode(request: RunEpisode.Request, response: RunEpisode.Response) -> RunEpisode.Response:
        calls.append(request.episode.episode)
        if len(calls) == 2:
            response.result.success = False
            response.result.message = "episode failed: force estimator: no samples yet"
            response.result.tracking_cost = float("nan")
            return response
        target = request.episode.target_relative_position_m
        d, f_z, cost = synthetic_episode(np.array([target.x, target.y, target.z]))
        for row, f in zip(d, f_z):
            msg = ForceSample(drone="cf1", neighbours=["cf2"], relative_positions_m=[float(v) for v in row])
            msg.force_n.z = float(f)
            sample_pub.publish(msg)
        response.result.success = True
        response.result.tracking_cost = cost
        response.result.n_force_samples = len(f_z)
        return response

    node.create_service(RunEpisode, "/bo/run_episode", run_episode)
    results: list = []
    node.create_subscription(EpisodeResult, "/bo/result", results.append, RELIABLE_HISTORY_QOS)
    summary = tmp_path / "bo.json"
    supervisor = ros_graph.start("bo_supervisor", "--ros-args", "-p", f"n_episodes:={N_EPISODES}",
                                 "-p", f"summary_path:={summary}")
    probe.spin_until(lambda: len(results) >= 2 and summary.exists(), timeout_s=90, what="two results and the summary")
    probe.spin_for(0.5)
    assert calls == [0, 1]
    assert [(r.episode, r.success) for r in results] == [(0, True), (1, False)]
    assert results[1].message == "episode failed: force estimator: no samples yet"
    written = json.loads(summary.read_text())
    assert "episode 1" in written["error"] and "no samples yet" in written["error"], written
    assert len(written["tracking_cost"]) == 1
    assert supervisor.running
    assert supervisor.stop() == 0, supervisor.output()
    assert "Traceback" not in supervisor.output(), supervisor.output()
