"""Flight-log files -> interaction samples -> fitted force model (used by the CLI and the estimator)."""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata import FlightData, FlightDataParams, InteractionSamples, interaction_samples, load_flight
from lingp_mpc_ros.gp.config import GPConfig
from lingp_mpc_ros.gp.regression import FitResult, fit_gp


def samples_from_files(paths: Sequence[str], params: Optional[FlightDataParams] = None) -> InteractionSamples:
    """Load every drone from ``paths`` (CSV: one drone per file; MCAP: several) as one flight."""
    flights: list[FlightData] = []
    for p in paths:
        flights.extend(load_flight(p, params))
    if len(flights) < 2:
        raise DataError(f"--data: need at least two drones of one flight to get interaction samples, got "
                        f"{len(flights)} from {list(paths)} (for a CSV flight of two drones pass both files)")
    return interaction_samples(flights, params)


def fit_force_model(samples: InteractionSamples, config: Optional[GPConfig] = None) -> FitResult:
    """Fit the pairwise force model phi(d) on the learned component (K = 1 neighbour per row).

    Rows with several neighbours need a sum-of-pairs likelihood, which is not implemented:
    such samples are rejected rather than fitted wrongly.
    """
    cfg = config or GPConfig()
    if samples.d_m.shape[1] != 1:
        raise DataError(f"fit_force_model: samples have K={samples.d_m.shape[1]} neighbours per row; "
                        "fitting is implemented for two-drone flights (K=1)")
    # Rows whose neighbour is outside the interaction radius have no input for phi(d).
    paired = samples.select(samples.mask[:, 0])
    return fit_gp(paired.pair_d_m, paired.f_a_n[:, cfg.output_component], cfg)


def grid_prediction(model, lateral_m: np.ndarray, vertical_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std of the learned force on a (vertical x lateral) grid at d_y = 0, N."""
    gx, gz = np.meshgrid(lateral_m, vertical_m)
    d = np.column_stack([gx.ravel(), np.zeros(gx.size), gz.ravel()])
    mu, var = model.predict(d)
    return mu.reshape(gx.shape), np.sqrt(var).reshape(gx.shape)
