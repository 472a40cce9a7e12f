"""OSQP backend for the condensed MPC QP: built once, then only vectors (and, near a neighbour,
the collision rows' values) are updated, warm-started from the previous solution shifted."""

from __future__ import annotations

import time

import numpy as np
import osqp
import scipy.sparse as sparse

from lingp_mpc_ros.control.problem import POS_IDX, TILT_IDX, MpcProblem, StepData
from lingp_mpc_ros.control.result import QpResult
from lingp_mpc_ros.model.dynamics import NU, NX


def _shift_blocks(vec: np.ndarray, sizes: list[tuple[int, int]]) -> np.ndarray:
    """Shift each time-major block (steps, width) by one step, repeating the last step."""
    out = vec.copy()
    start = 0
    for steps, width in sizes:
        block = out[start : start + steps * width].reshape(steps, width)
        block[:-1] = block[1:].copy()
        start += steps * width
    return out


class OsqpBackend:
    """Condensed QP over U = [u_0..u_{N-1}] (normalized inputs) solved with OSQP.

    Rows of the constraint matrix: the input box (4N, identity), the tilt box (2N) and one
    collision row per step and neighbour slot (N K_cap, step-major), n_jk^T p_k >= b_jk, disabled
    with infinite bounds while inactive. The slot capacity K_cap starts at one (today's pair)
    and grows, with a new OSQP setup, the first time a step brings more neighbours: the solver
    then never carries rows for neighbours it has not seen, so a pair costs what it always did.
    """

    def __init__(self, problem: MpcProblem) -> None:
        self.problem = problem
        n = problem.horizon
        su = problem.su
        self._hessian = sparse.triu(sparse.csc_matrix(su.T @ problem.qbar @ su + np.diag(problem.rbar_diag)), format="csc")
        self._grad_map = su.T @ problem.qbar  # q = grad_map (X_free - X_ref) - R U_ref
        rows_tilt = np.concatenate([(k * NX + TILT_IDX) for k in range(n)])
        self._su_tilt = su[rows_tilt]
        self._su_pos = su[np.concatenate([(k * NX + POS_IDX) for k in range(n)])].reshape(n, 3, NU * n)
        self._n_box = NU * n + 2 * n
        self.collision_matrix_updates = 0
        self._setup(1)

    def _setup(self, slots: int) -> None:
        """(Re)build the OSQP problem with ``slots`` collision rows per step (forgets the warm start)."""
        p, n = self.problem, self.problem.horizon
        self.slots = int(slots)
        pos_pattern = np.repeat(np.any(np.abs(self._su_pos) > 0.0, axis=1), self.slots, axis=0)
        generic = np.repeat(np.einsum("kic,i->kc", self._su_pos, np.ones(3) / np.sqrt(3.0)), self.slots, axis=0)
        dense = np.vstack([np.eye(NU * n), self._su_tilt, generic])
        pattern = np.vstack([np.eye(NU * n, dtype=bool), np.abs(self._su_tilt) > 0.0, pos_pattern])
        rows, cols = np.nonzero(pattern.T)  # column-major order = CSC order
        a_csc = sparse.csc_matrix((dense[cols, rows], (cols, rows)), shape=dense.shape)
        a_csc.sort_indices()
        # Positions of the collision rows' entries in the CSC data array, with their step and slot.
        row_of_entry = a_csc.indices
        col_of_entry = np.repeat(np.arange(a_csc.shape[1]), np.diff(a_csc.indptr))
        self._coll_idx = np.nonzero(row_of_entry >= self._n_box)[0]
        coll_row = row_of_entry[self._coll_idx] - self._n_box
        self._coll_step, self._coll_slot = coll_row // self.slots, coll_row % self.slots
        self._coll_col = col_of_entry[self._coll_idx]
        self._a_data = a_csc.data.copy()
        self._normals = np.full((n, self.slots, 3), np.nan)
        n_coll = n * self.slots
        self._l = np.concatenate([np.full(NU * n, p.u_lo), np.full(2 * n, -p.tilt_max_rad), np.full(n_coll, -np.inf)])
        self._u = np.concatenate([np.full(NU * n, p.u_hi), np.full(2 * n, p.tilt_max_rad), np.full(n_coll, np.inf)])
        s = p.params.osqp
        self._solver = osqp.OSQP()
        self._solver.setup(
            self._hessian,
            np.zeros(NU * n),
            a_csc,
            self._l.copy(),
            self._u.copy(),
            verbose=False,
            warm_starting=True,
            eps_abs=s.eps_abs,
            eps_rel=s.eps_rel,
            max_iter=s.max_iter,
            rho=s.rho,
            sigma=s.sigma,
            alpha=s.alpha,
            adaptive_rho=s.adaptive_rho,
            check_termination=s.check_termination,
            polishing=s.polishing,
        )
        self._shift_sizes_x = [(n, NU)]
        self._shift_sizes_y = [(n, NU), (n, 2), (n, self.slots)]
        self.reset()

    def reset(self) -> None:
        """Forget the warm start."""
        self._last_x = None
        self._last_y = None

    def solve(self, step: StepData) -> QpResult:
        """Solve the QP for one step's data."""
        t0 = time.perf_counter()
        p, n = self.problem, self.problem.horizon
        k_nb = step.offsets_m.shape[1]
        if k_nb > self.slots:
            self._setup(k_nb)
        x_free = p.free_response(step)
        q = self._grad_map @ (x_free - step.x_ref[1:]).ravel() - p.rbar_diag * step.u_ref.ravel()
        tilt_free = x_free[:, TILT_IDX].ravel()
        lo, hi = self._l.copy(), self._u.copy()
        nb = NU * n
        lo[nb : nb + 2 * n] -= tilt_free
        hi[nb : nb + 2 * n] -= tilt_free
        active = np.zeros((n, self.slots), dtype=bool)
        active[:, :k_nb] = step.collision_active
        if np.any(active):
            normals = np.zeros((n, self.slots, 3))
            normals[:, :k_nb] = step.normals
            offsets = np.full((n, self.slots), -np.inf)
            offsets[:, :k_nb] = step.offsets_m
            pos_free = np.broadcast_to(x_free[:, None, POS_IDX], normals.shape)
            lo_coll = lo[self._n_box :].reshape(n, self.slots)
            lo_coll[active] = offsets[active] - np.sum(normals[active] * pos_free[active], axis=1)
            moved = active & np.any(normals != self._normals, axis=2)
            if np.any(moved):
                self._normals[moved] = normals[moved]
                values = np.einsum("ec,ec->e", self._normals[self._coll_step, self._coll_slot],
                                   self._su_pos[self._coll_step, :, self._coll_col])
                self._a_data[self._coll_idx] = np.nan_to_num(values)
                self._solver.update(Ax=self._a_data)
                self.collision_matrix_updates += 1
        self._solver.update(q=q, l=lo, u=hi)
        if self._last_x is not None:
            self._solver.warm_start(
                x=_shift_blocks(self._last_x, self._shift_sizes_x), y=_shift_blocks(self._last_y, self._shift_sizes_y)
            )
        # Unsolved statuses come back in res.info and are handled below (fallbacks), not raised;
        # passing it explicitly keeps this when osqp's default turns to True.
        res = self._solver.solve(raise_error=False)
        status = str(res.info.status)
        success = int(res.info.status_val) == int(osqp.SolverStatus.OSQP_SOLVED)
        u_flat = np.asarray(res.x, dtype=float)
        # Infeasibility certificates come back in res.x as well: only keep real (maybe inaccurate) solutions.
        usable = "infeasible" not in status and "non_cvx" not in status
        if usable and u_flat.shape == (nb,) and np.all(np.isfinite(u_flat)):
            self._last_x = u_flat.copy()
            self._last_y = np.asarray(res.y, dtype=float).copy()
            u_n = u_flat.reshape(n, NU)
            x_pred = p.rollout(step, u_n)
            objective = p.objective(step, x_pred, u_n)
        else:
            self.reset()
            u_n = np.full((n, NU), np.nan)
            x_pred = np.full((n + 1, NX), np.nan)
            objective = float("nan")
        return QpResult(
            success=success,
            status=status,
            iterations=int(res.info.iter),
            solve_time_s=time.perf_counter() - t0,
            primal_residual=float(res.info.prim_res),
            dual_residual=float(res.info.dual_res),
            objective=objective,
            u_n=u_n,
            x_pred=x_pred,
        )
