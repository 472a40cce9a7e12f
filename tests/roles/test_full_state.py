"""The full-state setpoint of an MPC plan, against the thrust written out by hand."""

from __future__ import annotations

import math

import numpy as np

from lingp_mpc_ros.model.quad_params import QuadrotorParams
from lingp_mpc_ros.roles.full_state import full_state_from_plan

MODEL = QuadrotorParams()


def _plan(rpy=(0.0, 0.0, 0.0), scale=1.0, n=5):
    x = np.zeros((n + 1, 12))
    x[:, 0:3] = np.arange(n + 1)[:, None] * np.array([0.01, 0.0, 0.002])  # distinct rows: the lead picks one
    x[:, 3:6] = rpy
    u = np.full((n, 4), MODEL.hover_input_radps2)
    u[2] *= scale
    return x, u


def test_hover_input_level_is_zero_acceleration_and_the_lead_row_is_taken():
    x, u = _plan()
    sp = full_state_from_plan(x, u, 2, MODEL)
    np.testing.assert_allclose(sp.acceleration_mps2, 0.0, atol=1e-12)
    np.testing.assert_array_equal(sp.position_m, x[2, 0:3])


def test_more_thrust_tilted_points_along_the_body_z_axis():
    # 20 % above hover, rolled by 0.2 rad: a = 1.2 g (0, -sin 0.2, cos 0.2) - g e_z (ZYX, roll about x).
    x, u = _plan(rpy=(0.2, 0.0, 0.0), scale=1.2)
    sp = full_state_from_plan(x, u, 2, MODEL)
    g = MODEL.gravity_mps2
    np.testing.assert_allclose(sp.acceleration_mps2, [0.0, -1.2 * g * math.sin(0.2), 1.2 * g * math.cos(0.2) - g],
                               atol=1e-9)


def test_a_non_finite_plan_step_gives_none():
    x, u = _plan()
    x[1, 7] = np.nan
    assert full_state_from_plan(x, u, 1, MODEL) is None
    assert full_state_from_plan(x, u, 2, MODEL) is not None
