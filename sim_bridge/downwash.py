"""Downwash: the vertical force an upper drone's wake exerts on a lower one.

For every ordered pair (self i, neighbour j) with d = p_j - p_i (world, m), the force on i
is phi(d) = (0, 0, f_z(d_z, |d_xy|)) for d_z > 0 (j above i) and 0 otherwise; the force on
drone i is the sum over all j (permutation invariant, docs/CONVENTIONS.md).

Two presets (``effects.downwash.preset``):

``paper``
    The model of gym-pybullet-drones, the simulator of the source paper::

        f_z = -alpha exp(-0.5 (d_xy / beta)^2)
        alpha = c1 (r_prop / (4 d_z))^2,   beta = c2 d_z + c3,   c1 = 2267.18, c2 = 0.16, c3 = -0.11

    r_prop is the upper drone's propeller radius. Explicit choices where the formula breaks:

    * beta <= 0 for d_z <= 0.6875 m. The formula only uses beta^2, so the sign is
      irrelevant and we use |beta| (the literal formula's value). At d_z = 0.6875 m
      beta = 0 is a singularity (0/0 directly below, a zero-width jet elsewhere): |beta| is
      floored at ``beta_min_m`` (default 1 cm), so the force stays finite and continuous
      in d_z. Where |beta| >= beta_min_m the preset equals the literal formula.
    * alpha ~ 1/d_z^2 diverges as d_z -> 0: d_z in alpha is floored at ``dz_min_m``.
    * pairs with d_xy >= ``max_lateral_m`` (10 m, as in gym-pybullet-drones) are skipped.

``realistic``
    A Gaussian jet fitted to the real neural-swarm two-drone flight
    (``tools/calibrate_downwash.py``)::

        f_z = -A s_ij (1 - exp(-d_z / rise)) exp(-d_z / decay) exp(-0.5 (d_xy / w)^2),
        w = width_0 + width_slope d_z

    The rise term makes the force vanish smoothly for drones side by side (no singularity).
    s_ij is the gain of the pair's vehicle types where real flights calibrate it
    (``pair_gains`` in params/sim.yaml, ``tools/calibrate_downwash.py --pairs``): a 67 g
    Parrot-frame drone pushes a 32 g one 1.4x as hard as another 32 g one does, and is pushed
    1.6x as hard by it (its bigger rotors catch more of the jet). Other pairs assume
    s_ij = m_j / reference_mass (the wake's momentum flux is the upper drone's thrust).
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Sequence

import numpy as np

from sim_bridge.config import DownwashParams, PaperDownwashParams, RealisticDownwashParams


def paper_force_z_n(dz_m: np.ndarray, dxy_m: np.ndarray, prop_radius_m: np.ndarray | float,
                    params: PaperDownwashParams) -> np.ndarray:
    """``paper`` preset f_z (N) for vertical offsets ``dz_m`` > 0 and lateral distances ``dxy_m`` (m).

    Entries with dz <= 0 or dxy >= max_lateral_m give 0. Broadcasts over its arguments.
    """
    dz = np.asarray(dz_m, dtype=float)
    dxy = np.asarray(dxy_m, dtype=float)
    dz_alpha = np.maximum(dz, params.dz_min_m)
    alpha = params.coeff_1 * (np.asarray(prop_radius_m) / (4.0 * dz_alpha)) ** 2
    beta = np.maximum(np.abs(params.coeff_2_per_m * dz + params.coeff_3_m), params.beta_min_m)
    force = -alpha * np.exp(-0.5 * (dxy / beta) ** 2)
    return np.where((dz > 0.0) & (dxy < params.max_lateral_m), force, 0.0)


def realistic_force_z_n(dz_m: np.ndarray, dxy_m: np.ndarray, gain: np.ndarray | float,
                        params: RealisticDownwashParams) -> np.ndarray:
    """``realistic`` preset f_z (N); ``gain`` = the pair's s_ij. Zero for dz <= 0."""
    dxy = np.asarray(dxy_m, dtype=float)
    return realistic_force_from_sq(np.asarray(dz_m, dtype=float), dxy * dxy, gain, params)


#: Up to this many drones :class:`DownwashModel` sums the realistic preset pair by pair in floats.
SCALAR_PAIRS_MAX_DRONES = 5

#: The three functions :func:`realistic_force_from_sq` needs, for Python floats (``xp=SCALAR_MATH``).
SCALAR_MATH = SimpleNamespace(maximum=max, exp=math.exp, expm1=math.expm1)


def realistic_force_from_sq(dz_m, dxy_sq_m2, gain, params: RealisticDownwashParams, xp=np):
    """The ``realistic`` preset's formula, the only place it is written (the simulator, the
    calibration tool and :func:`realistic_force_z_n` all call it): f_z (N) from the vertical
    offsets ``dz_m`` (m) and the squared lateral distances ``dxy_sq_m2`` (m^2). Broadcasts.

    ``xp`` supplies ``maximum``, ``exp`` and ``expm1``: numpy for arrays, :data:`SCALAR_MATH`
    for one pair in Python floats (a numpy call costs more than the whole formula in floats).
    """
    # Written for few numpy calls: it runs every physics step. The rise factor
    # 1 - exp(-dz/rise) is exactly 0 at dz = 0, so clipping dz at 0 zeroes every
    # pair whose neighbour is not above, without a separate mask.
    dzp = xp.maximum(dz_m, 0.0)
    width = params.width_0_m + params.width_slope * dzp
    envelope = xp.exp(-dzp / params.decay_m - 0.5 * dxy_sq_m2 / (width * width))
    return (params.amplitude_n * gain) * xp.expm1(-dzp / params.rise_m) * envelope


class DownwashModel:
    """Swarm downwash for fixed drone properties; :meth:`forces_z_n` is called every physics step.

    Parameters
    ----------
    params
        The ``effects.downwash`` block.
    prop_radius_m, mass_kg
        Per-drone propeller radius (m) and mass (kg), shape (N,).
    vehicle_types
        Per-drone vehicle type (params/vehicles.yaml), for the realistic preset's pair gains;
        None = no type known (every pair s_ij = m_j / reference mass).
    """

    def __init__(self, params: DownwashParams, prop_radius_m: np.ndarray, mass_kg: np.ndarray,
                 vehicle_types: Sequence[str] | None = None) -> None:
        self.params = params
        # Column j is the neighbour (source) drone; precomputed once per reset.
        self._prop_radius_j = np.asarray(prop_radius_m, dtype=float)[None, :]
        mass = np.asarray(mass_kg, dtype=float)
        types = [""] * mass.size if vehicle_types is None else list(vehicle_types)
        # s_ij, receiver i (row) under source j (column)
        self._gain_ij = np.array([[params.realistic.gain(ti, tj, mj) for tj, mj in zip(types, mass)] for ti in types])
        self._paper = params.preset == "paper"
        self._gain_rows = self._gain_ij.tolist()
        # Few drones: the pairs one by one in Python floats beat the (N, N) arrays, whose cost is
        # a dozen numpy calls whatever N is (measured: 3 vs 32 us at 2 drones, even at 5-6).
        self._by_pair = not self._paper and mass.size <= SCALAR_PAIRS_MAX_DRONES

    @property
    def gain_ij(self) -> np.ndarray:
        """(N, N) realistic-preset gains s_ij, receiver i (row) under source j (column)."""
        return self._gain_ij

    @property
    def prop_radius_m(self) -> np.ndarray:
        """(N,) propeller radius of each drone (m), the paper preset's source term."""
        return self._prop_radius_j[0]

    @property
    def by_pair(self) -> bool:
        """Whether the realistic preset is summed one unordered pair at a time (few drones)."""
        return self._by_pair

    def pair_forces_z_n(self, positions_m: np.ndarray) -> np.ndarray:
        """f_z (N) on drone i from drone j, shape (N, N); diagonal is 0."""
        p = np.asarray(positions_m, dtype=float)
        d = p[None, :, :] - p[:, None, :]
        sq = d * d
        dz = d[..., 2]
        dxy_sq = sq[..., 0] + sq[..., 1]
        if self._paper:
            return paper_force_z_n(dz, np.sqrt(dxy_sq), self._prop_radius_j, self.params.paper)
        return realistic_force_from_sq(dz, dxy_sq, self._gain_ij, self.params.realistic)

    def forces_z_n(self, positions_m: np.ndarray) -> np.ndarray:
        """Total downwash f_z (N) on every drone, shape (N,), from world positions (N, 3) (m)."""
        if self._by_pair:
            return np.array(self._forces_by_pair(np.asarray(positions_m, dtype=float).tolist()))
        return np.add.reduce(self.pair_forces_z_n(positions_m), axis=1)

    def _forces_by_pair(self, positions: list) -> list:
        """:meth:`forces_z_n` for the realistic preset, one unordered pair at a time: only the
        lower drone of a pair feels the other (f_z is 0 for a neighbour not above)."""
        gains, params = self._gain_rows, self.params.realistic
        out = [0.0] * len(positions)
        for i, (xi, yi, zi) in enumerate(positions):
            for j in range(i + 1, len(positions)):
                xj, yj, zj = positions[j]
                dz = zj - zi
                if dz == 0.0:
                    continue
                dxy_sq = (xj - xi) * (xj - xi) + (yj - yi) * (yj - yi)
                if dz > 0.0:
                    out[i] += realistic_force_from_sq(dz, dxy_sq, gains[i][j], params, SCALAR_MATH)
                else:
                    out[j] += realistic_force_from_sq(-dz, dxy_sq, gains[j][i], params, SCALAR_MATH)
        return out
