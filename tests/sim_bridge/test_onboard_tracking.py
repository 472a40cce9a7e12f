"""The onboard full-state tracking controller (what flies cmd_full_state) in the simulator."""

from __future__ import annotations

import numpy as np

from sim_bridge.commands import FullStateCommand
from sim_bridge.config import DroneParams, TrackingGains
from sim_bridge.onboard_tracking import OnboardTracking

GRAVITY_MPS2 = 9.81


def _circle(t: float, radius_m: float = 0.3, omega_radps: float = 1.5) -> FullStateCommand:
    """A horizontal circle at 1 m, its velocity and acceleration in closed form."""
    c, s = np.cos(omega_radps * t), np.sin(omega_radps * t)
    return FullStateCommand(np.array([radius_m * c, radius_m * s, 1.0]),
                            np.array([-radius_m * omega_radps * s, radius_m * omega_radps * c, 0.0]),
                            -radius_m * omega_radps ** 2 * np.array([c, s, 0.0]), 0.3)


def test_at_the_setpoint_at_rest_it_commands_hover_on_equal_rotors():
    vehicle = DroneParams()
    tracker = OnboardTracking(TrackingGains(), vehicle, dt_s=0.01)
    x = np.zeros(12)
    x[2] = 1.0
    u = tracker.step(x, FullStateCommand(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3)))
    np.testing.assert_allclose(u, vehicle.mass_kg * GRAVITY_MPS2 / (4 * vehicle.kf_n_per_radps2), rtol=1e-9)


def test_acceleration_feed_forward_adds_its_thrust():
    # F = m (a_ff + g) at the setpoint, level: 1 m/s^2 upward adds m * 1 N, spread over four rotors.
    vehicle = DroneParams()
    tracker = OnboardTracking(TrackingGains(), vehicle, dt_s=0.01)
    x = np.zeros(12)
    u = tracker.step(x, FullStateCommand(np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 1.0])))
    np.testing.assert_allclose(u, vehicle.mass_kg * (GRAVITY_MPS2 + 1.0) / (4 * vehicle.kf_n_per_radps2), rtol=1e-9)


def test_sim_tracks_a_circle_given_position_velocity_and_acceleration(sim_factory):
    sim = sim_factory(drones={"cf1": {"start_position_m": [0.3, 0.0, 1.0]}}, overrides={})
    sim.reset(seed=0)
    dt = sim.config.control_dt_s
    errors, yaws = [], []
    for k in range(int(8.0 / dt)):
        result = sim.step({"cf1": _circle(k * dt)})
        if result.t_s >= 4.0:
            errors.append(result.states.position_m[0] - _circle(result.t_s).position_m)
            yaws.append(result.states.rpy_rad[0, 2])
    err = np.linalg.norm(np.array(errors), axis=1)
    # 0.68 m/s^2 of centripetal acceleration fed forward: the error stays at the
    # millimetre-to-centimetre level one control period of hold allows (measured 1.1 cm; 4.3 cm without the feed-forward).
    assert err.max() < 0.02
    assert abs(np.mean(yaws) - 0.3) < 0.02


def test_without_the_feed_forward_the_same_circle_lags_more(sim_factory):
    # The acceleration term is what the MPC puts its disturbance compensation into: it must matter.
    def run(with_ff: bool) -> float:
        sim = sim_factory(drones={"cf1": {"start_position_m": [0.3, 0.0, 1.0]}})
        sim.reset(seed=0)
        dt = sim.config.control_dt_s
        worst = 0.0
        for k in range(int(6.0 / dt)):
            sp = _circle(k * dt)
            if not with_ff:
                sp = FullStateCommand(sp.position_m, sp.velocity_mps, np.zeros(3), sp.yaw_rad)
            result = sim.step({"cf1": sp})
            if result.t_s >= 3.0:
                worst = max(worst, float(np.linalg.norm(result.states.position_m[0] - _circle(result.t_s).position_m)))
        return worst

    assert run(False) > 2 * run(True)


def test_a_non_finite_full_state_is_rejected_and_counted(sim_factory):
    sim = sim_factory(drones={"cf1": {"start_position_m": [0.0, 0.0, 0.0]}})
    sim.reset(seed=0)
    result = sim.step({"cf1": FullStateCommand(np.array([0.0, np.nan, 1.0]), np.zeros(3), np.zeros(3))})
    assert result.command_counts["cf1"] == {"non_finite_setpoint": 1}
