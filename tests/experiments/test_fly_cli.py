"""``lingp fly --controller pid`` and ``lingp fly --preset paper``: one 8 s swap each (dz 0.3 m, seed 0).

The LinMPC rows on the realistic preset are the session fixture ``swaps`` (tests/conftest.py).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.errors import DataError
from lingp_mpc_ros.flightdata import force_samples, load_flight
from tests.conftest import run_cli, sim_yaml, vehicles_yaml


def _fly(capsys, tmp_path, *extra):
    out = run_cli(capsys, ["fly", "--dz", "0.3", "--seed", "0", "--json", "--out", str(tmp_path), *extra])
    return json.loads(out), tmp_path / "fly.mcap"


def _topic_counts(bag) -> dict:
    from lingp_mpc_ros.bag.reader import bag_info

    return {t: info.count for t, info in bag_info(bag).topics.items()}


def test_fly_pid_tracks_within_bounds_and_logs_setpoints(capsys, tmp_path):
    """The onboard PID flies the swap: no motor commands and no MPC status in the log, only setpoints.

    Bounds (measured 2.8 cm RMS, 10.7 cm max, 0.31 m separation): the PID has no downwash model and
    sags under the upper drone, so 5 cm RMS / 15 cm max; the drones keep more than 0.25 m apart; the
    tilt stays within the onboard PID's limit (params/sim.yaml).
    """
    m, bag = _fly(capsys, tmp_path, "--controller", "pid")
    assert m["controller"] == "pid" and m["preset"] == "realistic"
    assert m["rms_z_error_m"] < 0.05 and m["max_abs_z_error_m"] < 0.15, m
    assert m["min_separation_m"] > 0.25
    assert m["max_tilt_rad"] <= sim_yaml()["onboard_pid"]["max_tilt_rad"]
    assert math.isnan(m["max_command_sq"])
    assert (m["solver_failures"], m["lqr_fallbacks"], m["nominal_fallbacks"], m["hold_steps"]) == (0, 0, 0, 0)
    counts = _topic_counts(bag)
    for d in ("cf1", "cf2"):
        assert counts[f"/{d}/cmd_position"] == 800  # 8 s at 100 Hz
        assert f"/{d}/cmd_motors" not in counts and f"/{d}/status" not in counts
    # The flight-log loader needs motor commands for the thrust: a PID flight gives no force samples.
    with pytest.raises(DataError, match="cmd_motors"):
        load_flight(bag)


def test_fly_paper_preset_applies_the_gym_formula(capsys, tmp_path):
    """Nominal LinMPC under the ``paper`` preset: the force the bag shows on the lower drone is the
    gym-pybullet-drones formula, written out here with params/sim.yaml's constants, at the logged
    relative positions.

    At d_z = 0.3 m the formula gives 0.84 N directly below, 3 m g: the rotors saturate and the
    lower drone sinks to d_z = 0.45 m (peak force there 0.35 N). Tolerances relative to that peak, as
    for the realistic preset (tests/flightdata/test_mcap_against_sim.py): the Savitzky-Golay
    derivative smooths the 6 cm-wide jet; measured RMS 0.7 %, max 6 %, impulse 0.9 %.
    """
    m, bag = _fly(capsys, tmp_path, "--preset", "paper")
    assert m["preset"] == "paper" and m["controller"] == "linmpc"
    params = load_mpc_params()
    assert m["max_command_sq"] == pytest.approx(params.model.input_bounds_radps2[1], rel=1e-9), "premise: saturated"
    assert m["min_separation_m"] >= params.constraints.min_separation_m and m["max_tilt_rad"] <= params.constraints.tilt_max_rad
    assert m["lqr_fallbacks"] == 0 and m["hold_steps"] == 0
    flights = {f.name: f for f in load_flight(bag)}
    lower, upper = flights["cf1"], flights["cf2"]
    samples = force_samples(lower)
    above = np.stack([np.interp(samples.t_s, upper.t_s, upper.position_m[:, i]) for i in range(3)], axis=1)
    d = above - samples.position_m
    sim = sim_yaml()
    c = sim["effects"]["downwash"]["paper"]
    r_prop = vehicles_yaml()["types"][sim["drones"]["cf2"]["model"]]["prop_radius_m"]
    dz, dxy = d[:, 2], np.hypot(d[:, 0], d[:, 1])
    alpha = c["coeff_1"] * (r_prop / (4.0 * np.maximum(dz, c["dz_min_m"]))) ** 2
    beta = np.maximum(np.abs(c["coeff_2_per_m"] * dz + c["coeff_3_m"]), c["beta_min_m"])
    truth = np.where(dz > 0, -alpha * np.exp(-0.5 * (dxy / beta) ** 2), 0.0)
    peak = np.max(np.abs(truth))
    assert peak > 0.2, "test premise: the pass gives a strong push"
    err = samples.f_a_n[:, 2] - truth
    assert np.sqrt(np.mean(err ** 2)) < 0.02 * peak
    assert np.max(np.abs(err)) < 0.1 * peak
    assert np.sum(samples.f_a_n[:, 2]) == pytest.approx(np.sum(truth), rel=0.03)
