"""The MPC problem shared by both backends: model, weights, bounds and per-step affine data.

Coordinates: deviations around hover. Positions are absolute (the linear model is
translation invariant), attitudes and rates are absolute (hover is level, yaw 0), and the
input is normalized, u_n = u_sq / u_hover - 1 (dimensionless), so that input and state live
on comparable scales for the QP solvers.

The problem over the horizon N is::

    min  1/2 sum_{k=1}^{N-1} |x_k - r_k|_Q^2 + 1/2 |x_N - r_N|_{Q_N}^2 + 1/2 sum_{k=0}^{N-1} |u_k - s_k|_R^2
    s.t. x_{k+1} = A x_k + B u_k + w_k,     w_k = G (D d_k + c)
         u_lo <= u_k <= u_hi,  |roll_k|, |pitch_k| <= tilt_max,  n_k^T p_k >= b_k (active k)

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
    """The state (NX,) and the neighbour's predicted positions (N+1, 3) m as float arrays, or a
    :class:`DataError` naming the input, its shape and what is expected (shared by every MPC)."""
    x0 = np.asarray(x, dtype=float)
    if x0.shape != (NX,) or not np.all(np.isfinite(x0)):
        raise DataError(f"x: expected a finite array of shape ({NX},), got shape {x0.shape}")
    if neighbour_positions is None:
        return x0, None
    nb = np.asarray(neighbour_positions, dtype=float)
    if nb.shape != (horizon + 1, 3) or not np.all(np.isfinite(nb)):
        raise DataError(f"neighbour_positions: expected a finite array of shape ({horizon + 1}, 3), got {nb.shape}")
    return x0, nb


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
        Unit half-space normals n_1..n_N (N, 3) (zero where inactive).
    offsets_m
        Half-space offsets b_1..b_N (N,) with n_k^T p_k >= b_k (-inf where inactive).
    """

    x0: np.ndarray
    x_ref: np.ndarray
    u_ref: np.ndarray
    w: np.ndarray
    normals: np.ndarray
    offsets_m: np.ndarray

    @property
    def collision_active(self) -> np.ndarray:
        """Boolean (N,) mask of the steps with an active half-space."""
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
        ex = x_pred[1:] - step.x_ref[1:]
        stage = np.sum(ex[:-1] ** 2 * self.q_diag) + ex[-1] @ self.q_terminal @ ex[-1]
        eu = u_n - step.u_ref
        return 0.5 * float(stage + np.sum(eu**2 * self.r_diag))

    def disturbance_terms(
        self,
        lingp: tuple[np.ndarray, np.ndarray] | None,
        x0: np.ndarray,
        x_ref: np.ndarray,
        neighbour_positions_m: np.ndarray | None,
    ) -> np.ndarray:
        """Affine terms w_k = G (D d_k + c), k = 0..N-1, (N, 12).

        The relative position d_k = p_nb - p_self is predicted exogenously from its current
        value and the planned motions: d_k = d_0 + (nb_k - nb_0) - (r_k - r_0) (positions of
        the neighbour's prediction and of this drone's reference), so the drone model stays
        fixed. Without a neighbour only a constant ``c`` may act (``D`` must then be zero).
        """
        n = self.horizon
        if lingp is None:
            return np.zeros((n, NX))
        d_mat = np.asarray(lingp[0], dtype=float)
        c_vec = np.asarray(lingp[1], dtype=float)
        if d_mat.shape != (3, 3):
            raise DataError(f"lingp D: expected shape (3, 3) (N/m), got {d_mat.shape}")
        if c_vec.shape != (3,):
            raise DataError(f"lingp c: expected shape (3,) (N), got {c_vec.shape}")
        if neighbour_positions_m is None:
            if np.any(d_mat != 0.0):
                raise DataError("lingp D is nonzero but neighbour_positions is None: d_k cannot be predicted")
            force = np.broadcast_to(c_vec, (n, 3))
        else:
            nb = neighbour_positions_m
            d0 = nb[0] - x0[0:3]
            d = d0 + (nb[:n] - nb[0]) - (x_ref[:n, 0:3] - x_ref[0, 0:3])
            force = d @ d_mat.T + c_vec
        return force @ self.g.T

    def halfspaces(
        self, predicted_positions_m: np.ndarray, neighbour_positions_m: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Collision half-spaces for steps 1..N from the predicted geometry.

        n_k = (p_pred_k - p_nb_k) / |p_pred_k - p_nb_k| and b_k = r_min + n_k^T p_nb_k, active
        where the predicted distance is below the activation distance.

        Parameters
        ----------
        predicted_positions_m
            This drone's predicted positions p_1..p_N (N, 3) (previous solution shifted or reference).
        neighbour_positions_m
            Neighbour positions 0..N (N+1, 3), or None.
        """
        n = self.horizon
        normals = np.zeros((n, 3))
        offsets = np.full(n, -np.inf)
        if neighbour_positions_m is None:
            return normals, offsets
        nb = neighbour_positions_m[1 : n + 1]
        rel = predicted_positions_m - nb
        dist = np.linalg.norm(rel, axis=1)
        cons = self.params.constraints
        active = dist < cons.collision_activation_m
        # Coincident predictions give no direction; separate vertically (the swap's geometry).
        degenerate = dist < 1e-9
        rel[degenerate] = np.array([0.0, 0.0, 1.0])
        dist[degenerate] = 1.0
        unit = rel / dist[:, None]
        normals[active] = unit[active]
        offsets[active] = cons.min_separation_m + np.sum(unit[active] * nb[active], axis=1)
        return normals, offsets
