"""The graph's timing: physics, control, mocap and linearizer rates, one block (``params/timing.yaml``).

Every other rate or period of the package derives from this block at load: the simulator's
physics, control and mocap rates (``sim_bridge.config``), the MPC's and the planner's
``control_period_s`` and the linearizer's ``rate_hz`` (``params/fly.yaml``). Those files do
not hold the values; one that sets a value anyway (a copied or an old file) must agree with
the block, else :meth:`Timing.fill` raises a :class:`~lingp_mpc_ros.errors.ParameterError`
naming both files and both values. Programmatic overrides (``load_sim_config(overrides=...)``,
``dataclasses.replace``) may still differ: they are explicit.

:class:`Timing` has no defaults: it is only built from the file.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
from pathlib import Path
from typing import Any, Mapping

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.params import build_dataclass, node_params, params_dir

TIMING_FILE = "timing.yaml"
SECTION = "timing"


def _whole_ratio(high: float, low: float) -> bool:
    ratio = high / low
    return round(ratio) >= 1 and abs(ratio - round(ratio)) < 1e-9


@dataclasses.dataclass(frozen=True)
class Timing:
    """Rates of the graph and of the in-process loop (Hz; physics and control on sim time).

    Attributes
    ----------
    physics_rate_hz
        Simulator steps per second; a multiple of ``control_rate_hz`` and ``mocap_rate_hz``
        (commands are held over whole physics steps, mocap samples are taken at physics steps).
    control_rate_hz
        Controller rate: the bridge's tick, ``/clock``, ``/cfN/odom``, the MPC's discretization
        and the planner's reference sampling; a multiple of ``linearizer_rate_hz``.
    mocap_rate_hz
        ``/cfN/pose`` rate of the simulated motion capture.
    linearizer_rate_hz
        LinGP re-linearization rate (its ticks are control ticks).
    """

    physics_rate_hz: float
    control_rate_hz: float
    mocap_rate_hz: float
    linearizer_rate_hz: float

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
                raise ParameterError(f"timing.{f.name} = {value!r}: expected a finite rate > 0 Hz")
        for name, high in (("control_rate_hz", "physics_rate_hz"), ("mocap_rate_hz", "physics_rate_hz"),
                           ("linearizer_rate_hz", "control_rate_hz")):
            if not _whole_ratio(getattr(self, high), getattr(self, name)):
                raise ParameterError(f"timing.{name} = {getattr(self, name)!r}: expected a divisor of "
                                     f"{high} = {getattr(self, high)!r} (a whole number of steps per period)")

    @property
    def control_period_s(self) -> float:
        """1 / ``control_rate_hz`` (s)."""
        return 1.0 / self.control_rate_hz

    def fill(self, values: Mapping[str, Any], keys: Mapping[str, str], where: str) -> dict[str, Any]:
        """``values`` (a ``ros__parameters`` mapping) with the timing-derived entries set.

        Parameters
        ----------
        values
            The mapping read from another file.
        keys
            Dotted key in ``values`` (``"mocap.rate_hz"``) -> attribute of this block
            (``"mocap_rate_hz"``, ``"control_period_s"``).
        where
            The file and section of ``values``, for the error message.

        Raises
        ------
        ParameterError
            If ``values`` already holds one of the keys with another value.
        """
        filled = copy.deepcopy(dict(values))
        for dotted, attribute in keys.items():
            *parents, leaf = dotted.split(".")
            block = filled
            for part in parents:
                block = block.setdefault(part, {})
                if not isinstance(block, dict):
                    raise ParameterError(f"{where}: '{part}' = {block!r}: expected a mapping")
            value = getattr(self, attribute)
            if leaf in block and not (isinstance(block[leaf], (int, float))
                                      and math.isclose(block[leaf], value, rel_tol=1e-9, abs_tol=0.0)):
                raise ParameterError(
                    f"{where}: {dotted} = {block[leaf]!r} disagrees with {timing_path()}: {attribute} = {value!r}; "
                    f"the rates live in {TIMING_FILE} only: delete {dotted} from the first file or make them equal")
            block[leaf] = value
        return filled


def timing_path() -> Path:
    """The timing block's file: ``params/timing.yaml`` (``LINGP_PARAMS_DIR`` moves it)."""
    return params_dir() / TIMING_FILE


def load_timing(path: str | os.PathLike | None = None) -> Timing:
    """Read :class:`Timing` (default ``params/timing.yaml``, section ``/timing``); every field is required."""
    path = timing_path() if path is None else path
    values = node_params(path, SECTION)
    where = f"{path}:/{SECTION}"
    missing = sorted({f.name for f in dataclasses.fields(Timing)} - set(values))
    if missing:
        raise ParameterError(f"{where}: missing parameter(s) {missing}; the timing block has no defaults")
    return build_dataclass(Timing, values, where)
