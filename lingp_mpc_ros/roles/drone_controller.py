"""One drone's controller role: LinMPC(-LinGP) plus the checks a deployed controller needs.

Used by the in-process runner and (thinly wrapped) by the ``mpc_controller`` node:

- a LinGP older than ``lingp_max_age_s`` of sim time, invalid, or not received ->
  nominal MPC for this step and ``failsafe = FAILSAFE_NOMINAL_MPC`` (only in ``linmpc_lingp``);
- a non-finite state -> the hover command (level, thrust = nominal weight) and
  ``FAILSAFE_HOLD``: holding beats acting on garbage, and the simulator's own command
  timeout takes over if it persists;
- the QP failed and the controller used its clamped LQR -> ``FAILSAFE_LQR``.
"""

from __future__ import annotations

import dataclasses
from typing import Mapping, Optional, Sequence

import numpy as np

from lingp_mpc_ros.control import ControlResult, LinMpcController
from lingp_mpc_ros.control.nmpc import NonlinearMpcController
from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.roles.fly_params import ControllerParams
from lingp_mpc_ros.interfaces.lingp_msgs import StampedLinGP
from lingp_mpc_ros.interfaces.reference_msgs import ReferenceTrack
from lingp_mpc_ros.interfaces.status_msgs import (
    FAILSAFE_HOLD, FAILSAFE_LQR, FAILSAFE_NOMINAL_MPC, FAILSAFE_NONE, ControllerStatus,
)

CONTROLLERS = ("linmpc", "linmpc_lingp")


@dataclasses.dataclass(frozen=True)
class DroneStep:
    """A control step's output: ``u_sq`` (4,) squared rotor speeds ((rad/s)^2), its status, the MPC result."""

    u_sq: np.ndarray
    status: ControllerStatus
    result: Optional[ControlResult]


class DroneController:
    """LinMPC for one drone, LinGP-aware when ``controller == "linmpc_lingp"``.

    Parameters
    ----------
    drone
        This drone's name (e.g. ``"cf1"``).
    mpc
        The core controller (its params define the period, horizon and hover input).
    controller
        ``"linmpc"`` (never uses a LinGP) or ``"linmpc_lingp"``.
    params
        Age limits (s, sim time).
    """

    def __init__(self, drone: str, mpc: LinMpcController | NonlinearMpcController, controller: str, params: ControllerParams | None = None) -> None:
        if controller not in CONTROLLERS:
            raise ParameterError(f"controller = {controller!r}: expected one of {CONTROLLERS}")
        self.drone = drone
        self.mpc = mpc
        self.controller = controller
        self.params = params or ControllerParams()
        self.lingp: Optional[StampedLinGP] = None
        self._neighbour_pose: dict[str, tuple[float, np.ndarray]] = {}

    @property
    def hover_command_sq(self) -> np.ndarray:
        """(4,) hover input ((rad/s)^2) of the controller's model."""
        return np.full(4, self.mpc.problem.u_hover_sq)

    def set_lingp(self, lingp: StampedLinGP) -> None:
        """Latest ``/cfN/lingp`` for this drone (others are ignored)."""
        if lingp.drone == self.drone:
            self.lingp = lingp

    def set_neighbour_pose(self, neighbour: str, t_s: float, position_m: np.ndarray) -> None:
        """Latest measured position (m, world) of a neighbour at sim time ``t_s``."""
        self._neighbour_pose[neighbour] = (float(t_s), np.asarray(position_m, dtype=float))

    def _neighbour_prediction(self, t_s: float, neighbour: str,
                              neighbour_reference: Optional[ReferenceTrack]) -> Optional[np.ndarray]:
        """(N+1, 3) predicted path of one neighbour, or None without a fresh pose or a reference."""
        # Row 0 is the measured position; later rows follow the neighbour's planned motion.
        if neighbour_reference is None or neighbour not in self._neighbour_pose:
            return None
        t_pose, p_now = self._neighbour_pose[neighbour]
        if t_s - t_pose > self.params.pose_max_age_s or not np.all(np.isfinite(p_now)):
            return None
        ref = neighbour_reference.horizon(t_s, self.mpc.horizon, self.mpc.params.control_period_s)[:, 0:3]
        return ref - ref[0] + p_now

    def _lingp_for_step(self, t_s: float, have_neighbours: bool, predicted: Sequence[str]):
        """(lingp (D (K, 3, 3), c) or None, used, age_s, failsafe, message) for the K ``predicted`` neighbours."""
        if self.controller != "linmpc_lingp":
            age = -1.0 if self.lingp is None else t_s - self.lingp.t_s
            return None, False, age, FAILSAFE_NONE, ""
        if self.lingp is None:
            return None, False, -1.0, FAILSAFE_NOMINAL_MPC, "no LinGP received: nominal MPC"
        age = t_s - self.lingp.t_s
        if not self.lingp.valid:
            return None, False, age, FAILSAFE_NOMINAL_MPC, f"LinGP invalid ({self.lingp.invalid_reason}): nominal MPC"
        if age > self.params.lingp_max_age_s:
            return None, False, age, FAILSAFE_NOMINAL_MPC, (
                f"LinGP is {age:.3f} s old (limit {self.params.lingp_max_age_s} s): nominal MPC")
        if not have_neighbours:
            return None, False, age, FAILSAFE_NONE, ""
        # A neighbour without a predicted path cannot propagate its d_k: its force is held at d0 (in c).
        return self.lingp.affine_for_all(predicted), True, age, FAILSAFE_NONE, ""

    def step(self, t_s: float, x: np.ndarray, reference: ReferenceTrack,
             neighbours: Optional[Mapping[str, Optional[ReferenceTrack]]] = None) -> DroneStep:
        """Compute this drone's rotor command at sim time ``t_s`` from the measured state ``x`` (12,).

        ``neighbours`` maps each neighbour's name to its reference track (None if not received):
        a neighbour with a reference and a fresh pose gets a predicted path (its reference shifted
        to its measured position), its LinGP term along that path and a collision half-space; the
        LinGP terms of the others act as constants. None or empty: no neighbour.
        """
        x = np.asarray(x, dtype=float)
        ref = reference.horizon(t_s, self.mpc.horizon, self.mpc.params.control_period_s)
        if x.shape != (12,) or not np.all(np.isfinite(x)):
            status = ControllerStatus(t_s, self.drone, self.controller, np.full(3, np.nan), 0.0, 0, False,
                                      "not run", False, -1.0 if self.lingp is None else t_s - self.lingp.t_s,
                                      FAILSAFE_HOLD, "state not finite: holding the hover command")
            return DroneStep(self.hover_command_sq, status, None)
        paths = {}
        for name, track in (neighbours or {}).items():
            path = self._neighbour_prediction(t_s, name, track)
            if path is not None:
                paths[name] = path
        lingp, used, age, failsafe, message = self._lingp_for_step(t_s, bool(neighbours), list(paths))
        nb = np.stack(list(paths.values())) if paths else None
        if isinstance(self.mpc, NonlinearMpcController):
            # MPC-FullGP evaluates each neighbour's own type-pair GP: it needs to know who is who.
            res = self.mpc.step(t_s, x, ref, nb, lingp, neighbour_names=tuple(paths))
        else:
            res = self.mpc.step(t_s, x, ref, nb, lingp)
        if res.fallback_used:
            failsafe, message = FAILSAFE_LQR, f"QP failed ({res.status}): clamped LQR"
        status = ControllerStatus(t_s, self.drone, self.controller, x[0:3] - ref[0, 0:3], res.solve_time_s,
                                  res.iterations, res.success, res.status, used, age, failsafe, message)
        return DroneStep(res.u_sq, status, res)
