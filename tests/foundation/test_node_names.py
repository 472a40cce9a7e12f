"""Every node of the graph has a name of its own, helper nodes included (issue 19).

Two nodes of one fully-qualified name make rosout warn "Publisher already registered for node
name" and share one rosout publisher, and ``ros2 node`` cannot tell them apart: under
``ros2 launch`` with ``Node(name=...)`` (a global ``-r __node:=<name>``) the estimator's /gp/refit
helper node took the estimator's own name. Each node of :func:`~lingp_mpc_ros.graph.swarm_graph`
is created here as its executable creates it, in a context of its own with the node's
arguments as the process's arguments (one process per node, as ``ros2 launch`` runs them), and
every node created meanwhile is recorded, the ones created inside a node too.
"""

from __future__ import annotations

import importlib

import pytest
import rclpy
from rclpy.node import Node

from lingp_mpc_ros.graph import swarm_graph
from lingp_mpc_ros.nodes.common import close_nodes
from lingp_mpc_ros.params import params_dir
from lingp_mpc_ros.planning.scenarios import SCENARIOS
from tests.harness import next_domain_id, release_domain_id

pytestmark = pytest.mark.node  # creates DDS participants

#: Executable -> the node class its main() runs (setup.py EXECUTABLES).
NODE_CLASSES = {
    "recorder": "lingp_mpc_ros.nodes.recorder:Recorder",
    "sim_bridge": "sim_bridge.bridge_node:SimBridge",
    "gp_force_estimator": "lingp_mpc_ros.nodes.gp_force_estimator:GpForceEstimatorNode",
    "linearizer": "lingp_mpc_ros.nodes.linearizer:LinearizerNode",
    "mpc_controller": "lingp_mpc_ros.nodes.mpc_controller:MpcControllerNode",
    "mission": "lingp_mpc_ros.nodes.mission:MissionNode",
}


@pytest.fixture()
def created_nodes(monkeypatch):
    """The fully-qualified name of every rclpy node created while the test runs, in order."""
    names: list[str] = []
    init = Node.__init__

    def recording_init(self, *args, **kwargs):
        init(self, *args, **kwargs)
        names.append(self.get_fully_qualified_name())

    monkeypatch.setattr(Node, "__init__", recording_init)
    return names


def create_as_launched(executable: str, args: list[str], domain_id: int) -> None:
    """Create (then close) ``executable``'s node with ``args`` as its process's ROS arguments."""
    module, cls = NODE_CLASSES[executable].split(":")
    node_class = getattr(importlib.import_module(module), cls)
    rclpy.init(args=[executable, *args], domain_id=domain_id)
    try:
        node = node_class()
        close_nodes([node])
    finally:
        rclpy.try_shutdown()


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("renamed", [False, True], ids=["as-graph.launch.py", "with-Node-name"])
def test_every_node_of_the_graph_has_a_name_of_its_own(tmp_path, created_nodes, scenario, renamed):
    graph = swarm_graph(str(tmp_path / "run.mcap"), scenario)
    domain_id = next_domain_id()
    try:
        for spec in graph.values():
            # renamed: a launch file that names each node after its executable (launch_ros Node(name=...)).
            rename = ["-r", f"__node:={spec.executable}"] if renamed else []
            create_as_launched(spec.executable, [*spec.ros_args(params_dir()), *rename], domain_id)
    finally:
        release_domain_id(domain_id)
    duplicates = sorted({n for n in created_nodes if created_nodes.count(n) > 1})
    assert not duplicates, created_nodes
    # Every role's node is among them (the controllers in their drones' namespaces), and the
    # estimator's helper node for /gp/refit.
    assert {f"{spec.namespace}/{spec.executable}" for spec in graph.values()} <= set(created_nodes)
    assert "/gp_force_estimator_refit" in created_nodes
