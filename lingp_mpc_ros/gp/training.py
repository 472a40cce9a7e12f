"""Flight-log files -> interaction samples -> fitted force model (used by the CLI and the estimator).

A *flight* is the logs of the drones that flew together (CSV: one file per drone; an MCAP bag:
one flight). Times are aligned within a flight only, so two flights may start at any time and
reuse drone ids; every sample row carries its flight's label.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata import (
    FlightData,
    FlightDataParams,
    InteractionSamples,
    concatenate_samples,
    interaction_samples,
    load_flight,
)
from lingp_mpc_ros.flightdata.samples import time_spans
from lingp_mpc_ros.gp.config import GPConfig
from lingp_mpc_ros.gp.set_kernel import ANY_TYPE, set_data
from lingp_mpc_ros.gp.set_regression import SwarmFitResult, fit_set_gp
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel


def flight_label(paths: Sequence[str]) -> str:
    """A flight's name from its files: the stems without drone ids (``dc19_..._cf50_04.csv`` -> ``dc19_..._04``)."""
    # A drone id is "cf" and digits at the end of the stem or before "_<digits>" (Neural-Swarm's
    # names); a vehicle type such as cf21_parrot or cf2x in a file name stays.
    stems = sorted({re.sub(r"_?cf\d+(?=_\d|$)", "", Path(p).stem, flags=re.IGNORECASE) or Path(p).stem for p in paths})
    return "+".join(stems)


def load_one_flight(paths: Sequence[str], params: Optional[FlightDataParams] = None, registry=None,
                    option: str = "--flight") -> list[FlightData]:
    """Every drone of one flight, checked: at least two drones, and one time span they all share."""
    flights: list[FlightData] = []
    owner: list[str] = []
    for p in paths:
        loaded = load_flight(p, params, registry)
        flights.extend(loaded)
        owner.extend([str(p)] * len(loaded))
    if len(flights) < 2:
        raise DataError(f"{option} {' '.join(map(str, paths))}: need at least two drones of one flight to get "
                        f"interaction samples, got {len(flights)} (for a CSV flight pass one file per drone)")
    names = [f.name for f in flights]
    if len(set(names)) != len(names):
        raise DataError(f"{option} {' '.join(map(str, paths))}: drone ids must be unique within a flight, got "
                        f"{names} (two flights go in two {option} options)")
    if max(f.t_s[0] for f in flights) >= min(f.t_s[-1] for f in flights):
        raise DataError(f"{option}: the drones of this flight do not overlap in time: "
                        f"{time_spans(flights, owner)}; expected logs of drones that flew together")
    return flights


def samples_from_flights(flights: Sequence[Sequence[str]], params: Optional[FlightDataParams] = None,
                         registry=None, option: str = "--flight") -> InteractionSamples:
    """Interaction samples of several flights, each a list of files, stacked (K padded to the largest).

    Parameters
    ----------
    flights
        One list of files per flight (CSV: one per drone; an MCAP bag holds a whole flight).
    registry
        :class:`~lingp_mpc_ros.vehicles.VehicleRegistry` typing the drones (default params/vehicles.yaml).
    option
        The command-line option named in error messages.
    """
    if not flights:
        raise DataError(f"{option}: no flight given")
    seen: dict[str, int] = {}
    for i, paths in enumerate(flights):
        for p in paths:
            key = str(Path(p).resolve())
            if key in seen:
                where = f"in flight {i + 1}" if seen[key] == i else f"in flights {seen[key] + 1} and {i + 1}"
                raise DataError(f"{option}: file {p} is given twice ({where}); expected each log once")
            seen[key] = i
    labels = [flight_label(paths) for paths in flights]
    labels = [lab if labels.count(lab) == 1 else f"{lab}#{i + 1}" for i, lab in enumerate(labels)]
    parts = [interaction_samples(load_one_flight(paths, params, registry, option), params, registry,
                                 flight_label=label) for paths, label in zip(flights, labels)]
    return concatenate_samples(parts)


def samples_from_files(paths: Sequence[str], params: Optional[FlightDataParams] = None,
                       registry=None) -> InteractionSamples:
    """Load every drone from ``paths`` (CSV: one drone per file; MCAP: several) as one flight."""
    return samples_from_flights([list(paths)], params, registry, option="--data")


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
