"""Physical parameters of the quadrotor as the controller believes them.

The belief starts from a vehicle type of ``params/vehicles.yaml`` (``model: {vehicle: cf2x}``
in params/mpc.yaml) and may override single keys; :func:`quadrotor_params_for` gives the
belief of any type, so each drone of a mixed swarm gets its own.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Mapping

import numpy as np

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.params import build_dataclass, node_params
from lingp_mpc_ros.vehicles import VehicleRegistry, VehicleType, load_vehicles

#: Fields of :class:`QuadrotorParams` that come from the vehicle type, not from the belief's file.
VEHICLE_KEYS = {"mass_kg": "mass_kg", "inertia_kgm2": "inertia_kgm2", "kf_n_per_radps2": "kf_n_per_radps2",
                "km_nm_per_radps2": "km_nm_per_radps2", "arm_m": "arm_m",
                "rotor_speed_min_radps": "rotor_speed_min_radps",
                "rotor_speed_max_radps": "thrust_to_weight"}


@dataclasses.dataclass(frozen=True)
class QuadrotorParams:
    """Rigid-body and rotor parameters (SI units, rotor layout of docs/CONVENTIONS.md).

    Attributes
    ----------
    mass_kg
        Total mass (kg).
    inertia_kgm2
        Diagonal of the body-frame inertia (Ixx, Iyy, Izz) (kg m^2).
    kf_n_per_radps2
        Thrust coefficient: thrust per rotor = kf w^2 (N / (rad/s)^2).
    km_nm_per_radps2
        Yaw reaction coefficient: torque per rotor = km w^2 (N m / (rad/s)^2).
    arm_m
        Distance from the centre to a rotor axis (m); the rotors sit at (+-a, +-a), a = arm / sqrt(2).
    rotor_speed_min_radps, rotor_speed_max_radps
        Rotor speed limits (rad/s).
    gravity_mps2
        Magnitude of gravity, acting along world -z (m/s^2).
    """

    # Defaults: the cf2x type of params/vehicles.yaml (tests/foundation/test_params_defaults.py).
    mass_kg: float = 0.027
    inertia_kgm2: tuple[float, float, float] = (1.4e-5, 1.4e-5, 2.17e-5)
    kf_n_per_radps2: float = 2.882e-8
    km_nm_per_radps2: float = 7.241e-10
    arm_m: float = 0.0397
    rotor_speed_min_radps: float = 0.0
    rotor_speed_max_radps: float = math.sqrt(2.25 * 0.027 * 9.81 / (4.0 * 2.882e-8))  # thrust-to-weight 2.25
    gravity_mps2: float = 9.81

    def __post_init__(self) -> None:
        for name in ("mass_kg", "kf_n_per_radps2", "km_nm_per_radps2", "arm_m", "rotor_speed_max_radps", "gravity_mps2"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f"QuadrotorParams.{name} = {value!r}: expected a finite number > 0")
        inertia = tuple(float(v) for v in self.inertia_kgm2)
        if len(inertia) != 3 or not all(math.isfinite(v) and v > 0 for v in inertia):
            raise ParameterError(f"QuadrotorParams.inertia_kgm2 = {self.inertia_kgm2!r}: expected 3 finite numbers > 0")
        object.__setattr__(self, "inertia_kgm2", inertia)
        if not (0.0 <= self.rotor_speed_min_radps < self.rotor_speed_max_radps):
            raise ParameterError(
                f"QuadrotorParams.rotor_speed_min_radps = {self.rotor_speed_min_radps!r}: expected "
                f"0 <= min < rotor_speed_max_radps = {self.rotor_speed_max_radps!r}"
            )
        if self.hover_rotor_speed_radps >= self.rotor_speed_max_radps:
            raise ParameterError(
                f"QuadrotorParams.rotor_speed_max_radps = {self.rotor_speed_max_radps!r}: the vehicle cannot hover "
                f"(hover needs {self.hover_rotor_speed_radps:.1f} rad/s)"
            )

    @property
    def inertia_matrix_kgm2(self) -> np.ndarray:
        """Body-frame inertia as a (3, 3) diagonal matrix (kg m^2)."""
        return np.diag(self.inertia_kgm2)

    @property
    def hover_input_radps2(self) -> float:
        """Squared rotor speed per rotor at hover, m g / (4 kf) ((rad/s)^2)."""
        return self.mass_kg * self.gravity_mps2 / (4.0 * self.kf_n_per_radps2)

    @property
    def hover_rotor_speed_radps(self) -> float:
        """Rotor speed at hover (rad/s)."""
        return math.sqrt(self.hover_input_radps2)

    @property
    def input_bounds_radps2(self) -> tuple[float, float]:
        """Bounds on each squared rotor speed ((rad/s)^2)."""
        return self.rotor_speed_min_radps**2, self.rotor_speed_max_radps**2

    @property
    def mixer(self) -> np.ndarray:
        """Map (4, 4) from squared rotor speeds to [thrust_n, tau_x_nm, tau_y_nm, tau_z_nm] (body frame)."""
        kf, km = self.kf_n_per_radps2, self.km_nm_per_radps2
        a = self.arm_m / math.sqrt(2.0)
        return np.array(
            [
                [kf, kf, kf, kf],
                [-kf * a, -kf * a, kf * a, kf * a],
                [-kf * a, kf * a, kf * a, -kf * a],
                [km, -km, km, -km],
            ]
        )


def quadrotor_params_for(vehicle: "str | VehicleType", overrides: Mapping[str, Any] | None = None,
                         registry: VehicleRegistry | None = None, where: str = "model") -> QuadrotorParams:
    """The belief of a vehicle type (a name in ``params/vehicles.yaml`` or a :class:`VehicleType`).

    Parameters
    ----------
    vehicle
        The type; a name is looked up in ``registry`` (default: params/vehicles.yaml).
    overrides
        Single :class:`QuadrotorParams` keys that differ from the type (e.g. ``gravity_mps2``,
        a believed ``mass_kg``); the maximum rotor speed is the type's whatever mass is believed.
    """
    if not isinstance(vehicle, VehicleType):
        vehicle = (registry or load_vehicles()).vehicle(str(vehicle))
    values = dict(overrides or {})
    gravity_mps2 = float(values.get("gravity_mps2", QuadrotorParams.gravity_mps2))
    base = {key: getattr(vehicle, key) for key in VEHICLE_KEYS if key != "rotor_speed_max_radps"}
    base["rotor_speed_max_radps"] = math.sqrt(
        vehicle.thrust_to_weight * vehicle.mass_kg * gravity_mps2 / (4.0 * vehicle.kf_n_per_radps2))
    return build_dataclass(QuadrotorParams, {**base, **values}, where)


def quadrotor_params_from_mapping(values: Mapping[str, Any], where: str) -> QuadrotorParams:
    """Build :class:`QuadrotorParams` from a parameter mapping (e.g. the ``model`` block of params/mpc.yaml).

    With a ``vehicle`` key the type's values are the base and the other keys override them;
    without one, the keys are taken as they are (missing ones keep the cf2x defaults).
    """
    values = dict(values)
    if "vehicle" not in values:
        return build_dataclass(QuadrotorParams, values, where)
    return quadrotor_params_for(values.pop("vehicle"), values, where=where)


def load_quadrotor_params(path: str | os.PathLike = "mpc.yaml", node_name: str = "mpc_controller") -> QuadrotorParams:
    """Read the ``model`` block of a node's parameters (default: params/mpc.yaml, /mpc_controller)."""
    values = node_params(path, node_name)
    return quadrotor_params_from_mapping(values.get("model", {}), f"{path}:/{node_name.lstrip('/')}/model")
