"""The ``realistic`` downwash preset against the real neural-swarm flight (medians computed here)."""

from __future__ import annotations

import numpy as np
import pytest

from lingp_mpc_ros.flightdata import binned_residual_medians, interaction_samples, load_flight
from sim_bridge.config import load_sim_config
from sim_bridge.downwash import DownwashModel

GRAM_N = 9.80665e-3


@pytest.fixture(scope="module")
def real_pair(real_data_dir):
    ns = real_data_dir / "neural-swarm"
    flights = [load_flight(ns / f"dc19_random_walk_small_small_{n}_04.csv")[0] for n in ("cf50", "cf51")]
    return interaction_samples(flights)


def test_realistic_preset_reproduces_real_binned_medians(real_pair):
    d = real_pair.pair_d_m
    f_z = real_pair.f_a_n[:, 2]
    data = binned_residual_medians(d[:, None, :], f_z)
    config = load_sim_config()
    assert config.effects.downwash.preset == "realistic"
    model = DownwashModel(config.effects.downwash, np.full(2, 0.0231), np.full(2, 0.032))
    # The model's force on "self" at each real relative position (self at the origin).
    pos = np.zeros((len(d), 2, 3))
    pos[:, 1, :] = d
    predicted = np.array([model.forces_z_n(p)[0] for p in pos])
    # The log's thrust model is biased by about -0.7 g: not an interaction, so the preset does not carry
    # it. Measured as tools/calibrate_downwash.py does, far from any interaction.
    far = (d[:, 2] <= 0) | (np.hypot(d[:, 0], d[:, 1]) > 0.3)
    offset_n = float(np.median(f_z[far]))
    sim = binned_residual_medians(d[:, None, :], predicted + offset_n)
    bare = binned_residual_medians(d[:, None, :], predicted)
    for region in ("below_5cm", "lateral_5_10cm", "elsewhere"):
        assert data[region].count > 600
    # The data: about -7.8 g directly below, -4.3 g at 5-10 cm, -0.7 g elsewhere (bootstrap standard
    # errors of these medians: 0.14, 0.13, 0.01 g). Tolerances relative to the effect: 10 % of the
    # interaction where there is one (measured: 0.05 g and 0.25 g off), and 0.1 g elsewhere, where
    # the preset must add nothing.
    for region in ("below_5cm", "lateral_5_10cm"):
        effect_g = data[region].median_g - offset_n / GRAM_N
        assert abs(sim[region].median_g - data[region].median_g) <= 0.1 * abs(effect_g), (region, sim, data)
    assert sim["elsewhere"].median_g == pytest.approx(data["elsewhere"].median_g, abs=0.1)
    assert abs(bare["elsewhere"].median_g) < 0.1
    assert -10.0 <= sim["below_5cm"].median_g <= -6.0


def test_pair_gains_of_the_file_are_what_the_mixed_real_flights_fit(real_data_dir):
    """params/sim.yaml's pair_gains against tools/calibrate_downwash.py --pairs on the shared flights.

    The file keeps 3 decimals: tolerance 0.01. The fit is the independent part of the chain: a
    gain typed in wrong (or a formula that drifts from the one the table was fitted with) fails.
    The data also say the mass ratio does not hold: a Parrot frame pushes a stock drone 1.4x as
    hard (not 67/32 = 2.1x) and is pushed 1.6x as hard by one (not 1x).
    """
    import importlib.util

    from tests.conftest import REPO_ROOT

    spec = importlib.util.spec_from_file_location("calibrate_downwash", REPO_ROOT / "tools" / "calibrate_downwash.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    realistic = load_sim_config().effects.downwash.realistic
    fitted = tool.fit_pair_gains(real_data_dir / "neural-swarm", realistic)
    listed = {(r, s): g for r, s, g in realistic.pair_gains}
    assert set(listed) == {("cf21_stock", "cf21_parrot"), ("cf21_parrot", "cf21_stock")}
    for pair, gain in listed.items():
        assert fitted[pair][0] == pytest.approx(gain, abs=0.01), pair
        assert fitted[pair][1] > 300, pair  # rows in that pair's jet
    # The same-type pair the shape was fitted on comes out at s = 1 within 5 %.
    assert fitted[("cf21_stock", "cf21_stock")][0] == pytest.approx(1.0, abs=0.05)
    assert listed[("cf21_stock", "cf21_parrot")] < 0.8 * 0.067 / 0.032
    assert listed[("cf21_parrot", "cf21_stock")] > 1.3
