"""The compiled effects kernel (sim_bridge/c) against the numpy path, the reference, and the switch.

Two simulators, one per path, get the same random states (positions close together so that
downwash acts, tilts up to ~70 deg, one drone upside down, one rotor below the ground-effect
floor), the same rotor speeds and the same commands, with every effect, mocap noise and
dropouts and estimate noise on. What PyBullet is handed (force, point, torque per drone and
step) and everything the step returns must agree to 1e-12, absolute near zero and relative for
large values (N, N m, m, rad/s; squared rotor speeds are ~1e6 (rad/s)^2): the two paths
evaluate the same formulas and differ only in summation order and in numpy's exp against
libm's, ~1e-16 relative per operation, while any slip in a formula shows at 1e-6 or more.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lingp_mpc_ros.cbuild import find_compiler
from sim_bridge import kernel as kernel_module
from sim_bridge.commands import SetpointCommand
from sim_bridge.errors import SimConfigError
from sim_bridge.pybullet_quiet import pybullet as pb

from tests.sim_bridge.test_vectorised_effects import EFFECTS

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler (`cc`): the kernel cannot be built")

NOISE = {
    "mocap": {"enabled": True, "rate_hz": 120.0, "latency_s": 0.0125, "position_std_m": 0.0005,
              "angle_std_rad": 0.002, "dropout_prob": 0.2},
    "onboard_estimate": {"position_std_m": 0.001, "velocity_std_mps": 0.005, "attitude_std_rad": 0.002,
                         "rate_std_radps": 0.01},
}
TOL = 1e-12


def _pair(sim_factory, n, preset, hooks=False):
    drones = {f"cf{i + 1}": {"model": "cf2x", "start_position_m": [0.0, 0.0, 1.0]} for i in range(n)}
    effects = {**EFFECTS, "downwash": {"enabled": True, "preset": preset}}
    sims = [sim_factory({"effects": effects, "ground_plane": False, "physics_kernel": path, **NOISE},
                        effects_off=False, drones=drones) for path in ("numpy", "c")]
    assert [s.physics_kernel for s in sims] == ["numpy", "c"]
    if hooks:
        # A state-dependent external force: the hook sees the kernel path's mid-period truth.
        for s in sims:
            s.add_external_force("spring", lambda t, st: -0.01 * st.position_m + 0.001 * st.angular_velocity_body_radps)
    return sims


def _random_states(rng, n):
    pos = np.column_stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n), rng.uniform(0.05, 0.6, n)])
    pos[1, 2] = 0.02  # a rotor below the ground-effect floor h_min
    pos[0] = pos[1] + [0.02, 0.01, 0.3]  # drone 0 above drone 1 (in its wake) ...
    rotvec = rng.normal(0.0, 0.6, (n, 3))
    rotvec[0] = [math.pi * 0.9, 0.0, 0.3]  # ... and upside down (ground-effect gate)
    return pos, Rotation.from_rotvec(rotvec).as_quat(), rng.normal(0.0, 1.0, (n, 3)), rng.normal(0.0, 2.0, (n, 3))


def _set_states(sim, pos, quat, vel, omega):
    for i, bid in enumerate(sim._body_ids):
        pb.resetBasePositionAndOrientation(bid, pos[i].tolist(), quat[i].tolist(), physicsClientId=sim._client)
        pb.resetBaseVelocity(bid, vel[i].tolist(), omega[i].tolist(), physicsClientId=sim._client)
    sim._read_state()


def _flat(result):
    """Every number of a StepResult, mocap samples included, in one vector."""
    parts = [np.atleast_1d(np.asarray(v, dtype=float)).ravel() for v in (
        result.t_s, result.states.position_m, result.states.quaternion_xyzw, result.states.velocity_mps,
        result.states.angular_velocity_body_radps, result.estimates.position_m, result.estimates.quaternion_xyzw,
        result.estimates.velocity_mps, result.estimates.angular_velocity_body_radps, result.interaction_force_n,
        result.rotor_speed_radps, result.applied_command_radps2)]
    for m in result.mocap:
        parts += [np.array([m.stamp_s, m.arrival_s, float(m.drone[2:])]), m.position_m, m.quaternion_xyzw]
    return np.concatenate(parts)


@needs_cc
@pytest.mark.parametrize("n, preset, hooks", [(2, "realistic", False), (3, "paper", False), (8, "realistic", False),
                                              (8, "paper", False), (4, "realistic", True)])
def test_kernel_equals_numpy_path(sim_factory, monkeypatch, n, preset, hooks):
    rng = np.random.default_rng(200 + n)
    sims = _pair(sim_factory, n, preset, hooks)
    for s in sims:
        s.reset(seed=5)
    w_min = sims[0].config.drones[0].params.rotor_speed_min_radps
    w_max = sims[0].config.drones[0].params.rotor_speed_max_radps
    states = _random_states(rng, n)
    first = {f"cf{i + 1}": u for i, u in enumerate(rng.uniform(w_min, w_max, (n, 4)) ** 2)}
    second = {f"cf{i + 1}": u for i, u in enumerate(rng.uniform(w_min, w_max, (n, 4)) ** 2)}
    for s in sims:
        _set_states(s, *states)
        s.step(first)  # rotor speeds now random too: the lag is exercised
        _set_states(s, *states)

    calls = []
    apply_force, apply_torque = pb.applyExternalForce, pb.applyExternalTorque

    def record_force(bid, link, force, at, frame, physicsClientId):
        calls[-1].append(("f", bid, *force, *at))
        return apply_force(bid, link, force, at, frame, physicsClientId=physicsClientId)

    def record_torque(bid, link, torque, frame, physicsClientId):
        calls[-1].append(("t", bid, *torque))
        return apply_torque(bid, link, torque, frame, physicsClientId=physicsClientId)

    monkeypatch.setattr(pb, "applyExternalForce", record_force)
    monkeypatch.setattr(pb, "applyExternalTorque", record_torque)
    results, delivered = [], []
    for s in sims:
        calls.append([])
        steps = [s.step(second)]
        monkeypatch.undo()
        # A few more periods from there on the onboard PID (the estimate feeds back into the commands).
        setpoints = {f"cf{i + 1}": SetpointCommand(states[0][i] + [0.0, 0.0, 0.05]) for i in range(n)}
        steps += [s.step(setpoints) for _ in range(5)]
        monkeypatch.setattr(pb, "applyExternalForce", record_force)
        monkeypatch.setattr(pb, "applyExternalTorque", record_torque)
        results.append([_flat(r) for r in steps])
        delivered.append(sum(len(r.mocap) for r in steps))
    monkeypatch.undo()

    assert [c[:2] for c in calls[0]] == [c[:2] for c in calls[1]] and len(calls[0]) == 2 * n * 2
    for kind in ("f", "t"):  # force and point of application; torque
        numpy_calls, c_calls = (np.array([c[2:] for c in cs if c[0] == kind], dtype=float) for cs in calls)
        np.testing.assert_allclose(c_calls, numpy_calls, rtol=TOL, atol=TOL)
        assert np.abs(numpy_calls[:, :3]).min() > 0
    assert delivered[0] == delivered[1] > 0
    for numpy_out, c_out in zip(*results):
        assert numpy_out.shape == c_out.shape
        np.testing.assert_allclose(c_out, numpy_out, rtol=TOL, atol=TOL)


@needs_cc
def test_kernel_state_is_fresh_each_step(sim_factory):
    """The arrays a step hands out are never written into afterwards (as on the numpy path)."""
    sim = sim_factory({"physics_kernel": "c", **NOISE}, effects_off=False)
    sim.reset(seed=1)
    u = {n: np.full(4, 3e6) for n in sim.names}
    first = sim.step(u)
    kept = _flat(first).copy()
    for _ in range(3):
        sim.step(u)
    np.testing.assert_array_equal(_flat(first), kept)


def test_switch_and_fallback(sim_factory, monkeypatch, caplog):
    monkeypatch.setenv(kernel_module.ENV_SWITCH, "numpy")
    assert sim_factory({"physics_kernel": "auto"}).physics_kernel == "numpy"
    monkeypatch.setenv(kernel_module.ENV_SWITCH, "fast")
    with pytest.raises(SimConfigError, match="LINGP_SIM_KERNEL = 'fast'"):
        sim_factory({"physics_kernel": "auto"})
    monkeypatch.delenv(kernel_module.ENV_SWITCH)
    with pytest.raises(SimConfigError, match="physics_kernel"):
        sim_factory({"physics_kernel": "gpu"})
    # No compiler: auto falls back to numpy, with one log line per process.
    monkeypatch.setattr(kernel_module, "find_compiler", lambda: None)
    kernel_module._note_fallback.cache_clear()
    with caplog.at_level(logging.WARNING, logger="sim_bridge.kernel"):
        assert sim_factory({"physics_kernel": "auto"}).physics_kernel == "numpy"
        assert sim_factory({"physics_kernel": "auto"}).physics_kernel == "numpy"
    lines = [r.getMessage() for r in caplog.records if r.name == "sim_bridge.kernel"]
    assert len(lines) == 1 and "numpy" in lines[0] and "cc" in lines[0]
