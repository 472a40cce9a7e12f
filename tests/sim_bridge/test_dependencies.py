"""The simulator core never imports the controller side (DESIGN.md: dependency direction).

bridge_node.py, the ROS glue written on top of the core, is not checked here.
"""

from __future__ import annotations

import ast
from pathlib import Path

import sim_bridge

# cbuild: the generic "compile one C file with cc into a hash-keyed cache" helper, which the
# compiled effects kernel (sim_bridge/kernel.py) shares with nothing of the controller side.
ALLOWED = {"lingp_mpc_ros.params", "lingp_mpc_ros.errors", "lingp_mpc_ros.rotation", "lingp_mpc_ros.timing",
           "lingp_mpc_ros.vehicles", "lingp_mpc_ros.cbuild"}


def test_sim_bridge_imports_only_generic_helpers():
    offenders = []
    for path in Path(sim_bridge.__file__).parent.glob("*.py"):
        if path.name == "bridge_node.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                if name.startswith("lingp_mpc_ros") and name not in ALLOWED:
                    offenders.append(f"{path.name}: {name}")
    assert offenders == []
