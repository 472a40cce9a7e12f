"""The swarm force model: one GP component per (receiver type, source type), summed over neighbours.

The force on drone i is f_i = sum over its neighbours j of g_(type_i, type_j)(d_ij) with
d_ij = p_j - p_i (m, world frame). Each component g is a :class:`GPModel` in predictor form
(fitted by :mod:`.set_regression`, whose docstring derives the posterior); ``"*"`` as a type
name matches any type, so a pair model saved by the one-component version of this package
loads as ``{("*", "*"): model}``.

File format (``.npz``, no pickles): ``swarm_format_version``, ``model_version``,
``component_receiver`` / ``component_source`` (C,) type names, per component i the fields
of :meth:`GPModel.to_dict` under ``c<i>.<field>``, ``support_rows`` / ``support_slots`` (C,)
and optionally ``joint_variance_matrix`` (sum M_c, sum M_c): the posterior variance matrix
over all supports in component order, whose diagonal blocks are the components' own.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp.model import GPModel
from lingp_mpc_ros.gp.set_kernel import ANY_TYPE, ComponentKey, set_data, set_gram

SWARM_FORMAT_VERSION = 1


@dataclasses.dataclass(frozen=True)
class SwarmForceModel:
    """Per-type-pair GP components of the interaction force.

    Attributes
    ----------
    components
        (receiver type, source type) -> :class:`GPModel` over d (3,) in m.
    joint_variance_matrix
        Posterior variance matrix over the concatenated supports (component order), or None
        (then the components are treated as independent a posteriori).
    support
        Component -> (rows, neighbour slots) of the data it was fitted on.
    model_version
        Refit counter (goes into the components too, see :meth:`with_model_version`).
    """

    components: Mapping[ComponentKey, GPModel]
    joint_variance_matrix: Optional[np.ndarray] = None
    support: Mapping[ComponentKey, tuple[int, int]] = dataclasses.field(default_factory=dict)
    model_version: int = 0

    def __post_init__(self) -> None:
        if not self.components:
            raise DataError("SwarmForceModel: expected at least one component, got none")
        total = sum(m.support_m.shape[0] for m in self.components.values())
        j = self.joint_variance_matrix
        if j is not None and np.shape(j) != (total, total):
            raise DataError(f"SwarmForceModel: joint_variance_matrix has shape {np.shape(j)}, expected "
                            f"({total}, {total}) (the components' support sizes summed)")

    @property
    def keys(self) -> list[ComponentKey]:
        return list(self.components)

    @property
    def output_component(self) -> int:
        return next(iter(self.components.values())).output_component

    def with_model_version(self, version: int) -> "SwarmForceModel":
        comps = {k: dataclasses.replace(m, model_version=int(version)) for k, m in self.components.items()}
        return dataclasses.replace(self, components=comps, model_version=int(version))

    def component_key(self, receiver_type: str, source_type: str) -> ComponentKey:
        """The component that models (receiver, source): the exact pair first, then ``"*"`` wildcards.

        A query type ``"*"`` (unspecified) also matches a single component of any type.
        """
        r, s = str(receiver_type), str(source_type)
        for key in ((r, s), (r, ANY_TYPE), (ANY_TYPE, s), (ANY_TYPE, ANY_TYPE)):
            if key in self.components:
                return key
        if ANY_TYPE in (r, s):
            hits = [k for k in self.components if r in (ANY_TYPE, k[0]) and s in (ANY_TYPE, k[1])]
            if len(hits) == 1:
                return hits[0]
        raise DataError(f"swarm force model: no component for receiver type {r!r} and source type {s!r}; "
                        f"the model has {sorted(self.components)} (the fit data had no such pair)")

    def component(self, receiver_type: str, source_type: str) -> GPModel:
        """The :class:`GPModel` of (receiver, source); DataError naming the pair if there is none."""
        return self.components[self.component_key(receiver_type, source_type)]

    def resolve_slots(self, receiver_type: Sequence[str], neighbour_type: np.ndarray,
                      mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, K) receiver and source type of the component modelling each real slot (``mask``)."""
        mask = np.asarray(mask, dtype=bool)
        src = np.asarray(neighbour_type, dtype=object).reshape(mask.shape)
        recv = np.asarray(receiver_type, dtype=object).reshape(mask.shape[0])
        out_r = np.empty(mask.shape, dtype=object)
        out_s = np.empty(mask.shape, dtype=object)
        for r, j in zip(*np.nonzero(mask)):
            out_r[r, j], out_s[r, j] = self.component_key(recv[r], src[r, j])
        return out_r, out_s

    def predict(self, receiver_type: str, neighbour_types: Sequence[str], d_m) -> tuple[float, float]:
        """Force (N) and latent variance (N^2) on a receiver from K neighbours at d_m (K, 3) in m."""
        d = np.asarray(d_m, dtype=float).reshape(-1, 3)
        if len(neighbour_types) != d.shape[0]:
            raise DataError(f"swarm predict: {len(neighbour_types)} neighbour types for {d.shape[0]} offsets")
        mean, var = self.predict_rows([receiver_type], np.asarray([list(neighbour_types)], dtype=object).reshape(1, -1),
                                      d[None], np.ones((1, d.shape[0]), dtype=bool))
        return float(mean[0]), float(var[0])

    def predict_rows(self, receiver_type: Sequence[str], neighbour_type: np.ndarray, d_m: np.ndarray,
                     mask: np.ndarray, chunk_rows: int = 512) -> tuple[np.ndarray, np.ndarray]:
        """Mean (N,) in N and latent variance (N,) in N^2 of the summed force of N rows.

        ``d_m`` (N, K, 3), ``neighbour_type`` (N, K), ``mask`` (N, K) real slots. The variance is
        that of the sum, with the posterior correlation of the slots (within a component and,
        if ``joint_variance_matrix`` is kept, across components).
        """
        mask = np.asarray(mask, dtype=bool)
        resolved_r, resolved_s = self.resolve_slots(receiver_type, neighbour_type, mask)
        keys, models = self.keys, list(self.components.values())
        kernels = [m.kernel for m in models]
        offsets = np.concatenate([[0], np.cumsum([m.support_m.shape[0] for m in models])]).astype(int)
        joint = self.joint_variance_matrix
        if joint is None:
            joint = np.zeros((offsets[-1], offsets[-1]))
            for c, m in enumerate(models):
                joint[offsets[c]:offsets[c + 1], offsets[c]:offsets[c + 1]] = m.variance_matrix
        n = mask.shape[0]
        mean, var = np.zeros(n), np.zeros(n)
        for start in range(0, n, chunk_rows):
            rows = slice(start, min(n, start + chunk_rows))
            # Slots are grouped by the component that models them, which for wildcard
            # components differs from the slots' own type names.
            data = set_data(d_m[rows], mask[rows], resolved_r[rows], resolved_s[rows], keys)
            kvec = np.zeros((data.n_rows, offsets[-1]))
            for c, m in enumerate(models):
                if data.rows[c].size:
                    kvec[:, offsets[c]:offsets[c + 1]] = data.assignment(c) @ m.kernel(data.x_m[c], m.support_m)
            prior = np.diag(set_gram(kernels, data, data))
            mean[rows] = sum(kvec[:, offsets[c]:offsets[c + 1]] @ m.weights for c, m in enumerate(models))
            var[rows] = np.maximum(prior - np.einsum("ij,jk,ik->i", kvec, joint, kvec), 0.0)
        return mean, var

    # ---- I/O -----------------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, Any] = {
            "swarm_format_version": SWARM_FORMAT_VERSION,
            "model_version": int(self.model_version),
            "component_receiver": np.asarray([k[0] for k in self.keys], dtype=str),
            "component_source": np.asarray([k[1] for k in self.keys], dtype=str),
            "support_rows": np.asarray([self.support.get(k, (0, 0))[0] for k in self.keys], dtype=int),
            "support_slots": np.asarray([self.support.get(k, (0, 0))[1] for k in self.keys], dtype=int),
        }
        for i, m in enumerate(self.components.values()):
            for field, value in m.to_dict().items():
                out[f"c{i}.{field}"] = np.asarray(value, dtype=str) if field == "kernel_param_names" else value
        if self.joint_variance_matrix is not None:
            out["joint_variance_matrix"] = np.asarray(self.joint_variance_matrix, dtype=float)
        return {k: np.asarray(v) for k, v in out.items()}

    @classmethod
    def from_arrays(cls, data: Mapping[str, Any], source: str = "swarm force model") -> "SwarmForceModel":
        """Inverse of :meth:`to_arrays`; a single-:class:`GPModel` dict loads as the ("*", "*") component."""
        if "swarm_format_version" not in data:
            model = GPModel.from_dict(dict(data))
            return cls({(ANY_TYPE, ANY_TYPE): model}, None, {}, int(model.model_version))
        version = int(np.asarray(data["swarm_format_version"]))
        if version != SWARM_FORMAT_VERSION:
            raise DataError(f"{source}: swarm_format_version {version} not supported, expected {SWARM_FORMAT_VERSION}")
        missing = [k for k in ("component_receiver", "component_source") if k not in data]
        if missing:
            raise DataError(f"{source}: missing field(s) {missing}")
        recv = [str(v) for v in np.asarray(data["component_receiver"]).reshape(-1)]
        src = [str(v) for v in np.asarray(data["component_source"]).reshape(-1)]
        if len(recv) != len(src):
            raise DataError(f"{source}: component_receiver has {len(recv)} names, component_source {len(src)}")
        comps, support = {}, {}
        rows = np.asarray(data.get("support_rows", np.zeros(len(recv))), dtype=int)
        slots = np.asarray(data.get("support_slots", np.zeros(len(recv))), dtype=int)
        for i, key in enumerate(zip(recv, src)):
            prefix = f"c{i}."
            part = {k[len(prefix):]: v for k, v in data.items() if k.startswith(prefix)}
            try:
                comps[key] = GPModel.from_dict(part)
            except DataError as exc:
                raise DataError(f"{source}: component {i} {key}: {exc}") from None
            support[key] = (int(rows[i]), int(slots[i]))
        joint = np.asarray(data["joint_variance_matrix"], dtype=float) if "joint_variance_matrix" in data else None
        return cls(comps, joint, support, int(np.asarray(data.get("model_version", 0))))

    def save(self, path) -> Path:
        """Write a versioned ``.npz`` (no pickles); returns the path written."""
        path = Path(path)
        np.savez(path, **self.to_arrays())
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path) -> "SwarmForceModel":
        """Read a swarm model, or a single-pair :class:`GPModel` file as the ("*", "*") component."""
        return cls.from_arrays(read_npz(path), str(path))


def read_npz(path) -> dict[str, np.ndarray]:
    """Every array of a model ``.npz`` (pickles refused); DataError if missing or not an npz."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"GP model file {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as f:
            return {k: f[k] for k in f.files}
    except (ValueError, OSError) as exc:
        raise DataError(f"GP model file {path}: not a GP model .npz ({exc})") from None

