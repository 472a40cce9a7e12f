"""The swap experiment's graph is described once (lingp_mpc_ros.graph): the launch file, the demo
and the node tests start it. The launch file is read with stand-ins for ``launch`` and
``launch_ros`` (not installable here) that record what it asks for."""

from __future__ import annotations

import importlib.util
import sys
import types

import pytest

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.graph import process_args, swap_graph
from lingp_mpc_ros.params import params_dir
from tests.conftest import REPO_ROOT


class Recorded:
    """A stand-in for a launch action or substitution: keeps its arguments."""

    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


def load_launch_description(monkeypatch):
    stand_ins = {
        "launch": {"LaunchDescription": Recorded},
        "launch.actions": {"DeclareLaunchArgument": Recorded},
        "launch.substitutions": {"LaunchConfiguration": Recorded},
        "launch_ros": {},
        "launch_ros.actions": {"Node": Recorded},
        "ament_index_python.packages": {"get_package_share_directory": lambda package: f"/share/{package}"},
    }
    for name, attributes in stand_ins.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("graph_launch", REPO_ROOT / "launch" / "graph.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description()


def test_the_launch_file_starts_every_node_of_the_described_graph(monkeypatch):
    description = load_launch_description(monkeypatch)
    actions = description.args[0]
    nodes = [a.kwargs for a in actions if "executable" in a.kwargs]
    arguments = {a.args[0] for a in actions if "executable" not in a.kwargs}
    assert arguments == {"preset", "seed", "dz", "bag"}
    fly = load_fly_params()
    graph = swap_graph("bag.mcap", fly.lower_drone, fly.upper_drone)
    assert [(n["executable"], n["namespace"]) for n in nodes] == \
        [(s.executable, s.namespace or None) for s in graph.values()]
    for node, spec in zip(nodes, graph.values()):
        *files, params = node["parameters"]
        assert files == [f"/share/lingp_mpc_ros/params/{f}" for f in spec.param_files]
        assert set(params) == set(spec.params)
    # The launch arguments reach the nodes as substitutions.
    bridge = nodes[list(graph).index("sim_bridge")]["parameters"][-1]
    assert bridge["downwash_preset"].args == ("preset",) and bridge["seed"].args == ("seed",)
    assert bridge["lockstep_drones"] == [fly.lower_drone, fly.upper_drone]


def test_every_parameter_file_the_graph_names_exists():
    graph = swap_graph("bag.mcap", "cf1", "cf2")
    for spec in graph.values():
        for f in spec.param_files:
            assert (params_dir() / f).is_file(), f


def test_overrides_go_on_top_and_an_unknown_role_is_named():
    graph = swap_graph("bag.mcap", "cf1", "cf2", overrides={"lower_controller": {"lingp_wait_s": 2.0}})
    lower = graph["lower_controller"]
    assert dict(lower.params) == {"drone": "cf1", "neighbour": "cf2", "lingp_wait_s": 2.0}
    exe, args = process_args(graph, params_dir())["lower_controller"]
    assert exe == "mpc_controller"
    assert args == ["--ros-args", "--params-file", str(params_dir() / "nodes.yaml"), "-p", "drone:=cf1",
                    "-p", "neighbour:=cf2", "-p", "lingp_wait_s:=2.0", "-r", "__ns:=/cf1"]
    with pytest.raises(ParameterError, match="'lower'"):
        swap_graph("bag.mcap", "cf1", "cf2", overrides={"lower": {}})
