"""The ``linearizer`` node: the GP model linearized around the current relative positions, 10 Hz.

Thin: ``/gp/model`` (GPForceModel, latched) and every drone's ``/cfN/odom`` ->
:class:`~lingp_mpc_ros.roles.linearizer.LinearizerCore` (the in-process runner's core) ->
``/cfN/lingp`` for each controlled drone: one term per other drone in range, with the GP of
its (receiver type, source type) pair. The types are the ``vehicles`` parameter (one per
entry of ``drones``, as params/vehicles.yaml names them; the graph description fills it from
the scenario); untyped drones are ``"*"``.

The schedule is ``rate_hz`` of sim time (params/fly.yaml ``linearizer``): a LinGP for tick
t is published as soon as the odometry of every drone stamped t has arrived, i.e. it is
driven by the sim-time stamps rather than by a wall or ``/clock`` timer, so a lockstep run
gives the same LinGPs at the same ticks every time. Outputs are marked invalid (with the
reason) when there is no model yet or a position is missing, stale or not finite. With
``publish_without_model: false`` nothing is published before the first model; the latest
tick is then published when it arrives, so a lockstep run that starts with a model gives
the same messages whatever the start-up order.

Parameters: params/nodes.yaml ``/linearizer`` (+ fly.yaml).
"""

from __future__ import annotations

import math

import numpy as np

from lingp_mpc_msgs.msg import GPForceModel as GPForceModelMsg
from lingp_mpc_msgs.msg import LinearizedGP
from nav_msgs.msg import Odometry
from rclpy.node import Node

from lingp_mpc_ros.errors import LingpError, ParameterError
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.roles.linearizer import LinearizerCore
from lingp_mpc_ros.interfaces import fill_ros_message, force_model_from_msg, lingp_msg
from lingp_mpc_ros.interfaces.cdr_state import decode_odometry
from lingp_mpc_ros.nodes.common import LATCHED_QOS, LOCKSTEP_QOS, declare_parameters, run_node, vehicle_types_parameter


class LinearizerNode(Node):
    def __init__(self, cli_args: list[str] | None = None) -> None:
        super().__init__("linearizer", cli_args=cli_args)
        p = declare_parameters(self, "nodes.yaml", "linearizer")
        self.drones = [d for d in p["drones"] if d]
        self.controlled = [d for d in p["controlled"] if d]
        self.publish_without_model = bool(p["publish_without_model"])
        missing = set(self.controlled) - set(self.drones)
        if missing:
            raise ParameterError(f"linearizer: parameter controlled has {sorted(missing)}, which are not in drones={self.drones}")
        fly = load_fly_params()
        self.core = LinearizerCore(fly.linearizer, vehicle_types_parameter("linearizer", self.drones, p["vehicles"]))
        self.period_s = 1.0 / fly.linearizer.rate_hz
        self._pending: dict[float, set[str]] = {}
        self._last_tick = -math.inf
        self.create_subscription(GPForceModelMsg, "/gp/model", self._on_model, LATCHED_QOS)
        for d in self.drones:
            self.create_subscription(Odometry, f"/{d}/odom", lambda m, d=d: self._on_odom(d, m), LOCKSTEP_QOS, raw=True)
        # Latched: the LinGP of tick 0 goes out before the recorder may have matched.
        self._pubs = {d: self.create_publisher(LinearizedGP, f"/{d}/lingp", LOCKSTEP_QOS) for d in self.controlled}
        self.get_logger().info(f"linearizing for {self.controlled} at {fly.linearizer.rate_hz:g} Hz of sim time")

    def _on_model(self, msg: GPForceModelMsg) -> None:
        try:
            self.core.set_model(force_model_from_msg(msg))
        except LingpError as exc:
            self.get_logger().error(f"rejected GP model version {msg.version}: {exc}")
            return
        self.get_logger().info(f"GP model version {msg.version} ({msg.n_samples} samples, "
                               f"{len(msg.components)} type-pair components)")
        if self._last_tick > -math.inf:
            # Redo the latest tick with the new model: a controller waiting at that tick (e.g. the
            # first one, which may come before the latched model) then gets a valid LinGP.
            self._publish(self._last_tick)

    def _on_odom(self, drone: str, data: bytes) -> None:
        # Only the stamp and the position are needed: read them from the serialized message.
        try:
            odom = decode_odometry(data, f"/{drone}/odom")
        except LingpError:
            return  # unreadable: the pose goes stale and the output invalid
        t_s = odom.t_s
        self.core.update_pose(drone, t_s, np.array(odom.position_m))  # a non-finite one makes the output invalid
        k = round(t_s / self.period_s)
        if abs(t_s - k * self.period_s) > 1e-6 or t_s <= self._last_tick:
            return
        seen = self._pending.setdefault(t_s, set())
        seen.add(drone)
        if seen >= set(self.drones):
            self._publish(t_s)

    def _publish(self, t_s: float) -> None:
        self._last_tick = t_s
        if self.core.model is None and not self.publish_without_model:
            return  # a model is on its way (e.g. the estimator's initial model): publish with it
        self._pending = {t: s for t, s in self._pending.items() if t > t_s}
        for drone in self.controlled:
            value = self.core.linearize(t_s, drone, [n for n in self.drones if n != drone])
            self._pubs[drone].publish(fill_ros_message(LinearizedGP(), lingp_msg(value)))


def main(args: list[str] | None = None) -> int:
    return run_node(LinearizerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
