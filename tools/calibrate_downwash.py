#!/usr/bin/env python3
"""Fit the ``realistic`` downwash preset of params/sim.yaml to the real neural-swarm two-drone flight.

Data: ``../shared/data/real/neural-swarm/dc19_random_walk_small_small_cf5{0,1}_04.csv`` (two
stock Crazyflie 2.1, type ``cf21_stock`` of params/vehicles.yaml, random-walking around each other). The force residual
f_a = m dv/dt - m g - R f_u (authors' PWM + battery thrust model) and the pairing of the
two drones come from :mod:`lingp_mpc_ros.flightdata`; every drone is "self" in turn.

Model (see :mod:`sim_bridge.downwash`)::

    f_z = -A (1 - exp(-dz / rise)) exp(-dz / decay) exp(-0.5 (dxy / (w0 + w1 dz))^2) + b

The offset b absorbs the thrust model's bias (the README's -0.5 g noise floor); it is
fitted but not written to params, since it is not an interaction. The fit minimizes the
count-weighted squared error between the model and the median residual in bins of
(dz, dxy), which is robust to the heavy-tailed residual noise.

Usage::

    .venv/bin/python tools/calibrate_downwash.py [--data-dir ../shared/data/real/neural-swarm] [--pairs]

Prints the fitted parameters as a YAML block for ``effects.downwash.realistic`` and the
region medians (data vs fitted model).

``--pairs``: with the jet's shape as params/sim.yaml has it, fit one gain s per ordered
vehicle-type pair (receiver, source) on the two-, three-drone and mixed flights (PAIR_FLIGHTS):
f_z of drone i = sum over neighbours j of s_(type i, type j) * jet(d_ij) + b_(flight, i), a
robust (soft-L1, 2 g) least-squares fit on every row (the offsets b absorb each drone's
thrust-model bias). Prints the ``pair_gains`` block and each pair's support (rows where that
pair's jet is above 0.5 g).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from lingp_mpc_ros.flightdata import binned_residual_medians, interaction_samples, load_flight
from lingp_mpc_ros.vehicles import load_vehicles
from sim_bridge.config import RealisticDownwashParams
from sim_bridge.downwash import realistic_force_z_n

GRAM_N = 9.80665e-3
REPO = Path(__file__).resolve().parents[1]
DEFAULT_DATA = REPO.parent / "shared" / "data" / "real" / "neural-swarm"
FLIGHT = "dc19_random_walk_small_small_{}_04.csv"
DRONES = ("cf50", "cf51")
DZ_EDGES_M = np.array([0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8])
DXY_EDGES_M = np.array([0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15, 0.2, 0.3])
MIN_COUNT = 20
#: --pairs: every shared Neural-Swarm flight with drones in each other's jet (file stem, drones).
PAIR_FLIGHTS = (("dc19_random_walk_small_small_{}_04", ("cf50", "cf51")),
                ("dc20_random_walk_sss_00_{}", ("cf50", "cf51", "cf52")),
                ("dc19_random_walk_large_small_02_{}", ("cf102", "cf50")),
                ("dc20_random_walk_ssl_04_{}", ("cf50", "cf52", "cf101")))
SUPPORT_N = 0.5 * 9.80665e-3


def load_pair_samples(data_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """Relative positions d (N, 3) (m) and z residual forces (N,) (N) of the real flight."""
    flights = [load_flight(data_dir / FLIGHT.format(name))[0] for name in DRONES]
    samples = interaction_samples(flights)
    return samples.pair_d_m, samples.f_a_n[:, 2]


def binned_medians(d_m: np.ndarray, f_z_n: np.ndarray):
    """Median f_z (N) in (dz, dxy) bins with at least MIN_COUNT rows: centres, medians, counts."""
    dz = d_m[:, 2]
    dxy = np.hypot(d_m[:, 0], d_m[:, 1])
    iz = np.digitize(dz, DZ_EDGES_M) - 1
    ixy = np.digitize(dxy, DXY_EDGES_M) - 1
    rows = []
    for a in range(len(DZ_EDGES_M) - 1):
        for b in range(len(DXY_EDGES_M) - 1):
            m = (iz == a) & (ixy == b)
            if m.sum() >= MIN_COUNT:
                rows.append((np.median(dz[m]), np.median(dxy[m]), np.median(f_z_n[m]), m.sum()))
    rows = np.array(rows)
    return rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]


def reference_vehicle() -> str:
    """The vehicle type of the flight's drones (params/vehicles.yaml): both are of one type."""
    registry = load_vehicles()
    kinds = {registry.type_name_of(name) for name in DRONES}
    if len(kinds) != 1:
        raise SystemExit(f"calibrate_downwash: the drones {DRONES} are of several types {sorted(kinds)}")
    return kinds.pop()


def fit(d_m: np.ndarray, f_z_n: np.ndarray, reference_mass_kg: float) -> tuple[RealisticDownwashParams, float]:
    """Least-squares fit of the realistic preset to the binned medians; returns (params, offset_n).

    ``reference_mass_kg``: the mass of the upper drone of the flight (kg).
    """
    dz, dxy, med, count = binned_medians(d_m, f_z_n)
    # Offset b: median residual far from any interaction (neighbour not above, or far laterally).
    far = (d_m[:, 2] <= 0) | (np.hypot(d_m[:, 0], d_m[:, 1]) > 0.3)
    offset = float(np.median(f_z_n[far]))
    weight = np.sqrt(count)

    def model(theta):
        amp, rise, decay, w0, w1 = theta
        p = RealisticDownwashParams(amplitude_n=amp, rise_m=rise, decay_m=decay, width_0_m=w0, width_slope=w1,
                                    reference_mass_kg=reference_mass_kg)
        return realistic_force_z_n(dz, dxy, 1.0, p) + offset

    theta0 = np.array([0.1, 0.05, 2.0, 0.05, 0.05])
    lower = [0.0, 0.005, 0.2, 0.01, 0.0]
    upper = [1.0, 0.5, 50.0, 0.2, 0.5]
    sol = least_squares(lambda th: weight * (model(th) - med) / GRAM_N, theta0, bounds=(lower, upper))
    amp, rise, decay, w0, w1 = sol.x
    params = RealisticDownwashParams(amplitude_n=float(amp), rise_m=float(rise), decay_m=float(decay),
                                     width_0_m=float(w0), width_slope=float(w1), reference_mass_kg=reference_mass_kg)
    return params, offset


def fit_pair_gains(data_dir: Path, params: RealisticDownwashParams) -> dict[tuple[str, str], tuple[float, int]]:
    """(receiver type, source type) -> (gain s, support rows) on PAIR_FLIGHTS (see the module docstring)."""
    blocks = []  # per flight: (self types, neighbour types, jet per slot (N), f_z (N), self names)
    for stem, drones in PAIR_FLIGHTS:
        samples = interaction_samples([load_flight(data_dir / f"{stem.format(d)}.csv")[0] for d in drones])
        d = np.nan_to_num(samples.d_m)
        jet = np.where(samples.mask, realistic_force_z_n(d[..., 2], np.hypot(d[..., 0], d[..., 1]), 1.0, params), 0.0)
        blocks.append((samples.self_type, samples.neighbour_type, jet, samples.f_a_n[:, 2], samples.self_name))
    pairs = sorted({(r, s) for selves, nbs, jet, _, _ in blocks for r, row_nb, row_jet in zip(selves, nbs, jet)
                    for s, j in zip(row_nb, row_jet) if s and abs(j) > SUPPORT_N})
    offsets = [(k, name) for k, (_, _, _, _, names) in enumerate(blocks) for name in sorted(set(names))]
    design, target = [], []
    for k, (selves, nbs, jet, f_z, names) in enumerate(blocks):
        per_pair = [np.sum(np.where((selves[:, None] == r) & (nbs == s), jet, 0.0), axis=1) for r, s in pairs]
        per_offset = [((names == name) & (kk == k)).astype(float) for kk, name in offsets]
        design.append(np.column_stack(per_pair + per_offset))
        target.append(f_z)
    a, y = np.vstack(design), np.concatenate(target)
    theta0 = np.r_[np.ones(len(pairs)), np.zeros(len(offsets))]
    sol = least_squares(lambda th: (a @ th - y) / GRAM_N, theta0, loss="soft_l1", f_scale=2.0)
    return {pair: (float(sol.x[i]), int(np.sum(np.abs(a[:, i]) > SUPPORT_N))) for i, pair in enumerate(pairs)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-dir", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--pairs", action="store_true", help="fit the per-vehicle-type-pair gains (pair_gains)")
    args = parser.parse_args(argv)
    if not args.data_dir.is_dir():
        print(f"calibrate_downwash: data directory {args.data_dir} does not exist", file=sys.stderr)
        return 2
    if args.pairs:
        from sim_bridge.config import load_sim_config

        gains = fit_pair_gains(args.data_dir, load_sim_config().effects.downwash.realistic)
        print("# support: rows where the pair's jet is above 0.5 g")
        for (receiver, source), (gain, support) in gains.items():
            print(f"#   {receiver} under {source}: s = {gain:.3f} ({support} rows)")
        print("pair_gains:")
        for key, index in (("receivers", 0), ("sources", 1)):
            print(f"  {key}: [{', '.join(pair[index] for pair in gains)}]")
        print(f"  gains: [{', '.join(f'{g:.3f}' for g, _ in gains.values())}]")
        return 0
    d, fz = load_pair_samples(args.data_dir)
    vehicle = reference_vehicle()
    params, offset = fit(d, fz, load_vehicles().vehicle(vehicle).mass_kg)
    print(f"# fitted on {len(fz)} rows of {', '.join(DRONES)}; thrust-model offset {offset / GRAM_N:+.2f} g "
          "(not an interaction, not written)")
    print("realistic:")
    for name in ("amplitude_n", "rise_m", "decay_m", "width_0_m", "width_slope"):
        print(f"  {name}: {getattr(params, name):.4g}")
    print(f"  reference_vehicle: {vehicle}")
    data = binned_residual_medians(d[:, None, :], fz)
    model = binned_residual_medians(d[:, None, :], realistic_force_z_n(d[:, 2], np.hypot(d[:, 0], d[:, 1]), 1.0,
                                                                        params))
    print("# region medians (g): data | model (interaction only)")
    for region in data:
        print(f"#   {region:16s} n={data[region].count:6d}  {data[region].median_g:+6.2f} | {model[region].median_g:+6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
