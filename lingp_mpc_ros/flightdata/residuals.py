"""Binned medians of the z residual force, in grams, by proximity region.

Regions (d = p_neighbour - p_self, m; "above" means 0 < d_z < 0.6 m):

- ``below_5cm``: self directly below, lateral distance < 0.05 m;
- ``lateral_5_10cm``: self below, lateral distance in [0.05, 0.10) m;
- ``elsewhere``: every other row.

With several neighbours a row belongs to the closest-laterally neighbour that is above.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata.thrust_models import STANDARD_GRAVITY_MPS2

REGIONS = ("below_5cm", "lateral_5_10cm", "elsewhere")


@dataclasses.dataclass(frozen=True)
class RegionMedian:
    """Median z residual of one region: ``count`` rows, ``median_g`` in gram-force (NaN if empty)."""

    region: str
    count: int
    median_g: float


def region_masks(d_m: np.ndarray, max_above_m: float = 0.6) -> dict[str, np.ndarray]:
    """Boolean masks of the three regions for (N, 3) or (N, K, 3) relative positions."""
    d = np.asarray(d_m, dtype=float)
    if d.ndim == 2:
        d = d[:, None, :]
    if d.ndim != 3 or d.shape[2] != 3:
        raise DataError(f"region_masks: d_m expected (N, 3) or (N, K, 3), got {np.shape(d_m)}")
    lateral = np.hypot(d[..., 0], d[..., 1])
    above = (d[..., 2] > 0) & (d[..., 2] < max_above_m)
    lateral = np.where(above, lateral, np.inf).min(axis=1, initial=np.inf)  # K = 0: no slot is above
    below = lateral < 0.05
    ring = (lateral >= 0.05) & (lateral < 0.10)
    return {"below_5cm": below, "lateral_5_10cm": ring, "elsewhere": ~(below | ring)}


def binned_residual_medians(d_m: np.ndarray, f_z_n: np.ndarray, max_above_m: float = 0.6) -> dict[str, RegionMedian]:
    """Median of ``f_z_n`` (N) per region, converted to grams (divided by 9.80665e-3)."""
    f = np.asarray(f_z_n, dtype=float)
    masks = region_masks(d_m, max_above_m)
    if f.shape != masks["elsewhere"].shape:
        raise DataError(f"binned_residual_medians: f_z_n expected shape {masks['elsewhere'].shape}, got {f.shape}")
    out = {}
    for name in REGIONS:
        m = masks[name]
        med = float(np.median(f[m])) / (STANDARD_GRAVITY_MPS2 * 1e-3) if m.any() else float("nan")
        out[name] = RegionMedian(name, int(m.sum()), med)
    return out
