"""The closed loop flies the same on both effects paths: the 8 s swap (realistic, dz 0.3 m, seed 0).

``lingp fly --json`` with the nominal LinMPC, and the oracle LinMPC (the simulator's true force
as its affine term, :func:`lingp_mpc_ros.experiments.runner.run_flight`; ``lingp fly`` does not
offer it), each once on the numpy path and once on the kernel. The RMS z error must agree to
1e-9 m: per step the paths differ by ~1e-16 relative (tests/sim_bridge/test_kernel.py), and a
stable closed loop does not grow that to the 1e-9 of a real difference; a millimetre-level
RMS (~1e-2 m) makes 1e-9 seven digits.
"""

from __future__ import annotations

import json

import pytest

from lingp_mpc_ros.cbuild import find_compiler
from sim_bridge import kernel as kernel_module

from tests.conftest import run_cli

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="no C compiler (`cc`): the kernel cannot be built")


def test_lingp_fly_linmpc_same_on_both_paths(capsys, tmp_path, monkeypatch):
    rms = {}
    for path in ("numpy", "c"):
        monkeypatch.setenv(kernel_module.ENV_SWITCH, path)
        out = run_cli(capsys, ["fly", "--controller", "linmpc", "--dz", "0.3", "--preset", "realistic", "--seed", "0",
                               "--json", "--out", str(tmp_path / path)])
        rms[path] = json.loads(out)["rms_z_error_m"]
    assert rms["c"] == pytest.approx(rms["numpy"], abs=1e-9, rel=0)
    assert 1e-4 < rms["numpy"] < 0.1


def test_oracle_flight_same_on_both_paths():
    from lingp_mpc_ros.experiments.plans import scenario_plan
    from lingp_mpc_ros.experiments.runner import run_flight
    from lingp_mpc_ros.planning import load_planner_params
    from lingp_mpc_ros.roles.fly_params import load_fly_params

    fly = load_fly_params()
    plan = scenario_plan("swap", load_planner_params(), 0.3, fly.lower_drone, fly.upper_drone)
    rms = {path: run_flight(plan, "oracle", "realistic", 0, fly=fly,
                            sim_extra_overrides={"physics_kernel": path}).metrics.rms_z_error_m
           for path in ("numpy", "c")}
    assert rms["c"] == pytest.approx(rms["numpy"], abs=1e-9, rel=0)
    assert 1e-4 < rms["numpy"] < 0.1
