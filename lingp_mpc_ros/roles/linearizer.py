"""The linearizer role: latest GP model + current relative positions -> one LinGP per drone.

Runs on a fixed schedule of sim time (``rate_hz``, 10 Hz by default). An output is marked
invalid, with the reason, when there is no model yet or when the drone's own pose or a
neighbour's pose is missing or older than ``pose_max_age_s``. Each neighbour inside
``interaction_radius_m`` is linearized separately (one term each), so the MPC can keep the
neighbour it predicts and fold the others into c.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from lingp_mpc_ros.roles.fly_params import LinearizerParams
from lingp_mpc_ros.gp.lingp import linearize
from lingp_mpc_ros.gp.model import FastPredictor, GPModel
from lingp_mpc_ros.interfaces.lingp_msgs import LinGPTerm, StampedLinGP


class LinearizerCore:
    """Holds the latest model and poses; :meth:`tick` produces the due linearizations."""

    def __init__(self, params: LinearizerParams | None = None) -> None:
        self.params = params or LinearizerParams()
        self.model: Optional[GPModel] = None
        self._predictor: Optional[FastPredictor] = None
        self._poses: dict[str, tuple[float, np.ndarray]] = {}
        self._next_tick_s: Optional[float] = None
        self._period_s = 1.0 / self.params.rate_hz

    def set_model(self, model: GPModel) -> None:
        """Replace the model (on every ``/gp/model``)."""
        self.model = model
        self._predictor = model.fast_predictor()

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
        """The LinGP of ``drone`` against ``neighbours`` at sim time ``t_s``."""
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
            terms.append(LinGPTerm.from_lingp(nb, linearize(self.model, d0, self._predictor)))
        return StampedLinGP(float(t_s), drone, True, "", version, tuple(terms))

    def tick(self, t_s: float, drones: Sequence[str]) -> list[StampedLinGP]:
        """If due, one LinGP per drone in ``drones`` (each against all the others); else []."""
        if not self.due(t_s):
            return []
        return [self.linearize(t_s, d, [n for n in drones if n != d]) for d in drones]
