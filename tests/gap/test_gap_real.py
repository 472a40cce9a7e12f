"""The diagnosis on the real flight logs (read in place from ../shared/data/real)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from lingp_mpc_ros.cli.cmd_gap import _real_tracking
from lingp_mpc_ros.flightdata import load_flight
from lingp_mpc_ros.gap import GapParams, build_gap_data, diagnose

NS = "neural-swarm"


@pytest.fixture(scope="module")
def pair_diag(real_data_dir):
    flights = [f for n in ("cf50", "cf51") for f in
               load_flight(real_data_dir / NS / f"dc19_random_walk_small_small_{n}_04.csv")]
    return diagnose(flights)


def test_random_walk_pair_downwash_first_below_the_other_drone(pair_diag):
    """Neural-Swarm dc19 pair: the README measures -7.6..-10 g within 5 cm under the other drone."""
    assert pair_diag.ranking[0].effect == "downwash"
    assert pair_diag.ranking[0].params["amplitude_n"] > 0  # pushes the lower drone down
    top = pair_diag.where[0]
    assert top.label.startswith("below the other drone") and top.channel == "force_z"
    assert -11.0 < top.median_g < -6.0 and top.support > 300
    # the fitted downwash shrinks the held-out z residual by more than half
    assert pair_diag.gap_after["residual_rms_g"]["z"] < 0.5 * pair_diag.gap_before["residual_rms_g"]["z"]


def test_ground_effect_random_walk(real_data_dir):
    """dc20 ground random walk: +2 g median z residual below 3 cm of height (n ~ 280), -0.3 g elsewhere.

    Evidence for the ranking: every Neural-Swarm log carries a constant horizontal offset of about
    +0.4 g in x and -0.3 g in y (also at 1 m height, see the pair), so a constant bias explains
    more held-out variance than the ground effect does; the ground effect is the only
    height-dependent effect selected, with a positive gain, and it is where the residual concentrates.
    """
    diag = diagnose(load_flight(real_data_dir / NS / "dc20_random_walk_small_ground_01_cf50.csv"))
    assert diag.where[0].feature == "height_m" and diag.where[0].label.startswith("near the ground")
    assert diag.where[0].magnitude_g > 1.0
    effects = [r.effect for r in diag.ranking]
    assert "ground_effect" in effects
    ge = diag.ranking[effects.index("ground_effect")]
    assert ge.params["gain"] > 0
    aero = [e for e in effects if e not in ("bias_wind",)]
    assert aero[0] == "ground_effect"


@pytest.mark.parametrize("path", ["nanobench/B2_circle_fast_rep1.csv", "imrclab/flights/brushed_jana02_figure8_h0.3.csv"])
def test_nanobench_imrclab_show_rotor_drag(real_data_dir, path):
    """NanoBench / IMRCLab: what the data honestly show is horizontal drag, not a thrust constant.

    Evidence: the horizontal residual correlates with the velocity at -0.8..-0.9 in x and y, a slope
    of about -1.2 g per m/s in all four flights; the z residual is flat in battery voltage within
    ~1 g (NanoBench thrust is hover-calibrated per flight, IMRCLab's kf = 2.0e-8 gives 34.8 g hover
    thrust for 34.7 g), so a thrust-constant or battery scaling is not the leading effect.
    """
    diag = diagnose(load_flight(real_data_dir / path))
    assert diag.ranking[0].effect == "rotor_drag"
    assert diag.ranking[0].params["c_xy_n_per_mps"] > 0.005  # opposes the motion
    assert "thrust_scale" not in [r.effect for r in diag.ranking[:1]]
    assert diag.gap_after["residual_rms_g"]["total"] < diag.gap_before["residual_rms_g"]["total"]


def _flights(real_data_dir, stem, ids):
    return [f for n in ids for f in load_flight(real_data_dir / NS / f"{stem}_{n}.csv")]


def test_shared_swap_pair_no_crash_downwash_first_below_the_other_drone(real_data_dir):
    """dc21 swap (both drones airborne for the whole log, it starts and ends in the air): the re-run span comes
    from the airborne rows (it used to assume a take-off and raised IndexError); downwash first by consequence,
    the first region below the other drone. Shortened to 3 s the logs are skipped with the reason, no traceback."""
    paths = [real_data_dir / NS / f"dc21_swap_ss_03_{n}.csv" for n in ("cf50", "cf51")]
    flights = [f for p in paths for f in load_flight(p)]
    params = GapParams()
    tracking, note = _real_tracking(paths, flights, build_gap_data(flights, params), "sim.yaml", params)
    assert tracking is not None and note == ""
    diag = diagnose(flights, params)
    assert diag.ranking[0].effect == "downwash" and diag.ranking[0].openloop_gain_cm > 0
    assert diag.where[0].label.startswith("below the other drone") and diag.where[0].channel == "force_z"
    short = [dataclasses.replace(f, **{k: getattr(f, k)[:300] for k in _SERIES if getattr(f, k) is not None})
             for f in flights]
    tracking, note = _real_tracking(paths, short, build_gap_data(short, params), "sim.yaml", params)
    assert tracking is None and "airborne together for" in note


_SERIES = ("t_s", "position_m", "quaternion_xyzw", "velocity_mps", "thrust_n", "acceleration_mps2", "rotor_thrust_n",
           "rpm", "vbat_v")


@pytest.mark.parametrize("stem,ids", [("dc19_random_walk_large_small_02", ("cf102", "cf50")),
                                      ("dc20_random_walk_ssl_04", ("cf50", "cf52", "cf101")),
                                      ("dc20_random_walk_sss_00", ("cf50", "cf51", "cf52"))])
def test_n_drone_flights_downwash_first_with_the_registry_masses_and_lags(real_data_dir, stem, ids):
    """Large (Parrot frame, 67 g) and small (32 g) drones, and three small ones: masses from
    params/vehicles.yaml, one jet amplitude per ordered type pair (each pushing down), downwash first by
    consequence. The nominal thrust passes through each type's known motor lag (a stock CF2.1: the authors'
    0.84/0.16 at 100 Hz, tau = -0.01/ln 0.84 = 57 ms): without it the three-small-drone flight ranked motor
    lag first (fitted 0.09 s against a nominal model with no lag); with it, what lag is left moves the drone
    less than the jets (measured: downwash cuts the q99 open-loop error 7.7 -> 6.1 cm, the lag-like rest,
    fitted as a 0.1 s pose latency, 7.7 -> 7.1 cm)."""
    diag = diagnose(_flights(real_data_dir, stem, ids))
    masses = {v["drone"]: v["mass_kg"] for v in diag.vehicles}
    assert all(masses[i] == (0.067 if i.startswith("cf10") else 0.032) for i in ids)
    lags = {v["drone"]: v["nominal_motor_lag_s"] for v in diag.vehicles}
    assert all(lags[i] > 0 for i in ids)
    assert all(lags[i] == pytest.approx(-0.01 / math.log(0.84), rel=0.01) for i in ids if not i.startswith("cf10"))
    top = diag.ranking[0]
    assert top.effect == "downwash"
    amplitudes = {k: v for k, v in top.params.items() if k.startswith("amplitude_")}
    assert all(v > 0 for v in amplitudes.values())
    if any(i.startswith("cf10") for i in ids):
        assert "amplitude_cf21_parrot_over_cf21_stock_n" in amplitudes
