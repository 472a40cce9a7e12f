"""Parameters of the in-process loop and of the per-role cores (``params/fly.yaml``, section ``/fly``)."""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Mapping

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.params import build_nested_dataclass, node_params
from lingp_mpc_ros.timing import load_timing


def _positive(owner: str, name: str, value: Any) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParameterError(f"{owner}.{name} = {value!r}: expected a finite number > 0")


@dataclasses.dataclass(frozen=True)
class LinearizerParams:
    """Linearizer core: rate (Hz, sim time; params/timing.yaml), pose staleness limit (s), interaction radius (m)."""

    rate_hz: float = 10.0
    pose_max_age_s: float = 0.1
    interaction_radius_m: float = 1.0

    def __post_init__(self) -> None:
        for name in ("rate_hz", "pose_max_age_s", "interaction_radius_m"):
            _positive("linearizer", name, getattr(self, name))


@dataclasses.dataclass(frozen=True)
class ControllerParams:
    """Drone controller wrapper: LinGP age limit (s) and neighbour-pose age limit (s), sim time."""

    lingp_max_age_s: float = 0.3
    pose_max_age_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("lingp_max_age_s", "pose_max_age_s"):
            _positive("controller", name, getattr(self, name))


@dataclasses.dataclass(frozen=True)
class EstimatorParams:
    """Force estimator belief: rotor-speed lag time constant (s), 0 = none."""

    motor_tau_s: float = 0.03

    def __post_init__(self) -> None:
        if not (math.isfinite(self.motor_tau_s) and self.motor_tau_s >= 0):
            raise ParameterError(f"estimator.motor_tau_s = {self.motor_tau_s!r}: expected a finite number >= 0")


@dataclasses.dataclass(frozen=True)
class CollectParams:
    """Collection flight: the upper drone sweeps d_x in [-L, L] at each height difference (m)."""

    heights_m: tuple = (0.15, 0.25, 0.35, 0.45, 0.55)
    lateral_half_range_m: float = 0.5
    lateral_offsets_m: tuple = (0.0,)
    sweep_time_s: float = 3.0
    climb_time_s: float = 1.0
    hold_before_s: float = 1.0
    hold_after_s: float = 0.5

    def __post_init__(self) -> None:
        if not self.heights_m or not all(isinstance(h, (int, float)) and h > 0 for h in self.heights_m):
            raise ParameterError(f"collect.heights_m = {self.heights_m!r}: expected a non-empty list of numbers > 0 (m)")
        if not self.lateral_offsets_m:
            raise ParameterError("collect.lateral_offsets_m: expected at least one value (m)")
        for name in ("lateral_half_range_m", "sweep_time_s", "climb_time_s"):
            _positive("collect", name, getattr(self, name))
        for name in ("hold_before_s", "hold_after_s"):
            if not getattr(self, name) >= 0:
                raise ParameterError(f"collect.{name} = {getattr(self, name)!r}: expected >= 0 (s)")


@dataclasses.dataclass(frozen=True)
class FlyParams:
    """Drone roles and the per-role cores' parameters (the loop's rates: params/timing.yaml)."""

    lower_drone: str = "cf1"
    upper_drone: str = "cf2"
    linearizer: LinearizerParams = LinearizerParams()
    controller: ControllerParams = ControllerParams()
    estimator: EstimatorParams = EstimatorParams()
    collect: CollectParams = CollectParams()

    def __post_init__(self) -> None:
        if self.lower_drone == self.upper_drone:
            raise ParameterError(f"fly.upper_drone = {self.upper_drone!r}: expected a drone other than lower_drone")


_NESTED = {"linearizer": LinearizerParams, "controller": ControllerParams, "estimator": EstimatorParams,
           "collect": CollectParams}

#: Keys of params/fly.yaml that derive from params/timing.yaml.
TIMING_KEYS = {"linearizer.rate_hz": "linearizer_rate_hz"}


def fly_params_from_mapping(values: Mapping[str, Any], where: str) -> FlyParams:
    """Build :class:`FlyParams` from a nested ``ros__parameters`` mapping and params/timing.yaml."""
    return build_nested_dataclass(FlyParams, load_timing().fill(values, TIMING_KEYS, where), where, _NESTED)


def load_fly_params(path: str | os.PathLike = "fly.yaml", node_name: str = "fly") -> FlyParams:
    """Read :class:`FlyParams` (default params/fly.yaml, section /fly) with the linearizer's rate of params/timing.yaml."""
    return fly_params_from_mapping(node_params(path, node_name), f"{path}:/{node_name}")
