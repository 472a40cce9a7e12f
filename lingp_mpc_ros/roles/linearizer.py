"""The linearizer role: latest force model + current relative positions -> one LinGP per drone.

Runs on a fixed schedule of sim time (``rate_hz``, 10 Hz by default). An output is marked
invalid, with the reason, when there is no model yet, when the drone's own pose or a
neighbour's pose is missing or older than ``pose_max_age_s``, or when the model has no
component for a (receiver type, source type) pair. Each neighbour inside
``interaction_radius_m`` is linearized separately with its pair's GP (one term each), so the
MPC predicts each neighbour along its own path and folds the unpredicted ones into c.
"""

from __future__ import annotations

from typing import Mapping, Optional, Protocol, Sequence, Union

import numpy as np

from lingp_mpc_ros.roles.fly_params import LinearizerParams
from lingp_mpc_ros.errors import LingpError
from lingp_mpc_ros.gp.lingp import linearize
from lingp_mpc_ros.gp.model import FastPredictor, GPModel
from lingp_mpc_ros.interfaces.lingp_msgs import LinGPTerm, StampedLinGP


#: Type name of a drone the linearizer has no type for (the force model's wildcard).
ANY_TYPE = "*"


class PairForceModel(Protocol):
    """What the linearizer needs of a swarm force model: one GP per (receiver, source) type pair."""

    model_version: int

    def component(self, receiver_type: str, source_type: str) -> GPModel: ...


class _EveryPair:
    """A single GPModel as the force model of every type pair."""

    def __init__(self, model: GPModel) -> None:
        self.model = model
        self.model_version = model.model_version

    def component(self, receiver_type: str, source_type: str) -> GPModel:
        return self.model


class LinearizerCore:
    """Holds the latest model and poses; :meth:`tick` produces the due linearizations.

    Parameters
    ----------
    params
        Rate, pose age limit, interaction radius.
    vehicle_types
        Drone id -> vehicle type name, to pick each pair's GP; drones not in it are of type
        ``"*"`` (None: every drone is).
    """

    def __init__(self, params: LinearizerParams | None = None,
                 vehicle_types: Mapping[str, str] | None = None) -> None:
        self.params = params or LinearizerParams()
        self.vehicle_types = dict(vehicle_types or {})
        self.model: Union[PairForceModel, GPModel, None] = None
        self._pairs: Optional[PairForceModel] = None
        self._predictors: dict[int, FastPredictor] = {}
        self._poses: dict[str, tuple[float, np.ndarray]] = {}
        self._next_tick_s: Optional[float] = None
        self._period_s = 1.0 / self.params.rate_hz

    def set_model(self, model: Union[PairForceModel, GPModel]) -> None:
        """Replace the model (on every ``/gp/model``): a swarm force model, or one GP for every pair."""
        self.model = model
        self._pairs = _EveryPair(model) if isinstance(model, GPModel) else model
        self._predictors = {}

    def _predictor(self, component: GPModel) -> FastPredictor:
        # Keyed by identity: a model's components are fixed objects until the next set_model.
        key = id(component)
        if key not in self._predictors:
            self._predictors[key] = component.fast_predictor()
        return self._predictors[key]

    def update_pose(self, drone: str, t_s: float, position_m: np.ndarray) -> None:
        """Latest measured position (m, world) of ``drone``, stamped at sim time ``t_s``."""
        self._poses[drone] = (float(t_s), np.asarray(position_m, dtype=float))

    def due(self, t_s: float) -> bool:
        """True once per period of sim time (the first call is due); advances the schedule."""
        if self._next_tick_s is None:
            self._next_tick_s = float(t_s)
        # Tolerance: float sim time must not skip a tick at an exact multiple of the period.
        if t_s + 1e-9 >= self._next_tick_s:
            while self._next_tick_s <= t_s + 1e-9:
                self._next_tick_s += self._period_s
            return True
        return False

    def _pose(self, t_s: float, drone: str) -> tuple[Optional[np.ndarray], str]:
        if drone not in self._poses:
            return None, f"no pose of {drone}"
        t_pose, p = self._poses[drone]
        age = t_s - t_pose
        if age > self.params.pose_max_age_s:
            return None, f"pose of {drone} is {age:.3f} s old (limit {self.params.pose_max_age_s} s)"
        if not np.all(np.isfinite(p)):
            return None, f"pose of {drone} is not finite"
        return p, ""

    def linearize(self, t_s: float, drone: str, neighbours: Sequence[str]) -> StampedLinGP:
        """The LinGP of ``drone`` against ``neighbours`` at sim time ``t_s``: one term per neighbour in range."""
        if self.model is None:
            return StampedLinGP.invalid(t_s, drone, "no GP model yet")
        version = int(self.model.model_version)
        p_self, why = self._pose(t_s, drone)
        if p_self is None:
            return StampedLinGP.invalid(t_s, drone, why, version)
        terms = []
        for nb in neighbours:
            p_nb, why = self._pose(t_s, nb)
            if p_nb is None:
                return StampedLinGP.invalid(t_s, drone, why, version)
            d0 = p_nb - p_self
            if np.linalg.norm(d0) > self.params.interaction_radius_m:
                continue
            try:
                gp = self._pairs.component(self.vehicle_types.get(drone, ANY_TYPE), self.vehicle_types.get(nb, ANY_TYPE))
            except LingpError as exc:
                return StampedLinGP.invalid(t_s, drone, f"no force model for {drone} <- {nb}: {exc}", version)
            terms.append(LinGPTerm.from_lingp(nb, linearize(gp, d0, self._predictor(gp))))
        return StampedLinGP(float(t_s), drone, True, "", version, tuple(terms))

    def tick(self, t_s: float, drones: Sequence[str]) -> list[StampedLinGP]:
        """If due, one LinGP per drone in ``drones`` (each against all the others); else []."""
        if not self.due(t_s):
            return []
        return [self.linearize(t_s, d, [n for n in drones if n != d]) for d in drones]
