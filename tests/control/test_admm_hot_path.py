"""The ADMM's precomputed hot-path pieces against the operations written out here: the warm
start shift and the one-neighbour projection (random data, fixed seed)."""

import dataclasses

import numpy as np

from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.control.admm_backend import AdmmBackend, project_on_halfspaces
from lingp_mpc_ros.control.problem import MpcProblem, StepData
from lingp_mpc_ros.model.dynamics import NU, NX


def _backend(n):
    return AdmmBackend(MpcProblem(dataclasses.replace(load_mpc_params(), horizon=n)))


def test_shift_index_moves_every_block_one_step_and_repeats_the_last():
    n = 7
    vec = np.random.default_rng(3).normal(size=(NU + 2 + 3) * n)
    expected, start = [], 0
    for width in (NU, 2, 3):
        block = vec[start : start + n * width].reshape(n, width)
        expected.append(np.vstack([block[1:], block[-1:]]).ravel())
        start += n * width
    # An index gather is exact: equality without tolerance.
    assert np.array_equal(vec[_backend(n)._shift_idx], np.concatenate(expected))


def test_one_neighbour_projection_equals_the_general_projection():
    rng = np.random.default_rng(5)
    n = 9
    admm = _backend(n)
    normals = rng.normal(size=(n, 1, 3))
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    offsets = rng.normal(size=(n, 1))
    offsets[[1, 4]] = -np.inf  # two inactive steps: their positions pass unchanged
    normals[[1, 4]] = 0.0
    step = StepData(x0=np.zeros(NX), x_ref=np.zeros((n + 1, NX)), u_ref=np.zeros((n, NU)), w=np.zeros((n, NX)),
                    normals=normals, offsets_m=offsets)
    target = rng.normal(size=admm._n_slack)
    new_slack = target.copy()
    admm._position_projection(step)(target, new_slack)
    points = target[admm._n_box :].reshape(n, 3)
    expected = project_on_halfspaces(points, normals, offsets)
    # Same closed form, dot products summed in another order: rounding only.
    np.testing.assert_allclose(new_slack[admm._n_box :].reshape(n, 3), expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(new_slack[: admm._n_box], target[: admm._n_box])
    assert np.any(np.abs(expected - points) > 1e-3), "no half-space was violated: the test would not test"
