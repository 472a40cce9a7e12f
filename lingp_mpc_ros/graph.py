"""The node graph of an experiment with N drones, described once: which node plays which role, with which parameters.

``lingp demo``, the node tests and ``launch/graph.launch.py`` all start this description
(the tests add their overrides to it); :mod:`lingp_mpc_ros.launcher` turns it into processes
(``params/layout.yaml`` groups the lockstep's roles into one), the launch file into
``launch_ros`` actions. ROS-free: parameter values are passed through untouched, so the launch
file can pass its launch-argument substitutions.

Roles: ``recorder``, ``sim_bridge`` (lockstep over every drone), ``gp_force_estimator``,
``linearizer``, one ``controller_<drone>`` per drone (an ``mpc_controller`` in the drone's
namespace: in the pair ``swap`` LinMPC(-LinGP) on the lower drone, the one under the downwash,
and the onboard PID on the upper one; in a swarm scenario LinMPC(-LinGP) on every drone) and
``mission``.

Interfaces (``interface``): ``native`` (the bridge's /cfN/odom in, cmd_motors and our
PositionSetpoint out) or ``crazyswarm2`` (exactly Crazyswarm2's and the motion capture's topics
and types between the graph and the drones: /poses in, cmd_full_state and Crazyswarm2's
cmd_position out; every controller republishes its mocap-derived state as /cfN/odom for the
rest of the graph, see :mod:`lingp_mpc_ros.nodes.mpc_controller`). Against real Crazyflies
(``sim=False``, launch/graph.launch.py ``sim:=false``; crazyswarm2 only) Crazyswarm2's server and
the mocap take the ``sim_bridge`` role's place: there is no ``/clock`` (the recorder logs on the
wall clock) and no lockstep (each controller answers every mocap frame at once: its input waits
are 0).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping, Optional

from lingp_mpc_ros.errors import ParameterError


@dataclasses.dataclass(frozen=True)
class NodeSpec:
    """One node of the graph.

    Attributes
    ----------
    executable
        The package's executable (``ros2 run lingp_mpc_ros <executable>``).
    param_files
        Files in ``params/`` loaded first, by name (``nodes.yaml``).
    params
        Single parameters set after the files (name -> value).
    namespace
        The node's namespace (``/cf1``), "" for the root.
    """

    executable: str
    param_files: tuple[str, ...] = ()
    params: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    namespace: str = ""

    def with_params(self, **params: Any) -> "NodeSpec":
        """The same node with ``params`` set on top of its own."""
        return dataclasses.replace(self, params={**self.params, **params})

    def ros_args(self, params_dir: Path) -> list[str]:
        """``--ros-args`` of this node, its files taken from ``params_dir``."""
        from lingp_mpc_ros.launcher import ros_args

        return ros_args([params_dir / f for f in self.param_files], dict(self.params), namespace=self.namespace)


#: Role of the controller of drone ``<drone>``: ``controller_<drone>`` (params/layout.yaml groups
#: them all as ``controllers``).
CONTROLLER_ROLE_PREFIX = "controller_"

#: The graph's choices of what it speaks to the drones (see the module docstring).
INTERFACES = ("native", "crazyswarm2")

#: Per role, the parameters the crazyswarm2 interface sets (on top of each node's file).
_CRAZYSWARM2_PARAMS = {
    "sim_bridge": {"interface": "crazyswarm2"},
    "gp_force_estimator": {"command_topic": "mpc_motors"},
    "mission": {"answer_topics": ["cmd_full_state", "cmd_position"]},
}


def controller_role(drone: str) -> str:
    """The role of ``drone``'s ``mpc_controller`` node."""
    return f"{CONTROLLER_ROLE_PREFIX}{drone}"


def is_controller_role(role: str) -> bool:
    return role.startswith(CONTROLLER_ROLE_PREFIX)


def swarm_graph(bag: Any, scenario: str = "swap", preset: Any = "realistic", seed: Any = 0, dz_m: Any = None,
                overrides: Optional[Mapping[str, Mapping[str, Any]]] = None,
                interface: str = "native", sim: bool = True) -> dict[str, NodeSpec]:
    """Role -> node of the experiment of ``scenario`` (see the module docstring).

    Parameters
    ----------
    bag
        The recorder's output (.mcap path).
    scenario
        ``swap`` (the paper's pair: params/fly.yaml ``lower_drone`` flies the mission's
        controller, ``upper_drone`` the onboard PID) or a swarm scenario of params/planner.yaml
        (``swap_sss``, ``swap_sls``, ``k_over_one``: its drones cf1 .. cfN, each of its vehicle
        type and believing that type, every one flying the mission's controller with every
        other drone as a neighbour).
    preset, seed, dz_m
        The simulator's downwash preset and seed; the scenario's height step (m; None: planner.yaml's).
    overrides
        Role -> parameters set on top (e.g. a test's shorter mission).
    interface
        ``native`` or ``crazyswarm2`` (the module docstring).
    sim
        False: the graph for real Crazyflies, without the simulator (crazyswarm2 only).
    """
    from lingp_mpc_ros.experiments.plans import scenario_plan
    from lingp_mpc_ros.planning import load_planner_params
    from lingp_mpc_ros.planning.scenarios import SCENARIOS
    from lingp_mpc_ros.roles.fly_params import load_fly_params

    if scenario not in SCENARIOS:
        raise ParameterError(f"swarm_graph: scenario={scenario!r}: expected one of {SCENARIOS}")
    if interface not in INTERFACES:
        raise ParameterError(f"swarm_graph: interface={interface!r}: expected one of {INTERFACES}")
    if not sim and interface != "crazyswarm2":
        raise ParameterError(f"swarm_graph: sim=False with interface={interface!r}: real drones speak only 'crazyswarm2'")
    if scenario == "swap":
        fly = load_fly_params()
        drones: tuple[str, ...] = (fly.lower_drone, fly.upper_drone)
        vehicles: dict[str, str] = {}  # sim.yaml's drones; every belief is mpc.yaml's model, every pair "*"
        controllers = {fly.lower_drone: {"neighbours": [fly.upper_drone]},
                       fly.upper_drone: {"neighbours": [""], "controller": "pid"}}
        bridge = {}
        dz_param = "swap.dz_m"
    else:
        plan = scenario_plan(scenario, load_planner_params())
        drones, vehicles = tuple(plan.tracks), dict(plan.vehicles)
        controllers = {d: {"neighbours": [n for n in drones if n != d], "vehicle": vehicles[d]} for d in drones}
        bridge = {"scenario": scenario}
        dz_param = f"scenarios.{scenario}.dz_m"
    typed = {"vehicles": [vehicles[d] for d in drones] if vehicles else [""]}
    mpc = [d for d, p in controllers.items() if p.get("controller") != "pid"]
    graph = {
        "recorder": NodeSpec("recorder", params={"output": bag, "use_sim_time": True}),
        "sim_bridge": NodeSpec("sim_bridge", ("bridge.yaml",), {
            "mode": "lockstep", "downwash_preset": preset, "seed": seed, "lockstep_drones": list(drones), **bridge}),
        "gp_force_estimator": NodeSpec("gp_force_estimator", ("nodes.yaml",), {"drones": list(drones), **typed}),
        "linearizer": NodeSpec("linearizer", ("nodes.yaml",), {"drones": list(drones), "controlled": mpc, **typed}),
        **{controller_role(d): NodeSpec("mpc_controller", ("nodes.yaml",), {"drone": d, **p}, namespace=f"/{d}")
           for d, p in controllers.items()},
        "mission": NodeSpec("mission", ("nodes.yaml",), {"scenario": scenario,
                                                         **({dz_param: dz_m} if dz_m is not None else {})}),
    }
    if interface == "crazyswarm2":
        for role in graph:
            extra = {"interface": "crazyswarm2"} if is_controller_role(role) else _CRAZYSWARM2_PARAMS.get(role, {})
            graph[role] = graph[role].with_params(**extra)
    if not sim:
        del graph["sim_bridge"]
        graph["recorder"] = graph["recorder"].with_params(use_sim_time=False)
        for role in [r for r in graph if is_controller_role(r)]:
            graph[role] = graph[role].with_params(lingp_wait_s=0.0, neighbour_wait_s=0.0)
    for role, params in (overrides or {}).items():
        if role not in graph:
            raise ParameterError(f"swarm_graph: overrides for role {role!r}: expected one of {sorted(graph)}")
        graph[role] = graph[role].with_params(**params)
    return graph


def process_args(graph: Mapping[str, NodeSpec], params_dir: Path) -> dict[str, tuple[str, list[str]]]:
    """Role -> (executable, ``--ros-args``), the form :func:`~lingp_mpc_ros.launcher.group_into_processes` takes."""
    return {role: (spec.executable, spec.ros_args(params_dir)) for role, spec in graph.items()}
