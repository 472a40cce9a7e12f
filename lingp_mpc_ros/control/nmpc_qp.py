"""The multiple-shooting QP subproblem of the SQP, solved with OSQP.

Variables z = [x_1..x_N (12N), u_0..u_{N-1} (4N)] (states, normalized inputs u / u_hover - 1);
x_0 is the measured state. Rows, in order:

- dynamics (12N, equalities): x_{k+1} - A_k x_k - B_k u_k = e_k (k = 0: x_1 - B_0 u_0 = e_0);
- input box (4N): u_lo <= u_k <= u_hi;
- tilt box (2N): |roll_k|, |pitch_k| <= tilt_max, k = 1..N;
- collision half-spaces (N S): n_jk^T p_k >= b_jk, k = 1..N, neighbour slots j < S, step-major
  (infinite bounds while inactive).

The cost (Hessian) is fixed, so OSQP is set up once; per SQP iteration only q, l, u and the
values of A (A_k, B_k dense blocks and the half-space normals, on a fixed sparsity pattern)
change. A new A costs one KKT refactorization inside OSQP. The slot count S (constructor
``slots``) is the most neighbours a solve may bring; :meth:`solve` sets the problem up again
with more slots when a step brings more.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import osqp
import scipy.sparse as sparse

from lingp_mpc_ros.control.mpc_params import OsqpSettings
from lingp_mpc_ros.model.dynamics import NU, NX


@dataclasses.dataclass(frozen=True)
class QpSolution:
    """One QP subproblem's outcome: ``z`` (NaN if unusable), duals ``y``, OSQP's info."""

    success: bool
    usable: bool
    status: str
    iterations: int
    solve_time_s: float
    primal_residual: float
    dual_residual: float
    z: np.ndarray
    y: np.ndarray


class MultipleShootingQp:
    """Sparse multiple-shooting QP with a fixed pattern (see the module docstring).

    Parameters
    ----------
    horizon
        N.
    q_diag, q_terminal, r_diag
        Stage state weight diagonal (12,), terminal weight (12, 12), input weight diagonal (4,).
    u_lo, u_hi
        Normalized input bounds.
    tilt_max_rad
        Roll/pitch bound (rad).
    settings
        OSQP settings.
    slots
        Collision rows per step (neighbours), grown on demand.
    """

    def __init__(
        self,
        horizon: int,
        q_diag: np.ndarray,
        q_terminal: np.ndarray,
        r_diag: np.ndarray,
        u_lo: float,
        u_hi: float,
        tilt_max_rad: float,
        settings: OsqpSettings,
        slots: int = 1,
    ) -> None:
        n = self.horizon = int(horizon)
        self.n_x, self.n_z = NX * n, (NX + NU) * n
        self.q_diag, self.q_terminal, self.r_diag = np.asarray(q_diag), np.asarray(q_terminal), np.asarray(r_diag)
        blocks = [sparse.diags(self.q_diag)] * (n - 1) + [sparse.csc_matrix(self.q_terminal)] + [sparse.diags(self.r_diag)] * n
        self._hessian = sparse.triu(sparse.block_diag(blocks, format="csc"), format="csc")
        self._bounds = (float(u_lo), float(u_hi), float(tilt_max_rad))
        self._settings = settings
        self._setup(slots)

    def _setup(self, slots: int) -> None:
        n = self.horizon
        self.slots = int(slots)
        u_lo, u_hi, tilt = self._bounds
        self._build_pattern()
        n_coll = n * self.slots
        self._l0 = np.concatenate([np.zeros(self.n_x), np.full(NU * n, u_lo), np.full(2 * n, -tilt), np.full(n_coll, -np.inf)])
        self._u0 = np.concatenate([np.zeros(self.n_x), np.full(NU * n, u_hi), np.full(2 * n, tilt), np.full(n_coll, np.inf)])
        self._solver = osqp.OSQP()
        self._solver.setup(
            self._hessian, np.zeros(self.n_z),
            self._matrix(np.zeros((n, NX, NX)), np.zeros((n, NX, NU)), np.zeros((n, self.slots, 3))),
            self._l0.copy(), self._u0.copy(), verbose=False, warm_starting=True, **dataclasses.asdict(self._settings),
        )

    def _build_pattern(self) -> None:
        n, nx = self.horizon, self.n_x
        rows, cols, groups = [], [], {}

        def add(name, r, c):
            start = sum(len(x) for x in rows)
            rows.append(np.asarray(r).ravel())
            cols.append(np.asarray(c).ravel())
            groups[name] = slice(start, start + np.asarray(r).size)

        i = np.arange(NX)
        add("ident", np.arange(nx), np.arange(nx))
        k, ii, jj = np.meshgrid(np.arange(1, n), i, i, indexing="ij")
        add("a", k * NX + ii, (k - 1) * NX + jj)
        k, ii, jj = np.meshgrid(np.arange(n), i, np.arange(NU), indexing="ij")
        add("b", k * NX + ii, nx + k * NU + jj)
        add("u_box", nx + np.arange(NU * n), nx + np.arange(NU * n))
        k, t = np.meshgrid(np.arange(n), np.arange(2), indexing="ij")
        add("tilt", nx + NU * n + 2 * k + t, k * NX + 3 + t)
        k, j, c = np.meshgrid(np.arange(n), np.arange(self.slots), np.arange(3), indexing="ij")
        add("coll", nx + NU * n + 2 * n + k * self.slots + j, k * NX + c)
        rows_a, cols_a = np.concatenate(rows), np.concatenate(cols)
        self._shape = (nx + NU * n + 2 * n + self.slots * n, self.n_z)
        # Tag every entry with its position in our value list, so CSC order -> our order is known.
        tagged = sparse.csc_matrix((np.arange(1.0, rows_a.size + 1.0), (rows_a, cols_a)), shape=self._shape)
        tagged.sort_indices()
        self._perm = tagged.data.astype(int) - 1
        self._indices, self._indptr = tagged.indices.copy(), tagged.indptr.copy()
        self._groups = groups
        self._values = np.zeros(rows_a.size)
        self._values[groups["ident"]] = 1.0
        self._values[groups["u_box"]] = 1.0
        self._values[groups["tilt"]] = 1.0

    def _matrix(self, a: np.ndarray, b: np.ndarray, normals: np.ndarray) -> sparse.csc_matrix:
        return sparse.csc_matrix((self._fill(a, b, normals), self._indices, self._indptr), shape=self._shape)

    def _fill(self, a: np.ndarray, b: np.ndarray, normals: np.ndarray) -> np.ndarray:
        g = self._groups
        self._values[g["a"]] = -a[1:].ravel()
        self._values[g["b"]] = -b.ravel()
        self._values[g["coll"]] = normals.ravel()
        return self._values[self._perm]

    def solve(
        self,
        x0: np.ndarray,
        a: np.ndarray,
        b: np.ndarray,
        e: np.ndarray,
        x_ref: np.ndarray,
        u_ref: np.ndarray,
        normals: np.ndarray,
        offsets_m: np.ndarray,
        z_warm: np.ndarray | None = None,
    ) -> QpSolution:
        """Solve for x_{k+1} = A_k x_k + B_k u_k + e_k (A, B, e over k = 0..N-1), x_0 = ``x0``.

        ``x_ref`` (N+1, 12), ``u_ref`` (N, 4) references; ``normals`` (N, K, 3), ``offsets_m`` (N, K)
        half-spaces for steps 1..N and K neighbours (-inf offset: inactive).
        """
        n = self.horizon
        k_nb = offsets_m.shape[1]
        if k_nb > self.slots:
            self._setup(k_nb)
        normals_s = np.zeros((n, self.slots, 3))
        normals_s[:, :k_nb] = normals
        offsets_s = np.full((n, self.slots), -np.inf)
        offsets_s[:, :k_nb] = offsets_m
        rhs = e.copy()
        rhs[0] = rhs[0] + a[0] @ x0
        q_x = -(x_ref[1:] * self.q_diag)
        q_x[-1] = -(self.q_terminal @ x_ref[-1])
        q = np.concatenate([q_x.ravel(), -(u_ref * self.r_diag).ravel()])
        lo, hi = self._l0.copy(), self._u0.copy()
        lo[: self.n_x] = rhs.ravel()
        hi[: self.n_x] = rhs.ravel()
        active = np.isfinite(offsets_s)
        coll = self.n_x + NU * n + 2 * n
        lo[coll:] = offsets_s.ravel()
        self._solver.update(q=q, l=lo, u=hi, Ax=self._fill(a, b, np.where(active[..., None], normals_s, 0.0)))
        if z_warm is not None:
            self._solver.warm_start(x=z_warm)
        # Unsolved statuses come back in res.info and are handled below (fallbacks), not raised;
        # passing it explicitly keeps this when osqp's default turns to True.
        res = self._solver.solve(raise_error=False)
        status = str(res.info.status)
        z = np.asarray(res.x, dtype=float)
        usable = "infeasible" not in status and "non_cvx" not in status and z.shape == (self.n_z,) and bool(np.all(np.isfinite(z)))
        return QpSolution(
            success=int(res.info.status_val) == int(osqp.SolverStatus.OSQP_SOLVED),
            usable=usable,
            status=status,
            iterations=int(res.info.iter),
            solve_time_s=float(res.info.run_time),
            primal_residual=float(res.info.prim_res),
            dual_residual=float(res.info.dual_res),
            z=z if usable else np.full(self.n_z, np.nan),
            y=np.asarray(res.y, dtype=float),
        )

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """z -> (x_1..x_N (N, 12), u_0..u_{N-1} (N, 4))."""
        return z[: self.n_x].reshape(self.horizon, NX), z[self.n_x :].reshape(self.horizon, NU)
