"""foxglove/lingp_layout.json: Foxglove's exported-layout form, and every path it reads resolves on our message types.

That every topic it names is in a ``lingp demo`` bag is checked on the demo's own bag
(tests/nodes/test_demo.py, :func:`~tests.foundation.foxglove_layout.assert_layout_fits_bag`).
"""

from __future__ import annotations

from lingp_mpc_ros.interfaces.topics import TYPES, drone_of_topic
from tests.foundation.foxglove_layout import (
    SCRIPT_PREFIX, check_field_path, load_layout, message_paths, panel_ids, scene_topics, scripts, split_path,
)


def _topic_type(topic: str) -> str:
    return TYPES[drone_of_topic(topic)[1]]


def test_layout_has_foxglove_export_form_and_every_panel_is_placed():
    layout = load_layout()
    assert set(layout) == {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"}
    placed = panel_ids(layout["layout"])
    assert sorted(placed) == sorted(layout["configById"]), "a panel is configured but not placed, or placed twice"
    kinds = {panel_id.split("!")[0] for panel_id in placed}
    assert {"Plot", "StateTransitions", "3D"} <= kinds


def test_every_message_path_resolves_on_the_graph_types():
    layout = load_layout()
    outputs = {s.output: s for s in scripts(layout)}
    leaves = {}
    for path in message_paths(layout):
        topic, fields = split_path(path)
        if topic.startswith(SCRIPT_PREFIX):
            # A script's output is the object literal it returns.
            assert topic in outputs, f"{path}: no user script publishes {topic}"
            assert f"{{ {fields.lstrip('.')}:" in outputs[topic].source, f"{path}: the script returns no such field"
            continue
        leaves[path] = check_field_path(_topic_type(topic), fields)
    for path, leaf in leaves.items():
        if ".solver_status" not in path:  # the one text field, on a StateTransitions panel
            assert leaf in ("double", "float", "boolean", "uint8", "uint32"), (path, leaf)
    for script in scripts(layout):
        assert script.output.startswith(SCRIPT_PREFIX) and script.inputs, script
        for topic in script.inputs:
            _topic_type(topic)  # raises for a topic the graph does not publish
    for topic in scene_topics(layout):
        assert _topic_type(topic) == "geometry_msgs/msg/PoseStamped", topic

