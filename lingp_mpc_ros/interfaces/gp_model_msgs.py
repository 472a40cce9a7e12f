"""GPModel / GPForceModel messages <-> :class:`~lingp_mpc_ros.gp.GPModel` / :class:`~lingp_mpc_ros.gp.swarm_model.SwarmForceModel`.

``/gp/model`` carries a GPForceModel: one GPModel component per (receiver type, source type)
(``receiver_type`` / ``source_type``, "*" = any). A single GPModel is the ("*", "*")
component; a bag of an earlier version, whose ``/gp/model`` is a bare GPModel, reads as that
one component (:func:`force_model_from_msg` takes either). The joint posterior variance of
the components and their fit support are not carried: the linearizer uses each component's
own variance matrix.

GPModel message <-> :meth:`lingp_mpc_ros.gp.GPModel.to_dict` (1:1, and back).

Mapping (dict key -> message field):

- ``model_version`` -> ``version``; ``kernel`` (spec) -> ``kernel``;
- ``kernel_param_names`` -> ``hyperparameter_names``;
- ``log_hyperparameters`` (ln) -> ``hyperparameters`` = exp(...) (natural units, as the message says);
- ``noise_variance_n2`` -> ``noise_std_n`` = sqrt(...);
- ``method`` "sparse" | "exact" -> ``approximation`` "dtc" | "exact" (the sparse GP is DTC);
- ``output_component`` 0/1/2 -> ``outputs`` = ["x"] / ["y"] / ["z"];
- ``inducing_inputs_m`` (M, D) -> row-major ``inducing_inputs_m``, ``input_dim`` = D;
- ``weights`` (M,) -> ``weights`` (M x 1); ``variance_matrix`` (M, M) -> row-major;
- ``output_mean_n`` = [0.0]: the GP has a zero prior mean; ``n_samples`` is passed separately.

The log/exp and sqrt/square conversions round-trip to within a few ulp, not bit for bit.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp.model import MODEL_FORMAT_VERSION, GPModel
from lingp_mpc_ros.gp.set_kernel import ANY_TYPE
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel
from lingp_mpc_ros.interfaces.fields import float_array, get, header

_COMPONENTS = ("x", "y", "z")
_APPROX = {"sparse": "dtc", "exact": "exact"}


def gp_model_msg(model: GPModel | Mapping[str, Any], t_s: float, n_samples: int = 0,
                 receiver_type: str = ANY_TYPE, source_type: str = ANY_TYPE) -> dict:
    """``lingp_mpc_msgs/GPModel`` from a model (or its ``to_dict()``), stamped at sim time ``t_s``,
    as the component of (``receiver_type``, ``source_type``)."""
    d = model.to_dict() if isinstance(model, GPModel) else dict(model)
    z = np.asarray(d["inducing_inputs_m"], dtype=float)
    if d["method"] not in _APPROX:
        raise DataError(f"GP model method = {d['method']!r}: expected one of {sorted(_APPROX)}")
    return {
        "header": header(t_s, "world"),
        "version": int(d["model_version"]),
        "kernel": str(d["kernel"]),
        "hyperparameter_names": [str(n) for n in d["kernel_param_names"]],
        "hyperparameters": [float(v) for v in np.exp(np.asarray(d["log_hyperparameters"], dtype=float))],
        "noise_std_n": float(np.sqrt(float(d["noise_variance_n2"]))),
        "approximation": _APPROX[d["method"]],
        "outputs": [_COMPONENTS[int(d["output_component"])]],
        "input_dim": int(z.shape[1]),
        "inducing_inputs_m": [float(v) for v in z.reshape(-1)],
        "weights": [float(v) for v in np.asarray(d["weights"], dtype=float).reshape(-1)],
        "variance_matrix": [float(v) for v in np.asarray(d["variance_matrix"], dtype=float).reshape(-1)],
        "output_mean_n": [0.0],
        "n_samples": int(n_samples),
        "receiver_type": str(receiver_type),
        "source_type": str(source_type),
    }


def gp_model_dict_from_msg(msg: Any) -> dict[str, Any]:
    """The ``GPModel.to_dict()`` layout of a GPModel message; errors name the inconsistent field."""
    dim = int(get(msg, "input_dim"))
    z = float_array(msg, "inducing_inputs_m")
    if dim < 1 or z.size % dim:
        raise DataError(f"GPModel.inducing_inputs_m: {z.size} values is not a multiple of input_dim = {dim}")
    m = z.size // dim
    weights = float_array(msg, "weights")
    if weights.size != m:
        raise DataError(f"GPModel.weights: expected {m} values (one output), got {weights.size}")
    var = float_array(msg, "variance_matrix")
    if var.size == 0:
        var = np.zeros(m * m)  # the message allows "no variance": predict with the prior variance
    if var.size != m * m:
        raise DataError(f"GPModel.variance_matrix: expected {m * m} values (M x M), got {var.size}")
    outputs = list(get(msg, "outputs"))
    if len(outputs) != 1 or outputs[0] not in _COMPONENTS:
        raise DataError(f"GPModel.outputs = {outputs}: expected one of {list(_COMPONENTS)} (one learned component)")
    mean = float_array(msg, "output_mean_n")
    if mean.size and np.any(mean != 0.0):
        raise DataError(f"GPModel.output_mean_n = {mean.tolist()}: this GP has a zero prior mean; expected [0.0]")
    approx = str(get(msg, "approximation"))
    methods = {v: k for k, v in _APPROX.items()}
    if approx not in methods:
        raise DataError(f"GPModel.approximation = {approx!r}: expected one of {sorted(methods)}")
    hyper = float_array(msg, "hyperparameters")
    if np.any(hyper <= 0):
        raise DataError(f"GPModel.hyperparameters = {hyper.tolist()}: expected values > 0 (natural units)")
    return {
        "format_version": MODEL_FORMAT_VERSION,
        "model_version": int(get(msg, "version")),
        "kernel": str(get(msg, "kernel")),
        "kernel_param_names": [str(n) for n in get(msg, "hyperparameter_names")],
        "log_hyperparameters": np.log(hyper),
        "noise_variance_n2": float(get(msg, "noise_std_n")) ** 2,
        "inducing_inputs_m": z.reshape(m, dim),
        "weights": weights,
        "variance_matrix": var.reshape(m, m),
        "output_component": _COMPONENTS.index(outputs[0]),
        "method": methods[approx],
    }


def gp_model_from_msg(msg: Any) -> GPModel:
    """The :class:`GPModel` of a GPModel message."""
    return GPModel.from_dict(gp_model_dict_from_msg(msg))


def _optional(msg: Any, name: str) -> Any:
    """Field ``name`` of a dict- or attribute-style message, None where it has none (an older type)."""
    return msg.get(name) if isinstance(msg, dict) else getattr(msg, name, None)


def component_key_of_msg(msg: Any) -> tuple[str, str]:
    """(receiver type, source type) of a GPModel message; "" (or a message without the fields) = "*"."""
    return tuple(str(v) if v else ANY_TYPE for v in (_optional(msg, "receiver_type"), _optional(msg, "source_type")))


def force_model_msg(model: GPModel | SwarmForceModel, t_s: float, n_samples: int = 0) -> dict:
    """``lingp_mpc_msgs/GPForceModel`` of a swarm model (a single GPModel: its ("*", "*") component)."""
    if isinstance(model, GPModel):
        model = SwarmForceModel({(ANY_TYPE, ANY_TYPE): model}, model_version=model.model_version)
    version = int(model.model_version)
    return {
        "header": header(t_s, "world"),
        "version": version,
        "n_samples": int(n_samples),
        "components": [gp_model_msg(dataclasses.replace(m, model_version=version), t_s, n_samples, r, s)
                       for (r, s), m in model.components.items()],
    }


def force_model_from_msg(msg: Any) -> SwarmForceModel:
    """The :class:`SwarmForceModel` of a GPForceModel message, or of a bare GPModel one (older bags).

    Errors name the component and the field.
    """
    parts = _optional(msg, "components")
    if parts is None:  # a bare GPModel: the pair model of an earlier version
        model = gp_model_from_msg(msg)
        return SwarmForceModel({(ANY_TYPE, ANY_TYPE): model}, model_version=model.model_version)
    version = int(get(msg, "version"))
    components = {}
    for i, part in enumerate(parts):
        key = component_key_of_msg(part)
        if key in components:
            raise DataError(f"GPForceModel.components[{i}]: pair {key} appears twice; expected one component per pair")
        try:
            model = gp_model_from_msg(part)
        except DataError as exc:
            raise DataError(f"GPForceModel.components[{i}] {key}: {exc}") from None
        components[key] = dataclasses.replace(model, model_version=version)
    if not components:
        raise DataError("GPForceModel.components is empty: expected at least one (receiver_type, source_type) GP")
    return SwarmForceModel(components, model_version=version)
