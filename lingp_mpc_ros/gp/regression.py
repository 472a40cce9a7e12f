"""GP regression: exact and sparse (DTC), hyper-parameters by maximum marginal likelihood.

The optimiser works on ``phi = [kernel theta..., log noise variance]``. Both negative log
marginal likelihoods come with analytic gradients (checked against finite differences in
the tests). DTC: y ~ N(0, Qff + s2 I) with Qff = Kfu Kuu^-1 Kuf; inducing inputs are fixed
during the optimisation (chosen once by k-means or greedy variance).
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Optional

import numpy as np
import scipy.linalg
import scipy.optimize
from scipy.cluster.vq import kmeans2

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp.config import GPConfig
from lingp_mpc_ros.gp.kernels import Kernel, RationalQuadratic, SquaredExponential, SumKernel, kernel_from_spec
from lingp_mpc_ros.gp.linalg import check_training_data, jitter_cholesky
from lingp_mpc_ros.gp.model import GPModel

_LOG_2PI = float(np.log(2 * np.pi))


def nll_exact(kernel: Kernel, log_noise: float, x: np.ndarray, y: np.ndarray,
              jitter: float = 1e-8, with_grad: bool = True):
    """Exact negative log marginal likelihood and its gradient w.r.t. [theta, log s2]."""
    out = exact_nll_terms(kernel(x, x), float(np.exp(log_noise)), y, jitter, with_grad)
    if not with_grad:
        return out
    nll, inner, grad_noise = out
    grad = 0.5 * np.einsum("pij,ij->p", kernel.grad_log_params(x, x), inner)
    return nll, np.concatenate([grad, [grad_noise]])


def exact_nll_terms(kff: np.ndarray, s2: float, y: np.ndarray, jitter: float, with_grad: bool = True):
    """NLL of y ~ N(0, Kff + s2 I) for a noise-free prior covariance ``kff`` (N, N).

    With ``with_grad``: ``(nll, inner, dnll/dlog s2)`` where ``inner = (Kff + s2 I)^-1 - alpha alpha^T``,
    so that dnll/dp = tr(inner dKff/dp) / 2 for any parameter p of Kff.
    """
    n = y.shape[0]
    chol = jitter_cholesky(kff + s2 * np.eye(n), jitter, what="K + noise")
    alpha = scipy.linalg.cho_solve((chol, True), y, check_finite=False)
    nll = 0.5 * float(y @ alpha) + float(np.log(np.diag(chol)).sum()) + 0.5 * n * _LOG_2PI
    if not with_grad:
        return nll
    kinv = scipy.linalg.cho_solve((chol, True), np.eye(n), check_finite=False)
    inner = kinv - np.outer(alpha, alpha)
    return nll, inner, 0.5 * s2 * float(np.trace(inner))


def _dtc_parts(kuu, kfu, s2, jitter):
    luu = jitter_cholesky(kuu, jitter, what="Kuu (inducing inputs)")
    v = scipy.linalg.solve_triangular(luu, kfu.T, lower=True, check_finite=False)  # (M, N)
    amat = np.eye(kuu.shape[0]) + (v @ v.T) / s2
    la = jitter_cholesky(amat, jitter, what="I + V V^T / s2")
    return luu, v, la


def nll_dtc(kernel: Kernel, log_noise: float, x: np.ndarray, y: np.ndarray, z: np.ndarray,
            jitter: float = 1e-8, with_grad: bool = True):
    """DTC negative log marginal likelihood and its gradient w.r.t. [theta, log s2] (Z fixed)."""
    s2 = float(np.exp(log_noise))
    if not with_grad:
        return dtc_nll_terms(kernel(z, z), kernel(x, z), s2, y, jitter, with_grad=False)
    kfu, dkfu = kernel.gram_and_grad(x, z)
    kuu, dkuu = kernel.gram_and_grad(z, z)
    nll, w_fu, w_uu, grad_noise = dtc_nll_terms(kuu, kfu, s2, y, jitter)
    grad = np.einsum("pij,ij->p", dkfu, w_fu) - 0.5 * np.einsum("pij,ij->p", dkuu, w_uu)
    return nll, np.concatenate([grad, [grad_noise]])


def dtc_nll_terms(kuu: np.ndarray, kfu: np.ndarray, s2: float, y: np.ndarray, jitter: float,
                  with_grad: bool = True):
    """NLL of y ~ N(0, Kfu Kuu^-1 Kuf + s2 I) (DTC) from ``kuu`` (M, M) and ``kfu`` (N, M).

    With ``with_grad``: ``(nll, w_fu, w_uu, dnll/dlog s2)`` such that for any parameter p
    dnll/dp = sum(w_fu * dKfu/dp) - sum(w_uu * dKuu/dp) / 2.
    """
    n = y.shape[0]
    luu, v, la = _dtc_parts(kuu, kfu, s2, jitter)
    vy = v @ y
    c = scipy.linalg.solve_triangular(la, vy, lower=True, check_finite=False)
    quad = (float(y @ y) - float(c @ c) / s2) / s2
    logdet = n * np.log(s2) + 2.0 * float(np.log(np.diag(la)).sum())
    nll = 0.5 * (quad + logdet + n * _LOG_2PI)
    if not with_grad:
        return nll

    # Everything in M-space: B = Kuu^-1 Kuf = Luu^-T V, Sigma^-1 = I/s2 - V^T A^-1 V / s2^2.
    m = kuu.shape[0]
    gram = v @ v.T
    linv = scipy.linalg.solve_triangular(luu, np.eye(m), lower=True, check_finite=False)
    ainv = scipy.linalg.cho_solve((la, True), np.eye(m), check_finite=False)
    alpha = y / s2 - v.T @ (ainv @ vy) / s2**2
    hmat = linv / s2 - ainv @ gram @ linv / s2**2  # Sigma^-1 B^T = V^T H
    bvec = linv.T @ (v @ alpha)
    w_fu = v.T @ hmat - np.outer(alpha, bvec)
    w_uu = linv.T @ gram @ hmat - np.outer(bvec, bvec)
    tr_sinv = n / s2 - float(np.sum(ainv * gram)) / s2**2
    return nll, w_fu, w_uu, 0.5 * s2 * (tr_sinv - float(alpha @ alpha))


def select_inducing(x: np.ndarray, num: int, method: str, seed: int, kernel: Optional[Kernel] = None) -> np.ndarray:
    """Choose ``num`` inducing inputs (M, D) from the training inputs (N, D).

    ``kmeans``: k-means++ in inputs scaled by their standard deviation (so no axis dominates).
    ``greedy_variance``: pivoted Cholesky, each step the point of largest remaining prior variance.
    """
    num = min(int(num), x.shape[0])
    if method == "kmeans":
        scale = np.where(x.std(axis=0) > 0, x.std(axis=0), 1.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # empty clusters are handled below
            centres, _ = kmeans2(x / scale, num, minit="++", seed=np.random.default_rng(seed))
        centres = centres * scale
        return np.unique(centres[np.all(np.isfinite(centres), axis=1)], axis=0)
    if kernel is None:
        raise DataError("select_inducing: greedy_variance needs a kernel")
    n = x.shape[0]
    diag = kernel.diag(x).astype(float).copy()
    rows = np.zeros((num, n))
    chosen: list[int] = []
    for m in range(num):
        i = int(np.argmax(diag))
        if diag[i] <= 1e-12 * kernel.diag(x[:1])[0]:
            break
        chosen.append(i)
        kx = kernel(x[i:i + 1], x)[0]
        rows[m] = (kx - rows[:m, i] @ rows[:m]) / np.sqrt(diag[i])
        diag = np.maximum(diag - rows[m] ** 2, 0.0)
    return x[chosen]


@dataclasses.dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit_gp`.

    Attributes
    ----------
    success
        The best start converged (L-BFGS-B reported success).
    model
        The fitted :class:`GPModel` (also when ``success`` is false: the best point found).
    nll
        Negative log marginal likelihood at the optimum (nats).
    message
        The optimiser's message of the best start.
    n_starts
        Number of L-BFGS-B starts.
    """

    success: bool
    model: GPModel
    nll: float
    message: str
    n_starts: int


def initial_kernel(spec: str, x: np.ndarray, y: np.ndarray) -> Kernel:
    """The optimiser's start: lengthscales = the inputs' spread, variance = the targets' (split over parts)."""
    kernel = kernel_from_spec(spec, input_dim=x.shape[1])
    ls = np.maximum(x.std(axis=0), 1e-3)
    var = max(float(np.var(y)), 1e-12)
    parts = kernel.parts if isinstance(kernel, SumKernel) else [kernel]
    new = []
    for p in parts:
        if isinstance(p, RationalQuadratic):
            new.append(RationalQuadratic(var / len(parts), ls, 1.0))
        elif isinstance(p, SquaredExponential):
            new.append(SquaredExponential(var / len(parts), ls))
    return new[0] if len(new) == 1 else SumKernel(new)


def hyper_bounds(kernel: Kernel, cfg: GPConfig) -> list[tuple[float, float]]:
    """Log-space bounds of ``kernel.theta`` from ``cfg``, then the log noise variance's."""
    out = []
    for name in kernel.param_names:
        base = name.split(".")[-1]
        if base.startswith("lengthscale"):
            out.append(tuple(cfg.log_lengthscale_bounds))
        elif base == "alpha":
            out.append(tuple(cfg.log_alpha_bounds))
        else:
            out.append(tuple(cfg.log_variance_bounds))
    out.append(tuple(cfg.log_noise_bounds))
    return out


def build_model(kernel: Kernel, noise_variance_n2: float, x: np.ndarray, y: np.ndarray, z: Optional[np.ndarray],
                jitter: float, output_component: int = 2) -> GPModel:
    """Predictor form for fixed hyper-parameters: exact when ``z`` is None, else DTC on ``z``."""
    s2 = float(noise_variance_n2)
    if z is None:
        kinv = exact_posterior(kernel(x, x), s2, jitter)
        return GPModel(kernel, x.copy(), kinv @ y, kinv, s2, output_component, method="exact")
    weights, smat = dtc_posterior(kernel(z, z), kernel(x, z), s2, y, jitter)
    return GPModel(kernel, z.copy(), weights, smat, s2, output_component, method="sparse")


def exact_posterior(kff: np.ndarray, s2: float, jitter: float) -> np.ndarray:
    """(Kff + s2 I)^-1 for a noise-free prior covariance ``kff`` (N, N)."""
    chol = jitter_cholesky(kff + s2 * np.eye(kff.shape[0]), jitter, what="K + noise")
    return scipy.linalg.cho_solve((chol, True), np.eye(kff.shape[0]), check_finite=False)


def dtc_posterior(kuu: np.ndarray, kfu: np.ndarray, s2: float, y: np.ndarray, jitter: float) -> tuple[np.ndarray, np.ndarray]:
    """DTC predictor form on the inducing inputs: weights w (M,) and variance matrix S (M, M).

    Sigma = (Kuu + Kuf Kfu / s2)^-1 = Luu^-T A^-1 Luu^-1; w = Sigma Kuf y / s2; S = Kuu^-1 - Sigma.
    """
    luu, _, la = _dtc_parts(kuu, kfu, s2, jitter)
    m = kuu.shape[0]
    linv = scipy.linalg.solve_triangular(luu, np.eye(m), lower=True, check_finite=False)
    ainv = scipy.linalg.cho_solve((la, True), np.eye(m), check_finite=False)
    sigma = linv.T @ ainv @ linv
    smat = linv.T @ linv - sigma
    return sigma @ (kfu.T @ y) / s2, 0.5 * (smat + smat.T)


def minimise_nll(objective, phi0: np.ndarray, bounds: list[tuple[float, float]], cfg: GPConfig,
                 what: str = "fit_gp") -> tuple[np.ndarray, bool, str, float, int]:
    """L-BFGS-B from ``phi0`` and ``cfg.restarts`` seeded perturbations; the best finite end.

    Returns ``(phi, success, message, nll, n_starts)``; warns when the best start did not converge.
    """
    lo, hi = np.array(bounds).T
    rng = np.random.default_rng(cfg.seed)
    starts = [phi0] + [np.clip(phi0 + rng.normal(0, 1.0, phi0.size), lo, hi) for _ in range(int(cfg.restarts))]
    best = None
    for start in starts:
        res = scipy.optimize.minimize(objective, start, jac=True, method="L-BFGS-B", bounds=bounds,
                                      options={"maxiter": int(cfg.max_iter)})
        if np.isfinite(res.fun) and (best is None or res.fun < best.fun):
            best = res
    if best is None:
        raise DataError(f"{what}: the marginal likelihood is not finite at any start; degenerate data")
    if not best.success:
        warnings.warn(f"{what}: L-BFGS-B did not converge: {best.message}", RuntimeWarning, stacklevel=3)
    return best.x, bool(best.success), str(best.message), float(best.fun), len(starts)


def fit_gp(x: np.ndarray, y: np.ndarray, config: Optional[GPConfig] = None,
           inducing_m: Optional[np.ndarray] = None, optimize: bool = True) -> FitResult:
    """Fit a GP to inputs ``x`` (N, D) in m and targets ``y`` (N,) in N.

    Parameters
    ----------
    config
        Fit settings (:class:`GPConfig`); ``config.method`` picks exact or sparse.
    inducing_m
        Explicit inducing inputs (M, D) for the sparse GP (overrides the selection).
    optimize
        False keeps the data-based initial hyper-parameters (useful for tests).
    """
    cfg = config or GPConfig()
    x, y = check_training_data(x, y, cfg.min_points)
    kernel0 = initial_kernel(cfg.kernel, x, y)
    z = None
    if cfg.method == "sparse":
        if inducing_m is not None:
            z = np.asarray(inducing_m, dtype=float)
            if z.ndim != 2 or z.shape[1] != x.shape[1]:
                raise DataError(f"inducing_m: expected shape (M, {x.shape[1]}), got {z.shape}")
        else:
            z = select_inducing(x, cfg.num_inducing, cfg.inducing_method, cfg.seed, kernel0)

    def objective(phi):
        k = kernel0.with_theta(phi[:-1])
        try:
            if exact_likelihood:
                return nll_exact(k, phi[-1], x_opt, y_opt, cfg.jitter)
            return nll_dtc(k, phi[-1], x_opt, y_opt, z, cfg.jitter)
        except DataError:
            return np.inf, np.zeros_like(phi)

    # Why a subset: the hyper-parameters are few and settle with a few thousand points, while
    # each likelihood evaluation costs O(N M^2); the weights below still use every point.
    x_opt, y_opt = x, y
    if cfg.max_opt_points and x.shape[0] > cfg.max_opt_points:
        pick = np.random.default_rng(cfg.seed).choice(x.shape[0], int(cfg.max_opt_points), replace=False)
        x_opt, y_opt = x[pick], y[pick]
    # Small data sets: the exact likelihood (GPConfig.exact_likelihood_max_points says why).
    exact_likelihood = z is None or x.shape[0] <= int(cfg.exact_likelihood_max_points)

    bounds = hyper_bounds(kernel0, cfg)
    lo, hi = np.array(bounds).T
    phi0 = np.clip(np.concatenate([kernel0.theta, [np.log(max(0.1 * np.var(y), 1e-12))]]), lo, hi)
    if optimize:
        phi, success, message, nll, n_starts = minimise_nll(objective, phi0, bounds, cfg)
    else:
        phi, success, message, n_starts = phi0, True, "not optimised", 0
        nll = float(objective(phi0)[0])
    kernel = kernel0.with_theta(phi[:-1])
    model = build_model(kernel, float(np.exp(phi[-1])), x, y, z, cfg.jitter, cfg.output_component)
    return FitResult(success, model, nll, message, n_starts)
