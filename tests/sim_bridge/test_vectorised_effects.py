"""The swarm-wide physics step against a per-drone loop written out here, on random states.

The simulator computes rotor lag, ground effect, thrust, torques, rotor and frame drag, wind
and downwash for all drones at once (arrays, or pair by pair in floats for few drones). Here
every drone is done on its own from the documented formulas (docs/CONVENTIONS.md,
sim_bridge.effects / downwash docstrings), with scipy's rotation matrices, and the force and
torque handed to PyBullet in the first physics sub-step must agree to 1e-12 (absolute, N and
N m; the two differ only in summation order, ~1e-16 relative).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim_bridge.downwash import realistic_force_z_n
from sim_bridge.pybullet_quiet import pybullet as pb
from sim_bridge.rotors import ROTOR_SIGN_X, ROTOR_SIGN_Y, ROTOR_YAW_SIGN

EFFECTS = {
    "downwash": {"enabled": True, "preset": "realistic"},
    "ground_effect": {"enabled": True},
    "rotor_drag": {"enabled": True},
    "thrust_scale": {"enabled": True, "scale": 0.97, "scale_std": 0.02, "sag_per_s": 0.002},
    "mass_offset": {"enabled": True, "offset_kg": 0.001, "offset_std_kg": 0.0005},
    "wind": {"enabled": True, "velocity_mps": [0.5, 0.2, -0.1], "frame_drag_n_per_mps": 0.005},
}


def expected_wrench(sim, pos, quat, vel, w_prev, w_cmd):
    """Per drone, world force (N), torque (N m) and downwash f_z (N) of the first sub-step, one drone at a time."""
    cfg = sim.config
    eff = cfg.effects
    kf, mass = sim.true_kf_n_per_radps2, sim.true_mass_kg
    forces, torques, downwash = [], [], []
    for i, spec in enumerate(cfg.drones):
        q = spec.params
        rot = Rotation.from_quat(quat[i]).as_matrix()
        # Exact first-order lag over one physics step.
        w = w_cmd[i] + (w_prev[i] - w_cmd[i]) * math.exp(-cfg.physics_dt_s / q.motor_tau_s)
        a = q.arm_m / math.sqrt(2.0)
        thrust_body = np.zeros(3)
        torque_body = np.zeros(3)
        for k in range(4):
            r_k = np.array([a * ROTOR_SIGN_X[k], a * ROTOR_SIGN_Y[k], 0.0])
            h = pos[i, 2] + (rot @ r_k)[2]
            gain = eff.ground_effect.coeff * (q.prop_radius_m / (4.0 * max(h, eff.ground_effect.h_min_m))) ** 2
            if rot[2, 2] <= 0.0:
                gain = 0.0  # an inverted rotor blows away from the ground
            t_k = kf[i] * w[k] ** 2 * (1.0 + gain)
            thrust_body[2] += t_k
            torque_body += np.cross(r_k, [0.0, 0.0, t_k])
            torque_body[2] += q.km_nm_per_radps2 * ROTOR_YAW_SIGN[k] * w[k] ** 2
        air_world = vel[i] - np.asarray(eff.wind.velocity_mps)
        c = eff.rotor_drag
        rotor_drag_body = -np.array([c.coeff_xy, c.coeff_xy, c.coeff_z]) * w.sum() * (rot.T @ air_world)
        force = rot @ (thrust_body + rotor_drag_body) - eff.wind.frame_drag_n_per_mps * air_world
        f_z = 0.0
        for j, other in enumerate(cfg.drones):
            d = pos[j] - pos[i]
            if j != i and d[2] > 0.0:
                s_ij = eff.downwash.realistic.gain(spec.vehicle_type, other.vehicle_type, mass[j])
                f_z += realistic_force_z_n(d[2], math.hypot(d[0], d[1]), s_ij, eff.downwash.realistic)
        force[2] += f_z
        forces.append(force)
        downwash.append(f_z)
        torques.append(rot @ torque_body)
    return np.array(forces), np.array(torques), np.array(downwash)


@pytest.mark.parametrize("n", [2, 3, 8])
def test_physics_step_equals_per_drone_loop(sim_factory, monkeypatch, n):
    rng = np.random.default_rng(100 + n)
    drones = {f"cf{i + 1}": {"model": "cf2x", "start_position_m": [0.0, 0.0, 1.0]} for i in range(n)}
    sim = sim_factory({"effects": EFFECTS, "ground_plane": False}, effects_off=False, drones=drones)
    sim.reset(seed=3)
    # Random states close together (downwash acts) and tilted by up to ~70 deg, plus the branches
    # placed on purpose: drone 1 low enough for a rotor below h_min (ground effect clipped) and
    # drone 0 upside down (ground-effect gate) in the air above it (drone 1 in its wake).
    pos = np.column_stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n), rng.uniform(0.05, 0.6, n)])
    pos[1, 2] = 0.02
    pos[0] = pos[1] + [0.02, 0.01, 0.3]
    rotvec = rng.normal(0.0, 0.6, (n, 3))
    rotvec[0] = [math.pi * 0.9, 0.0, 0.3]
    quat = Rotation.from_rotvec(rotvec).as_quat()
    vel = rng.normal(0.0, 1.0, (n, 3))
    for i, bid in enumerate(sim._body_ids):
        pb.resetBasePositionAndOrientation(bid, pos[i].tolist(), quat[i].tolist(), physicsClientId=sim._client)
        pb.resetBaseVelocity(bid, vel[i].tolist(), rng.normal(0.0, 2.0, 3).tolist(), physicsClientId=sim._client)
    sim._read_state()
    w_min = sim.config.drones[0].params.rotor_speed_min_radps
    w_max = sim.config.drones[0].params.rotor_speed_max_radps
    # Rotor speeds now and commanded: random within limits, so the lag is exercised.
    sim.step({name: rng.uniform(w_min, w_max, 4) ** 2 for name in drones})
    for i, bid in enumerate(sim._body_ids):
        pb.resetBasePositionAndOrientation(bid, pos[i].tolist(), quat[i].tolist(), physicsClientId=sim._client)
        pb.resetBaseVelocity(bid, vel[i].tolist(), rng.normal(0.0, 2.0, 3).tolist(), physicsClientId=sim._client)
    sim._read_state()
    w_prev = sim.rotor_speed_radps.copy()
    w_cmd = rng.uniform(w_min, w_max, (n, 4))

    calls = {"force": [], "torque": []}
    apply_force, apply_torque = pb.applyExternalForce, pb.applyExternalTorque

    def record_force(bid, link, force, at, frame, physicsClientId):
        calls["force"].append((force, at))
        return apply_force(bid, link, force, at, frame, physicsClientId=physicsClientId)

    def record_torque(bid, link, torque, frame, physicsClientId):
        calls["torque"].append(torque)
        return apply_torque(bid, link, torque, frame, physicsClientId=physicsClientId)

    monkeypatch.setattr(pb, "applyExternalForce", record_force)
    monkeypatch.setattr(pb, "applyExternalTorque", record_torque)
    sim.step({name: w_cmd[i] ** 2 for i, name in enumerate(drones)})

    force_exp, torque_exp, downwash = expected_wrench(sim, pos, quat, vel, w_prev, w_cmd)
    force_got = np.array([f for f, _ in calls["force"][:n]])
    at_got = np.array([a for _, a in calls["force"][:n]])
    np.testing.assert_allclose(at_got, pos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(force_got, force_exp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(calls["torque"][:n]), torque_exp, rtol=0, atol=1e-12)
    assert downwash[1] < -1e-2
