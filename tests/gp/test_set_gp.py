"""The set-kernel GP over typed neighbours, the swarm force model and its I/O, against independent truths."""

from __future__ import annotations

import numpy as np
import pytest

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata import InteractionSamples
from lingp_mpc_ros.gp import GPConfig, GPModel, RationalQuadratic, SquaredExponential, fit_gp, linearize
from lingp_mpc_ros.gp.set_kernel import set_data, set_gram
from lingp_mpc_ros.gp.set_regression import build_swarm_model, fit_set_gp, nll_set_dtc, nll_set_exact
from lingp_mpc_ros.gp.swarm_model import SwarmForceModel
from lingp_mpc_ros.gp.training import fit_force_model
from tests.gp.test_gp import _central

TYPES = ("small", "large")


def _rows(n, k, seed, empty_rows=3):
    """Random typed rows: (d (N, K, 3) with NaN padding, mask, receiver (N,), source (N, K) with "" padding)."""
    rng = np.random.default_rng(seed)
    d = rng.uniform(-0.3, 0.3, (n, k, 3))
    mask = rng.random((n, k)) < 0.7
    mask[:empty_rows] = False  # K = 0 rows
    recv = rng.choice(TYPES, n).astype(object)
    src = np.where(mask, rng.choice(TYPES, (n, k)), "").astype(object)
    d[~mask] = np.nan
    return d, mask, recv, src


def _brute_gram(kernels_by_key, d, mask, recv, src):
    n = d.shape[0]
    out = np.zeros((n, n))
    for a in range(n):
        for b in range(n):
            for j in np.flatnonzero(mask[a]):
                for m in np.flatnonzero(mask[b]):
                    key = (recv[a], src[a, j])
                    if key == (recv[b], src[b, m]):
                        out[a, b] += kernels_by_key[key](d[a, j][None], d[b, m][None])[0, 0]
    return out


def _kernels(data):
    return [RationalQuadratic(0.5 + 0.2 * i, [0.2 + 0.05 * i, 0.3, 0.4], 1.0 + i) for i in range(len(data.keys))]


def test_set_gram_equals_a_double_loop_over_slots():
    d, mask, recv, src = _rows(14, 3, seed=1)
    data = set_data(d, mask, recv, src)
    kernels = _kernels(data)
    truth = _brute_gram(dict(zip(data.keys, kernels)), d, mask, recv, src)
    np.testing.assert_allclose(set_gram(kernels, data, data), truth, rtol=1e-12, atol=1e-14)
    assert np.all(truth[:3] == 0)  # K = 0 rows: no prior covariance, noise only


def test_permuting_slots_changes_nothing():
    d, mask, recv, src = _rows(25, 3, seed=2)
    y = np.random.default_rng(0).normal(size=25)
    rng = np.random.default_rng(3)
    perm = np.array([rng.permutation(3) for _ in range(25)])
    dp, mp, sp = (np.take_along_axis(a, perm[:, :, None] if a.ndim == 3 else perm, axis=1) for a in (d, mask, src))
    data, data_p = set_data(d, mask, recv, src), set_data(dp, mp, recv, sp)
    kernels = _kernels(data)
    np.testing.assert_allclose(set_gram(kernels, data_p, data_p), set_gram(kernels, data, data), atol=1e-14)
    model = build_swarm_model(kernels, 1e-3, data, y, None, 1e-10)
    model_p = build_swarm_model(kernels, 1e-3, data_p, y, None, 1e-10)
    mu, var = model.predict_rows(recv, src, d, mask)
    mu_p, var_p = model_p.predict_rows(recv, sp, dp, mp)
    np.testing.assert_allclose(mu_p, mu, atol=1e-10)  # round-off of two factorizations only
    np.testing.assert_allclose(var_p, var, atol=1e-10)


@pytest.mark.parametrize("which", ["exact", "dtc"])
def test_set_likelihood_gradient_matches_finite_differences(which):
    d, mask, recv, src = _rows(40, 3, seed=4)
    y = np.random.default_rng(5).normal(0, 0.3, 40)
    data = set_data(d, mask, recv, src)
    kernels = [RationalQuadratic(0.5, [0.2, 0.3, 0.4], 1.5), SquaredExponential(0.3, [0.25, 0.2, 0.35]),
               RationalQuadratic(0.2, [0.3, 0.3, 0.3], 0.7), SquaredExponential(0.6, [0.4, 0.3, 0.2])][:len(data.keys)]
    z = [x[::3] for x in data.x_m]
    sizes = np.cumsum([0] + [k.theta.size for k in kernels])

    def unpack(phi):
        return [k.with_theta(phi[a:b]) for k, a, b in zip(kernels, sizes[:-1], sizes[1:])]

    def nll(phi, grad=False):
        if which == "exact":
            return nll_set_exact(unpack(phi), phi[-1], data, y, with_grad=grad)
        return nll_set_dtc(unpack(phi), phi[-1], data, y, z, with_grad=grad)

    phi = np.concatenate([k.theta for k in kernels] + [[np.log(0.05)]])
    # central differences, h = 1e-5 in log space: truncation ~h^2, round-off ~1e-16 / h
    np.testing.assert_allclose(nll(phi, True)[1], _central(nll, phi, 1e-5), rtol=1e-5, atol=1e-6)


def _pair_samples(n, seed):
    rng = np.random.default_rng(seed)
    d = np.column_stack([rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n), rng.uniform(-0.1, 0.6, n)])
    fz = -0.08 * np.exp(-(d[:, 0] ** 2 + d[:, 1] ** 2) / 0.003) * np.exp(-((d[:, 2] - 0.25) ** 2) / 0.05)
    f = np.zeros((n, 3))
    f[:, 2] = fz + 0.002 * rng.normal(size=n)
    return InteractionSamples(d[:, None, :], f, np.arange(n) * 0.01, np.full(n, "cf1", dtype=object))


@pytest.mark.parametrize("method", ["exact", "sparse"])
def test_one_neighbour_one_pair_equals_the_pair_fit(method):
    s = _pair_samples(300, seed=11)
    cfg = GPConfig(method=method, num_inducing=25, restarts=1)
    pair = fit_gp(s.pair_d_m, s.f_a_n[:, 2], cfg)
    swarm = fit_force_model(s, cfg)
    assert list(swarm.swarm.components) == [("*", "*")] and swarm.model is not None
    # Same data, start points and optimiser: the same optimum up to L-BFGS-B's tolerance (measured 1e-10).
    np.testing.assert_allclose(swarm.model.kernel.theta, pair.model.kernel.theta, atol=1e-4)
    assert swarm.model.noise_variance_n2 == pytest.approx(pair.model.noise_variance_n2, rel=1e-4)
    assert swarm.nll == pytest.approx(pair.nll, abs=1e-6 * abs(pair.nll))
    q = np.random.default_rng(1).uniform([-0.2, -0.2, -0.1], [0.2, 0.2, 0.6], (50, 3))
    (m0, v0), (m1, v1) = pair.model.predict(q), swarm.model.predict(q)
    np.testing.assert_allclose(m1, m0, atol=1e-5 * np.abs(m0).max())
    np.testing.assert_allclose(v1, v0, atol=1e-5 * v0.max())


def test_predictor_form_equals_the_direct_posterior():
    d, mask, recv, src = _rows(30, 2, seed=6)
    y = np.random.default_rng(7).normal(0, 0.2, 30)
    data = set_data(d, mask, recv, src)
    kernels = _kernels(data)
    by_key = dict(zip(data.keys, kernels))
    s2 = 0.01
    model = build_swarm_model(kernels, s2, data, y, None, 1e-12)
    kinv = np.linalg.inv(_brute_gram(by_key, d, mask, recv, src) + s2 * np.eye(30))

    def cov_with_data(r_type, slots):
        """cov(sum_j g_(r, s_j)(x_j), y_n) by a loop over the data's slots."""
        out = np.zeros(30)
        for n in range(30):
            for j in np.flatnonzero(mask[n]):
                for s_type, x in slots:
                    if (recv[n], src[n, j]) == (r_type, s_type):
                        out[n] += by_key[(r_type, s_type)](x[None], d[n, j][None])[0, 0]
        return out

    query = [("small", [("small", np.array([0.02, 0.0, 0.2])), ("large", np.array([-0.1, 0.05, 0.1]))]),
             ("large", [("small", np.array([0.0, 0.1, 0.15]))]),
             ("small", [("small", np.array([0.05, 0.0, 0.1])), ("small", np.array([0.0, -0.05, 0.3]))])]
    for r_type, slots in query:
        c = cov_with_data(r_type, slots)
        prior = sum(by_key[(r_type, a)](xa[None], xb[None])[0, 0] for a, xa in slots for b, xb in slots if a == b)
        mean, var = model.predict(r_type, [t for t, _ in slots], np.array([x for _, x in slots]))
        assert mean == pytest.approx(float(c @ kinv @ y), abs=1e-9)
        assert var == pytest.approx(prior - float(c @ kinv @ c), abs=1e-9)
    # one component alone, through the plain GPModel (what linearize uses)
    comp = model.component("small", "large")
    x = np.array([-0.1, 0.05, 0.1])
    c = cov_with_data("small", [("large", x)])
    assert comp.predict(x)[0][0] == pytest.approx(float(c @ kinv @ y), abs=1e-9)
    assert linearize(comp, x).c_n[2] + linearize(comp, x).D[2] @ x == pytest.approx(float(c @ kinv @ y), abs=1e-9)


def test_rows_without_neighbours_do_not_move_the_components():
    d, mask, recv, src = _rows(30, 2, seed=8, empty_rows=0)
    y = np.random.default_rng(9).normal(0, 0.2, 30)
    data = set_data(d, mask, recv, src)
    kernels = _kernels(data)
    pad = lambda a, v: np.concatenate([a, np.full((5,) + a.shape[1:], v, dtype=a.dtype)])
    more = set_data(pad(d, np.nan), pad(mask, False), pad(recv, "small"), pad(src, ""))
    a = build_swarm_model(kernels, 0.01, data, y, None, 1e-12)
    b = build_swarm_model(kernels, 0.01, more, np.concatenate([y, [1.0, -2.0, 0.5, 3.0, -1.0]]), None, 1e-12)
    for key in a.components:
        np.testing.assert_allclose(b.components[key].weights, a.components[key].weights, atol=1e-12)
        np.testing.assert_allclose(b.components[key].variance_matrix, a.components[key].variance_matrix, atol=1e-12)


def _two_type_truth(d, recv, src):
    """Known components: a large source pushes 3x harder, a large receiver feels half."""
    bump = -0.08 * np.exp(-(d[..., 0] ** 2 + d[..., 1] ** 2) / 0.01) * np.exp(-((d[..., 2] - 0.2) ** 2) / 0.03)
    gain = np.where(src == "large", 3.0, 1.0) * np.where(recv[:, None] == "large", 0.5, 1.0)
    return np.nansum(np.where(src != "", gain * bump, 0.0), axis=1)


@pytest.mark.parametrize("method", ["exact", "sparse"])
def test_two_types_recover_their_known_components(method):
    rng = np.random.default_rng(12)

    def draw(n):
        d = np.stack([rng.uniform(-0.15, 0.15, (n, 2)), rng.uniform(-0.15, 0.15, (n, 2)), rng.uniform(-0.1, 0.5, (n, 2))], -1)
        mask = rng.random((n, 2)) < 0.75
        recv = rng.choice(TYPES, n).astype(object)
        src = np.where(mask, rng.choice(TYPES, (n, 2)), "").astype(object)
        d[~mask] = np.nan
        return d, mask, recv, src

    d, mask, recv, src = draw(700)
    y = _two_type_truth(d, recv, src) + 0.003 * rng.normal(size=700)
    res = fit_set_gp(d, mask, y, recv, src, GPConfig(method=method, num_inducing=60, restarts=0))
    assert set(res.swarm.components) == {(r, s) for r in TYPES for s in TYPES}
    assert res.n_empty_rows == int((~mask.any(axis=1)).sum())
    dq, mq, rq, sq = draw(300)
    truth = _two_type_truth(dq, rq, sq)
    mu, _ = res.swarm.predict_rows(rq, sq, dq, mq)
    # peak force 0.24 N (large on small), noise 0.003 N: held-out RMS error < 0.005 N (measured 0.0025 exact,
    # 0.0023 sparse); each component's peak within 15 % of the truth (measured at most 10.5 %)
    rms = float(np.sqrt(np.mean((mu - truth) ** 2)))
    assert rms < 0.005, rms
    peak = np.array([[0.0, 0.0, 0.2]])
    for (r, s), comp in res.swarm.components.items():
        want = -0.08 * (3.0 if s == "large" else 1.0) * (0.5 if r == "large" else 1.0)
        assert comp.predict(peak)[0][0] == pytest.approx(want, abs=0.15 * abs(want)), (r, s)


def test_save_load_round_trip_and_pair_files(tmp_path):
    d, mask, recv, src = _rows(40, 2, seed=13)
    y = np.random.default_rng(14).normal(0, 0.2, 40)
    res = fit_set_gp(d, mask, y, recv, src, GPConfig(method="sparse", num_inducing=8, restarts=0))
    swarm = res.swarm.with_model_version(4)
    back = SwarmForceModel.load(swarm.save(tmp_path / "s.npz"))
    assert back.model_version == 4 and back.support == swarm.support and list(back.components) == list(swarm.components)
    for key, comp in swarm.components.items():
        for field, value in comp.to_dict().items():
            np.testing.assert_array_equal(np.asarray(back.components[key].to_dict()[field]), np.asarray(value), err_msg=field)
    np.testing.assert_array_equal(back.predict_rows(recv, src, d, mask)[1], swarm.predict_rows(recv, src, d, mask)[1])
    with pytest.raises(DataError, match="expected one"):
        GPModel.load(tmp_path / "s.npz")
    # a pair model file of the one-component version loads as ("*", "*") and stays a GPModel file
    pair = fit_gp(d[mask][:, :3], np.random.default_rng(0).normal(size=int(mask.sum())), GPConfig(num_inducing=6)).model
    path = pair.save(tmp_path / "pair.npz")
    legacy = SwarmForceModel.load(path)
    assert list(legacy.components) == [("*", "*")] and legacy.component("small", "large") is legacy.components[("*", "*")]
    np.testing.assert_array_equal(GPModel.load(path).weights, pair.weights)
    # the sum of two neighbours through one component: var = k11 + k22 + 2 k12 - (k1 + k2) S (k1 + k2)^T
    x = np.array([[0.05, 0.0, 0.1], [-0.1, 0.02, 0.2]])
    kz = pair.kernel(x, pair.support_m).sum(axis=0)
    want_var = pair.kernel(x, x).sum() - kz @ pair.variance_matrix @ kz
    mean, var = legacy.predict("small", ["small", "large"], x)
    assert mean == pytest.approx(pair.predict(x)[0].sum(), abs=1e-12) and var == pytest.approx(want_var, abs=1e-12)
    bad = {k: v for k, v in swarm.to_arrays().items()}
    bad["swarm_format_version"] = np.asarray(9)
    with pytest.raises(DataError, match="swarm_format_version 9"):
        SwarmForceModel.from_arrays(bad)


def test_a_pair_without_component_is_a_clear_error():
    d, mask, recv, src = _rows(30, 1, seed=15)
    recv[:] = "small"
    src[mask[:, 0], 0] = "small"
    res = fit_set_gp(d, mask, np.random.default_rng(0).normal(size=30), recv, src, GPConfig(num_inducing=5, restarts=0))
    with pytest.raises(DataError, match="receiver type 'small' and source type 'large'"):
        res.swarm.component("small", "large")
    assert res.swarm.component("*", "*") is res.swarm.components[("small", "small")]  # unspecified = the only one
    report = res.report()
    assert report["components"][0]["rows"] == int(mask.sum()) and report["rows_without_neighbours"] == int((~mask).sum())


def test_bad_set_inputs_name_the_row_and_slot():
    d, mask, recv, src = _rows(10, 2, seed=16, empty_rows=0)
    r, j = np.argwhere(mask)[2]
    d[r, j, 1] = np.nan
    with pytest.raises(DataError, match=f"first row {r} slot {j}"):
        fit_set_gp(d, mask, np.zeros(10), recv, src)
    with pytest.raises(DataError, match=r"expected shape \(10,\)"):
        fit_set_gp(d, mask, np.zeros(9), recv, src)
    with pytest.raises(DataError, match="none of the 6 rows has a neighbour"):
        fit_set_gp(d[:6], np.zeros((6, 2), bool), np.zeros(6), recv[:6], src[:6])
