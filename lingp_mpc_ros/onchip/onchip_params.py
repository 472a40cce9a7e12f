"""Parameters of the on-chip export (params/onchip.yaml, section /onchip_export)."""

from __future__ import annotations

import dataclasses
import os

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.params import build_dataclass, node_params


@dataclasses.dataclass(frozen=True)
class OnchipParams:
    """Budgets and options of ``lingp export c``.

    Attributes
    ----------
    max_neighbours
        K_MAX, the most neighbours (LinGP terms, collision half-spaces) the C step accepts.
    ram_budget_bytes
        Static data plus the reserved stack must fit in this (bytes).
    stack_bytes
        Stack the target build reserves (bytes).
    cpu_clock_hz
        Target core clock (Hz).
    step_rate_hz
        Step rate the instruction budget is computed for (Hz): budget = cpu_clock_hz / step_rate_hz.
    verify_steps
        Closed-loop steps recorded for ``--verify``.
    """

    max_neighbours: int = 4
    ram_budget_bytes: int = 65536
    stack_bytes: int = 4096
    cpu_clock_hz: int = 168000000
    step_rate_hz: float = 500.0
    verify_steps: int = 200

    def __post_init__(self) -> None:
        for name in ("max_neighbours", "ram_budget_bytes", "stack_bytes", "cpu_clock_hz", "verify_steps"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ParameterError(f"OnchipParams.{name} = {value!r}: expected an integer >= 1")
        if not (isinstance(self.step_rate_hz, (int, float)) and self.step_rate_hz > 0):
            raise ParameterError(f"OnchipParams.step_rate_hz = {self.step_rate_hz!r}: expected a number > 0")

    @property
    def instruction_budget(self) -> int:
        """Instructions per step at one instruction per cycle."""
        return int(self.cpu_clock_hz / self.step_rate_hz)


def load_onchip_params(path: str | os.PathLike = "onchip.yaml", node_name: str = "onchip_export") -> OnchipParams:
    """Read :class:`OnchipParams` from a params file (default params/onchip.yaml)."""
    return build_dataclass(OnchipParams, node_params(path, node_name), f"{path}:/{node_name}")
