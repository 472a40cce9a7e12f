"""The MPC problem shared by both backends: model, weights, bounds and per-step affine data.

Coordinates: deviations around hover. Positions are absolute (the linear model is
translation invariant), attitudes and rates are absolute (hover is level, yaw 0), and the
input is normalized, u_n = u_sq / u_hover - 1 (dimensionless), so that input and state live
on comparable scales for the QP solvers.

The problem over the horizon N is::

    min  1/2 sum_{k=1}^{N-1} |x_k - r_k|_Q^2 + 1/2 |x_N - r_N|_{Q_N}^2 + 1/2 sum_{k=0}^{N-1} |u_k - s_k|_R^2
    s.t. x_{k+1} = A x_k + B u_k + w_k,     w_k = G (sum_j D_j d_jk + c)
         u_lo <= u_k <= u_hi,  |roll_k|, |pitch_k| <= tilt_max,  n_jk^T p_k >= b_jk (active j, k)

over K >= 0 neighbours j (one LinGP matrix D_j and one collision half-space per neighbour and
step; the constants of all LinGP terms summed into c).

(the 1/2 scaling gives the paper's P = 2(B^T Q B + R) up to a factor 2 that leaves the
minimizer unchanged). The terminal weight is Q_N = P_inf - diag(rho_x), with P_inf the Riccati
solution for the ADMM's augmented stage cost (Q + diag(rho_x), R + rho_u I) and rho_x the
ADMM penalties of the constrained state components (zero elsewhere); with that choice the cached infinite-horizon factorization is
the exact finite-horizon one, so both backends solve the very same QP.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lingp_mpc_ros.control.mpc_params import MpcParams
from lingp_mpc_ros.control.riccati import InfiniteHorizonLqr, infinite_horizon_lqr
from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.model.dynamics import NU, NX
from lingp_mpc_ros.model.linearization import DiscreteModel, discretize_hover

# State components carrying a slack in the ADMM: the tilt box and the collision half-spaces.
TILT_IDX = np.array([3, 4])
POS_IDX = np.array([0, 1, 2])


def checked_step_inputs(x, neighbour_positions, horizon: int) -> tuple[np.ndarray, np.ndarray | None]:
    """The state (NX,) and the neighbours' predicted positions (K, N+1, 3) m as float arrays, or a
    :class:`DataError` naming the input, its shape and what is expected (shared by every MPC).

    ``neighbour_positions`` is (K, N+1, 3) for K >= 0 neighbours, or (N+1, 3) for one; None = no
    neighbour (returned as None).
    """
    x0 = np.asarray(x, dtype=float)
    if x0.shape != (NX,) or not np.isfinite(x0).all():
        raise DataError(f"x: expected a finite array of shape ({NX},), got shape {x0.shape}")
    if neighbour_positions is None:
        return x0, None
    nb = np.asarray(neighbour_positions, dtype=float)
    if nb.ndim == 2:
        nb = nb[None]
    if nb.ndim != 3 or nb.shape[1:] != (horizon + 1, 3) or not np.isfinite(nb).all():
        raise DataError(f"neighbour_positions: expected a finite array of shape (K, {horizon + 1}, 3) "
                        f"(or ({horizon + 1}, 3) for one neighbour), got {np.shape(neighbour_positions)}")
    return x0, nb


def checked_lingp(lingp, n_neighbours: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The LinGP affine force as (D (K, 3, 3) N/m, c (3,) N), K = ``n_neighbours``, or None.

    ``lingp`` is (D, c): D (K, 3, 3) aligned with the K neighbours of ``neighbour_positions``
    (D (3, 3) is accepted for K = 1), c (3,) the sum of every term's constant (and of the forces
    of neighbours without a predicted path). Without neighbours D must be empty or zero.
    """
    if lingp is None:
        return None
    d_mat = np.asarray(lingp[0], dtype=float)
    c_vec = np.asarray(lingp[1], dtype=float)
    if c_vec.shape != (3,) or not np.isfinite(c_vec).all():
        raise DataError(f"lingp c: expected a finite array of shape (3,) (N), got {c_vec.shape}")
    if d_mat.shape == (3, 3) and n_neighbours <= 1:
        d_mat = d_mat[None]
    if n_neighbours == 0:
        if d_mat.any():
            raise DataError("lingp D is nonzero but neighbour_positions is None: d_k cannot be predicted")
        return np.zeros((0, 3, 3)), c_vec
    if d_mat.shape != (n_neighbours, 3, 3) or not np.isfinite(d_mat).all():
        raise DataError(f"lingp D: expected a finite array of shape ({n_neighbours}, 3, 3) (N/m), one matrix per "
                        f"neighbour of neighbour_positions, got {np.asarray(lingp[0]).shape}")
    return d_mat, c_vec


@dataclasses.dataclass(frozen=True)
class StepData:
    """Per-step data of one QP (deviation coordinates, normalized input).

    Attributes
    ----------
    x0
        Measured state (12,).
    x_ref
        State reference r_0..r_N, (N+1, 12).
    u_ref
        Normalized input reference s_0..s_{N-1}, (N, 4).
    w
        Affine disturbance per step w_0..w_{N-1} (state increment), (N, 12).
    normals
        Unit half-space normals n_jk, steps k = 1..N, neighbours j, (N, K, 3) (zero where inactive).
    offsets_m
        Half-space offsets b_jk (N, K) with n_jk^T p_k >= b_jk (-inf where inactive).
    """

    x0: np.ndarray
    x_ref: np.ndarray
    u_ref: np.ndarray
    w: np.ndarray
    normals: np.ndarray
    offsets_m: np.ndarray

    @property
    def collision_active(self) -> np.ndarray:
        """Boolean (N, K) mask of the active half-spaces."""
        return np.isfinite(self.offsets_m)


class MpcProblem:
    """Everything fixed about the QP: built once, then per-step data only.

    Parameters
    ----------
    params
        MPC parameters (the model block is the controller's belief).
    horizon
        Overrides ``params.horizon`` if given.
    """

    def __init__(self, params: MpcParams, horizon: int | None = None) -> None:
        self.params = params
        self.horizon = int(params.horizon if horizon is None else horizon)
        quad = params.model
        self.model: DiscreteModel = discretize_hover(quad, params.control_period_s)
        self.u_hover_sq = quad.hover_input_radps2
        self.a = self.model.a
        # Normalized input: u_sq = u_hover (1 + u_n).
        self.b = self.model.b * self.u_hover_sq
        self.g = self.model.g
        self.q_diag = params.weights.q_diag
        self.r_diag = np.full(NU, params.weights.r_input)
        lo_sq, hi_sq = quad.input_bounds_radps2
        self.u_lo = lo_sq / self.u_hover_sq - 1.0
        self.u_hi = hi_sq / self.u_hover_sq - 1.0
        self.tilt_max_rad = params.constraints.tilt_max_rad
        admm = params.admm
        # ADMM penalty per state component (zero where no slack): cached in its Riccati factorization.
        self.rho_state = np.zeros(NX)
        self.rho_state[TILT_IDX] = admm.rho_tilt
        self.rho_state[POS_IDX] = admm.rho_position
        self.admm_lqr: InfiniteHorizonLqr = infinite_horizon_lqr(
            self.a, self.b, np.diag(self.q_diag + self.rho_state), np.diag(self.r_diag + admm.rho)
        )
        self.q_terminal = self.admm_lqr.p - np.diag(self.rho_state)
        self.q_terminal = 0.5 * (self.q_terminal + self.q_terminal.T)
        # The fallback and any nominal LQR use the plain stage cost.
        self.lqr: InfiniteHorizonLqr = infinite_horizon_lqr(self.a, self.b, np.diag(self.q_diag), np.diag(self.r_diag))
        self._build_prediction()

    def _build_prediction(self) -> None:
        """Stacked prediction X = Sx x0 + Su U + Sw W with X = [x_1..x_N], U = [u_0..u_{N-1}]."""
        n, a, b = self.horizon, self.a, self.b
        powers = [np.eye(NX)]
        for _ in range(n):
            powers.append(a @ powers[-1])
        sx = np.vstack(powers[1:])
        sw = np.zeros((NX * n, NX * n))
        for k in range(1, n + 1):
            for j in range(k):
                sw[(k - 1) * NX : k * NX, j * NX : (j + 1) * NX] = powers[k - 1 - j]
        su = sw @ np.kron(np.eye(n), b)
        self.sx, self.su, self.sw = sx, su, sw
        qbar = np.kron(np.eye(n), np.diag(self.q_diag))
        qbar[-NX:, -NX:] = self.q_terminal
        self.qbar = qbar
        self.rbar_diag = np.tile(self.r_diag, n)
        self._q_stage = np.tile(self.q_diag, n - 1)

    # ------------------------------------------------------------------ per-step data
    def free_response(self, step: StepData) -> np.ndarray:
        """Predicted states x_1..x_N (N, 12) for zero normalized input (hover thrust) and the disturbance."""
        return (self.sx @ step.x0 + self.sw @ step.w.ravel()).reshape(self.horizon, NX)

    def rollout(self, step: StepData, u_n: np.ndarray) -> np.ndarray:
        """States x_0..x_N (N+1, 12) of the linear model for normalized inputs ``u_n`` (N, 4)."""
        x = self.free_response(step) + (self.su @ np.asarray(u_n).ravel()).reshape(self.horizon, NX)
        return np.vstack([step.x0, x])

    def objective(self, step: StepData, x_pred: np.ndarray, u_n: np.ndarray) -> float:
        """Cost of a predicted trajectory (x_0..x_N (N+1, 12), u (N, 4)), with the 1/2 scaling."""
        return self.trajectory_cost(step.x_ref, step.u_ref, x_pred, u_n)

    def trajectory_cost(self, x_ref: np.ndarray, u_ref: np.ndarray, x_pred: np.ndarray, u_n: np.ndarray) -> float:
        """:meth:`objective` against the references x_ref (N+1, 12), u_ref (N, 4) themselves."""
        ex = x_pred[1:] - x_ref[1:]
        e_stage, e_end = ex[:-1].ravel(), ex[-1]
        eu = (u_n - u_ref).ravel()
        # ndarray.dot, not @: for vectors this small matmul's dispatch costs twice the product.
        return 0.5 * float(e_stage.dot(self._q_stage * e_stage) + e_end.dot(self.q_terminal.dot(e_end))
                           + eu.dot(self.rbar_diag * eu))

    def disturbance_terms(
        self,
        lingp: tuple[np.ndarray, np.ndarray] | None,
        x0: np.ndarray,
        x_ref: np.ndarray,
        neighbour_positions_m: np.ndarray | None,
    ) -> np.ndarray:
        """Affine terms w_k = G (sum_j D_j d_jk + c), k = 0..N-1, (N, 12).

        Each relative position d_jk = p_j - p_self is predicted exogenously from its current
        value and the planned motions: d_jk = d_j0 + (nb_jk - nb_j0) - (r_k - r_0) (positions of
        neighbour j's prediction and of this drone's reference), so the drone model stays
        fixed. Without neighbours only the constant ``c`` may act (``D`` must then be zero).

        Parameters
        ----------
        lingp
            (D (K, 3, 3) N/m, c (3,) N), see :func:`checked_lingp`; None: no force.
        neighbour_positions_m
            (K, N+1, 3) predicted neighbour positions (m, world), or None.
        """
        n = self.horizon
        nb = neighbour_positions_m
        checked = checked_lingp(lingp, 0 if nb is None else nb.shape[0])
        if checked is None:
            return np.zeros((n, NX))
        d_mat, c_vec = checked
        if nb is None or nb.shape[0] == 0:
            return np.tile(self.g @ c_vec, (n, 1))
        # d_jk = nb_jk - (p_0 + r_k - r_0): the drone moving along its plan from where it is.
        d = nb[:, :n] - (x0[0:3] + x_ref[:n, 0:3] - x_ref[0, 0:3])
        force = np.einsum("jkc,jrc->kr", d, d_mat)
        force += c_vec
        return force.dot(self.g.T)

    def halfspaces(
        self, predicted_positions_m: np.ndarray, neighbour_positions_m: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Collision half-spaces for steps 1..N and every neighbour from the predicted geometry.

        n_jk = (p_pred_k - nb_jk) / |p_pred_k - nb_jk| and b_jk = r_min + n_jk^T nb_jk, active
        where the predicted distance is below the activation distance.

        Parameters
        ----------
        predicted_positions_m
            This drone's predicted positions p_1..p_N (N, 3) (previous solution shifted or reference).
        neighbour_positions_m
            Neighbour positions 0..N (K, N+1, 3), or None (K = 0).

        Returns
        -------
        (normals (N, K, 3), offsets_m (N, K)); inactive: zero normal, offset -inf.
        """
        n = self.horizon
        k_nb = 0 if neighbour_positions_m is None else neighbour_positions_m.shape[0]
        if k_nb == 0:
            return np.zeros((n, 0, 3)), np.zeros((n, 0))
        nb = np.swapaxes(neighbour_positions_m[:, 1 : n + 1], 0, 1)  # (N, K, 3)
        rel = predicted_positions_m[:, None, :] - nb
        dist = np.sqrt(np.einsum("nki,nki->nk", rel, rel))
        cons = self.params.constraints
        active = dist < cons.collision_activation_m
        if not active.any():
            return np.zeros((n, k_nb, 3)), np.full((n, k_nb), -np.inf)
        # Coincident predictions give no direction; separate vertically (the swap's geometry).
        degenerate = dist < 1e-9
        if degenerate.any():
            rel[degenerate] = np.array([0.0, 0.0, 1.0])
            dist[degenerate] = 1.0
        unit = rel / dist[..., None]
        normals = unit * active[..., None]
        offsets = np.where(active, cons.min_separation_m + np.einsum("nki,nki->nk", unit, nb), -np.inf)
        return normals, offsets
