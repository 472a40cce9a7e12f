"""Parameters of the linear MPC (params/mpc.yaml, node /mpc_controller)."""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Mapping

import numpy as np

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.model.quad_params import VEHICLE_KEYS as QUAD_VEHICLE_KEYS
from lingp_mpc_ros.model.quad_params import QuadrotorParams, quadrotor_params_from_mapping
from lingp_mpc_ros.params import build_dataclass, build_nested_dataclass, node_params
from lingp_mpc_ros.timing import load_timing

BACKENDS = ("admm", "osqp")


def _positive(owner: str, name: str, value: Any) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParameterError(f"{owner}.{name} = {value!r}: expected a finite number > 0")


def _nonnegative_triplet(owner: str, name: str, value: Any) -> tuple[float, float, float]:
    try:
        vals = tuple(float(v) for v in value)
    except TypeError:
        raise ParameterError(f"{owner}.{name} = {value!r}: expected 3 numbers >= 0") from None
    if len(vals) != 3 or not all(math.isfinite(v) and v >= 0 for v in vals):
        raise ParameterError(f"{owner}.{name} = {value!r}: expected 3 finite numbers >= 0")
    return vals


@dataclasses.dataclass(frozen=True)
class MpcWeights:
    """Quadratic stage weights.

    State weights are per SI unit of the state deviation; the input weight ``r_input`` is per
    rotor on the input normalized by hover, u / u_hover - 1 (dimensionless), which keeps the
    QP well scaled (u itself is ~2e6 (rad/s)^2).
    """

    q_position: tuple[float, float, float] = (100.0, 100.0, 200.0)
    q_attitude: tuple[float, float, float] = (2.0, 2.0, 2.0)
    q_velocity: tuple[float, float, float] = (4.0, 4.0, 8.0)
    q_rates: tuple[float, float, float] = (0.05, 0.05, 0.05)
    r_input: float = 2.0

    def __post_init__(self) -> None:
        for name in ("q_position", "q_attitude", "q_velocity", "q_rates"):
            object.__setattr__(self, name, _nonnegative_triplet("MpcWeights", name, getattr(self, name)))
        _positive("MpcWeights", "r_input", self.r_input)

    @property
    def q_diag(self) -> np.ndarray:
        """Diagonal of the state weight Q (12,) in the state order [p, rpy, v, omega]."""
        return np.array(self.q_position + self.q_attitude + self.q_velocity + self.q_rates)


@dataclasses.dataclass(frozen=True)
class MpcConstraints:
    """Constraint parameters: tilt box (rad), minimum separation (m), activation distance (m)."""

    tilt_max_rad: float = 0.5
    min_separation_m: float = 0.1
    collision_activation_m: float = 0.6

    def __post_init__(self) -> None:
        for name in ("tilt_max_rad", "min_separation_m", "collision_activation_m"):
            _positive("MpcConstraints", name, getattr(self, name))
        if self.tilt_max_rad >= math.pi / 2:
            raise ParameterError(f"MpcConstraints.tilt_max_rad = {self.tilt_max_rad!r}: expected < pi/2")
        if self.collision_activation_m <= self.min_separation_m:
            raise ParameterError(
                f"MpcConstraints.collision_activation_m = {self.collision_activation_m!r}: expected > "
                f"min_separation_m = {self.min_separation_m!r}"
            )


@dataclasses.dataclass(frozen=True)
class OsqpSettings:
    """Settings passed to ``osqp.OSQP.setup`` (names as in osqp 1.x)."""

    eps_abs: float = 1.0e-4
    eps_rel: float = 1.0e-4
    max_iter: int = 400
    rho: float = 0.01
    sigma: float = 1.0e-6
    alpha: float = 1.6
    adaptive_rho: bool = False
    check_termination: int = 5
    polishing: bool = False

    def __post_init__(self) -> None:
        for name in ("eps_abs", "eps_rel", "rho", "sigma", "alpha", "max_iter", "check_termination"):
            _positive("OsqpSettings", name, getattr(self, name))


@dataclasses.dataclass(frozen=True)
class AdmmSettings:
    """Settings of the Riccati-ADMM.

    ``rho`` is the fixed penalty of the input slacks; ``rho_tilt`` and ``rho_position`` those of
    the roll/pitch box and the position (half-space) slacks (the Riccati factorization is cached
    for these values); ``alpha`` over-relaxation; tolerances on the max-norm residuals.
    """

    rho: float = 3.0
    rho_tilt: float = 3.0
    rho_position: float = 100.0
    alpha: float = 1.0
    max_iter: int = 200
    eps_primal: float = 1.0e-4
    eps_dual: float = 1.0e-4
    check_every: int = 1

    def __post_init__(self) -> None:
        for name in ("rho", "rho_tilt", "rho_position", "max_iter", "eps_primal", "eps_dual", "check_every"):
            _positive("AdmmSettings", name, getattr(self, name))
        if not 0.0 < self.alpha < 2.0:
            raise ParameterError(f"AdmmSettings.alpha = {self.alpha!r}: expected 0 < alpha < 2 (over-relaxation)")


@dataclasses.dataclass(frozen=True)
class FallbackSettings:
    """``accept_inaccurate``: use an unconverged (max-iter) solution, clamped, instead of LQR."""

    accept_inaccurate: bool = True


@dataclasses.dataclass(frozen=True)
class MpcParams:
    """All parameters of :class:`~lingp_mpc_ros.control.controller.LinMpcController`."""

    control_period_s: float = 0.01
    horizon: int = 20
    backend: str = "admm"
    model: QuadrotorParams = QuadrotorParams()
    weights: MpcWeights = MpcWeights()
    constraints: MpcConstraints = MpcConstraints()
    osqp: OsqpSettings = OsqpSettings()
    admm: AdmmSettings = AdmmSettings()
    fallback: FallbackSettings = FallbackSettings()

    def __post_init__(self) -> None:
        _positive("MpcParams", "control_period_s", self.control_period_s)
        if not isinstance(self.horizon, int) or self.horizon < 1:
            raise ParameterError(f"MpcParams.horizon = {self.horizon!r}: expected an integer >= 1")
        if self.backend not in BACKENDS:
            raise ParameterError(f"MpcParams.backend = {self.backend!r}: expected one of {BACKENDS}")


_NESTED = {
    "model": lambda v, w: quadrotor_params_from_mapping(v, w),
    "weights": lambda v, w: build_dataclass(MpcWeights, v, w),
    "constraints": lambda v, w: build_dataclass(MpcConstraints, v, w),
    "osqp": lambda v, w: build_dataclass(OsqpSettings, v, w),
    "admm": lambda v, w: build_dataclass(AdmmSettings, v, w),
    "fallback": lambda v, w: build_dataclass(FallbackSettings, v, w),
}


#: Keys of params/mpc.yaml that derive from params/timing.yaml.
TIMING_KEYS = {"control_period_s": "control_period_s"}
#: Keys of the belief that come from its vehicle type in params/vehicles.yaml (``model.vehicle``).
VEHICLE_KEYS = {f"model.{key}": source for key, source in QUAD_VEHICLE_KEYS.items()}


def mpc_params_from_mapping(values: Mapping[str, Any], where: str) -> MpcParams:
    """Build :class:`MpcParams` from a (nested) ``ros__parameters`` mapping and params/timing.yaml."""
    return build_nested_dataclass(MpcParams, load_timing().fill(values, TIMING_KEYS, where), where, _NESTED)


def load_mpc_params(path: str | os.PathLike = "mpc.yaml", node_name: str = "mpc_controller") -> MpcParams:
    """Read :class:`MpcParams` from a params file (default params/mpc.yaml, node /mpc_controller);
    ``control_period_s`` is params/timing.yaml's control period."""
    return mpc_params_from_mapping(node_params(path, node_name), f"{path}:/{node_name.lstrip('/')}")


def mpc_params_for_vehicle(mpc_params: MpcParams, vehicle: str | None) -> MpcParams:
    """``mpc_params`` believing vehicle type ``vehicle`` (params/vehicles.yaml; None or "": its own model)."""
    if not vehicle:
        return mpc_params
    from lingp_mpc_ros.model.quad_params import quadrotor_params_for

    model = quadrotor_params_for(vehicle, {"gravity_mps2": mpc_params.model.gravity_mps2})
    return dataclasses.replace(mpc_params, model=model)
