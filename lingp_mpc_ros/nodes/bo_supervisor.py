"""The ``bo_supervisor`` node: Algorithm 1 (or random sampling) driving episodes over the graph.

Thin: the core is :class:`~lingp_mpc_ros.bo.BoSupervisor`, exactly as in process. Per
episode, in a worker thread (callbacks never wait on an episode):

1. ``propose()`` -> x*; publish ``/bo/request`` (EpisodeRequest, episode from 0);
2. call the episode runner's ``/bo/run_episode`` (RunEpisode) with that request; the runner
   flies the pass-through episode and publishes the episode's interaction samples on
   ``/bo/force_samples`` (ForceSample) before it answers;
3. the samples of ``lower_drone`` received since the request (f_z against d, the first
   neighbour's relative position) and the answer's ``tracking_cost`` J -> ``observe()``;
4. publish ``/bo/result`` (EpisodeResult, with the supervisor's episode index and x*) and the
   refitted force GP on ``model_topic`` (latched, versioned from 1) for the linearizer.

An episode the runner fails (``success`` false: nothing to learn from) or does not answer
stops the BO: its result is published as the runner gave it, the error is logged and
written to the summary's ``error`` ("" when every episode was flown).

Parameters: every parameter of params/bo.yaml ``/bo_supervisor`` (``strategy``,
``n_episodes``, ``seed``, ``region.min_m``, ...) and of params/nodes.yaml ``/bo_supervisor``
(``episode_service``, ``samples_topic``, ``model_topic`` ("" = do not publish),
``service_timeout_s``, ``samples_wait_s``, ``summary_path`` (JSON of the run when done, "" =
none)), with those files' values as defaults; ROS parameters override. The lower drone is
params/fly.yaml's ``lower_drone``.
"""

from __future__ import annotations

import dataclasses
import json
import threading
from pathlib import Path

import numpy as np
from lingp_mpc_msgs.msg import EpisodeRequest, EpisodeResult, ForceSample
from lingp_mpc_msgs.msg import GPForceModel as GPForceModelMsg
from lingp_mpc_msgs.srv import RunEpisode
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from lingp_mpc_ros.bo import BoSupervisor, EpisodeOutcome
from lingp_mpc_ros.bo.bo_params import bo_params_from_mapping
from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.interfaces import fill_ros_message, force_model_msg
from lingp_mpc_ros.nodes.common import LATCHED_QOS, declare_parameters, run_node, wait_until

#: Every sample and every result must arrive, also for a subscriber that joins late.
RELIABLE_HISTORY_QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)


def samples_to_arrays(samples: list[tuple[str, np.ndarray, float]], drone: str) -> tuple[np.ndarray, np.ndarray]:
    """(d (n, 3) m, f_z (n,) N) of ``drone`` from (drone, d, f_z) tuples; non-finite rows dropped."""
    rows = [(d, f) for name, d, f in samples if name == drone]
    if not rows:
        return np.zeros((0, 3)), np.zeros(0)
    d = np.array([r[0] for r in rows], dtype=float).reshape(-1, 3)
    f = np.array([r[1] for r in rows], dtype=float)
    ok = np.all(np.isfinite(d), axis=1) & np.isfinite(f)
    return d[ok], f[ok]


class BoSupervisorNode(Node):
    def __init__(self) -> None:
        super().__init__("bo_supervisor")
        bo = declare_parameters(self, "bo.yaml", "bo_supervisor")
        params = bo_params_from_mapping(bo.nested(), bo.where)
        p = declare_parameters(self, "nodes.yaml", "bo_supervisor")
        self.service_name = str(p["episode_service"])
        samples_topic = str(p["samples_topic"])
        self.lower_drone = load_fly_params().lower_drone
        model_topic = str(p["model_topic"])
        self.service_timeout_s = float(p["service_timeout_s"])
        self.samples_wait_s = float(p["samples_wait_s"])
        self.summary_path = str(p["summary_path"])
        for name in ("service_timeout_s", "samples_wait_s"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"bo_supervisor: parameter {name}={getattr(self, name)!r}: expected > 0 s")
        self.supervisor = BoSupervisor(params)
        self._lock = threading.Lock()  # guards _samples
        self._samples: list[tuple[str, np.ndarray, float]] = []
        self._stop = threading.Event()
        self._request_pub = self.create_publisher(EpisodeRequest, "/bo/request", RELIABLE_HISTORY_QOS)
        self._result_pub = self.create_publisher(EpisodeResult, "/bo/result", RELIABLE_HISTORY_QOS)
        self._model_pub = self.create_publisher(GPForceModelMsg, model_topic, LATCHED_QOS) if model_topic else None
        self.create_subscription(ForceSample, samples_topic, self._on_sample, RELIABLE_HISTORY_QOS)
        # The episodes run on a worker thread that waits for the client's answers; the answers and
        # the samples arrive through this node's callbacks on the main thread (nodes.common).
        self._client = self.create_client(RunEpisode, self.service_name)
        self._worker = threading.Thread(target=self._run, daemon=True, name="bo-episodes")
        self._worker.start()

    # ----------------------------------------------------------------- data
    def _on_sample(self, msg: ForceSample) -> None:
        values = np.asarray(msg.relative_positions_m, dtype=float)
        if values.size < 3:
            return
        with self._lock:
            self._samples.append((msg.drone, values[0:3].copy(), float(msg.force_n.z)))

    def _sample_count(self) -> int:
        with self._lock:
            return len(self._samples)

    # ----------------------------------------------------------------- loop
    def _wait(self, predicate, timeout_s: float) -> bool:
        return wait_until(predicate, timeout_s, stop=self._stop.is_set)

    def _run(self) -> None:
        log = self.get_logger()
        while not self._stop.is_set() and not self._client.wait_for_service(timeout_sec=0.5):
            pass
        total = self.supervisor.params.n_episodes
        error = ""
        while not self._stop.is_set() and self.supervisor.episode < total and not error:
            error = self._episode()
        if self._stop.is_set():
            return
        result = self.supervisor.result()
        if error:
            log.error(f"BO stopped after {len(result.records)} of {total} episodes: {error}")
        else:
            log.info(f"BO done: {len(result.records)} episodes ({result.strategy}), "
                     f"J = {np.array2string(result.tracking_costs, precision=4)}")
        if self.summary_path:
            summary = {"strategy": result.strategy, "success": result.success, "error": error,
                       "x_star_m": result.x_stars_m.tolist(), "tracking_cost": result.tracking_costs.tolist(),
                       "n_force_samples": result.n_force_samples.tolist()}
            Path(self.summary_path).write_text(json.dumps(summary), encoding="utf-8")

    def _episode(self) -> str:
        """Fly one episode and learn from it; "" on success, else why the BO must stop."""
        prop = self.supervisor.propose()
        index = prop.episode - 1
        request = EpisodeRequest()
        request.header.stamp = self.get_clock().now().to_msg()
        request.header.frame_id = "world"
        request.episode = index
        request.target_relative_position_m.x, request.target_relative_position_m.y, \
            request.target_relative_position_m.z = (float(v) for v in prop.x_star_m)
        start = self._sample_count()
        self._request_pub.publish(request)
        done = threading.Event()
        future = self._client.call_async(RunEpisode.Request(episode=request))
        future.add_done_callback(lambda _f: done.set())
        if not self._wait(done.is_set, self.service_timeout_s) or future.result() is None:
            return f"episode {index}: no answer from {self.service_name} within {self.service_timeout_s} s"
        answer: EpisodeResult = future.result().result
        answer.episode = index
        answer.target_relative_position_m = request.target_relative_position_m
        if not answer.success:
            # A failed episode has no cost J to learn from; going on would mean inventing one.
            self._result_pub.publish(answer)
            return f"episode {index}: {self.service_name} failed it: {answer.message}"
        # The runner publishes the samples before it answers; DDS may still be delivering them.
        self._wait(lambda: self._sample_count() - start >= answer.n_force_samples, self.samples_wait_s)
        with self._lock:
            new = self._samples[start:]
        d, f_z = samples_to_arrays(new, self.lower_drone)
        record = self.supervisor.observe(EpisodeOutcome(d, f_z, float(answer.tracking_cost)))
        answer.n_force_samples = int(f_z.size)
        self._result_pub.publish(answer)
        model = self.supervisor.force_model
        if model is not None and self._model_pub is not None:
            model = dataclasses.replace(model, model_version=int(model.model_version) + 1)  # 0 means "no model"
            self._model_pub.publish(fill_ros_message(GPForceModelMsg(), force_model_msg(model, 0.0, n_samples=record.n_force_samples)))
        self.get_logger().info(f"episode {index}: x* = {np.round(prop.x_star_m, 3).tolist()} ({prop.source}), "
                               f"J = {answer.tracking_cost:.3g}, {f_z.size} samples, force set {record.n_force_samples}")
        return ""

    def close(self) -> None:
        self._stop.set()
        self._worker.join(timeout=5.0)


def main(args: list[str] | None = None) -> int:
    return run_node(BoSupervisorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
