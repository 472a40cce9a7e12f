"""The per-role cores the nodes will wrap: controller freshness/failsafe, linearizer schedule and
validity, force estimator against a known force."""

from __future__ import annotations

import numpy as np

from lingp_mpc_ros.control import LinMpcController, load_mpc_params
from lingp_mpc_ros.roles.drone_controller import DroneController
from lingp_mpc_ros.roles.fly_params import ControllerParams, LinearizerParams
from lingp_mpc_ros.roles.force_estimator import ForceEstimatorCore
from lingp_mpc_ros.roles.linearizer import LinearizerCore
from lingp_mpc_ros.gp.kernels import RationalQuadratic
from lingp_mpc_ros.gp.lingp import linearize
from lingp_mpc_ros.gp.model import GPModel
from lingp_mpc_ros.interfaces import (
    FAILSAFE_HOLD, FAILSAFE_NOMINAL_MPC, FAILSAFE_NONE, ReferenceTrack, StampedLinGP, lingp_terms,
)


def _model() -> GPModel:
    rng = np.random.default_rng(3)
    z = np.column_stack([rng.uniform(-0.3, 0.3, 15), np.zeros(15), rng.uniform(0.1, 0.5, 15)])
    return GPModel(RationalQuadratic(4e-3, [0.1, 0.1, 0.3], 1.5), z, -np.abs(rng.normal(size=15)) * 0.02,
                   np.zeros((15, 15)), 1e-5, 2, 1, "sparse")


def _hover_track(p) -> ReferenceTrack:
    row = np.concatenate([p, np.zeros(6)])
    return ReferenceTrack.from_samples(0.0, 0.01, np.tile(row, (50, 1)))


def _controller(kind: str) -> DroneController:
    return DroneController("cf1", LinMpcController(load_mpc_params()), kind, ControllerParams(0.3, 0.1))


def test_lingp_older_than_limit_falls_back_to_nominal_mpc_and_says_so():
    p_lo, p_up = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.3])
    x = np.concatenate([p_lo, np.zeros(9)])
    lg = StampedLinGP(0.0, "cf1", True, "", 1, lingp_terms(["cf2"], [linearize(_model(), p_up - p_lo)]))
    outs = {}
    for name, t_lingp in (("fresh", 0.25), ("stale", 0.0)):
        ctl = _controller("linmpc_lingp")
        ctl.set_neighbour_pose("cf2", 0.3, p_up)
        ctl.set_lingp(StampedLinGP(t_lingp, lg.drone, True, "", 1, lg.terms))
        outs[name] = ctl.step(0.31, x, _hover_track(p_lo), {"cf2": _hover_track(p_up)})
    nominal = _controller("linmpc")
    nominal.set_neighbour_pose("cf2", 0.3, p_up)
    ref = nominal.step(0.31, x, _hover_track(p_lo), {"cf2": _hover_track(p_up)})
    assert outs["fresh"].status.lingp_used and outs["fresh"].status.failsafe == FAILSAFE_NONE
    assert not outs["stale"].status.lingp_used and outs["stale"].status.failsafe == FAILSAFE_NOMINAL_MPC
    diff = np.abs(outs["stale"].u_sq - ref.u_sq)
    assert np.all(diff <= 1e-6 * ref.u_sq)  # the stale step is exactly the nominal one
    # The downwash pushes down (mean < 0): with the LinGP the controller asks for more thrust.
    assert outs["fresh"].u_sq.sum() > ref.u_sq.sum()


def test_invalid_lingp_falls_back_and_nan_state_holds_hover():
    ctl = _controller("linmpc_lingp")
    ctl.set_lingp(StampedLinGP.invalid(0.0, "cf1", "no GP model yet"))
    x = np.concatenate([[0.0, 0.0, 1.0], np.zeros(9)])
    out = ctl.step(0.01, x, _hover_track([0, 0, 1.0]))
    assert out.status.failsafe == FAILSAFE_NOMINAL_MPC and "no GP model" in out.status.message
    x[4] = np.nan
    out = ctl.step(0.02, x, _hover_track([0, 0, 1.0]))
    assert out.status.failsafe == FAILSAFE_HOLD and out.result is None
    np.testing.assert_allclose(out.u_sq, ctl.mpc.params.model.hover_input_radps2)


def test_linearizer_runs_at_its_rate_on_sim_time_and_marks_stale_inputs():
    core = LinearizerCore(LinearizerParams(10.0, 0.1, 1.0))
    ticks = []
    for k in range(100):  # 1 s at 100 Hz
        t = k * 0.01
        core.update_pose("cf1", t, [0, 0, 1.0])
        core.update_pose("cf2", t, [0, 0, 1.3])
        ticks += core.tick(t, ["cf1", "cf2"])
    assert len(ticks) == 20  # 10 Hz x 2 drones
    assert all(not v.valid and "no GP model" in v.invalid_reason for v in ticks)
    model = _model()
    core.set_model(model)
    v = core.linearize(1.0, "cf1", ["cf2"])
    assert v.valid and v.model_version == 1
    expect = linearize(model, [0.0, 0.0, 0.3])
    np.testing.assert_allclose(v.terms[0].c_n, expect.c_n, rtol=1e-12)
    stale = core.linearize(1.2, "cf1", ["cf2"])  # last poses at 0.99 s: 0.21 s old
    assert not stale.valid and "old" in stale.invalid_reason


def test_force_estimator_recovers_a_known_constant_force():
    # Level drone, thrust exactly m g from the commands, plus a known external force F_z:
    # it accelerates at F/m, so f_a = m dv/dt - m g - R f_u must equal F (hand-worked truth).
    mass, kf, force = 0.027, 2.882e-8, -0.012
    u = mass * 9.81 / (4 * kf)
    core = ForceEstimatorCore(mass, kf, motor_tau_s=0.0)
    for k in range(200):
        t = k * 0.01
        v = force / mass * t
        z = 1.0 + 0.5 * force / mass * t * t
        core.add_odometry("cf1", t, [0, 0, z], [0, 0, 0, 1], [0, 0, v])
        core.add_command("cf1", t, [u] * 4)
        core.add_pose("cf2", t, [0.05, 0, z + 0.3])
    s = core.samples()
    np.testing.assert_allclose(s.f_a_n[:, 2], force, atol=1e-9)
    np.testing.assert_allclose(s.pair_d_m[:, 0], 0.05, atol=1e-12)



def test_force_estimator_rows_carry_every_neighbour_with_its_name_and_vehicle_type():
    # Three drones, one with commands: its rows have K = 2 slots, in the neighbours' name order,
    # typed from the map (a drone not in it is "*"); the offsets are the poses' (hand-set truth).
    mass, kf = 0.027, 2.882e-8
    core = ForceEstimatorCore(mass, kf, motor_tau_s=0.0, vehicle_types={"cf1": "cf2x", "cf3": "cf21_parrot"})
    for k in range(200):
        t = k * 0.01
        core.add_odometry("cf1", t, [0, 0, 1.0], [0, 0, 0, 1], [0, 0, 0])
        core.add_command("cf1", t, [mass * 9.81 / (4 * kf)] * 4)
        core.add_pose("cf3", t, [0.1, 0, 1.6])
        core.add_pose("cf2", t, [0.05, 0, 1.3])
    s = core.samples()
    assert s.d_m.shape[1:] == (2, 3)
    assert set(map(tuple, s.neighbour_name)) == {("cf2", "cf3")} and set(s.self_type) == {"cf2x"}
    assert set(map(tuple, s.neighbour_type)) == {("*", "cf21_parrot")}
    np.testing.assert_allclose(s.d_m[:, 0], np.tile([0.05, 0, 0.3], (len(s), 1)), atol=1e-12)
    np.testing.assert_allclose(s.d_m[:, 1], np.tile([0.1, 0, 0.6], (len(s), 1)), atol=1e-12)


def test_force_estimator_uses_each_drones_own_belief():
    # The same hover commands on a drone believed twice as heavy: at rest f_a = -m g_vec - R f_u
    # (g_vec = (0, 0, -g)) is 2 m g - m g = +m g up (hand-worked); the default belief's stays at 0.
    mass, kf = 0.027, 2.882e-8
    core = ForceEstimatorCore(mass, kf, motor_tau_s=0.0, beliefs={"cf2": (2 * mass, kf)})
    for k in range(200):
        t = k * 0.01
        for d, p in (("cf1", [0, 0, 1.0]), ("cf2", [0.5, 0, 1.0])):
            core.add_odometry(d, t, p, [0, 0, 0, 1], [0, 0, 0])
            core.add_command(d, t, [mass * 9.81 / (4 * kf)] * 4)
            core.add_pose(d, t, p)
    s = core.samples()
    np.testing.assert_allclose(s.f_a_n[s.self_name == "cf1", 2], 0.0, atol=1e-9)
    np.testing.assert_allclose(s.f_a_n[s.self_name == "cf2", 2], mass * 9.81, rtol=1e-9)
