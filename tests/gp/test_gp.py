"""Kernels, GP regression, LinGP, model I/O and the real-data hold-out."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp import (
    GPConfig,
    GPModel,
    RationalQuadratic,
    SquaredExponential,
    build_model,
    fit_gp,
    linearize,
    nll_dtc,
    nll_exact,
)

KERNELS = [
    RationalQuadratic(0.7, [0.3, 0.5, 0.8], 1.7),
    SquaredExponential(1.3, [0.4, 0.2, 0.6]),
    RationalQuadratic(0.7, [0.3, 0.5, 0.8], 1.7) + SquaredExponential(0.2, [0.9, 0.3, 0.4]),
]


def _central(f, x0, h):
    out = []
    for i in range(x0.size):
        e = np.zeros_like(x0)
        e[i] = h
        out.append((f(x0 + e) - f(x0 - e)) / (2 * h))
    return np.array(out)


@pytest.mark.parametrize("kernel", KERNELS, ids=lambda k: k.spec)
def test_kernel_gradients_match_finite_differences(kernel):
    rng = np.random.default_rng(3)
    x1, x2 = rng.normal(size=(4, 3)), rng.normal(size=(5, 3))
    # hyper-parameters: central differences, h = 1e-6 in log space; rel. error < 1e-6
    fd = _central(lambda th: kernel.with_theta(th)(x1, x2), kernel.theta, 1e-6)
    np.testing.assert_allclose(kernel.grad_log_params(x1, x2), fd, rtol=1e-6, atol=1e-9)
    # inputs: d k(x1_i, x2_j)/d x1_i
    gi = kernel.grad_inputs(x1, x2)
    for i in range(x1.shape[0]):
        fdi = _central(lambda xi: kernel(xi[None], x2)[0], x1[i], 1e-6)  # (D, N2)
        np.testing.assert_allclose(gi[i], fdi.T, rtol=1e-6, atol=1e-9)


def _toy(n, seed=0, noise=0.01):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, size=(n, 3))
    f = lambda x: np.sin(2 * x[:, 0]) * np.cos(x[:, 1]) + 0.5 * x[:, 2] ** 2
    return x, f(x) + noise * rng.normal(size=n), f


@pytest.mark.parametrize("which", ["exact", "dtc"])
def test_marginal_likelihood_gradient(which):
    x, y, _ = _toy(60)
    k = RationalQuadratic(0.5, [0.6, 0.7, 0.9], 2.0)
    log_noise = np.log(1e-3)
    z = x[::3]

    def f(phi):
        kk = k.with_theta(phi[:-1])
        return nll_exact(kk, phi[-1], x, y, with_grad=False) if which == "exact" else \
            nll_dtc(kk, phi[-1], x, y, z, with_grad=False)

    phi = np.concatenate([k.theta, [log_noise]])
    grad = (nll_exact(k, log_noise, x, y) if which == "exact" else nll_dtc(k, log_noise, x, y, z))[1]
    np.testing.assert_allclose(grad, _central(f, phi, 1e-5), rtol=1e-5, atol=1e-5)


def test_sparse_equals_exact_when_inducing_are_training_inputs():
    x, y, _ = _toy(40, noise=0.05)
    k = RationalQuadratic(0.5, [0.6, 0.7, 0.9], 2.0)
    s2 = 0.05**2
    exact = build_model(k, s2, x, y, None, 1e-10)
    sparse = build_model(k, s2, x, y, x, 1e-10)
    xq = np.random.default_rng(9).uniform(-1, 1, size=(25, 3))
    (me, ve), (ms, vs) = exact.predict(xq), sparse.predict(xq)
    np.testing.assert_allclose(ms, me, atol=1e-7)  # differences only from round-off in two factorizations
    np.testing.assert_allclose(vs, ve, atol=1e-7)
    np.testing.assert_allclose(sparse.mean_gradient(xq), exact.mean_gradient(xq), atol=1e-6)
    le = nll_exact(k, np.log(s2), x, y)
    ls = nll_dtc(k, np.log(s2), x, y, x, jitter=1e-10)
    assert ls[0] == pytest.approx(le[0], abs=1e-6)
    np.testing.assert_allclose(ls[1], le[1], atol=1e-5)


@pytest.mark.parametrize("method", ["exact", "sparse"])
def test_gp_recovers_smooth_function(method):
    x, y, f = _toy(300, noise=0.01)
    res = fit_gp(x, y, GPConfig(method=method, num_inducing=60, restarts=0))
    assert res.success
    xq = np.random.default_rng(5).uniform(-0.9, 0.9, size=(200, 3))
    mu, var = res.model.predict(xq)
    rmse = float(np.sqrt(np.mean((mu - f(xq)) ** 2)))
    # function range ~2.5; stated error: RMSE < 0.03 (exact) / 0.05 (60 inducing points)
    assert rmse < (0.03 if method == "exact" else 0.05)
    # calibrated-ish: the true function lies within 3 sigma (+noise) for >= 95 % of points
    z = np.abs(mu - f(xq)) / np.sqrt(var + res.model.noise_variance_n2)
    assert np.mean(z < 3) >= 0.95
    # analytic mean gradient vs central differences of the predictive mean
    g = res.model.mean_gradient(xq[:5])
    for i in range(5):
        fd = _central(lambda p: res.model.predict(p[None])[0][0], xq[i], 1e-4)
        np.testing.assert_allclose(g[i], fd, rtol=1e-4, atol=1e-6)  # h = 1e-4: truncation ~h^2 f'''


def _downwash_model():
    """A GP fitted to a known downwash-like bump, for LinGP tests."""
    rng = np.random.default_rng(11)
    d = np.column_stack([rng.uniform(-0.2, 0.2, 400), rng.uniform(-0.2, 0.2, 400), rng.uniform(-0.1, 0.6, 400)])
    fz = -0.08 * np.exp(-(d[:, 0] ** 2 + d[:, 1] ** 2) / 0.003) * np.exp(-((d[:, 2] - 0.25) ** 2) / 0.05)
    return fit_gp(d, fz + 0.002 * rng.normal(size=400), GPConfig(num_inducing=40, restarts=0)).model


def test_fast_predictor_matches_model():
    model = _downwash_model()
    fast = model.fast_predictor()
    for p in np.random.default_rng(2).uniform(-0.2, 0.4, size=(10, 3)):
        mu, g = fast.mean_and_gradient(p)
        assert mu == pytest.approx(model.predict(p)[0][0], abs=1e-12)
        np.testing.assert_allclose(g, model.mean_gradient(p)[0], atol=1e-12)


def test_lingp_error_is_second_order():
    model = _downwash_model()
    d0 = np.array([0.02, -0.01, 0.3])
    lin = linearize(model, d0)
    assert lin.D.shape == (3, 3) and np.all(lin.D[:2] == 0) and np.all(lin.c_n[:2] == 0)
    direction = np.array([0.6, -0.3, 0.74]) / np.linalg.norm([0.6, -0.3, 0.74])
    errs = []
    for h in (0.008, 0.004, 0.002):
        d = d0 + h * direction
        errs.append(abs(lin.force_n(d)[2] - model.predict(d)[0][0]))
    ratios = errs[0] / errs[1], errs[1] / errs[2]
    # halving |d - d0| divides a second-order error by ~4 (band 3.3..4.7 allows the cubic term)
    assert all(3.3 < r < 4.7 for r in ratios), (errs, ratios)


def test_lingp_several_neighbours_is_sum_and_order_free():
    model = _downwash_model()
    d0 = np.array([[0.01, 0.0, 0.25], [0.1, -0.05, 0.4]])
    lin = linearize(model, d0)
    lin_rev = linearize(model, d0[::-1])
    total = model.predict(d0)[0].sum()
    assert lin.force_n(d0)[2] == pytest.approx(total, abs=1e-12)  # exact at the linearisation point
    assert lin_rev.c_n[2] == pytest.approx(lin.c_n[2], abs=1e-12)
    singles = [linearize(model, p) for p in d0]
    np.testing.assert_allclose(lin.D_n_per_m, np.stack([s.D for s in singles]), atol=1e-12)


def test_model_io_round_trip(tmp_path):
    model = _downwash_model()
    model = GPModel(**{**model.__dict__, "model_version": 7})
    path = model.save(tmp_path / "m.npz")
    back = GPModel.load(path)
    d = model.to_dict()
    for key, value in back.to_dict().items():
        np.testing.assert_array_equal(np.asarray(value), np.asarray(d[key]), err_msg=key)
    xq = np.random.default_rng(0).uniform(-0.2, 0.4, size=(7, 3))
    np.testing.assert_array_equal(back.predict(xq)[0], model.predict(xq)[0])
    bad = dict(d, format_version=99)
    with pytest.raises(DataError, match="format_version 99"):
        GPModel.from_dict(bad)
    with pytest.raises(DataError, match="missing field"):
        GPModel.from_dict({k: v for k, v in d.items() if k != "weights"})


def test_clear_errors_on_degenerate_data():
    x, y, _ = _toy(20)
    xn = x.copy()
    xn[4, 1] = np.nan
    with pytest.raises(DataError, match="NaN.*first row 4"):
        fit_gp(xn, y)
    with pytest.raises(DataError, match="at least 5 points, got 3"):
        fit_gp(x[:3], y[:3])
    with pytest.raises(DataError, match=r"expected shape \(20,\)"):
        fit_gp(x, y[:-1])
    with pytest.raises(DataError, match="all rows are identical"):
        fit_gp(np.ones((10, 3)), np.arange(10.0))
    model = build_model(RationalQuadratic(1.0, [1, 1, 1], 1.0), 1e-4, x, y, None, 1e-8)
    with pytest.raises(DataError, match=r"expected shape \(N, 3\)"):
        model.predict(np.zeros((2, 2)))


def test_real_holdout_binned_medians_within_15_percent_of_the_effect(real_data_dir):
    from lingp_mpc_ros.flightdata import binned_residual_medians, interaction_samples, load_flight
    from lingp_mpc_ros.gp import load_gp_config

    ns = real_data_dir / "neural-swarm"
    flights = [load_flight(ns / f"dc19_random_walk_small_small_{n}_04.csv")[0] for n in ("cf51", "cf50")]
    s = interaction_samples(flights)
    idx = np.random.default_rng(0).permutation(len(s))
    n_train = int(0.7 * len(s))
    train, test = s.select(idx[:n_train]), s.select(idx[n_train:])
    res = fit_gp(train.pair_d_m, train.f_a_n[:, 2], load_gp_config())
    pred = binned_residual_medians(test.pair_d_m, res.model.predict(test.pair_d_m)[0])
    data = binned_residual_medians(test.pair_d_m, test.f_a_n[:, 2])
    assert -10.5 < data["below_5cm"].median_g < -7.0  # README: about -7.6 to -10 g
    # Held-out medians: -7.8 g below, -4.4 g at 5-10 cm, -0.7 g elsewhere (the thrust model's bias,
    # which the GP learns as its level); bootstrap standard errors 0.32, 0.22, 0.02 g. Tolerance
    # relative to the interaction (the median minus the elsewhere level): 15 %, about 3 standard
    # errors (measured: 0.35 g and 0.16 g off); elsewhere 0.1 g (measured 0.03 g).
    level = data["elsewhere"].median_g
    assert abs(pred["elsewhere"].median_g - level) < 0.1, (pred, data)
    for region in ("below_5cm", "lateral_5_10cm"):
        effect_g = data[region].median_g - level
        assert abs(pred[region].median_g - data[region].median_g) <= 0.15 * abs(effect_g), (region, pred, data)


def _bo_episode_samples() -> tuple[np.ndarray, np.ndarray]:
    data = np.loadtxt(Path(__file__).parent / "data" / "bo_graph_episode0.csv", delimiter=",", comments="#", skiprows=4)
    return data[:, 0:3], data[:, 3]


def test_sparse_fit_of_one_bo_episode_stays_within_the_data():
    # One pass-through of the BO (the samples lie along a path): the DTC likelihood fitted
    # hyper-parameters at their bounds on some 90 % subsets of these samples (as the graph loses a
    # few), and the model predicted up to 931 N where the data span 0.064 N; the controller then
    # flew the drone away. Independent truth: the data's own range; tolerance 1.5x on the region
    # (+-0.1 m), and gradients below 5 N/m (the fits that behave: ~0.6 N/m).
    import warnings

    from lingp_mpc_ros.bo import load_bo_params

    x, y = _bo_episode_samples()
    bo = load_bo_params()
    grid = np.stack(np.meshgrid(*[np.linspace(lo - 0.1, hi + 0.1, 7) for lo, hi in zip(bo.region.min_m, bo.region.max_m)]),
                    -1).reshape(-1, 3)
    rng = np.random.default_rng(0)
    for trial in range(8):
        keep = rng.random(y.size) > 0.1
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # L-BFGS-B "ABNORMAL" ends are not the point here
            model = fit_gp(x[keep], y[keep], bo.force_gp).model
        mean, _ = model.predict(grid)
        assert np.abs(mean).max() <= 1.5 * np.abs(y).max(), (trial, np.abs(mean).max())
        gradient = np.array([model.mean_gradient(p) for p in grid[::5]])
        assert np.abs(gradient).max() < 5.0, (trial, np.abs(gradient).max())


# max_iter=20 keeps the fit short; which likelihood is called does not depend on convergence.
@pytest.mark.filterwarnings("ignore:fit_gp. L-BFGS-B did not converge:RuntimeWarning")
@pytest.mark.parametrize("n_points, exact", [(800, True), (1500, False)])
def test_sparse_hyper_parameters_come_from_the_exact_likelihood_only_for_small_data_sets(monkeypatch, n_points, exact):
    # The rule is on the whole data set, not on the 400-point optimisation subset: with the exact
    # likelihood on the subset of a whole BO run's data, 3 of 10 in-process BO runs of Table I
    # never learned the downwash (they ended at the nominal 10.8 mm).
    import dataclasses

    from lingp_mpc_ros.gp import regression

    calls = {"exact": 0, "dtc": 0}
    for name in ("nll_exact", "nll_dtc"):
        original = getattr(regression, name)

        def spy(*args, _original=original, _key=name[4:], **kwargs):
            calls[_key] += 1
            return _original(*args, **kwargs)

        monkeypatch.setattr(regression, name, spy)
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.2, 0.2, (n_points, 3))
    y = -0.08 * np.exp(-(x[:, 0] ** 2 + x[:, 1] ** 2) / (2 * 0.05**2)) + rng.normal(0, 0.002, n_points)
    cfg = dataclasses.replace(GPConfig(), method="sparse", num_inducing=20, max_opt_points=400,
                              exact_likelihood_max_points=1000, max_iter=20)
    fit_gp(x, y, cfg)
    assert (calls["exact"] > 0, calls["dtc"] > 0) == (exact, not exact), calls
