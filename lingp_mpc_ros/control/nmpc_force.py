"""Interaction-force models along the nonlinear MPC's horizon, with their state Jacobians.

Each model maps this drone's predicted positions p_k and the K neighbours' predicted positions
nb_jk to the world force f_k (N) on this drone and df_k/dp_k (3, 3) (N/m), summed over the
neighbours, with d_jk = nb_jk - p_k (so df/dp = -sum_j df/dd_j).

- :class:`LinGpForce` (MPC-LinGP): the LinGP f = sum_j D_j d_jk + c, with d_jk from the
  predicted own state (not from the reference, unlike the linear MPC's exogenous prediction).
- :class:`FullGpForce` (MPC-FullGP): the sum of the GP means sum_j mu_j(d_jk) at every stage,
  their gradients in every SQP linearization; mu_j is the GP of neighbour j's (receiver type,
  source type) pair, so a mixed swarm sums each pair's own component.
"""

from __future__ import annotations

from typing import Protocol, Sequence

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp.model import GPModel


class HorizonForce(Protocol):
    """``evaluate(p (S, 3), nb (J, S, 3) | None) -> (force (S, 3) N, dforce/dp (S, 3, 3) N/m)`` over S
    stages and J neighbours."""

    def evaluate(self, p_m: np.ndarray, nb_m: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]: ...


class NoForce:
    """Nominal model: no interaction force."""

    def evaluate(self, p_m: np.ndarray, nb_m: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        k = p_m.shape[0]
        return np.zeros((k, 3)), np.zeros((k, 3, 3))


class LinGpForce:
    """f = sum_j D_j (nb_j - p) + c (N), D (J, 3, 3) N/m aligned with the neighbours (or (3, 3) for
    one), c (3,) N (the linear MPC's ``lingp`` argument)."""

    def __init__(self, d_n_per_m: np.ndarray, c_n: np.ndarray) -> None:
        self.d = np.asarray(d_n_per_m, dtype=float)
        self.c = np.asarray(c_n, dtype=float)
        if self.d.shape == (3, 3):
            self.d = self.d[None]
        if self.d.ndim != 3 or self.d.shape[1:] != (3, 3):
            raise DataError(f"lingp D: expected shape (K, 3, 3) or (3, 3) (N/m), got {np.shape(d_n_per_m)}")
        if self.c.shape != (3,):
            raise DataError(f"lingp c: expected shape (3,) (N), got {self.c.shape}")

    def evaluate(self, p_m: np.ndarray, nb_m: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        s = p_m.shape[0]
        k_nb = 0 if nb_m is None else nb_m.shape[0]
        if k_nb == 0:
            if np.any(self.d != 0.0):
                raise DataError("lingp D is nonzero but neighbour_positions is None: d_k cannot be predicted")
            return np.broadcast_to(self.c, (s, 3)).copy(), np.zeros((s, 3, 3))
        if self.d.shape[0] != k_nb:
            raise DataError(f"lingp D: expected shape ({k_nb}, 3, 3), one matrix per neighbour of "
                            f"neighbour_positions {nb_m.shape}, got {self.d.shape}")
        force = np.einsum("jsc,jrc->sr", nb_m - p_m, self.d) + self.c
        return force, np.broadcast_to(-self.d.sum(axis=0), (s, 3, 3)).copy()


class FullGpForce:
    """The GP means along the horizon: f[comp] = sum_j mu_j(nb_jk - p_k), other components 0.

    ``models`` holds one GP per neighbour, in the order of the neighbours of ``evaluate``, or a
    single GP for every neighbour.
    """

    def __init__(self, models: GPModel | Sequence[GPModel]) -> None:
        self.models = (models,) if isinstance(models, GPModel) else tuple(models)
        if not self.models:
            raise DataError("FullGpForce: expected at least one GP model, got none")

    def _per_neighbour(self, k_nb: int) -> tuple[GPModel, ...]:
        if len(self.models) == 1:
            return self.models * k_nb
        if len(self.models) != k_nb:
            raise DataError(f"FullGpForce: {len(self.models)} GP models for {k_nb} neighbours; expected one per "
                            "neighbour of neighbour_positions (or one for all)")
        return self.models

    def evaluate(self, p_m: np.ndarray, nb_m: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        s = p_m.shape[0]
        force, jac = np.zeros((s, 3)), np.zeros((s, 3, 3))
        if nb_m is None or nb_m.shape[0] == 0:
            return force, jac
        for model, nb in zip(self._per_neighbour(nb_m.shape[0]), nb_m):
            d = nb - p_m
            c = int(model.output_component)
            force[:, c] += model.kernel(d, model.support_m) @ model.weights
            jac[:, c, :] -= model.mean_gradient(d)
        return force, jac
