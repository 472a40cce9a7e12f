"""List parameters of params/*.yaml that no code reads, and names set in more than one file.

A parameter counts as read when the package's code (lingp_mpc_ros/, sim_bridge/) accesses an
attribute of that name or uses the name as a string constant (a ROS parameter name, a
``getattr`` in a loop), outside the ``__post_init__``/``validate`` methods that only check it.
Keyword arguments (``GPConfig(restarts=0)``) build, they do not read. It is a search by name:
a name built at run time (``f"{dataset}_thrust_poly_g"``) shows up as unread, and a name read
somewhere for another thing hides a dead one, so read each line it prints before acting on it.

The second list, the same dotted name set in several files (``backend`` in fly.yaml and
mpc.yaml), is for the question "which one takes effect?"; the same name may well mean
different things in different files (``seed``).

Run: ``.venv/bin/python tools/dead_params.py`` (exit code 1 when a parameter is unread).
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
CODE_DIRS = ("lingp_mpc_ros", "sim_bridge")
CHECK_ONLY = {"__post_init__", "validate"}


def yaml_leaves() -> dict[str, set[str]]:
    """Dotted parameter name -> the 'file:section' entries that set it."""
    leaves: dict[str, set[str]] = defaultdict(set)

    def walk(prefix: str, value) -> None:
        if isinstance(value, dict):
            for key, sub in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), sub)
        else:
            leaves[prefix].add(where)

    for path in sorted((ROOT / "params").glob("*.yaml")):
        for section, block in (yaml.safe_load(path.read_text()) or {}).items():
            if isinstance(block, dict) and "ros__parameters" in block:
                where = f"{path.name}:{section}"
                walk("", block["ros__parameters"] or {})
    return leaves


class _Reads(ast.NodeVisitor):
    def __init__(self) -> None:
        self.names: set[str] = set()
        self._checking = 0

    def visit_FunctionDef(self, node: ast.FunctionDef) -> None:
        checking = node.name in CHECK_ONLY
        self._checking += checking
        self.generic_visit(node)
        self._checking -= checking

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_Attribute(self, node: ast.Attribute) -> None:
        if not self._checking:
            self.names.add(node.attr)
        self.generic_visit(node)

    def visit_Constant(self, node: ast.Constant) -> None:
        if not self._checking and isinstance(node.value, str):
            self.names.add(node.value)

    def visit_JoinedStr(self, node: ast.JoinedStr) -> None:
        # f-string text is a message, not a name; only what is formatted into it is code.
        for value in node.values:
            if isinstance(value, ast.FormattedValue):
                self.visit(value)


def read_names() -> set[str]:
    reads = _Reads()
    for folder in CODE_DIRS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            reads.visit(ast.parse(path.read_text(), str(path)))
    return reads.names


def main() -> int:
    leaves = yaml_leaves()
    used = read_names()
    unread = {name: where for name, where in leaves.items() if name.rsplit(".", 1)[-1] not in used}
    print("parameters no code reads:")
    for name in sorted(unread):
        print(f"  {name}: {', '.join(sorted(unread[name]))}")
    print("the same name set in more than one file:")
    for name, where in sorted(leaves.items()):
        if len({w.split(":", 1)[0] for w in where}) > 1:
            print(f"  {name}: {', '.join(sorted(where))}")
    return 1 if unread else 0


if __name__ == "__main__":
    sys.exit(main())
