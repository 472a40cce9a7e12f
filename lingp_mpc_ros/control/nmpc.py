"""Nonlinear MPC baselines on the full quadrotor dynamics: MPC-LinGP and MPC-FullGP.

Method: direct multiple shooting with the RK4 step of the nonlinear 12-state model
(:mod:`.nmpc_dynamics`) per control period, solved by a Gauss-Newton SQP with full steps: each
iteration linearizes the dynamics (central finite differences, batched), the interaction force
(:mod:`.nmpc_force`, its Jacobian in the state) and the collision constraint
|p_k - nb_k| >= r_min (as the half-space through the iterate, as in the linear MPC) around the
current iterate and solves the resulting QP with OSQP (:mod:`.nmpc_qp`). The cost is the
linear MPC's (same Q, R, terminal weight, normalized input), so that near hover without a force
both controllers solve the same problem up to RK4 vs. exact discretization.

Iterations stop when the step and the defects are below ``sqp.tolerance`` or after
``sqp.max_iterations``; with ``sqp.real_time_iteration`` exactly ``max_iterations`` run per
control step, warm-started from the previous solution shifted by one step. There is no line
search: the SQP is only locally convergent, which the warm start makes adequate in closed loop.

Variants:

- ``"lingp"`` (MPC-LinGP): f_k = sum_j D_j (nb_jk - p_k) + c with the LinGP passed to :meth:`step`;
- ``"fullgp"`` (MPC-FullGP): f_k = sum_j mu_j(nb_jk - p_k) of the force model set by
  :meth:`set_force_model` (the ``lingp`` argument of :meth:`step` is ignored): one GP for every
  neighbour, or a swarm model whose (receiver type, source type) component mu_j is picked per
  neighbour from ``vehicle_types`` and the ``neighbour_names`` of :meth:`step`, as the
  linearizer picks it for the LinGP.

Both sum over the K neighbours of ``neighbour_positions`` (K, N+1, 3), with one collision
half-space per neighbour and step, as the linear MPC.
"""

from __future__ import annotations

import time
from typing import Mapping, Protocol, Sequence

import numpy as np

from lingp_mpc_ros.control.controller import ControlResult
from lingp_mpc_ros.control.mpc_params import MpcParams, load_mpc_params
from lingp_mpc_ros.control.nmpc_dynamics import BatchDynamics
from lingp_mpc_ros.control.nmpc_force import FullGpForce, HorizonForce, LinGpForce, NoForce
from lingp_mpc_ros.control.nmpc_params import NmpcParams, load_nmpc_params
from lingp_mpc_ros.control.nmpc_qp import MultipleShootingQp
from lingp_mpc_ros.control.problem import MpcProblem, StepData, checked_lingp, checked_step_inputs
from lingp_mpc_ros.control.reference import reference_states
from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.gp.model import GPModel
from lingp_mpc_ros.gp.set_kernel import ANY_TYPE
from lingp_mpc_ros.model.dynamics import NU, NX


class PairForceModel(Protocol):
    """A force model with one GP per (receiver type, source type), e.g.
    :class:`~lingp_mpc_ros.gp.swarm_model.SwarmForceModel`."""

    def component(self, receiver_type: str, source_type: str) -> GPModel: ...


class NonlinearMpcController:
    """MPC-LinGP / MPC-FullGP for one drone, with :class:`LinMpcController`'s step interface.

    Parameters
    ----------
    params
        Model, weights, horizon, constraints (default params/mpc.yaml, shared with LinMPC).
    nmpc_params
        SQP/OSQP settings and the variant (default params/nmpc.yaml).
    variant
        Overrides ``nmpc_params.variant`` ("lingp" or "fullgp").
    force_model
        The force model of the "fullgp" variant: one GP for every neighbour, or a
        :class:`PairForceModel` (None: nominal until :meth:`set_force_model`).
    horizon
        Overrides ``params.horizon``.
    drone
        This drone's name, looked up in ``vehicle_types`` for its receiver type.
    vehicle_types
        Drone name -> vehicle type (params/vehicles.yaml), to pick each neighbour's component of a
        :class:`PairForceModel`; a drone not in it is of the wildcard type ``"*"``.
    """

    def __init__(
        self,
        params: MpcParams | None = None,
        nmpc_params: NmpcParams | None = None,
        variant: str | None = None,
        force_model: GPModel | PairForceModel | None = None,
        horizon: int | None = None,
        drone: str = "",
        vehicle_types: Mapping[str, str] | None = None,
    ) -> None:
        self.params = load_mpc_params() if params is None else params
        self.nmpc_params = load_nmpc_params() if nmpc_params is None else nmpc_params
        self.variant = self.nmpc_params.variant if variant is None else variant
        if self.variant not in ("lingp", "fullgp"):
            raise ParameterError(f"variant = {self.variant!r}: expected 'lingp' or 'fullgp'")
        # The linear problem supplies the shared cost, bounds, half-spaces and the LQR fallback.
        self.problem = MpcProblem(self.params, horizon)
        p = self.problem
        self.dynamics = BatchDynamics(self.params.model, self.params.control_period_s, self.nmpc_params.sqp.fd_step)
        self.qp = MultipleShootingQp(
            p.horizon, p.q_diag, p.q_terminal, p.r_diag, p.u_lo, p.u_hi, p.tilt_max_rad, self.nmpc_params.osqp
        )
        self.force_model = force_model
        self.drone = drone
        self.vehicle_types = dict(vehicle_types or {})
        self.backend_name = f"nmpc-{self.variant}-sqp-osqp"
        self._guess: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def horizon(self) -> int:
        """Prediction horizon N (steps)."""
        return self.problem.horizon

    def set_force_model(self, model: GPModel | PairForceModel | None) -> None:
        """Replace the force model of the "fullgp" variant (e.g. after a refit)."""
        self.force_model = model

    def reset(self) -> None:
        """Forget the warm start."""
        self._guess = None

    def _force(self, lingp: tuple[np.ndarray, np.ndarray] | None, neighbour_names: Sequence[str] | None,
               k_nb: int) -> HorizonForce:
        if self.variant == "lingp":
            return NoForce() if lingp is None else LinGpForce(lingp[0], lingp[1])
        model = self.force_model
        if model is None or k_nb == 0:
            return NoForce()
        if isinstance(model, GPModel):
            return FullGpForce(model)
        if neighbour_names is None:
            neighbour_names = ("",) * k_nb  # unnamed: wildcard sources (a one-component model resolves)
        elif len(neighbour_names) != k_nb:
            raise ParameterError(f"neighbour_names = {list(neighbour_names)!r}: expected one name per neighbour "
                                 f"of neighbour_positions ({k_nb})")
        own = self.vehicle_types.get(self.drone, ANY_TYPE)
        return FullGpForce([model.component(own, self.vehicle_types.get(n, ANY_TYPE)) for n in neighbour_names])

    def _initial_guess(self, x0: np.ndarray, x_ref: np.ndarray, u_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._guess is None:
            xs = x_ref.copy()
            xs[0] = x0
            return xs, u_ref.copy()
        xs_prev, us_prev = self._guess
        last = self.dynamics.step(xs_prev[-1:], us_prev[-1:])[0]
        xs = np.vstack([x0, xs_prev[2:], last])
        us = np.vstack([us_prev[1:], us_prev[-1:]])
        return xs, us

    def _linearize(self, xs: np.ndarray, us: np.ndarray, force: HorizonForce, nb: np.ndarray | None):
        """F_k, A_k, B_k of x_{k+1} = F(x_k, u_k) + G f(p_k) at the iterate, k = 0..N-1."""
        f0, a, b = self.dynamics.linearize(xs[:-1], us)
        n = self.horizon
        f_n, jf = force.evaluate(xs[:-1, 0:3], None if nb is None else nb[:, :n])
        g = self.dynamics.force_matrix
        a[:, :, 0:3] += np.einsum("ij,kjl->kil", g, jf)
        return f0 + f_n @ g.T, a, b

    def step(
        self,
        t_s: float,
        x: np.ndarray,
        reference: np.ndarray,
        neighbour_positions: np.ndarray | None = None,
        lingp: tuple[np.ndarray, np.ndarray] | None = None,
        neighbour_names: Sequence[str] | None = None,
    ) -> ControlResult:
        """Compute the rotor command for the measured state ``x`` (arguments as LinMpcController.step).

        ``neighbour_names`` names the neighbours of ``neighbour_positions`` in order, for the
        "fullgp" variant with a :class:`PairForceModel` (None: every neighbour of type ``"*"``).

        ``iterations`` counts SQP iterations; ``primal_residual`` is the max-norm shooting defect
        of the returned trajectory under the nonlinear model and the force model;
        ``dual_residual`` the last QP's; ``solve_time_s`` the summed OSQP solve time.
        """
        t0 = time.perf_counter()
        n = self.horizon
        x0, nb = checked_step_inputs(x, neighbour_positions, n)
        x_ref, u_ref = reference_states(reference, n, self.params.model.gravity_mps2)
        k_nb = 0 if nb is None else nb.shape[0]
        force = self._force(checked_lingp(lingp, k_nb), neighbour_names, k_nb)
        sqp = self.nmpc_params.sqp
        xs, us = self._initial_guess(x0, x_ref, u_ref)
        qp_time, qp_ok, converged, status, dual = 0.0, True, False, "max_iterations", float("nan")
        iterations = 0
        usable = False
        for _ in range(sqp.max_iterations):
            f, a, b = self._linearize(xs, us, force, nb)
            defect = float(np.max(np.abs(f - xs[1:])))
            e = f - np.einsum("kij,kj->ki", a, xs[:-1]) - np.einsum("kij,kj->ki", b, us)
            # x_0 is fixed: its linearization enters the constant only (the QP adds A_0 x_0 back).
            e[0] = f[0] - b[0] @ us[0] - a[0] @ x0
            normals, offsets = self.problem.halfspaces(xs[1:, 0:3], nb)
            sol = self.qp.solve(x0, a, b, e, x_ref, u_ref, normals, offsets, np.concatenate([xs[1:].ravel(), us.ravel()]))
            iterations += 1
            qp_time += sol.solve_time_s
            dual = sol.dual_residual
            if not sol.usable:
                qp_ok = False
                status = f"qp_failed: {sol.status}"
                break
            usable = True
            qp_ok = qp_ok and sol.success
            x_new, u_new = self.qp.split(sol.z)
            step_norm = max(float(np.max(np.abs(x_new - xs[1:]))), float(np.max(np.abs(u_new - us))))
            xs = np.vstack([x0, x_new])
            us = u_new
            if not sqp.real_time_iteration and step_norm < sqp.tolerance and defect < sqp.tolerance:
                converged, status = True, "converged"
                break
        if sqp.real_time_iteration and usable and qp_ok:
            status = "rti"
        p = self.problem
        if usable:
            f_final, _, _ = self._linearize(xs, us, force, nb)
            primal = float(np.max(np.abs(f_final - xs[1:])))
            u_n0 = np.clip(us[0], p.u_lo, p.u_hi)
            self._guess = (xs, us)
            step_data = StepData(x0, x_ref, u_ref, np.zeros((n, NX)), *self.problem.halfspaces(xs[1:, 0:3], nb))
            objective = p.objective(step_data, xs, us)
        else:
            primal, objective = float("nan"), float("nan")
            u_n0 = np.clip(u_ref[0] - p.lqr.k @ (x0 - x_ref[0]), p.u_lo, p.u_hi)
            xs, us = np.full((n + 1, NX), np.nan), np.full((n, NU), np.nan)
            self._guess = None
        success = usable and qp_ok and (converged or sqp.real_time_iteration)
        return ControlResult(
            u_sq=p.u_hover_sq * (1.0 + u_n0),
            success=bool(success),
            status=status,
            iterations=iterations,
            solve_time_s=qp_time,
            step_time_s=time.perf_counter() - t0,
            fallback_used=not usable,
            backend=self.backend_name,
            primal_residual=primal,
            dual_residual=dual,
            objective=objective,
            predicted_states=xs,
            predicted_inputs_sq=p.u_hover_sq * (1.0 + us),
            t_s=float(t_s),
        )
