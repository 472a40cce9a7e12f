"""``lingp export c``: the LinMPC-LinGP step as C99 for the Crazyflie's STM32F405, and its check.

``--out DIR [--horizon N]`` writes the sources (params/mpc.yaml, params/onchip.yaml);
``--verify DIR [--json]`` builds DIR for the host and the Cortex-M4F, runs the target ELF under
QEMU's STM32F405 board on recorded closed-loop steps and prints the figures (agreement with the
Python controller, instructions per step, RAM, flash).
"""

from __future__ import annotations

import json


def _run(args) -> int:
    from lingp_mpc_ros.control import load_mpc_params
    from lingp_mpc_ros.errors import ParameterError
    from lingp_mpc_ros.onchip.onchip_params import load_onchip_params

    if (args.out is None) == (args.verify is None):
        raise ParameterError("give exactly one of --out DIR (export) and --verify DIR (build and check an export)")
    params, onchip = load_mpc_params(), load_onchip_params()
    if args.out is not None:
        from lingp_mpc_ros.onchip.codegen import export_c

        code = export_c(args.out, params, onchip, args.horizon)
        summary = {"out": str(code.out_dir), "horizon": code.horizon, "max_neighbours": code.max_neighbours,
                   "static_ram_bytes": code.static_ram_bytes}
    else:
        from lingp_mpc_ros.onchip.target import verify

        summary = verify(args.verify, params, onchip, args.recording)
    if args.json:
        print(json.dumps(summary))
    else:
        for key, value in summary.items():
            print(f"  {key:<36} {value}")
    return 0


def register(subparsers) -> None:
    parser = subparsers.add_parser("export", help="export the LinMPC-LinGP step as C (STM32F405) and verify it")
    parser.add_argument("language", choices=("c",), help="target language")
    parser.add_argument("--out", default=None, metavar="DIR", help="write the C sources into DIR (new or empty)")
    parser.add_argument("--horizon", type=int, default=None, help="prediction horizon N (default: params/mpc.yaml)")
    parser.add_argument("--verify", default=None, metavar="DIR",
                        help="build DIR (an export) for host and Cortex-M4F, run it under qemu-system-arm, print figures")
    parser.add_argument("--recording", default=None, metavar="STEPS.npz",
                        help="recorded step inputs for --verify (default: the package's swap recording)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=_run)
