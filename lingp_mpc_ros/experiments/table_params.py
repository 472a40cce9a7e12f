"""Parameters of ``lingp table`` (params/table.yaml, section ``/table``)."""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Mapping

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.experiments.episodes import EpisodeParams
from lingp_mpc_ros.params import build_nested_dataclass, node_params

PRESETS = ("paper", "realistic")
UPPER_CONTROLLERS = ("linmpc", "pid")


def _dz_list(owner: str, value: Any) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ParameterError(f"{owner}.dz_m = {value!r}: expected a list of numbers (m)") from None
    if not vals or not all(math.isfinite(v) and v > 0 for v in vals):
        raise ParameterError(f"{owner}.dz_m = {value!r}: expected a non-empty list of numbers > 0 (m)")
    return vals


def _count(owner: str, name: str, value: Any, minimum: int) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise ParameterError(f"{owner}.{name} = {value!r}: expected an integer >= {minimum}")


@dataclasses.dataclass(frozen=True)
class QuickParams:
    """The ``--quick`` budget: seeds, episodes per BO run, columns (m)."""

    n_seeds: int = 1
    n_episodes: int = 4
    dz_m: tuple = (0.5, 0.4, 0.3, 0.2)

    def __post_init__(self) -> None:
        _count("table.quick", "n_seeds", self.n_seeds, 1)
        _count("table.quick", "n_episodes", self.n_episodes, 1)
        object.__setattr__(self, "dz_m", _dz_list("table.quick", self.dz_m))


@dataclasses.dataclass(frozen=True)
class SwarmQuickParams:
    """The ``--quick`` budget of a swarm table: seeds and columns (m)."""

    n_seeds: int = 1
    dz_m: tuple = (0.3,)

    def __post_init__(self) -> None:
        _count("table.swarm.quick", "n_seeds", self.n_seeds, 1)
        object.__setattr__(self, "dz_m", _dz_list("table.swarm.quick", self.dz_m))


@dataclasses.dataclass(frozen=True)
class SwarmTableParams:
    """``lingp table --scenario NAME`` settings (params/table.yaml ``swarm``)."""

    scenarios: tuple = ("swap_sss", "swap_sls")
    n_seeds: int = 3
    dz_m: tuple = (0.3,)
    quick: SwarmQuickParams = SwarmQuickParams()

    def __post_init__(self) -> None:
        from lingp_mpc_ros.planning.scenarios import SWARM_SCENARIOS

        names = (self.scenarios,) if isinstance(self.scenarios, str) else tuple(self.scenarios)
        if not names or any(n not in SWARM_SCENARIOS for n in names):
            raise ParameterError(f"table.swarm.scenarios = {self.scenarios!r}: expected a non-empty list of "
                                 f"{SWARM_SCENARIOS}")
        object.__setattr__(self, "scenarios", names)
        _count("table.swarm", "n_seeds", self.n_seeds, 1)
        object.__setattr__(self, "dz_m", _dz_list("table.swarm", self.dz_m))

    def for_quick(self) -> "SwarmTableParams":
        """These parameters with the ``quick`` budget."""
        return dataclasses.replace(self, n_seeds=self.quick.n_seeds, dz_m=self.quick.dz_m)


@dataclasses.dataclass(frozen=True)
class TableParams:
    """``lingp table`` settings; see params/table.yaml for each field's meaning."""

    preset: str = "realistic"
    n_seeds: int = 5
    dz_m: tuple = (0.5, 0.4, 0.3, 0.2)
    n_episodes: int = 12
    eval_dz_m: float = 0.3
    upper_controller: str = "linmpc"
    episode: EpisodeParams = EpisodeParams()
    quick: QuickParams = QuickParams()
    swarm: SwarmTableParams = SwarmTableParams()

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise ParameterError(f"table.preset = {self.preset!r}: expected one of {PRESETS}")
        _count("table", "n_seeds", self.n_seeds, 1)
        _count("table", "n_episodes", self.n_episodes, 1)
        object.__setattr__(self, "dz_m", _dz_list("table", self.dz_m))
        if not (isinstance(self.eval_dz_m, (int, float)) and math.isfinite(self.eval_dz_m) and self.eval_dz_m > 0):
            raise ParameterError(f"table.eval_dz_m = {self.eval_dz_m!r}: expected a number > 0 (m)")
        if self.upper_controller not in UPPER_CONTROLLERS:
            raise ParameterError(f"table.upper_controller = {self.upper_controller!r}: expected one of {UPPER_CONTROLLERS}")

    def for_quick(self) -> "TableParams":
        """These parameters with the ``quick`` budget."""
        q = self.quick
        return dataclasses.replace(self, n_seeds=q.n_seeds, n_episodes=q.n_episodes, dz_m=q.dz_m,
                                   swarm=self.swarm.for_quick())


_NESTED = {"episode": EpisodeParams, "quick": QuickParams, "swarm": SwarmTableParams}


def table_params_from_mapping(values: Mapping[str, Any], where: str) -> TableParams:
    """Build :class:`TableParams` from a nested ``ros__parameters`` mapping."""
    return build_nested_dataclass(TableParams, values, where, _NESTED)


def load_table_params(path: str | os.PathLike = "table.yaml", node_name: str = "table") -> TableParams:
    """Read :class:`TableParams` (default params/table.yaml, section /table)."""
    return table_params_from_mapping(node_params(path, node_name), f"{path}:/{node_name}")
