"""What foxglove/lingp_layout.json reads: its panels' topics and message paths, its user scripts' inputs and outputs."""

from __future__ import annotations

import dataclasses
import importlib
import json
import re
from pathlib import Path

LAYOUT = Path(__file__).resolve().parents[2] / "foxglove" / "lingp_layout.json"
#: Foxglove's namespace of user-script outputs (they are computed when the layout is opened, never in a bag).
SCRIPT_PREFIX = "/studio_script/"

_SEGMENT = re.compile(r"\.([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")
_ARRAY = re.compile(r"^(.*)\[(\d+)\]$")


@dataclasses.dataclass(frozen=True)
class Script:
    inputs: tuple[str, ...]
    output: str
    source: str


def load_layout() -> dict:
    return json.loads(LAYOUT.read_text())


def panel_ids(tree) -> list[str]:
    """The panel ids of a mosaic layout tree (a panel id, or a split with ``first`` and ``second``)."""
    if isinstance(tree, str):
        return [tree]
    return panel_ids(tree["first"]) + panel_ids(tree["second"])


def message_paths(layout: dict) -> list[str]:
    """Every message path (``/topic.field[i]...``) of the Plot and StateTransitions panels."""
    return [p["value"] for panel_id, cfg in layout["configById"].items()
            if panel_id.split("!")[0] in ("Plot", "StateTransitions") for p in cfg["paths"]]


def split_path(path: str) -> tuple[str, str]:
    """``/cf1/pose.pose.position.z`` -> (``/cf1/pose``, ``.pose.position.z``)."""
    match = re.match(r"^(/[A-Za-z0-9_/]+?)(?=[.\[]|$)", path)
    assert match, f"message path {path!r} does not start with a topic"
    return match.group(1), path[match.end():]


def scene_topics(layout: dict) -> list[str]:
    """The topics the 3D panels show."""
    return [t for panel_id, cfg in layout["configById"].items() if panel_id.startswith("3D!") for t in cfg["topics"]]


def scripts(layout: dict) -> list[Script]:
    """The user scripts, their ``inputs`` and ``output`` read from their TypeScript source."""
    found = []
    for node in layout["userNodes"].values():
        source = node["sourceCode"]
        inputs = re.search(r"export const inputs = \[([^\]]*)\]", source)
        output = re.search(r'export const output = "([^"]+)"', source)
        assert inputs and output, f"user script {node['name']}: no inputs/output declaration"
        found.append(Script(tuple(re.findall(r'"([^"]+)"', inputs.group(1))), output.group(1), source))
    return found


def _message_class(type_name: str):
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def check_field_path(type_name: str, fields: str) -> str:
    """Walk ``.a.b[i]`` down the message type ``pkg/msg/Name``; returns the leaf's type, or raises AssertionError."""
    current = type_name
    for name, index in _SEGMENT.findall(fields):
        if name:
            known = _message_class(current).get_fields_and_field_types()
            assert name in known, f"{type_name}{fields}: {current} has no field {name!r} (has {sorted(known)})"
            current = known[name]
        else:
            if current.startswith("sequence<"):
                current = current[len("sequence<"):-1]
            else:
                array = _ARRAY.match(current)
                assert array and int(index) < int(array.group(2)), f"{type_name}{fields}: [{index}] on {current}"
                current = array.group(1)
        if "/" in current and not current.startswith("sequence<") and not _ARRAY.match(current):
            package, name_ = current.split("/")
            current = f"{package}/msg/{name_}"
    assert "/" not in current, f"{type_name}{fields}: ends on the message {current}, not a value"
    return current


def assert_layout_fits_bag(channel_types: dict[str, str]) -> None:
    """Every topic the layout reads is a channel of the bag (topic -> ``pkg/msg/Name``), and its paths resolve there."""
    layout = load_layout()
    wanted = [split_path(p) for p in message_paths(layout) if not p.startswith(SCRIPT_PREFIX)]
    wanted += [(t, "") for s in scripts(layout) for t in s.inputs] + [(t, "") for t in scene_topics(layout)]
    missing = sorted({t for t, _ in wanted if t not in channel_types})
    assert not missing, f"topics of foxglove/lingp_layout.json not in the bag: {missing} (bag has {sorted(channel_types)})"
    for topic, fields in wanted:
        if fields:
            check_field_path(channel_types[topic], fields)
