"""LinMPC with K neighbours against independent truths: explicit rollouts of the summed LinGP force
on the model of tests/mpc_truth.py, a second QP solver, a Riccati recursion written here, scipy's
projection onto a polyhedron, and the separation geometry of a closed loop."""

import dataclasses

import numpy as np
import pytest
from conftest import tight_params
from scipy.optimize import minimize
from test_control_mpc import _moving_reference, _unconstrained_params, _x_ref

from lingp_mpc_ros.control import LinMpcController, load_mpc_params
from lingp_mpc_ros.control.admm_backend import project_on_halfspaces
from lingp_mpc_ros.errors import DataError
from tests.mpc_truth import hover_model, mpc_by_rollout, terminal_weight

BACKENDS = ("admm", "osqp")


def _far_neighbours(n, k):
    """K neighbour paths >= 0.9 m from the drone (every half-space inactive), each its own motion."""
    paths = []
    for j in range(k):
        angle = 2.0 * np.pi * j / max(k, 1)
        start = np.array([np.cos(angle), np.sin(angle), 1.3 + 0.1 * j])
        paths.append(start + np.outer(np.linspace(0.0, 1.0, n + 1), [0.05 * (j + 1), -0.03 * j, 0.02]))
    return np.array(paths).reshape(k, n + 1, 3)


@pytest.mark.parametrize("backend", BACKENDS)
def test_k_neighbour_forces_enter_as_an_explicit_rollout_predicts(backend):
    """Three neighbours, each with its own D_j and path: the optimum equals the rollout truth, and the
    returned prediction equals x_{k+1} = A x_k + B u_k + G sum_j f_j(d_jk) stepped here."""
    rng = np.random.default_rng(11)
    n, k_nb = 12, 3
    params = _unconstrained_params(n)
    ctrl = LinMpcController(params, backend=backend)
    x0 = rng.normal(size=12) * 0.01
    x0[2] += 1.0
    ref = _moving_reference(n)
    nb = _far_neighbours(n, k_nb)
    d_mats = rng.normal(size=(k_nb, 3, 3)) * 0.1
    c_vec = np.array([0.01, -0.02, -0.05])
    res = ctrl.backend.solve(ctrl.build_step(x0, ref, nb, (d_mats, c_vec)))
    assert res.success
    planned_self = x0[0:3] + ref[:n, 0:3] - ref[0, 0:3]
    force = c_vec + sum((nb[j, :n] - planned_self) @ d_mats[j].T for j in range(k_nb))
    truth = mpc_by_rollout(params, n, x0, _x_ref(ref), np.zeros((n, 4)), force)
    one = mpc_by_rollout(params, n, x0, _x_ref(ref), np.zeros((n, 4)),
                         c_vec + (nb[0, :n] - planned_self) @ d_mats[0].T)
    assert np.max(np.abs(truth - one)) > 1e-2, "test premise: the other neighbours move the optimum"
    # Solvers at 1e-8..1e-9 residuals, the truth's model differs from the product's by ~1e-9.
    np.testing.assert_allclose(res.u_n, truth, atol=1e-6)
    a, b, g = hover_model(params.model, params.control_period_s)
    x = x0.copy()
    for k in range(n):
        x = a @ x + b @ res.u_n[k] + g @ force[k]
        # Model difference ~1e-9 relative, accumulated over 12 steps.
        np.testing.assert_allclose(res.x_pred[k + 1], x, atol=1e-7)


def _close_neighbours_case(rng, n, k_nb):
    """Static neighbours 4 cm from the reference point (inside r_min = 0.1 m) in independent
    directions, the drone at rest 1 cm outside their half-spaces (which the reference point
    gives: n_j = -dir_j, b_j = 6 cm): every neighbour's half-space stops it short."""
    directions = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])[:k_nb]
    directions = directions + rng.normal(size=(k_nb, 3)) * 0.05
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    x0 = np.zeros(12)
    # dir_j . p = -7 cm for every j (least norm for K < 3).
    x0[0:3] = -directions.T @ np.linalg.solve(directions @ directions.T, np.full(k_nb, 0.07))
    nb = np.repeat((0.04 * directions)[:, None, :], n + 1, axis=1)
    lingp = (rng.normal(size=(k_nb, 3, 3)) * 0.02, np.array([0.0, 0.0, -0.03]))
    return x0, nb, lingp


def _saturating_case(rng, n):
    x0 = np.zeros(12)
    x0[0:3] = rng.uniform(-0.15, 0.15, size=3)
    x0[3:5] = rng.uniform(0.2, 0.24, size=2) * rng.choice([-1, 1], size=2)
    x0[9:12] = rng.uniform(2.0, 4.0, size=3) * rng.choice([-1, 1], size=3)
    return x0, None, None


@pytest.mark.parametrize("k_nb", [0, 1, 2, 3])
def test_osqp_and_admm_agree_with_k_active_halfspaces(k_nb):
    rng = np.random.default_rng(5 + k_nb)
    n = 20  # long enough for the drone to reach every neighbour's half-space
    params = tight_params(horizon=n, tilt_max_rad=0.25)
    admm = LinMpcController(params, backend="admm")
    osqp_ctrl = LinMpcController(params, backend="osqp")
    prob = admm.problem
    for _ in range(2):
        x0, nb, lingp = _saturating_case(rng, n) if k_nb == 0 else _close_neighbours_case(rng, n, k_nb)
        step = admm.build_step(x0, np.zeros((n + 1, 6)), nb, lingp)
        ro = osqp_ctrl.backend.solve(step)
        assert ro.success, ro.status
        if k_nb == 0:
            at_bound = np.isclose(ro.u_n, prob.u_hi, atol=1e-5) | np.isclose(ro.u_n, prob.u_lo, atol=1e-5)
            assert at_bound.any() or np.any(np.abs(ro.x_pred[1:, 3:5]) > 0.25 - 1e-5), "premise: a box is active"
        else:
            gap = np.sum(step.normals * ro.x_pred[1:, None, 0:3], axis=2) - step.offsets_m
            active_per_neighbour = np.any(np.isclose(gap, 0.0, atol=1e-5), axis=0)
            assert active_per_neighbour.all(), "test premise: every neighbour's half-space is active somewhere"
        ra = admm.backend.solve(step)
        assert ra.success, ra.status
        # Tolerance: both solvers converge to ~1e-8 residuals; agreement to 1e-5 on u / u_hover.
        np.testing.assert_allclose(ra.u_n, ro.u_n, atol=1e-5)
        assert abs(ra.objective - ro.objective) <= 1e-6 * max(1.0, abs(ro.objective))


def _finite_horizon_lqr_inputs(params, n, x0):
    """u_0..u_{N-1} of the backward Riccati recursion from Q_N on the independent model (written here)."""
    a, b, _ = hover_model(params.model, params.control_period_s)
    q, r = np.diag(params.weights.q_diag), np.diag(np.full(4, params.weights.r_input))
    p = terminal_weight(a, b, params)
    gains = []
    for _ in range(n):
        k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        p = q + a.T @ p @ (a - b @ k)
        gains.append(k)
    x, us = x0.copy(), []
    for k in gains[::-1]:
        us.append(-k @ x)
        x = a @ x + b @ us[-1]
    return np.array(us)


@pytest.mark.parametrize("backend", BACKENDS)
def test_inactive_halfspaces_of_k_neighbours_leave_the_lqr_solution(backend):
    rng = np.random.default_rng(2)
    n = 12
    params = _unconstrained_params(n)
    ctrl = LinMpcController(params, backend=backend)
    x0 = rng.normal(size=12) * 0.02
    nb = _far_neighbours(n, 4) - np.array([0.0, 0.0, 1.0])  # around the hover point, >= 0.9 m away
    step = ctrl.build_step(x0, np.zeros((n + 1, 6)), nb)
    assert step.offsets_m.shape == (n, 4) and not step.collision_active.any(), "test premise: all inactive"
    res = ctrl.backend.solve(step)
    assert res.success
    # Solvers at 1e-8..1e-9 residuals, independent model ~1e-9 off: 1e-6 on the normalized input.
    np.testing.assert_allclose(res.u_n, _finite_horizon_lqr_inputs(params, n, x0), atol=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_two_identical_neighbours_equal_one_with_doubled_terms(backend):
    """Same place, same LinGP: the force doubles and the two half-spaces coincide (a degenerate
    active set for the ADMM's projection)."""
    rng = np.random.default_rng(9)
    n = 10
    params = tight_params(horizon=n)
    x0, nb, (d_mats, c_vec) = _close_neighbours_case(rng, n, 1)
    single = LinMpcController(params, backend=backend)
    double = LinMpcController(params, backend=backend)
    ref = np.zeros((n + 1, 6))
    step_1 = single.build_step(x0, ref, nb, (2.0 * d_mats, 2.0 * c_vec))
    step_2 = double.build_step(x0, ref, np.concatenate([nb, nb]), (np.concatenate([d_mats, d_mats]), c_vec))
    # c is the summed constant of all terms: two terms with c each give 2 c.
    step_2 = dataclasses.replace(step_2, w=double.problem.disturbance_terms(
        (np.concatenate([d_mats, d_mats]), 2.0 * c_vec), step_2.x0, step_2.x_ref, np.concatenate([nb, nb])))
    r1, r2 = single.backend.solve(step_1), double.backend.solve(step_2)
    assert r1.success and r2.success
    assert step_1.collision_active.any(), "test premise: the half-space is active"
    # Same QP up to a duplicated constraint; both at ~1e-8 residuals.
    np.testing.assert_allclose(r2.u_n, r1.u_n, atol=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_three_converging_neighbours_keep_every_predicted_separation(backend):
    """Three neighbours fly at the hover point from three sides, 0.1 s apart, and past it 4-6 cm
    off at 0.6 m/s: for a while two or three half-spaces are active at once. Every separation
    predicted by a converged step holds to the solver tolerance.

    OSQP converges at every step. The ADMM (fixed penalties, 200 iterations) does not at many
    of them, already with one such neighbour (today's pair case): those steps are only counted
    here, the converged ones checked, and the figures reported with the benchmark."""
    n, steps = 15, 120
    params = dataclasses.replace(load_mpc_params(), horizon=n)
    ctrl = LinMpcController(params, backend=backend)
    prob = ctrl.problem
    t = np.arange(steps + n + 1) * params.control_period_s
    directions = np.array([[1.0, 0.0, 0.0], [-0.5, 0.85, 0.0], [-0.5, -0.85, 0.0]])
    offsets = np.array([[0.0, 0.0, 0.05], [0.0, 0.0, -0.04], [0.0, 0.0, 0.06]])
    crossing_s = np.array([0.4, 0.5, 0.6])
    paths = np.stack([off + np.outer(0.6 * (t - tc), -d) for d, off, tc in zip(directions, offsets, crossing_s)])
    x = np.zeros(12)
    worst_pred, checked_multi, unconverged = np.inf, 0, 0
    for i in range(steps):
        nb = paths[:, i : i + n + 1]
        n_active = int(np.max(ctrl.build_step(x, np.zeros((n + 1, 6)), nb).collision_active.sum(axis=1)))
        res = ctrl.step(i * params.control_period_s, x, np.zeros((n + 1, 6)), nb)
        assert not res.fallback_used, res.status
        if res.success:
            sep = np.linalg.norm(res.predicted_states[None, 1:, 0:3] - nb[:, 1:], axis=2)
            worst_pred = min(worst_pred, float(sep.min()))
            checked_multi += n_active >= 2
        else:
            unconverged += 1
        x = prob.a @ x + prob.b @ (res.u_sq / prob.u_hover_sq - 1.0)
    if backend == "osqp":
        assert unconverged == 0
    assert checked_multi >= 20, "test premise: many converged steps with several active half-spaces"
    # Solver tolerance 1e-4 (params) on the position residuals: separations hold to 1e-3.
    assert params.constraints.min_separation_m - 1e-3 <= worst_pred < params.constraints.min_separation_m + 0.01


def test_projection_on_halfspaces_equals_scipy_on_the_polyhedron():
    rng = np.random.default_rng(4)
    points = rng.normal(size=(30, 3)) * 0.1
    normals = rng.normal(size=(30, 4, 3))
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    normals[::7, 2] = normals[::7, 0]  # duplicated half-spaces
    # Non-empty by construction: a random point inside every half-space.
    inside = rng.normal(size=(30, 3)) * 0.1
    offsets = np.einsum("mki,mi->mk", normals, inside) - rng.uniform(0.0, 0.05, size=(30, 4))
    offsets[::7, 2] = offsets[::7, 0]
    offsets[::5, 1] = -np.inf  # a disabled half-space
    ours = project_on_halfspaces(points, normals, offsets)
    for m in range(points.shape[0]):
        live = np.isfinite(offsets[m])
        cons = {"type": "ineq", "fun": lambda h, m=m, live=live: normals[m, live] @ h - offsets[m, live],
                "jac": lambda h, m=m, live=live: normals[m, live]}
        sol = minimize(lambda h, m=m: 0.5 * np.sum((h - points[m]) ** 2), points[m], jac=lambda h, m=m: h - points[m],
                       constraints=[cons], method="SLSQP", options={"ftol": 1e-14, "maxiter": 500})
        assert sol.success, sol.message
        # SLSQP converges to ~1e-8 here; the projection is unique.
        np.testing.assert_allclose(ours[m], sol.x, atol=1e-7)
    assert np.sum(np.any(np.abs(ours - points) > 1e-9, axis=1)) >= 10, "test premise: many points move"


def test_bad_neighbour_inputs_name_the_field_and_the_shapes():
    ctrl = LinMpcController(tight_params(horizon=5))
    ref = np.zeros((6, 6))
    with pytest.raises(DataError, match=r"neighbour_positions.*\(K, 6, 3\).*\(2, 5, 3\)"):
        ctrl.step(0.0, np.zeros(12), ref, np.zeros((2, 5, 3)))
    nb = np.ones((3, 6, 3))
    with pytest.raises(DataError, match=r"lingp D.*\(3, 3, 3\).*got \(2, 3, 3\)"):
        ctrl.step(0.0, np.zeros(12), ref, nb, (np.zeros((2, 3, 3)), np.zeros(3)))
    with pytest.raises(DataError, match=r"lingp c.*\(3,\)"):
        ctrl.step(0.0, np.zeros(12), ref, nb, (np.zeros((3, 3, 3)), np.zeros((3, 3))))


def _bump_gp():
    """A GP mean with a clear gradient around d = (0, 0, 0.3) (downwash-like, z component)."""
    from lingp_mpc_ros.gp import GPModel, SquaredExponential

    support = np.array([[0.0, 0.0, 0.3], [0.05, 0.0, 0.2], [0.0, -0.05, 0.4]])
    return GPModel(SquaredExponential(1.0, [0.1, 0.1, 0.2]), support, np.array([-0.05, 0.02, -0.03]),
                   np.zeros((3, 3)), 1e-6, 2, 0, "exact")


def test_nmpc_force_models_sum_over_neighbours_with_their_jacobians():
    from lingp_mpc_ros.control.nmpc_force import FullGpForce, LinGpForce

    rng = np.random.default_rng(6)
    gp = _bump_gp()
    p = rng.normal(size=(5, 3)) * 0.02
    nb = np.array([[0.0, 0.0, 0.3], [0.04, 0.01, 0.25], [-0.02, -0.03, 0.35]])[:, None, :] + rng.normal(size=(3, 5, 3)) * 0.01
    mean = lambda d: gp.predict(d)[0]  # noqa: E731
    for force_model, truth in (
        (FullGpForce(gp), lambda pp: np.stack([np.zeros(5), np.zeros(5), sum(mean(nb[j] - pp) for j in range(3))], axis=1)),
        (LinGpForce(rng.normal(size=(3, 3, 3)), rng.normal(size=3)), None),
    ):
        if truth is None:
            d_mats, c = force_model.d, force_model.c
            truth = lambda pp, d_mats=d_mats, c=c: c + sum((nb[j] - pp) @ d_mats[j].T for j in range(3))  # noqa: E731
        f, jac = force_model.evaluate(p, nb)
        np.testing.assert_allclose(f, truth(p), rtol=1e-10, atol=1e-14)
        h = 1e-6
        fd = np.stack([(truth(p + h * e) - truth(p - h * e)) / (2 * h) for e in np.eye(3)], axis=2)
        # Central differences of smooth maps: error O(h^2) ~1e-12 relative to O(1) gradients.
        np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-8)


def test_nmpc_with_two_identical_neighbours_equals_one_with_doubled_terms():
    """MPC-LinGP: two neighbours 25 cm above (half-spaces built, inactive) with the same LinGP term
    each, against one with D and c doubled; the second controller's QP grows to two collision
    rows per step after a first step with one neighbour."""
    from lingp_mpc_ros.control.nmpc import NonlinearMpcController
    from lingp_mpc_ros.control.nmpc_params import NmpcParams, SqpSettings

    rng = np.random.default_rng(8)
    n = 10
    params = tight_params(horizon=n)
    osqp = dataclasses.replace(NmpcParams().osqp, eps_abs=1e-10, eps_rel=1e-10, max_iter=200000)
    nmpc_params = NmpcParams(variant="lingp", sqp=SqpSettings(max_iterations=30, tolerance=1e-6), osqp=osqp)
    x0 = np.zeros(12)
    x0[0:3] = [0.01, -0.01, 0.995]
    nb = np.tile([0.02, 0.0, 1.25], (1, n + 1, 1))
    d_mat, c_vec = rng.normal(size=(1, 3, 3)) * 0.05, np.array([0.0, 0.0, -0.04])
    ref = _hover_ref_at(n, 1.0)
    single = NonlinearMpcController(params, nmpc_params, horizon=n).step(0.0, x0, ref, nb, (2.0 * d_mat, 2.0 * c_vec))
    double = NonlinearMpcController(params, nmpc_params, horizon=n)
    assert double.step(0.0, x0, ref, nb, (d_mat, c_vec)).success
    double.reset()
    res = double.step(0.0, x0, ref, np.concatenate([nb, nb]), (np.concatenate([d_mat, d_mat]), 2.0 * c_vec))
    assert single.success and res.success and double.qp.slots == 2
    # SQP steps below 1e-6, QPs at ~1e-10: the same problem, 1e-5 on the normalized input.
    u_h = double.problem.u_hover_sq
    np.testing.assert_allclose(res.predicted_inputs_sq / u_h, single.predicted_inputs_sq / u_h, atol=1e-5)
    nominal = NonlinearMpcController(params, nmpc_params, horizon=n).step(0.0, x0, ref, nb)
    assert np.max(np.abs(nominal.u_sq - single.u_sq)) / u_h > 1e-3, "test premise: the force matters"


def _hover_ref_at(n, z):
    ref = np.zeros((n + 1, 6))
    ref[:, 2] = z
    return ref
