"""The ``gp_force_estimator`` node: interaction-force samples from the live graph, and the GP.

Thin: ``/cfN/odom``, ``/cfN/cmd_motors`` (``command_topic``; ``mpc_motors``, the MPC's planned input,
in the crazyswarm2 interface) and ``/cfN/pose`` of every drone ->
:class:`~lingp_mpc_ros.roles.force_estimator.ForceEstimatorCore` (the in-process core: f_a = m dv/dt
- m g - R f_u against d = p_neighbour - p_self of every other drone, so rows have K = n - 1
neighbours) -> the force model f = sum over neighbours of g_(type self, type neighbour)(d),
one GP per type pair of ``vehicles`` -> ``/gp/model`` (GPForceModel, latched, versioned).

Refits run outside the data callbacks, which never wait for a fit: on the ``/gp/refit``
service (RefitModel; served by a helper node on its own executor thread, it answers when the
fit is done) and, if ``refit_period_s`` > 0, every that much sim time. A request with
``until_s`` > 0 fits the samples up to that sim time once every stream has been read up to
``until_s`` + ``REFIT_MARGIN_S`` (at most ``refit_data_wait_s`` of wall time): the node reads
its stream in batches, niced, and may be seconds behind the sim, so a refit of "what arrived"
would see a different data set in every run. ``initial_model`` (.npz, a pair or a swarm model)
is published at start as version 1 when given.

Parameters: params/nodes.yaml ``/gp_force_estimator`` (+ mpc.yaml model belief, or each typed
drone's own type of params/vehicles.yaml; fly.yaml estimator lag, gp.yaml fit settings).
"""

from __future__ import annotations

import math
import threading
from pathlib import Path
from typing import Optional

import numpy as np
from geometry_msgs.msg import PoseStamped
from lingp_mpc_msgs.msg import GPForceModel as GPForceModelMsg
from lingp_mpc_msgs.msg import MotorCommand
from lingp_mpc_msgs.srv import RefitModel
from nav_msgs.msg import Odometry
from rclpy.node import Node

from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.control.mpc_params import mpc_params_for_vehicle
from lingp_mpc_ros.errors import LingpError, ParameterError
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.roles.force_estimator import ForceEstimatorCore
from lingp_mpc_ros.flightdata.config import load_flightdata_params
from lingp_mpc_ros.gp.config import load_gp_config
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel
from lingp_mpc_ros.gp.training import fit_force_model
from lingp_mpc_ros.interfaces import fill_ros_message, force_model_msg, motor_command_from_msg, odometry_from_raw
from lingp_mpc_ros.interfaces.cdr_state import decode_pose_stamped
from lingp_mpc_ros.nodes.common import (
    LATCHED_QOS, LOCKSTEP_QOS, ServiceThread, background_settings, declare_parameters, run_node, vehicle_types_parameter,
    wait_until,
)

#: Sim time (s) every stream must be read past ``until_s`` before a refit up to it: the samples
#: at ``until_s`` need the derivative window (savgol_window_s / 2) and the neighbour's next
#: pose (the mocap latency) beyond it.
REFIT_MARGIN_S = 0.2


class GpForceEstimatorNode(Node):
    def __init__(self) -> None:
        super().__init__("gp_force_estimator")
        p = declare_parameters(self, "nodes.yaml", "gp_force_estimator")
        self.drones = [d for d in p["drones"] if d]
        vehicle_types = vehicle_types_parameter("gp_force_estimator", self.drones, p["vehicles"])
        initial_model = str(p["initial_model"])
        command_topic = str(p["command_topic"])
        self.refit_period_s = float(p["refit_period_s"])
        self.refit_data_wait_s = float(p["refit_data_wait_s"])
        self.background = background_settings(p)
        if not self.refit_period_s >= 0.0:
            raise ParameterError(f"gp_force_estimator: parameter refit_period_s={self.refit_period_s!r}: expected >= 0 s (0 = only on /gp/refit)")
        if not (math.isfinite(self.refit_data_wait_s) and self.refit_data_wait_s > 0.0):
            raise ParameterError(f"gp_force_estimator: parameter refit_data_wait_s={self.refit_data_wait_s!r}: "
                                 "expected a finite number > 0 s")
        mpc = load_mpc_params()
        model = mpc.model
        # A typed drone is believed to be its type (its controller's belief), the others mpc.yaml's model.
        beliefs = {}
        for d, vehicle in vehicle_types.items():
            own = mpc_params_for_vehicle(mpc, vehicle).model
            beliefs[d] = (own.mass_kg, own.kf_n_per_radps2)
        self.core = ForceEstimatorCore(model.mass_kg, model.kf_n_per_radps2, load_fly_params().estimator.motor_tau_s,
                                       load_flightdata_params(), load_gp_config(), vehicle_types, beliefs)
        self._lock = threading.Lock()          # guards the core's data set
        self._fit_lock = threading.Lock()      # one fit at a time
        self._next_refit_s = self.refit_period_s if self.refit_period_s > 0 else None
        self._t_s = 0.0
        self._read_s: dict[tuple[str, str], float] = {}  # (stream, drone) -> latest stamp read (sim s)
        self._model_pub = self.create_publisher(GPForceModelMsg, "/gp/model", LATCHED_QOS)
        for d in self.drones:
            # The 100 Hz state stream arrives serialized and is read by interfaces.cdr_state.
            self.create_subscription(Odometry, f"/{d}/odom", lambda m, d=d: self._on_odom(d, m), LOCKSTEP_QOS, raw=True)
            self.create_subscription(MotorCommand, f"/{d}/{command_topic}", lambda m, d=d: self._on_command(d, m),
                                     LOCKSTEP_QOS)
            self.create_subscription(PoseStamped, f"/{d}/pose", lambda m, d=d: self._on_pose(d, m), LOCKSTEP_QOS, raw=True)
        # The refit may fit for seconds, after waiting for the data: its service runs on a thread
        # of its own while the data callbacks go on (the package's concurrency model, nodes.common).
        self._service = ServiceThread(self, "refit")
        self._service.node.create_service(RefitModel, "/gp/refit", self._on_refit)
        self._service.start()
        if initial_model:
            self._publish_initial(Path(initial_model))

    # ----------------------------------------------------------------- data
    def _on_odom(self, drone: str, data: bytes) -> None:
        try:
            t_s, p, q, v_world, _ = odometry_from_raw(data)
        except LingpError:
            return  # a malformed sample is dropped; the core also drops non-finite rows
        with self._lock:
            self.core.add_odometry(drone, t_s, p, q, v_world)
            self._read_s[("odom", drone)] = t_s
        self._t_s = max(self._t_s, t_s)
        if self._next_refit_s is not None and t_s >= self._next_refit_s:
            self._next_refit_s = t_s + self.refit_period_s
            threading.Thread(target=self._refit, daemon=True, name="gp-refit").start()

    def _on_command(self, drone: str, msg: MotorCommand) -> None:
        try:
            t_s, u = motor_command_from_msg(msg)
        except LingpError:
            return
        with self._lock:
            self.core.add_command(drone, t_s, u)
            self._read_s[("cmd_motors", drone)] = t_s

    def _on_pose(self, drone: str, data: bytes) -> None:
        try:
            pose = decode_pose_stamped(data, f"/{drone}/pose")
        except LingpError:
            return
        with self._lock:
            self.core.add_pose(drone, pose.t_s, np.array(pose.position_m))
            self._read_s[("pose", drone)] = pose.t_s

    # ------------------------------------------------------------------ fit
    def _streams_behind(self, t_s: float) -> Optional[dict[str, float]]:
        """The streams seen so far that were not read past ``t_s`` (topic -> latest stamp, sim s);
        None before any was seen."""
        with self._lock:
            if not self._read_s:
                return None
            return {f"/{drone}/{stream}": round(read_s, 3) for (stream, drone), read_s in self._read_s.items()
                    if read_s < t_s}

    def _wait_until_read(self, t_s: float) -> str:
        """Wait (up to ``refit_data_wait_s`` of wall time) until every stream seen so far was read
        past ``t_s``; "" then, else the streams that were not."""
        if wait_until(lambda: self._streams_behind(t_s) == {}, self.refit_data_wait_s, stop=self._service.stopping):
            return ""
        return (f"after {self.refit_data_wait_s} s the streams were read only up to "
                f"{self._streams_behind(t_s) or 'nothing'} (sim s), not {t_s:.3f}")

    def _refit(self, until_s: float = 0.0) -> tuple[bool, int, int, str]:
        """Fit on a snapshot of the data (up to sim time ``until_s`` if > 0); publish the model.
        Runs outside the executor's data callbacks."""
        with self._fit_lock:
            note = self._wait_until_read(until_s + REFIT_MARGIN_S) if until_s > 0.0 else ""
            if note:
                self.get_logger().warning(f"refit up to {until_s:.3f} s: {note}; fitting what was read")
            try:
                with self._lock:
                    samples = self.core.samples()
                    self.core.version += 1
                    version = self.core.version
                if until_s > 0.0:
                    samples = samples.select(samples.t_s <= until_s)
                result = fit_force_model(samples, self.core.gp_config)
            except LingpError as exc:
                self.get_logger().error(f"refit failed: {exc}")
                return False, 0, 0, str(exc)
            model = result.swarm.with_model_version(version)
            n = int(samples.d_m.shape[0])
            self._model_pub.publish(fill_ros_message(GPForceModelMsg(), force_model_msg(model, self._t_s, n_samples=n)))
            self.get_logger().info(f"published GP model version {version} from {n} samples, components "
                                   f"{model.keys} ({result.message})")
            notes = [note] + ([] if result.success else [f"optimizer: {result.message}"])
            return True, version, n, "; ".join(filter(None, notes))

    def _on_refit(self, request: RefitModel.Request, response: RefitModel.Response) -> RefitModel.Response:
        until_s = float(request.until_s)
        if not math.isfinite(until_s):
            response.success, response.message = False, f"until_s = {until_s!r}: expected a sim time in s (<= 0: all)"
            return response
        response.success, response.version, response.n_samples, response.message = self._refit(until_s)
        return response

    def close(self) -> None:
        self._service.close()

    def _publish_initial(self, path: Path) -> None:
        try:
            model = SwarmForceModel.load(path)
        except (OSError, LingpError) as exc:
            raise ParameterError(f"gp_force_estimator: parameter initial_model={str(path)!r}: cannot load ({exc})") from None
        self.core.version = max(1, int(model.model_version))
        model = model.with_model_version(self.core.version)
        self._model_pub.publish(fill_ros_message(GPForceModelMsg(), force_model_msg(model, 0.0)))
        self.get_logger().info(f"published initial GP model {path} as version {self.core.version}")


def main(args: list[str] | None = None) -> int:
    return run_node(GpForceEstimatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
