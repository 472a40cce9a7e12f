"""Planner tests: boundary conditions, derivatives vs finite differences, swap and x* geometry."""

import numpy as np
import pytest

from lingp_mpc_ros.errors import DataError, ParameterError
from lingp_mpc_ros.planning import (
    MinJerkSegment,
    PassThroughParams,
    PiecewiseTrajectory,
    PlannerParams,
    SwapParams,
    plan_pass_through,
    plan_swap,
    quintic_coefficients,
)


def test_quintic_meets_general_boundary_conditions():
    rng = np.random.default_rng(0)
    p0, v0, a0, p1, v1, a1 = rng.normal(size=(6, 3))
    seg = MinJerkSegment(0.5, 2.0, quintic_coefficients(p0, v0, a0, p1, v1, a1, 2.0))
    p, v, a = seg.evaluate(np.array([0.5, 2.5]))
    np.testing.assert_allclose(np.stack([p[0], v[0], a[0], p[1], v[1], a[1]]), np.stack([p0, v0, a0, p1, v1, a1]), atol=1e-12)


def test_velocity_and_acceleration_match_finite_differences():
    seg = MinJerkSegment.rest_to_rest([0, 0, 1], [0.5, -0.2, 1.3], 0.0, 6.0)
    t = np.linspace(0.1, 5.9, 50)
    h = 1e-5
    p_plus, v_plus, _ = seg.evaluate(t + h)
    p_minus, v_minus, _ = seg.evaluate(t - h)
    _, v, a = seg.evaluate(t)
    # Central differences, error O(h^2): 1e-8 on values of order 0.1.
    np.testing.assert_allclose(v, (p_plus - p_minus) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(a, (v_plus - v_minus) / (2 * h), atol=1e-8)


def test_rest_to_rest_peak_speed_is_15_over_8_distance_over_time():
    seg = MinJerkSegment.rest_to_rest([0, 0, 0], [0.6, 0, 0], 0.0, 6.0)
    _, v, _ = seg.evaluate(np.linspace(0, 6, 6001))
    assert np.max(np.abs(v[:, 0])) == pytest.approx(15 / 8 * 0.6 / 6.0, rel=1e-9)


def test_swap_meets_endpoints_and_is_smooth():
    params = SwapParams(dz_m=0.3)
    plan = plan_swap(params)
    dt = PlannerParams().control_period_s
    lower, upper = plan.lower.sample(dt), plan.upper.sample(dt)
    assert lower.t_s[-1] == pytest.approx(params.hold_before_s + params.duration_s + params.hold_after_s)
    np.testing.assert_allclose(np.diff(lower.t_s), dt, atol=1e-12)
    # Exchange of x-y positions, heights kept, dz apart.
    np.testing.assert_allclose(lower.position_m[-1, :2], upper.position_m[0, :2], atol=1e-12)
    np.testing.assert_allclose(upper.position_m[-1, :2], lower.position_m[0, :2], atol=1e-12)
    np.testing.assert_allclose(upper.position_m[:, 2] - lower.position_m[:, 2], 0.3, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(lower.position_m[0, :2] - upper.position_m[0, :2]), params.separation_m)
    # Rest at both ends; continuous velocity and acceleration across the segment joints.
    for ref, traj in ((lower, plan.lower), (upper, plan.upper)):
        np.testing.assert_allclose(ref.velocity_mps[[0, -1]], 0.0, atol=1e-12)
        np.testing.assert_allclose(ref.acceleration_mps2[[0, -1]], 0.0, atol=1e-12)
        for t_joint in (params.hold_before_s, params.hold_before_s + params.duration_s):
            before, after = traj.evaluate(np.array([t_joint - 1e-9])), traj.evaluate(np.array([t_joint + 1e-9]))
            for b, a in zip(before[1:], after[1:]):
                np.testing.assert_allclose(b, a, atol=1e-7)
    # Halfway the upper drone is straight above the lower one.
    mid = params.hold_before_s + 0.5 * params.duration_s
    p_low, _, _ = plan.lower.evaluate(np.array([mid]))
    p_up, _, _ = plan.upper.evaluate(np.array([mid]))
    np.testing.assert_allclose(p_up[0] - p_low[0], [0.0, 0.0, 0.3], atol=1e-12)


def test_horizon_has_controller_layout():
    plan = plan_swap(SwapParams())
    ref = plan.lower.horizon(2.0, 20, 0.01)
    assert ref.shape == (21, 9)
    p, v, a = plan.lower.evaluate(np.array([2.1]))
    np.testing.assert_allclose(ref[10], np.concatenate([p[0], v[0], a[0]]))


def test_pass_through_reaches_relative_position():
    params = PassThroughParams()
    x_star = np.array([0.05, -0.02, 0.25])
    lower0, upper0 = np.array([-0.4, 0.0, 1.0]), np.array([0.4, 0.0, 1.4])
    plan = plan_pass_through(lower0, upper0, x_star, params)
    t = np.linspace(plan.t_meet_s, plan.t_leave_s, 11)
    rel = plan.upper.evaluate(t)[0] - plan.lower.evaluate(t)[0]
    np.testing.assert_allclose(rel, np.tile(x_star, (11, 1)), atol=1e-12)
    np.testing.assert_allclose(plan.lower.evaluate(np.array([plan.lower.t_end_s]))[0][0], lower0, atol=1e-12)
    np.testing.assert_allclose(plan.upper.evaluate(np.array([0.0]))[0][0], upper0, atol=1e-12)


def test_bad_inputs_are_named():
    with pytest.raises(ParameterError, match="duration_s"):
        SwapParams(duration_s=0.0)
    with pytest.raises(DataError, match="relative_position_m"):
        plan_pass_through(np.zeros(3), np.zeros(3), np.array([1.0, 2.0]), PassThroughParams())
    with pytest.raises(DataError, match="segment"):
        PiecewiseTrajectory([MinJerkSegment.rest_to_rest([0, 0, 0], [1, 0, 0], 0.0, 1.0), MinJerkSegment.rest_to_rest([1, 0, 0], [0, 0, 0], 2.0, 1.0)])
