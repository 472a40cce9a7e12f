"""Where the residual concentrates: regions of a conditioning feature with magnitude and support.

For each force channel and each feature, rows are binned (fixed physical edges for height and
the neighbour geometry, quantiles otherwise); a bin is a region when its median differs from
the median of all other rows by at least ``region_min_magnitude_g`` and by ``region_min_z``
robust standard errors (``1.253 sigma / sqrt(n_eff)``, n_eff the support divided by the
residual's autocorrelation inflation).

The search runs on the residual averaged over ``where_lowpass_s`` (centred, per segment): fast,
zero-mean residuals (a motor lag's, or the thrust noise) then no longer hide a short, strong region
such as a brief pass under another drone. Neighbour cells are per pair of vehicle types (the row's
drone, the neighbour): a row is in the cell when any neighbour of that type is at that relative position.

Features are correlated (a drone in a neighbour's wake also flies at high thrust), so regions
are taken one at a time, strongest shift first, and each taken region's shift is removed from
its rows before the others are tested again: a region that only echoes another one vanishes.
"""

from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np

from lingp_mpc_ros.gap.config import GapParams
from lingp_mpc_ros.gap.dataset import GRAM_N, GapData
from lingp_mpc_ros.gap.effects.base import autocorrelation_inflation
from lingp_mpc_ros.gap.effects.signals import moving_average
from lingp_mpc_ros.gap.features import feature_table

CHANNELS = ("force_x", "force_y", "force_z")
_HEIGHT_EDGES_M = (0.0, 0.03, 0.06, 0.1, 0.15, 0.25, 0.5, 1.0, np.inf)
_LATERAL_EDGES_M = (0.0, 0.05, 0.1, 0.2)
_QUANTILE_FEATURES = ("speed_mps", "vx_mps", "vy_mps", "vz_mps", "thrust_g", "vbat_v", "time_s")


@dataclasses.dataclass(frozen=True)
class Region:
    """One region where a residual channel differs from the rest.

    Attributes
    ----------
    channel
        ``force_x``, ``force_y`` or ``force_z`` (world frame).
    feature
        The conditioning feature (``height_m``, ``neighbour``, ``speed_mps``, ...).
    label
        Human-readable condition, e.g. ``"below the other drone (cf21_stock under cf21_parrot): neighbour
        0-0.6 m above within 5 cm"``.
    low, high
        Feature range (for ``neighbour``: the lateral range, with ``dz_low/high`` in ``extra``).
    median_g, elsewhere_g
        Median residual (gram-force) inside and outside the region.
    support
        Rows in the region.
    z
        Difference in robust standard errors.
    """

    channel: str
    feature: str
    label: str
    low: float
    high: float
    median_g: float
    elsewhere_g: float
    support: int
    z: float

    @property
    def magnitude_g(self) -> float:
        return self.median_g - self.elsewhere_g

    def sentence(self) -> str:
        axis = self.channel.split("_")[1]
        return (f"{axis}-force residual {self.median_g:+.1f} g (n = {self.support}) {self.label}, "
                f"{self.elsewhere_g:+.1f} g elsewhere")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["magnitude_g"] = self.magnitude_g
        d["sentence"] = self.sentence()
        return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in d.items()}


def _fmt(v: float) -> str:
    return "inf" if not np.isfinite(v) else f"{v:.3g}"


def _bins(name: str, values: np.ndarray) -> list[tuple[float, float, str]]:
    ok = values[np.isfinite(values)]
    if ok.size == 0:
        return []
    if name == "height_m":
        return [(a, b, f"at height {_fmt(a)}-{_fmt(b)} m above the ground" if a > 0 else
                 f"near the ground (height < {_fmt(b)} m)") for a, b in zip(_HEIGHT_EDGES_M[:-1], _HEIGHT_EDGES_M[1:])]
    edges = np.unique(np.quantile(ok, np.linspace(0, 1, 7)))
    unit = name.rsplit("_", 1)[-1]
    label = {"speed_mps": "at speed", "thrust_g": "at thrust", "vbat_v": "at battery voltage",
             "time_s": "at flight time", "vx_mps": "at x velocity", "vy_mps": "at y velocity",
             "vz_mps": "at z velocity"}[name]
    out = []
    for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        hi = b if i < len(edges) - 2 else np.nextafter(b, np.inf)
        out.append((a, hi, f"{label} {a:.3g}-{b:.3g} {unit}"))
    return out


def _neighbour_masks(data: GapData) -> list[tuple[str, str, float, float, np.ndarray]]:
    """Cells of lateral offset x above/below, one set per (own type, neighbour type) pair."""
    d = data.neighbour_d_m
    if d.shape[1] == 0:
        return []
    dxy, dz = np.hypot(d[..., 0], d[..., 1]), d[..., 2]
    own = data.row_type
    kinds = data.neighbour_type
    out = []
    for me, kind in sorted({(str(a), str(b)) for a, row in zip(own, kinds) for b in row}):
        of_pair = (own == me)[:, None] & (kinds == kind)
        for a, b in zip(_LATERAL_EDGES_M[:-1], _LATERAL_EDGES_M[1:]):
            lat = f"within {b * 100:.0f} cm" if a == 0 else f"{a * 100:.0f}-{b * 100:.0f} cm aside"
            near = of_pair & (dxy >= a) & (dxy < b)
            out.append(("neighbour", f"below the other drone ({me} under {kind}): neighbour 0-0.6 m above {lat}",
                        a, b, np.any(near & (dz > 0.0) & (dz < 0.6), axis=1)))
            out.append(("neighbour", f"above the other drone ({me} over {kind}): neighbour 0-0.6 m below {lat}",
                        a, b, np.any(near & (dz > -0.6) & (dz < 0.0), axis=1)))
    return out


def locate_regions(data: GapData, params: Optional[GapParams] = None,
                   residual_n: Optional[np.ndarray] = None) -> list[Region]:
    """Regions where the (low-passed) residual concentrates, largest shift first."""
    params = params or GapParams()
    resid = data.residual_n if residual_n is None else residual_n
    resid = moving_average(data, resid, params.where_lowpass_s) if params.where_lowpass_s > 0 else resid
    feats = feature_table(data)
    inflation = autocorrelation_inflation(resid, data.segment)
    masks: list[tuple[str, str, float, float, np.ndarray]] = []
    for name in ("height_m",) + _QUANTILE_FEATURES:
        v = feats[name]
        for a, b, label in _bins(name, v):
            masks.append((name, label, a, b, np.isfinite(v) & (v >= a) & (v < b)))
    masks += _neighbour_masks(data)
    r_all = resid / GRAM_N
    regions: list[Region] = []
    for _ in range(params.max_regions):
        best = None
        for c, channel in enumerate(CHANNELS):
            r = r_all[:, c]
            for name, label, a, b, m in masks:
                n = int(m.sum())
                if n < params.region_min_support or n > params.region_max_share * m.size:
                    continue
                inside, outside = r[m], r[~m]
                med, rest = float(np.median(inside)), float(np.median(outside))
                se = 1.253 * np.hypot(inside.std() / np.sqrt(n / inflation),
                                      outside.std() / np.sqrt(outside.size / inflation))
                z = abs(med - rest) / max(se, 1e-12)
                if abs(med - rest) >= params.region_min_magnitude_g and z >= params.region_min_z:
                    if best is None or abs(med - rest) > abs(best[0].magnitude_g):
                        best = (Region(channel, name, label, float(a), float(b), med, rest, n, float(z)), c, m)
        if best is None:
            break
        region, c, m = best
        regions.append(region)
        r_all = r_all.copy()
        r_all[m, c] -= region.magnitude_g
    return regions
