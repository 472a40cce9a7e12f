"""The controller object used by the closed loop and the ROS node."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from lingp_mpc_ros.control.admm_backend import AdmmBackend
from lingp_mpc_ros.control.mpc_params import MpcParams, load_mpc_params
from lingp_mpc_ros.control.osqp_backend import OsqpBackend
from lingp_mpc_ros.control.problem import MpcProblem, StepData, checked_step_inputs
from lingp_mpc_ros.control.reference import reference_states
from lingp_mpc_ros.control.result import QpResult
from lingp_mpc_ros.errors import ParameterError


@dataclasses.dataclass(frozen=True)
class ControlResult:
    """One control step's output.

    Attributes
    ----------
    u_sq
        Command, squared rotor speeds (4,) ((rad/s)^2), within the rotor-speed limits.
    success
        The QP solver met its tolerances.
    status
        Solver status text.
    iterations
        Solver iterations.
    solve_time_s
        Wall time of the backend call (s).
    step_time_s
        Wall time of the whole step, LinGP affine terms and half-spaces included (s).
    fallback_used
        True if the command came from the clamped LQR instead of the QP.
    backend
        "admm" or "osqp".
    primal_residual, dual_residual, objective
        As reported in :class:`~lingp_mpc_ros.control.result.QpResult`.
    predicted_states
        Linear-model prediction x_0..x_N (N+1, 12) (NaN if the solver gave nothing usable).
    predicted_inputs_sq
        Predicted squared rotor speeds (N, 4) ((rad/s)^2).
    t_s
        Time stamp passed to :meth:`LinMpcController.step` (s).
    """

    u_sq: np.ndarray
    success: bool
    status: str
    iterations: int
    solve_time_s: float
    step_time_s: float
    fallback_used: bool
    backend: str
    primal_residual: float
    dual_residual: float
    objective: float
    predicted_states: np.ndarray
    predicted_inputs_sq: np.ndarray
    t_s: float


class LinMpcController:
    """LinMPC(-LinGP) for one drone and K >= 0 neighbours: nominal when ``lingp`` is None.

    Parameters
    ----------
    params
        MPC parameters; default: params/mpc.yaml.
    backend
        Overrides ``params.backend`` ("admm" or "osqp").
    horizon
        Overrides ``params.horizon``.
    """

    def __init__(self, params: MpcParams | None = None, backend: str | None = None, horizon: int | None = None) -> None:
        self.params = load_mpc_params() if params is None else params
        self.backend_name = self.params.backend if backend is None else backend
        self.problem = MpcProblem(self.params, horizon)
        if self.backend_name == "admm":
            self.backend: AdmmBackend | OsqpBackend = AdmmBackend(self.problem)
        elif self.backend_name == "osqp":
            self.backend = OsqpBackend(self.problem)
        else:
            raise ParameterError(f"backend = {self.backend_name!r}: expected 'admm' or 'osqp'")
        self._last_pred: np.ndarray | None = None

    @property
    def horizon(self) -> int:
        """Prediction horizon N (steps)."""
        return self.problem.horizon

    def reset(self) -> None:
        """Forget warm starts and the previous prediction."""
        self.backend.reset()
        self._last_pred = None

    def build_step(
        self,
        x: np.ndarray,
        reference: np.ndarray,
        neighbour_positions: np.ndarray | None = None,
        lingp: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> StepData:
        """Assemble the per-step QP data (exposed for tests and benchmarks)."""
        n = self.horizon
        x0, nb = checked_step_inputs(x, neighbour_positions, n)
        x_ref, u_ref = reference_states(reference, n, self.params.model.gravity_mps2)
        w = self.problem.disturbance_terms(lingp, x0, x_ref, nb)
        if self._last_pred is not None:
            predicted = np.concatenate((self._last_pred[2:, 0:3], self._last_pred[-1:, 0:3]))
        else:
            predicted = x_ref[1:, 0:3]
        normals, offsets = self.problem.halfspaces(predicted, nb)
        return StepData(x0=x0, x_ref=x_ref, u_ref=u_ref, w=w, normals=normals, offsets_m=offsets)

    def lqr_input(self, step: StepData) -> np.ndarray:
        """Clamped infinite-horizon LQR on the stage cost: the fallback, normalized input (4,)."""
        u_n = step.u_ref[0] - self.problem.lqr.k @ (step.x0 - step.x_ref[0])
        return np.clip(u_n, self.problem.u_lo, self.problem.u_hi)

    def step(
        self,
        t_s: float,
        x: np.ndarray,
        reference: np.ndarray,
        neighbour_positions: np.ndarray | None = None,
        lingp: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> ControlResult:
        """Compute the rotor command for the measured state ``x``.

        Parameters
        ----------
        t_s
            Time stamp (s), recorded in the result.
        x
            State [p, rpy, v, omega] (12,), frames per docs/CONVENTIONS.md.
        reference
            (N+1, 6 | 9 | 12) reference over the horizon, see :func:`reference_states`.
        neighbour_positions
            The K neighbours' predicted positions (K, N+1, 3) (m, world), row 0 = now, or
            (N+1, 3) for one neighbour; None if alone. One collision half-space per neighbour.
        lingp
            (D (K, 3, 3) N/m, c (3,) N): the LinGP force sum_j D_j d_j + c on this drone (world
            frame), d_j = p_neighbour_j - p_self, D_j aligned with ``neighbour_positions``
            (D (3, 3) for K = 1); None for nominal LinMPC. See
            :func:`~lingp_mpc_ros.control.problem.checked_lingp`.
        """
        t0 = time.perf_counter()
        data = self.build_step(x, reference, neighbour_positions, lingp)
        res: QpResult = self.backend.solve(data)
        accept = res.success or (
            self.params.fallback.accept_inaccurate and res.usable and "infeasible" not in res.status
        )
        p = self.problem
        if accept:
            u_n0 = np.clip(res.u_n[0], p.u_lo, p.u_hi)
            self._last_pred = res.x_pred
        else:
            u_n0 = self.lqr_input(data)
            self._last_pred = None
        return ControlResult(
            u_sq=p.u_hover_sq * (1.0 + u_n0),
            success=res.success,
            status=res.status,
            iterations=res.iterations,
            solve_time_s=res.solve_time_s,
            step_time_s=time.perf_counter() - t0,
            fallback_used=not accept,
            backend=self.backend_name,
            primal_residual=res.primal_residual,
            dual_residual=res.dual_residual,
            objective=res.objective,
            predicted_states=res.x_pred,
            predicted_inputs_sq=p.u_hover_sq * (1.0 + res.u_n),
            t_s=float(t_s),
        )
