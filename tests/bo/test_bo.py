"""BO supervisor tests against independent truths: closed-form beta_t, brute-force argmax,
the sum of independently computed parts, and a synthetic downwash field (tests/bo/synthetic.py)."""

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from lingp_mpc_ros.bo import (
    AdditiveSurrogate,
    BoParams,
    BoSupervisor,
    EpisodeOutcome,
    ForcePart,
    PerformanceGP,
    RegionParams,
    beta_schedule,
    candidate_grid,
    run_episodes,
    select_ucb,
)
from lingp_mpc_ros.errors import DataError, LingpError, ParameterError
from lingp_mpc_ros.gp import GPConfig, fit_gp

sys.path.insert(0, str(Path(__file__).parent))
from synthetic import evaluate, make_episode, true_force_z_n  # noqa: E402


def test_bad_parameters_are_named():
    with pytest.raises(ParameterError, match="strategy"):
        BoParams(strategy="thompson")
    with pytest.raises(ParameterError, match="delta"):
        BoParams(delta=1.5)
    with pytest.raises(ParameterError, match="max_m"):
        RegionParams(min_m=(0, 0, 0.5), max_m=(0.1, 0.1, 0.2))


def test_beta_schedule_values():
    # Hand evaluation of 2 ln(|D| t^2 pi^2 / (6 delta)) for |D| = 100, delta = 0.1.
    assert beta_schedule(1, 100, 0.1) == pytest.approx(2 * math.log(100 * math.pi**2 / 0.6), rel=1e-12)
    assert beta_schedule(1, 100, 0.1) == pytest.approx(14.81091, abs=1e-5)
    # Each doubling of t adds 2 ln 4; a 10x larger candidate set adds 2 ln 10.
    assert beta_schedule(4, 100, 0.1) - beta_schedule(2, 100, 0.1) == pytest.approx(2 * math.log(4), rel=1e-12)
    assert beta_schedule(3, 1000, 0.1) - beta_schedule(3, 100, 0.1) == pytest.approx(2 * math.log(10), rel=1e-12)
    with pytest.raises(ParameterError, match="t = 0"):
        beta_schedule(0, 100, 0.1)


def test_select_ucb_matches_brute_force():
    rng = np.random.default_rng(3)
    mean, std = rng.normal(size=50), rng.uniform(0, 1, 50)
    for beta in (0.0, 1.0, 9.0):
        idx, score = select_ucb(mean, std, beta)
        brute = max(range(50), key=lambda i: mean[i] + math.sqrt(beta) * std[i])
        assert idx == brute and score == pytest.approx(mean[brute] + math.sqrt(beta) * std[brute])


def test_candidate_grid_covers_the_box():
    region = RegionParams(min_m=(-0.2, -0.1, 0.2), max_m=(0.2, 0.1, 0.5), grid_points=(5, 3, 4))
    grid = candidate_grid(region)
    assert grid.shape == (60, 3)
    np.testing.assert_allclose(grid.min(axis=0), region.min_m)
    np.testing.assert_allclose(grid.max(axis=0), region.max_m)
    assert len(np.unique(grid, axis=0)) == 60


def _known_cost(x):
    """A smooth function of x* with its maximum at (0.1, -0.1, 0.3) on the default grid."""
    return np.exp(-np.sum((x - np.array([0.1, -0.1, 0.3])) ** 2, axis=1) / (2 * 0.12**2))


def test_ucb_picks_the_argmax_of_a_known_function():
    params = dataclasses.replace(BoParams(), n_initial_random=0)
    params = dataclasses.replace(params, acquisition=dataclasses.replace(params.acquisition, force_scale_per_n=0.0))
    sup = BoSupervisor(params)
    for x in sup.candidates_m:  # the performance GP sees the known function at every candidate
        sup.performance_gp.add(x, float(_known_cost(x[None])[0]))
    prop = sup.propose()
    truth = int(np.argmax(_known_cost(sup.candidates_m)))
    assert prop.source == "ucb" and prop.candidate_index == truth
    np.testing.assert_allclose(prop.x_star_m, [0.1, -0.1, 0.3], atol=1e-12)


def test_additive_prediction_is_the_sum_of_its_parts():
    rng = np.random.default_rng(7)
    x_f = rng.uniform([-0.2, -0.2, 0.2], [0.2, 0.2, 0.5], (60, 3))
    force = fit_gp(x_f, true_force_z_n(x_f) + rng.normal(0, 1e-3, 60), GPConfig(method="exact", restarts=0)).model
    perf = PerformanceGP(BoParams().performance_gp)
    for x in x_f[:6]:
        perf.add(x, float(rng.uniform(0.01, 0.05)))
    scale = -0.7
    query = rng.uniform([-0.2, -0.2, 0.2], [0.2, 0.2, 0.5], (25, 3))
    pred = AdditiveSurrogate([perf, ForcePart(force, 0.05)], [1.0, scale]).predict(query)
    mu_p, var_p = perf.predict(query)
    mu_f, var_f = force.predict(query)
    np.testing.assert_allclose(pred.mean, mu_p + scale * mu_f, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(pred.std, np.sqrt(var_p + scale**2 * var_f), rtol=1e-12, atol=1e-15)
    # Before a force model exists the force part is the prior: mean 0, std force_prior_std_n.
    prior = AdditiveSurrogate([ForcePart(None, 0.05)], [2.0]).predict(query)
    np.testing.assert_allclose(prior.mean, 0.0)
    np.testing.assert_allclose(prior.std, 0.1)


def test_informative_point_is_the_visited_point_of_largest_performance_std():
    sup = BoSupervisor(BoParams())
    sup.performance_gp.add(np.array([0.0, 0.0, 0.3]), 0.02)
    visited = np.array([[0.0, 0.0, 0.3], [0.05, 0.0, 0.3], [0.2, 0.2, 0.5], [0.9, 0.0, 0.3]])  # last: outside N
    outcome = EpisodeOutcome(visited, np.zeros(4), 0.03)
    np.testing.assert_allclose(sup.informative_point(outcome, np.array([0.0, 0.0, 0.3])), [0.2, 0.2, 0.5])
    # Nothing visited inside N: the point is x* itself.
    outside = EpisodeOutcome(visited[3:], np.zeros(1), 0.03)
    np.testing.assert_allclose(sup.informative_point(outside, np.array([0.1, 0.0, 0.3])), [0.1, 0.0, 0.3])


def test_loop_bookkeeping_and_random_baseline_budget():
    params = dataclasses.replace(BoParams(), n_episodes=4)
    calls = []

    def episode(x_star, model):
        calls.append((x_star.copy(), model))
        d = x_star + np.linspace(-0.02, 0.02, 7)[:, None] * np.array([1.0, 0.5, 0.2])
        return EpisodeOutcome(d, true_force_z_n(d), 0.01 * len(calls))

    res = run_episodes(BoSupervisor(params), episode)
    assert [r.episode for r in res.records] == [1, 2, 3, 4]
    assert [r.source for r in res.records] == ["initial", "initial", "ucb", "ucb"]
    np.testing.assert_array_equal(res.n_force_samples, [7, 14, 21, 28])
    assert calls[0][1] is None and calls[1][1] is not None  # episode 2 flies with the model fitted on episode 1
    np.testing.assert_allclose(res.betas, [beta_schedule(t, 100, params.delta) for t in (1, 2, 3, 4)])
    rnd = run_episodes(BoSupervisor(dataclasses.replace(params, strategy="random")), episode)
    assert len(rnd.records) == 4 and all(r.source == "random" for r in rnd.records)
    assert np.all(np.isnan([r.acquisition for r in rnd.records]))


def test_degenerate_force_data_keep_the_previous_model():
    sup = BoSupervisor(BoParams())
    sup.propose()
    rec = sup.observe(EpisodeOutcome(np.repeat([[0.0, 0.0, 0.3]], 6, axis=0), np.full(6, -0.05), 0.02))
    assert sup.force_model is None and not rec.force_fit_success


def test_observe_without_proposal_and_bad_outcome_are_errors():
    with pytest.raises(LingpError, match="propose"):
        BoSupervisor(BoParams()).observe(EpisodeOutcome(np.zeros((1, 3)), np.zeros(1), 0.0))
    with pytest.raises(DataError, match="force_z_n"):
        EpisodeOutcome(np.zeros((3, 3)), np.zeros(2), 0.0)


def test_bo_reduces_the_evaluation_cost_faster_than_random_on_average():
    """12 episodes, 10 seeds, on the synthetic field. Measured (the force GP's hyper-parameters from
    the exact likelihood, gp.yaml exact_likelihood_max_points): final RMS error 3.2e-3 +- 1.2e-3 N
    (BO) vs 5.7e-3 +- 1.6e-3 N (random), BO better in 9/10 seeds; area under the curve 7.1e-3 vs
    8.0e-3 N (on the first 4 seeds alone it is 7.9e-3 vs 7.5e-3: too few seeds for the area). So
    only the seed averages are asserted, not every seed."""
    base = dataclasses.replace(BoParams(), n_episodes=12)
    curves = {}
    for strategy in ("ucb", "random"):
        runs = []
        for seed in range(10):
            params = dataclasses.replace(base, strategy=strategy, seed=seed)
            runs.append(run_episodes(BoSupervisor(params), make_episode(100 + seed), evaluate=evaluate).eval_costs)
        curves[strategy] = np.array(runs)
    nominal = evaluate(None)
    for c in curves.values():
        assert np.all(c[:, -1] < nominal)  # both learn something
    assert curves["ucb"][:, -1].mean() < curves["random"][:, -1].mean()
    assert curves["ucb"].mean() < curves["random"].mean()  # area under the curve
