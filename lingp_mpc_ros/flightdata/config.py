"""Parameters of the flight-data pipeline (``params/gp.yaml``, section ``flight_data``)."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping, Optional

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.params import build_dataclass, node_params


@dataclasses.dataclass(frozen=True)
class FlightDataParams:
    """How logs become force samples. Defaults equal ``params/gp.yaml``.

    Attributes
    ----------
    max_gap_s
        A time step longer than this (s) splits a log into segments: no derivative and no
        neighbour interpolation across it.
    savgol_window_s, savgol_polyorder
        Savitzky-Golay derivative of the velocity (window length in s, polynomial order),
        used where a source has no trusted acceleration.
    acceleration_source
        ``"auto"`` (logged acceleration where the source has a trusted one, else
        Savitzky-Golay), ``"logged"`` (require it) or ``"savgol"`` (always differentiate).
    interaction_radius_m
        A neighbour farther than this (m, Euclidean ``|p_j - p_i|``) is left out of a sample row.
    neural_swarm_vbat_ref_v, neural_swarm_motor_lag_s
        The battery voltage (V) that normalises v in the PWM + battery polynomials, and the
        first-order motor lag time constant (0 = off; the authors' 0.84/0.16 at 100 Hz is
        0.0574 s). Mass and polynomial come from the drone's type in ``params/vehicles.yaml``.
    nanobench_hover_calibrate
        NanoBench logs PWM and battery but ships no thrust model. The stock CF2.1 polynomial
        of Neural-Swarm over-predicts its hover thrust by ~21 g (its ``motor_motor_m*`` are
        firmware-2025 motor ratios, hovering at ~56000 where the IMRCLab thrust stand needs
        ~42000 for 27 g), so with ``nanobench_hover_calibrate`` the polynomial is scaled per
        flight so that the median thrust above 0.2 m equals m g: only a constant gain is
        removed, the dynamics are kept.
    """

    max_gap_s: float = 0.05
    savgol_window_s: float = 0.09
    savgol_polyorder: int = 2
    acceleration_source: str = "auto"
    interaction_radius_m: float = 1.0
    neural_swarm_vbat_ref_v: float = 4.2
    neural_swarm_motor_lag_s: float = 0.0
    nanobench_hover_calibrate: bool = True

    def __post_init__(self) -> None:
        if self.acceleration_source not in ("auto", "logged", "savgol"):
            raise ParameterError(f"flight_data.acceleration_source: got {self.acceleration_source!r}, "
                                 "expected 'auto', 'logged' or 'savgol'")
        for name in ("max_gap_s", "savgol_window_s", "interaction_radius_m", "neural_swarm_vbat_ref_v"):
            if not float(getattr(self, name)) > 0:
                raise ParameterError(f"flight_data.{name}: got {getattr(self, name)}, expected > 0")
        if self.neural_swarm_motor_lag_s < 0:
            raise ParameterError(f"flight_data.neural_swarm_motor_lag_s: got {self.neural_swarm_motor_lag_s}, expected >= 0")
        if not (0 <= int(self.savgol_polyorder) <= 4):
            raise ParameterError(f"flight_data.savgol_polyorder: got {self.savgol_polyorder}, expected 0..4")


def load_flightdata_params(path: str = "gp.yaml", node_name: str = "gp_force_estimator",
                           overrides: Optional[Mapping[str, Any]] = None) -> FlightDataParams:
    """Read the ``flight_data`` block of a params file into :class:`FlightDataParams`."""
    block = dict(node_params(path, node_name).get("flight_data", {}) or {})
    block.update(overrides or {})
    return build_dataclass(FlightDataParams, block, f"{path}:/{node_name}/flight_data")
