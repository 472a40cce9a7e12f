"""The linearizer and the drone controller with several neighbours: one LinGP term per neighbour in
range from that pair's GP (truth: finite differences of the GP mean), and the controller's
neighbour handling against the MPC fed by hand with the documented paths and terms."""

from __future__ import annotations

import numpy as np

from lingp_mpc_ros.control import LinMpcController, load_mpc_params
from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.gp.kernels import RationalQuadratic
from lingp_mpc_ros.gp.model import GPModel
from lingp_mpc_ros.interfaces import ReferenceTrack
from lingp_mpc_ros.interfaces.lingp_msgs import LinGPTerm, StampedLinGP
from lingp_mpc_ros.roles.drone_controller import DroneController
from lingp_mpc_ros.roles.fly_params import ControllerParams, LinearizerParams
from lingp_mpc_ros.roles.linearizer import LinearizerCore


def _model(seed: int, scale: float, version: int = 1) -> GPModel:
    rng = np.random.default_rng(seed)
    z = np.column_stack([rng.uniform(-0.3, 0.3, 15), rng.uniform(-0.1, 0.1, 15), rng.uniform(0.1, 0.5, 15)])
    return GPModel(RationalQuadratic(4e-3, [0.1, 0.1, 0.3], 1.5), z, -np.abs(rng.normal(size=15)) * scale,
                   np.zeros((15, 15)), 1e-5, 2, version, "sparse")


def _mean_and_fd(model: GPModel, d0: np.ndarray) -> tuple[float, np.ndarray]:
    """mu(d0) and its central-difference gradient (h = 1e-6 m: error ~1e-12 relative)."""
    mean = lambda d: float(model.predict(np.atleast_2d(d))[0][0])  # noqa: E731
    h = 1e-6
    return mean(d0), np.array([(mean(d0 + h * e) - mean(d0 - h * e)) / (2 * h) for e in np.eye(3)])


class _PairModels:
    """A test double of the swarm force model's interface: a dict of (receiver, source) -> GP."""

    def __init__(self, components: dict, model_version: int = 4) -> None:
        self.components = components
        self.model_version = model_version

    def component(self, receiver_type: str, source_type: str) -> GPModel:
        try:
            return self.components[(receiver_type, source_type)]
        except KeyError:
            raise DataError(f"no component for ({receiver_type!r}, {source_type!r})") from None


POSES = {"cf1": [0.0, 0.0, 1.0], "cf2": [0.05, 0.02, 1.3], "cf3": [-0.1, 0.04, 1.25], "cf4": [3.0, 0.0, 1.0]}


def _core(model, types=None) -> LinearizerCore:
    core = LinearizerCore(LinearizerParams(10.0, 0.1, 1.0), types)
    core.set_model(model)
    for d, p in POSES.items():
        core.update_pose(d, 0.0, p)
    return core


def test_plain_gp_gives_one_term_per_neighbour_in_range():
    model = _model(3, 0.02)
    value = _core(model).linearize(0.0, "cf1", ["cf2", "cf3", "cf4"])
    assert value.valid and [t.neighbour for t in value.terms] == ["cf2", "cf3"]  # cf4 is 3 m away
    for term in value.terms:
        d0 = np.subtract(POSES[term.neighbour], POSES["cf1"])
        mu, grad = _mean_and_fd(model, d0)
        np.testing.assert_allclose(term.d0_m, d0, atol=1e-15)
        np.testing.assert_allclose(term.d_matrix_n_per_m[2], grad, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(term.mean_n[2], mu, rtol=1e-9)
        np.testing.assert_allclose(term.c_n[2], mu - grad @ d0, rtol=1e-6, atol=1e-9)
        assert not term.d_matrix_n_per_m[:2].any()


def test_each_pair_uses_its_type_pairs_gp_and_a_missing_pair_invalidates():
    small_small, small_large = _model(3, 0.02), _model(4, 0.08)
    models = _PairModels({("small", "small"): small_small, ("small", "large"): small_large})
    types = {"cf1": "small", "cf2": "large", "cf3": "small", "cf4": "small"}
    value = _core(models, types).linearize(0.0, "cf1", ["cf2", "cf3"])
    assert value.valid and value.model_version == 4
    for term, gp in zip(value.terms, (small_large, small_small)):
        mu, _ = _mean_and_fd(gp, np.subtract(POSES[term.neighbour], POSES["cf1"]))
        np.testing.assert_allclose(term.mean_n[2], mu, rtol=1e-9)
    premise = [_mean_and_fd(g, np.subtract(POSES["cf2"], POSES["cf1"]))[0] for g in (small_small, small_large)]
    assert abs(premise[0] - premise[1]) > 1e-3, "test premise: the two pair models differ at cf2"
    bad = _core(models, types).linearize(0.0, "cf2", ["cf1"])  # ("large", "small") is not in the model
    assert not bad.valid and "cf2 <- cf1" in bad.invalid_reason and "large" in bad.invalid_reason


def _track(p, v=(0.0, 0.0, 0.0)) -> ReferenceTrack:
    t = np.arange(60) * 0.01
    pos = np.asarray(p) + np.outer(t, v)
    return ReferenceTrack.from_samples(0.0, 0.01, np.column_stack([pos, np.tile(v, (60, 1)), np.zeros((60, 3))]))


def test_controller_predicts_neighbours_with_a_reference_and_folds_the_others():
    mpc_params = load_mpc_params()
    n, dt = mpc_params.horizon, mpc_params.control_period_s
    p_self = np.array([0.0, 0.0, 1.0])
    terms = tuple(
        LinGPTerm(name, np.zeros(3), np.diag([0.0, 0.0, -0.1 * (j + 1)]), np.array([0.0, 0.0, -0.01 * (j + 1)]),
                  np.array([0.0, 0.0, -0.02 * (j + 1)]), np.zeros(3))
        for j, name in enumerate(("cf2", "cf3", "cf5")))
    ctl = DroneController("cf1", LinMpcController(mpc_params, backend="osqp"), "linmpc_lingp", ControllerParams(0.3, 0.1))
    ctl.set_lingp(StampedLinGP(0.0, "cf1", True, "", 1, terms))
    positions = {"cf2": np.array([0.05, 0.0, 1.3]), "cf3": np.array([-0.2, 0.1, 1.2]), "cf4": np.array([0.0, 0.3, 1.0])}
    velocities = {"cf2": (0.3, 0.0, 0.0), "cf3": (0.0, -0.2, 0.0), "cf4": (0.0, 0.0, 0.0)}
    for name, p in positions.items():
        ctl.set_neighbour_pose(name, 0.05, p)
    t_s = 0.1
    x = np.concatenate([p_self, np.zeros(9)])
    # cf2, cf3: reference and pose -> predicted; cf4: no reference -> neither path nor term; cf5: no
    # pose, not in the mapping -> its term's force at d0 in the constant.
    neighbours = {"cf2": _track(positions["cf2"] - 0.05 * np.array(velocities["cf2"]), velocities["cf2"]),
                  "cf3": _track(positions["cf3"] - 0.05 * np.array(velocities["cf3"]), velocities["cf3"]), "cf4": None}
    out = ctl.step(t_s, x, _track(p_self), neighbours)
    assert out.status.lingp_used and out.result.success
    # The documented prediction: the reference from now on, shifted to the measured position.
    k = np.arange(n + 1)[:, None] * dt
    paths = np.stack([positions[m] + k * np.array(velocities[m]) for m in ("cf2", "cf3")])
    d_mats = np.stack([terms[0].d_matrix_n_per_m, terms[1].d_matrix_n_per_m])
    c = terms[0].c_n + terms[1].c_n + terms[2].mean_n
    by_hand = LinMpcController(mpc_params, backend="osqp").step(t_s, x, _track(p_self).horizon(t_s, n, dt), paths,
                                                                 (d_mats, c))
    np.testing.assert_allclose(out.u_sq, by_hand.u_sq, rtol=1e-12)
    alone = LinMpcController(mpc_params, backend="osqp").step(t_s, x, _track(p_self).horizon(t_s, n, dt), paths[:1],
                                                              (d_mats[:1], c))
    assert np.max(np.abs(alone.u_sq - out.u_sq)) > 1e-6 * out.u_sq.max(), "test premise: cf3's term matters"
