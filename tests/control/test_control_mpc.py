"""LinMPC tests against independent truths: finite-horizon LQR, a condensed KKT solve, a second
QP solver, an explicit-rollout least-squares solve on an independently built model
(tests/mpc_truth.py), scipy's DARE, closed forms for the disturbance, and closed loops with the model."""

import dataclasses

import numpy as np
import pytest
from conftest import tight_params

from lingp_mpc_ros.control import (
    LinMpcController,
    MpcParams,
    finite_horizon_gains,
    load_mpc_params,
)
from lingp_mpc_ros.errors import DataError, ParameterError
from lingp_mpc_ros.model import rk4_step
from tests.mpc_truth import (
    clamped_lqr,
    hover_input_sq,
    hover_model,
    lqr_gain,
    mpc_by_rollout,
    normalized_input_bounds,
    terminal_weight,
)

BACKENDS = ("admm", "osqp")


def test_bad_backend_is_named():
    with pytest.raises(ParameterError, match="backend"):
        dataclasses.replace(MpcParams(), backend="cvx")


def _unconstrained_params(horizon):
    p = tight_params(horizon=horizon, tilt_max_rad=1.5)
    model = dataclasses.replace(p.model, rotor_speed_max_radps=1e5)
    return dataclasses.replace(p, model=model)


@pytest.mark.parametrize("backend", BACKENDS)
def test_unconstrained_first_input_equals_finite_horizon_lqr(backend, rng):
    n = 15
    ctrl = LinMpcController(_unconstrained_params(n), backend=backend)
    prob = ctrl.problem
    gains = finite_horizon_gains(prob.a, prob.b, np.diag(prob.q_diag), np.diag(prob.r_diag), prob.q_terminal, n)
    for _ in range(3):
        x0 = rng.normal(size=12) * 0.02
        res = ctrl.backend.solve(ctrl.build_step(x0, np.zeros((n + 1, 6))))
        assert res.success
        assert np.all(np.abs(res.x_pred[1:, 3:5]) < 1.0), "test premise: constraints inactive"
        # Both solvers run to 1e-8..1e-9 residuals: 1e-6 absolute on the normalized input.
        np.testing.assert_allclose(res.u_n[0], -gains[0] @ x0, atol=1e-6)


def test_admm_riccati_passes_equal_condensed_kkt_solve(rng):
    """The cached-Riccati primal step must equal the augmented condensed least-squares solve."""
    n = 8
    ctrl = LinMpcController(tight_params(horizon=n), backend="admm")
    prob, admm = ctrl.problem, ctrl.backend
    rho = admm.rho
    theta = rng.normal(size=12 + 28 * n)
    s = rng.normal(size=9 * n)
    out = admm._fixed_map @ theta + admm._slack_map @ s
    x0, xr = theta[:12], theta[12 : 12 + 12 * n].reshape(n, 12)
    ur, w = theta[12 + 12 * n : 12 + 16 * n], theta[12 + 16 * n :]
    s_u, s_tilt, s_pos = s[: 4 * n], s[4 * n : 6 * n].reshape(n, 2), s[6 * n :].reshape(n, 3)
    x_free = prob.sx @ x0 + prob.sw @ w
    sel = np.zeros((n, 12))
    target = np.zeros((n, 12))
    sel[:, 3:5], target[:, 3:5] = 1.0, s_tilt
    sel[:, 0:3], target[:, 0:3] = 1.0, s_pos
    assert np.all(prob.rho_state[sel[0] == 0] == 0)
    m_aug = np.diag(np.tile(prob.rho_state, n))
    hess = prob.su.T @ (prob.qbar + m_aug) @ prob.su + np.diag(prob.rbar_diag) + rho * np.eye(4 * n)
    grad = (
        prob.su.T @ (prob.qbar @ (x_free - xr.ravel()) + m_aug @ (x_free - target.ravel()))
        - prob.rbar_diag * ur
        - rho * s_u
    )
    u = np.linalg.solve(hess, -grad)
    x = (x_free + prob.su @ u).reshape(n, 12)
    expected = np.concatenate([u, x[:, 3:5].ravel(), x[:, 0:3].ravel()])
    np.testing.assert_allclose(out, expected, rtol=1e-7, atol=1e-9 * np.max(np.abs(expected)))


def _saturating_case(rng, n):
    x0 = np.zeros(12)
    x0[0:3] = rng.uniform(-0.15, 0.15, size=3)
    x0[3:5] = rng.uniform(0.2, 0.24, size=2) * rng.choice([-1, 1], size=2)
    x0[9:12] = rng.uniform(2.0, 4.0, size=3) * rng.choice([-1, 1], size=3)
    return x0, np.zeros((n + 1, 6)), None, None


def _collision_case(rng, n):
    x0 = np.zeros(12)
    x0[0:2] = rng.normal(size=2) * 0.02
    x0[2] = rng.uniform(-0.09, -0.08)
    ref = np.zeros((n + 1, 6))
    nb = np.tile([rng.normal() * 0.01, rng.normal() * 0.01, rng.uniform(0.03, 0.05)], (n + 1, 1))
    lingp = (rng.normal(size=(3, 3)) * 0.02, np.array([0.0, 0.0, -0.03]))
    return x0, ref, nb, lingp


@pytest.mark.parametrize("case", [_saturating_case, _collision_case])
def test_osqp_and_admm_agree_with_active_constraints(case):
    rng = np.random.default_rng(7)
    n = 10
    params = tight_params(horizon=n, tilt_max_rad=0.25)
    admm = LinMpcController(params, backend="admm")
    osqp_ctrl = LinMpcController(params, backend="osqp")
    prob = admm.problem
    compared = 0
    for _ in range(40):
        x0, ref, nb, lingp = case(rng, n)
        step = admm.build_step(x0, ref, nb, lingp)
        ro = osqp_ctrl.backend.solve(step)
        if not ro.success:
            continue
        at_u_bound = np.isclose(ro.u_n, prob.u_hi, atol=1e-5) | np.isclose(ro.u_n, prob.u_lo, atol=1e-5)
        at_tilt = np.abs(ro.x_pred[1:, 3:5]) > params.constraints.tilt_max_rad - 1e-5
        at_coll = np.isclose(np.sum(step.normals * ro.x_pred[1:, None, 0:3], axis=2), step.offsets_m, atol=1e-5)
        active = at_coll.any() if case is _collision_case else (at_u_bound.any() or at_tilt.any())
        if not active:
            continue  # keep only problems whose reference solution has the constraint family active
        ra = admm.backend.solve(step)
        assert ra.success, ra.status
        # Tolerance: both solvers converge to ~1e-8 residuals; agreement to 1e-5 on u / u_hover.
        np.testing.assert_allclose(ra.u_n, ro.u_n, atol=1e-5)
        assert abs(ra.objective - ro.objective) <= 1e-6 * max(1.0, abs(ro.objective))
        compared += 1
        if compared == 3:
            break
    assert compared == 3, "test premise: three feasible problems with active constraints"


@pytest.mark.parametrize("backend", BACKENDS)
def test_constant_force_equals_hover_offset(backend, rng):
    """A constant world force c_z is the same as a collective input offset delta = c_z / (m g)."""
    n = 10
    params = tight_params(horizon=n)
    ctrl = LinMpcController(params, backend=backend)
    m, g = params.model.mass_kg, params.model.gravity_mps2
    c_z = 0.02  # N, upward: the drone needs less thrust
    x0 = rng.normal(size=12) * 0.01
    with_force = ctrl.backend.solve(ctrl.build_step(x0, np.zeros((n + 1, 6)), lingp=(np.zeros((3, 3)), np.array([0, 0, c_z]))))
    ctrl.reset()
    # Same problem in shifted input coordinates u' = u + delta with the input reference at delta,
    # expressed through a reference acceleration a_z = g delta = c_z / m.
    ref9 = np.zeros((n + 1, 9))
    ref9[:, 8] = c_z / m
    shifted = ctrl.backend.solve(ctrl.build_step(x0, ref9))
    delta = c_z / (m * g)
    np.testing.assert_allclose(with_force.u_n, shifted.u_n - delta, atol=1e-6)
    assert np.all(with_force.u_n.mean(axis=1) < shifted.u_n.mean(axis=1))


def _moving_reference(n):
    ref = np.zeros((n + 1, 6))
    ref[:, 0] = np.linspace(0.0, 0.05, n + 1)
    ref[:, 2] = 1.0
    ref[:, 3] = 0.05 / (n * 0.01)
    return ref


def _x_ref(ref):
    """The state reference a (N+1, 6) position/velocity reference stands for (zero attitude and rates)."""
    x_ref = np.zeros((ref.shape[0], 12))
    x_ref[:, 0:3], x_ref[:, 6:9] = ref[:, 0:3], ref[:, 3:6]
    return x_ref


@pytest.mark.parametrize("backend", BACKENDS)
def test_linear_disturbance_enters_as_predicted(backend, rng):
    """LinGP force D d_k + c along the horizon, against the rollout truth of tests/mpc_truth.py.

    The relative position the force sees is the neighbour's predicted position minus where this
    drone would be if it moved along its plan from where it is now.
    """
    n = 12
    params = _unconstrained_params(n)
    ctrl = LinMpcController(params, backend=backend)
    x0 = rng.normal(size=12) * 0.01
    x0[2] += 1.0
    ref = _moving_reference(n)
    nb = np.column_stack([np.linspace(0.1, -0.1, n + 1), np.zeros(n + 1), np.full(n + 1, 1.5)])
    d_mat = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.3, 0.0, -0.2]])
    c_vec = np.array([0.0, 0.0, -0.05])
    res = ctrl.backend.solve(ctrl.build_step(x0, ref, nb, (d_mat, c_vec)))
    assert res.success
    planned_self = x0[0:3] + ref[:n, 0:3] - ref[0, 0:3]
    force = (nb[:n] - planned_self) @ d_mat.T + c_vec
    truth = mpc_by_rollout(params, n, x0, _x_ref(ref), np.zeros((n, 4)), force)
    # Test premise: the force moves the solution by far more than the tolerance.
    without = mpc_by_rollout(params, n, x0, _x_ref(ref), np.zeros((n, 4)), np.zeros((n, 3)))
    assert np.max(np.abs(truth - without)) > 1e-2
    # Solvers at 1e-8..1e-9 residuals, the truth's model differs from the product's by ~1e-9:
    # 1e-6 on the normalized input.
    np.testing.assert_allclose(res.u_n, truth, atol=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_saturated_inputs_equal_the_bounded_rollout_solution(backend):
    """A 0.4 m drop below the reference saturates the rotors; only the input box is active.

    Truth: the bounded least-squares solve of tests/mpc_truth.py (its own model and rollout)."""
    n = 10
    params = tight_params(horizon=n, tilt_max_rad=1.5)  # the rotor limits of params/mpc.yaml, no tilt bound
    ctrl = LinMpcController(params, backend=backend)
    x0 = np.zeros(12)
    x0[2], x0[8] = 0.6, -0.5
    ref = np.zeros((n + 1, 6))
    ref[:, 2] = 1.0
    res = ctrl.backend.solve(ctrl.build_step(x0, ref))
    assert res.success
    truth = mpc_by_rollout(params, n, x0, _x_ref(ref), np.zeros((n, 4)), np.zeros((n, 3)), bounds=True)
    lo, hi = normalized_input_bounds(params.model)
    assert np.sum(np.isclose(truth, hi, atol=1e-9)) >= 4, "test premise: the upper bound is active"
    # Tolerance as in the agreement test of the two backends: 1e-5 on the normalized input.
    np.testing.assert_allclose(res.u_n, truth, atol=1e-5)


def test_lqr_gains_equal_scipy_dare_on_the_independent_model():
    """The fallback gain and the ADMM's cached Riccati solution, against scipy's DARE on the
    independent hover model; the product's finite-horizon recursion converges to the same gain."""
    params = load_mpc_params()
    prob = LinMpcController(params).problem
    a, b, _ = hover_model(params.model, params.control_period_s)
    q, r = np.diag(params.weights.q_diag), np.diag(np.full(4, params.weights.r_input))
    k, p = lqr_gain(a, b, q, r)
    # The independent model matches the product's to ~1e-9; the gains are O(1..100).
    np.testing.assert_allclose(prob.lqr.k, k, rtol=1e-6, atol=1e-8 * np.abs(k).max())
    np.testing.assert_allclose(prob.lqr.p, p, rtol=1e-6, atol=1e-8 * np.abs(p).max())
    np.testing.assert_allclose(prob.q_terminal, terminal_weight(a, b, params), rtol=1e-6,
                               atol=1e-8 * np.abs(prob.q_terminal).max())
    gains = finite_horizon_gains(prob.a, prob.b, q, r, q, 400)  # contraction 0.95 per step: 1e-13 after 400
    np.testing.assert_allclose(gains[0], k, rtol=1e-6, atol=1e-8 * np.abs(k).max())
    assert np.max(np.abs(np.linalg.eigvals(a - b @ k))) < 1.0  # the fallback stabilizes hover


def test_nonzero_d_without_neighbour_is_rejected():
    ctrl = LinMpcController(tight_params(horizon=5))
    with pytest.raises(DataError, match="neighbour_positions"):
        ctrl.step(0.0, np.zeros(12), np.zeros((6, 6)), lingp=(np.eye(3), np.zeros(3)))
    with pytest.raises(DataError, match="reference"):
        ctrl.step(0.0, np.zeros(12), np.zeros((5, 6)))


def _linear_closed_loop(ctrl, x0, nb_traj, steps):
    prob, n = ctrl.problem, ctrl.horizon
    x = x0.copy()
    xs, us = [x.copy()], []
    for i in range(steps):
        res = ctrl.step(i * prob.model.dt_s, x, np.zeros((n + 1, 6)), nb_traj[i : i + n + 1])
        u_n = res.u_sq / prob.u_hover_sq - 1.0
        x = prob.a @ x + prob.b @ u_n
        xs.append(x.copy())
        us.append(res.u_sq)
    return np.array(xs), np.array(us)


@pytest.mark.parametrize("backend", BACKENDS)
def test_constraints_hold_on_executed_linear_trajectory(backend):
    n, steps = 15, 120
    params = dataclasses.replace(load_mpc_params(), horizon=n)
    ctrl = LinMpcController(params, backend=backend)
    # The neighbour sweeps through the hover point 5 cm above it; the drone starts displaced and tilted.
    t = np.arange(steps + n + 1) * params.control_period_s
    nb = np.column_stack([0.4 - 0.8 * t / t[-1], np.zeros_like(t), np.full_like(t, 0.05)])
    x0 = np.zeros(12)
    x0[0], x0[3], x0[6] = -0.3, 0.3, 0.5
    xs, us = _linear_closed_loop(ctrl, x0, nb, steps)
    lo_sq, hi_sq = params.model.input_bounds_radps2
    assert np.all(us >= lo_sq - 1e-9) and np.all(us <= hi_sq * (1 + 1e-12))
    # Solver tolerance 1e-4 (params): constraints hold to 1e-3 on the executed trajectory.
    assert np.max(np.abs(xs[1:, 3:5])) <= params.constraints.tilt_max_rad + 1e-3
    sep = np.linalg.norm(xs[:, 0:3] - nb[: steps + 1], axis=1)
    assert sep.min() >= params.constraints.min_separation_m - 1e-3
    assert sep.min() < 0.2, "test premise: the neighbour comes close"


@pytest.mark.parametrize("backend", BACKENDS)
def test_hover_is_stable_from_perturbed_states_nonlinear(backend):
    rng = np.random.default_rng(3)
    params = load_mpc_params()
    ctrl = LinMpcController(params, backend=backend)
    n, dt = ctrl.horizon, params.control_period_s
    for _ in range(2):
        ctrl.reset()
        x = np.concatenate([rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.5, 0.5, 3), rng.uniform(-2, 2, 3)])
        fallbacks = 0
        for i in range(300):
            res = ctrl.step(i * dt, x, np.zeros((n + 1, 6)))
            fallbacks += res.fallback_used
            x = rk4_step(x, res.u_sq, params.model, dt)
        # 3 s after the perturbation: within 5 mm and 0.01 rad of hover.
        assert fallbacks == 0
        assert np.max(np.abs(x[0:3])) < 5e-3
        assert np.max(np.abs(x[3:6])) < 1e-2


def _infeasible_case(params):
    """A neighbour sitting on the drone (the half-spaces contradict each other) with a 0.5 m x error,
    large enough that the LQR command saturates."""
    n = params.horizon
    x0 = np.zeros(12)
    x0[0] = 0.5
    nb = np.tile(x0[0:3] + [0.0, 0.0, 0.01], (n + 1, 1))
    return x0, nb


def _fallback_params(backend, accept_inaccurate, admm_max_iter=50):
    base = tight_params(horizon=8)
    return dataclasses.replace(
        base,
        backend=backend,
        admm=dataclasses.replace(base.admm, max_iter=admm_max_iter),
        fallback=dataclasses.replace(base.fallback, accept_inaccurate=accept_inaccurate),
    )


def _assert_lqr_command(res, params, x0):
    u_h = hover_input_sq(params.model)
    np.testing.assert_allclose(res.u_sq, u_h * (1.0 + clamped_lqr(params, x0)), rtol=1e-6)
    lo_sq, hi_sq = params.model.input_bounds_radps2
    assert np.any(np.isclose(res.u_sq, hi_sq)) or np.any(np.isclose(res.u_sq, lo_sq)), "premise: clamped"


@pytest.mark.parametrize("accept_inaccurate", [False, True])
def test_osqp_infeasible_falls_back_to_clamped_lqr(accept_inaccurate):
    """OSQP certifies infeasibility: the command is the clamped LQR (scipy DARE truth) whatever
    ``accept_inaccurate`` says, and the result says so."""
    params = _fallback_params("osqp", accept_inaccurate)
    x0, nb = _infeasible_case(params)
    res = LinMpcController(params).step(0.0, x0, np.zeros((params.horizon + 1, 6)), nb)
    assert "infeasible" in res.status
    assert not res.success and res.fallback_used
    _assert_lqr_command(res, params, x0)


@pytest.mark.parametrize("case", ["infeasible", "feasible"])
def test_admm_max_iterations_falls_back_unless_inaccurate_is_accepted(case):
    """ADMM cannot certify infeasibility: it stops at max_iter. Without ``accept_inaccurate`` the
    command is the clamped LQR (scipy DARE truth); with it, the clamped first input of the
    unconverged iterate. "feasible": a reachable target that 3 iterations cannot solve."""
    if case == "infeasible":
        strict = _fallback_params("admm", False)
        x0, nb = _infeasible_case(strict)
    else:
        strict = _fallback_params("admm", False, admm_max_iter=3)
        x0, nb = np.zeros(12), None
        x0[0] = 0.5
    ref = np.zeros((strict.horizon + 1, 6))
    res = LinMpcController(strict).step(0.0, x0, ref, nb)
    assert res.status == "max_iter_reached" and res.iterations == strict.admm.max_iter
    assert not res.success and res.fallback_used
    _assert_lqr_command(res, strict, x0)

    lenient = dataclasses.replace(strict, fallback=dataclasses.replace(strict.fallback, accept_inaccurate=True))
    res = LinMpcController(lenient).step(0.0, x0, ref, nb)
    assert not res.success and not res.fallback_used
    lo_sq, hi_sq = lenient.model.input_bounds_radps2
    np.testing.assert_allclose(res.u_sq, np.clip(res.predicted_inputs_sq[0], lo_sq, hi_sq), rtol=1e-12)
