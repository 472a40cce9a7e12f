"""The in-process swarm simulator: PyBullet (DIRECT) rigid bodies driven by rotor and effect models.

Usage::

    sim = SwarmSim(load_sim_config())
    states = sim.reset(seed=1)
    result = sim.step({"cf1": MotorCommand(u), "cf2": SetpointCommand(p_sp)})

One :meth:`SwarmSim.step` is one control period (``steps_per_control`` physics steps,
commands held). Per physics step, for all drones at once: rotor speeds follow the
commands through the first-order lag, thrust kf w^2 and yaw torque km w^2 per rotor are
formed at the arm positions (plus ground effect per rotor), rotor drag, wind, downwash and
the registered external forces are added, and the total force and torque are applied to
the PyBullet bodies in the world frame; PyBullet adds gravity and ground contact and
integrates. PyBullet's default damping is switched off (no unmodelled drag). The effects run
in numpy (the reference) or compiled (:mod:`sim_bridge.kernel`, ``physics_kernel`` in
params/sim.yaml), with the same results to rounding.

Determinism: everything random (per-drone thrust scale and mass offset, mocap noise and
dropouts, estimate noise) comes from ``numpy.random.SeedSequence(seed)``, one child stream
per purpose, and PyBullet is reset at every :meth:`SwarmSim.reset`; the same seed and the
same commands give bit-identical trajectories.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field
from typing import Callable, Mapping, NamedTuple, Optional

import numpy as np

from lingp_mpc_ros.rotation import rpy_to_quaternion

from sim_bridge.commands import CommandEvent, CommandSanitizer, FullStateCommand, MotorCommand, SetpointCommand
from sim_bridge.config import GRAVITY_MPS2, SimConfig
from sim_bridge.downwash import DownwashModel
from sim_bridge.effects import thrust_factor
from sim_bridge.errors import SimBridgeError
from sim_bridge.failsafe import CUT, HOLD, IDLE, LANDING, Failsafe
from sim_bridge.kernel import EffectsKernel, kernel_library
from sim_bridge.mocap import MocapSample, MocapStream
from sim_bridge.onboard_pid import OnboardPid
from sim_bridge.onboard_tracking import OnboardTracking
from sim_bridge.noise import NormalBlocks
from sim_bridge.pybullet_quiet import pybullet as pb
from sim_bridge.rotors import mixer_matrix, motor_lag_gain, rotor_positions_body_m
from sim_bridge.state import SwarmState, UnknownDroneError

ExternalForce = Callable[[float, SwarmState], np.ndarray]
"""A callable (t_s, true swarm state) -> (N, 3) world-frame force (N) per drone, rows in swarm order."""


@dataclass(frozen=True)
class Scenario:
    """Start conditions for :meth:`SwarmSim.reset`; drones not listed keep the params' start pose.

    Attributes
    ----------
    start_position_m
        Name -> (3,) start position (m, world). z below the body's half height is raised to
        rest on the ground.
    start_yaw_rad
        Name -> start yaw (rad).
    start_velocity_mps
        Name -> (3,) start velocity (m/s, world).
    hover_start
        Start the rotors at each drone's nominal hover speed instead of at rest.
    """

    start_position_m: Mapping[str, tuple] = field(default_factory=dict)
    start_yaw_rad: Mapping[str, float] = field(default_factory=dict)
    start_velocity_mps: Mapping[str, tuple] = field(default_factory=dict)
    hover_start: bool = False


class StepResult(NamedTuple):
    """What one control period produced (an immutable record; arrays are fresh each step).

    Attributes
    ----------
    t_s
        Simulation time at the end of the period (s).
    states
        True state of every drone.
    estimates
        Onboard-estimate stand-in (true state plus the configured noise): the ``odom`` source.
    mocap
        Mocap samples delivered during the period (arrival time in (t - period, t]).
    interaction_force_n
        (N, 3) true downwash force on each drone (N, world), averaged over the period.
    rotor_speed_radps
        (N, 4) actual rotor speeds at the end of the period (rad/s).
    applied_command_radps2
        (N, 4) squared rotor speeds commanded during the period after sanitation, PID or failsafe.
    failsafe
        Per-drone failsafe mode: ``idle``, ``ok``, ``hold``, ``landing`` or ``cut``.
    command_events
        Bad commands seen in this step (drone, reason, value).
    command_counts
        Cumulative bad-command counts since reset, per drone and reason.
    unknown_drones
        Names in this step's commands that are not in the swarm (``on_unknown_drone: report``).
    """

    t_s: float
    states: SwarmState
    estimates: SwarmState
    mocap: tuple[MocapSample, ...]
    interaction_force_n: np.ndarray
    rotor_speed_radps: np.ndarray
    applied_command_radps2: np.ndarray
    failsafe: tuple[str, ...]
    command_events: tuple[CommandEvent, ...]
    command_counts: dict[str, dict[str, int]]
    unknown_drones: tuple[str, ...]


class SwarmSim:
    """N Crazyflies in one PyBullet DIRECT client.

    Parameters
    ----------
    config
        Validated configuration (:func:`sim_bridge.config.load_sim_config`).
    """

    def __init__(self, config: SimConfig) -> None:
        config.validate()
        self.config = config
        self.names = config.drone_names
        self._index = {n: i for i, n in enumerate(self.names)}
        self._n = len(self.names)
        self._client = pb.connect(pb.DIRECT)
        self._hooks: dict[str, ExternalForce] = {}
        self._body_ids: list[int] = []
        params = [d.params for d in config.drones]
        self._mass_nominal = np.array([q.mass_kg for q in params])
        self._kf_nominal = np.array([q.kf_n_per_radps2 for q in params])
        self._prop_radius = np.array([q.prop_radius_m for q in params])
        tau = np.array([q.motor_tau_s for q in params])
        # decay[k - 1] = exp(-k dt / tau) for sub-steps k = 1..K, shape (K, N, 1); tau = 0 means no lag.
        steps = np.arange(1, config.steps_per_control + 1)[:, None]
        self._lag_decay = (1.0 - motor_lag_gain(config.physics_dt_s, tau)[None, :]) ** steps
        self._lag_decay = self._lag_decay[:, :, None]
        self._w_min = np.array([q.rotor_speed_min_radps for q in params])
        self._w_max = np.array([q.rotor_speed_max_radps for q in params])
        # Rows [F_z, tau_x, tau_y, tau_z] per newton of each rotor's thrust (the mixer with kf = 1,
        # km = 0); times kf (which drifts) in _update_slow_terms. Columns 4-7: km yaw torque on w^2.
        self._thrust_geometry = np.stack([mixer_matrix(1.0, 0.0, q.arm_m) for q in params])
        self._mix = np.zeros((self._n, 4, 8))
        self._mix[:, 3, 4:] = np.stack([mixer_matrix(1.0, q.km_nm_per_radps2, q.arm_m)[3] for q in params])
        self._body_ft = np.zeros((self._n, 3, 2))
        ge = config.effects.ground_effect
        self._ge_coeff = (ge.coeff * (self._prop_radius / 4.0) ** 2)[:, None]
        # Effect switches as plain attributes: they are read every physics step.
        self._ge_on = config.effects.ground_effect.enabled
        self._ge_h_min = config.effects.ground_effect.h_min_m
        self._drag_on = config.effects.rotor_drag.enabled
        wind = config.effects.wind
        self._frame_drag = wind.frame_drag_n_per_mps if wind.enabled else 0.0
        self._rotor_pos_t = np.stack([rotor_positions_body_m(q.arm_m).T for q in params])
        rd = config.effects.rotor_drag
        # (4, 3): w @ M = -c * sum(w) per body axis, the rotor-drag coefficient of the current rotor speeds.
        self._drag_matrix = np.ones((4, 1)) * (-np.array([rd.coeff_xy, rd.coeff_xy, rd.coeff_z]) * float(rd.enabled))
        self._u_min_col = (self._w_min ** 2)[:, None]
        self._u_max_col = (self._w_max ** 2)[:, None]
        self._sanitizer = CommandSanitizer(self.names, self._w_min ** 2, self._w_max ** 2)
        self._failsafes = [Failsafe(config.failsafe) for _ in self.names]
        self._pids = [OnboardPid(config.onboard_pid, q, config.control_dt_s) for q in params]
        self._trackers = [OnboardTracking(config.onboard_tracking, q, config.control_dt_s) for q in params]
        self._mocap = MocapStream(config.mocap, self.names, config.physics_rate_hz)
        self._dt = config.physics_dt_s
        # Read every control period: plain attributes (the config's are properties).
        self._steps_per_control = config.steps_per_control
        self._thrust_scale_params = config.effects.thrust_scale
        e = config.onboard_estimate
        self._est_noisy = bool(e.position_std_m or e.velocity_std_mps or e.attitude_std_rad or e.rate_std_radps)
        self._kernel = self._make_kernel(config)
        self.reset()

    def _make_kernel(self, config: SimConfig) -> Optional[EffectsKernel]:
        """The compiled effects kernel, or None for the numpy path (``physics_kernel``, sim_bridge/kernel.py)."""
        lib = kernel_library(config.physics_kernel)
        if lib is None:
            return None
        e = config.onboard_estimate
        self._est_std = (ctypes.c_double * 3)(e.position_std_m, e.velocity_std_mps, e.rate_std_radps)
        kernel = EffectsKernel(lib, self._n, config.steps_per_control, self._thrust_geometry, self._mix[:, 3, 4:],
                             self._ge_coeff, self._ge_h_min if self._ge_on else None, self._rotor_pos_t,
                             self._drag_matrix[0], self._drag_on or bool(self._frame_drag), self._lag_decay[:, :, 0])
        self._mocap.use_kernel(kernel)
        return kernel

    @property
    def physics_kernel(self) -> str:
        """Which effects path runs: ``c`` (the compiled kernel) or ``numpy``."""
        return "numpy" if self._kernel is None else "c"

    # ------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if self._client is not None:
            try:
                pb.disconnect(physicsClientId=self._client)
            except pb.error:
                pass
            self._client = None

    def __enter__(self) -> "SwarmSim":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    @property
    def mocap_latency_s(self) -> float:
        """Effective mocap latency (s), the configured value rounded to physics steps."""
        return self._mocap.latency_s

    @property
    def time_s(self) -> float:
        return self._step_count * self._dt

    @property
    def rotor_speed_radps(self) -> np.ndarray:
        """(N, 4) rotor speeds (rad/s); a fresh array after every physics step, never written into."""
        return self._w

    @property
    def true_mass_kg(self) -> np.ndarray:
        """Simulated masses (kg) after the mass-offset effect."""
        return self._mass_true.copy()

    @property
    def true_kf_n_per_radps2(self) -> np.ndarray:
        """Thrust constants (N/(rad/s)^2) in effect now (thrust scale and battery sag)."""
        return self._kf_true.copy()

    # ------------------------------------------------------------------ external forces
    def add_external_force(self, name: str, force: ExternalForce) -> None:
        """Register ``force`` (t_s, true SwarmState) -> (N, 3) world-frame force (N), evaluated every physics step."""
        if not callable(force):
            raise SimBridgeError(f"external force {name!r}: expected a callable, got {type(force).__name__}")
        self._hooks[name] = force

    def remove_external_force(self, name: str) -> None:
        if name not in self._hooks:
            raise SimBridgeError(f"external force {name!r} is not registered; registered: {sorted(self._hooks)}")
        del self._hooks[name]

    @property
    def external_forces(self) -> tuple[str, ...]:
        return tuple(self._hooks)

    # ------------------------------------------------------------------ reset
    def reset(self, scenario: Optional[Scenario] = None, seed: int = 0) -> SwarmState:
        """Rebuild the world, draw the seeded randomness and return the true start states."""
        scenario = scenario or Scenario()
        for mapping in (scenario.start_position_m, scenario.start_yaw_rad, scenario.start_velocity_mps):
            for name in mapping:
                if name not in self._index:
                    raise UnknownDroneError(f"scenario names unknown drone {name!r}; the swarm has {list(self.names)}")
        cfg = self.config
        eff = cfg.effects
        rng_params, rng_mocap, rng_est = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
        # Columns: position 0-2, attitude rotation vector 3-5, velocity 6-8, body rates 9-11.
        self._est_noise = NormalBlocks(rng_est, (self._n, 12), rotvec_std_rad=cfg.onboard_estimate.attitude_std_rad,
                                       rotvec_columns=slice(3, 6), matrices=self._kernel is None)
        self._mocap.reset(rng_mocap)

        draws = rng_params.standard_normal((2, self._n))
        ts = eff.thrust_scale
        self._thrust_scale = (ts.scale * (1.0 + ts.scale_std * draws[0])) if ts.enabled else np.ones(self._n)
        mo = eff.mass_offset
        offset = (mo.offset_kg + mo.offset_std_kg * draws[1]) if mo.enabled else np.zeros(self._n)
        self._mass_true = self._mass_nominal + offset
        if np.any(self._mass_true <= 0):
            raise SimBridgeError(f"mass_offset gives non-positive masses {self._mass_true.tolist()} kg")
        self._kf_true = self._kf_nominal * thrust_factor(0.0, self._thrust_scale, ts)
        # A single drone has no pairs: skip the model rather than evaluate a 1x1 zero.
        use_downwash = eff.downwash.enabled and self._n > 1
        self._downwash = (DownwashModel(eff.downwash, self._prop_radius, self._mass_true,
                                       [spec.vehicle_type for spec in cfg.drones]) if use_downwash else None)
        self._wind = np.asarray(eff.wind.velocity_mps, dtype=float) if eff.wind.enabled else np.zeros(3)
        if self._kernel is not None:
            self._kernel.set_world(self._downwash, self._wind, self._frame_drag)

        c = self._client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0.0, 0.0, -GRAVITY_MPS2, physicsClientId=c)
        pb.setTimeStep(self._dt, physicsClientId=c)
        if cfg.ground_plane:
            plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
            pb.createMultiBody(0.0, plane, physicsClientId=c)
        self._body_ids = []
        for i, spec in enumerate(cfg.drones):
            pos = np.array(scenario.start_position_m.get(spec.name, spec.start_position_m), dtype=float)
            if pos.shape != (3,) or not np.all(np.isfinite(pos)):
                raise SimBridgeError(f"start position of {spec.name} = {pos.tolist()}; expected 3 finite values (m)")
            half = spec.params.body_half_extents_m
            if cfg.ground_plane:
                pos[2] = max(pos[2], half[2])
            yaw = float(scenario.start_yaw_rad.get(spec.name, spec.start_yaw_rad))
            quat = rpy_to_quaternion(np.array([0.0, 0.0, yaw])).tolist()
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(half), physicsClientId=c)
            bid = pb.createMultiBody(float(self._mass_true[i]), shape, basePosition=pos.tolist(),
                                     baseOrientation=quat, physicsClientId=c)
            pb.changeDynamics(bid, -1, localInertiaDiagonal=list(spec.params.inertia_kgm2), linearDamping=0.0,
                              angularDamping=0.0, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                              physicsClientId=c)
            vel = np.array(scenario.start_velocity_mps.get(spec.name, (0.0, 0.0, 0.0)), dtype=float)
            pb.resetBaseVelocity(bid, vel.tolist(), [0.0, 0.0, 0.0], physicsClientId=c)
            self._body_ids.append(bid)

        hover = np.sqrt(self._mass_nominal * GRAVITY_MPS2 / (4.0 * self._kf_nominal))
        self._w = np.repeat(hover[:, None], 4, axis=1) if scenario.hover_start else np.zeros((self._n, 4))
        if self._kernel is not None:
            self._kernel.set_rotor_speeds(self._w)
        self._w_cmd = self._w.copy()
        self._u_held = self._w ** 2
        self._mode = ["motor"] * self._n
        self._setpoints: list[Optional[SetpointCommand | FullStateCommand]] = [None] * self._n
        self._sanitizer.reset()
        for fs in self._failsafes:
            fs.reset()
            if scenario.hover_start:
                # An airborne start behaves as if commands had been streaming (timeout armed).
                fs.command_received(0.0)
        for pid, tracker in zip(self._pids, self._trackers):
            pid.reset()
            tracker.reset()
        self._step_count = 0
        self._read_state()
        pose = (self._pos, self._quat) if self._kernel is None else (None, None)  # the kernel reads its own
        self._pending_mocap = self._mocap.on_physics_step(0, *pose)
        if self._kernel is None:
            self._estimate = self._make_estimate(self.state())
            return self.state()
        truth, self._estimate, _ = self._kernel_results()
        return truth

    # ------------------------------------------------------------------ state
    def _read_state(self) -> None:
        c = self._client
        flat: list = []
        if self._kernel is not None:
            # The kernel takes the raw state (it forms the rotation matrices itself); the positions
            # stay as PyBullet's tuples, the point of application of the next step's force.
            positions = []
            for bid in self._body_ids:
                p, q = pb.getBasePositionAndOrientation(bid, physicsClientId=c)
                v, w = pb.getBaseVelocity(bid, physicsClientId=c)
                flat += p + q + v + w
                positions.append(p)
            self._kernel.state[:] = flat
            self._positions = positions
            return
        for bid in self._body_ids:
            p, q = pb.getBasePositionAndOrientation(bid, physicsClientId=c)
            v, w = pb.getBaseVelocity(bid, physicsClientId=c)
            # One flat list and one conversion for the swarm (np.fromiter: no shape discovery,
            # and a fresh array, as state() needs).
            flat += p + q + v + w + pb.getMatrixFromQuaternion(q, physicsClientId=c)
        table = np.fromiter(flat, float, len(flat)).reshape(self._n, 22)
        self._table = table
        self._pos = table[:, 0:3]
        self._quat = table[:, 3:7]
        self._vel = table[:, 7:10]
        self._angvel_world = table[:, 10:13]
        self._rot = table[:, 13:22].reshape(self._n, 3, 3)

    def _update_slow_terms(self) -> None:
        """Per control period: fold the current kf into the mixer and gate ground effect on being upright.

        kf changes only through thrust scale / battery sag (updated per period anyway);
        the upright gate (an inverted drone blows away from the ground) is a flag that
        does not need the physics rate.
        """
        self._mix[:, :, :4] = self._thrust_geometry * self._kf_true[:, None, None]
        self._ge_coeff_upright = self._ge_coeff * (self._rot[:, 2, 2:3] > 0.0)
        # The command is constant over the period, so the lag has a closed form for every
        # sub-step: w_k = w_cmd + (w_0 - w_cmd) exp(-k dt / tau), k = 1..K (all at once).
        w_sub = self._w_cmd + (self._w - self._w_cmd) * self._lag_decay
        self._w_sub = w_sub
        self._w2_sub = w_sub * w_sub
        self._rotor_input_sub = np.concatenate([self._w2_sub, self._w2_sub], axis=2)
        if not self._ge_on:
            self._wrench_sub = self._mix @ self._rotor_input_sub[..., None]
        if self._drag_on or self._frame_drag:
            self._drag_sub = w_sub @ self._drag_matrix - self._frame_drag

    def _check_finite(self) -> None:
        # One reduction: NaN and inf propagate through the sum.
        if not math.isfinite(float(self._table.sum())):
            raise SimBridgeError("physics state became non-finite; inputs are sanitized, so this is a simulator bug")

    def state(self) -> SwarmState:
        """True state now."""
        if self._kernel is not None:
            return self._kernel_results(estimate=False)[0]
        omega_body = (self._angvel_world[:, None, :] @ self._rot)[:, 0, :]
        # No copies needed: _read_state replaces these arrays, it never writes into them.
        return SwarmState(self.names, self.time_s, self._pos, self._quat, self._vel, omega_body)

    def _kernel_results(self, estimate: bool = True) -> tuple[SwarmState, SwarmState, np.ndarray]:
        """Kernel path: (truth, onboard estimate (draws the estimate noise), interaction force (N, 3) of
        the period) from one kernel call, and the rotor speeds now into ``_w``; ``estimate=False`` draws
        nothing, leaves ``_w`` and returns the truth twice."""
        noisy = estimate and self._est_noisy
        fields = self._kernel.end_period(self._est_noise if noisy else None, self._est_std)
        if fields is None:
            raise SimBridgeError("physics state became non-finite; inputs are sanitized, so this is a simulator bug")
        (p, v, w, ep, ev, ew, force), (q, eq, rotor) = fields
        t, names = self.time_s, self.names
        truth = SwarmState(names, t, p, q, v, w)
        if estimate:
            self._w = rotor
        return truth, (SwarmState(names, t, ep, eq, ev, ew) if noisy else truth), force

    def _make_estimate(self, truth: SwarmState) -> SwarmState:
        if not self._est_noisy:
            return truth
        e = self.config.onboard_estimate
        noise, rotate = self._est_noise.next()
        quat = truth.quaternion_xyzw
        if rotate is not None:
            quat = (rotate @ quat[:, :, None])[:, :, 0]
        return SwarmState(self.names, truth.t_s, truth.position_m + e.position_std_m * noise[:, 0:3], quat,
                          truth.velocity_mps + e.velocity_std_mps * noise[:, 6:9],
                          truth.angular_velocity_body_radps + e.rate_std_radps * noise[:, 9:12])

    # ------------------------------------------------------------------ step
    def step(self, commands: Optional[Mapping[str, object]] = None) -> StepResult:
        """Apply ``commands`` (name -> MotorCommand | SetpointCommand | 4 values) and advance one control period.

        Drones without a command keep their previous one (and their timeout keeps running).
        """
        commands = commands or {}
        # A comparison of key views runs in C: the usual case (all names known) costs no Python loop.
        unknown = () if self._index.keys() >= commands.keys() else tuple(n for n in commands if n not in self._index)
        if unknown and self.config.on_unknown_drone == "raise":
            raise UnknownDroneError(f"commands for unknown drone(s) {list(unknown)}; the swarm has {list(self.names)}")
        t = self.time_s
        all_good = self._sanitizer.motors_all_good(commands)
        if all_good is not None:
            self._u_held = all_good
            self._mode = ["motor"] * self._n
            for fs in self._failsafes:
                fs.command_received(t)
        for name, cmd in commands.items() if all_good is None else ():
            i = self._index.get(name)
            if i is None:
                continue
            if isinstance(cmd, (SetpointCommand, FullStateCommand)):
                full = isinstance(cmd, FullStateCommand)
                sp = self._sanitizer.full_state(i, cmd) if full else self._sanitizer.setpoint(i, cmd)
                if sp is not None:
                    if full != (self._mode[i] == "full_state"):
                        self._trackers[i].reset()
                    self._setpoints[i] = sp
                    self._mode[i] = "full_state" if full else "setpoint"
                    self._failsafes[i].command_received(t)
            else:
                raw = cmd.rotor_speed_sq_radps2 if isinstance(cmd, MotorCommand) else cmd
                u = self._sanitizer.motor(i, raw)
                if u is not None:
                    self._u_held[i] = u
                    self._mode[i] = "motor"
                    self._failsafes[i].command_received(t)

        u_applied = self._control_law(t)
        if self._thrust_scale_params.enabled:
            self._kf_true = self._kf_nominal * thrust_factor(t, self._thrust_scale, self._thrust_scale_params)

        mocap = list(self._pending_mocap)
        self._pending_mocap = []
        if self._kernel is not None:
            truth, self._estimate, force = self._kernel_period(mocap, u_applied)
        else:
            self._w_cmd = np.sqrt(u_applied)
            self._update_slow_terms()
            interaction = 0.0
            k = self._steps_per_control
            for sub in range(k):
                interaction = interaction + self._physics_step(sub)
                mocap.extend(self._mocap.on_physics_step(self._step_count, self._pos, self._quat))
            self._check_finite()
            truth = self.state()
            self._estimate = self._make_estimate(truth)
            force = np.zeros((self._n, 3))
            force[:, 2] = interaction / k
        return StepResult(
            t_s=truth.t_s, states=truth, estimates=self._estimate, mocap=tuple(mocap),
            interaction_force_n=force, rotor_speed_radps=self._w, applied_command_radps2=u_applied,
            failsafe=tuple(fs.mode for fs in self._failsafes), command_events=self._sanitizer.take_events(),
            command_counts=self._sanitizer.snapshot(), unknown_drones=unknown)

    def _control_law(self, t_s: float) -> np.ndarray:
        """Squared rotor speeds for the coming period from motor commands, the PID or the failsafe."""
        if self._all_motor_ok(t_s):
            # Usual MPC case: sanitized motor commands, nothing timed out. They are within limits.
            return self._u_held.copy()
        # The 12-state (Euler angles) is only formed if some drone flies on its PID.
        x_est = None
        u = np.empty((self._n, 4))
        for i, fs in enumerate(self._failsafes):
            before = fs.mode
            if fs.mode in (IDLE, CUT) or (fs.mode == "ok" and self._mode[i] == "motor"
                                          and t_s - fs.last_command_s <= fs.params.timeout_s):
                mode = fs.mode
            else:
                if x_est is None:
                    x_est = self._estimate.x
                mode = fs.update(t_s, x_est[i, 0:3], x_est[i, 5])
            if mode != before and mode == HOLD:
                self._pids[i].reset()
            if mode in (IDLE, CUT):
                u[i] = self._w_min[i] ** 2
            elif mode in (HOLD, LANDING):
                if x_est is None:
                    x_est = self._estimate.x
                pos, vel, yaw = fs.setpoint(t_s)
                u[i] = self._pids[i].step(x_est[i], pos, vel, yaw).rotor_speed_sq_radps2
            elif self._mode[i] == "setpoint":
                if x_est is None:
                    x_est = self._estimate.x
                sp = self._setpoints[i]
                u[i] = self._pids[i].step(x_est[i], sp.position_m, sp.velocity_mps, sp.yaw_rad).rotor_speed_sq_radps2
            elif self._mode[i] == "full_state":
                if x_est is None:
                    x_est = self._estimate.x
                u[i] = self._trackers[i].step(x_est[i], self._setpoints[i])
            else:
                u[i] = self._u_held[i]
        return np.minimum(np.maximum(u, self._u_min_col), self._u_max_col)

    def _all_motor_ok(self, t_s: float) -> bool:
        timeout = self.config.failsafe.timeout_s
        for fs, mode in zip(self._failsafes, self._mode):
            if fs.mode != "ok" or mode != "motor" or t_s - fs.last_command_s > timeout:
                return False
        return True

    def _physics_step(self, k: int) -> np.ndarray:
        """Physics sub-step ``k`` of the period for the whole swarm; returns the downwash f_z (N) applied in it.

        Written for few numpy calls per step (the 2-drone real-time target is set by
        per-call overhead, not arithmetic): rotor speeds of every sub-step come from the
        closed-form lag (:meth:`_update_slow_terms`), one batched product gives
        [F_z, tau] from [w^2 (1 + ground-effect gain), w^2], one rotates force and torque
        to the world frame.
        """
        rot, pos, vel = self._rot, self._pos, self._vel
        self._w = self._w_sub[k]
        if self._ge_on:
            rotor_z = pos[:, 2:3] + (rot[:, 2:3, :] @ self._rotor_pos_t)[:, 0, :]
            rotor_input = self._rotor_input_sub[k]
            # Thrust part (first 4 columns) = w^2 (1 + gain); the w^2 (yaw) part was filled per period.
            np.multiply(self._w2_sub[k], 1.0 + self._ge_coeff_upright / np.maximum(rotor_z, self._ge_h_min) ** 2,
                        out=rotor_input[:, :4])
            # (N, 4, 1): [F_z, tau_x, tau_y, tau_z] in the body frame.
            wrench = self._mix @ rotor_input[:, :, None]
        else:
            wrench = self._wrench_sub[k]
        body = self._body_ft
        body[:, :, 1:] = wrench[:, 1:]
        if self._drag_on or self._frame_drag:
            # Rotor drag -c sum(w) v_air and frame drag -c_frame v_air, both taken in the body frame.
            air_body = (vel - self._wind)[:, None, :] @ rot
            body[:, :, 0] = self._drag_sub[k] * air_body[:, 0, :]
            body[:, 2, 0] += wrench[:, 0, 0]
        else:
            body[:, 2, 0] = wrench[:, 0, 0]
        world = rot @ body
        force = world[:, :, 0]
        if self._downwash is not None:
            fz = self._downwash.forces_z_n(pos)
            force[:, 2] += fz
        else:
            fz = 0.0
        if self._hooks:
            force += self._external_forces()

        c = self._client
        fl, tl, pl = force.tolist(), world[:, :, 1].tolist(), pos.tolist()
        for i, bid in enumerate(self._body_ids):
            pb.applyExternalForce(bid, -1, fl[i], pl[i], pb.WORLD_FRAME, physicsClientId=c)
            pb.applyExternalTorque(bid, -1, tl[i], pb.WORLD_FRAME, physicsClientId=c)
        pb.stepSimulation(physicsClientId=c)
        self._step_count += 1
        self._read_state()
        return fz

    def _kernel_period(self, mocap: list, u_applied: np.ndarray) -> tuple[SwarmState, SwarmState, np.ndarray]:
        """The control period's physics steps on the kernel path; appends the mocap samples delivered.

        Per step one kernel call gives every drone's world force and torque as lists, which go
        to PyBullet as they are; the state PyBullet reports goes to the kernel the same way.
        """
        kernel, c, ids, hooks = self._kernel, self._client, self._body_ids, self._hooks
        kernel.begin_period(u_applied, self._kf_true)
        for sub in range(self._steps_per_control):
            ft = kernel.forces(sub)
            if hooks:
                kernel.force_torque_np[:, :3] += self._external_forces()
                ft = kernel.force_torque_np.ravel().tolist()
            positions = self._positions
            for i, bid in enumerate(ids):
                o = 6 * i
                pb.applyExternalForce(bid, -1, ft[o:o + 3], positions[i], pb.WORLD_FRAME, physicsClientId=c)
                pb.applyExternalTorque(bid, -1, ft[o + 3:o + 6], pb.WORLD_FRAME, physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
            self._step_count += 1
            self._read_state()
            mocap.extend(self._mocap.on_physics_step(self._step_count, None, None))
        return self._kernel_results()

    def _external_forces(self) -> np.ndarray:
        state = self.state()
        total = np.zeros((self._n, 3))
        for name, hook in self._hooks.items():
            f = np.asarray(hook(state.t_s, state), dtype=float)
            if f.shape != (self._n, 3):
                raise SimBridgeError(f"external force {name!r} returned shape {f.shape}; expected ({self._n}, 3)")
            if not np.all(np.isfinite(f)):
                raise SimBridgeError(f"external force {name!r} returned non-finite values {f.tolist()}")
            total += f
        return total
