"""``lingp gp``: fit, query and plot the GP interaction-force model."""

from __future__ import annotations

import functools
import json


def _fit(args) -> int:
    from lingp_mpc_ros.flightdata import load_flightdata_params
    from lingp_mpc_ros.gp.config import load_gp_config
    from lingp_mpc_ros.gp.training import fit_force_model, samples_from_files, samples_from_flights
    from lingp_mpc_ros.vehicles import load_vehicles

    overrides = {"num_inducing": args.num_inducing} if args.num_inducing else None
    cfg = load_gp_config(args.params, overrides=overrides)
    params, registry = load_flightdata_params(args.params), load_vehicles(args.vehicles)
    samples = (samples_from_files(args.data, params, registry) if args.data
               else samples_from_flights(args.flight, params, registry))
    res = fit_force_model(samples, cfg)
    path = res.swarm.save(args.out)
    print(json.dumps({"out": str(path), "samples": len(samples), "flights": sorted(set(samples.flight)), **res.report()}))
    return 0 if res.success else 1


def _predict(args) -> int:
    import numpy as np

    from lingp_mpc_ros.gp.points import read_points
    from lingp_mpc_ros.gp.swarm_model import SwarmForceModel

    model = SwarmForceModel.load(args.model)

    @functools.cache
    def registry():  # read only when the points name drones
        from lingp_mpc_ros.vehicles import load_vehicles

        return load_vehicles(args.vehicles)

    def type_of(drone_id: str) -> str:
        return registry().type_name_of(drone_id)

    q = read_points(args.points, type_of)
    mu, var = model.predict_rows(q.receiver_type, q.neighbour_type, q.d_m, q.mask)
    print(json.dumps([{"mean_n": float(m), "std_n": float(np.sqrt(v))} for m, v in zip(mu, var)]))
    return 0


def _plot(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from lingp_mpc_ros.flightdata import load_flightdata_params
    from lingp_mpc_ros.gp.swarm_model import SwarmForceModel
    from lingp_mpc_ros.gp.training import component_slots, grid_prediction, samples_from_files

    swarm = SwarmForceModel.load(args.model)
    lateral = np.linspace(-0.2, 0.2, 81)
    vertical = np.linspace(-0.2, 0.7, 91)
    slots = {}
    if args.data:
        slots = component_slots(swarm, samples_from_files(args.data, load_flightdata_params(args.params)))
    keys = swarm.keys
    fig, axes = plt.subplots(1, len(keys), figsize=(5.5 * len(keys), 5), squeeze=False)
    for ax, key in zip(axes[0], keys):
        model = swarm.components[key]
        mu, _ = grid_prediction(model, lateral, vertical)
        mesh = ax.pcolormesh(lateral, vertical, mu / 9.80665e-3, shading="auto", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="predicted f_z [g]")
        d = slots.get(key)
        if d is not None and d.size:
            near = np.abs(d[:, 1]) < 0.05
            ax.scatter(np.hypot(d[near, 0], d[near, 1]) * np.sign(d[near, 0]), d[near, 2], s=2, c="w", alpha=0.3,
                       label="data (|dy| < 5 cm)")
        ax.scatter(model.support_m[:, 0], model.support_m[:, 2], marker="x", c="r", s=12, label="support")
        ax.legend(loc="lower right")
        ax.set_xlabel("horizontal separation d_x [m]")
        ax.set_ylabel("vertical separation d_z [m] (neighbour above > 0)")
        rows, n_slots = swarm.support.get(key, (0, 0))
        ax.set_title(f"{key[1]} on {key[0]} (d_y = 0; {rows} rows, {n_slots} slots)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(json.dumps({"out": args.out, "panels": [list(k) for k in keys]}))
    return 0


def _holdout(args) -> int:
    from lingp_mpc_ros.flightdata import load_flightdata_params
    from lingp_mpc_ros.gp.config import load_gp_config
    from lingp_mpc_ros.gp.holdout import holdout_check
    from lingp_mpc_ros.gp.training import samples_from_flights
    from lingp_mpc_ros.vehicles import load_vehicles

    samples = samples_from_flights(args.flight, load_flightdata_params(args.params), load_vehicles(args.vehicles))
    report = holdout_check(samples, load_gp_config(args.params), args.block_s, args.every, args.train_stride)
    print(json.dumps(report.to_dict()))
    return 0


def register(subparsers) -> None:
    parser = subparsers.add_parser("gp", help="fit, query and plot the GP interaction-force model")
    sub = parser.add_subparsers(dest="gp_command", required=True)
    fit = sub.add_parser("fit", help="fit a force model from flight logs (CSV or MCAP)")
    source = fit.add_mutually_exclusive_group(required=True)
    source.add_argument("--data", nargs="+", metavar="FILE",
                        help="flight logs of one multi-drone flight (for a CSV pair pass both files)")
    source.add_argument("--flight", nargs="+", action="append", metavar="FILE",
                        help="the logs of one flight (CSV: one per drone; an MCAP bag); repeat per flight. "
                             "Times are aligned within a flight only")
    fit.add_argument("--vehicles", default="vehicles.yaml", help="vehicle registry (default params/vehicles.yaml)")
    fit.add_argument("--out", required=True, help="output model .npz")
    fit.add_argument("--params", default="gp.yaml", help="params file (default params/gp.yaml)")
    fit.add_argument("--num-inducing", type=int, default=None, help="override gp.num_inducing")
    fit.set_defaults(func=_fit)
    pred = sub.add_parser("predict", help="print [{mean_n, std_n}] of f_z at points")
    pred.add_argument("model")
    pred.add_argument("--points", required=True,
                      help="CSV: dx,dy,dz in m (p_neighbour - p_self, one neighbour of unspecified type), or "
                           "self,neighbour_1,dx_1,dy_1,dz_1,neighbour_2,... (drone ids; empty = no such neighbour)")
    pred.add_argument("--vehicles", default="vehicles.yaml", help="vehicle registry for drone ids (default params/vehicles.yaml)")
    pred.set_defaults(func=_predict)
    plot = sub.add_parser("plot", help="predicted f_z over horizontal and vertical separation, one panel per type pair")
    plot.add_argument("model")
    plot.add_argument("--out", required=True, help="output image (png)")
    plot.add_argument("--data", nargs="*", default=None, metavar="FILE", help="flight logs to overlay as points")
    plot.add_argument("--params", default="gp.yaml")
    plot.set_defaults(func=_plot)
    hold = sub.add_parser("holdout", help="fit on all but every N-th time block of each flight; binned f_z errors on those")
    hold.add_argument("--flight", nargs="+", action="append", required=True, metavar="FILE",
                      help="the logs of one flight (repeat per flight)")
    hold.add_argument("--block-s", type=float, default=4.0, help="time block length in s (default 4)")
    hold.add_argument("--every", type=int, default=5, help="hold out every N-th block (default 5)")
    hold.add_argument("--train-stride", type=int, default=1, help="keep every N-th training row (default 1: all)")
    hold.add_argument("--params", default="gp.yaml")
    hold.add_argument("--vehicles", default="vehicles.yaml", help="vehicle registry (default params/vehicles.yaml)")
    hold.set_defaults(func=_holdout)

