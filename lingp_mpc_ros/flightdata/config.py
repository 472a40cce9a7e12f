"""Parameters of the flight-data pipeline (``params/gp.yaml``, section ``flight_data``)."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping, Optional

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.flightdata.thrust_models import PwmBatteryPolynomial
from lingp_mpc_ros.params import build_dataclass, node_params

_NS_POLY = (11.093358483549203, -39.08104165843915, -9.525647087583181, 20.573302305476638, 38.42885066644033)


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
    neural_swarm_mass_kg, neural_swarm_thrust_poly_g, neural_swarm_vbat_ref_v, neural_swarm_motor_lag_s
        Neural-Swarm drones: 32 g; per-motor polynomial (c00, c10, c01, c20, c11) in grams from
        ``defaultcf.txt``; the first-order motor lag time constant (0 = off; the authors'
        0.84/0.16 at 100 Hz is 0.0574 s).
    nanobench_mass_kg, nanobench_thrust_poly_g, nanobench_hover_calibrate
        NanoBench CF2.1: 27 g; it logs PWM and battery but ships no thrust model. The stock
        CF2.1 polynomial of Neural-Swarm over-predicts its hover thrust by ~21 g (its
        ``motor_motor_m*`` are firmware-2025 motor ratios, hovering at ~56000 where the
        IMRCLab thrust stand needs ~42000 for 27 g), so with ``nanobench_hover_calibrate``
        the polynomial is scaled per flight so that the median thrust above 0.2 m equals
        m g: only a constant gain is removed, the dynamics are kept.
    imrclab_mass_kg, imrclab_kf_n_per_rad2ps2
        IMRCLab CF2.1 with RPM deck: 34.7 g; per-rotor thrust kf * omega^2 from measured RPM.
    """

    max_gap_s: float = 0.05
    savgol_window_s: float = 0.09
    savgol_polyorder: int = 2
    acceleration_source: str = "auto"
    interaction_radius_m: float = 1.0
    neural_swarm_mass_kg: float = 0.032
    neural_swarm_thrust_poly_g: tuple = _NS_POLY
    neural_swarm_vbat_ref_v: float = 4.2
    neural_swarm_motor_lag_s: float = 0.0
    nanobench_mass_kg: float = 0.027
    nanobench_thrust_poly_g: tuple = _NS_POLY
    nanobench_hover_calibrate: bool = True
    imrclab_mass_kg: float = 0.0347
    imrclab_kf_n_per_rad2ps2: float = 2.0e-8

    def __post_init__(self) -> None:
        if self.acceleration_source not in ("auto", "logged", "savgol"):
            raise ParameterError(f"flight_data.acceleration_source: got {self.acceleration_source!r}, "
                                 "expected 'auto', 'logged' or 'savgol'")
        for name in ("max_gap_s", "savgol_window_s", "interaction_radius_m", "neural_swarm_mass_kg", "nanobench_mass_kg",
                     "imrclab_mass_kg", "imrclab_kf_n_per_rad2ps2", "neural_swarm_vbat_ref_v"):
            if not float(getattr(self, name)) > 0:
                raise ParameterError(f"flight_data.{name}: got {getattr(self, name)}, expected > 0")
        if self.neural_swarm_motor_lag_s < 0:
            raise ParameterError(f"flight_data.neural_swarm_motor_lag_s: got {self.neural_swarm_motor_lag_s}, expected >= 0")
        if not (0 <= int(self.savgol_polyorder) <= 4):
            raise ParameterError(f"flight_data.savgol_polyorder: got {self.savgol_polyorder}, expected 0..4")
        for name in ("neural_swarm_thrust_poly_g", "nanobench_thrust_poly_g"):
            if len(getattr(self, name)) != 5:
                raise ParameterError(f"flight_data.{name}: got {getattr(self, name)}, expected 5 coefficients "
                                     "(c00, c10, c01, c20, c11)")

    def polynomial(self, dataset: str) -> PwmBatteryPolynomial:
        """The PWM + battery polynomial of ``dataset`` (``"neural_swarm"`` or ``"nanobench"``)."""
        polynomials = {"neural_swarm": self.neural_swarm_thrust_poly_g, "nanobench": self.nanobench_thrust_poly_g}
        if dataset not in polynomials:
            raise ParameterError(f"flight_data: no thrust polynomial for dataset {dataset!r}; expected one of {sorted(polynomials)}")
        coeffs = polynomials[dataset]
        return PwmBatteryPolynomial(*map(float, coeffs), vbat_ref_v=self.neural_swarm_vbat_ref_v)


def load_flightdata_params(path: str = "gp.yaml", node_name: str = "gp_force_estimator",
                           overrides: Optional[Mapping[str, Any]] = None) -> FlightDataParams:
    """Read the ``flight_data`` block of a params file into :class:`FlightDataParams`."""
    block = dict(node_params(path, node_name).get("flight_data", {}) or {})
    block.update(overrides or {})
    return build_dataclass(FlightDataParams, block, f"{path}:/{node_name}/flight_data")
