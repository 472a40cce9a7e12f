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
