"""The ``lingp`` command line: one entry point, one module per subcommand.

Every module ``lingp_mpc_ros/cli/cmd_<name>.py`` defines ``register(subparsers)``,
which adds its parser and sets ``func`` (a callable taking the parsed arguments and
returning an exit code). Modules keep heavy imports inside their functions so that
``lingp --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from typing import Sequence

from lingp_mpc_ros.errors import LingpError


def localhost_only_dds() -> None:
    """Keep DDS discovery on this host unless the user chose otherwise explicitly; and one BLAS
    thread (the Makefile says why), for this process if numpy is not loaded yet and for the
    node processes it starts."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lingp", description="LinGP-MPC swarm experiments, bags and tools.")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("cmd_"):
            importlib.import_module(f"{__name__}.{info.name}").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``lingp``; errors raised on purpose become one line on stderr and exit code 2."""
    localhost_only_dds()
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except LingpError as exc:
        print(f"lingp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lingp {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
