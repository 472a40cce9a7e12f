"""Bad commands are clamped or rejected and counted; unknown names; the timeout failsafe."""

from __future__ import annotations

import numpy as np
import pytest

from sim_bridge.commands import SetpointCommand
from sim_bridge.state import UnknownDroneError
from sim_bridge.swarm_sim import Scenario

DRONES = {"cf1": {"start_position_m": [0.0, 0.0, 1.0]}, "cf2": {"start_position_m": [1.0, 0.0, 1.0]}}


def hover_u(sim):
    return np.full(4, sim.config.drones[0].params.hover_rotor_speed_radps ** 2)


@pytest.mark.parametrize("bad, reason, applied", [
    ([np.nan, 1.0, 1.0, 1.0], "non_finite", "previous"),
    ([np.inf, 1.0, 1.0, 1.0], "non_finite", "previous"),
    ([1.0, 2.0, 3.0], "bad_shape", "previous"),
    ([-5.0, -1.0, -1.0, -1.0], "negative", "zeros"),
    ([1e12, 1e12, 1e12, 1e12], "over_limit", "max"),
])
def test_bad_motor_commands_counted(sim_factory, bad, reason, applied):
    sim = sim_factory(drones=DRONES)
    sim.reset(Scenario(hover_start=True), seed=0)
    u = hover_u(sim)
    sim.step({"cf1": u, "cf2": u})
    result = sim.step({"cf1": np.array(bad), "cf2": u})
    assert result.command_counts["cf1"] == {reason: 1}
    assert result.command_counts["cf2"] == {}
    assert [(e.drone, e.reason) for e in result.command_events] == [("cf1", reason)]
    assert np.isnan(result.command_events[0].value).any() == np.isnan(bad).any()
    w_max2 = sim.config.drones[0].params.rotor_speed_max_radps ** 2
    expected = {"previous": u, "zeros": np.zeros(4), "max": np.full(4, w_max2)}[applied]
    np.testing.assert_allclose(result.applied_command_radps2[0], expected)
    assert np.all(np.isfinite(result.states.x))
    for _ in range(20):
        result = sim.step({"cf1": np.array(bad), "cf2": u})
    assert result.command_counts["cf1"][reason] == 21
    assert np.all(np.isfinite(result.states.x))
    assert result.command_events and result.command_events[0].reason == reason


def test_nan_setpoint_rejected(sim_factory):
    sim = sim_factory(drones=DRONES)
    sim.reset(seed=0)
    result = sim.step({"cf1": SetpointCommand(np.array([0.0, np.nan, 1.0]))})
    assert result.command_counts["cf1"] == {"non_finite_setpoint": 1}
    assert result.failsafe[0] == "idle"


def test_unknown_drone_raises_with_names(sim_factory):
    sim = sim_factory(drones=DRONES)
    sim.reset(seed=0)
    with pytest.raises(UnknownDroneError, match=r"cf7.*cf1.*cf2"):
        sim.step({"cf7": np.zeros(4)})


def test_unknown_drone_reported(sim_factory):
    sim = sim_factory({"on_unknown_drone": "report"}, drones=DRONES)
    sim.reset(seed=0)
    result = sim.step({"cf7": np.zeros(4), "cf1": np.zeros(4)})
    assert result.unknown_drones == ("cf7",)


@pytest.mark.parametrize("action", ["land", "cut"])
def test_timeout_failsafe_hold_then_land_or_cut(sim_factory, action):
    fs = {"timeout_s": 0.25, "hold_s": 0.5, "action": action, "land_speed_mps": 0.5, "landed_height_m": 0.05}
    sim = sim_factory({"failsafe": fs}, drones=DRONES)
    sim.reset(Scenario(hover_start=True), seed=0)
    u = hover_u(sim)
    modes, z = [], []
    for k in range(int(4.0 * 120)):
        commands = {"cf2": u} if k >= 12 else {"cf1": u, "cf2": u}  # cf1 silent after 0.1 s
        result = sim.step(commands)
        modes.append(result.failsafe[0])
        z.append(result.states.position_m[0, 2])
        assert result.failsafe[1] == "ok"
    t = np.arange(1, len(modes) + 1) / 120.0
    last_cmd = 11 / 120.0
    first_hold = t[modes.index("hold")] if "hold" in modes else None
    # The state machine runs at the start of each period: hold begins in the first period after the timeout.
    assert first_hold is not None and 0.0 < first_hold - (last_cmd + 0.25) <= 2 / 120.0 + 1e-9
    hold_z = np.array(z)[np.array(modes) == "hold"]
    assert np.all(np.abs(hold_z - 1.0) < 0.01)  # holds altitude within 1 cm
    if action == "land":
        assert "landing" in modes and modes[-1] == "cut"
        assert z[-1] < 0.05
    else:
        assert "landing" not in modes and modes[-1] == "cut"
    # A cut latches: commands no longer restart the motors.
    result = sim.step({"cf1": u, "cf2": u})
    assert result.failsafe[0] == "cut"
    np.testing.assert_allclose(result.applied_command_radps2[0], 0.0)


def test_new_command_ends_hold(sim_factory):
    sim = sim_factory({"failsafe": {"timeout_s": 0.1, "hold_s": 5.0}}, drones=DRONES)
    sim.reset(Scenario(hover_start=True), seed=0)
    u = hover_u(sim)
    for _ in range(30):
        result = sim.step({"cf2": u})
    assert result.failsafe[0] == "hold"
    result = sim.step({"cf1": u, "cf2": u})
    assert result.failsafe[0] == "ok"


@pytest.mark.parametrize("case", ["good", "over_limit", "nan", "negative", "bad_shape", "missing", "order",
                                  "setpoint", "motor_command"])
def test_swarm_motor_check_agrees_with_per_drone_sanitation(case):
    # The one-shot check of a whole swarm's motor commands must accept exactly what the per-drone
    # sanitizer passes unchanged and silently, and hand back the same values.
    from sim_bridge.commands import CommandSanitizer, MotorCommand

    names = ("cf1", "cf2", "cf3")
    san = CommandSanitizer(names, np.array([0.0, 10.0, 0.0]), np.array([100.0, 100.0, 50.0]))
    u = {"cf1": np.array([1.0, 2.0, 3.0, 100.0]), "cf2": [10.0, 20.0, 30.0, 40.0], "cf3": (0.0, 5.0, 50.0, 7.0)}
    if case == "over_limit":
        u["cf3"] = (0.0, 5.0, 50.1, 7.0)
    elif case == "nan":
        u["cf2"] = [10.0, np.nan, 30.0, 40.0]
    elif case == "negative":
        u["cf2"] = [9.0, 20.0, 30.0, 40.0]  # below cf2's own minimum of 10
    elif case == "bad_shape":
        u["cf1"] = np.ones(3)
    elif case == "missing":
        del u["cf3"]
    elif case == "order":
        u = {"cf2": u["cf2"], "cf1": u["cf1"], "cf3": u["cf3"]}
    elif case == "setpoint":
        u["cf1"] = SetpointCommand(np.zeros(3))
    elif case == "motor_command":
        u["cf1"] = MotorCommand(np.array([1.0, 2.0, 3.0, 4.0]))
    batch = san.motors_all_good(u)
    per_drone = []
    for i, name in enumerate(names):
        cmd = u.get(name)
        raw = cmd.rotor_speed_sq_radps2 if isinstance(cmd, MotorCommand) else cmd
        per_drone.append(None if cmd is None or isinstance(cmd, SetpointCommand) else san.motor(i, raw))
    silent = not san.take_events() and tuple(u) == names and all(
        p is not None and np.array_equal(p, np.ravel(np.asarray(
            u[n].rotor_speed_sq_radps2 if isinstance(u[n], MotorCommand) else u[n], dtype=float)))
        for p, n in zip(per_drone, names))
    assert (batch is not None) == silent == (case in ("good", "motor_command"))
    if batch is not None:
        np.testing.assert_array_equal(batch, np.stack(per_drone))
