"""Held-out time blocks of multi-drone flights: binned errors of the swarm force model's z prediction.

Bins (d = p_neighbour - p_self; "above" = 0 < d_z < 0.6 m, :mod:`lingp_mpc_ros.flightdata.residuals`):
the nearest neighbour above laterally within 5 cm / 5-10 cm / elsewhere, one vs two drones above,
and their crossings. Per bin: the median of the data and of the prediction, the error of the
median (prediction minus data: the binned-median criterion of the pair tests) and the median
absolute error of the rows (which the force-estimate noise bounds from below: about 0.67 of
its standard deviation).
"""

from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata import InteractionSamples
from lingp_mpc_ros.flightdata.residuals import region_masks
from lingp_mpc_ros.flightdata.thrust_models import STANDARD_GRAVITY_MPS2
from lingp_mpc_ros.gp.config import GPConfig
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel
from lingp_mpc_ros.gp.training import fit_force_model

GRAM_N = STANDARD_GRAVITY_MPS2 * 1e-3
MAX_ABOVE_M = 0.6


def time_block_test_mask(samples: InteractionSamples, block_s: float = 4.0, every: int = 5) -> np.ndarray:
    """(N,) bool: rows in every ``every``-th block of ``block_s`` s, counted per flight from its first row."""
    if not block_s > 0 or int(every) < 2:
        raise DataError(f"held-out blocks: block_s = {block_s} s and every = {every}: expected > 0 and >= 2")
    test = np.zeros(len(samples), dtype=bool)
    for label in np.unique(samples.flight):
        rows = samples.flight == label
        block = np.floor((samples.t_s[rows] - samples.t_s[rows].min()) / block_s).astype(int)
        test[rows] = block % int(every) == int(every) - 1
    return test


def holdout_bins(d_m: np.ndarray) -> dict[str, np.ndarray]:
    """Bin name -> (N,) mask for (N, K, 3) offsets (NaN = padding)."""
    d = np.asarray(d_m, dtype=float)
    above = ((d[..., 2] > 0) & (d[..., 2] < MAX_ABOVE_M)).sum(axis=1)  # NaN padding is never above
    regions = region_masks(d, MAX_ABOVE_M)
    bins = dict(regions)
    bins.update({"one_above": above == 1, "two_above": above == 2})
    for n_above, tag in ((1, "one_above"), (2, "two_above")):
        for name, m in regions.items():
            bins[f"{tag}/{name}"] = m & (above == n_above)
    return bins


@dataclasses.dataclass(frozen=True)
class BinError:
    """One bin: ``count`` rows; medians of data and prediction, error of the median, median |error|, in g."""

    count: int
    median_data_g: float
    median_pred_g: float
    median_error_g: float
    median_abs_error_g: float


def binned_errors(d_m: np.ndarray, f_z_n: np.ndarray, pred_z_n: np.ndarray) -> dict[str, BinError]:
    """Per-bin errors of a z-force prediction (bins with no rows are left out)."""
    out = {}
    for name, m in holdout_bins(d_m).items():
        if not m.any():
            continue
        med_d, med_p = float(np.median(f_z_n[m])) / GRAM_N, float(np.median(pred_z_n[m])) / GRAM_N
        out[name] = BinError(int(m.sum()), med_d, med_p, med_p - med_d,
                             float(np.median(np.abs(pred_z_n[m] - f_z_n[m]))) / GRAM_N)
    return out


def component_amplitudes_g(swarm: SwarmForceModel, dz_m: np.ndarray = np.linspace(0.05, MAX_ABOVE_M, 56)) -> dict:
    """Per component: the strongest mean f_z (g) straight below the source (d = (0, 0, dz)) and its dz (m)."""
    out = {}
    for key, model in swarm.components.items():
        mu, _ = model.predict(np.column_stack([np.zeros((dz_m.size, 2)), dz_m]))
        i = int(np.argmax(np.abs(mu)))
        out[f"{key[1]} on {key[0]}"] = {"peak_g": float(mu[i]) / GRAM_N, "at_dz_m": float(dz_m[i])}
    return out


@dataclasses.dataclass(frozen=True)
class HoldoutReport:
    """Fitted model, its fit report, and the held-out bins."""

    swarm: SwarmForceModel
    fit: dict
    bins: dict[str, BinError]
    n_train: int
    n_test: int

    def to_dict(self) -> dict:
        return {"n_train": self.n_train, "n_test": self.n_test, "fit": self.fit,
                "amplitudes": component_amplitudes_g(self.swarm),
                "bins": {k: dataclasses.asdict(v) for k, v in self.bins.items()}}


def holdout_check(samples: InteractionSamples, config: Optional[GPConfig] = None, block_s: float = 4.0,
                  every: int = 5, train_stride: int = 1) -> HoldoutReport:
    """Fit on all but every ``every``-th time block (of each flight), predict f_z on those blocks.

    ``train_stride`` > 1 keeps every so-many training row (for a quick check).
    """
    cfg = config or GPConfig()
    test = time_block_test_mask(samples, block_s, every)
    train_rows = np.flatnonzero(~test)[::max(1, int(train_stride))]
    res = fit_force_model(samples.select(train_rows), cfg)
    held = samples.select(test)
    pred, _ = res.swarm.predict_rows(held.self_type, held.neighbour_type, held.d_m, held.mask)
    bins = binned_errors(held.d_m, held.f_a_n[:, cfg.output_component], pred)
    return HoldoutReport(res.swarm, res.report(), bins, int(train_rows.size), int(test.sum()))
