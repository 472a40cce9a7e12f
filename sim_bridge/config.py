"""Simulator configuration: frozen dataclasses built from ``params/sim.yaml``.

The file has one section ``/sim_bridge`` in the ROS 2 ``ros__parameters`` layout. Its
nested mappings map one-to-one onto the dataclasses below; defaults here equal the
values shipped in ``params/sim.yaml``. :func:`load_sim_config` accepts ``overrides`` (a
nested mapping deep-merged over the file) so tests and experiments can switch single
effects without writing a file.

Timing model
------------
Physics runs at ``physics_rate_hz``. One call of :meth:`sim_bridge.swarm_sim.SwarmSim.step`
advances one control period, ``physics_rate_hz / control_rate_hz`` physics steps, which
must be an integer (commands are held constant over the period: zero-order hold, the
motor lag still runs at the physics rate). The mocap rate must also divide the physics
rate; the mocap latency is rounded to whole physics steps (see :class:`MocapParams`).
The three rates come from ``params/timing.yaml`` (:mod:`lingp_mpc_ros.timing`): 500 Hz
physics, 100 Hz control and mocap, as in the graph; a simulator file that sets them must
agree with it, ``overrides`` may differ.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping

from lingp_mpc_ros.params import build_dataclass, build_nested_dataclass, node_params
from lingp_mpc_ros.timing import load_timing
from lingp_mpc_ros.vehicles import VehicleRegistry, load_vehicles

from sim_bridge.errors import SimConfigError

GRAVITY_MPS2 = 9.81
"""Magnitude of gravity (m/s^2), fixed by docs/CONVENTIONS.md."""

NODE_NAME = "sim_bridge"
#: Keys of the simulator's file that derive from params/timing.yaml -> the timing block's names.
TIMING_KEYS = {"physics_rate_hz": "physics_rate_hz", "control_rate_hz": "control_rate_hz",
               "mocap.rate_hz": "mocap_rate_hz"}
#: Keys of the simulator's file that derive from a vehicle type of params/vehicles.yaml -> the key naming it.
VEHICLE_KEYS = {"effects.downwash.realistic.reference_mass_kg": "effects.downwash.realistic.reference_vehicle"}
DRONE_NAME_PATTERN = re.compile(r"^cf[1-9][0-9]*$")
#: Values of ``physics_kernel``: which path computes the effects (sim_bridge/kernel.py).
PHYSICS_KERNELS = ("auto", "c", "numpy")


@dataclass(frozen=True)
class DroneParams:
    """Physical parameters of one vehicle (defaults: the ``cf2x`` type of params/vehicles.yaml).

    Attributes
    ----------
    mass_kg
        Nominal mass (kg); the ``mass_offset`` effect perturbs the simulated mass only.
    arm_m
        Distance from the centre to each rotor (m); rotors sit at (+-a, +-a), a = arm/sqrt(2).
    kf_n_per_radps2
        Thrust constant: thrust = kf w^2 (N per (rad/s)^2).
    km_nm_per_radps2
        Yaw-torque constant: torque = km w^2 (N m per (rad/s)^2).
    inertia_kgm2
        Principal inertia (Ixx, Iyy, Izz) about the body axes (kg m^2).
    prop_radius_m
        Propeller radius (m), used by ground effect and downwash.
    thrust_to_weight
        Maximum total thrust / weight; sets the maximum rotor speed.
    motor_tau_s
        Time constant of the first-order rotor-speed lag (s); 0 means no lag.
    rotor_speed_min_radps
        Lowest rotor speed (rad/s); commands below are raised to it.
    body_half_extents_m
        Half sizes of the collision box (m), body frame.
    """

    mass_kg: float = 0.027
    arm_m: float = 0.0397
    kf_n_per_radps2: float = 2.882e-8
    km_nm_per_radps2: float = 7.241e-10
    inertia_kgm2: tuple[float, float, float] = (1.4e-5, 1.4e-5, 2.17e-5)
    prop_radius_m: float = 0.0231
    thrust_to_weight: float = 2.25
    motor_tau_s: float = 0.03
    rotor_speed_min_radps: float = 0.0
    body_half_extents_m: tuple[float, float, float] = (0.046, 0.046, 0.015)

    @property
    def rotor_speed_max_radps(self) -> float:
        """Rotor speed (rad/s) at which all four rotors give ``thrust_to_weight`` times the weight."""
        return math.sqrt(self.thrust_to_weight * self.mass_kg * GRAVITY_MPS2 / (4.0 * self.kf_n_per_radps2))

    @property
    def hover_rotor_speed_radps(self) -> float:
        """Rotor speed (rad/s) at which four rotors carry the nominal weight."""
        return math.sqrt(self.mass_kg * GRAVITY_MPS2 / (4.0 * self.kf_n_per_radps2))

    def validate(self, where: str) -> None:
        positive = ("mass_kg", "arm_m", "kf_n_per_radps2", "km_nm_per_radps2", "prop_radius_m")
        for name in positive:
            _require(getattr(self, name) > 0.0, where, name, getattr(self, name), "> 0")
        _require(self.thrust_to_weight > 1.0, where, "thrust_to_weight", self.thrust_to_weight, "> 1")
        _require(self.motor_tau_s >= 0.0, where, "motor_tau_s", self.motor_tau_s, ">= 0")
        _require(len(self.inertia_kgm2) == 3 and all(i > 0 for i in self.inertia_kgm2), where,
                 "inertia_kgm2", self.inertia_kgm2, "three positive values")
        _require(len(self.body_half_extents_m) == 3 and all(h > 0 for h in self.body_half_extents_m), where,
                 "body_half_extents_m", self.body_half_extents_m, "three positive values")
        _require(0.0 <= self.rotor_speed_min_radps < self.rotor_speed_max_radps, where, "rotor_speed_min_radps",
                 self.rotor_speed_min_radps, f"in [0, {self.rotor_speed_max_radps:.1f}) rad/s")


@dataclass(frozen=True)
class DroneSpec:
    """One drone of the swarm: its name, its parameters, its start pose (world frame) and the
    vehicle type (params/vehicles.yaml) its parameters start from."""

    name: str
    params: DroneParams
    start_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_yaw_rad: float = 0.0
    vehicle_type: str = "cf2x"


@dataclass(frozen=True)
class PaperDownwashParams:
    """gym-pybullet-drones downwash, the simulator of the source paper (see :mod:`sim_bridge.downwash`)."""

    coeff_1: float = 2267.18
    coeff_2_per_m: float = 0.16
    coeff_3_m: float = -0.11
    beta_min_m: float = 0.01
    dz_min_m: float = 0.05
    max_lateral_m: float = 10.0


@dataclass(frozen=True)
class RealisticDownwashParams:
    """Gaussian-jet downwash fitted to the neural-swarm flight (``tools/calibrate_downwash.py``).

    ``reference_mass_kg`` is the mass of the upper drone in the calibration flight; the file
    names its vehicle type instead (``reference_vehicle``), whose mass the loader fills in.
    ``pair_gains``: (receiver type, source type, s_ij) for the vehicle-type pairs real flights
    calibrate (the file's parallel lists receivers, sources, gains); every other pair has
    s_ij = m_j / reference_mass_kg.
    """

    amplitude_n: float = 0.2058
    rise_m: float = 0.01403
    decay_m: float = 0.4846
    width_0_m: float = 0.03172
    width_slope: float = 0.05027
    reference_mass_kg: float = 0.032  # the cf21_stock mass of params/vehicles.yaml (test_params_defaults)
    pair_gains: tuple[tuple[str, str, float], ...] = (("cf21_parrot", "cf21_stock", 1.557),
                                                      ("cf21_stock", "cf21_parrot", 1.376))

    def gain(self, receiver_type: str, source_type: str, source_mass_kg: float) -> float:
        """s_ij of a drone of ``receiver_type`` under one of ``source_type`` of ``source_mass_kg`` (kg)."""
        for receiver, source, value in self.pair_gains:
            if (receiver, source) == (receiver_type, source_type):
                return value
        return source_mass_kg / self.reference_mass_kg


@dataclass(frozen=True)
class DownwashParams:
    enabled: bool = True
    preset: str = "realistic"
    paper: PaperDownwashParams = field(default_factory=PaperDownwashParams)
    realistic: RealisticDownwashParams = field(default_factory=RealisticDownwashParams)


@dataclass(frozen=True)
class GroundEffectParams:
    """Per-rotor extra thrust kf w^2 C (r/(4h))^2, h clipped at ``h_min_m`` (see :mod:`sim_bridge.effects`)."""

    enabled: bool = True
    coeff: float = 11.37
    h_min_m: float = 0.025


@dataclass(frozen=True)
class RotorDragParams:
    """Drag -c * sum(w) * v_air (body frame), c in N per (rad/s) per (m/s)."""

    enabled: bool = True
    coeff_xy: float = 9.1785e-7
    coeff_z: float = 10.311e-7


@dataclass(frozen=True)
class ThrustScaleParams:
    """kf_true(t) = kf * s_i * max(min_factor, 1 - sag_per_s * t), s_i = scale * (1 + scale_std * N(0, 1))."""

    enabled: bool = False
    scale: float = 1.0
    scale_std: float = 0.0
    sag_per_s: float = 0.0
    min_factor: float = 0.5


@dataclass(frozen=True)
class MassOffsetParams:
    """Simulated mass = nominal + offset_kg + offset_std_kg * N(0, 1) (per drone, from the seed)."""

    enabled: bool = False
    offset_kg: float = 0.0
    offset_std_kg: float = 0.0


@dataclass(frozen=True)
class WindParams:
    """Constant wind: the air moves at ``velocity_mps`` (world); frame drag frame_drag * (v_wind - v)."""

    enabled: bool = False
    velocity_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame_drag_n_per_mps: float = 0.0


@dataclass(frozen=True)
class EffectsParams:
    downwash: DownwashParams = field(default_factory=DownwashParams)
    ground_effect: GroundEffectParams = field(default_factory=GroundEffectParams)
    rotor_drag: RotorDragParams = field(default_factory=RotorDragParams)
    thrust_scale: ThrustScaleParams = field(default_factory=ThrustScaleParams)
    mass_offset: MassOffsetParams = field(default_factory=MassOffsetParams)
    wind: WindParams = field(default_factory=WindParams)


@dataclass(frozen=True)
class MocapParams:
    """Motion-capture stand-in.

    ``rate_hz`` must divide the physics rate. ``latency_s`` is rounded to whole physics
    steps (the effective value is :attr:`sim_bridge.mocap.MocapStream.latency_s`).
    """

    enabled: bool = True
    rate_hz: float = 100.0
    latency_s: float = 0.012
    position_std_m: float = 0.0005
    angle_std_rad: float = 0.002
    dropout_prob: float = 0.0


@dataclass(frozen=True)
class EstimateParams:
    """Onboard-estimate stand-in: the true state plus white noise at the control rate."""

    position_std_m: float = 0.0
    velocity_std_mps: float = 0.0
    attitude_std_rad: float = 0.0
    rate_std_radps: float = 0.0


@dataclass(frozen=True)
class FailsafeParams:
    """Command-timeout failsafe: after ``timeout_s`` without a valid command hold the position
    for ``hold_s``, then ``action`` = ``"land"`` (descend at ``land_speed_mps``, cut below
    ``landed_height_m``) or ``"cut"`` (motors off)."""

    enabled: bool = True
    timeout_s: float = 0.5
    hold_s: float = 1.0
    action: str = "land"
    land_speed_mps: float = 0.3
    landed_height_m: float = 0.05


@dataclass(frozen=True)
class PidGains:
    """Gains of the onboard cascaded PID (see :mod:`sim_bridge.onboard_pid`); per-axis (x, y, z)."""

    position_kp_per_s: tuple[float, float, float] = (2.0, 2.0, 2.5)
    position_ki_per_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_kp_per_s: tuple[float, float, float] = (3.0, 3.0, 6.0)
    velocity_ki_per_s2: tuple[float, float, float] = (1.0, 1.0, 3.0)
    velocity_integral_limit_mps2: tuple[float, float, float] = (2.0, 2.0, 3.0)
    max_velocity_mps: float = 1.5
    max_tilt_rad: float = 0.5
    attitude_kp_per_s: tuple[float, float, float] = (8.0, 8.0, 3.0)
    rate_kp_per_s: tuple[float, float, float] = (30.0, 30.0, 10.0)
    rate_ki_per_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class TrackingGains:
    """Gains of the onboard full-state tracking controller (:mod:`sim_bridge.onboard_tracking`), per axis (x, y, z).

    Accelerations per metre, per m/s and per rad (SI; the firmware's Mellinger gains are in N and
    N m: divide those by the mass or the inertia to compare).
    """

    position_kp_per_s2: tuple[float, float, float] = (14.8, 14.8, 46.3)
    position_ki_per_s3: tuple[float, float, float] = (1.85, 1.85, 1.85)
    position_integral_limit_m_s: tuple[float, float, float] = (2.0, 2.0, 0.4)
    velocity_kd_per_s: tuple[float, float, float] = (7.4, 7.4, 14.8)
    max_tilt_rad: float = 0.5
    attitude_kr_per_s2: tuple[float, float, float] = (240.0, 240.0, 30.0)
    rate_kw_per_s: tuple[float, float, float] = (30.0, 30.0, 10.0)


@dataclass(frozen=True)
class SimConfig:
    """Everything :class:`sim_bridge.swarm_sim.SwarmSim` needs."""

    drones: tuple[DroneSpec, ...]
    physics_rate_hz: float = 500.0
    control_rate_hz: float = 100.0
    ground_plane: bool = True
    on_unknown_drone: str = "raise"
    physics_kernel: str = "auto"
    effects: EffectsParams = field(default_factory=EffectsParams)
    mocap: MocapParams = field(default_factory=MocapParams)
    onboard_estimate: EstimateParams = field(default_factory=EstimateParams)
    failsafe: FailsafeParams = field(default_factory=FailsafeParams)
    onboard_pid: PidGains = field(default_factory=PidGains)
    onboard_tracking: TrackingGains = field(default_factory=TrackingGains)

    @property
    def physics_dt_s(self) -> float:
        return 1.0 / self.physics_rate_hz

    @property
    def steps_per_control(self) -> int:
        """Physics steps per control period (validated to be an integer)."""
        return int(round(self.physics_rate_hz / self.control_rate_hz))

    @property
    def control_dt_s(self) -> float:
        return self.steps_per_control / self.physics_rate_hz

    @property
    def drone_names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.drones)

    def validate(self) -> None:
        """Raise :class:`SimConfigError` naming the first parameter that is out of range."""
        where = "sim config"
        _require(self.physics_rate_hz > 0, where, "physics_rate_hz", self.physics_rate_hz, "> 0")
        _require(self.control_rate_hz > 0, where, "control_rate_hz", self.control_rate_hz, "> 0")
        ratio = self.physics_rate_hz / self.control_rate_hz
        _require(abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1, where, "control_rate_hz",
                 self.control_rate_hz,
                 f"a divisor of physics_rate_hz={self.physics_rate_hz:g} (ratio is {ratio:.4g}); "
                 "for a 100 Hz controller set physics_rate_hz to 500 or 1000")
        _require(len(self.drones) >= 1, where, "drones", len(self.drones), "at least one drone")
        names = [d.name for d in self.drones]
        _require(len(set(names)) == len(names), where, "drones", names, "unique names")
        for spec in self.drones:
            _require(bool(DRONE_NAME_PATTERN.match(spec.name)), where, "drones", spec.name, "names cf1, cf2, ...")
            spec.params.validate(f"drones.{spec.name}")
            _require(len(spec.start_position_m) == 3, f"drones.{spec.name}", "start_position_m",
                     spec.start_position_m, "three values (m)")
        _require(self.on_unknown_drone in ("raise", "report"), where, "on_unknown_drone", self.on_unknown_drone,
                 "'raise' or 'report'")
        _require(self.physics_kernel in PHYSICS_KERNELS, where, "physics_kernel", self.physics_kernel,
                 f"one of {list(PHYSICS_KERNELS)} (sim_bridge/kernel.py)")
        dw = self.effects.downwash
        _require(dw.preset in ("paper", "realistic"), "effects.downwash", "preset", dw.preset,
                 "'paper' or 'realistic'")
        _require(dw.paper.beta_min_m > 0, "effects.downwash.paper", "beta_min_m", dw.paper.beta_min_m, "> 0")
        _require(dw.paper.dz_min_m > 0, "effects.downwash.paper", "dz_min_m", dw.paper.dz_min_m, "> 0")
        real = dw.realistic
        for name in ("rise_m", "decay_m", "width_0_m", "reference_mass_kg"):
            _require(getattr(real, name) > 0, "effects.downwash.realistic", name, getattr(real, name), "> 0")
        _require(real.width_slope >= 0, "effects.downwash.realistic", "width_slope", real.width_slope, ">= 0")
        ge = self.effects.ground_effect
        _require(ge.h_min_m > 0, "effects.ground_effect", "h_min_m", ge.h_min_m, "> 0")
        ts = self.effects.thrust_scale
        _require(ts.scale > 0, "effects.thrust_scale", "scale", ts.scale, "> 0")
        _require(0 < ts.min_factor <= 1, "effects.thrust_scale", "min_factor", ts.min_factor, "in (0, 1]")
        _require(len(self.effects.wind.velocity_mps) == 3, "effects.wind", "velocity_mps",
                 self.effects.wind.velocity_mps, "three values (m/s)")
        mc = self.mocap
        _require(mc.rate_hz > 0, "mocap", "rate_hz", mc.rate_hz, "> 0")
        mratio = self.physics_rate_hz / mc.rate_hz
        _require(abs(mratio - round(mratio)) < 1e-9 and round(mratio) >= 1, "mocap", "rate_hz", mc.rate_hz,
                 f"a divisor of physics_rate_hz={self.physics_rate_hz:g}")
        _require(mc.latency_s >= 0, "mocap", "latency_s", mc.latency_s, ">= 0")
        _require(0 <= mc.dropout_prob < 1, "mocap", "dropout_prob", mc.dropout_prob, "in [0, 1)")
        _require(mc.position_std_m >= 0 and mc.angle_std_rad >= 0, "mocap", "position_std_m/angle_std_rad",
                 (mc.position_std_m, mc.angle_std_rad), ">= 0")
        fs = self.failsafe
        _require(fs.action in ("land", "cut"), "failsafe", "action", fs.action, "'land' or 'cut'")
        _require(fs.timeout_s > 0, "failsafe", "timeout_s", fs.timeout_s, "> 0")
        _require(fs.hold_s >= 0, "failsafe", "hold_s", fs.hold_s, ">= 0")
        _require(fs.land_speed_mps > 0, "failsafe", "land_speed_mps", fs.land_speed_mps, "> 0")


def _require(ok: bool, where: str, name: str, value: Any, expected: str) -> None:
    if not ok:
        raise SimConfigError(f"{where}: parameter {name!r} = {value!r}; expected {expected}")


def deep_merge(base: Mapping[str, Any], overrides: Mapping[str, Any] | None) -> dict[str, Any]:
    """Return ``base`` with ``overrides`` merged in recursively (mappings merge, other values replace)."""
    merged = copy.deepcopy(dict(base))
    for key, value in (overrides or {}).items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = deep_merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _build_drones(registry: VehicleRegistry, drones: Mapping[str, Any]) -> tuple[DroneSpec, ...]:
    if not isinstance(drones, Mapping) or not drones:
        raise SimConfigError(f"sim config: parameter 'drones' = {drones!r}; expected a mapping name -> drone")
    specs = []
    for name, entry in drones.items():
        where = f"drones.{name}"
        entry = dict(entry or {})
        model_name = entry.pop("model", "cf2x")
        if model_name not in registry.types:
            raise SimConfigError(f"{where}: parameter 'model' = {model_name!r}; expected a vehicle type of "
                                 f"{registry.source}: one of {sorted(registry.types)}")
        start = entry.pop("start_position_m", (0.0, 0.0, 0.0))
        yaw = float(entry.pop("start_yaw_rad", 0.0))
        # Remaining keys override single parameters of the type (e.g. a heavier payload).
        merged = deep_merge(registry.types[model_name].physical(), entry)
        params = build_dataclass(DroneParams, merged, where, SimConfigError)
        specs.append(DroneSpec(str(name), params, tuple(float(c) for c in start), yaw, str(model_name)))
    return tuple(sorted(specs, key=lambda s: int(s.name[2:]) if DRONE_NAME_PATTERN.match(s.name) else 0))


def _fill_reference_mass(values: dict[str, Any], registry: VehicleRegistry) -> None:
    """Replace ``effects.downwash.realistic.reference_vehicle`` by that type's mass (unless a mass is given)."""
    realistic = ((values.get("effects") or {}).get("downwash") or {}).get("realistic")
    if not isinstance(realistic, dict) or "reference_vehicle" not in realistic:
        return
    name = realistic.pop("reference_vehicle")
    if name not in registry.types:
        raise SimConfigError(f"effects.downwash.realistic: parameter 'reference_vehicle' = {name!r}; expected a "
                             f"vehicle type of {registry.source}: one of {sorted(registry.types)}")
    realistic.setdefault("reference_mass_kg", registry.types[name].mass_kg)


def _pair_gains(values: dict[str, Any], registry: VehicleRegistry) -> None:
    """Turn ``effects.downwash.realistic.pair_gains`` {receivers, sources, gains} (parallel lists, a
    ROS-parameter layout) into (receiver, source, gain) triples, each type checked against the registry."""
    realistic = ((values.get("effects") or {}).get("downwash") or {}).get("realistic")
    if not isinstance(realistic, dict) or not isinstance(realistic.get("pair_gains"), Mapping):
        return
    where = "effects.downwash.realistic.pair_gains"
    block = realistic.pop("pair_gains")
    lists = {k: list(block.get(k) or []) for k in ("receivers", "sources", "gains")}
    if len({len(v) for v in lists.values()}) != 1:
        raise SimConfigError(f"{where}: receivers, sources and gains have lengths "
                             f"{[len(v) for v in lists.values()]}; expected one entry each per pair")
    triples = []
    for receiver, source, gain in zip(lists["receivers"], lists["sources"], lists["gains"]):
        for role, name in (("receivers", receiver), ("sources", source)):
            if name not in registry.types:
                raise SimConfigError(f"{where}: {role} has {name!r}; expected a vehicle type of {registry.source}: "
                                     f"one of {sorted(registry.types)}")
        if not (isinstance(gain, (int, float)) and gain >= 0):
            raise SimConfigError(f"{where}: gain {gain!r} for {receiver} under {source}; expected a number >= 0")
        triples.append((str(receiver), str(source), float(gain)))
    if len({(r, s) for r, s, _ in triples}) != len(triples):
        raise SimConfigError(f"{where}: a (receiver, source) pair is listed twice: {[(r, s) for r, s, _ in triples]}")
    realistic["pair_gains"] = tuple(triples)


def config_from_mapping(values: Mapping[str, Any], where: str = "sim config",
                        registry: VehicleRegistry | None = None) -> SimConfig:
    """Build and validate a :class:`SimConfig` from a ``ros__parameters`` mapping.

    ``drones.cfN.model`` names a type of ``registry`` (default: params/vehicles.yaml).
    """
    values = copy.deepcopy(dict(values))
    if "models" in values:
        raise SimConfigError(f"{where}: parameter 'models' is no longer read: vehicle types live in "
                             "params/vehicles.yaml ('types'); drones.cfN.model names one of them")
    registry = registry or load_vehicles()
    values["drones"] = _build_drones(registry, values.get("drones"))
    _fill_reference_mass(values, registry)
    _pair_gains(values, registry)
    config = build_nested_dataclass(SimConfig, values, where, error=SimConfigError)
    config.validate()
    return config


def load_sim_config(path: str = "sim.yaml", overrides: Mapping[str, Any] | None = None,
                    node_name: str = NODE_NAME, registry: VehicleRegistry | None = None) -> SimConfig:
    """Load ``params/sim.yaml`` (or ``path``) with the rates of ``params/timing.yaml``,
    deep-merge ``overrides`` and validate.

    Parameters
    ----------
    path
        A YAML file, or a bare name looked up in ``params/``. Rates it sets must equal the
        timing block's (:class:`~lingp_mpc_ros.errors.ParameterError` otherwise).
    overrides
        Nested mapping merged over the file's ``ros__parameters``; e.g.
        ``{"effects": {"downwash": {"enabled": False}}}``. A ``drones`` override replaces
        the drones mapping entry by entry.
    node_name
        Section of the file to read.
    registry
        The vehicle types ``drones.cfN.model`` names (default: params/vehicles.yaml).
    """
    values = node_params(path, node_name)
    where = f"{path}:/{node_name}"
    values = load_timing().fill(values, TIMING_KEYS, where)
    if overrides and "drones" in overrides:
        # A drones override lists the whole swarm: it replaces, not merges, the file's drones.
        values["drones"] = {}
    return config_from_mapping(deep_merge(values, overrides), where=where, registry=registry)


def all_effects_off(overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Overrides that switch every effect, mocap noise and estimate noise off (then ``overrides``)."""
    off = {
        "effects": {name: {"enabled": False} for name in
                    ("downwash", "ground_effect", "rotor_drag", "thrust_scale", "mass_offset", "wind")},
        "mocap": {"position_std_m": 0.0, "angle_std_rad": 0.0, "dropout_prob": 0.0},
        "onboard_estimate": {"position_std_m": 0.0, "velocity_std_mps": 0.0, "attitude_std_rad": 0.0,
                             "rate_std_radps": 0.0},
    }
    return deep_merge(off, overrides)
