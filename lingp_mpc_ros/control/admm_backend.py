"""ADMM with a cached infinite-horizon Riccati factorization (TinyMPC's scheme).

Splitting: the dynamics-constrained quadratic problem is the primal block; slacks z (inputs),
v (roll/pitch) and h (positions) carry the box and half-space constraints; scaled duals y.
With fixed penalties the primal block has constant weights (Q + diag(rho_x), R + rho_u I), whose
infinite-horizon Riccati solution K, P and the cached C1 = (R + B^T P B)^-1, C2 = (A - B K)^T
are computed once. Each iteration only runs the LINEAR backward pass for the affine terms::

    p'_k = p_{k+1} + P w_k
    d_k  = C1 (B^T p'_k + r_k)
    p_k  = q_k - K^T r_k + C2 p'_k

and the forward rollout u_k = -K x_k - d_k, x_{k+1} = A x_k + B u_k + w_k. The disturbance
w_k = G (D d_k + c) only appears in this linear pass, so a new LinGP (D, c) costs nothing extra.

Both passes are linear in their inputs, so they are applied once to a batch of unit vectors
at construction: the resulting matrices are exactly these passes, and an iteration becomes
one small matrix-vector product plus vectorized projections and dual updates.

K neighbours: there is still ONE position slack h_k per step, constrained to the intersection
of the K collision half-spaces {h : n_jk^T h >= b_jk for all j}, and the slack update is the
exact Euclidean projection onto that polyhedron (:func:`project_on_halfspaces`). The augmented
term rho_p / 2 |p_k - h_k + y_k|^2 therefore has one copy per step whatever K is, so the primal
block's weights (Q + diag(rho_x), R + rho_u I), its Riccati solution and the precomputed maps
above do not depend on K and stay exact. (One slack per neighbour instead would add K copies
of that term, i.e. a K rho_p position weight: a new factorization for every K, or penalties
rho_p / K per copy, which dilute the constraint and slow convergence as K grows.) ADMM needs
only that the slack step is the projection onto a closed convex set, which the intersection is.
"""

from __future__ import annotations

import functools
import itertools
import time
from collections.abc import Callable

import numpy as np

from lingp_mpc_ros.control.problem import POS_IDX, TILT_IDX, MpcProblem, StepData
from lingp_mpc_ros.control.result import QpResult
from lingp_mpc_ros.control.riccati import InfiniteHorizonLqr
from lingp_mpc_ros.model.dynamics import NU, NX


def backward_pass(
    lqr: InfiniteHorizonLqr, b: np.ndarray, q_lin: np.ndarray, r_lin: np.ndarray, w: np.ndarray
) -> np.ndarray:
    """Linear backward pass for the feedforward terms.

    Parameters
    ----------
    lqr
        Cached K, P, C1, C2.
    b
        Input matrix (12, 4).
    q_lin
        Linear state cost terms q_0..q_N, (N+1, 12, batch) (q_0 is unused).
    r_lin
        Linear input cost terms r_0..r_{N-1}, (N, 4, batch).
    w
        Affine disturbance w_0..w_{N-1}, (N, 12, batch).

    Returns
    -------
    numpy.ndarray
        Feedforward d_0..d_{N-1}, (N, 4, batch).
    """
    n = r_lin.shape[0]
    d = np.empty_like(r_lin)
    p_next = q_lin[n]
    for k in range(n - 1, -1, -1):
        p_aff = p_next + lqr.p @ w[k]
        d[k] = lqr.c1 @ (b.T @ p_aff + r_lin[k])
        p_next = q_lin[k] - lqr.k.T @ r_lin[k] + lqr.c2 @ p_aff
    return d


def forward_pass(
    lqr: InfiniteHorizonLqr, a: np.ndarray, b: np.ndarray, x0: np.ndarray, d: np.ndarray, w: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rollout u_k = -K x_k - d_k, x_{k+1} = A x_k + B u_k + w_k; returns (x (N+1, 12, batch), u (N, 4, batch))."""
    n = d.shape[0]
    x = np.empty((n + 1,) + x0.shape)
    u = np.empty_like(d)
    x[0] = x0
    for k in range(n):
        u[k] = -lqr.k @ x[k] - d[k]
        x[k + 1] = a @ x[k] + b @ u[k] + w[k]
    return x, u


def project_on_halfspaces(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Euclidean projection of each point onto the intersection of its half-spaces.

    Parameters
    ----------
    points
        (M, 3) points t_m.
    normals, offsets
        (M, K, 3) unit normals n_mj and (M, K) offsets b_mj of {h : n_mj^T h >= b_mj}; an
        offset of -inf disables a half-space.

    Returns
    -------
    numpy.ndarray
        (M, 3) argmin |h - t_m| over the intersection. If it is empty, the point moved onto its
        most violated half-space is returned (the ADMM then cannot converge and says so).

    Notes
    -----
    A point violating at most one half-space, and satisfying the others after the move along that
    normal, is projected in closed form (the only case for K <= 1 and the usual one for any K).
    The others are solved through the KKT conditions h = t + sum_{j in A} l_j n_j, l >= 0,
    n_j^T h = b_j on the active set A and feasibility elsewhere, checked (batched over the points)
    for the linearly independent subsets A of at most 3 half-spaces: in R^3 an optimal multiplier
    vector supported on such a subset exists, and the projection is unique, so the first subset
    that passes is the answer.
    """
    k_nb = normals.shape[1]
    if k_nb == 0:
        return points.copy()
    violation = np.maximum(offsets - np.einsum("mki,mi->mk", normals, points), 0.0)
    if k_nb == 1:
        return points + violation * normals[:, 0]
    rows = np.arange(points.shape[0])
    worst = np.argmax(violation, axis=1)
    out = points + violation[rows, worst][:, None] * normals[rows, worst]
    todo = np.nonzero(np.any(np.einsum("mki,mi->mk", normals, out) < offsets - _FEASIBLE_TOL, axis=1))[0]
    if todo.size:
        out[todo] = _project_by_active_sets(points[todo], normals[todo], offsets[todo], out[todo])
    return out


#: Feasibility and sign tolerance of the active-set projection (m): far below the ADMM's 1e-4.
_FEASIBLE_TOL = 1e-12


@functools.lru_cache(maxsize=None)
def _active_set_masks(k_nb: int) -> np.ndarray:
    """(S, K) bool: the subsets of at most 3 of K half-spaces, smallest first."""
    subsets = [c for size in (1, 2, 3) for c in itertools.combinations(range(k_nb), size)]
    masks = np.zeros((len(subsets), k_nb), dtype=bool)
    for i, c in enumerate(subsets):
        masks[i, list(c)] = True
    return masks


def _project_by_active_sets(t: np.ndarray, normals: np.ndarray, offsets: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """The active-set enumeration of :func:`project_on_halfspaces` for points (R, 3), every
    subset of every point in one batched solve (R S systems of size K)."""
    masks = _active_set_masks(normals.shape[1]).astype(float)  # (S, K)
    live = np.isfinite(offsets)
    b = np.where(live, offsets, 0.0)
    gram = np.einsum("rki,rli->rkl", normals, normals)
    # Restricted to the subset, identity elsewhere: det = det of the subset's Gram matrix.
    sel = masks[None, :, :, None] * masks[None, :, None, :]
    eye = np.eye(normals.shape[1])
    g_sub = sel * gram[:, None] + (1.0 - masks[None, :, :, None]) * eye
    rhs = masks[None] * (b - np.einsum("rki,ri->rk", normals, t))[:, None]
    # Unit normals: det in [0, 1], ~0 for dependent ones (a smaller subset covers those).
    independent = np.linalg.det(g_sub) > 1e-9
    g_sub[~independent] = eye
    lam = np.linalg.solve(g_sub, rhs[..., None])[..., 0]  # (R, S, K), zero off the subset
    h = t[:, None] + np.einsum("rsk,rki->rsi", lam, normals)
    feasible = np.all(np.einsum("rki,rsi->rsk", normals, h) >= offsets[:, None] - _FEASIBLE_TOL, axis=2)
    members_live = np.all(live[:, None] | (masks[None] == 0.0), axis=2)
    valid = independent & feasible & members_live & np.all(lam >= -_FEASIBLE_TOL, axis=2)
    first = np.argmax(valid, axis=1)
    found = valid[np.arange(t.shape[0]), first]
    out = fallback.copy()
    out[found] = h[np.nonzero(found)[0], first[found]]
    return out


class AdmmBackend:
    """TinyMPC-style ADMM on the problem of :class:`MpcProblem` with box and half-space slacks."""

    def __init__(self, problem: MpcProblem) -> None:
        self.problem = problem
        self.settings = problem.params.admm
        self.rho = self.settings.rho
        self.lqr = problem.admm_lqr
        n = problem.horizon
        self._n = n
        self._n_box = NU * n + 2 * n
        self._n_slack = self._n_box + 3 * n
        self._fixed_map, self._slack_map = self._build_maps()
        self._rho_vec = np.concatenate(
            [np.full(NU * n, self.settings.rho), np.full(2 * n, self.settings.rho_tilt), np.full(3 * n, self.settings.rho_position)]
        )
        # Box bounds over the whole slack vector, +-inf on the positions: one clamp of the vector
        # (exact: max(v, -inf) = v) instead of a copy and a clamp of its box part.
        self._lo = np.concatenate([np.full(NU * n, problem.u_lo), np.full(2 * n, -problem.tilt_max_rad), np.full(3 * n, -np.inf)])
        self._hi = np.concatenate([np.full(NU * n, problem.u_hi), np.full(2 * n, problem.tilt_max_rad), np.full(3 * n, np.inf)])
        self._shift_idx = self._build_shift_index()
        # Prediction x_1..x_N = [Sx | Sw | Su] [x0; w; u] as one product per solve.
        self._pred_map = np.ascontiguousarray(np.hstack([problem.sx, problem.sw, problem.su]))
        self._theta = np.empty(self._fixed_map.shape[1])
        # One-neighbour projection: row k of the block holds step k's normal at columns 3k..3k+2.
        self._normal_block = np.zeros((n, 3 * n))
        self._normal_block_idx = (np.arange(n)[:, None] * (3 * n + 3) + np.arange(3)).ravel()
        self._pred_in = np.empty(self._pred_map.shape[1])
        self.reset()

    def reset(self) -> None:
        """Forget the warm start (slacks and duals to zero)."""
        self._slack: np.ndarray | None = None
        self._dual: np.ndarray | None = None

    def _build_shift_index(self) -> np.ndarray:
        """Gather index of the warm start shifted by one step (last step repeated), per slack block."""
        n = self._n
        idx, start = [], 0
        for width in (NU, 2, 3):
            rows = np.minimum(np.arange(n) + 1, n - 1)
            idx.append(start + (rows[:, None] * width + np.arange(width)).ravel())
            start += n * width
        return np.concatenate(idx)

    def _build_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """Apply the Riccati passes to unit inputs: constrained outputs = F theta + L (slack - dual).

        theta = [x0 (12), x_ref_1..N (12N), u_ref (4N), w (12N)]; the slack vector is laid out as
        [inputs (N, 4), roll/pitch (N, 2), positions (N, 3)], time-major; so are the outputs.
        """
        p, n, rho = self.problem, self._n, self.rho
        rho_x = p.rho_state[None, :, None]
        sizes = [NX, NX * n, NU * n, NX * n, NU * n, 2 * n, 3 * n]
        offsets = np.concatenate([[0], np.cumsum(sizes)])
        batch = int(offsets[-1])
        eye = np.eye(batch)
        x0 = eye[offsets[0] : offsets[1]]
        x_ref = np.zeros((n + 1, NX, batch))
        x_ref[1:] = eye[offsets[1] : offsets[2]].reshape(n, NX, batch)
        u_ref = eye[offsets[2] : offsets[3]].reshape(n, NU, batch)
        w = eye[offsets[3] : offsets[4]].reshape(n, NX, batch)
        s_u = eye[offsets[4] : offsets[5]].reshape(n, NU, batch)
        s_x = np.zeros((n + 1, NX, batch))
        s_x[1:, TILT_IDX] = eye[offsets[5] : offsets[6]].reshape(n, 2, batch)
        s_x[1:, POS_IDX] = eye[offsets[6] : offsets[7]].reshape(n, 3, batch)
        q_lin = -p.q_diag[None, :, None] * x_ref - rho_x * s_x
        q_lin[n] = -p.q_terminal @ x_ref[n] - rho_x[0] * s_x[n]
        r_lin = -p.r_diag[None, :, None] * u_ref - rho * s_u
        d = backward_pass(self.lqr, p.b, q_lin, r_lin, w)
        x, u = forward_pass(self.lqr, p.a, p.b, x0, d, w)
        out = np.concatenate(
            [u.reshape(NU * n, batch), x[1:, TILT_IDX].reshape(2 * n, batch), x[1:, POS_IDX].reshape(3 * n, batch)]
        )
        split = int(offsets[4])
        return np.ascontiguousarray(out[:, :split]), np.ascontiguousarray(out[:, split:])

    def _position_projection(self, step: StepData) -> Callable[[np.ndarray, np.ndarray], None] | None:
        """The slack step on the positions (None if no half-space is active): a function
        (target, new_slack) writing the projection of target's positions into new_slack.

        For one neighbour the closed form of :func:`project_on_halfspaces` runs on every step at
        once, the step's normals block-diagonally in a matrix made in the constructor (only its
        nonzeros are written here, so a function returned earlier is stale): an iteration costs
        one product, and the inactive steps (zero normal, offset -inf) come out unchanged. For
        several neighbours the general projection runs on the steps with an active half-space.
        """
        if not np.isfinite(step.offsets_m).any():
            return None
        nbx = self._n_box
        if step.normals.shape[1] != 1:
            rows = np.nonzero(np.isfinite(step.offsets_m).any(axis=1))[0]
            pos_idx = (nbx + 3 * rows[:, None] + np.arange(3)).ravel()
            normals, offsets = step.normals[rows], step.offsets_m[rows]

            def project_general(target: np.ndarray, new_slack: np.ndarray) -> None:
                new_slack[pos_idx] = project_on_halfspaces(target[pos_idx].reshape(-1, 3), normals, offsets).ravel()

            return project_general
        unit, offset = step.normals[:, 0], step.offsets_m[:, 0]
        block = self._normal_block
        block.flat[self._normal_block_idx] = unit.ravel()

        def project_one(target: np.ndarray, new_slack: np.ndarray) -> None:
            points = target[nbx:]
            violation = offset - block.dot(points)
            np.maximum(violation, 0.0, out=violation)
            np.add(points, (violation[:, None] * unit).ravel(), out=new_slack[nbx:])

        return project_one

    def solve(self, step: StepData, max_iter: int | None = None) -> QpResult:
        """Run ADMM for one step's data, warm-started from the previous solution shifted by one step.

        The hot path only does the iteration's arithmetic: maps, bounds, the shift index and the
        one-neighbour normal block are built once in the constructor; without an active
        half-space the position slack step is the identity and is skipped.
        """
        t0 = time.perf_counter()
        p, n = self.problem, self._n
        max_iter = self.settings.max_iter if max_iter is None else int(max_iter)
        theta = self._theta
        nx_ref = NX * n
        theta[:NX] = step.x0
        theta[NX : NX + nx_ref] = step.x_ref[1:].ravel()
        theta[NX + nx_ref : NX + nx_ref + NU * n] = step.u_ref.ravel()
        theta[NX + nx_ref + NU * n :] = step.w.ravel()
        base = self._fixed_map @ theta
        lo, hi, slack_map = self._lo, self._hi, self._slack_map
        if self._slack is None:
            slack = np.minimum(np.maximum(base, lo), hi)
            dual = np.zeros(self._n_slack)
        else:
            slack, dual = self._slack[self._shift_idx], self._dual[self._shift_idx]
        project = self._position_projection(step)
        eps_p, eps_d = self.settings.eps_primal, self.settings.eps_dual
        check_every = self.settings.check_every
        alpha = self.settings.alpha
        rho_vec = self._rho_vec
        prim = dual_res = float("inf")
        success = False
        it = 0
        for it in range(1, max_iter + 1):
            out = slack_map.dot(slack - dual)
            out += base
            # Over-relaxation (as in OSQP): mix the new primal with the old slack.
            relaxed = out if alpha == 1.0 else alpha * out + (1.0 - alpha) * slack
            target = relaxed + dual
            new_slack = np.maximum(target, lo)
            np.minimum(new_slack, hi, out=new_slack)
            if project is not None:
                project(target, new_slack)
            dual += relaxed
            dual -= new_slack
            if it % check_every == 0:
                prim = float(np.abs(out - new_slack).max())
                dual_res = float((rho_vec * np.abs(new_slack - slack)).max())
                slack = new_slack
                if prim <= eps_p and dual_res <= eps_d:
                    success = True
                    break
            else:
                slack = new_slack
        self._slack, self._dual = slack, dual
        u_n = slack[: NU * n].reshape(n, NU).copy()
        pred_in = self._pred_in
        pred_in[:NX] = step.x0
        pred_in[NX : NX + nx_ref] = step.w.ravel()
        pred_in[NX + nx_ref :] = slack[: NU * n]
        x_pred = np.empty((n + 1, NX))
        x_pred[0] = step.x0
        self._pred_map.dot(pred_in, out=x_pred[1:].reshape(-1))
        return QpResult(
            success=success,
            status="solved" if success else "max_iter_reached",
            iterations=it,
            solve_time_s=time.perf_counter() - t0,
            primal_residual=prim,
            dual_residual=dual_res,
            objective=p.objective(step, x_pred, u_n),
            u_n=u_n,
            x_pred=x_pred,
        )
