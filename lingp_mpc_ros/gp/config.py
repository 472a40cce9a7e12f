"""GP fit parameters (``params/gp.yaml``, section ``gp``)."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping, Optional

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.params import build_dataclass, node_params


@dataclasses.dataclass(frozen=True)
class GPConfig:
    """How a GP force model is fitted. Defaults equal ``params/gp.yaml``.

    Attributes
    ----------
    kernel
        Kernel spec: ``rational_quadratic`` (the paper's), ``squared_exponential`` or a sum
        joined by ``+``.
    method
        ``"sparse"`` (DTC with ``num_inducing`` inducing inputs) or ``"exact"``.
    num_inducing
        M, the number of inducing inputs.
    inducing_method
        ``"kmeans"`` (k-means++ on inputs scaled by their spread) or ``"greedy_variance"``
        (pivoted Cholesky of the initial kernel).
    restarts
        Extra L-BFGS-B starts from seeded perturbations of the initial guess.
    seed
        Seed of the restarts and of k-means.
    max_iter
        L-BFGS-B iteration limit per start.
    jitter
        Relative diagonal jitter for Cholesky (times the mean diagonal).
    max_opt_points
        The hyper-parameters are optimised on a seeded random subset of at most this many
        points (0 = all); the model weights always use all points.
    exact_likelihood_max_points
        A sparse GP fitted on at most this many points (the whole data set, not the
        optimisation subset) gets its hyper-parameters from the exact marginal likelihood
        (0 = always DTC's). DTC's approximate likelihood overfits small, path-like data sets
        (one BO pass-through: hyper-parameters at their bounds and predictions of several N
        where the data span 0.07 N); the exact one is stable there and cheap at this size.
        Larger sets keep DTC's: the exact likelihood on the 400-point subset of a whole BO
        run's data gave the table's BO runs flat early models, and 3 of 10 runs never
        sampled the downwash (Table I at 10.8 mm, nominal). The predictor stays DTC.
    min_points
        Fewer training points than this is an error.
    log_lengthscale_bounds, log_variance_bounds, log_alpha_bounds, log_noise_bounds
        Bounds on the natural logarithm of the hyper-parameters (lengthscales in m, variances in N^2).
    output_component
        Which world force component is learned (0 x, 1 y, 2 z).
    """

    kernel: str = "rational_quadratic"
    method: str = "sparse"
    num_inducing: int = 30
    inducing_method: str = "kmeans"
    restarts: int = 1
    seed: int = 0
    max_iter: int = 200
    jitter: float = 1e-8
    max_opt_points: int = 2000
    exact_likelihood_max_points: int = 1000
    min_points: int = 5
    log_lengthscale_bounds: tuple = (-5.0, 2.0)
    log_variance_bounds: tuple = (-16.0, 0.0)
    log_alpha_bounds: tuple = (-3.0, 5.0)
    log_noise_bounds: tuple = (-20.0, 0.0)
    output_component: int = 2

    def __post_init__(self) -> None:
        if self.method not in ("sparse", "exact"):
            raise ParameterError(f"gp.method: got {self.method!r}, expected 'sparse' or 'exact'")
        if self.inducing_method not in ("kmeans", "greedy_variance"):
            raise ParameterError(f"gp.inducing_method: got {self.inducing_method!r}, expected 'kmeans' or 'greedy_variance'")
        if int(self.num_inducing) < 1:
            raise ParameterError(f"gp.num_inducing: got {self.num_inducing}, expected >= 1")
        if int(self.max_opt_points) < 0:
            raise ParameterError(f"gp.max_opt_points: got {self.max_opt_points}, expected >= 0")
        if int(self.exact_likelihood_max_points) < 0:
            raise ParameterError(f"gp.exact_likelihood_max_points: got {self.exact_likelihood_max_points}, "
                                 "expected >= 0 (0 = the sparse GP always uses the DTC likelihood)")
        if int(self.restarts) < 0 or int(self.max_iter) < 1:
            raise ParameterError(f"gp.restarts/max_iter: got {self.restarts}/{self.max_iter}, expected >= 0 / >= 1")
        if self.output_component not in (0, 1, 2):
            raise ParameterError(f"gp.output_component: got {self.output_component}, expected 0, 1 or 2")
        for name in ("log_lengthscale_bounds", "log_variance_bounds", "log_alpha_bounds", "log_noise_bounds"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ParameterError(f"gp.{name}: got {(lo, hi)}, expected (low, high) with low < high")


def load_gp_config(path: str = "gp.yaml", node_name: str = "gp_force_estimator",
                   overrides: Optional[Mapping[str, Any]] = None) -> GPConfig:
    """Read the ``gp`` block of a params file into :class:`GPConfig`."""
    block = dict(node_params(path, node_name).get("gp", {}) or {})
    block.update(overrides or {})
    return build_dataclass(GPConfig, block, f"{path}:/{node_name}/gp")
