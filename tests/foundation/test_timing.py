"""params/timing.yaml is the one source of the rates: every other file derives from it, and a
file that sets a rate anyway must agree with it (the error names both files and both values)."""

from __future__ import annotations

import shutil

import pytest
import yaml

from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.params import load_yaml, params_dir
from lingp_mpc_ros.planning import load_planner_params
from lingp_mpc_ros.timing import Timing, load_timing
from sim_bridge.config import load_sim_config


def _copy_params(tmp_path, monkeypatch):
    """A private copy of params/ that LINGP_PARAMS_DIR points at."""
    target = tmp_path / "params"
    shutil.copytree(params_dir(), target)
    monkeypatch.setenv("LINGP_PARAMS_DIR", str(target))
    return target


def _edit(path, section, **values):
    data = load_yaml(path)
    data[section]["ros__parameters"].update(values)
    path.write_text(yaml.safe_dump(data))


def test_every_rate_derives_from_the_timing_block(tmp_path, monkeypatch):
    # Change the block (1 kHz physics, 200 Hz control, 250 Hz mocap, 20 Hz LinGP): every consumer follows.
    params = _copy_params(tmp_path, monkeypatch)
    _edit(params / "timing.yaml", "/timing", physics_rate_hz=1000.0, control_rate_hz=200.0, mocap_rate_hz=250.0,
          linearizer_rate_hz=20.0)
    sim = load_sim_config()
    assert (sim.physics_rate_hz, sim.control_rate_hz, sim.mocap.rate_hz) == (1000.0, 200.0, 250.0)
    assert sim.control_dt_s == pytest.approx(0.005, rel=1e-12)
    assert load_mpc_params().control_period_s == pytest.approx(0.005, rel=1e-12)
    assert load_planner_params().control_period_s == pytest.approx(0.005, rel=1e-12)
    assert load_fly_params().linearizer.rate_hz == 20.0


def test_the_shipped_files_hold_no_rate_of_their_own():
    for name, section, keys in (("sim.yaml", "/sim_bridge", ("physics_rate_hz", "control_rate_hz")),
                                ("bridge.yaml", "/sim_bridge", ("physics_rate_hz", "control_rate_hz", "mocap_rate_hz")),
                                ("mpc.yaml", "/mpc_controller", ("control_period_s",)),
                                ("planner.yaml", "/planner", ("control_period_s",)),
                                ("fly.yaml", "/fly", ("physics_rate_hz", "control_rate_hz", "mocap_rate_hz"))):
        values = load_yaml(params_dir() / name)[section]["ros__parameters"]
        assert not set(keys) & set(values), name
    assert "rate_hz" not in load_yaml(params_dir() / "sim.yaml")["/sim_bridge"]["ros__parameters"]["mocap"]
    assert "rate_hz" not in load_yaml(params_dir() / "fly.yaml")["/fly"]["ros__parameters"]["linearizer"]


@pytest.mark.parametrize("name, section, key, value, pattern", [
    ("sim.yaml", "/sim_bridge", "physics_rate_hz", 240.0, r"physics_rate_hz = 240\.0 .*timing\.yaml: physics_rate_hz = 500\.0"),
    ("mpc.yaml", "/mpc_controller", "control_period_s", 0.02, r"control_period_s = 0\.02 .*timing\.yaml: control_period_s = 0\.01"),
    ("planner.yaml", "/planner", "control_period_s", 0.02, r"control_period_s = 0\.02 .*timing\.yaml: control_period_s = 0\.01"),
])
def test_a_file_that_disagrees_with_the_block_is_named_with_both_values(tmp_path, monkeypatch, name, section, key, value,
                                                                       pattern):
    params = _copy_params(tmp_path, monkeypatch)
    _edit(params / name, section, **{key: value})
    load = {"sim.yaml": load_sim_config, "mpc.yaml": load_mpc_params, "planner.yaml": load_planner_params}[name]
    with pytest.raises(ParameterError, match=f"{name}:{section}: {pattern}"):
        load()


def test_a_file_that_agrees_with_the_block_loads():
    # e.g. an old sim.yaml that still says 500 Hz: nothing to complain about.
    values = Timing(500.0, 100.0, 100.0, 10.0).fill({"physics_rate_hz": 500, "mocap": {"enabled": True}},
                                                     {"physics_rate_hz": "physics_rate_hz", "mocap.rate_hz": "mocap_rate_hz"},
                                                     "x.yaml:/x")
    assert values == {"physics_rate_hz": 500.0, "mocap": {"enabled": True, "rate_hz": 100.0}}


@pytest.mark.parametrize("rates, field", [
    ((500.0, 120.0, 100.0, 10.0), "control_rate_hz"),     # 500 / 120 is no whole number of physics steps
    ((500.0, 100.0, 150.0, 10.0), "mocap_rate_hz"),
    ((500.0, 100.0, 100.0, 30.0), "linearizer_rate_hz"),  # LinGP ticks must be control ticks
    ((0.0, 100.0, 100.0, 10.0), "physics_rate_hz"),
    ((500.0, float("nan"), 100.0, 10.0), "control_rate_hz"),
])
def test_inconsistent_rates_are_named(rates, field):
    with pytest.raises(ParameterError, match=f"timing.{field} = "):
        Timing(*rates)


def test_the_block_has_no_defaults_and_every_rate_is_required(tmp_path):
    path = tmp_path / "timing.yaml"
    path.write_text(yaml.safe_dump({"/timing": {"ros__parameters": {"physics_rate_hz": 500.0}}}))
    with pytest.raises(ParameterError, match=r"missing parameter\(s\) \['control_rate_hz', 'linearizer_rate_hz', 'mocap_rate_hz'\]"):
        load_timing(path)
    with pytest.raises(TypeError):
        Timing()  # type: ignore[call-arg]
