"""The ``mpc_controller`` node: one drone's LinMPC(-LinGP) (or PID setpoint) controller.

Thin: ``/cfN/odom`` -> state x -> :class:`~lingp_mpc_ros.roles.drone_controller.DroneController`
(the same core the in-process runner uses) -> ``/cfN/cmd_motors`` + ``/cfN/status``. With
``controller: pid`` it sends the reference as ``/cfN/cmd_position`` setpoints instead, for
the simulator's onboard PID (the PID baseline).

Every command answers one odometry tick and carries its stamp (the bridge's lockstep).
Inputs and what happens when they are bad:

- ``/cfN/reference``: until the first one arrives the node does not answer (the drone
  rests; the bridge waits for a listed drone); a malformed one is rejected and logged, the
  previous one stays;
- the first answer waits up to ``startup_wait_s`` for the first LinGP (``linmpc_lingp``) and
  every neighbour's reference, which are latched but may still be on their way;
- ``/cfN/lingp``: at the LinGP ticks (``rate_hz`` of params/fly.yaml ``linearizer``) the node
  waits up to ``lingp_wait_s`` of wall time for that tick's LinGP, so lockstep runs are
  reproducible; older than ``lingp_max_age_s`` (0.3 s) or invalid -> nominal MPC, flagged;
- ``/cfM/odom`` of each of the ``neighbours`` (K >= 0): tick k uses the sample of tick k-1,
  and waits up to ``neighbour_wait_s`` of wall time for all of them (the bridge published
  them before stepping, but DDS may hand them over after this drone's tick-k odometry), so
  lockstep runs are reproducible; stale -> no prediction for that neighbour;
- a NaN or malformed own odometry -> the hover command and ``FAILSAFE_HOLD``.

Interfaces (``interface``): ``native`` as above. ``crazyswarm2`` speaks what a real Crazyflie
under Crazyswarm2 and a motion-capture system speak, so the same node flies the simulator's
crazyswarm2 interface and hardware:

- state: ``/poses`` (motion_capture_tracking_interfaces/NamedPoseArray, sensor-data QoS), this
  drone's entry through :class:`~lingp_mpc_ros.roles.mocap_state.MocapStateFilter` (velocity and
  body rates from the poses; Crazyswarm2 publishes no odometry by default). The node republishes
  that state as ``/cfN/odom`` (nav_msgs/Odometry, stamped with the mocap frame's capture time):
  the one path by which the linearizer, the force estimator, the mission and the neighbours'
  controllers get it, as in native mode. Every frame is a tick, answered stamped with its time;
  a re-sent frame (same stamp) gets the same answer again.
- command: ``/cfN/cmd_full_state`` (crazyflie_interfaces/FullState) from the MPC's plan
  ``full_state_lead_steps`` control periods ahead (:func:`~lingp_mpc_ros.roles.full_state.full_state_from_plan`:
  pose and twist of x_L, and as ``acc`` the acceleration the planned rotor input u_L produces
  beyond gravity). The onboard controller must be a full-state tracking one (firmware
  ``stabilizer.controller`` 2, Mellinger, or 4, Brescianini; the simulator's
  :mod:`sim_bridge.onboard_tracking`): it adds ``acc`` to its thrust, so the MPC's compensation of
  the predicted downwash (the LinGP term) reaches the rotors, and its own feedback corrects only
  what the MPC did not predict. Why not attitude + thrust on ``cmd_vel_legacy``: its thrust is a
  0-60000 PWM number (a per-drone, battery-dependent map to newtons) and it leaves the attitude
  loop without rate feed-forward; a full state keeps the units SI and the drone's own 500 Hz
  attitude loop. The lead covers the mocap latency: the MPC starts from a pose captured that
  long ago (in the simulator 2 periods: 12 ms latency, delivered at the next tick), so x_L is the
  planned state for now. ``controller: pid`` sends the reference as ``/cfN/cmd_position``
  (crazyflie_interfaces/Position, yaw in degrees) to the onboard PID (``stabilizer.controller`` 1).
- the MPC's planned input u_L (never sent to a drone) goes to ``/cfN/mpc_motors``
  (MotorCommand, stamped with the time it is meant for): the force estimator's thrust, since the
  onboard thrust is not on the wire.

Parameters: params/nodes.yaml ``/mpc_controller`` (+ mpc.yaml, fly.yaml; ``vehicle`` replaces
mpc.yaml's model by that type's of params/vehicles.yaml, the drone's own belief). ``controller``
may be changed at run time (``ros2 param set``), e.g. by a supervisor between episodes.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
from lingp_mpc_msgs.msg import ControllerStatus as ControllerStatusMsg
from lingp_mpc_msgs.msg import LinearizedGP, MotorCommand, PositionSetpoint, TrajectoryReference
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data

from lingp_mpc_ros.control import LinMpcController, load_mpc_params
from lingp_mpc_ros.control.mpc_params import mpc_params_for_vehicle
from lingp_mpc_ros.errors import LingpError, ParameterError
from lingp_mpc_ros.roles.drone_controller import CONTROLLERS, DroneController
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.roles.mocap_state import MocapFilterParams, MocapStateFilter
from lingp_mpc_ros.roles.full_state import full_state_from_plan
from lingp_mpc_ros.rotation import rpy_to_quaternion
from lingp_mpc_ros.roles.tick_gate import HeldTick, TickGate, TickWaits
from lingp_mpc_ros.interfaces import (
    FAILSAFE_HOLD, ControllerStatus, fill_ros_message, lingp_from_msg, odometry_bytes,
    state_from_raw_odometry, trajectory_reference_from_msg,
)
from lingp_mpc_ros.interfaces.fields import header, quaternion, stamp_from_header, vector3
from lingp_mpc_ros.interfaces.cdr_control import encode_controller_status, encode_motor_command, encode_position_setpoint
from lingp_mpc_ros.interfaces.cdr_state import decode_odometry, stamp_of
from lingp_mpc_ros.nodes.common import LATCHED_QOS, LOCKSTEP_QOS, declare_parameters, run_node

ALL_CONTROLLERS = CONTROLLERS + ("pid",)
INTERFACES = ("native", "crazyswarm2")


class MpcControllerNode(Node):
    def __init__(self, cli_args: list[str] | None = None) -> None:
        super().__init__("mpc_controller", cli_args=cli_args)
        p = declare_parameters(self, "nodes.yaml", "mpc_controller")
        self.drone = str(p["drone"])
        self.neighbours = tuple(n for n in p["neighbours"] if n)
        if self.drone in self.neighbours or len(set(self.neighbours)) != len(self.neighbours):
            raise ParameterError(f"mpc_controller: parameter neighbours={list(self.neighbours)!r}: expected distinct "
                                 f"drone names other than drone={self.drone!r}")
        controller = str(p["controller"])
        waits = TickWaits(float(p["lingp_wait_s"]), float(p["neighbour_wait_s"]), float(p["startup_wait_s"]))
        self._check_controller(controller)
        fly = load_fly_params()
        mpc = LinMpcController(mpc_params_for_vehicle(load_mpc_params(), str(p["vehicle"])))
        self.dt_s = mpc.params.control_period_s
        self.gate = TickGate(self.dt_s, 1.0 / fly.linearizer.rate_hz, waits, self.neighbours)
        self.core = DroneController(self.drone, mpc, controller if controller != "pid" else "linmpc", fly.controller)
        self.controller = controller
        self.reference = None
        self.neighbour_references: dict[str, object] = {n: None for n in self.neighbours}
        self._neighbour_odoms: dict[str, list[tuple[float, np.ndarray]]] = {n: [] for n in self.neighbours}
        self._unanswered: Optional[bytes] = None  # a serialized Odometry
        self.interface = str(p["interface"])
        if self.interface not in INTERFACES:
            raise ParameterError(f"mpc_controller: parameter interface={self.interface!r}: expected one of {INTERFACES}")
        self.lead_steps = int(p["full_state_lead_steps"])
        if not 0 <= self.lead_steps < mpc.horizon:
            raise ParameterError(f"mpc_controller: parameter full_state_lead_steps={self.lead_steps!r}: expected "
                                 f"0 .. {mpc.horizon - 1} (the MPC's horizon is {mpc.horizon})")
        self._model = mpc.params.model

        # The inputs of a tick may arrive in any order: the gate holds the tick until they are there.
        for n in self.neighbours:
            self.create_subscription(Odometry, f"/{n}/odom", lambda m, n=n: self._on_neighbour_odom(n, m), LOCKSTEP_QOS,
                                     raw=True)
            self.create_subscription(TrajectoryReference, f"/{n}/reference", lambda m, n=n: self._on_neighbour_reference(n, m),
                                     LATCHED_QOS)
        self.create_subscription(TrajectoryReference, f"/{self.drone}/reference", self._on_reference, LATCHED_QOS)
        self.create_subscription(LinearizedGP, f"/{self.drone}/lingp", self._on_lingp, LOCKSTEP_QOS)
        if self.interface == "native":
            # Odometry arrives serialized and is read by interfaces.cdr_state: the 100 Hz path.
            self.create_subscription(Odometry, f"/{self.drone}/odom", self._on_odom, LOCKSTEP_QOS, raw=True)
            self._motor_pub = self.create_publisher(MotorCommand, f"/{self.drone}/cmd_motors", LOCKSTEP_QOS)
            self._setpoint_pub = self.create_publisher(PositionSetpoint, f"/{self.drone}/cmd_position", LOCKSTEP_QOS)
        else:
            from crazyflie_interfaces.msg import FullState, Position
            from motion_capture_tracking_interfaces.msg import NamedPoseArray

            self._full_state, self._position = FullState, Position
            self._mocap = MocapStateFilter(MocapFilterParams(float(p["mocap_alpha"]), float(p["mocap_beta"]),
                                                             float(p["mocap_max_gap_s"])))
            self._last_answer = None  # (stamp s, publisher, message) of the last answer: a re-sent frame gets it again
            self.create_subscription(NamedPoseArray, "/poses", self._on_poses, qos_profile_sensor_data)
            self._odom_pub = self.create_publisher(Odometry, f"/{self.drone}/odom", LOCKSTEP_QOS)
            system_default = QoSProfile(depth=10)  # what Crazyswarm2's server subscribes with
            self._motor_pub = self.create_publisher(MotorCommand, f"/{self.drone}/mpc_motors", LOCKSTEP_QOS)
            self._full_state_pub = self.create_publisher(FullState, f"/{self.drone}/cmd_full_state", system_default)
            self._setpoint_pub = self.create_publisher(Position, f"/{self.drone}/cmd_position", system_default)
        self._status_pub = self.create_publisher(ControllerStatusMsg, f"/{self.drone}/status", QoSProfile(depth=100))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        # Only ends an input wait (lingp_wait_s, neighbour_wait_s: 0.2 s): a coarse timer keeps the wake-ups few.
        self.create_timer(0.05, self._check_wait)
        self.get_logger().info(f"{self.drone}: {controller} (backend {mpc.backend_name}, horizon {mpc.horizon}), waiting for a reference")

    # ------------------------------------------------------------ parameters
    @staticmethod
    def _check_controller(value: str) -> None:
        if value not in ALL_CONTROLLERS:
            raise ParameterError(f"mpc_controller: parameter controller={value!r}: expected one of {ALL_CONTROLLERS}")

    def _on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == "controller":
                try:
                    self._check_controller(str(p.value))
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
                self.controller = str(p.value)
                self.core.controller = self.controller if self.controller != "pid" else "linmpc"
                self.get_logger().info(f"{self.drone}: controller is now {self.controller}")
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------------- inputs
    def _on_poses(self, msg) -> None:
        """A mocap frame (crazyswarm2): this drone's pose -> the filter -> /cfN/odom -> a tick."""
        t_s = stamp_from_header(msg)
        entry = next((e.pose for e in msg.poses if e.name == self.drone), None)
        if entry is None:
            return  # not seen in this frame: no tick (a real system's controller skips it too)
        if self._last_answer is not None and abs(self._last_answer[0] - t_s) < 1e-9:
            self._last_answer[1].publish(self._last_answer[2])
            return
        p, q = entry.position, entry.orientation
        if not self._mocap.update(t_s, np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])):
            return  # out of order or not finite: the filter keeps its state
        x = self._mocap.state()
        data = odometry_bytes(t_s, self.drone, x[0:3], self._mocap.quaternion_xyzw, x[6:9], x[9:12])
        self._odom_pub.publish(data)
        self._on_odom(data)

    def _on_reference(self, msg: TrajectoryReference) -> None:
        try:
            first = self.reference is None
            self.reference = trajectory_reference_from_msg(msg)
        except LingpError as exc:
            self.get_logger().error(f"{self.drone}: rejected a malformed reference ({exc}); keeping the previous one")
            return
        if first and self._unanswered is not None:
            # The bridge has been waiting on this tick since before the reference came.
            odom, self._unanswered = self._unanswered, None
            self._on_odom(odom)

    def _on_neighbour_reference(self, neighbour: str, msg: TrajectoryReference) -> None:
        try:
            self.neighbour_references[neighbour] = trajectory_reference_from_msg(msg)
        except LingpError as exc:
            self.get_logger().error(f"{self.drone}: rejected a malformed reference of {neighbour} ({exc})")
            return
        self._answer(self.gate.note_neighbour_reference(neighbour, self._uses_lingp))

    def _on_neighbour_odom(self, neighbour: str, data: bytes) -> None:
        # Only the stamp and the position are used: read them from the serialized message.
        try:
            odom = decode_odometry(data, f"/{neighbour}/odom")
        except LingpError:
            return  # a broken neighbour state is simply not used; the prediction goes stale
        t_s = odom.t_s
        odoms = self._neighbour_odoms[neighbour]
        odoms.append((t_s, np.array(odom.position_m)))
        del odoms[:-4]
        self._answer(self.gate.note_neighbour_odometry(neighbour, t_s, self._uses_lingp))

    def _on_lingp(self, msg: LinearizedGP) -> None:
        try:
            lingp = lingp_from_msg(msg)
        except LingpError as exc:
            self.get_logger().warning(f"{self.drone}: rejected a malformed LinGP ({exc})", throttle_duration_sec=1.0)
            return
        self.core.set_lingp(lingp)
        self._answer(self.gate.note_lingp(lingp.t_s, self._uses_lingp))

    def _on_odom(self, data: bytes) -> None:
        if self.reference is None:
            self._unanswered = data
            return
        try:
            t_s, x = state_from_raw_odometry(data)
        except LingpError as exc:
            try:
                t_s = stamp_of(data, f"/{self.drone}/odom")
            except LingpError:
                self.get_logger().error(f"{self.drone}: unreadable odometry ({exc}): not answered", throttle_duration_sec=1.0)
                return  # no stamp, no tick to answer: the bridge's lockstep timeout steps on
            x = np.full(12, np.nan)
            self.get_logger().error(f"{self.drone}: bad odometry at t={t_s:.3f} s ({exc}): holding", throttle_duration_sec=1.0)
        held = self.gate.take_held()
        if held is not None:
            self._end_wait(held, "the next odometry came first")  # every tick gets its answer, in order
        usable = bool(np.all(np.isfinite(x)))  # a bad state holds (the safe command) at once
        if usable and self.gate.hold(t_s, x, self._uses_lingp):
            return
        self._control(t_s, x)

    @property
    def _uses_lingp(self) -> bool:
        return self.controller == "linmpc_lingp"

    def _answer(self, held: Optional[HeldTick]) -> None:
        """Answer a tick the gate released (its inputs arrived)."""
        if held is not None:
            self._control(held.t_s, held.payload)

    def _check_wait(self) -> None:
        held = self.gate.expire()
        if held is not None:
            self._end_wait(held, "time is up")

    def _end_wait(self, held: HeldTick, why: str) -> None:
        missing = " and ".join(what for what, _ in self.gate.missing(held.t_s, self._uses_lingp)) or "input"
        self.get_logger().warning(f"{self.drone}: no {missing} for t={held.t_s:.2f} s ({why}); going on with the last one",
                                  throttle_duration_sec=1.0)
        self._control(held.t_s, held.payload)

    # --------------------------------------------------------------- control
    def _control(self, t_s: float, x: np.ndarray) -> None:
        """Answer the tick at ``t_s`` (s) for the state ``x`` (12,) (NaN when the odometry was bad)."""
        self.gate.mark_answered()
        for name, odoms in self._neighbour_odoms.items():
            for t_nb, p_nb in reversed(odoms):
                if t_nb <= t_s - self.dt_s + 1e-9:
                    self.core.set_neighbour_pose(name, t_nb, p_nb)
                    break
        if self.controller == "pid":
            self._fly_setpoint(t_s, x)
            return
        try:
            out = self.core.step(t_s, x, self.reference, self.neighbour_references)
            u_sq, status, result = out.u_sq, out.status, out.result
        except LingpError as exc:  # malformed inputs reached the core: hold rather than crash
            u_sq, result = self.core.hover_command_sq, None
            status = ControllerStatus(t_s, self.drone, self.controller, np.full(3, np.nan), 0.0, 0, False, "not run",
                                      False, -1.0, FAILSAFE_HOLD, f"controller input rejected ({exc}): holding")
        if status.failsafe == FAILSAFE_HOLD:
            self.get_logger().warning(f"{self.drone}: {status.message}", throttle_duration_sec=1.0)
        # Serialized here (interfaces.cdr_control): message objects cost a third of each publish.
        if self.interface == "native":
            self._motor_pub.publish(encode_motor_command(t_s, self.drone, u_sq))
        else:
            self._send_full_state(t_s, result if status.failsafe != FAILSAFE_HOLD else None)
        self._status_pub.publish(encode_controller_status(status))

    def _send_full_state(self, t_s: float, result) -> None:
        """cmd_full_state of the tick ``t_s`` from the MPC's plan ``full_state_lead_steps`` ahead (see the module docstring).

        Without a usable plan (a held or failed step) the reference at the lead time is sent:
        the onboard controller then tracks the reference itself.
        """
        lead = self.lead_steps
        t_lead = t_s + lead * self.dt_s
        sp = None if result is None else full_state_from_plan(result.predicted_states, result.predicted_inputs_sq, lead,
                                                              self._model)
        if sp is not None:
            position, rpy, velocity, rates, acc = (sp.position_m, sp.rpy_rad, sp.velocity_mps,
                                                   sp.angular_velocity_body_radps, sp.acceleration_mps2)
            u_lead = result.predicted_inputs_sq[lead]
            self._motor_pub.publish(encode_motor_command(t_lead, self.drone, u_lead))
        else:
            row = self.reference.at(t_lead)[0]
            position, velocity, acc = row[0:3], row[3:6], row[6:9]
            rpy, rates = np.array([0.0, 0.0, row[9]]), np.zeros(3)
        msg = fill_ros_message(self._full_state(), {
            "header": header(t_s, "world"),
            "pose": {"position": vector3(position), "orientation": quaternion(rpy_to_quaternion(rpy))},
            "twist": {"linear": vector3(velocity), "angular": vector3(rates)},
            "acc": vector3(acc)})
        self._full_state_pub.publish(msg)
        self._last_answer = (t_s, self._full_state_pub, msg)

    def _fly_setpoint(self, t_s: float, x: np.ndarray) -> None:
        row = self.reference.at(t_s)[0]
        if self.interface == "native":
            self._setpoint_pub.publish(encode_position_setpoint(t_s, "world", row))
        else:
            # Crazyswarm2's Position: no velocity feed-forward; yaw in degrees. The pose is
            # mocap's, lead_steps old: the setpoint is the reference for now.
            row = self.reference.at(t_s + self.lead_steps * self.dt_s)[0]
            msg = self._position(x=float(row[0]), y=float(row[1]), z=float(row[2]), yaw=float(np.degrees(row[9])))
            msg.header = fill_ros_message(msg.header, header(t_s, "world"))
            self._setpoint_pub.publish(msg)
            self._last_answer = (t_s, self._setpoint_pub, msg)
        finite = bool(np.all(np.isfinite(x)))
        status = ControllerStatus(t_s, self.drone, "pid", x[0:3] - row[0:3] if finite else np.full(3, np.nan), 0.0, 0,
                                  True, "onboard PID", False, -1.0, 0 if finite else FAILSAFE_HOLD,
                                  "" if finite else "state not finite (the onboard PID uses its own estimate)")
        self._status_pub.publish(encode_controller_status(status))


def main(args: list[str] | None = None) -> int:
    return run_node(MpcControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
