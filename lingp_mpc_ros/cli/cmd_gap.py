"""``lingp gap``: diagnose the sim-to-real gap of a flight, and benchmark the diagnosis on hidden effects."""

from __future__ import annotations

import json
from pathlib import Path


def _real_tracking(paths, flights, data, sim_config_path, params):
    """Tracking re-run for logs with a reference: the sim flies it, with the effects it is given.

    ``data`` are the diagnosis rows of ``flights`` (their clock starts at the flight's first sample).

    Returns ``(TrackingRerun or None, note)``: the re-run maps fitted effects to the sim-vs-real
    tracking difference RMS (m); ``None`` with a note saying why the re-run is skipped.
    """
    import numpy as np

    from lingp_mpc_ros.gap.reference import reference_from_csv
    from lingp_mpc_ros.gap.simrun import TrackingRerun

    t0 = min(float(f.t_s[0]) for f in flights)
    refs = {}
    for p, f in zip(paths, flights):
        ref = reference_from_csv(p, t0)
        if ref is None:
            return None, f"simulator re-run skipped: {Path(p).name} has no reference (setpoint) columns"
        refs[f.name] = ref
    # The span every drone is airborne, from the diagnosis' own airborne filter: logs may start or
    # end in the air, and a drone may hover the whole time.
    ends = []
    for i, f in enumerate(flights):
        t = data.t_s[data.drone == i]
        if t.size == 0:
            return None, f"simulator re-run skipped: {f.name} has no airborne rows"
        ends.append((float(t[0]), float(t[-1])))
    span = (max(a for a, _ in ends) + params.rerun_margin_s, min(b for _, b in ends) - params.rerun_margin_s)
    if span[1] - span[0] < params.rerun_min_span_s:
        return None, (f"simulator re-run skipped: the drones are airborne together for "
                      f"{max(span[1] - span[0], 0.0) + 2 * params.rerun_margin_s:.1f} s, less than "
                      f"{params.rerun_min_span_s:g} s plus the {params.rerun_margin_s:g} s margins")
    from sim_bridge.config import all_effects_off, load_sim_config

    start = [np.array([np.interp(span[0], f.t_s - t0, f.position_m[:, c]) for c in range(3)]) for f in flights]
    # the nominal simulation has the motor lag the nominal model has (none where the log's thrust already has it)
    drones = {f"cf{i + 1}": {"model": f.vehicle_type or "cf2x", "mass_kg": f.mass_kg,
                             "motor_tau_s": data.nominal_lag_s[i],
                             "start_position_m": [float(c) for c in start[i]]} for i, f in enumerate(flights)}
    rates = {"physics_rate_hz": params.rerun_physics_rate_hz}
    config = load_sim_config(sim_config_path, overrides=all_effects_off({"drones": drones, **rates}))
    tracks = {f.name: (f.t_s - t0, f.position_m) for f in flights}
    return TrackingRerun(config, tracks, refs, span, copy_spacing_m=params.rerun_copy_spacing_m), ""


def _registry_for(path, vehicles):
    """The vehicle registry that types the log at ``path``: ``--vehicle NAME=TYPE`` names its drone.

    NAME is the drone id in the file name (``cf101``) or the file's stem; a log whose source names no
    drone (NanoBench, IMRCLab) then also takes that type instead of the source's default.
    """
    from lingp_mpc_ros.flightdata.importers import drone_id
    from lingp_mpc_ros.vehicles import load_vehicles

    registry = load_vehicles()
    path = Path(path)
    for name in (drone_id(path), path.stem):
        if name in vehicles:
            kind = vehicles[name]
            registry = registry.with_drones({drone_id(path): kind})
            return registry._replace(default_type={source: kind for source in registry.default_type})
    return registry


def _parse_vehicles(items, paths) -> dict:
    from lingp_mpc_ros.errors import DataError
    from lingp_mpc_ros.flightdata.importers import drone_id
    from lingp_mpc_ros.vehicles import load_vehicles

    registry = load_vehicles()
    known = {n for p in paths for n in (drone_id(Path(p)), Path(p).stem)}
    out = {}
    for item in items or []:
        name, sep, kind = item.partition("=")
        if not sep or not name or not kind:
            raise DataError(f"--vehicle {item!r}: expected NAME=TYPE (e.g. cf101=cf21_parrot)")
        registry.vehicle(kind)  # names the types the registry has
        if name not in known:
            raise DataError(f"--vehicle {item!r}: {name!r} names none of the logs (drone ids / file stems: "
                            f"{sorted(known)})")
        out[name] = kind
    return out


def _diagnose(args) -> int:
    from lingp_mpc_ros.flightdata import load_flight, load_flightdata_params
    from lingp_mpc_ros.gap.config import load_gap_params
    from lingp_mpc_ros.gap.crossflight import carry_over
    from lingp_mpc_ros.gap.dataset import build_gap_data
    from lingp_mpc_ros.gap.diagnose import diagnose
    from lingp_mpc_ros.gap.report import write_report

    params = load_gap_params(args.params)
    fd_params = load_flightdata_params()
    vehicles = _parse_vehicles(args.vehicle, list(args.real) + list(args.eval or []))
    load = lambda p: load_flight(p, fd_params, _registry_for(p, vehicles))  # noqa: E731
    flights = [f for p in args.real for f in load(p)]
    data = build_gap_data(flights, params, fd_params)  # shared by the re-run's span, the diagnosis and the report
    tracking, notes = None, []
    if not params.sim_rerun or args.no_sim_rerun:
        notes.append("simulator re-run off (--no-sim-rerun or sim_rerun: false)")
    elif len(flights) != len(args.real):
        notes.append("simulator re-run skipped: it needs one CSV log (with its reference) per drone")
    else:
        tracking, note = _real_tracking(args.real, flights, data, args.sim_config, params)
        notes += [note] if note else []
    diag = diagnose(flights, params, fd_params=fd_params, tracking=tracking and tracking.fly, notes=notes, data=data)
    cross = None
    if args.eval:
        other = build_gap_data([f for p in args.eval for f in load(p)], params, fd_params)
        cross = {"fit_on": [str(p) for p in args.real], "eval_on": [str(p) for p in args.eval],
                 **carry_over(diag.fitted, data, other, params)}
    write_report(diag, data, args.out, cross, plots=not args.no_plots)
    print(json.dumps({"out": str(args.out), "verdict": diag.verdict, "top_effect": diag.top_effect,
                      "unexplained_fraction": round(diag.unexplained_fraction, 3)}))
    return 0


def _benchmark(args) -> int:
    from lingp_mpc_ros.gap.benchmark import run_benchmark
    from lingp_mpc_ros.gap.config import load_gap_params
    from lingp_mpc_ros.gap.crossflight import cross_flight_validation
    from lingp_mpc_ros.gap.report import write_json
    from lingp_mpc_ros.sweep import sweep_options

    params = load_gap_params(args.params)
    out = Path(args.out)
    summary = run_benchmark(args.cases, args.seed, args.duration, params, args.swap_cases, args.hover_cases,
                            out, sweep_options(args))
    if args.real_dir and Path(args.real_dir).is_dir():
        summary["cross_flight_real"] = cross_flight_validation(Path(args.real_dir), params)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "benchmark.json", summary)
    lines = ["# Gap-diagnosis benchmark", "", f"{args.cases} cases + {args.swap_cases} swap + {args.hover_cases} hover, "
             f"seed {args.seed}, {args.duration:g} s flights.", "",
             "| kind | n | correct | accuracy |", "|---|---|---|---|"]
    lines += [f"| {k} | {v['n']} | {v['correct']} | {v['accuracy']:.0%} |" for k, v in summary["by_kind"].items()]
    lines += ["", f"False alarms on no-effect cases: {summary['false_alarms']} of {summary['no_effect_cases']}.",
              f"Median residual-RMS shrinkage (effect cases): {summary['median_residual_shrinkage']:.1%}.", "",
              "Confusion (hidden -> reported top effect):", ""]
    lines += [f"- {h}: {v}" for h, v in summary["confusion"].items()]
    if "cross_flight_real" in summary:
        lines += ["", "Cross-flight validation on real data:", ""]
        lines += [f"- {c['fit_on']} -> {c['eval_on']}: {c['before_g']:.2f} g -> {c['after_g']:.2f} g "
                  f"({', '.join(c['effects'])})" for c in summary["cross_flight_real"]]
    (out / "benchmark.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(json.dumps({"out": str(out), "by_kind": summary["by_kind"], "false_alarms": summary["false_alarms"]}))
    return 0


def register(subparsers) -> None:
    from lingp_mpc_ros.sweep import add_sweep_options

    parser = subparsers.add_parser("gap", help="sim-to-real gap: where, which effect, how far it shrinks")
    sub = parser.add_subparsers(dest="gap_command", required=True)
    diag = sub.add_parser("diagnose", help="diagnose one flight (all its drones' logs)")
    diag.add_argument("--real", nargs="+", required=True, metavar="FILE",
                      help="logs of one flight: real CSVs (one per drone) or MCAP logs of this package")
    diag.add_argument("--sim-config", default="sim.yaml", help="simulator params for the re-run (default params/sim.yaml)")
    diag.add_argument("--out", required=True, help="output directory (report.md, report.json, plots)")
    diag.add_argument("--params", default="gap.yaml", help="diagnosis params (default params/gap.yaml)")
    diag.add_argument("--eval", nargs="*", default=None, metavar="FILE", help="another flight for cross-flight validation")
    diag.add_argument("--vehicle", action="append", metavar="NAME=TYPE",
                      help="vehicle type (params/vehicles.yaml) of the log whose drone id or file stem is NAME; "
                           "repeat per log (default: the registry's type of the id in the file name)")
    diag.add_argument("--no-sim-rerun", action="store_true", help="skip the simulator tracking re-run")
    diag.add_argument("--no-plots", action="store_true")
    diag.set_defaults(func=_diagnose)
    bench = sub.add_parser("benchmark", help="hidden-effect simulator flights: identification, false alarms, shrinkage")
    bench.add_argument("--cases", type=int, default=40)
    bench.add_argument("--swap-cases", type=int, default=10,
                       help="extra swap cases (motor lag + downwash; downwash must come first by consequence)")
    bench.add_argument("--hover-cases", type=int, default=2, help="extra cases in which both drones only hover")
    bench.add_argument("--seed", type=int, default=0)
    bench.add_argument("--duration", type=float, default=40.0, help="flight length in s")
    bench.add_argument("--out", required=True)
    bench.add_argument("--params", default="gap.yaml")
    bench.add_argument("--real-dir", default=str(Path(__file__).resolve().parents[3] / "shared" / "data" / "real"),
                       help="real logs for the cross-flight validation (skipped if absent)")
    add_sweep_options(bench)
    bench.set_defaults(func=_benchmark)
