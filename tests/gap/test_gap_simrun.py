"""The gap tool's simulator re-run: fitted effects as SwarmSim forces, and the tracking RMS.

Truths: a flight flown here with a known hidden force, which the re-run with that force must
reproduce exactly (same simulator, same seed), and the RMS between two of our own flights; the
motor-lag hook against the exact exponential step response.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from lingp_mpc_ros.gap.effects import ConstantBias, FittedEffect, MocapLatency, MotorLag
from lingp_mpc_ros.gap.simrun import Reference, TrackingRerun, effect_hook, sim_tracking_rms
from sim_bridge.commands import SetpointCommand
from sim_bridge.config import all_effects_off, load_sim_config
from sim_bridge.swarm_sim import Scenario, SwarmSim

BIAS_N = np.array([0.004, -0.002, 0.001])  # about 0.4 g sideways on a 27 g drone: mm-size tracking errors
T0_S = 100.0  # the log's clock starts here; the re-run's clock at 0


def _config():
    return load_sim_config(overrides=all_effects_off({
        "physics_rate_hz": 500.0, "control_rate_hz": 100.0, "mocap": {"rate_hz": 100.0},
        "drones": {"cf1": {"model": "cf2x", "start_position_m": [0.0, 0.0, 0.5]}}}))


def _reference(duration_s=3.0):
    t = np.arange(0.0, duration_s + 0.01, 0.01)
    p = np.stack([0.2 * np.sin(t), 0.1 * (1 - np.cos(t)), 0.5 + 0.05 * t], axis=1)
    v = np.stack([0.2 * np.cos(t), 0.1 * np.sin(t), np.full_like(t, 0.05)], axis=1)
    return Reference(t + T0_S, p, v)


def _fly(config, ref, force=None, steps=250):
    """The true positions (K+1, 3) at the start and the ends of the control periods, and their times on
    the log's clock."""
    sim = SwarmSim(config)
    try:
        start = sim.reset(Scenario(start_position_m={"cf1": tuple(ref.position_m[0])}, hover_start=True), seed=0)
        if force is not None:
            sim.add_external_force("hidden", lambda t, s: np.tile(force, (1, 1)))
        t, p = [T0_S], [start.position_m[0].copy()]
        for _ in range(steps):
            res = sim.step({"cf1": SetpointCommand(*ref.at(T0_S + sim.time_s))})
            t.append(T0_S + res.t_s)
            p.append(res.states.position_m[0].copy())
        return np.array(t), np.array(p)
    finally:
        sim.close()


def _bias(gains):
    return FittedEffect(ConstantBias(), (), np.asarray(gains, dtype=float), np.zeros(3), {})


@pytest.fixture(scope="module")
def flights():
    config, ref = _config(), _reference()
    return config, ref, _fly(config, ref, BIAS_N), _fly(config, ref)


def test_rerun_with_the_hidden_force_reproduces_the_log(flights):
    config, ref, logged, nominal = flights
    tracks, refs = {"cf1": logged}, {"cf1": ref}
    span = (T0_S, T0_S + 2.5)
    before = sim_tracking_rms(config, tracks, refs, [], span)
    after = sim_tracking_rms(config, tracks, refs, [_bias(BIAS_N)], span)
    # The re-run without the force is our nominal flight: its RMS distance to the log, computed here.
    truth = math.sqrt(np.mean(np.sum((nominal[1][1:] - logged[1][1:]) ** 2, axis=1)))  # the 250 control instants
    assert truth > 0.002, "test premise: the hidden force moves the drone by mm"
    assert before == pytest.approx(truth, rel=1e-9)
    # Same simulator, seed and force: the re-run is the log (to rounding of the interpolation).
    assert after < 1e-9
    # Mocap latency is a measurement effect: it is not a force and leaves the re-run unchanged.
    latency = FittedEffect(MocapLatency(), (0.02,), np.array([1.0]), np.zeros(2), {})
    assert sim_tracking_rms(config, tracks, refs, [latency], span) == pytest.approx(truth, rel=1e-9)


def test_copies_in_one_world_fly_what_separate_runs_fly(flights):
    """The sets of effects asked for at once fly as copies of the swarm 100 m apart in one simulation: each
    copy's RMS equals the run of its own set alone (a simulation per set). Tolerance 1e-9 relative: the
    copies' positions carry the rounding of coordinates near 100 m (1e-14 m), not a different flight."""
    config, ref, logged, _ = flights
    tracks, refs, span = {"cf1": logged}, {"cf1": ref}, (T0_S, T0_S + 2.5)
    lag = FittedEffect(MotorLag(), (0.05,), np.array([1.0]), np.zeros(2), {})
    sets = [[], [_bias(BIAS_N), lag], [lag]]
    together = TrackingRerun(config, tracks, refs, span).fly(sets)
    alone = [sim_tracking_rms(config, tracks, refs, s, span) for s in sets]
    assert len(set(np.round(alone, 6))) == 3, "test premise: the three sets fly differently"
    np.testing.assert_allclose(together, alone, rtol=1e-9)


def test_motor_lag_hook_is_the_exact_step_response():
    """Thrust steps from 0.3 N to 0.4 N: the hook's force is gain (lagged - thrust) along body z, and the
    lagged thrust follows 0.4 - 0.1 exp(-t / tau) on the physics steps after the step."""
    tau, gain, dt = 0.05, 0.9, 0.002
    thrust = {"now": np.array([0.3])}
    hook = effect_hook(FittedEffect(MotorLag(), (tau,), np.array([gain]), np.zeros(2), {}), lambda: thrust["now"],
                       np.array([0.03]), dt)
    tilted = SimpleNamespace(names=("cf1",), t_s=0.0, position_m=np.array([[0.0, 0.0, 0.5]]), velocity_mps=np.zeros((1, 3)),
                             quaternion_xyzw=np.array([[math.sin(0.1), 0.0, 0.0, math.cos(0.1)]]))  # roll 0.2 rad
    body_z = np.array([0.0, -math.sin(0.2), math.cos(0.2)])
    np.testing.assert_allclose(hook(0.0, tilted), 0.0, atol=1e-15)  # at rest before the step
    thrust["now"] = np.array([0.4])
    for k in range(60):
        lagged = 0.4 - 0.1 * math.exp(-k * dt / tau)
        np.testing.assert_allclose(hook(dt * (k + 1), tilted)[0], gain * (lagged - 0.4) * body_z, rtol=1e-12)


def test_coarse_physics_rerun_keeps_the_figures(flights):
    """The diagnosis re-runs at 100 Hz physics (params/gap.yaml), the log here was flown at 500 Hz: the
    re-run with the hidden force stays within 1 mm of the log (measured 0.65 mm, the coarser integration's
    own error, against the 18.8 mm the force makes) and without it within 2 % of the 500 Hz figure
    (measured 0.4 %)."""
    config, ref, logged, _ = flights
    coarse = load_sim_config(overrides=all_effects_off({
        "physics_rate_hz": 100.0, "control_rate_hz": 100.0, "mocap": {"rate_hz": 100.0},
        "drones": {"cf1": {"model": "cf2x", "start_position_m": [0.0, 0.0, 0.5]}}}))
    tracks, refs, span = {"cf1": logged}, {"cf1": ref}, (T0_S, T0_S + 2.5)
    assert sim_tracking_rms(coarse, tracks, refs, [_bias(BIAS_N)], span) < 1e-3
    fine = sim_tracking_rms(config, tracks, refs, [], span)
    assert sim_tracking_rms(coarse, tracks, refs, [], span) == pytest.approx(fine, rel=0.02)
