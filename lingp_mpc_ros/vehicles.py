"""The vehicle registry (``params/vehicles.yaml``): vehicle types and the drone-id -> type map.

Every reader of vehicle constants reads this one file: the flight-log importers (mass and
thrust model of a logged drone), the simulator (``params/sim.yaml`` ``drones.cfN.model``
names a type), the controller's belief (``params/mpc.yaml`` ``model.vehicle``). A type may
start from another one (``like: <type>``) and set only the keys that differ.

Generic helper: imports only :mod:`lingp_mpc_ros.params` and :mod:`lingp_mpc_ros.errors`,
so the simulator core may use it (tests/sim_bridge/test_dependencies.py).
"""

from __future__ import annotations

import dataclasses
import math
import types as _types
from pathlib import Path
from typing import Any, Mapping, NamedTuple, Optional

from lingp_mpc_ros.errors import DataError, ParameterError
from lingp_mpc_ros.params import build_dataclass, node_params, params_dir

SECTION = "vehicles"


class UnknownVehicleError(DataError):
    """A drone id (or type name) that the registry does not list."""


@dataclasses.dataclass(frozen=True)
class VehicleType:
    """Physical parameters of one vehicle type (SI units, rotor layout of docs/CONVENTIONS.md).

    Attributes
    ----------
    name
        Type name, e.g. ``"cf2x"``, ``"cf21_stock"``, ``"cf21_parrot"``.
    mass_kg
        Take-off mass (kg).
    arm_m
        Centre to rotor axis (m); rotors at (+-a, +-a), a = arm / sqrt(2).
    inertia_kgm2
        Principal inertia (Ixx, Iyy, Izz) about the body axes (kg m^2).
    prop_radius_m
        Propeller radius (m).
    km_nm_per_radps2, kf_n_per_radps2
        Yaw torque and thrust per rotor per squared rotor speed (N m, N per (rad/s)^2).
    thrust_to_weight
        Maximum total thrust / weight (sets the maximum rotor speed).
    motor_tau_s
        First-order rotor-speed lag (s); 0 = none.
    rotor_speed_min_radps
        Lowest rotor speed (rad/s).
    body_half_extents_m
        Half sizes of the collision box (m), body frame.
    thrust_poly_g
        Per-motor thrust polynomial in grams, (c00, c10, c01, c20, c11) of
        ``c00 + c10 u + c01 v + c20 u^2 + c11 u v`` with u = pwm / 65536, v = vbat / 4.2;
        ``None`` if the type has none.
    """

    name: str
    mass_kg: float
    arm_m: float
    inertia_kgm2: tuple[float, float, float]
    prop_radius_m: float
    km_nm_per_radps2: float
    kf_n_per_radps2: float
    thrust_to_weight: float
    motor_tau_s: float
    rotor_speed_min_radps: float
    body_half_extents_m: tuple[float, float, float]
    thrust_poly_g: Optional[tuple] = None

    def __post_init__(self) -> None:
        where = f"vehicle type {self.name!r}"
        for name in ("mass_kg", "arm_m", "prop_radius_m", "km_nm_per_radps2", "kf_n_per_radps2"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f"{where}: {name} = {value!r}; expected a finite number > 0")
        if not self.thrust_to_weight > 1.0:
            raise ParameterError(f"{where}: thrust_to_weight = {self.thrust_to_weight!r}; expected > 1")
        if not (self.motor_tau_s >= 0.0 and self.rotor_speed_min_radps >= 0.0):
            raise ParameterError(f"{where}: motor_tau_s = {self.motor_tau_s!r}, rotor_speed_min_radps = "
                                 f"{self.rotor_speed_min_radps!r}; expected both >= 0")
        for name in ("inertia_kgm2", "body_half_extents_m"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != 3 or not all(v > 0 for v in value):
                raise ParameterError(f"{where}: {name} = {getattr(self, name)!r}; expected three positive values")
            object.__setattr__(self, name, value)
        if self.thrust_poly_g is not None:
            poly = tuple(float(c) for c in self.thrust_poly_g)
            if len(poly) != 5:
                raise ParameterError(f"{where}: thrust_poly_g = {self.thrust_poly_g!r}; expected 5 coefficients "
                                     "(c00, c10, c01, c20, c11) or null")
            object.__setattr__(self, "thrust_poly_g", poly)

    def physical(self) -> dict[str, Any]:
        """The rigid-body and rotor keys (everything except ``name`` and ``thrust_poly_g``)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name not in ("name", "thrust_poly_g")}


class VehicleRegistry(NamedTuple):
    """Vehicle types and which type each drone id is (immutable: its mappings are read-only views).

    Attributes
    ----------
    types
        Type name -> :class:`VehicleType`.
    drones
        Drone id (e.g. ``"cf50"``, ``"cf101"``) -> type name.
    default_type
        Source (e.g. ``"nanobench"``) -> type name, for sources whose logs name no drone id.
    source
        The file the registry was read from (for error messages).
    """

    types: Mapping[str, VehicleType]
    drones: Mapping[str, str]
    default_type: Mapping[str, str]
    source: str

    def type_of(self, drone_id: str) -> VehicleType:
        """The :class:`VehicleType` of ``drone_id`` (:class:`UnknownVehicleError` if not listed)."""
        return self.types[self.type_name_of(drone_id)]

    def type_name_of(self, drone_id: str) -> str:
        """The type name of ``drone_id`` (:class:`UnknownVehicleError` if not listed)."""
        if drone_id not in self.drones:
            raise UnknownVehicleError(f"drone id {drone_id!r} is not in the vehicle registry {self.source} "
                                      f"(drones: {sorted(self.drones)}); add it under 'drones:' with its type")
        return self.drones[drone_id]

    def vehicle(self, type_name: str) -> VehicleType:
        """The type called ``type_name`` (:class:`UnknownVehicleError` if not listed)."""
        if type_name not in self.types:
            raise UnknownVehicleError(f"vehicle type {type_name!r} is not in the vehicle registry {self.source}; "
                                      f"types: {sorted(self.types)}")
        return self.types[type_name]

    def with_drones(self, drones: Mapping[str, str]) -> "VehicleRegistry":
        """This registry with more drone ids (e.g. a simulated scenario's ``{"cf2": "cf21_parrot"}``)."""
        for drone, name in drones.items():
            self.vehicle(name)  # UnknownVehicleError naming the type and the file
        merged = {**self.drones, **{str(k): str(v) for k, v in drones.items()}}
        return self._replace(drones=_types.MappingProxyType(merged))

    def default_type_of(self, source: str) -> VehicleType:
        """The type of every drone of a source whose logs carry no drone id (e.g. ``"nanobench"``)."""
        if source not in self.default_type:
            raise UnknownVehicleError(f"source {source!r} has no default_type in the vehicle registry "
                                      f"{self.source} (default_type: {dict(self.default_type)})")
        return self.vehicle(self.default_type[source])


def _resolve(name: str, raw: Mapping[str, Any], where: str, seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The keys of type ``name`` with its ``like:`` chain filled in."""
    if name in seen:
        raise ParameterError(f"{where}/types: 'like' forms a cycle {' -> '.join(seen + (name,))}")
    if name not in raw:
        raise ParameterError(f"{where}/types/{seen[-1]}: like = {name!r}; expected one of {sorted(raw)}")
    entry = dict(raw[name] or {})
    base = entry.pop("like", None)
    if base is None:
        return entry
    return {**_resolve(str(base), raw, where, seen + (name,)), **entry}


def registry_from_mapping(values: Mapping[str, Any], where: str) -> VehicleRegistry:
    """Build and check a :class:`VehicleRegistry` from the ``ros__parameters`` of vehicles.yaml."""
    unknown = sorted(set(values) - {"types", "drones", "default_type"})
    if unknown:
        raise ParameterError(f"{where}: unknown key(s) {unknown}; expected 'types', 'drones', 'default_type'")
    raw = dict(values.get("types") or {})
    if not raw:
        raise ParameterError(f"{where}: 'types' is empty; expected at least one vehicle type")
    types = {str(name): build_dataclass(VehicleType, {**_resolve(str(name), raw, where), "name": str(name)},
                                        f"{where}/types/{name}") for name in raw}
    default_type = {str(k): str(v) for k, v in (values.get("default_type") or {}).items()}
    for source, name in default_type.items():
        _require_type(name, types, f"{where}/default_type/{source}")
    drones = _drone_map(values.get("drones"), types, where)
    return VehicleRegistry(_types.MappingProxyType(types), _types.MappingProxyType(drones),
                           _types.MappingProxyType(default_type), where)


def _require_type(name: str, types: Mapping[str, VehicleType], where: str) -> None:
    if name not in types:
        raise ParameterError(f"{where}: type {name!r} is not in 'types' ({sorted(types)})")


def _drone_map(groups: Any, types: Mapping[str, VehicleType], where: str) -> dict[str, str]:
    """``drones: [{type: T, ids: [...]}, ...]`` -> drone id -> type name (an id in two groups is an error)."""
    drones: dict[str, str] = {}
    for i, group in enumerate(groups or []):
        if not isinstance(group, Mapping) or set(group) != {"type", "ids"}:
            raise ParameterError(f"{where}/drones[{i}] = {group!r}: expected a mapping with 'type' and 'ids'")
        _require_type(str(group["type"]), types, f"{where}/drones[{i}]")
        for drone in group["ids"] or []:
            if str(drone) in drones:
                raise ParameterError(f"{where}/drones[{i}]: id {drone!r} is already of type {drones[str(drone)]!r}")
            drones[str(drone)] = str(group["type"])
    return drones


def load_vehicles(path: str = "vehicles.yaml", node_name: str = SECTION) -> VehicleRegistry:
    """Read the vehicle registry (a bare file name is looked up in ``params/``, as node_params does)."""
    file = Path(path)
    if not file.is_absolute() and not file.exists():
        file = params_dir() / file
    return registry_from_mapping(node_params(file, node_name), f"{file}:/{node_name}")
