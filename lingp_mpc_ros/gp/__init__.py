"""Gaussian-process force model (pure numpy/scipy): kernels, exact and sparse GP, LinGP, I/O.

- :mod:`.kernels`: RQ and SE ARD kernels with input and log-hyper-parameter gradients, ``+``.
- :mod:`.regression`: marginal likelihoods with gradients, inducing selection, :func:`fit_gp`.
- :mod:`.model`: :class:`GPModel` (predict, mean gradient, dict/npz I/O) and :class:`FastPredictor`.
- :mod:`.lingp`: :func:`linearize` -> :class:`LinGP` (D, c) for the MPC.
- :mod:`.set_kernel`, :mod:`.set_regression`: rows with any number of typed neighbours, the
  additive set kernel, one GP component per (receiver type, source type), :func:`fit_set_gp`.
- :mod:`.swarm_model`: :class:`SwarmForceModel` (components, sum prediction, npz I/O).
- :mod:`.points`: query rows for ``lingp gp predict``; :mod:`.holdout`: held-out time blocks.
- :mod:`.training`: flight data -> fitted force model.
"""

from lingp_mpc_ros.gp.config import GPConfig, load_gp_config
from lingp_mpc_ros.gp.kernels import Kernel, RationalQuadratic, SquaredExponential, SumKernel, kernel_from_spec
from lingp_mpc_ros.gp.lingp import LinGP, linearize
from lingp_mpc_ros.gp.model import MODEL_FORMAT_VERSION, FastPredictor, GPModel
from lingp_mpc_ros.gp.regression import FitResult, build_model, fit_gp, nll_dtc, nll_exact, select_inducing
from lingp_mpc_ros.gp.set_regression import SwarmFitResult, fit_set_gp
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel

__all__ = [
    "FastPredictor", "FitResult", "GPConfig", "GPModel", "Kernel", "LinGP", "MODEL_FORMAT_VERSION",
    "RationalQuadratic", "SquaredExponential", "SumKernel", "build_model", "fit_gp", "kernel_from_spec",
    "SwarmFitResult", "SwarmForceModel", "fit_set_gp", "linearize", "load_gp_config", "nll_dtc", "nll_exact",
    "select_inducing",
]
