"""The in-process closed loop: SwarmSim + controllers + planner + linearizer, logged like the ROS graph.

One loop iteration at control instant t_k (sim time):

1. mocap poses delivered during the last period -> ``/cfN/pose`` (log time = arrival) ->
   linearizer and the controllers' neighbour positions;
2. ``/clock``; onboard estimate -> ``/cfN/odom`` -> state x (through the same converters
   the nodes use);
3. linearizer tick (10 Hz of sim time) -> ``/cfN/lingp`` -> controllers;
4. each drone's controller -> ``/cfN/cmd_motors`` + ``/cfN/status`` (MPC), or
   ``/cfN/cmd_position`` (``pid``: the simulator's onboard PID flies the reference);
5. the simulator advances one control period with those commands.

``/gp/model`` (when a model is given) and every ``/cfN/reference`` are written once at t = 0.
Every message goes message dict -> core -> message dict, so the bag has the topics and types
of the ROS graph. ``/clock`` is written once per control period (the bridge publishes it per
physics step; consumers only need the control instants).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from lingp_mpc_ros.bag import BagWriter
from lingp_mpc_ros.control import LinMpcController, MpcParams, load_mpc_params
from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.roles.drone_controller import DroneController
from lingp_mpc_ros.control.mpc_params import mpc_params_for_vehicle
from lingp_mpc_ros.control.nmpc_params import NmpcParams
from lingp_mpc_ros.roles.fly_params import FlyParams, load_fly_params
from lingp_mpc_ros.roles.force_estimator import ForceEstimatorCore
from lingp_mpc_ros.roles.linearizer import LinearizerCore
from lingp_mpc_ros.experiments.metrics import FlightLog, FlightMetrics, compute_metrics
from lingp_mpc_ros.experiments.plans import FlightPlan
from lingp_mpc_ros.gp.model import GPModel
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel
from lingp_mpc_ros.interfaces import topics
from lingp_mpc_ros.interfaces.command_msgs import motor_command_from_msg, motor_command_msg, position_setpoint_msg
from lingp_mpc_ros.interfaces.fields import seconds_to_ns
from lingp_mpc_ros.interfaces.gp_model_msgs import force_model_from_msg, force_model_msg
from lingp_mpc_ros.interfaces.lingp_msgs import LinGPTerm, StampedLinGP, lingp_from_msg, lingp_msg
from lingp_mpc_ros.interfaces.reference_msgs import trajectory_reference_msg
from lingp_mpc_ros.interfaces.state_msgs import (
    clock_msg, odometry_from_msg, odometry_from_state, pose_msg, state_from_odometry,
)
from lingp_mpc_ros.interfaces.status_msgs import FAILSAFE_HOLD, FAILSAFE_LQR, FAILSAFE_NOMINAL_MPC, status_msg

CONTROLLER_CHOICES = ("pid", "linmpc", "linmpc_lingp", "mpc_lingp", "mpc_fullgp", "oracle")
#: Controllers that need a GP model (``gp_model``).
NEEDS_GP = ("linmpc_lingp", "mpc_lingp", "mpc_fullgp")
PRESETS = ("paper", "realistic")


@dataclasses.dataclass(frozen=True)
class FlightResult:
    """Metrics, the per-step log and the bag written (None if not recorded)."""

    metrics: FlightMetrics
    log: FlightLog
    bag_path: Optional[Path]
    controller: str
    preset: str
    seed: int
    #: (K, n, 3) the simulator's TRUE downwash per drone and control period (N, world); for
    #: reporting and the oracle row only, never for the GP.
    interaction_force_n: Optional[np.ndarray] = None


def _single_component(model):
    """A swarm model of one component as that component's GPModel (what the message carries)."""
    if isinstance(model, SwarmForceModel) and len(model.keys) == 1:
        (key,) = model.keys
        return dataclasses.replace(model.components[key], model_version=model.model_version)
    return model


def sim_overrides(preset: str, extra: Optional[dict] = None) -> dict:
    """Overrides of params/sim.yaml for the downwash ``preset`` (the rates are params/timing.yaml's)."""
    from sim_bridge.config import deep_merge

    if preset not in PRESETS:
        raise ParameterError(f"preset = {preset!r}: expected one of {PRESETS}")
    return deep_merge({"effects": {"downwash": {"preset": preset}}}, extra)


class _Recorder:
    """BagWriter.write_object with sim-time stamps, or nothing when not recording."""

    def __init__(self, path: Optional[Path]) -> None:
        self.bag = BagWriter(path) if path is not None else None

    def __call__(self, topic: str, kind: str, msg: dict, t_s: float) -> None:
        if self.bag is not None:
            self.bag.write_object(topic, topics.TYPES[kind], msg, seconds_to_ns(t_s))

    def metadata(self, name: str, values: dict) -> None:
        if self.bag is not None:
            self.bag.add_metadata(name, values)

    def close(self) -> None:
        if self.bag is not None:
            self.bag.close()


def run_flight(plan: FlightPlan, controller: str, preset: str = "realistic", seed: int = 0,
               gp_model: Optional[GPModel] = None, bag_path: Optional[Path] = None,
               fly: Optional[FlyParams] = None, mpc_params: Optional[MpcParams] = None,
               sim_extra_overrides: Optional[dict] = None, upper_controller: Optional[str] = None,
               nmpc_params: Optional[NmpcParams] = None,
               estimator: Optional[ForceEstimatorCore] = None,
               linmpc_factory: Optional[Callable[[str, MpcParams], object]] = None,
               on_second: Optional[Callable[[float], None]] = None) -> FlightResult:
    """Fly ``plan`` in the simulator with ``controller`` and return its metrics.

    Parameters
    ----------
    plan
        Reference tracks of every simulated drone (the swarm of params/sim.yaml must have them).
    controller
        Controller of the LOWER drone (``fly.lower_drone``) and, unless ``upper_controller`` is
        given, of every drone: ``pid`` (the onboard PID flies the reference), ``linmpc``
        (nominal), ``linmpc_lingp``, ``mpc_lingp`` / ``mpc_fullgp`` (the nonlinear MPC
        baselines, :class:`~lingp_mpc_ros.control.nmpc.NonlinearMpcController`) or ``oracle``
        (LinMPC with the simulator's TRUE interaction force of the last period as the affine
        term c, D = 0: an upper bound on force knowledge, not a learnable controller).
    preset
        Downwash preset of the simulator: ``paper`` or ``realistic``.
    seed
        Simulator seed (noise, per-drone randomness).
    gp_model
        Force model for the linearizer; required for ``linmpc_lingp``.
    bag_path
        Write the MCAP log here (None: do not record).
    fly, mpc_params
        Defaults: params/fly.yaml and params/mpc.yaml.
    sim_extra_overrides
        Further overrides of params/sim.yaml (e.g. switch the downwash off).
    upper_controller
        Controller of the other drones (default: ``controller``).
    nmpc_params
        SQP settings of the nonlinear MPC rows (default params/nmpc.yaml).
    estimator
        If given, fed with every ``/cfN/odom``, ``/cfN/cmd_motors`` and ``/cfN/pose`` message
        of the flight exactly as the ``gp_force_estimator`` node is, so that
        ``estimator.samples()`` gives the flight's interaction samples.
    linmpc_factory
        ``(drone, mpc_params) -> controller`` for the ``linmpc``/``linmpc_lingp``/``oracle``
        roles instead of :class:`LinMpcController` (e.g. the C step,
        :class:`~lingp_mpc_ros.onchip.host.CLinMpcController`); same ``step`` interface.
    on_second
        Called with the sim time (s) after each simulated second (a command's progress).
    """
    from sim_bridge.commands import MotorCommand, SetpointCommand
    from sim_bridge.config import load_sim_config
    from sim_bridge.swarm_sim import Scenario, SwarmSim

    upper_controller = controller if upper_controller is None else upper_controller
    for name, value in (("controller", controller), ("upper_controller", upper_controller)):
        if value not in CONTROLLER_CHOICES:
            raise ParameterError(f"{name} = {value!r}: expected one of {CONTROLLER_CHOICES}")
        if value in NEEDS_GP and gp_model is None:
            raise ParameterError(f"{name} = {value!r} needs a GP model (--gp model.npz); got none")
    fly = fly or load_fly_params()
    mpc_params = mpc_params or load_mpc_params()
    if plan.vehicles:
        # A swarm scenario: the simulator flies exactly the plan's drones, of the plan's types.
        sim_extra_overrides = {**(sim_extra_overrides or {}), "drones": plan.sim_drones()}
    cfg = load_sim_config(overrides=sim_overrides(preset, sim_extra_overrides))
    dt = cfg.control_dt_s
    if abs(mpc_params.control_period_s - dt) > 1e-12:
        raise ParameterError(f"mpc control_period_s = {mpc_params.control_period_s} s but the simulator's control "
                             f"period is {dt} s: expected the same period")
    for name, track in plan.tracks.items():
        if abs(track.dt_s - dt) > 1e-12:
            raise ParameterError(f"plan track {name}: dt_s = {track.dt_s} s, expected the control period {dt} s")
    names = cfg.drone_names
    missing = [n for n in names if n not in plan.tracks]
    if missing:
        raise ParameterError(f"plan {plan.name!r} has no track for simulated drone(s) {missing}")
    if fly.lower_drone not in names:
        raise ParameterError(f"fly.lower_drone = {fly.lower_drone!r}: not in the simulated swarm {list(names)}")

    record = _Recorder(bag_path)
    sim = SwarmSim(cfg)
    try:
        roles = {d: (controller if d == fly.lower_drone else upper_controller) for d in names}
        return _fly(sim, cfg, plan, roles, controller, preset, seed, gp_model, fly, mpc_params, nmpc_params,
                    estimator, record, bag_path, MotorCommand, SetpointCommand, Scenario, linmpc_factory, on_second)
    finally:
        record.close()
        sim.close()


def _make_controller(drone: str, role: str, gp_model, fly: FlyParams, mpc_params: MpcParams,
                     nmpc_params: Optional[NmpcParams], vehicle_types: dict[str, str],
                     linmpc_factory=None) -> DroneController:
    """The DroneController of one drone for ``role`` (not ``pid``); ``vehicle_types`` picks each
    neighbour's component of a swarm model for MPC-FullGP."""
    if role in ("mpc_lingp", "mpc_fullgp"):
        from lingp_mpc_ros.control.nmpc import NonlinearMpcController

        variant = "lingp" if role == "mpc_lingp" else "fullgp"
        core = NonlinearMpcController(mpc_params, nmpc_params, variant=variant,
                                      force_model=gp_model if variant == "fullgp" else None,
                                      drone=drone, vehicle_types=vehicle_types)
        # FullGP evaluates its own GP along the horizon: the LinGP stream is not its input.
        return DroneController(drone, core, "linmpc_lingp" if variant == "lingp" else "linmpc", fly.controller)
    core = LinMpcController(mpc_params) if linmpc_factory is None else linmpc_factory(drone, mpc_params)
    return DroneController(drone, core, "linmpc" if role == "linmpc" else "linmpc_lingp", fly.controller)


def _oracle_lingp(t_s: float, drone: str, neighbours: list[str], force_n: np.ndarray) -> StampedLinGP:
    """The oracle's "LinGP": D = 0, c = the true force of the last period (N, world), summed over
    every neighbour by the simulator (one term, attributed to the first neighbour)."""
    if not neighbours:
        return StampedLinGP(float(t_s), drone, True, "", 1, ())
    zero = np.zeros(3)
    f = np.asarray(force_n, dtype=float)
    return StampedLinGP(float(t_s), drone, True, "", 1, (LinGPTerm(neighbours[0], zero, np.zeros((3, 3)), f, f, zero),))


def _fly(sim, cfg, plan, roles, controller, preset, seed, gp_model, fly, mpc_params, nmpc_params, estimator, record,
         bag_path, MotorCommand, SetpointCommand, Scenario, linmpc_factory, on_second) -> FlightResult:
    names = cfg.drone_names
    n = len(names)
    dt = cfg.control_dt_s
    tracks = plan.tracks
    start = {d: tuple(tracks[d].at(0.0)[0, 0:3]) for d in names}
    state = sim.reset(Scenario(start_position_m=start, hover_start=True), seed=seed)

    vehicle_types = {spec.name: spec.vehicle_type for spec in cfg.drones}
    record.metadata("vehicles", vehicle_types)
    linearizer = LinearizerCore(fly.linearizer, vehicle_types)
    if gp_model is not None:
        gp_model = _single_component(gp_model)
        version = max(int(gp_model.model_version), 1)  # version 0 means "no model yet"
        if isinstance(gp_model, SwarmForceModel):
            gp_model = gp_model.with_model_version(version)
        else:
            gp_model = dataclasses.replace(gp_model, model_version=version)
        # Through the message, as in the graph (GPForceModel: one GP per type pair).
        msg = force_model_msg(gp_model, 0.0)
        record(topics.GP_MODEL, "gp_model", msg, 0.0)
        linearizer.set_model(force_model_from_msg(msg))
    for d in names:
        record(topics.drone_topic(d, "reference"), "reference", trajectory_reference_msg(tracks[d]), 0.0)

    mpcs: dict[str, DroneController] = {}
    for d in names:
        if roles[d] != "pid":
            belief = mpc_params_for_vehicle(mpc_params, plan.vehicles.get(d))
            mpcs[d] = _make_controller(d, roles[d], gp_model, fly, belief, nmpc_params, vehicle_types, linmpc_factory)
    neighbours = {d: [m for m in names if m != d] for d in names}

    steps = int(round(plan.duration_s / dt))
    t_log = np.zeros(steps + 1)
    pos = np.zeros((steps + 1, n, 3))
    ref = np.zeros((steps + 1, n, 3))
    rpy = np.zeros((steps + 1, n, 3))
    cmd = np.full((steps, n, 4), np.nan)
    step_time = np.zeros((steps, n))
    flags = {k: np.zeros((steps, n), dtype=bool) for k in ("failed", "lqr", "nominal", "hold")}
    true_force = np.zeros((steps, n, 3))
    last_force = np.zeros((n, 3))

    truth, estimate, mocap = state, state, ()
    wall0 = time.perf_counter()
    steps_per_s = max(1, int(round(1.0 / dt)))
    for k in range(steps + 1):
        t = k * dt
        t_log[k] = t
        if on_second is not None and k > 0 and k % steps_per_s == 0:
            on_second(t)
        pos[k] = truth.position_m
        rpy[k] = truth.rpy_rad
        for i, d in enumerate(names):
            ref[k, i] = tracks[d].at(t)[0, 0:3]
        for sample in mocap:
            record(topics.drone_topic(sample.drone, "pose"), "pose",
                   pose_msg(sample.stamp_s, sample.position_m, sample.quaternion_xyzw), sample.arrival_s)
            linearizer.update_pose(sample.drone, sample.stamp_s, sample.position_m)
            if estimator is not None:
                estimator.add_pose(sample.drone, sample.stamp_s, sample.position_m)
            for d, ctl in mpcs.items():
                if d != sample.drone:
                    ctl.set_neighbour_pose(sample.drone, sample.stamp_s, sample.position_m)
        if k == steps:
            break
        record(topics.CLOCK, "clock", clock_msg(t), t)
        xs = {}
        for i, d in enumerate(names):
            odom = odometry_from_state(t, d, estimate.x[i])
            record(topics.drone_topic(d, "odom"), "odom", odom, t)
            xs[d] = state_from_odometry(odom)[1]
            if estimator is not None:
                t_odom, p_odom, q_odom, v_odom, _ = odometry_from_msg(odom)
                estimator.add_odometry(d, t_odom, p_odom, q_odom, v_odom)
        for value in linearizer.tick(t, names):
            msg = lingp_msg(value)
            record(topics.drone_topic(value.drone, "lingp"), "lingp", msg, t)
            if value.drone in mpcs:
                mpcs[value.drone].set_lingp(lingp_from_msg(msg))
        for i, d in enumerate(names):
            if roles[d] == "oracle":
                mpcs[d].set_lingp(_oracle_lingp(t, d, neighbours[d], last_force[i]))
        commands = {}
        for i, d in enumerate(names):
            w0 = time.perf_counter()
            if roles[d] == "pid":
                row = tracks[d].at(t)[0]
                commands[d] = SetpointCommand(row[0:3], row[3:6], float(row[9]))
                step_time[k, i] = time.perf_counter() - w0
                record(topics.drone_topic(d, "cmd_position"), "cmd_position",
                       position_setpoint_msg(t, row[0:3], row[3:6], row[6:9], row[9]), t)
                continue
            out = mpcs[d].step(t, xs[d], tracks[d], {m: tracks[m] for m in neighbours[d]})
            commands[d] = MotorCommand(out.u_sq)
            step_time[k, i] = time.perf_counter() - w0
            cmd[k, i] = out.u_sq
            flags["failed"][k, i] = out.result is not None and not out.result.success
            flags["lqr"][k, i] = out.status.failsafe == FAILSAFE_LQR
            flags["nominal"][k, i] = out.status.failsafe == FAILSAFE_NOMINAL_MPC
            flags["hold"][k, i] = out.status.failsafe == FAILSAFE_HOLD
            cmd_msg = motor_command_msg(t, d, out.u_sq)
            record(topics.drone_topic(d, "cmd_motors"), "cmd_motors", cmd_msg, t)
            if estimator is not None:
                estimator.add_command(d, *motor_command_from_msg(cmd_msg))
            record(topics.drone_topic(d, "status"), "status", status_msg(out.status), t)
        result = sim.step(commands)
        truth, estimate, mocap = result.states, result.estimates, result.mocap
        last_force = np.asarray(result.interaction_force_n, dtype=float)
        true_force[k] = last_force
    wall = time.perf_counter() - wall0

    log = FlightLog(t_log, tuple(names), pos, ref, rpy, cmd, step_time, flags["failed"], flags["lqr"],
                    flags["nominal"], flags["hold"])
    metrics = compute_metrics(log, fly.lower_drone, plan.metric_window_s, wall)
    return FlightResult(metrics, log, Path(bag_path) if bag_path is not None else None, controller, preset, seed,
                        true_force)
