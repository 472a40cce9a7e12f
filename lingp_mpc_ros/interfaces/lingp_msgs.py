"""LinearizedGP <-> numpy: one linearization per controlled drone, one term per neighbour."""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence

import numpy as np

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp.lingp import LinGP
from lingp_mpc_ros.interfaces.fields import float_array, get, header, stamp_from_header


@dataclasses.dataclass(frozen=True)
class LinGPTerm:
    """First-order model of one neighbour's force on the drone (world frame).

    Attributes
    ----------
    neighbour
        The neighbour's name.
    d0_m
        (3,) linearization point d0 = p_neighbour - p_self (m).
    d_matrix_n_per_m
        (3, 3) D (N/m), rows = force components, columns = d components.
    c_n
        (3,) c = mu(d0) - D d0 (N).
    mean_n, std_n
        (3,) mu(d0) and the predictive std at d0 (N); zero for unlearned components.
    """

    neighbour: str
    d0_m: np.ndarray
    d_matrix_n_per_m: np.ndarray
    c_n: np.ndarray
    mean_n: np.ndarray
    std_n: np.ndarray

    @classmethod
    def from_lingp(cls, neighbour: str, lingp: LinGP) -> "LinGPTerm":
        """From a single-neighbour :class:`LinGP` (K = 1)."""
        if lingp.D_n_per_m.shape[0] != 1:
            raise DataError(f"LinGPTerm.from_lingp({neighbour!r}): expected a LinGP with one neighbour, got "
                            f"{lingp.D_n_per_m.shape[0]}; linearize each neighbour separately")
        d0 = np.asarray(lingp.d0_m[0], dtype=float)
        dmat = np.asarray(lingp.D, dtype=float)
        c = np.asarray(lingp.c_n, dtype=float)
        return cls(neighbour, d0, dmat, c, dmat @ d0 + c, np.asarray(lingp.sigma_n, dtype=float))

    def force_n(self, d_m: np.ndarray) -> np.ndarray:
        """Affine force D d + c (3,) N at d (3,) m."""
        return self.d_matrix_n_per_m @ np.asarray(d_m, dtype=float) + self.c_n


@dataclasses.dataclass(frozen=True)
class StampedLinGP:
    """What ``/cfN/lingp`` carries: the drone's terms, their model version and validity.

    Attributes
    ----------
    t_s
        Sim time of the linearization (s).
    drone
        The controlled drone.
    valid
        False when the model or a pose was missing or stale: do not use.
    invalid_reason
        Why ``valid`` is false ("" when valid).
    model_version
        GPModel.version the terms came from (0 = no model).
    terms
        One per neighbour inside the interaction region.
    """

    t_s: float
    drone: str
    valid: bool
    invalid_reason: str
    model_version: int
    terms: tuple[LinGPTerm, ...] = ()

    @classmethod
    def invalid(cls, t_s: float, drone: str, reason: str, model_version: int = 0) -> "StampedLinGP":
        return cls(float(t_s), drone, False, str(reason), int(model_version), ())

    def term(self, neighbour: str) -> LinGPTerm | None:
        """The term of ``neighbour``, or None if it is not in the interaction region."""
        for t in self.terms:
            if t.neighbour == neighbour:
                return t
        return None

    def affine_for(self, neighbour: str) -> tuple[np.ndarray, np.ndarray]:
        """(D (3, 3) N/m, c (3,) N) for an MPC that predicts one neighbour (:meth:`affine_for_all` with K = 1)."""
        dmat, c = self.affine_for_all([neighbour])
        return dmat[0], c

    def affine_for_all(self, neighbours: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """(D (K, 3, 3) N/m, c (3,) N) for the MPC's disturbance model over K predicted neighbours.

        Row j of D is the term of ``neighbours[j]`` (zero if it is outside the interaction region);
        c sums those terms' constants and the force at d0 of every other term, which is constant
        over the horizon because its neighbour has no predicted path.
        """
        slot = {name: j for j, name in enumerate(neighbours)}
        if len(slot) != len(neighbours):
            raise DataError(f"affine_for_all: neighbours {list(neighbours)} has repeated names")
        dmat = np.zeros((len(neighbours), 3, 3))
        c = np.zeros(3)
        for t in self.terms:
            j = slot.get(t.neighbour)
            if j is None:
                c = c + t.mean_n
            else:
                dmat[j] = t.d_matrix_n_per_m
                c = c + t.c_n
        return dmat, c


def lingp_msg(value: StampedLinGP) -> dict:
    """``lingp_mpc_msgs/LinearizedGP`` from a :class:`StampedLinGP`."""
    return {"header": header(value.t_s, "world"), "drone": value.drone, "valid": bool(value.valid),
            "invalid_reason": value.invalid_reason, "model_version": int(value.model_version),
            "terms": [{"neighbour": t.neighbour, "d0_m": [float(v) for v in t.d0_m],
                       "d_matrix_n_per_m": [float(v) for v in np.asarray(t.d_matrix_n_per_m).reshape(9)],
                       "c_n": [float(v) for v in t.c_n], "mean_n": [float(v) for v in t.mean_n],
                       "std_n": [float(v) for v in t.std_n]} for t in value.terms]}


def lingp_from_msg(msg: Any) -> StampedLinGP:
    """The :class:`StampedLinGP` of a LinearizedGP message."""
    terms = tuple(
        LinGPTerm(str(get(t, "neighbour")), float_array(t, "d0_m", 3), float_array(t, "d_matrix_n_per_m", 9).reshape(3, 3),
                  float_array(t, "c_n", 3), float_array(t, "mean_n", 3), float_array(t, "std_n", 3))
        for t in get(msg, "terms"))
    return StampedLinGP(stamp_from_header(msg), str(get(msg, "drone")), bool(get(msg, "valid")),
                        str(get(msg, "invalid_reason")), int(get(msg, "model_version")), terms)


def lingp_terms(neighbours: Sequence[str], lingps: Sequence[LinGP]) -> tuple[LinGPTerm, ...]:
    """Pair neighbour names with their single-neighbour LinGPs."""
    if len(neighbours) != len(lingps):
        raise DataError(f"lingp_terms: {len(neighbours)} neighbours but {len(lingps)} LinGPs")
    return tuple(LinGPTerm.from_lingp(n, g) for n, g in zip(neighbours, lingps))
