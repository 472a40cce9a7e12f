"""Nonlinear MPC tests against independent truths: the reference model's RK4 step, a
single-shooting finite-difference gradient (first-order optimality), the linear MPC near
hover, and constraint satisfaction."""

import dataclasses

import numpy as np
import pytest

from lingp_mpc_ros.control import LinMpcController, load_mpc_params
from lingp_mpc_ros.control.nmpc import NonlinearMpcController
from lingp_mpc_ros.control.nmpc_dynamics import BatchDynamics
from lingp_mpc_ros.control.nmpc_params import NmpcParams, SqpSettings
from lingp_mpc_ros.control.problem import StepData
from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.gp import GPModel, SquaredExponential, linearize
from lingp_mpc_ros.model import rk4_step
from tests.mpc_truth import clamped_lqr, hover_input_sq

N = 8


def _params(horizon=N, tilt=None):
    base = load_mpc_params()
    osqp = dataclasses.replace(base.osqp, eps_abs=1e-9, eps_rel=1e-9, max_iter=200000, polishing=True)
    cons = base.constraints if tilt is None else dataclasses.replace(base.constraints, tilt_max_rad=tilt)
    return dataclasses.replace(base, horizon=horizon, osqp=osqp, constraints=cons)


def _tight_nmpc(variant="lingp"):
    base = NmpcParams()
    osqp = dataclasses.replace(base.osqp, eps_abs=1e-10, eps_rel=1e-10, max_iter=200000, adaptive_rho=True)
    return NmpcParams(variant=variant, sqp=SqpSettings(max_iterations=30, tolerance=1e-6), osqp=osqp)


def _hover_ref(z=1.0, horizon=N):
    ref = np.zeros((horizon + 1, 6))
    ref[:, 2] = z
    return ref


def test_bad_variant_is_named():
    with pytest.raises(ParameterError, match="variant"):
        NmpcParams(variant="ipopt")


def test_batched_rk4_with_force_equals_the_reference_model():
    p = load_mpc_params().model
    dyn = BatchDynamics(p, 0.01)
    rng = np.random.default_rng(1)
    x = rng.normal(size=(6, 12)) * np.r_[[1.0] * 3, [0.3] * 3, [1.0] * 3, [2.0] * 3]
    u = rng.uniform(-0.5, 0.8, (6, 4))
    f = rng.normal(size=(6, 3)) * 0.05
    ours = dyn.step(x, u) + f @ dyn.force_matrix.T  # the force enters exactly affinely
    ref = np.array([rk4_step(x[i], p.hover_input_radps2 * (1 + u[i]), p, 0.01, f[i]) for i in range(6)])
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-13)
    # Jacobians: compare one column with a finite difference of the reference model (step 1e-5).
    _, a, b = dyn.linearize(x[:1], u[:1])
    e = np.zeros(12)
    e[4] = 1e-5
    fd = (rk4_step(x[0] + e, p.hover_input_radps2 * (1 + u[0]), p, 0.01) - rk4_step(x[0] - e, p.hover_input_radps2 * (1 + u[0]), p, 0.01)) / 2e-5
    np.testing.assert_allclose(a[0][:, 4], fd, atol=1e-7)


def _single_shooting_cost(ctrl, x0, ref, us, force_fn=None):
    """Cost of the inputs rolled out with the reference RK4 model (independent of the SQP)."""
    p = ctrl.problem
    model = ctrl.params.model
    x_ref, u_ref = None, None
    from lingp_mpc_ros.control.reference import reference_states

    x_ref, u_ref = reference_states(ref, ctrl.horizon, model.gravity_mps2)
    xs = [x0]
    for k in range(ctrl.horizon):
        force = None if force_fn is None else force_fn(xs[-1][0:3])
        xs.append(rk4_step(xs[-1], p.u_hover_sq * (1 + us[k]), model, ctrl.params.control_period_s, force))
    step = StepData(x0, x_ref, u_ref, np.zeros((ctrl.horizon, 12)), np.zeros((ctrl.horizon, 3)), np.full(ctrl.horizon, -np.inf))
    return p.objective(step, np.array(xs), us)


@pytest.mark.parametrize("with_force", [False, True])
def test_sqp_converges_to_a_stationary_point_of_the_nonlinear_problem(with_force):
    """Constraints inactive: the converged inputs zero the gradient of the single-shooting cost."""
    ctrl = NonlinearMpcController(_params(tilt=1.4), _tight_nmpc(), horizon=N)
    x0 = np.zeros(12)
    x0[0:3] = [0.03, -0.02, 0.97]
    x0[3:6] = [0.03, -0.02, 0.05]
    x0[6:9] = [0.05, 0.03, -0.03]
    ref = _hover_ref()
    nb = np.tile([0.0, 0.0, 1.3], (N + 1, 1)) if with_force else None
    d_mat = np.zeros((3, 3))
    d_mat[2] = [0.0, 0.0, 0.15]
    lingp = (d_mat, np.array([0.0, 0.0, -0.08])) if with_force else None
    res = ctrl.step(0.0, x0, ref, nb, lingp)
    assert res.success and res.status == "converged", res.status
    assert res.primal_residual < 1e-8
    us = res.predicted_inputs_sq / ctrl.problem.u_hover_sq - 1.0
    assert np.all(us > ctrl.problem.u_lo + 0.05) and np.all(us < ctrl.problem.u_hi - 0.05), "premise: inputs free"
    assert np.all(np.abs(res.predicted_states[:, 3:5]) < 1.3), "premise: tilt free"
    force_fn = (lambda p: np.array([0.0, 0.0, -0.08]) + d_mat @ (nb[0] - p)) if with_force else None
    h = 1e-6
    grad = np.zeros(us.size)
    grad0 = np.zeros(us.size)
    hover = np.zeros_like(us)
    for i in range(us.size):
        e = np.zeros(us.size)
        e[i] = h
        e = e.reshape(us.shape)
        grad[i] = (_single_shooting_cost(ctrl, x0, ref, us + e, force_fn) - _single_shooting_cost(ctrl, x0, ref, us - e, force_fn)) / (2 * h)
        grad0[i] = (_single_shooting_cost(ctrl, x0, ref, hover + e, force_fn) - _single_shooting_cost(ctrl, x0, ref, hover - e, force_fn)) / (2 * h)
    # The finite-difference noise floor is ~1e-8 relative; 1e-5 leaves margin.
    assert np.max(np.abs(grad)) < 1e-5 * np.max(np.abs(grad0))


def _odd_gp(d0):
    """A GP mean odd about a point near d0 along z: nearly linear around d0, nonzero there."""
    kernel = SquaredExponential(1.0, [0.5, 0.5, 0.5])
    centre = d0 - [0.0, 0.0, 0.1]  # inflection 10 cm below d0: a force at d0, little curvature
    support = np.array([centre + [0, 0, 0.4], centre - [0, 0, 0.4]])
    return GPModel(kernel, support, np.array([-0.2, 0.2]), np.zeros((2, 2)), 1e-6, 2, 0, "exact")


def test_fullgp_and_lingp_agree_on_a_nearly_linear_field_and_match_linmpc_near_hover():
    d0 = np.array([0.0, 0.0, 0.3])
    gp = _odd_gp(d0)
    lin = linearize(gp, d0)
    lingp = (lin.D, lin.c_n)
    assert abs(lin.c_n[2]) > 1e-3 and abs(lin.D[2, 2]) > 1e-2, "premise: a real force and gradient"
    x0 = np.zeros(12)
    x0[0:3] = [0.01, -0.01, 0.995]
    ref = _hover_ref()
    nb = np.tile([0.0, 0.0, 1.3], (N + 1, 1))
    params = _params()
    u_lingp = NonlinearMpcController(params, _tight_nmpc("lingp"), horizon=N).step(0.0, x0, ref, nb, lingp)
    u_full = NonlinearMpcController(params, _tight_nmpc("fullgp"), force_model=gp, horizon=N).step(0.0, x0, ref, nb)
    u_lin = LinMpcController(params, backend="osqp").step(0.0, x0, ref, nb, lingp)
    assert u_lingp.success and u_full.success and u_lin.success
    u_hover = NonlinearMpcController(params, _tight_nmpc(), horizon=N).problem.u_hover_sq
    # Both NMPC variants: differences only from the field's curvature over the ~1 cm range of d
    # (measured 1.05e-4 of hover).
    np.testing.assert_allclose(u_full.u_sq / u_hover, u_lingp.u_sq / u_hover, atol=3e-4)
    # NMPC vs LinMPC near hover: RK4 vs ZOH, the small nonlinearity, and d_k from the predicted
    # state (NMPC) vs from the reference (LinMPC). Measured 5.1e-3 of hover (0.4 %); bound 1e-2.
    np.testing.assert_allclose(u_lingp.u_sq / u_hover, u_lin.u_sq / u_hover, atol=1e-2)
    # The force is compensated: more collective thrust than the nominal NMPC (f_z < 0 here).
    assert lin.force_n(nb[0] - x0[0:3])[2] < -0.01, "premise: a downward force at the current d"
    nominal = NonlinearMpcController(params, _tight_nmpc("lingp"), horizon=N).step(0.0, x0, ref, nb)
    assert u_lingp.u_sq.sum() > nominal.u_sq.sum()


def test_constraints_hold_on_the_nonlinear_prediction():
    """Reference inside the neighbour and far away: rotor limits, tilt and separation respected."""
    params = dataclasses.replace(load_mpc_params(), horizon=12)
    ctrl = NonlinearMpcController(params, NmpcParams(sqp=SqpSettings(max_iterations=20, tolerance=1e-4)))
    x0 = np.zeros(12)
    x0[0:3] = [0.0, 0.0, 1.0]
    ref = np.zeros((13, 6))
    ref[:, 0] = 1.0  # 1 m sideways in 0.12 s: saturates tilt and rotors
    ref[:, 2] = 1.25  # and up into the neighbour
    nb = np.tile([0.15, 0.0, 1.3], (13, 1))
    for i in range(3):  # a few steps so the half-spaces follow the prediction
        res = ctrl.step(0.01 * i, x0, ref, nb)
    assert res.success, res.status
    p = ctrl.problem
    lo, hi = params.model.input_bounds_radps2
    assert np.all(res.predicted_inputs_sq >= lo - 1e-6 * p.u_hover_sq) and np.all(res.predicted_inputs_sq <= hi + 1e-6 * p.u_hover_sq)
    assert np.max(np.abs(res.predicted_states[1:, 3:5])) <= params.constraints.tilt_max_rad + 1e-4
    assert np.max(np.abs(res.predicted_states[1:, 3:5])) > 0.9 * params.constraints.tilt_max_rad, "premise: tilt active"
    # The linearized half-space is a tangent plane of the sphere: distances stay >= r_min (up to tolerance).
    dist = np.linalg.norm(res.predicted_states[1:, 0:3] - nb[1:], axis=1)
    assert np.min(dist) >= params.constraints.min_separation_m - 1e-3


def test_closed_loop_holds_hover_against_a_known_force():
    """FullGP with the true (constant) force model settles much closer than the nominal NMPC
    (the shared cost penalizes u - u_hover, so some offset remains by design)."""
    gp = GPModel(SquaredExponential(1.0, [50.0, 50.0, 50.0]), np.zeros((1, 3)), np.array([-0.05]), np.zeros((1, 1)), 1e-6)
    params = dataclasses.replace(load_mpc_params(), horizon=10)
    ref = _hover_ref(horizon=10)
    nb = np.tile([0.0, 0.0, 1.3], (11, 1))
    errors = {}
    for name, model in (("fullgp", gp), ("nominal", None)):
        ctrl = NonlinearMpcController(params, variant="fullgp", force_model=model)
        x = np.zeros(12)
        x[0:3] = [0.05, 0.0, 0.95]
        for i in range(200):
            res = ctrl.step(0.01 * i, x, ref, nb)
            assert res.success, res.status
            f_true = np.array([0.0, 0.0, gp.predict(nb[0] - x[0:3])[0][0]])
            x = rk4_step(x, res.u_sq, params.model, 0.01, f_true)
        assert np.linalg.norm(x[6:9]) < 1e-3  # settled
        errors[name] = np.linalg.norm(x[0:3] - [0.0, 0.0, 1.0])
    assert errors["fullgp"] < 0.5 * errors["nominal"], errors


def test_qp_failure_falls_back_to_the_clamped_lqr():
    """A neighbour sitting on the drone makes the first SQP subproblem infeasible: the command is
    the clamped LQR of the hover model (truth: scipy's DARE on the independent model of
    tests/mpc_truth.py), the prediction is NaN and the result says so."""
    params = _params()
    ctrl = NonlinearMpcController(params, _tight_nmpc())
    x0 = np.zeros(12)
    x0[0] = 0.5  # large enough that the LQR command saturates
    nb = np.tile(x0[0:3] + [0.0, 0.0, 0.01], (N + 1, 1))
    res = ctrl.step(0.0, x0, np.zeros((N + 1, 6)), nb)
    assert res.status.startswith("qp_failed") and "infeasible" in res.status, res.status
    assert res.fallback_used and not res.success
    assert np.all(np.isnan(res.predicted_states))
    np.testing.assert_allclose(res.u_sq, hover_input_sq(params.model) * (1.0 + clamped_lqr(params, x0)), rtol=1e-6)
    lo, hi = params.model.input_bounds_radps2
    assert np.any(np.isclose(res.u_sq, hi)) or np.any(np.isclose(res.u_sq, lo)), "premise: clamped"


def test_sqp_out_of_iterations_reports_failure_and_uses_the_iterate():
    """One Gauss-Newton step from the reference cannot converge on a 0.5 m error: ``success`` is
    false, there is no fallback, and the command is the iterate's first input within the rotor limits."""
    params = _params()
    nmpc = NmpcParams(sqp=SqpSettings(max_iterations=1, tolerance=1e-9), osqp=_tight_nmpc().osqp)
    ctrl = NonlinearMpcController(params, nmpc)
    x0 = np.zeros(12)
    x0[0] = 0.5
    res = ctrl.step(0.0, x0, _hover_ref(z=0.0), None)
    assert res.status == "max_iterations" and res.iterations == 1
    assert not res.success and not res.fallback_used
    lo, hi = params.model.input_bounds_radps2
    np.testing.assert_allclose(res.u_sq, np.clip(res.predicted_inputs_sq[0], lo, hi), rtol=1e-12)
    assert res.primal_residual > 1e-6  # the nonlinear defect the missing iterations would have closed


def _se_mean(d, support, weights, variance, lengthscale):
    """Hand-written SE-kernel GP mean at offsets d (S, 3): sum_m w_m s2 exp(-|(d - s_m) / l|^2 / 2)."""
    r = (d[:, None, :] - support[None]) / np.asarray(lengthscale)
    return (variance * np.exp(-0.5 * np.sum(r**2, axis=2))) @ weights


# Two type-pair components with different fields: a small drone under a small one, and under a large one.
_PAIRS = {("small", "small"): (np.array([[0.0, 0.0, 0.3], [0.05, 0.0, 0.45]]), np.array([-0.08, 0.03]), 0.9, [0.1, 0.1, 0.2]),
          ("small", "large"): (np.array([[0.0, 0.02, 0.35]]), np.array([-0.3]), 1.1, [0.15, 0.12, 0.25])}


def _pair_model():
    from lingp_mpc_ros.gp.swarm_model import SwarmForceModel

    comps = {k: GPModel(SquaredExponential(s2, ls), sup, w, np.zeros((w.size, w.size)), 1e-6, 2, 0, "exact")
             for k, (sup, w, s2, ls) in _PAIRS.items()}
    return SwarmForceModel(comps)


def _true_pair_force(p, nb, sources):
    """(S,) f_z on the small receiver at p (S, 3): each neighbour's own component, summed."""
    return sum(_se_mean(nb[j] - p, *_PAIRS[("small", src)]) for j, src in enumerate(sources))


def test_fullgp_sums_each_neighbours_own_type_pair_component():
    """Force and Jacobian of the per-neighbour GP sum vs the hand-written sum and its central differences."""
    from lingp_mpc_ros.control.nmpc_force import FullGpForce

    model = _pair_model()
    rng = np.random.default_rng(3)
    p = rng.normal(size=(5, 3)) * 0.05 + [0.0, 0.0, 1.0]
    nb = np.stack([p + [0.02, 0.0, 0.32], p + [-0.03, 0.04, 0.4]]) + rng.normal(size=(2, 5, 3)) * 0.02
    sources = ("small", "large")
    force, jac = FullGpForce([model.component("small", s) for s in sources]).evaluate(p, nb)
    truth = _true_pair_force(p, nb, sources)
    np.testing.assert_allclose(force[:, 2], truth, rtol=1e-12, atol=1e-15)
    assert np.all(force[:, 0:2] == 0.0)
    assert np.min(np.abs(truth - _true_pair_force(p, nb, ("small", "small")))) > 1e-2, "premise: the pairs differ"
    h = 1e-6  # central differences: error ~h^2 * f''' ~ 1e-10 N/m here, far below the 1e-7 bound
    for c in range(3):
        e = np.zeros(3)
        e[c] = h
        fd = (_true_pair_force(p + e, nb, sources) - _true_pair_force(p - e, nb, sources)) / (2 * h)
        np.testing.assert_allclose(jac[:, 2, c], fd, atol=1e-7)


def test_fullgp_controller_predicts_with_each_neighbours_component_by_name():
    """The converged prediction satisfies x_k+1 = RK4(x_k, u_k, f_true(p_k)) with f_true the
    hand-written sum of the named neighbours' components, and not with the components swapped."""
    params = _params()
    model = _pair_model()
    types = {"me": "small", "a": "small", "b": "large"}
    ctrl = NonlinearMpcController(params, _tight_nmpc("fullgp"), force_model=model, horizon=N, drone="me",
                                  vehicle_types=types)
    x0 = np.zeros(12)
    x0[0:3] = [0.0, 0.0, 1.0]
    nb = np.stack([np.tile([0.02, 0.0, 1.3], (N + 1, 1)), np.tile([-0.02, 0.03, 1.36], (N + 1, 1))])
    res = ctrl.step(0.0, x0, _hover_ref(), nb, neighbour_names=("a", "b"))
    assert res.success, res.status

    def defect(sources):
        xs, us = res.predicted_states, res.predicted_inputs_sq
        f = _true_pair_force(xs[:-1, 0:3], nb[:, :N], sources)
        nxt = np.array([rk4_step(xs[k], us[k], params.model, params.control_period_s, [0.0, 0.0, f[k]]) for k in range(N)])
        return float(np.max(np.abs(nxt - xs[1:])))

    # SQP tolerance 1e-6 on the defect (state units); measured 2e-10 with the right assignment and
    # 5e-3 with the components swapped (f_z differs by 14 mN).
    assert defect(("small", "large")) < 1e-6
    assert defect(("large", "small")) > 1e-4
    with pytest.raises(ParameterError, match="neighbour_names"):
        ctrl.step(0.0, x0, _hover_ref(), nb, neighbour_names=("a",))
    # No neighbour in range (e.g. no fresh pose yet): no force, as the nominal NMPC.
    alone = NonlinearMpcController(params, _tight_nmpc("fullgp"), force_model=model, horizon=N, drone="me",
                                   vehicle_types=types).step(0.0, x0, _hover_ref(), None, neighbour_names=())
    nominal = NonlinearMpcController(params, _tight_nmpc("fullgp"), horizon=N).step(0.0, x0, _hover_ref())
    assert alone.success and np.array_equal(alone.u_sq, nominal.u_sq)
