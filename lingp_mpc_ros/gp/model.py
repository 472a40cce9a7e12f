"""A fitted GP force model in predictor form, its fast control-loop predictor and its I/O.

Both exact and sparse (DTC) GPs reduce to the same form over M "support" inputs Z
(the training inputs for the exact GP, the inducing inputs for DTC)::

    mu(x)    = k(x, Z) w                      (N)
    var(x)   = k(x, x) - k(x, Z) S k(Z, x)    (N^2, latent; add noise_variance for y)
    dmu/dx   = dk(x, Z)/dx^T w                (N/m)

Exact: w = (K + s2 I)^-1 y, S = (K + s2 I)^-1. DTC: w = Sigma Kuf y / s2,
S = Kuu^-1 - Sigma with Sigma = (Kuu + Kuf Kfu / s2)^-1.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp.kernels import Kernel, RationalQuadratic, SquaredExponential, kernel_from_spec

MODEL_FORMAT_VERSION = 1


@dataclasses.dataclass(frozen=True)
class GPModel:
    """Predictor form of a fitted GP for one force component.

    Attributes
    ----------
    kernel
        The kernel with its fitted hyper-parameters.
    support_m
        (M, D) inducing (or training) inputs, d = p_neighbour - p_self in m.
    weights
        (M,) weights w in N.
    variance_matrix
        (M, M) S in 1/N^2-free kernel units (see module docstring).
    noise_variance_n2
        Observation noise variance in N^2.
    output_component
        World force component this model predicts (2 = z).
    model_version
        Incremented by the estimator on every refit (goes into the GPModel message).
    method
        ``"exact"`` or ``"sparse"``.
    """

    kernel: Kernel
    support_m: np.ndarray
    weights: np.ndarray
    variance_matrix: np.ndarray
    noise_variance_n2: float
    output_component: int = 2
    model_version: int = 0
    method: str = "sparse"

    @property
    def input_dim(self) -> int:
        return int(self.support_m.shape[1])

    def _x(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != self.input_dim:
            raise DataError(f"GP query points: expected shape (N, {self.input_dim}) or ({self.input_dim},), got {np.shape(x)}")
        if not np.all(np.isfinite(x)):
            raise DataError("GP query points contain NaN/inf")
        return x

    def predict(self, x, include_noise: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Predictive mean (N,) in N and variance (N,) in N^2 at query inputs (N, D) in m."""
        x = self._x(x)
        k = self.kernel(x, self.support_m)
        mean = k @ self.weights
        var = self.kernel.diag(x) - np.einsum("ij,jk,ik->i", k, self.variance_matrix, k)
        var = np.maximum(var, 0.0) + (self.noise_variance_n2 if include_noise else 0.0)
        return mean, var

    def mean_gradient(self, x) -> np.ndarray:
        """Gradient of the predictive mean w.r.t. the input, (N, D) in N/m."""
        x = self._x(x)
        return np.einsum("ijd,j->id", self.kernel.grad_inputs(x, self.support_m), self.weights)

    def fast_predictor(self) -> "FastPredictor":
        return FastPredictor(self)

    # ---- I/O -----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain dict of arrays/scalars, mapped 1:1 to the GPModel message by the integrator."""
        return {
            "format_version": MODEL_FORMAT_VERSION,
            "model_version": int(self.model_version),
            "kernel": self.kernel.spec,
            "kernel_param_names": list(self.kernel.param_names),
            "log_hyperparameters": np.asarray(self.kernel.theta, dtype=float),
            "noise_variance_n2": float(self.noise_variance_n2),
            "inducing_inputs_m": np.asarray(self.support_m, dtype=float),
            "weights": np.asarray(self.weights, dtype=float),
            "variance_matrix": np.asarray(self.variance_matrix, dtype=float),
            "output_component": int(self.output_component),
            "method": self.method,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "GPModel":
        """Inverse of :meth:`to_dict`; errors name the missing or malformed field."""
        required = ("format_version", "kernel", "log_hyperparameters", "noise_variance_n2", "inducing_inputs_m",
                    "weights", "variance_matrix")
        missing = [k for k in required if k not in data]
        if missing:
            raise DataError(f"GP model: missing field(s) {missing}")
        version = int(np.asarray(data["format_version"]))
        if version != MODEL_FORMAT_VERSION:
            raise DataError(f"GP model: format_version {version} not supported, expected {MODEL_FORMAT_VERSION}")
        z = np.asarray(data["inducing_inputs_m"], dtype=float)
        w = np.asarray(data["weights"], dtype=float)
        s = np.asarray(data["variance_matrix"], dtype=float)
        if z.ndim != 2 or w.shape != (z.shape[0],) or s.shape != (z.shape[0], z.shape[0]):
            raise DataError(f"GP model: inconsistent shapes inducing_inputs_m {z.shape}, weights {w.shape}, "
                            f"variance_matrix {s.shape}; expected (M, D), (M,), (M, M)")
        kernel = kernel_from_spec(str(np.asarray(data["kernel"])), np.asarray(data["log_hyperparameters"]), z.shape[1])
        return cls(kernel=kernel, support_m=z, weights=w, variance_matrix=s,
                   noise_variance_n2=float(np.asarray(data["noise_variance_n2"])),
                   output_component=int(np.asarray(data.get("output_component", 2))),
                   model_version=int(np.asarray(data.get("model_version", 0))),
                   method=str(np.asarray(data.get("method", "sparse"))))

    def save(self, path) -> Path:
        """Write a versioned ``.npz`` (no pickles)."""
        path = Path(path)
        d = self.to_dict()
        d["kernel_param_names"] = np.asarray(d["kernel_param_names"], dtype=str)
        np.savez(path, **{k: np.asarray(v) for k, v in d.items()})
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path) -> "GPModel":
        """Read a pair model, or a swarm model file (:mod:`.swarm_model`) that has exactly one component."""
        from lingp_mpc_ros.gp.swarm_model import SwarmForceModel

        swarm = SwarmForceModel.load(path)
        if len(swarm.components) != 1:
            raise DataError(f"GP model file {path}: a swarm model with {len(swarm.components)} components "
                            f"{sorted(swarm.components)}; expected one (load it with SwarmForceModel.load)")
        return next(iter(swarm.components.values()))


class FastPredictor:
    """Mean and mean gradient at one input, with everything precomputed (control loop use).

    ``mean_and_gradient(x)`` with x (D,) returns (mu in N, grad (D,) in N/m). Specialised
    paths for a single RQ or SE kernel avoid the (N1, N2, D) temporaries of the general code.
    """

    def __init__(self, model: GPModel) -> None:
        self.model = model
        self._z = np.ascontiguousarray(model.support_m)
        self._w = np.ascontiguousarray(model.weights)
        k = model.kernel
        self._kind = k.name if isinstance(k, (RationalQuadratic, SquaredExponential)) else "generic"
        if self._kind != "generic":
            self._inv_l2 = 1.0 / k.lengthscales**2
            self._s2 = k.variance
            self._alpha = getattr(k, "alpha", None)

    def mean_and_gradient(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        if self._kind == "rational_quadratic":
            diff = x - self._z
            scaled = diff * self._inv_l2
            r2 = (diff * scaled).sum(axis=1)
            base = 1.0 + r2 * (0.5 / self._alpha)
            pm1w = (base ** (-self._alpha - 1.0)) * self._w
            mu = self._s2 * float(base @ pm1w)
            grad = -self._s2 * (pm1w @ scaled)
            return mu, grad
        if self._kind == "squared_exponential":
            diff = x - self._z
            scaled = diff * self._inv_l2
            kw = np.exp(-0.5 * (diff * scaled).sum(axis=1)) * self._w
            return self._s2 * float(kw.sum()), -self._s2 * (kw @ scaled)
        x2 = np.asarray(x, dtype=float)[None, :]
        return float(self.model.predict(x2)[0][0]), self.model.mean_gradient(x2)[0]
