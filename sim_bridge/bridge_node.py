"""The ``sim_bridge`` node: the in-process simulator served like Crazyswarm2 + Optitrack.

Publishes ``/clock`` (sim time, once per control period), ``/cfN/pose`` (PoseStamped from
the simulated mocap, stamped with the capture time, with its noise, latency and drops),
``/cfN/odom`` (Odometry, the onboard-estimate stand-in, every control period) and
``/cfN/sim_status`` (VehicleStatus: failsafe mode, bad-command counts). Subscribes
``/cfN/cmd_motors`` (MotorCommand, squared rotor speeds) and ``/cfN/cmd_position``
(PositionSetpoint, flown by the onboard cascaded PID), so some drones can fly setpoints
while others get motor commands. Services ``/sim/reset`` (ResetSimulation) and
``/sim/pause`` (std_srvs/SetBool).

Interfaces (``interface``): ``native`` as above; ``crazyswarm2`` serves exactly what Crazyswarm2
and motion_capture_tracking serve, so the same graph flies the simulator and real Crazyflies:
it publishes ``/poses`` (motion_capture_tracking_interfaces/NamedPoseArray, sensor-data QoS, one
frame per control period: each drone's newest mocap sample, stamped with its capture time) and
``/cfN/pose`` (PoseStamped), no ``/cfN/odom`` (Crazyswarm2 publishes none unless configured; the
controllers derive the state from mocap), and subscribes ``/cfN/cmd_full_state``
(crazyflie_interfaces/FullState, flown by the onboard tracking controller,
:mod:`sim_bridge.onboard_tracking`) and ``/cfN/cmd_position`` (crazyflie_interfaces/Position, flown
by the onboard PID). ``/clock`` and ``/cfN/sim_status`` stay: the simulator's time and truth, which
a real system does not have (on hardware the nodes run on the wall clock). In lockstep a command
answers the tick whose ``/poses`` stamp it carries; until every gated drone has answered once,
the tick's ``/poses`` is re-sent every ``POSES_RESEND_S`` (best effort: a late subscriber would
miss it).

Modes: ``lockstep`` publishes the state of tick k and steps once every gated drone has
answered with a command (motor command or setpoint) stamped at (or after) tick k's time,
or after ``lockstep_timeout_s`` of wall time (counted per drone and reported). Drones
listed in ``lockstep_drones`` are waited for without a timeout until their first answer,
so a run always starts at tick 0 whatever the start-up order. A tick's ``/cfN/pose`` and
``/cfN/sim_status``, which no controller waits on, go out when the next step begins, after
the odometry has been answered (a tick that waits sends them within two ``LOCKSTEP_POLL_S``);
``realtime``
steps on a wall-clock timer. Bad commands are clamped or rejected by the simulator core;
here they become throttled warnings naming the drone and the value.

The swarm is ``sim_config``'s, or with ``scenario`` set to a swarm scenario of params/planner.yaml
(``swap_sss``, ...) that scenario's drones, each of its vehicle type, at the scenario's start.

Parameters: ``params/bridge.yaml`` (also their defaults); the rates are ``params/timing.yaml``'s.
"""

from __future__ import annotations

import time
from collections import Counter

import numpy as np
from geometry_msgs.msg import PoseStamped
from lingp_mpc_msgs.msg import MotorCommand as MotorCommandMsg
from lingp_mpc_msgs.msg import PositionSetpoint, VehicleStatus
from lingp_mpc_msgs.srv import ResetSimulation
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from lingp_mpc_ros.nodes.common import LOCKSTEP_QOS
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool

from lingp_mpc_ros.interfaces import odometry_bytes, pose_bytes
from lingp_mpc_ros.interfaces.cdr_control import decode_motor_command, decode_position_setpoint, encode_vehicle_status
from lingp_mpc_ros.interfaces.cdr_state import encode_clock
from lingp_mpc_ros.interfaces.fields import seconds_to_ns, stamp_from_header
from lingp_mpc_ros.rotation import quaternion_to_rpy
from lingp_mpc_ros.nodes.common import declare_parameters, run_node
from lingp_mpc_ros.errors import LingpError, ParameterError
from sim_bridge.commands import FullStateCommand, MotorCommand, SetpointCommand
from sim_bridge.config import load_sim_config
from sim_bridge.mocap import MocapSample
from sim_bridge.swarm_sim import Scenario, StepResult, SwarmSim

MODES = ("lockstep", "realtime")
INTERFACES = ("native", "crazyswarm2")
#: crazyswarm2 lockstep: until every gated drone answered once, re-send the tick's /poses this often (wall s).
POSES_RESEND_S = 0.2
LOCKSTEP_POLL_S = 0.01
PRESETS = ("", "paper", "realistic")


def _scenario_drones(scenario: str) -> dict:
    """The sim config's ``drones`` of a swarm scenario (params/planner.yaml): types and start points."""
    from lingp_mpc_ros.experiments.plans import scenario_plan
    from lingp_mpc_ros.planning import load_planner_params
    from lingp_mpc_ros.planning.scenarios import SWARM_SCENARIOS

    if scenario not in SWARM_SCENARIOS:
        raise ParameterError(f"sim_bridge: parameter scenario={scenario!r}: expected one of {SWARM_SCENARIOS} "
                             "('' = the drones of sim_config)")
    return scenario_plan(scenario, load_planner_params()).sim_drones()


class SimBridge(Node):
    def __init__(self, cli_args: list[str] | None = None) -> None:
        super().__init__("sim_bridge", cli_args=cli_args)
        p = declare_parameters(self, "bridge.yaml", "sim_bridge")
        self._sim_config = str(p["sim_config"])
        preset = str(p["downwash_preset"])
        self._seed = int(p["seed"])
        self._mode = str(p["mode"])
        self._lockstep_timeout_s = float(p["lockstep_timeout_s"])
        gated = [n for n in p["lockstep_drones"] if n]
        scenario = str(p["scenario"])
        self._rtf = float(p["real_time_factor"])
        self._throttle_s = float(p["warn_throttle_s"])
        self._hover_start = bool(p["hover_start"])
        self._interface = str(p["interface"])
        if self._interface not in INTERFACES:
            raise ParameterError(f"sim_bridge: parameter interface={self._interface!r}: expected one of {INTERFACES}")
        if self._mode not in MODES:
            raise ParameterError(f"sim_bridge: parameter mode={self._mode!r}: expected one of {MODES}")
        if preset not in PRESETS:
            raise ParameterError(f"sim_bridge: parameter downwash_preset={preset!r}: expected one of {PRESETS}")
        for name, value in (("lockstep_timeout_s", self._lockstep_timeout_s), ("real_time_factor", self._rtf)):
            if not value > 0.0:
                raise ParameterError(f"sim_bridge: parameter {name}={value!r}: expected a positive number")
        overrides: dict = {"effects": {"downwash": {"preset": preset}}} if preset else {}
        if scenario:
            overrides["drones"] = _scenario_drones(scenario)
        self.sim = SwarmSim(load_sim_config(self._sim_config, overrides))
        self.names = self.sim.names
        unknown = set(gated) - set(self.names)
        if unknown:
            raise ParameterError(f"sim_bridge: parameter lockstep_drones has unknown drones {sorted(unknown)}; the swarm has {list(self.names)}")
        self._gated_fixed = tuple(gated)
        self.dt_s = self.sim.config.control_dt_s

        # Everything the bridge publishes is latched (LOCKSTEP_QOS): tick 0 goes out before the
        # other nodes have matched, and the bridge waits on it, so late subscribers (a controller,
        # the recorder) must still get it; their first answers are latched for the same reason.
        self._clock_pub = self.create_publisher(Clock, "/clock", LOCKSTEP_QOS)
        self._pose_pubs = {n: self.create_publisher(PoseStamped, f"/{n}/pose", LOCKSTEP_QOS) for n in self.names}
        self._status_pubs = {n: self.create_publisher(VehicleStatus, f"/{n}/sim_status", LOCKSTEP_QOS) for n in self.names}
        self._odom_pubs: dict = {}
        self._poses_pub = None
        if self._interface == "native":
            self._odom_pubs = {n: self.create_publisher(Odometry, f"/{n}/odom", LOCKSTEP_QOS) for n in self.names}
            # Commands arrive serialized and are read by interfaces.cdr_control: the 100 Hz path.
            for n in self.names:
                self.create_subscription(MotorCommandMsg, f"/{n}/cmd_motors", lambda m, n=n: self._on_motors(n, m), LOCKSTEP_QOS,
                                         raw=True)
                self.create_subscription(PositionSetpoint, f"/{n}/cmd_position", lambda m, n=n: self._on_setpoint(n, m),
                                         LOCKSTEP_QOS, raw=True)
        else:
            from crazyflie_interfaces.msg import FullState, Position
            from motion_capture_tracking_interfaces.msg import NamedPose, NamedPoseArray

            self._poses_pub = self.create_publisher(NamedPoseArray, "/poses", qos_profile_sensor_data)
            self._poses_msg, self._named_pose = NamedPoseArray, NamedPose
            system_default = QoSProfile(depth=10)  # Crazyswarm2's server subscribes with the system defaults
            for n in self.names:
                self.create_subscription(FullState, f"/{n}/cmd_full_state", lambda m, n=n: self._on_full_state(n, m),
                                         system_default)
                self.create_subscription(Position, f"/{n}/cmd_position", lambda m, n=n: self._on_cs2_position(n, m),
                                         system_default)
        self.create_service(ResetSimulation, "/sim/reset", self._on_reset)
        self.create_service(SetBool, "/sim/pause", self._on_pause)

        self._paused = False
        self._deferred: list[tuple[object, bytes]] = []  # (publisher, message) of the last tick, not yet sent
        self._deferred_wall_s = time.monotonic()  # when they were put aside
        self._reset(self._seed)
        if self._mode == "realtime":
            self.create_timer(self.dt_s / self._rtf, self._step_once)
        else:
            # Answers trigger the steps; this timer only serves the timeouts and the free run
            # before any drone is gated, so it need not wake the process at every tick.
            self.create_timer(LOCKSTEP_POLL_S, self._lockstep_poll_timer)
        self.create_timer(2.0, self._warn_unknown_drones)
        self.get_logger().info(
            f"simulating {list(self.names)} at {self.sim.config.physics_rate_hz:g} Hz physics, "
            f"{1.0 / self.dt_s:g} Hz control, mode {self._mode}, seed {self._seed}"
        )

    # ------------------------------------------------------------------ state
    def _reset(self, seed: int) -> None:
        self._send_deferred()  # the last episode's
        states = self.sim.reset(Scenario(hover_start=self._hover_start), seed=seed)
        self._pending: dict[str, object] = {}
        self._answered_ns: dict[str, int] = {}
        self._motor_drones: set[str] = set()
        self._timeouts = Counter()
        self._last_warning: dict[tuple[str, str], float] = {}
        self._tick_wall_s = time.monotonic()
        self._poses_sent_wall_s = self._tick_wall_s
        self._awaited_ns = self._tick_ns()
        # crazyswarm2: the mocap sees the drones at rest at t = 0 (the simulated stream starts with the first step).
        first = () if self._poses_pub is None else tuple(
            MocapSample(n, states.t_s, states.t_s, states.position_m[i], states.quaternion_xyzw[i])
            for i, n in enumerate(self.names))
        self._publish_state(states.t_s, states, states, mocap=first, result=None)
        self._send_deferred()  # nothing steps at once after a reset

    @property
    def gated_drones(self) -> tuple[str, ...]:
        return self._gated_fixed or tuple(sorted(self._motor_drones))

    def _tick_ns(self) -> int:
        return seconds_to_ns(self.sim.time_s)

    # --------------------------------------------------------------- commands
    def _read_command(self, name: str, topic: str, decode, data: bytes):
        """(stamp s, values) of a serialized command on ``/<name>/<topic>``; None (warned) if unreadable."""
        try:
            return decode(data, f"/{name}/{topic}")
        except LingpError as exc:
            self._warn(name, "unreadable", f"unreadable {topic} ({exc}); ignored")
            return None

    def _on_motors(self, name: str, data: bytes) -> None:
        # Values are not checked here: the simulator core clamps or rejects and counts them.
        command = self._read_command(name, "cmd_motors", decode_motor_command, data)
        if command is None:
            return
        stamp_s, omega_sq = command
        self._pending[name] = MotorCommand(omega_sq)
        self._motor_drones.add(name)
        self._answered_ns[name] = seconds_to_ns(stamp_s)
        if self._mode == "lockstep":
            self._lockstep_poll()

    def _on_setpoint(self, name: str, data: bytes) -> None:
        command = self._read_command(name, "cmd_position", decode_position_setpoint, data)
        if command is None:
            return
        stamp_s, point = command
        self._pending[name] = SetpointCommand(position_m=point[0:3], velocity_mps=point[3:6], yaw_rad=float(point[9]))
        # A setpoint stamped with the tick answers it, like a motor command.
        self._answered_ns[name] = seconds_to_ns(stamp_s)
        if self._mode == "lockstep" and name in self._gated_fixed:
            self._lockstep_poll()

    def _on_full_state(self, name: str, msg) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        try:
            yaw = float(quaternion_to_rpy(np.array([q.x, q.y, q.z, q.w]))[2]) if (q.x or q.y or q.z or q.w) else 0.0
        except LingpError:
            yaw = float("nan")  # the simulator core rejects and counts it (non_finite_setpoint)
        tw, acc = msg.twist, msg.acc
        self._on_command(name, stamp_from_header(msg), FullStateCommand(
            np.array([p.x, p.y, p.z]), np.array([tw.linear.x, tw.linear.y, tw.linear.z]),
            np.array([acc.x, acc.y, acc.z]), yaw, np.array([tw.angular.x, tw.angular.y, tw.angular.z])))

    def _on_cs2_position(self, name: str, msg) -> None:
        # Crazyswarm2's Position carries yaw in degrees (cflib's send_position_setpoint).
        self._on_command(name, stamp_from_header(msg),
                         SetpointCommand(np.array([msg.x, msg.y, msg.z]), np.zeros(3), float(np.radians(msg.yaw))))

    def _on_command(self, name: str, stamp_s: float, command) -> None:
        """A crazyswarm2 setpoint answering the tick ``stamp_s`` (s); every drone that sends one is gated."""
        self._pending[name] = command
        self._motor_drones.add(name)
        self._answered_ns[name] = seconds_to_ns(stamp_s)
        if self._mode == "lockstep":
            self._lockstep_poll()

    # ------------------------------------------------------------------ steps
    def _lockstep_poll_timer(self) -> None:
        if self._deferred and time.monotonic() - self._deferred_wall_s >= LOCKSTEP_POLL_S:
            self._send_deferred()  # a tick that waits (or a paused bridge) still gets its status out
        if self.gated_drones:
            self._lockstep_poll()
            return
        # Free run (nobody to wait for): as many steps as fit in half a poll period.
        deadline = time.monotonic() + 0.5 * LOCKSTEP_POLL_S
        while not self._paused and not self.gated_drones and time.monotonic() < deadline:
            self._step_once()

    def _lockstep_poll(self) -> None:
        if self._paused:
            return
        tick = self._awaited_ns
        waiting = [n for n in self.gated_drones if self._answered_ns.get(n, -1) < tick]
        if waiting:
            # A listed drone whose controller has never answered is still starting up: wait
            # for it without a timeout, so that a run starts at the same tick every time.
            if any(n not in self._answered_ns for n in waiting):
                if self._poses_pub is not None and time.monotonic() - self._poses_sent_wall_s > POSES_RESEND_S:
                    self._poses_sent_wall_s = time.monotonic()
                    self._poses_pub.publish(self._last_poses)
                return
            if time.monotonic() - self._tick_wall_s < self._lockstep_timeout_s:
                return
            for n in waiting:
                self._timeouts[n] += 1
                self._warn(n, "lockstep_timeout", f"no command for tick t={tick * 1e-9:.3f} s within {self._lockstep_timeout_s} s; stepping anyway")
        self._step_once()

    def _step_once(self) -> None:
        if self._paused:
            return
        self._send_deferred()  # before /clock moves on: the recorder logs them at their own tick
        result = self.sim.step(self._pending)
        self._pending = {}
        self._tick_wall_s = time.monotonic()
        for event in result.command_events:
            self._warn(event.drone, event.reason, f"bad motor command {event.reason}: {event.value}")
        for n in result.unknown_drones:
            self._warn(n, "unknown", "command for an unknown drone")
        self._publish_state(result.t_s, result.states, result.estimates, result.mocap, result)

    def _publish_state(self, t_s, states, estimates, mocap, result: StepResult | None) -> None:
        # /clock first (the recorder's log time), then what the controllers answer (odometry).
        # The rest (poses, statuses: no controller waits on them) is sent when the next step
        # begins (_send_deferred; in lockstep): each publish costs ~0.05-0.1 ms, and in one
        # process (params/layout.yaml) the controllers run only after this callback returns.
        # The state stream goes out serialized (interfaces.cdr_state): building rclpy's message
        # objects would cost more than the rest of the publish.
        self._clock_pub.publish(encode_clock(t_s))
        if self._poses_pub is None:
            self._awaited_ns = seconds_to_ns(t_s)  # native: the tick's time; crazyswarm2: _publish_poses sets it
        for i, n in enumerate(self._odom_pubs):  # native only: built in self.names order
            self._odom_pubs[n].publish(odometry_bytes(t_s, n, estimates.position_m[i], estimates.quaternion_xyzw[i],
                                                      estimates.velocity_mps[i], estimates.angular_velocity_body_radps[i]))
        if self._poses_pub is not None:
            self._publish_poses(mocap)
        self._deferred = [(self._pose_pubs[s.drone], pose_bytes(s.stamp_s, s.position_m, s.quaternion_xyzw)) for s in mocap]
        self._deferred += [(self._status_pubs[n], self._status(n, i, t_s, result)) for i, n in enumerate(self.names)]
        self._deferred_wall_s = time.monotonic()
        if self._mode != "lockstep":
            self._send_deferred()

    def _send_deferred(self) -> None:
        """Publish the last tick's poses and statuses (see :meth:`_publish_state`)."""
        deferred, self._deferred = self._deferred, []
        for publisher, data in deferred:
            publisher.publish(data)

    def _publish_poses(self, mocap) -> None:
        """One /poses frame of the period: each drone's newest sample, stamped with the newest capture time."""
        newest: dict[str, MocapSample] = {}
        for sample in mocap:
            if sample.drone not in newest or sample.stamp_s >= newest[sample.drone].stamp_s:
                newest[sample.drone] = sample
        if not newest:
            return  # no frame this period: no tick either; the last frame is answered, so the bridge steps on
        stamp_s = max(s.stamp_s for s in newest.values())
        msg = self._poses_msg()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(seconds_to_ns(stamp_s), 1_000_000_000)
        msg.header.frame_id = "world"
        for sample in newest.values():
            pose = self._named_pose(name=sample.drone)
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in sample.position_m)
            o = pose.pose.orientation
            o.x, o.y, o.z, o.w = (float(v) for v in sample.quaternion_xyzw)
            msg.poses.append(pose)
        self._awaited_ns = seconds_to_ns(stamp_s)
        self._last_poses = msg
        self._poses_pub.publish(msg)

    def _status(self, name: str, i: int, t_s: float, result: StepResult | None) -> bytes:
        """The serialized VehicleStatus of drone ``name`` (index ``i``) at ``t_s`` (s); before the first step, idle."""
        if result is None:
            return encode_vehicle_status(t_s, name, "idle", "", (), (), self._timeouts[name], np.zeros(4), np.zeros(3))
        mode = result.failsafe[i]
        source = "motor" if name in self._motor_drones else ("setpoint" if mode != "idle" else "")
        counts = result.command_counts.get(name, {})
        return encode_vehicle_status(t_s, name, mode, source, list(counts), list(counts.values()), self._timeouts[name],
                                     result.rotor_speed_radps[i], result.interaction_force_n[i])

    # ------------------------------------------------------------- services
    def _on_reset(self, request: ResetSimulation.Request, response: ResetSimulation.Response) -> ResetSimulation.Response:
        if request.scenario:
            response.success = False
            response.message = f"scenario {request.scenario!r}: named scenarios are not supported; start poses come from {self._sim_config}"
            return response
        self._reset(int(request.seed))
        response.success = True
        self.get_logger().info(f"reset with seed {request.seed}")
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self._paused = bool(request.data)
        if not self._paused:
            self._tick_wall_s = time.monotonic()
        response.success = True
        response.message = "paused" if self._paused else "running"
        return response

    # ------------------------------------------------------------- warnings
    def _warn(self, drone: str, reason: str, text: str) -> None:
        now = time.monotonic()
        key = (drone, reason)
        if now - self._last_warning.get(key, -np.inf) >= self._throttle_s:
            self._last_warning[key] = now
            self.get_logger().warning(f"{drone}: {text}")

    def _warn_unknown_drones(self) -> None:
        for topic, _ in self.get_topic_names_and_types():
            parts = topic.split("/")
            if len(parts) == 3 and parts[2] in ("cmd_motors", "cmd_position", "cmd_full_state") and parts[1] not in self.names:
                self._warn(parts[1], "unknown", f"commands published on {topic}, but the swarm is {list(self.names)}; ignored")

    def close(self) -> None:
        try:
            self._send_deferred()  # the last tick's, if the stop came within a poll period of it
        finally:
            self.sim.close()


def main(args: list[str] | None = None) -> int:
    return run_node(SimBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())
