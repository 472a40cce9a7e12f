"""The experiment's graph is described once (lingp_mpc_ros.graph): the launch file, the demo
and the node tests start it. The launch file is read with stand-ins for ``launch`` and
``launch_ros`` (not installable here) that record what it asks for: for every scenario it must
start the processes ``lingp demo`` starts, with the same arguments, and end with the mission."""

from __future__ import annotations

import importlib.util
import sys
import types

import pytest

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.graph import controller_role, process_args, swarm_graph
from lingp_mpc_ros.launcher import ros_args
from lingp_mpc_ros.nodes.recorder import DRAIN_ON_STOP_S
from lingp_mpc_ros.params import params_dir
from lingp_mpc_ros.planning.scenarios import SCENARIOS
from tests.conftest import REPO_ROOT


class Recorded:
    """A stand-in for a launch action, event, handler or substitution: keeps its arguments."""

    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


class Configuration(Recorded):
    """``LaunchConfiguration(name)``: what launch substitutes, the argument's value (a string)."""

    def resolve(self, launch_configurations: dict[str, str]) -> str:
        return launch_configurations[self.args[0]]


def stand_in(name: str) -> type:
    return type(name, (Recorded,), {})


SHARE = "/share/lingp_mpc_ros"


def load_launch_description(monkeypatch):
    # Jazzy's launch and launch_ros cannot be installed here (README "ros2 launch"); these
    # stand-ins only record what the launch file asks for, so the test checks the file's own
    # logic (which nodes, arguments, parameters, the shutdown rule), not launch's behaviour.
    stand_ins = {
        "launch": ["LaunchDescription"],
        "launch.actions": ["DeclareLaunchArgument", "OpaqueFunction", "EmitEvent", "RegisterEventHandler"],
        "launch.event_handlers": ["OnProcessExit"],
        "launch.events": ["Shutdown"],
        "launch_ros": [],
        "launch_ros.actions": ["Node"],
    }
    stand_ins = {module: {name: stand_in(name) for name in names} for module, names in stand_ins.items()}
    stand_ins["launch.substitutions"] = {"LaunchConfiguration": Configuration}
    stand_ins["ament_index_python.packages"] = {"get_package_share_directory": lambda package: f"/share/{package}"}
    for name, attributes in stand_ins.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("graph_launch", REPO_ROOT / "launch" / "graph.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description()


def launched(monkeypatch, **arguments: str) -> tuple[dict[str, str], list]:
    """The launch file's argument values (defaults, then ``arguments``) and the actions it then starts."""
    actions = load_launch_description(monkeypatch).args[0]
    declared = {a.args[0]: a.kwargs["default_value"] for a in actions if "function" not in a.kwargs}
    assert set(arguments) <= set(declared), arguments
    values = {**declared, **arguments}
    (opaque,) = [a for a in actions if "function" in a.kwargs]
    return values, opaque.kwargs["function"](types.SimpleNamespace(launch_configurations=values))


def as_process(node: Recorded, values: dict[str, str]) -> tuple[str, list[str]]:
    """A launched node as (executable, ``--ros-args``), its substitutions resolved, in the form
    :func:`~lingp_mpc_ros.graph.process_args` gives ``lingp demo``'s processes."""
    *files, params = node.kwargs["parameters"]
    params = {k: v.resolve(values) if isinstance(v, Configuration) else v for k, v in params.items()}
    files = [params_dir() / f.removeprefix(f"{SHARE}/params/") for f in files]
    return node.kwargs["executable"], ros_args(files, params, namespace=node.kwargs["namespace"] or "")


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_the_launch_file_starts_the_graph_lingp_demo_starts_and_ends_with_the_mission(monkeypatch, scenario):
    values, actions = launched(monkeypatch, scenario=scenario, preset="paper", seed="3", dz="0.25")
    nodes = [a for a in actions if "executable" in a.kwargs]
    assert all(n.kwargs["package"] == "lingp_mpc_ros" and "name" not in n.kwargs for n in nodes)  # no __node remap
    assert all(f.startswith(f"{SHARE}/params/") for n in nodes for f in n.kwargs["parameters"][:-1])
    # lingp demo's graph (cmd_demo: swarm_graph(bag, scenario, preset, seed, dz) -> process_args),
    # before params/layout.yaml groups the lockstep into one process.
    demo = process_args(swarm_graph(values["bag"], scenario, "paper", 3, 0.25), params_dir())
    assert [as_process(n, values) for n in nodes] == list(demo.values())
    # The launch ends when the mission's process exits (lingp demo waits for the mission too).
    (register,) = [a for a in actions if a not in nodes]
    handler = register.args[0]
    assert type(register).__name__ == "RegisterEventHandler" and type(handler).__name__ == "OnProcessExit"
    assert handler.kwargs["target_action"] is nodes[list(demo).index("mission")]
    (emit,) = handler.kwargs["on_exit"]
    assert type(emit).__name__ == "EmitEvent" and type(emit.kwargs["event"]).__name__ == "Shutdown"
    assert all(int(n.kwargs["sigterm_timeout"]) > DRAIN_ON_STOP_S for n in nodes)  # the recorder's drain, then its close


def test_without_dz_the_mission_keeps_the_scenario_s_own_height_step(monkeypatch):
    values, actions = launched(monkeypatch, scenario="swap_sss")
    (mission,) = [a for a in actions if a.kwargs.get("executable") == "mission"]
    assert values["dz"] == "" and mission.kwargs["parameters"][-1] == {"scenario": "swap_sss"}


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
    values, actions = launched(monkeypatch, scenario="swap", interface="crazyswarm2", sim="false")
    nodes = [a.kwargs for a in actions if "executable" in a.kwargs]
    assert [as_process(a, values) for a in actions if "executable" in a.kwargs] == \
        list(process_args(swarm_graph(values["bag"], "swap", interface="crazyswarm2", sim=False), params_dir()).values())
    assert "sim_bridge" not in [n["executable"] for n in nodes]
    by_name = {(n["executable"], n["namespace"]): n["parameters"][-1] for n in nodes}
    assert by_name[("recorder", None)]["use_sim_time"] is False
    for d in ("cf1", "cf2"):
        params = by_name[("mpc_controller", f"/{d}")]
        assert params["interface"] == "crazyswarm2" and params["lingp_wait_s"] == 0.0 and params["neighbour_wait_s"] == 0.0
    with pytest.raises(ParameterError, match="sim=False"):
        swarm_graph("bag.mcap", sim=False)
