"""The exported C step on the host (ctypes) against the Python ADMM and OSQP, and bad input.

Truths: the Python LinMpcController (float64, same algorithm) on the recorded closed-loop steps
of the package, OSQP (a different QP solver) on the same steps, and the Python half-space
projection for several neighbours.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from lingp_mpc_ros.control import LinMpcController, load_mpc_params, reference_states
from lingp_mpc_ros.errors import DataError, ParameterError
from lingp_mpc_ros.onchip.codegen import c_matvec, export_c, static_ram_bytes
from lingp_mpc_ros.onchip import host
from lingp_mpc_ros.onchip.host import CLinMpcController, step_arrays
from lingp_mpc_ros.onchip.onchip_params import load_onchip_params
from lingp_mpc_ros.onchip.record import RecordedSteps
from lingp_mpc_ros.onchip.target import default_recording

# float32 in C against float64 in Python, both stopping at the ADMM tolerance 1e-4 on the
# normalized input: the commands agree to ~1e-4 of hover; 1e-3 leaves room for the rounding
# of the residual test flipping an iteration. (The bound is 1e-2.)
AGREE_REL_HOVER = 1e-3


@pytest.fixture(scope="module")
def steps() -> RecordedSteps:
    return RecordedSteps.load(default_recording())


def _commands(ctrl, steps: RecordedSteps, horizon: int):
    results = [ctrl.step(0.0, *steps.step_args(i, horizon)) for i in range(len(steps))]
    return np.array([r.u_sq for r in results]), np.array([r.success for r in results])


@pytest.mark.parametrize("horizon", [20, 10])
def test_c_matches_python_admm_on_recorded_steps(steps, horizon):
    params = load_mpc_params()
    c_ctrl, py_ctrl = CLinMpcController(params, horizon), LinMpcController(params, "admm", horizon)
    u_c, ok_c = _commands(c_ctrl, steps, horizon)
    u_py, ok_py = _commands(py_ctrl, steps, horizon)
    hover = py_ctrl.problem.u_hover_sq
    assert np.max(np.abs(u_c - u_py)) / hover <= AGREE_REL_HOVER
    assert ok_c.all() and ok_py.all()
    # The recording exercises the LinGP term and the collision half-spaces.
    assert steps.has_lingp.all() and np.abs(steps.d_mat).max() > 0
    gaps = np.linalg.norm(steps.neighbours_m[:, 0, 1:] - steps.reference[:, None, 1:, 0:3], axis=-1)
    assert gaps.min() < params.constraints.collision_activation_m


def test_c_matches_osqp_where_both_converge(steps):
    params = load_mpc_params()
    c_ctrl, osqp_ctrl = CLinMpcController(params), LinMpcController(params, "osqp")
    u_c, ok_c = _commands(c_ctrl, steps, params.horizon)
    u_o, ok_o = _commands(osqp_ctrl, steps, params.horizon)
    both = ok_c & ok_o
    assert both.sum() >= len(steps) // 2
    # Two solvers at tolerance 1e-4 each (OSQP's relative to its scaling): 1 % of hover.
    assert np.max(np.abs(u_c[both] - u_o[both])) / osqp_ctrl.problem.u_hover_sq <= 1e-2


def test_c_matches_python_with_three_neighbours_on_active_halfspaces():
    """Neighbours around the drone make several half-spaces active at once: the C projection
    (active sets of up to 3) against the Python one, through the whole step."""
    params = load_mpc_params()
    n = 10
    c_ctrl, py_ctrl = CLinMpcController(params, n), LinMpcController(params, "admm", n)
    ref = np.zeros((n + 1, 9))
    ref[:, 2] = 1.0
    ref[:, 0] = np.linspace(0.0, 0.2, n + 1)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    nb = np.stack([np.hstack([0.25 - 0.1 * t, 0 * t, 1.0 + 0 * t]), np.hstack([0.1 + 0 * t, 0.12 + 0 * t, 1.05 + 0 * t]),
                   np.hstack([0.1 + 0 * t, -0.12 + 0 * t, 0.95 + 0 * t])])
    d_mat = np.stack([np.diag([0.0, 0.0, -0.02])] * 3)
    lingp = (d_mat, np.array([0.0, 0.0, -0.01]))
    rng = np.random.default_rng(7)
    x = np.zeros(12)
    x[2] = 1.0
    worst = 0.0
    for _ in range(15):
        rc, rp = c_ctrl.step(0.0, x, ref, nb, lingp), py_ctrl.step(0.0, x, ref, nb, lingp)
        worst = max(worst, np.max(np.abs(rc.u_sq - rp.u_sq)) / py_ctrl.problem.u_hover_sq)
        assert rc.iterations > 1
        x = x + rng.normal(scale=2e-3, size=12)
    assert worst <= AGREE_REL_HOVER


@pytest.mark.parametrize("width", [6, 9, 12])
def test_arrays_skip_the_python_checks_and_give_the_checked_paths_results(steps, monkeypatch, width):
    """The closed loop's float arrays go straight into the C buffers; the same steps with the
    state as a list take the checked path (step_arrays, as before the fast path): the commands,
    predictions, statuses and objectives are the same to the bit, for every reference width (a
    vertical acceleration added so that the input reference is not zero)."""
    checked = []

    def counted_step_arrays(*args):
        checked.append(1)
        return step_arrays(*args)

    monkeypatch.setattr(host, "step_arrays", counted_step_arrays)
    params = load_mpc_params()
    fast, slow = CLinMpcController(params), CLinMpcController(params)
    g = params.model.gravity_mps2
    for i in range(0, len(steps), 4):
        x, ref, nb, lingp = steps.step_args(i, params.horizon)
        ref = ref.copy()
        ref[:, 8] = 0.5 * np.sin(np.arange(params.horizon + 1) / 3.0 + i)
        x_ref, _ = reference_states(ref, params.horizon, g)
        ref = {6: ref[:, :6], 9: ref, 12: x_ref}[width]
        rf = fast.step(0.0, x, ref, nb, lingp)
        assert not checked
        rs = slow.step(0.0, x.tolist(), ref, nb, lingp)
        assert checked
        checked.clear()
        for name in ("u_sq", "predicted_states", "predicted_inputs_sq"):
            np.testing.assert_array_equal(getattr(rf, name), getattr(rs, name))
        assert (rf.iterations, rf.success, rf.objective) == (rs.iterations, rs.success, rs.objective)


def test_unrolled_matvec_leaves_out_zeros_and_keeps_float32_values():
    m = np.array([[1.0, 0.0, -2.5e-7], [0.0, 0.0, 0.0]])
    src = c_matvec("mv", m)
    row0 = re.search(r"y\[0\] = 1.0f \* x\[0\] \+ \((\S+)f\) \* x\[2\];", src)
    assert row0 is not None and "x[1]" not in src
    assert np.float32(float(row0.group(1))) == np.float32(-2.5e-7)
    assert "y[1] = 0.0f;" in src


def test_too_long_horizon_writes_nothing(tmp_path):
    onchip = load_onchip_params()
    n = next(n for n in range(1, 10_000)
             if static_ram_bytes(n, onchip.max_neighbours) + onchip.stack_bytes > onchip.ram_budget_bytes)
    out = tmp_path / "gen"
    with pytest.raises(ParameterError, match=rf"horizon = {n}: .* ram_budget_bytes = {onchip.ram_budget_bytes}"):
        export_c(out, load_mpc_params(), onchip, n)
    assert list(tmp_path.iterdir()) == []


def test_existing_output_is_refused_and_kept(tmp_path):
    (tmp_path / "keep.txt").write_text("x")
    with pytest.raises(ParameterError, match="not an empty directory"):
        export_c(tmp_path, load_mpc_params(), load_onchip_params(), 5)
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_bad_step_input_is_named():
    params = dataclasses.replace(load_mpc_params(), horizon=5)
    ctrl = CLinMpcController(params, onchip=dataclasses.replace(load_onchip_params(), max_neighbours=1))
    ref = np.zeros((6, 6))
    with pytest.raises(DataError, match="at most K_MAX = 1"):
        ctrl.step(0.0, np.zeros(12), ref, np.zeros((2, 6, 3)), (np.zeros((2, 3, 3)), np.zeros(3)))
    with pytest.raises(DataError, match="x: expected a finite array"):
        ctrl.step(0.0, np.full(12, np.nan), ref)
    # Arrays of the right shapes skip the Python checks; what C refuses, they name afterwards.
    nb, d_mat, c_n = np.zeros((6, 3)), np.zeros((3, 3)), np.zeros(3)
    bad = {"reference: contains non-finite": (np.zeros(12), np.full((6, 6), np.nan), nb, (d_mat, c_n)),
           "neighbour_positions: expected a finite": (np.zeros(12), ref, np.full((6, 3), np.inf), (d_mat, c_n)),
           "lingp D: expected a finite": (np.zeros(12), ref, nb, (np.full((3, 3), np.nan), c_n)),
           "lingp c: expected a finite": (np.zeros(12), ref, nb, (d_mat, np.full(3, np.nan)))}
    for message, args in bad.items():
        with pytest.raises(DataError, match=message):
            ctrl.step(0.0, *args)
    # The C side checks too (here reached directly, past the Python checks).
    with pytest.raises(DataError, match="set_reference: an input is not finite"):
        ctrl.c_step.set_inputs(np.full((6, 12), np.inf), np.zeros((5, 4)), np.zeros((0, 6, 3)), np.zeros((0, 3, 3)),
                               np.zeros(3))
