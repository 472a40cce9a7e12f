"""The ``episode_runner`` node: serves ``/bo/run_episode`` by flying a BO episode through the graph.

Per request (RunEpisode: EpisodeRequest -> EpisodeResult), in a service callback on a thread
of its own (:class:`~lingp_mpc_ros.nodes.common.ServiceThread`) that waits while the data
callbacks go on on the main thread, so the runner keeps up with the stream as the other nodes
do; one episode at a time (a second request is served after the first):

1. check x* (finite, inside the BO's interaction region, params/bo.yaml ``region``);
   otherwise answer ``success = false`` with a message, without flying;
2. set the lower drone's ``mpc_controller`` parameter ``controller``: ``linmpc_lingp`` once a
   ``/gp/model`` was received (then wait, bounded, for a valid ``/cfN/lingp`` of that model
   version), ``linmpc`` before;
3. plan the pass-through episode through x* (:func:`~lingp_mpc_ros.experiments.episodes.pass_through_plan`,
   params/planner.yaml ``pass_through`` or ``planner_config``, table.yaml ``episode``) and
   place it ``lead_s`` ahead of the sim time (``/clock``), behind a ``transition_s`` move from
   where the drones are (:func:`~lingp_mpc_ros.experiments.mission.schedule`), once the
   odometry read has caught up with ``/clock``;
4. publish both drones' ``/cfN/reference`` and wait until sim time (the lower drone's odometry
   stamps) passes the episode's end;
5. the episode's ``/cfN/odom``, ``/cfN/cmd_motors`` and ``/cfN/pose`` -> a fresh
   :class:`~lingp_mpc_ros.roles.force_estimator.ForceEstimatorCore` -> the lower drone's samples, published
   on ``samples_topic`` (ForceSample) BEFORE the answer, as bo_supervisor expects;
6. answer J (the mean squared z error of the lower drone over the episode's window, as in
   :class:`~lingp_mpc_ros.experiments.episodes.PassThroughEpisode`), RMS and max |z error|
   over the same window, the smallest distance between the drones over the episode and the
   number of samples published.

Difference to the in-process episode: the graph has no true state, so the z errors are those
of the odometry (the onboard-estimate stand-in: true state plus the simulator's noise).
``success`` is false when the episode could not be flown or measured (no odometry, timeout,
no samples, no odometry in the window) or the lower drone's controller held its safe
command (FAILSAFE_HOLD) during it.

Parameters: params/nodes.yaml ``/episode_runner``.
"""

from __future__ import annotations

import math
import threading
from typing import Optional

import numpy as np
from geometry_msgs.msg import PoseStamped
from lingp_mpc_msgs.msg import ControllerStatus as ControllerStatusMsg
from lingp_mpc_msgs.msg import EpisodeResult, ForceSample, LinearizedGP, MotorCommand, TrajectoryReference
from lingp_mpc_msgs.msg import GPForceModel as GPForceModelMsg
from lingp_mpc_msgs.srv import RunEpisode
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from lingp_mpc_ros.bo import load_bo_params
from lingp_mpc_ros.bo.candidates import inside_region
from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.errors import LingpError, ParameterError
from lingp_mpc_ros.experiments.episodes import (
    episode_controller, episode_estimator, in_window, lower_drone_samples, mean_squared_z_error_m2,
    pass_through_plan,
)
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.roles.force_estimator import ForceEstimatorCore
from lingp_mpc_ros.experiments.mission import Phase, ScheduledPhase, schedule
from lingp_mpc_ros.experiments.table_params import load_table_params
from lingp_mpc_ros.flightdata.config import load_flightdata_params
from lingp_mpc_ros.interfaces import (
    FAILSAFE_HOLD, fill_ros_message, motor_command_from_msg, odometry_from_raw, trajectory_reference_msg,
)
from lingp_mpc_ros.interfaces.cdr_state import decode_pose_stamped, stamp_of
from lingp_mpc_ros.interfaces.fields import header
from lingp_mpc_ros.nodes.bo_supervisor import RELIABLE_HISTORY_QOS
from lingp_mpc_ros.nodes.common import LATCHED_QOS, LOCKSTEP_QOS, ServiceThread, declare_parameters, run_node, wait_until
from lingp_mpc_ros.planning import load_planner_params

#: Commands and poses this much sim time (s) before the episode's start and after its end are
#: kept too: the sample derivative and the pose interpolation need neighbours of the edge rows.
EDGE_MARGIN_S = 0.2


class _Recording:
    """The data of one episode while it is flown (guarded by the node's ``_lock``)."""

    def __init__(self, sched: ScheduledPhase, core: ForceEstimatorCore, lower: str) -> None:
        self.sched = sched
        self.core = core
        self.lower = lower
        self.t_s: dict[str, list[float]] = {}
        self.p_m: dict[str, list[np.ndarray]] = {}
        self.hold_steps = 0

    def wants(self, t_s: float, margin_s: float = 0.0) -> bool:
        # in_window's 1 ns tolerance: the edges are sums of sim times and durations, and a tick
        # on an edge must not fall out by rounding (400 instead of 401 samples).
        return bool(in_window(t_s, (self.sched.t_start_s - margin_s, self.sched.t_end_s + margin_s)))

    def add_position(self, drone: str, t_s: float, p_m: np.ndarray) -> None:
        self.t_s.setdefault(drone, []).append(float(t_s))
        self.p_m.setdefault(drone, []).append(np.asarray(p_m, dtype=float))

    def positions(self, drone: str) -> tuple[np.ndarray, np.ndarray]:
        """(t (n,) s, p (n, 3) m) of ``drone``'s odometry in the episode, sorted by time."""
        t = np.asarray(self.t_s.get(drone, []), dtype=float)
        p = np.asarray(self.p_m.get(drone, []), dtype=float).reshape(-1, 3)
        order = np.argsort(t, kind="stable")
        return t[order], p[order]


class EpisodeRunnerNode(Node):
    def __init__(self) -> None:
        super().__init__("episode_runner")
        p = declare_parameters(self, "nodes.yaml", "episode_runner")
        service = str(p["episode_service"])
        samples_topic = str(p["samples_topic"])
        model_topic = str(p["model_topic"])
        planner_config = str(p["planner_config"])
        self.transition_s = float(p["transition_s"])
        self.lead_s = float(p["lead_s"])
        self.episode_timeout_s = float(p["episode_timeout_s"])
        self.lingp_wait_s = float(p["lingp_wait_s"])
        for name in ("transition_s", "lead_s", "episode_timeout_s", "lingp_wait_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(f"episode_runner: parameter {name}={value!r}: expected a finite number > 0 s")
        self.fly = load_fly_params()
        self.planner = load_planner_params(planner_config) if planner_config else load_planner_params()
        self.episode_params = load_table_params().episode
        self.region = load_bo_params().region
        self.mpc_params = load_mpc_params()
        self.flight_params = load_flightdata_params()
        self.lower, self.upper = self.fly.lower_drone, self.fly.upper_drone
        self.drones = (self.lower, self.upper)

        # The data callbacks (main thread) write these, the episode (service thread) reads them:
        # single values, each replaced whole. The recording is shared: under _lock.
        self._lock = threading.Lock()
        self._positions: dict[str, np.ndarray] = {}
        self._t_s = -1.0                # sim time: the lower drone's latest odometry stamp read
        self._clock_s = -1.0            # sim time: the latest /clock (ahead of _t_s while odometry is queued)
        self._model_version = 0         # latest /gp/model version (0 = none yet)
        self._lingp_version = 0         # model version of the latest VALID /cfN/lingp of the lower drone
        self._recording: Optional[_Recording] = None

        # The state stream arrives serialized (cdr_state): ~2 us to read instead of ~25 us.
        self.create_subscription(Clock, "/clock", self._on_clock, QoSProfile(depth=1), raw=True)
        for d in self.drones:
            self.create_subscription(Odometry, f"/{d}/odom", lambda m, d=d: self._on_odom(d, m), LOCKSTEP_QOS, raw=True)
            self.create_subscription(MotorCommand, f"/{d}/cmd_motors", lambda m, d=d: self._on_command(d, m),
                                     LOCKSTEP_QOS)
            self.create_subscription(PoseStamped, f"/{d}/pose", lambda m, d=d: self._on_pose(d, m), LOCKSTEP_QOS, raw=True)
        self.create_subscription(ControllerStatusMsg, f"/{self.lower}/status", self._on_status, LOCKSTEP_QOS)
        self.create_subscription(GPForceModelMsg, model_topic, self._on_model, LATCHED_QOS)
        self.create_subscription(LinearizedGP, f"/{self.lower}/lingp", self._on_lingp, LOCKSTEP_QOS)
        self._ref_pubs = {d: self.create_publisher(TrajectoryReference, f"/{d}/reference", LATCHED_QOS)
                          for d in self.drones}
        self._sample_pub = self.create_publisher(ForceSample, samples_topic, RELIABLE_HISTORY_QOS)
        # The client's answers arrive on the main thread; the episode waits for them on its own.
        self._controller_params = AsyncParameterClient(self, f"/{self.lower}/mpc_controller")
        self._service = ServiceThread(self, "episodes")
        self._service.node.create_service(RunEpisode, service, self._on_run_episode)
        self._service.start()
        self.get_logger().info(f"serving {service}: pass-through episodes of {self.lower} (lower) and {self.upper}")

    # ----------------------------------------------------------------- data
    def _on_clock(self, data: bytes) -> None:
        try:
            self._clock_s = max(self._clock_s, stamp_of(data, "/clock"))
        except LingpError:
            return

    def _on_odom(self, drone: str, data: bytes) -> None:
        try:
            t_s, p, q, v_world, _ = odometry_from_raw(data)
        except LingpError:
            return  # malformed: dropped (the controllers flag it, the core drops non-finite rows anyway)
        self._positions[drone] = p
        if drone == self.lower:
            self._t_s = max(self._t_s, t_s)
        with self._lock:
            rec = self._recording
            if rec is not None and rec.wants(t_s):
                rec.core.add_odometry(drone, t_s, p, q, v_world)
                rec.add_position(drone, t_s, p)

    def _on_command(self, drone: str, msg: MotorCommand) -> None:
        try:
            t_s, u = motor_command_from_msg(msg)
        except LingpError:
            return
        with self._lock:
            rec = self._recording
            if rec is not None and rec.wants(t_s, EDGE_MARGIN_S):
                rec.core.add_command(drone, t_s, u)

    def _on_pose(self, drone: str, data: bytes) -> None:
        try:
            pose = decode_pose_stamped(data, f"/{drone}/pose")
        except LingpError:
            return
        with self._lock:
            rec = self._recording
            if rec is not None and rec.wants(pose.t_s, EDGE_MARGIN_S):
                rec.core.add_pose(drone, pose.t_s, np.array(pose.position_m))

    def _on_status(self, msg: ControllerStatusMsg) -> None:
        t_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        with self._lock:
            rec = self._recording
            if rec is not None and rec.wants(t_s) and msg.failsafe == FAILSAFE_HOLD:
                rec.hold_steps += 1

    def _on_model(self, msg: GPForceModelMsg) -> None:
        self._model_version = max(self._model_version, int(msg.version))

    def _on_lingp(self, msg: LinearizedGP) -> None:
        if msg.valid:
            self._lingp_version = max(self._lingp_version, int(msg.model_version))

    # ------------------------------------------------------------- episode
    def _check_target(self, x_star: np.ndarray) -> str:
        """"" if x* can be flown, else why not."""
        if not np.all(np.isfinite(x_star)):
            return f"target_relative_position_m = {x_star.tolist()}: expected 3 finite numbers (m)"
        if not inside_region(x_star, self.region)[0]:
            return (f"target_relative_position_m = {x_star.tolist()}: outside the interaction region "
                    f"[{list(self.region.min_m)}, {list(self.region.max_m)}] (m, params/bo.yaml region)")
        return ""

    def _wait(self, predicate, timeout_s: float) -> bool:
        """On the service thread: whether ``predicate()`` came true within ``timeout_s`` (wall s)."""
        return wait_until(predicate, timeout_s, stop=self._service.stopping)

    def _set_recording(self, rec: Optional[_Recording]) -> None:
        with self._lock:
            self._recording = rec

    def _set_controller(self, controller: str) -> str:
        """Set the lower drone's controller; "" on success, else why not."""
        node = f"/{self.lower}/mpc_controller"
        if not self._wait(self._controller_params.services_are_ready, 5.0):
            return f"{node} has no parameter service"
        future = self._controller_params.set_parameters([Parameter("controller", value=controller)])
        if not self._wait(future.done, 5.0) or future.result() is None:
            return f"{node}: no answer to setting controller={controller!r}"
        result = future.result().results[0]
        return "" if result.successful else f"{node} refused controller={controller!r}: {result.reason}"

    def _on_run_episode(self, request: RunEpisode.Request, response: RunEpisode.Response) -> RunEpisode.Response:
        ep = request.episode
        result = response.result
        result.episode = ep.episode
        result.target_relative_position_m = ep.target_relative_position_m
        result.success = False
        for name in ("tracking_cost", "rms_z_error_m", "max_abs_z_error_m", "min_separation_m"):
            setattr(result, name, float("nan"))
        t = ep.target_relative_position_m
        x_star = np.array([t.x, t.y, t.z], dtype=float)
        log = self.get_logger()
        try:
            result.message = self._check_target(x_star) or self._fly(x_star, result)
        except LingpError as exc:
            result.message = f"episode failed: {exc}"
        finally:
            self._set_recording(None)
        result.success = not result.message
        fill_ros_message(result, {"header": header(max(self._t_s, 0.0), "world")})
        if result.success:
            log.info(f"episode {ep.episode}: x* = {np.round(x_star, 3).tolist()}, J = {result.tracking_cost:.3g} m^2, "
                     f"{result.n_force_samples} samples")
        else:
            log.warning(f"episode {ep.episode}: {result.message}")
        return response

    def _fly(self, x_star: np.ndarray, result: EpisodeResult) -> str:
        """Fly one episode and fill ``result``'s measurements; "" on success, else the failure."""
        if not self._wait(lambda: self._t_s >= 0 and len(self._positions) == len(self.drones), self.episode_timeout_s):
            return f"no odometry of {list(self.drones)} within {self.episode_timeout_s} s"
        model_version = self._model_version
        controller = episode_controller(model_version > 0)
        if model_version > 0 and not self._wait(lambda: self._lingp_version >= model_version, self.lingp_wait_s):
            # The controller falls back to nominal MPC on its own while no valid LinGP arrives; say so.
            self.get_logger().warning(f"no valid /{self.lower}/lingp of model version {model_version} within "
                                      f"{self.lingp_wait_s} s; flying anyway")
        error = self._set_controller(controller)
        if error:
            return error
        # The episode must start ahead of the sim, from where the drones are: read the odometry
        # up to /clock first (it was up to 3 s of sim time behind under load, and an episode
        # scheduled from it started in the past: the reference jumped ahead along the path).
        if not self._wait(lambda: self._t_s >= self._clock_s - 2.0 * self.planner.control_period_s,
                          self.episode_timeout_s):
            return (f"the odometry read ({self._t_s:.2f} s) did not catch up with /clock ({self._clock_s:.2f} s) "
                    f"within {self.episode_timeout_s} s")
        plan = pass_through_plan(x_star, self.planner, self.fly, self.episode_params)
        core = episode_estimator(self.mpc_params, self.fly, self.flight_params)
        sched = schedule(Phase("pass_through", controller), plan, dict(self._positions),
                         max(self._t_s, self._clock_s) + self.lead_s, self.transition_s, self.planner.control_period_s)
        rec = _Recording(sched, core, self.lower)
        self._set_recording(rec)
        for d, track in sched.tracks.items():
            self._ref_pubs[d].publish(fill_ros_message(TrajectoryReference(), trajectory_reference_msg(track)))
        # Poses arrive with the mocap latency: wait a little past the end so the last rows have a neighbour pose.
        if not self._wait(lambda: self._t_s >= sched.t_end_s + EDGE_MARGIN_S, self.episode_timeout_s):
            return (f"sim time {self._t_s:.2f} s did not reach the episode's end {sched.t_end_s:.2f} s within "
                    f"{self.episode_timeout_s} s")
        self._set_recording(None)  # no callback touches rec from here on
        return self._measure(rec, result)

    def _measure(self, rec: _Recording, result: EpisodeResult) -> str:
        """J, errors, separation and the published samples of a flown episode; "" on success."""
        sched = rec.sched
        d, f_z, t_s = lower_drone_samples(rec.core.samples(), self.lower)
        for row, f, t in zip(d, f_z, t_s):
            msg = ForceSample(drone=self.lower, neighbours=[self.upper], relative_positions_m=[float(v) for v in row])
            fill_ros_message(msg, {"header": header(float(t), "world")})
            msg.force_n.z = float(f)
            self._sample_pub.publish(msg)
        result.n_force_samples = int(f_z.size)
        t_low, p_low = rec.positions(self.lower)
        t_up, p_up = rec.positions(self.upper)
        window = sched.metric_window_s
        ez = p_low[:, 2] - sched.tracks[self.lower].at(t_low)[:, 2]
        result.tracking_cost = mean_squared_z_error_m2(t_low, ez, window)
        inside = ez[in_window(t_low, window)]
        if inside.size:
            result.rms_z_error_m = float(np.sqrt(np.mean(inside**2)))
            result.max_abs_z_error_m = float(np.max(np.abs(inside)))
        if t_up.size >= 1 and t_low.size:
            upper_at = np.stack([np.interp(t_low, t_up, p_up[:, k]) for k in range(3)], axis=1)
            result.min_separation_m = float(np.min(np.linalg.norm(upper_at - p_low, axis=1)))
        problems = []
        if not inside.size:
            problems.append(f"no odometry of {self.lower} in the metric window {window}")
        if f_z.size == 0:
            problems.append("no interaction samples")
        if rec.hold_steps:
            problems.append(f"{self.lower} held its safe command (FAILSAFE_HOLD) in {rec.hold_steps} steps")
        return "; ".join(problems)


    def close(self) -> None:
        self._service.close()


def main(args: list[str] | None = None) -> int:
    return run_node(EpisodeRunnerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
