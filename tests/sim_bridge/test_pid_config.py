"""Onboard PID tracking and configuration validation."""

from __future__ import annotations

import numpy as np
import pytest

from sim_bridge.commands import SetpointCommand
from sim_bridge.config import load_sim_config, DroneParams, PidGains
from sim_bridge.errors import SimConfigError
from sim_bridge.onboard_pid import OnboardPid


@pytest.mark.parametrize("effects_off", [True, False])
def test_pid_takes_off_and_holds_setpoint(sim_factory, effects_off):
    drones = {"cf1": {"start_position_m": [0.0, 0.0, 0.0]}, "cf2": {"start_position_m": [0.1, 0.0, 0.0]}}
    sim = sim_factory(drones=drones, effects_off=effects_off)
    sim.reset(seed=0)
    sp = {"cf1": SetpointCommand(np.array([0.3, -0.2, 1.0]), yaw_rad=0.5),
          "cf2": SetpointCommand(np.array([0.3, -0.2, 1.3]), yaw_rad=0.0)}
    errors = []
    for k in range(8 * 120):
        result = sim.step(sp)
        if result.t_s >= 6.0:
            errors.append(result.states.position_m - [[0.3, -0.2, 1.0], [0.3, -0.2, 1.3]])
    errors = np.abs(np.array(errors))
    # Bound: 2 cm without effects; 5 cm with downwash from cf2 straight above cf1 (integrators reject it).
    bound = 0.02 if effects_off else 0.05
    assert errors.max() < bound
    assert abs(result.states.rpy_rad[0, 2] - 0.5) < 0.02


def test_pid_class_is_reusable_without_sim():
    pid = OnboardPid(PidGains(), DroneParams(), dt_s=0.01)
    x = np.zeros(12)
    x[2] = 1.0
    out = pid.step(x, np.array([0.0, 0.0, 1.0]))
    # At the setpoint and at rest: hover thrust, equal rotors.
    np.testing.assert_allclose(out.rotor_speed_sq_radps2, pid.hover_rotor_speed_sq_radps2, rtol=1e-9)
    assert not out.saturated


def test_control_rate_must_divide_physics_rate():
    with pytest.raises(SimConfigError, match="control_rate_hz.*120.*physics_rate_hz=500"):
        load_sim_config(overrides={"control_rate_hz": 120.0})
    cfg = load_sim_config(overrides={"physics_rate_hz": 240.0, "control_rate_hz": 120.0, "mocap": {"rate_hz": 120.0}})
    assert cfg.steps_per_control == 2 and cfg.control_dt_s == pytest.approx(1 / 120)


@pytest.mark.parametrize("overrides, match", [
    ({"effects": {"downwash": {"preset": "fancy"}}}, "preset.*fancy"),
    ({"effects": {"wind": {"speed": 1}}}, "unknown parameter.*speed"),
    ({"drones": {"drone1": {}}}, "drone1"),
    ({"drones": {"cf1": {"model": "cf9"}}}, "model.*cf9"),
    ({"drones": {"cf1": {"mass_kg": -1.0}}}, "mass_kg.*-1"),
    ({"mocap": {"rate_hz": 7.0}}, "rate_hz"),
    ({"failsafe": {"action": "explode"}}, "action.*explode"),
])
def test_bad_config_names_the_field(overrides, match):
    with pytest.raises(SimConfigError, match=match):
        load_sim_config(overrides=overrides)


def test_heterogeneous_swarm_from_params():
    cfg = load_sim_config(overrides={"drones": {"cf1": {"model": "cf21_stock"}, "cf2": {"model": "cf21_parrot"},
                                                "cf10": {"model": "cf2x", "mass_kg": 0.03}}})
    assert cfg.drone_names == ("cf1", "cf2", "cf10")
    assert [d.params.mass_kg for d in cfg.drones] == [0.032, 0.067, 0.03]


def test_drone_defaults_are_the_cf2x_model_of_the_params_file():
    # The rest of SimConfig: tests/foundation/test_params_defaults.py.
    assert load_sim_config().drones[0].params == DroneParams()  # cf1 is the cf2x model
