"""Downwash of drones above: a downward jet, Gaussian across, decaying along the vertical.

Form (our own, not the simulator's): for each neighbour with ``d_z > 0`` (neighbour above),
``f_z = -A_pair tanh(d_z / 0.05 m) exp(-d_z / L) exp(-0.5 (d_xy / w)^2)``, ``w = w0 + s d_z``,
summed over neighbours. A > 0 pushes the lower drone down. The jet's shape is shared; its
amplitude ``A_pair`` is one gain per ordered vehicle-type pair (type above, type below) seen in
the fitted flight, since a heavier drone above blows harder and a heavier drone below is pushed less.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from lingp_mpc_ros.gap.effects.base import CandidateEffect


def type_pairs(data) -> tuple:
    """Ordered (type above, type below) pairs of every neighbour slot in ``data``, sorted."""
    if data.neighbour_d_m.shape[1] == 0:
        return ()
    below = np.broadcast_to(data.row_type[:, None], data.neighbour_drone.shape)
    return tuple(sorted({(str(a), str(b)) for a, b in zip(data.neighbour_type.ravel(), below.ravel())}))


class Downwash(CandidateEffect):
    name = "downwash"
    summary = "jet of a drone above: f_z = -A_pair tanh(dz/5cm) exp(-dz/L) exp(-dxy^2/(2 (w0 + s dz)^2))"
    shape_names = ("width_0_m", "width_slope", "decay_m")
    gain_names = ("amplitude_n",)
    shape_grid = ((0.02, 0.04, 0.07), (0.0, 0.1), (0.3, 0.7, 1.5))
    shape_bounds = ((0.005, 0.3), (0.0, 0.5), (0.05, 5.0))

    def __init__(self, pairs: Optional[Sequence[tuple]] = None) -> None:
        self.pairs = tuple(pairs) if pairs is not None else None
        if self.pairs and len(self.pairs) > 1:
            self.gain_names = tuple(f"amplitude_{a}_over_{b}_n" for a, b in self.pairs)

    channels = (2,)  # the jet pushes along the vertical only

    def applicable(self, data) -> bool:
        return data.neighbour_d_m.shape[1] > 0

    def active(self, data) -> np.ndarray:
        """Rows with a neighbour above (tanh(0) = 0: nobody above, no jet)."""
        return np.any(data.neighbour_d_m[..., 2] > 0.0, axis=1)

    def fit(self, data, target_n, rows):
        if self.pairs is None:
            # one amplitude per type pair the flight holds (the pairs of the training rows' neighbours)
            return Downwash(type_pairs(data)).fit(data, target_n, rows)
        return super().fit(data, target_n, rows)

    def basis(self, data, shape, constants) -> np.ndarray:
        w0, slope, decay = shape
        d = data.neighbour_d_m
        dz = np.maximum(d[..., 2], 0.0)
        width = w0 + slope * dz
        dxy_sq = d[..., 0] ** 2 + d[..., 1] ** 2
        jet = np.tanh(dz / 0.05) * np.exp(-dz / decay - 0.5 * dxy_sq / (width * width))
        pairs = self.pairs or ()
        out = np.zeros((len(data), 3, max(len(pairs), 1)))
        if len(pairs) <= 1:  # one amplitude for every neighbour
            out[:, 2, 0] = -jet.sum(axis=1)
            return out
        above = data.neighbour_type
        below = data.row_type[:, None]
        for g, (a, b) in enumerate(pairs):
            # a pair the predicted flight does not hold contributes nothing
            out[:, 2, g] = -np.sum(jet * ((above == a) & (below == b)), axis=1)
        return out
