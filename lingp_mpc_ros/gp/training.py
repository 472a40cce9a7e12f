"""Flight-log files -> interaction samples -> fitted force model (used by the CLI and the estimator)."""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata import FlightData, FlightDataParams, InteractionSamples, interaction_samples, load_flight
from lingp_mpc_ros.gp.config import GPConfig
from lingp_mpc_ros.gp.set_kernel import ANY_TYPE, set_data
from lingp_mpc_ros.gp.set_regression import SwarmFitResult, fit_set_gp
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel


def samples_from_files(paths: Sequence[str], params: Optional[FlightDataParams] = None) -> InteractionSamples:
    """Load every drone from ``paths`` (CSV: one drone per file; MCAP: several) as one flight."""
    flights: list[FlightData] = []
    for p in paths:
        flights.extend(load_flight(p, params))
    if len(flights) < 2:
        raise DataError(f"--data: need at least two drones of one flight to get interaction samples, got "
                        f"{len(flights)} from {list(paths)} (for a CSV flight of two drones pass both files)")
    return interaction_samples(flights, params)


def fit_force_model(samples: InteractionSamples, config: Optional[GPConfig] = None,
                    typed: bool = True) -> SwarmFitResult:
    """Fit the force model f = sum over neighbours of g_(self type, neighbour type)(d) for any K.

    Parameters
    ----------
    samples
        Interaction samples; rows may have 0..K neighbours (padding slots: NaN offsets, or
        ``mask`` false where the samples carry one). Samples with ``self_type`` /
        ``neighbour_type`` get one component per type pair that occurs, others one ``("*", "*")``.
    typed
        False pools every pair into the ``("*", "*")`` component (one shared GP).

    Returns
    -------
    SwarmFitResult
        ``.swarm`` the model, ``.model`` its component when there is only one (a pair flight).
    """
    cfg = config or GPConfig()
    d_m, mask, receiver, source = _slots(samples, typed)
    return fit_set_gp(d_m, mask, samples.f_a_n[:, cfg.output_component], receiver, source, cfg)


def _slots(samples: InteractionSamples, typed: bool = True):
    """(d_m, mask, receiver types, neighbour types) of samples with or without type columns ("*")."""
    d_m = np.asarray(samples.d_m, dtype=float)
    mask = getattr(samples, "mask", None)
    mask = np.all(np.isfinite(d_m), axis=2) if mask is None else np.asarray(mask, dtype=bool)
    receiver = getattr(samples, "self_type", None) if typed else None
    source = getattr(samples, "neighbour_type", None) if typed else None
    receiver = np.full(d_m.shape[0], ANY_TYPE, dtype=object) if receiver is None else np.asarray(receiver, dtype=object)
    source = np.full(mask.shape, ANY_TYPE, dtype=object) if source is None else np.asarray(source, dtype=object)
    return d_m, mask, receiver, source


def component_slots(swarm: SwarmForceModel, samples: InteractionSamples) -> dict:
    """Component key -> (P, 3) neighbour offsets (m) of ``samples`` that this component of ``swarm`` models."""
    d_m, mask, receiver, source = _slots(samples)
    data = set_data(d_m, mask, *swarm.resolve_slots(receiver, source, mask), keys=swarm.keys)
    return dict(zip(data.keys, data.x_m))


def grid_prediction(model, lateral_m: np.ndarray, vertical_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std of the learned force on a (vertical x lateral) grid at d_y = 0, N."""
    gx, gz = np.meshgrid(lateral_m, vertical_m)
    d = np.column_stack([gx.ravel(), np.zeros(gx.size), gz.ravel()])
    mu, var = model.predict(d)
    return mu.reshape(gx.shape), np.sqrt(var).reshape(gx.shape)
