"""Real three-drone and mixed flights: the swarm model on held-out time blocks (issue 13's bound)."""

from __future__ import annotations

import dataclasses

from lingp_mpc_ros.gp import load_gp_config
from lingp_mpc_ros.gp.holdout import holdout_check
from lingp_mpc_ros.gp.training import samples_from_flights

FLIGHTS = (("dc20_random_walk_sss_00", ("cf50", "cf51", "cf52")), ("dc20_random_walk_ssl_04", ("cf50", "cf52", "cf101")),
           ("dc19_random_walk_large_small_02", ("cf102", "cf50")))


def test_held_out_blocks_binned_median_error_within_2_g(real_data_dir):
    ns = real_data_dir / "neural-swarm"
    flights = [[str(ns / f"{name}_{d}.csv") for d in drones] for name, drones in FLIGHTS]
    flights.append([str(ns / f"dc19_random_walk_small_small_{d}_04.csv") for d in ("cf50", "cf51")])
    samples = samples_from_flights(flights)
    # Every 5th 4-s block of each flight held out; every 4th remaining row trains (the sparse fit
    # then takes seconds; on all rows the errors move by < 0.6 g, see lingp gp holdout).
    report = holdout_check(samples, dataclasses.replace(load_gp_config(), restarts=0), train_stride=4)
    comps = {(c["receiver_type"], c["source_type"]): c for c in report.fit["components"]}
    assert set(comps) == {("cf21_stock", "cf21_stock"), ("cf21_stock", "cf21_parrot"), ("cf21_parrot", "cf21_stock")}
    assert all(c["neighbour_slots"] > 1000 for c in comps.values()), comps
    # The bins (nearest neighbour above within 5 cm / 5-10 cm / elsewhere; one vs two above):
    # the held-out median of the prediction within 2 g of the data's (measured at most 1.4 g, below 5 cm).
    for name in ("below_5cm", "lateral_5_10cm", "elsewhere", "one_above", "two_above"):
        b = report.bins[name]
        assert b.count >= 50 and abs(b.median_error_g) <= 2.0, (name, b)
    # The data's own effect is there to be learned: the below-5 cm median is a clear downwash.
    assert report.bins["below_5cm"].median_data_g < -5.0
