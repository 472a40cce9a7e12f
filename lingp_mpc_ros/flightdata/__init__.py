"""Flight logs -> one per-drone structure -> interaction-force samples.

Pure numpy/scipy (no rclpy). Modules:

- :mod:`.structure`: :class:`FlightData`, the one per-drone time-series structure.
- :mod:`.thrust_models`: each dataset's thrust model (PWM + battery polynomial, kf * omega^2).
- :mod:`.importers`: readers for the real CSV schemas and the file-type dispatch :func:`load_flight`.
- :mod:`.samples`: force samples ``f_a = m dv/dt - m g - R f_u`` and interaction samples.
- :mod:`.residuals`: binned medians of the z residual in grams, per proximity region.
"""

from lingp_mpc_ros.flightdata.config import FlightDataParams, load_flightdata_params
from lingp_mpc_ros.flightdata.importers import (
    detect_csv_schema,
    load_flight,
    load_imrclab,
    load_nanobench,
    load_neural_swarm,
    register_loader,
)
from lingp_mpc_ros.flightdata import mcap_loader as _mcap_loader  # noqa: F401  (importing it registers the .mcap reader)
from lingp_mpc_ros.flightdata.residuals import RegionMedian, binned_residual_medians, region_masks
from lingp_mpc_ros.flightdata.samples import (
    ForceSamples,
    InteractionSamples,
    concatenate_samples,
    force_samples,
    interaction_samples,
)
from lingp_mpc_ros.flightdata.structure import FlightData
from lingp_mpc_ros.flightdata.thrust_models import PwmBatteryPolynomial, first_order_lag, rpm_to_rad_s

__all__ = [
    "FlightData",
    "FlightDataParams",
    "ForceSamples",
    "InteractionSamples",
    "PwmBatteryPolynomial",
    "RegionMedian",
    "binned_residual_medians",
    "concatenate_samples",
    "detect_csv_schema",
    "first_order_lag",
    "force_samples",
    "interaction_samples",
    "load_flight",
    "load_flightdata_params",
    "load_imrclab",
    "load_nanobench",
    "load_neural_swarm",
    "region_masks",
    "register_loader",
    "rpm_to_rad_s",
]
