"""The ``mission`` node: flies a list of phases (collection flights, swaps) through the graph.

``scenario`` names the flight (params/planner.yaml): ``swap``, the paper's pair (collection:
the sweeps of fly.yaml ``collect`` of the upper drone over the lower one; the phase's
controller flies the lower drone, the upper one keeps its own), or a swarm scenario
(``swap_sss``, ``swap_sls``, ``k_over_one``: drones cf1 (lowest) .. cfN; collection: the
scenario itself flown with nominal LinMPC, as ``lingp collect --scenario``'s ``collect.mcap``;
the type-pair sweeps that command adds for mixed types need other vehicles than the graph's
and are not flown here; the phase's controller flies every drone).

For each phase it builds the plan, places it in sim time behind a transition from the
drones' current positions (:mod:`lingp_mpc_ros.experiments.mission`), sets the ``controller``
on the flown drones' ``mpc_controller`` nodes, publishes every drone's ``/cfN/reference``
(latched) and announces the phase on ``/mission/phase`` (std_msgs/String, JSON: name,
controller, drones, t_start_s, t_end_s, metric_window_s) so the bag can be cut into phases.
After a ``collect`` phase it calls ``/gp/refit`` for the samples up to the phase's end and
waits for the model. Sim time is read from the lowest drone's odometry stamps. When the last phase has
ended it publishes ``/mission/done`` and exits with code 0. Before the first phase it waits until the
``recorder_node`` subscribes to every published topic, the drones' odometry and answer
topics among them, so the bag holds the whole flight (nothing moves before: the controllers
wait for their references, the bridge for them).

Parameters: params/nodes.yaml ``/mission`` and params/planner.yaml ``/planner`` (``swap.dz_m``: the
pair swap's height difference; ``scenarios.<name>.dz_m``: a swarm scenario's).
"""

from __future__ import annotations

import json
import time
from typing import Optional

import numpy as np
from lingp_mpc_msgs.msg import LinearizedGP, TrajectoryReference
from lingp_mpc_msgs.srv import RefitModel
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from std_msgs.msg import String

from lingp_mpc_ros.errors import LingpError, ParameterError
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.experiments.mission import Phase, schedule
from lingp_mpc_ros.experiments.plans import collect_plan, scenario_plan, swap_plan
from lingp_mpc_ros.interfaces import fill_ros_message, trajectory_reference_msg
from lingp_mpc_ros.interfaces.cdr_state import decode_odometry
from lingp_mpc_ros.nodes.common import (
    INFRASTRUCTURE_TOPICS, LATCHED_QOS, background_settings, declare_parameters, run_node,
)
from lingp_mpc_ros.planning import planner_params_from_mapping
from lingp_mpc_ros.planning.scenarios import SCENARIOS, scenario_dz_m


class MissionNode(Node):
    def __init__(self) -> None:
        super().__init__("mission")
        params = declare_parameters(self, "nodes.yaml", "mission")
        self.phases = [Phase.parse(p) for p in params["phases"] if p]
        self.scenario = str(params["scenario"])
        if self.scenario not in SCENARIOS:
            raise ParameterError(f"mission: parameter scenario={self.scenario!r}: expected one of {SCENARIOS}")
        self.transition_s = float(params["transition_s"])
        self.lead_s = float(params["lead_s"])
        self.refit_after_collect = bool(params["refit_after_collect"])
        self.recorder_node = str(params["recorder_node"])
        self.recorder_wait_s = float(params["recorder_wait_s"])
        self.answer_topics = tuple(t for t in params["answer_topics"] if t)
        self.background = background_settings(params)
        if not self.phases:
            raise ParameterError("mission: parameter phases is empty; expected e.g. ['collect', 'swap:linmpc']")
        for name, value in (("transition_s", self.transition_s), ("lead_s", self.lead_s)):
            if not value > 0:
                raise ParameterError(f"mission: parameter {name}={value!r}: expected > 0 s")
        self.fly = load_fly_params()
        # planner.yaml's section is the mission's too: -p swap.dz_m:=0.4 flies the swaps 0.4 m apart.
        planner = declare_parameters(self, "planner.yaml", "planner")
        self.planner = planner_params_from_mapping(planner.nested(), planner.where)
        self.dz_m = scenario_dz_m(self.scenario, self.planner)
        if self.scenario == "swap":
            self.drones = (self.fly.lower_drone, self.fly.upper_drone)
            flown = self.drones[:1]  # the upper drone keeps its controller (the PID)
        else:
            self.drones = tuple(scenario_plan(self.scenario, self.planner).tracks)
            flown = self.drones
        self.sim_drone = self.drones[0]  # the lowest: its odometry stamps are the mission's sim time
        self.positions: dict[str, np.ndarray] = {}
        self.t_s = -1.0
        self.exit_code: Optional[int] = None  # set when the last phase ended; run_nodes then returns it
        self._failed = False                  # a step failed (refit): the mission goes on, exits with 1
        self._index = -1
        self._current = None
        self._refit_future = None
        self._t_end_s = 0.0
        self._ref_pubs = {d: self.create_publisher(TrajectoryReference, f"/{d}/reference", LATCHED_QOS) for d in self.drones}
        self._phase_pub = self.create_publisher(String, "/mission/phase", QoSProfile(depth=10))
        self._done_pub = self.create_publisher(String, "/mission/done", LATCHED_QOS)
        self._controller_params = [AsyncParameterClient(self, f"/{d}/mpc_controller") for d in flown]
        self._refit = self.create_client(RefitModel, "/gp/refit")
        for d in self.drones:
            # Only the latest state matters here (depth 1), read from the serialized message.
            self.create_subscription(Odometry, f"/{d}/odom", lambda m, d=d: self._on_odom(d, m), LATCHED_QOS, raw=True)
        # A first phase that flies with the GP starts only once a valid LinGP exists, so that it
        # never depends on whether the latched model reached the linearizer before tick 0.
        self._lingp_ready = self.phases[0].controller != "linmpc_lingp"
        self.create_subscription(LinearizedGP, f"/{self.sim_drone}/lingp", self._on_lingp, LATCHED_QOS)
        self._created_s = time.monotonic()
        self._recording = not self.recorder_node
        self.create_timer(0.02, self._advance)

    def _on_odom(self, drone: str, data: bytes) -> None:
        try:
            odom = decode_odometry(data, f"/{drone}/odom")
        except LingpError:
            return
        t_s = odom.t_s
        self.positions[drone] = np.array(odom.position_m)
        if drone == self.sim_drone:
            self.t_s = max(self.t_s, t_s)

    def _on_lingp(self, msg: LinearizedGP) -> None:
        self._lingp_ready = self._lingp_ready or bool(msg.valid)

    def _plan(self, phase: Phase):
        if self.scenario != "swap":
            return scenario_plan(self.scenario, self.planner)  # collect and swap: the scenario itself
        lower, upper = self.drones
        if phase.kind == "collect":
            return collect_plan(self.fly.collect, self.planner.swap.center_m, self.planner.control_period_s, lower, upper)
        return swap_plan(self.planner, self.dz_m, lower, upper)

    def _start_next(self) -> None:
        self._index += 1
        if self._index >= len(self.phases):
            # The planned end, not the instant this node noticed it (that depends on wall-clock timing).
            self._done_pub.publish(String(data=json.dumps({"t_end_s": self._t_end_s, "phases": len(self.phases)})))
            self.get_logger().info(f"mission done at t={self.t_s:.2f} s")
            self.exit_code = 1 if self._failed else 0
            return
        phase = self.phases[self._index]
        sched = schedule(phase, self._plan(phase), self.positions, self.t_s + self.lead_s, self.transition_s,
                         self.planner.control_period_s)
        for client in self._controller_params:
            client.set_parameters([Parameter("controller", value=phase.controller)])
        for d, track in sched.tracks.items():
            self._ref_pubs[d].publish(fill_ros_message(TrajectoryReference(), trajectory_reference_msg(track)))
        info = {"name": f"{self._index}:{phase.kind}", "kind": phase.kind, "controller": phase.controller,
                "scenario": self.scenario, "drones": list(self.drones),
                "dz_m": self.dz_m, "t_start_s": sched.t_start_s, "t_end_s": sched.t_end_s,
                "metric_window_s": list(sched.metric_window_s)}
        self._phase_pub.publish(String(data=json.dumps(info)))
        self.get_logger().info(f"phase {info['name']} with {phase.controller}: t = {sched.t_start_s:.2f} .. {sched.t_end_s:.2f} s")
        self._current = sched
        self._t_end_s = sched.t_end_s

    def _recorder_ready(self) -> bool:
        """True once the recorder subscribes to every published data topic (or after the wait limit)."""
        if self._recording:
            return True
        # Discovery is gradual: a topic this node has not seen yet cannot be checked, so the
        # drones' answer topics (their controllers are up) must be among those seen.
        published = {t for t, _ in self.get_topic_names_and_types()
                     if t not in INFRASTRUCTURE_TOPICS and self.get_publishers_info_by_topic(t)}
        expected = {f"/{d}/{name}" for d in self.drones for name in ("odom", *self.answer_topics)}
        missing = sorted(expected - published)
        for topic in sorted(published):
            if not any(i.node_name == self.recorder_node for i in self.get_subscriptions_info_by_topic(topic)):
                missing.append(topic)
        if not missing:
            self._recording = True
        elif time.monotonic() - self._created_s > self.recorder_wait_s:
            self.get_logger().warning(f"{self.recorder_node} does not record (or nobody publishes) {missing} after "
                                      f"{self.recorder_wait_s} s; starting anyway")
            self._recording = True
        return self._recording

    def _advance(self) -> None:
        if self.exit_code is not None or len(self.positions) < len(self.drones) or self.t_s < 0:
            return
        if self._current is None and self._index < 0 and not (self._recorder_ready() and self._lingp_ready):
            return
        if self._refit_future is not None:
            if not self._refit_future.done():
                return
            result = self._refit_future.result()
            self._refit_future = None
            if result is None or not result.success:
                self.get_logger().error(f"GP refit failed: {getattr(result, 'message', 'no answer')}")
                self._failed = True
            else:
                self.get_logger().info(f"GP model version {result.version} from {result.n_samples} samples")
            self._start_next()
            return
        if self._current is None:
            self._start_next()
            return
        if self.t_s < self._current.t_end_s:
            return
        finished, self._current = self._current, None
        if finished.phase.kind == "collect" and self.refit_after_collect:
            if not self._refit.wait_for_service(timeout_sec=5.0):
                self.get_logger().error("/gp/refit is not available: going on without a model")
                self._failed = True
                self._start_next()
                return
            # The samples of what was flown so far, the same in every run (the estimator may lag the sim).
            self._refit_future = self._refit.call_async(RefitModel.Request(until_s=float(finished.t_end_s)))
            return
        self._start_next()


def main(args: list[str] | None = None) -> int:
    return run_node(MissionNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
