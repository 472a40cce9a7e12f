"""``lingp table``: the paper's Table I measured in our simulator, or a swarm table.

Writes ``table1.md``, ``table1.json``, ``tracking.png`` and ``bo_curve.png`` into ``--out``, and
every cell's artefacts and result under ``--out/cells/`` (a re-run reuses finished cells;
``--workers N`` / ``--scheduler ADDRESS`` run the cells on Dask: :mod:`lingp_mpc_ros.sweep`).
The tracking metric is the RMS of the LOWER drone's z error over the swap (start of the
exchange to the end of the final hold), mean +- std over seeds; see docs/TABLE1.md.

``--scenario swap_sss|swap_sls``: the swarm table instead (nominal LinMPC, LinMPC-LinGP and
MPC-FullGP, every drone's RMS z error and the worst drone's), ``table_<scenario>.md`` /
``.json`` / ``.png`` and the cells' artefacts under ``--out/cells/``
(:mod:`lingp_mpc_ros.experiments.swarm_table`).
"""

from __future__ import annotations


def _run(args) -> int:
    import dataclasses
    from pathlib import Path

    from lingp_mpc_ros.experiments.table import run_table, write_table
    from lingp_mpc_ros.experiments.table_params import load_table_params
    from lingp_mpc_ros.sweep import sweep_options

    params = load_table_params(args.params) if args.params else load_table_params()
    if args.quick:
        params = params.for_quick()
    preset = args.preset or params.preset
    options = sweep_options(args)
    if args.scenario is not None:
        return _run_swarm(args, params.swarm, preset, options)
    if args.seeds is not None:
        params = dataclasses.replace(params, n_seeds=args.seeds)
    result = run_table(params, preset, Path(args.out), options)
    paths = write_table(result, Path(args.out))
    print(paths["md"].read_text(encoding="utf-8"))
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def _run_swarm(args, swarm, preset: str, options) -> int:
    from pathlib import Path

    from lingp_mpc_ros.errors import ParameterError
    from lingp_mpc_ros.experiments.swarm_table import run_swarm_table, write_swarm_table

    if args.scenario not in swarm.scenarios:
        raise ParameterError(f"--scenario {args.scenario!r}: expected one of {list(swarm.scenarios)} "
                             "(table.yaml swarm.scenarios)")
    seeds = swarm.n_seeds if args.seeds is None else args.seeds
    table = run_swarm_table(args.scenario, seeds, swarm.dz_m, preset, Path(args.out), options)
    paths = write_swarm_table(table, Path(args.out))
    print(paths["md"].read_text(encoding="utf-8"))
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def _positive_int(text: str) -> int:
    import argparse

    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"--seeds {text}: expected an integer >= 1")
    return value


def register(subparsers) -> None:
    from lingp_mpc_ros.sweep import add_sweep_options

    parser = subparsers.add_parser("table", help="measure the paper's Table I (all controllers, dz columns, BO vs random)")
    parser.add_argument("--scenario", default=None, metavar="NAME",
                        help="a swarm table of this scenario (table.yaml swarm.scenarios: swap_sss, swap_sls) "
                             "instead of Table I")
    parser.add_argument("--quick", action="store_true", help="the small budget of params/table.yaml quick (CI smoke run)")
    parser.add_argument("--seeds", type=_positive_int, default=None, metavar="K", help="number of seeds (0..K-1)")
    parser.add_argument("--preset", choices=("paper", "realistic"), default=None, help="simulator downwash preset")
    parser.add_argument("--out", default="results", metavar="DIR", help="output directory (default results/)")
    parser.add_argument("--params", default=None, metavar="TABLE.yaml", help="another table parameter file")
    add_sweep_options(parser)
    parser.set_defaults(func=_run)
