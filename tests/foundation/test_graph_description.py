"""The swap experiment's graph is described once (lingp_mpc_ros.graph): the launch file, the demo
and the node tests start it. The launch file is read with stand-ins for ``launch`` and
``launch_ros`` (not installable here) that record what it asks for."""

from __future__ import annotations

import importlib.util
import sys
import types

import pytest

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.graph import controller_role, process_args, swarm_graph
from lingp_mpc_ros.params import params_dir
from tests.conftest import REPO_ROOT


class Recorded:
    """A stand-in for a launch action or substitution: keeps its arguments."""

    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


def load_launch_description(monkeypatch):
    stand_ins = {
        "launch": {"LaunchDescription": Recorded},
        "launch.actions": {"DeclareLaunchArgument": Recorded, "OpaqueFunction": Recorded},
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


@pytest.mark.parametrize("scenario", ["swap", "swap_sss"])
def test_the_launch_file_starts_every_node_of_the_described_graph(monkeypatch, scenario):
    description = load_launch_description(monkeypatch)
    actions = description.args[0]
    arguments = {a.args[0] for a in actions if "function" not in a.kwargs}
    assert arguments == {"scenario", "preset", "seed", "dz", "bag", "interface", "sim"}
    (opaque,) = [a for a in actions if "function" in a.kwargs]
    context = types.SimpleNamespace(launch_configurations={"scenario": scenario, "dz": "", "interface": "native",
                                                           "sim": "true"})
    nodes = [a.kwargs for a in opaque.kwargs["function"](context)]
    graph = swarm_graph("bag.mcap", scenario)
    assert [(n["executable"], n["namespace"]) for n in nodes] == \
        [(s.executable, s.namespace or None) for s in graph.values()]
    for node, spec in zip(nodes, graph.values()):
        *files, params = node["parameters"]
        assert files == [f"/share/lingp_mpc_ros/params/{f}" for f in spec.param_files]
        assert set(params) == set(spec.params)
    # The launch arguments reach the nodes as substitutions.
    bridge = nodes[list(graph).index("sim_bridge")]["parameters"][-1]
    assert bridge["downwash_preset"].args == ("preset",) and bridge["seed"].args == ("seed",)
    assert bridge["lockstep_drones"] == graph["sim_bridge"].params["lockstep_drones"]


@pytest.mark.parametrize("scenario", ["swap", "swap_sss", "swap_sls"])
def test_every_parameter_file_the_graph_names_exists(scenario):
    graph = swarm_graph("bag.mcap", scenario)
    for spec in graph.values():
        for f in spec.param_files:
            assert (params_dir() / f).is_file(), f


def test_a_swarm_graph_has_one_controller_per_drone_each_with_every_other_drone_as_neighbour():
    from lingp_mpc_ros.experiments.plans import scenario_plan
    from lingp_mpc_ros.planning import load_planner_params

    vehicles = scenario_plan("swap_sls", load_planner_params()).vehicles  # the truth: params/planner.yaml
    graph = swarm_graph("bag.mcap", "swap_sls", dz_m=0.4)
    drones = list(vehicles)
    assert [r for r in graph if r.startswith("controller_")] == [controller_role(d) for d in drones]
    for d in drones:
        spec = graph[controller_role(d)]
        assert spec.namespace == f"/{d}" and spec.params["vehicle"] == vehicles[d]
        assert spec.params["neighbours"] == [n for n in drones if n != d] and "controller" not in spec.params
    assert graph["sim_bridge"].params["lockstep_drones"] == drones and graph["sim_bridge"].params["scenario"] == "swap_sls"
    for role in ("linearizer", "gp_force_estimator"):
        assert graph[role].params["drones"] == drones and graph[role].params["vehicles"] == [vehicles[d] for d in drones]
    assert graph["linearizer"].params["controlled"] == drones
    assert dict(graph["mission"].params) == {"scenario": "swap_sls", "scenarios.swap_sls.dz_m": 0.4}
    with pytest.raises(ParameterError, match="'swap_xyz'"):
        swarm_graph("bag.mcap", "swap_xyz")


def test_overrides_go_on_top_and_an_unknown_role_is_named():
    graph = swarm_graph("bag.mcap", overrides={"controller_cf1": {"lingp_wait_s": 2.0}})
    lower = graph["controller_cf1"]
    assert dict(lower.params) == {"drone": "cf1", "neighbours": ["cf2"], "lingp_wait_s": 2.0}
    exe, args = process_args(graph, params_dir())["controller_cf1"]
    assert exe == "mpc_controller"
    assert args == ["--ros-args", "--params-file", str(params_dir() / "nodes.yaml"), "-p", "drone:=cf1",
                    "-p", "neighbours:=['cf2']", "-p", "lingp_wait_s:=2.0", "-r", "__ns:=/cf1"]
    with pytest.raises(ParameterError, match="'lower'"):
        swarm_graph("bag.mcap", overrides={"lower": {}})


def test_the_crazyswarm2_interface_reaches_every_node_that_speaks_to_the_drones():
    graph = swarm_graph("bag.mcap", interface="crazyswarm2")
    assert graph["sim_bridge"].params["interface"] == "crazyswarm2"
    assert all(graph[controller_role(d)].params["interface"] == "crazyswarm2" for d in ("cf1", "cf2"))
    # The force estimator reads the MPC's planned rotor input; the mission waits for the new answer topics.
    assert graph["gp_force_estimator"].params["command_topic"] == "mpc_motors"
    assert graph["mission"].params["answer_topics"] == ["cmd_full_state", "cmd_position"]
    assert "interface" not in graph["linearizer"].params and "interface" not in swarm_graph("bag.mcap")["sim_bridge"].params
    with pytest.raises(ParameterError, match="'ros1'"):
        swarm_graph("bag.mcap", interface="ros1")


def test_the_hardware_launch_has_no_simulator_no_sim_time_and_no_lockstep_waits(monkeypatch):
    description = load_launch_description(monkeypatch)
    (opaque,) = [a for a in description.args[0] if "function" in a.kwargs]
    context = types.SimpleNamespace(launch_configurations={"scenario": "swap", "dz": "", "interface": "crazyswarm2",
                                                           "sim": "false"})
    nodes = [a.kwargs for a in opaque.kwargs["function"](context)]
    assert "sim_bridge" not in [n["executable"] for n in nodes]
    by_name = {(n["executable"], n["namespace"]): n["parameters"][-1] for n in nodes}
    assert by_name[("recorder", None)]["use_sim_time"] is False
    for d in ("cf1", "cf2"):
        params = by_name[("mpc_controller", f"/{d}")]
        assert params["interface"] == "crazyswarm2" and params["lingp_wait_s"] == 0.0 and params["neighbour_wait_s"] == 0.0
    with pytest.raises(ParameterError, match="sim=False"):
        swarm_graph("bag.mcap", sim=False)
