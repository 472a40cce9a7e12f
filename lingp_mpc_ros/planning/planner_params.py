"""Planner parameters (params/planner.yaml, node /planner)."""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Mapping

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.params import build_nested_dataclass, node_params
from lingp_mpc_ros.timing import load_timing


def _triplet(owner: str, name: str, value: Any) -> tuple[float, float, float]:
    try:
        vals = tuple(float(v) for v in value)
    except TypeError:
        raise ParameterError(f"{owner}.{name} = {value!r}: expected 3 numbers") from None
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise ParameterError(f"{owner}.{name} = {value!r}: expected 3 finite numbers")
    return vals


def _check_nonnegative(owner: str, obj: Any, names: tuple[str, ...], strict: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(obj, name)
        ok = isinstance(value, (int, float)) and math.isfinite(value) and (value > 0 if name in strict else value >= 0)
        if not ok:
            raise ParameterError(f"{owner}.{name} = {value!r}: expected a finite number {'> 0' if name in strict else '>= 0'}")


@dataclasses.dataclass(frozen=True)
class SwapParams:
    """The paper's swap: two drones exchange x-y positions, the upper one ``dz_m`` higher."""

    center_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    separation_m: float = 0.5
    heading_rad: float = 0.0
    dz_m: float = 0.3
    duration_s: float = 6.0
    hold_before_s: float = 1.0
    hold_after_s: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_m", _triplet("SwapParams", "center_m", self.center_m))
        _check_nonnegative(
            "SwapParams", self, ("separation_m", "dz_m", "duration_s", "hold_before_s", "hold_after_s"), ("separation_m", "duration_s")
        )


@dataclasses.dataclass(frozen=True)
class PassThroughParams:
    """Timing of the "pass through relative position x*" plan (the BO's motion-planning oracle)."""

    center_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    approach_time_s: float = 3.0
    hold_s: float = 1.0
    return_time_s: float = 3.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_m", _triplet("PassThroughParams", "center_m", self.center_m))
        _check_nonnegative(
            "PassThroughParams", self, ("approach_time_s", "hold_s", "return_time_s"), ("approach_time_s", "return_time_s")
        )


def _check_vehicles(owner: str, vehicles: Any, minimum: int) -> tuple[str, ...]:
    if isinstance(vehicles, str) or not all(isinstance(v, str) and v for v in vehicles) or len(vehicles) < minimum:
        raise ParameterError(f"{owner}.vehicles = {vehicles!r}: expected a list of at least {minimum} vehicle type "
                             "names (params/vehicles.yaml), bottom up")
    return tuple(vehicles)


@dataclasses.dataclass(frozen=True)
class StackedSwapParams:
    """A stacked swap (:mod:`lingp_mpc_ros.planning.scenarios`): one drone per entry of
    ``vehicles`` (vehicle types, bottom up), ``dz_m`` apart, across a circle of ``radius_m``."""

    vehicles: tuple[str, ...] = ("cf2x", "cf2x", "cf2x")
    center_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    radius_m: float = 0.25
    heading_rad: float = 0.0
    dz_m: float = 0.3
    duration_s: float = 6.0
    hold_before_s: float = 1.0
    hold_after_s: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_m", _triplet("StackedSwapParams", "center_m", self.center_m))
        object.__setattr__(self, "vehicles", _check_vehicles("StackedSwapParams", self.vehicles, 2))
        _check_nonnegative("StackedSwapParams", self, ("radius_m", "dz_m", "duration_s", "hold_before_s", "hold_after_s"),
                           ("radius_m", "dz_m", "duration_s"))


@dataclasses.dataclass(frozen=True)
class KOverOneParams:
    """``k`` drones of type ``upper_vehicle`` cross above a hovering ``lower_vehicle``, the lowest
    ``dz_m`` above it, the others ``dz_step_m`` apart, along lines of half length ``half_length_m``."""

    k: int = 2
    lower_vehicle: str = "cf2x"
    upper_vehicle: str = "cf2x"
    center_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    half_length_m: float = 0.6
    heading_rad: float = 0.0
    dz_m: float = 0.3
    dz_step_m: float = 0.2
    duration_s: float = 6.0
    hold_before_s: float = 1.0
    hold_after_s: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_m", _triplet("KOverOneParams", "center_m", self.center_m))
        if isinstance(self.k, bool) or not isinstance(self.k, int) or self.k < 1:
            raise ParameterError(f"KOverOneParams.k = {self.k!r}: expected an integer >= 1 (drones crossing above)")
        _check_vehicles("KOverOneParams", (self.lower_vehicle, self.upper_vehicle), 2)
        _check_nonnegative("KOverOneParams", self, ("half_length_m", "dz_m", "dz_step_m", "duration_s", "hold_before_s",
                                                    "hold_after_s"), ("half_length_m", "dz_m", "dz_step_m", "duration_s"))


@dataclasses.dataclass(frozen=True)
class ScenarioParams:
    """The swarm scenarios by name (params/planner.yaml ``scenarios``); ``swap`` is :class:`SwapParams`."""

    swap_sss: StackedSwapParams = StackedSwapParams()
    swap_sls: StackedSwapParams = StackedSwapParams(vehicles=("cf2x", "cf21_parrot", "cf2x"))
    k_over_one: KOverOneParams = KOverOneParams()


@dataclasses.dataclass(frozen=True)
class PlannerParams:
    """All planner parameters; ``control_period_s`` is the sampling period of the references."""

    control_period_s: float = 0.01
    swap: SwapParams = SwapParams()
    pass_through: PassThroughParams = PassThroughParams()
    scenarios: ScenarioParams = ScenarioParams()

    def __post_init__(self) -> None:
        _check_nonnegative("PlannerParams", self, ("control_period_s",), ("control_period_s",))


#: Keys of params/planner.yaml that derive from params/timing.yaml.
TIMING_KEYS = {"control_period_s": "control_period_s"}


def planner_params_from_mapping(values: Mapping[str, Any], where: str) -> PlannerParams:
    """Build :class:`PlannerParams` from a (nested) ``ros__parameters`` mapping and params/timing.yaml."""
    values = load_timing().fill(values, TIMING_KEYS, where)
    return build_nested_dataclass(PlannerParams, values, where, {"swap": SwapParams, "pass_through": PassThroughParams})


def load_planner_params(path: str | os.PathLike = "planner.yaml", node_name: str = "planner") -> PlannerParams:
    """Read :class:`PlannerParams` (default params/planner.yaml, node /planner); ``control_period_s``
    is params/timing.yaml's control period."""
    return planner_params_from_mapping(node_params(path, node_name), f"{path}:/{node_name.lstrip('/')}")
