"""Independent truths for the MPC tests: a hover model that shares no code with the product's
linearization, the MPC cost by explicit rollout, and the clamped LQR from scipy's DARE.

The continuous model is the central difference of the nonlinear dynamics at hover (not the
analytic Jacobians), discretized by ``scipy.signal.cont2discrete`` (not the product's
matrix exponential); the cost is evaluated by stepping x_{k+1} = A x_k + B u_k + G f_k (not the
product's stacked prediction matrices or condensed Hessian).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_discrete_are
from scipy.optimize import lsq_linear
from scipy.signal import cont2discrete

from lingp_mpc_ros.model import state_derivative


def hover_input_sq(quad) -> float:
    """Squared rotor speed per rotor at hover, m g / (4 kf) ((rad/s)^2)."""
    return quad.mass_kg * quad.gravity_mps2 / (4.0 * quad.kf_n_per_radps2)


def normalized_input_bounds(quad) -> tuple[float, float]:
    """Bounds of u / u_hover - 1 from the rotor-speed limits."""
    u_h = hover_input_sq(quad)
    return quad.rotor_speed_min_radps ** 2 / u_h - 1.0, quad.rotor_speed_max_radps ** 2 / u_h - 1.0


def _central(fun, x0, eps):
    cols = []
    for i in range(x0.size):
        step = np.zeros_like(x0)
        step[i] = eps
        cols.append((fun(x0 + step) - fun(x0 - step)) / (2.0 * eps))
    return np.stack(cols, axis=1)


def hover_model(quad, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A (12, 12), B (12, 4) per normalized input, G (12, 3) per N of world force), ZOH at ``dt_s``.

    Central differences: the dynamics are linear in the input and the force at hover (exact up
    to rounding) and smooth in the state (error O(eps^2) = 1e-12 at eps 1e-6, rounding ~1e-9).
    """
    u_h = hover_input_sq(quad)
    x_h, hover = np.zeros(12), np.full(4, u_h)
    a_c = _central(lambda x: state_derivative(x, hover, quad), x_h, 1e-6)
    b_c = _central(lambda u: state_derivative(x_h, u_h * (1.0 + u), quad), np.zeros(4), 1e-3)
    g_c = _central(lambda f: state_derivative(x_h, hover, quad, force_world_n=f), np.zeros(3), 1e-3)
    a, bg, *_ = cont2discrete((a_c, np.hstack([b_c, g_c]), np.eye(12), np.zeros((12, 7))), dt_s, method="zoh")
    return a, bg[:, :4], bg[:, 4:]


def lqr_gain(a, b, q, r) -> tuple[np.ndarray, np.ndarray]:
    """(K, P) of the infinite-horizon LQR u = -K x, P from scipy's DARE."""
    p = solve_discrete_are(a, b, q, r)
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a), p


def terminal_weight(a, b, params) -> np.ndarray:
    """Q_N = P_inf(Q + diag(rho_x), R + rho_u I) - diag(rho_x) (the MPC's documented terminal cost),
    rho_x = ADMM penalties on roll/pitch and positions, zero elsewhere."""
    rho_x = np.zeros(12)
    rho_x[3:5] = params.admm.rho_tilt
    rho_x[0:3] = params.admm.rho_position
    q = np.diag(params.weights.q_diag + rho_x)
    r = np.diag(np.full(4, params.weights.r_input + params.admm.rho))
    return lqr_gain(a, b, q, r)[1] - np.diag(rho_x)


def clamped_lqr(params, x0, x_ref0=None, u_ref0=None) -> np.ndarray:
    """The fallback command as documented: clip(s_0 - K (x_0 - r_0)) on the plain stage cost, normalized (4,)."""
    a, b, _ = hover_model(params.model, params.control_period_s)
    k, _ = lqr_gain(a, b, np.diag(params.weights.q_diag), np.diag(np.full(4, params.weights.r_input)))
    x_ref0 = np.zeros(12) if x_ref0 is None else x_ref0
    u_ref0 = np.zeros(4) if u_ref0 is None else u_ref0
    lo, hi = normalized_input_bounds(params.model)
    return np.clip(u_ref0 - k @ (np.asarray(x0) - x_ref0), lo, hi)


def mpc_by_rollout(params, horizon, x0, x_ref, u_ref, force_n, bounds=False) -> np.ndarray:
    """Minimizer U (N, 4) of the MPC cost with only the input box (``bounds``) or no constraint.

    The cost 1/2 sum_{k=1}^{N-1} |x_k - r_k|_Q^2 + 1/2 |x_N - r_N|_{Q_N}^2 + 1/2 sum_k |u_k - s_k|_R^2 is
    written as 1/2 |res(U)|^2 with res affine in U; res is evaluated by explicit rollouts of
    x_{k+1} = A x_k + B u_k + G f_k, its Jacobian by one rollout per unit input (exact for an
    affine map), and the dense bounded least-squares problem is solved by scipy's lsq_linear.

    Parameters
    ----------
    x_ref, u_ref
        (N+1, 12) state and (N, 4) normalized-input references.
    force_n
        (N, 3) world force acting over each period k = 0..N-1 (N).
    """
    a, b, g = hover_model(params.model, params.control_period_s)
    n = horizon
    sq_q = np.sqrt(params.weights.q_diag)
    chol_t = np.linalg.cholesky(terminal_weight(a, b, params)).T
    sq_r = np.sqrt(params.weights.r_input)

    def residual(u_flat):
        u = u_flat.reshape(n, 4)
        x = np.asarray(x0, dtype=float)
        out = []
        for k in range(n):
            x = a @ x + b @ u[k] + g @ force_n[k]
            err = x - x_ref[k + 1]
            out.append(chol_t @ err if k == n - 1 else sq_q * err)
        out.append(sq_r * (u - u_ref).ravel())
        return np.concatenate(out)

    r0 = residual(np.zeros(4 * n))
    jac = np.stack([residual(e) - r0 for e in np.eye(4 * n)], axis=1)
    lo, hi = normalized_input_bounds(params.model) if bounds else (-np.inf, np.inf)
    sol = lsq_linear(jac, -r0, bounds=(lo, hi), method="bvls", tol=1e-13)
    return sol.x.reshape(n, 4)
