"""GP regression on rows with any number of typed neighbours: the additive set kernel.

Model. Row n is a receiver of type r_n with K_n neighbours (slots) j of type s_nj at
d_nj = p_j - p_n (m). Its force is a sum over the slots of independent GPs, one per
component c = (receiver type, source type)::

    y_n = sum_j g_c(n,j)(d_nj) + eps_n,   g_c ~ GP(0, k_c),   eps_n ~ N(0, s2)

Write X_c (P_c, 3) for all slots of component c (row-major over the data) and A_c (N, P_c)
for the 0/1 matrix with A_c[n, p] = 1 when slot p belongs to row n. Then f = sum_c A_c g_c(X_c)
and the data covariance is the additive set kernel::

    Kff = sum_c A_c K_c(X_c, X_c) A_c^T,  Kff[n, m] = sum_j sum_l [c(n,j) == c(m,l)] k_c(d_nj, d_ml)

It does not depend on the order of the slots (permutation invariance), padding slots do not
enter any A_c, and a row without neighbours has a zero row in every A_c: its variance is s2
alone, so it informs the noise level and nothing else.

Likelihood gradients. With theta_c the log hyper-parameters of k_c, dKff/dtheta_c =
A_c dK_c A_c^T, so for the exact NLL (inner = Kff_s^-1 - alpha alpha^T, Kff_s = Kff + s2 I)::

    dnll/dtheta_c = tr(inner A_c dK_c A_c^T) / 2 = sum(dK_c * (A_c^T inner A_c)) / 2

DTC uses inducing inputs Z_c per component; with u = (g_c(Z_c))_c the prior is block
diagonal, Kuu = blkdiag(K_c(Z_c, Z_c)), and Kfu = [A_1 K_1(X_1, Z_1), ..., A_C K_C(X_C, Z_C)].
This is the ordinary DTC likelihood for that (Kuu, Kfu), so :func:`dtc_nll_terms` gives its
adjoints w_fu, w_uu and dnll/dtheta_c = sum(dK_c(X_c, Z_c) * (A_c^T w_fu[:, c])) -
sum(dK_c(Z_c, Z_c) * w_uu[c, c]) / 2 (block c of the columns / of both axes).

Posterior in predictor form. The prior cross-covariance of one component at x with the data
is cov(g_c(x), y) = k_c(x, X_c) A_c^T, and g_c is independent of every other component, so::

    exact: mean_c(x) = k_c(x, X_c) w_c,  w_c = A_c^T Kff_s^-1 y
           cov(g_c(x), g_c'(x')) = [c == c'] k_c(x, x') - k_c(x, X_c) S_cc' k_c'(X_c', x')
           S = A^T Kff_s^-1 A,  A = [A_1 .. A_C]
    DTC:   mean_c(x) = k_c(x, Z_c) w_c with w = Sigma Kuf y / s2, S = Kuu^-1 - Sigma,
           Sigma = (Kuu + Kuf Kfu / s2)^-1 (g_c(x) is read through u_c only)

Each component is therefore today's :class:`GPModel` with support X_c (or Z_c), weights w_c
and variance matrix S_cc: :func:`linearize` works on it unchanged. The off-diagonal blocks
S_cc' (the posterior correlation between components, which the data induce because they see
only sums) are kept in :class:`SwarmForceModel` for the variance of a sum.
"""

from __future__ import annotations

import dataclasses
from typing import Optional, Sequence

import numpy as np
import scipy.sparse

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp.config import GPConfig
from lingp_mpc_ros.gp.kernels import Kernel
from lingp_mpc_ros.gp.model import GPModel
from lingp_mpc_ros.gp.regression import (
    hyper_bounds,
    initial_kernel,
    dtc_nll_terms,
    dtc_posterior,
    exact_nll_terms,
    exact_posterior,
    minimise_nll,
    select_inducing,
)
from lingp_mpc_ros.gp.set_kernel import ANY_TYPE, SetData, support_blocks, set_data, set_gram
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel


def nll_set_exact(kernels: Sequence[Kernel], log_noise: float, data: SetData, y: np.ndarray,
                  jitter: float = 1e-8, with_grad: bool = True):
    """Exact NLL of the set-kernel GP and its gradient w.r.t. [theta_1, ..., theta_C, log s2]."""
    s2 = float(np.exp(log_noise))
    out = exact_nll_terms(set_gram(kernels, data, data), s2, y, jitter, with_grad)
    if not with_grad:
        return out
    nll, inner, grad_noise = out
    grads = []
    for c, k in enumerate(kernels):
        if data.rows[c].size == 0:
            grads.append(np.zeros(k.theta.size))
            continue
        a = data.assignment(c)
        slot_inner = (a.T @ (a.T @ inner).T)  # A_c^T inner A_c (inner is symmetric)
        grads.append(0.5 * np.einsum("pij,ij->p", k.grad_log_params(data.x_m[c], data.x_m[c]), slot_inner))
    return nll, np.concatenate(grads + [[grad_noise]])


def _dtc_matrices(kernels, data: SetData, z_m, with_grad: bool):
    blocks = support_blocks([z.shape[0] for z in z_m])
    m = blocks[-1].stop
    kuu = np.zeros((m, m))
    kfu = np.zeros((data.n_rows, m))
    dkuu, dkfu = [], []
    for c, (k, z, blk) in enumerate(zip(kernels, z_m, blocks)):
        kzz, dzz = k.gram_and_grad(z, z) if with_grad else (k(z, z), None)
        kxz, dxz = k.gram_and_grad(data.x_m[c], z) if with_grad else (k(data.x_m[c], z), None)
        kuu[blk, blk] = kzz
        kfu[:, blk] = data.assignment(c) @ kxz
        dkuu.append(dzz)
        dkfu.append(dxz)
    return blocks, kuu, kfu, dkuu, dkfu


def nll_set_dtc(kernels: Sequence[Kernel], log_noise: float, data: SetData, y: np.ndarray,
                z_m: Sequence[np.ndarray], jitter: float = 1e-8, with_grad: bool = True):
    """DTC NLL of the set-kernel GP (inducing inputs ``z_m[c]`` per component, fixed) and its gradient."""
    s2 = float(np.exp(log_noise))
    blocks, kuu, kfu, dkuu, dkfu = _dtc_matrices(kernels, data, z_m, with_grad)
    if not with_grad:
        return dtc_nll_terms(kuu, kfu, s2, y, jitter, with_grad=False)
    nll, w_fu, w_uu, grad_noise = dtc_nll_terms(kuu, kfu, s2, y, jitter)
    grads = []
    for c, blk in enumerate(blocks):
        slot_w = data.assignment(c).T @ w_fu[:, blk]  # A_c^T w_fu[:, c]: (P_c, M_c)
        grads.append(np.einsum("pij,ij->p", dkfu[c], slot_w) - 0.5 * np.einsum("pij,ij->p", dkuu[c], w_uu[blk, blk]))
    return nll, np.concatenate(grads + [[grad_noise]])


def build_swarm_model(kernels: Sequence[Kernel], noise_variance_n2: float, data: SetData, y: np.ndarray,
                      z_m: Optional[Sequence[np.ndarray]], jitter: float, output_component: int = 2) -> SwarmForceModel:
    """Predictor form of every component (module docstring): exact when ``z_m`` is None, else DTC."""
    s2 = float(noise_variance_n2)
    if z_m is None:
        kinv = exact_posterior(set_gram(kernels, data, data), s2, jitter)
        amat = scipy.sparse.hstack([data.assignment(c) for c in range(len(kernels))]).tocsr()
        weights = amat.T @ (kinv @ y)
        joint = amat.T @ (amat.T @ kinv).T
        support, method = data.x_m, "exact"
    else:
        _, kuu, kfu, _, _ = _dtc_matrices(kernels, data, z_m, with_grad=False)
        weights, joint = dtc_posterior(kuu, kfu, s2, y, jitter)
        support, method = tuple(z_m), "sparse"
    blocks = support_blocks([z.shape[0] for z in support])
    joint = 0.5 * (joint + joint.T)
    comps = {key: GPModel(k, np.array(z, dtype=float), np.asarray(weights[blk], dtype=float), joint[blk, blk].copy(),
                          s2, output_component, method=method)
             for key, k, z, blk in zip(data.keys, kernels, support, blocks)}
    return SwarmForceModel(comps, joint_variance_matrix=joint, support=data.support())


@dataclasses.dataclass(frozen=True)
class SwarmFitResult:
    """Outcome of :func:`fit_set_gp`; ``success``, ``nll``, ``message`` and ``n_starts`` as in
    :class:`~lingp_mpc_ros.gp.regression.FitResult`.

    Attributes
    ----------
    swarm
        The fitted :class:`SwarmForceModel` (also when ``success`` is false: the best point found).
    n_rows, n_empty_rows
        Rows fitted, and how many of them had no neighbour (they inform the noise only).
    model
        The single component as a :class:`GPModel` when there is exactly one (a pair flight),
        else None: what the one-model consumers (estimator node, ``lingp fly --gp``) take.
    """

    success: bool
    swarm: SwarmForceModel
    nll: float
    message: str
    n_starts: int
    n_rows: int
    n_empty_rows: int
    model: Optional[GPModel] = None

    def report(self) -> dict:
        """JSON-ready summary: success, nll, noise and, per component, support and hyper-parameters."""
        comps = []
        for key, m in self.swarm.components.items():
            rows, slots = self.swarm.support.get(key, (0, 0))
            comps.append({"receiver_type": key[0], "source_type": key[1], "rows": rows, "neighbour_slots": slots,
                          "num_support": int(m.support_m.shape[0]),
                          "hyperparameters": dict(zip(m.kernel.param_names, np.exp(m.kernel.theta).round(6).tolist()))})
        noise = next(iter(self.swarm.components.values())).noise_variance_n2
        return {"success": self.success, "nll": self.nll, "rows": self.n_rows, "rows_without_neighbours": self.n_empty_rows,
                "noise_std_n": float(noise) ** 0.5, "components": comps}


def fit_set_gp(d_m: np.ndarray, mask: np.ndarray, y: np.ndarray, receiver_type: Optional[Sequence[str]] = None,
               neighbour_type: Optional[np.ndarray] = None, config: Optional[GPConfig] = None) -> SwarmFitResult:
    """Fit the per-type-pair set-kernel GP by maximum marginal likelihood.

    Parameters
    ----------
    d_m
        (N, K, 3) neighbour offsets p_neighbour - p_self in m (padding slots: anything, see ``mask``).
    mask
        (N, K) bool, true where the slot is a real neighbour.
    y
        (N,) force component on self in N.
    receiver_type, neighbour_type
        (N,) and (N, K) type names; None = ``"*"`` (one component for all pairs).
    config
        As for :func:`fit_gp`: kernel, exact/sparse, inducing inputs per component, restarts,
        optimisation subset (rows), exact-likelihood rule (rows).
    """
    cfg = config or GPConfig()
    d_m = np.asarray(d_m, dtype=float)
    y = np.asarray(y, dtype=float)
    n = d_m.shape[0] if d_m.ndim == 3 else -1
    if y.shape != (n,):
        raise DataError(f"set GP targets y: expected shape ({n},) to match d_m {d_m.shape}, got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise DataError(f"set GP targets y: {int((~np.isfinite(y)).sum())} NaN/inf value(s), first row "
                        f"{int(np.flatnonzero(~np.isfinite(y))[0])}; drop them before fitting")
    if n < cfg.min_points:
        raise DataError(f"set GP training data: expected at least {cfg.min_points} rows, got {n}")
    mask = np.asarray(mask, dtype=bool)
    recv = np.full(n, ANY_TYPE, dtype=object) if receiver_type is None else np.asarray(receiver_type, dtype=object)
    src = np.full(mask.shape, ANY_TYPE, dtype=object) if neighbour_type is None else np.asarray(neighbour_type, dtype=object)
    data = set_data(d_m, mask, recv, src)
    if not data.keys:
        raise DataError(f"set GP training data: none of the {n} rows has a neighbour; nothing to learn")
    kernels0 = [initial_kernel(cfg.kernel, x, y) for x in data.x_m]
    z_m = None
    if cfg.method == "sparse":
        z_m = [select_inducing(x, cfg.num_inducing, cfg.inducing_method, cfg.seed, k) for x, k in zip(data.x_m, kernels0)]
    sizes = [k.theta.size for k in kernels0]
    slices = support_blocks(sizes)

    def unpack(phi):
        return [k.with_theta(phi[s]) for k, s in zip(kernels0, slices)]

    # The same optimisation subset (rows) and likelihood rule as fit_gp (GPConfig says why).
    opt = data
    y_opt = y
    if cfg.max_opt_points and n > cfg.max_opt_points:
        pick = np.random.default_rng(cfg.seed).choice(n, int(cfg.max_opt_points), replace=False)
        opt, y_opt = set_data(d_m[pick], mask[pick], recv[pick], src[pick], keys=data.keys), y[pick]
    exact_likelihood = z_m is None or n <= int(cfg.exact_likelihood_max_points)

    def objective(phi):
        try:
            if exact_likelihood:
                return nll_set_exact(unpack(phi), phi[-1], opt, y_opt, cfg.jitter)
            return nll_set_dtc(unpack(phi), phi[-1], opt, y_opt, z_m, cfg.jitter)
        except DataError:
            return np.inf, np.zeros_like(phi)

    bounds = [b for k in kernels0 for b in hyper_bounds(k, cfg)[:-1]] + [tuple(cfg.log_noise_bounds)]
    lo, hi = np.array(bounds).T
    phi0 = np.clip(np.concatenate([k.theta for k in kernels0] + [[np.log(max(0.1 * np.var(y), 1e-12))]]), lo, hi)
    phi, success, message, nll, n_starts = minimise_nll(objective, phi0, bounds, cfg, what="fit_set_gp")
    swarm = build_swarm_model(unpack(phi), float(np.exp(phi[-1])), data, y, z_m, cfg.jitter, cfg.output_component)
    single = next(iter(swarm.components.values())) if len(swarm.components) == 1 else None
    return SwarmFitResult(success, swarm, nll, message, n_starts, n, int(n - np.count_nonzero(mask.any(axis=1))), single)
