"""``node_container``: several nodes of the lockstep in one process, spun by one executor.

ROS 2 composition for this package: the nodes are the same classes the single-node
executables run, each with its own name, namespace and parameters, talking over the same
topics; only the process is shared. On a 2-core machine every process the lockstep wakes
costs CPU for each wake-up (context switches, cold caches, the DDS hand-over between
processes). The lockstep is a chain (bridge -> linearizer -> controllers -> bridge) that
cannot run in parallel anyway: in one process its messages are handed over inside the
process, and the other core is left to the recorder, the estimator and the mission
(params/layout.yaml; bench/bench_graph.py measures both layouts).

Usage: node kinds separated by ``::``, each followed by its own ``--ros-args``::

    node_container mpc_controller --ros-args -r __ns:=/cf1 -p drone:=cf1 \\
        :: linearizer --ros-args --params-file params/nodes.yaml

Nodes with background settings (recorder, estimator, mission) keep their own processes.
"""

from __future__ import annotations

import importlib
import sys
from typing import Callable, Sequence

from rclpy.node import Node

from lingp_mpc_ros.errors import LingpError
from lingp_mpc_ros.nodes.common import run_nodes

#: Node kinds a container can host: kind -> "module:class" (the class takes ``cli_args``).
NODE_KINDS = {
    "sim_bridge": "sim_bridge.bridge_node:SimBridge",
    "linearizer": "lingp_mpc_ros.nodes.linearizer:LinearizerNode",
    "mpc_controller": "lingp_mpc_ros.nodes.mpc_controller:MpcControllerNode",
}
SEPARATOR = "::"


def parse_node_specs(argv: Sequence[str]) -> list[tuple[str, list[str]]]:
    """``[kind, args..., '::', kind, args...]`` -> [(kind, args)]; unknown or missing kinds are named."""
    specs: list[tuple[str, list[str]]] = []
    group: list[str] = []
    for token in [*argv, SEPARATOR]:
        if token != SEPARATOR:
            group.append(token)
            continue
        if not group:
            raise LingpError(f"node_container: empty node entry in {list(argv)}; expected "
                             f"'KIND [--ros-args ...] {SEPARATOR} KIND ...' with KIND one of {sorted(NODE_KINDS)}")
        kind, args = group[0], group[1:]
        if kind not in NODE_KINDS:
            raise LingpError(f"node_container: node kind {kind!r}: expected one of {sorted(NODE_KINDS)}")
        specs.append((kind, args))
        group = []
    return specs


def node_factory(kind: str, cli_args: list[str]) -> Callable[[], Node]:
    module, cls = NODE_KINDS[kind].split(":")
    node_class = getattr(importlib.import_module(module), cls)
    return lambda: node_class(cli_args=cli_args)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        specs = parse_node_specs(argv)
    except LingpError as exc:
        print(exc, file=sys.stderr)
        return 2
    # Each node's --ros-args are its own (cli_args); the process has no global ROS arguments.
    return run_nodes([node_factory(kind, args) for kind, args in specs], args=[sys.argv[0]])


if __name__ == "__main__":
    raise SystemExit(main())
