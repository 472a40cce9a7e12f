"""Every node of the package takes its parameters, and their defaults, from params/ (one helper,
``nodes.common.declare_parameters``): started with no --params-file it holds exactly what its
files say, and --params-file and -p still override.

In one test process, on the test's own domain; the nodes are built and destroyed without spinning.
"""

from __future__ import annotations

import os

import pytest
import rclpy
import yaml
from rclpy.node import Node

from lingp_mpc_ros.bag import BagWriter
from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.nodes.common import close_nodes, declare_parameters
from lingp_mpc_ros.params import flatten, node_params
from tests.harness import next_domain_id

#: Node kind -> (module:class, the (file, section) pairs its parameters come from).
NODES = {
    "sim_bridge": ("sim_bridge.bridge_node:SimBridge", (("bridge.yaml", "sim_bridge"),)),
    "mpc_controller": ("lingp_mpc_ros.nodes.mpc_controller:MpcControllerNode", (("nodes.yaml", "mpc_controller"),)),
    "linearizer": ("lingp_mpc_ros.nodes.linearizer:LinearizerNode", (("nodes.yaml", "linearizer"),)),
    "gp_force_estimator": ("lingp_mpc_ros.nodes.gp_force_estimator:GpForceEstimatorNode",
                           (("nodes.yaml", "gp_force_estimator"),)),
    "mission": ("lingp_mpc_ros.nodes.mission:MissionNode", (("nodes.yaml", "mission"), ("planner.yaml", "planner"))),
    "episode_runner": ("lingp_mpc_ros.nodes.episode_runner:EpisodeRunnerNode", (("nodes.yaml", "episode_runner"),)),
    "bo_supervisor": ("lingp_mpc_ros.nodes.bo_supervisor:BoSupervisorNode",
                      (("bo.yaml", "bo_supervisor"), ("nodes.yaml", "bo_supervisor"))),
    "recorder": ("lingp_mpc_ros.nodes.recorder:Recorder", (("nodes.yaml", "recorder"),)),
}


@pytest.fixture()
def ros(tmp_path, monkeypatch):
    # The recorder writes its default output (runs/<timestamp>/run.mcap) below the working directory.
    monkeypatch.chdir(tmp_path)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init(domain_id=next_domain_id())
    nodes: list[Node] = []
    yield nodes
    close_nodes(nodes)
    rclpy.try_shutdown()


def _build(kind: str) -> Node:
    import importlib

    module, cls = NODES[kind][0].split(":")
    return getattr(importlib.import_module(module), cls)()


#: Parameters rclpy declares on every node.
RCLPY_PARAMETERS = {"use_sim_time", "start_type_description_service"}


def _declared(node: Node) -> dict:
    names = [n for n in node.list_parameters([], 0).names if n not in RCLPY_PARAMETERS]
    return {p.name: p.value for p in node.get_parameters(names)}


def _expected(kind: str) -> dict:
    expected = {}
    for file, section in NODES[kind][1]:
        expected.update(flatten(node_params(file, section)))
    return expected


@pytest.mark.parametrize("kind", sorted(NODES))
def test_a_node_without_params_file_holds_exactly_its_files_values(ros, kind):
    node = _build(kind)
    ros.append(node)
    declared = _declared(node)
    expected = _expected(kind)
    assert set(declared) == set(expected)
    for name, value in expected.items():
        got = declared[name]
        assert (list(got) if isinstance(got, (list, tuple)) else got) == value, name


def test_an_edit_of_the_file_is_the_new_default(ros, tmp_path, monkeypatch):
    import shutil

    from lingp_mpc_ros.nodes.linearizer import LinearizerNode
    from lingp_mpc_ros.params import load_yaml, params_dir

    shutil.copytree(params_dir(), tmp_path / "params")
    data = load_yaml(tmp_path / "params" / "nodes.yaml")
    data["/linearizer"]["ros__parameters"].update(controlled=["cf2"], publish_without_model=False)
    (tmp_path / "params" / "nodes.yaml").write_text(yaml.safe_dump(data))
    monkeypatch.setenv("LINGP_PARAMS_DIR", str(tmp_path / "params"))
    node = LinearizerNode()
    ros.append(node)
    assert node.controlled == ["cf2"] and node.publish_without_model is False


def test_replayer_takes_the_callers_arguments_then_the_files(ros, tmp_path):
    from lingp_mpc_ros.nodes.replayer import Replayer

    bag = tmp_path / "one.mcap"
    with BagWriter(bag) as writer:
        writer.write_object("/chatter", "std_msgs/msg/String", {"data": "hi"}, 1)
    node = Replayer(bag=str(bag), rate=2.5)
    ros.append(node)
    expected = flatten(node_params("nodes.yaml", "replayer")) | {"bag": str(bag), "rate": 2.5}
    declared = _declared(node)
    assert {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in declared.items()} == expected


def test_params_file_and_command_line_override_the_defaults(ros, tmp_path):
    from lingp_mpc_ros.nodes.linearizer import LinearizerNode

    override = tmp_path / "override.yaml"
    override.write_text(yaml.safe_dump({"/linearizer": {"ros__parameters": {"drones": ["cf1", "cf2", "cf3"]}}}))
    node = LinearizerNode(cli_args=["--ros-args", "--params-file", str(override), "-p", "publish_without_model:=false",
                                    "-p", "cpus:=0"])
    ros.append(node)
    assert node.drones == ["cf1", "cf2", "cf3"] and node.publish_without_model is False
    assert node.get_parameter("cpus").value == 0  # dynamically typed: an integer is taken as it comes
    assert node.controlled == [d for d in node_params("nodes.yaml", "linearizer")["controlled"] if d]


def test_a_missing_parameter_or_a_default_without_a_parameter_names_the_file(ros):
    node = rclpy.create_node("probe_parameters")
    ros.append(node)
    params = declare_parameters(node, "nodes.yaml", "replayer")
    with pytest.raises(ParameterError, match=r"nodes\.yaml:/replayer: no parameter 'speed'"):
        params["speed"]
    other = rclpy.create_node("probe_parameters_2")
    ros.append(other)
    with pytest.raises(ParameterError, match=r"nodes\.yaml:/replayer: no parameter\(s\) \['speed'\]"):
        declare_parameters(other, "nodes.yaml", "replayer", {"speed": 2.0})


def test_bad_vehicles_or_neighbours_are_rejected_naming_the_parameter(ros):
    from lingp_mpc_ros.nodes.linearizer import LinearizerNode
    from lingp_mpc_ros.nodes.mpc_controller import MpcControllerNode
    from lingp_mpc_ros.vehicles import UnknownVehicleError

    with pytest.raises(ParameterError, match=r"linearizer: parameter vehicles=\['cf2x'\]: expected one type per drone"):
        LinearizerNode(cli_args=["--ros-args", "-p", "vehicles:=['cf2x']"])
    with pytest.raises(UnknownVehicleError, match="'cf9x'"):
        LinearizerNode(cli_args=["--ros-args", "-p", "vehicles:=['cf2x','cf9x']"])
    with pytest.raises(ParameterError, match=r"mpc_controller: parameter neighbours=\['cf2', 'cf1'\]"):
        MpcControllerNode(cli_args=["--ros-args", "-p", "drone:=cf1", "-p", "neighbours:=['cf2','cf1']"])
    node = LinearizerNode(cli_args=["--ros-args", "-p", "vehicles:=['cf2x','cf21_parrot']"])
    ros.append(node)
    assert node.core.vehicle_types == {"cf1": "cf2x", "cf2": "cf21_parrot"}
