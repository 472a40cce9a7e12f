"""The node graph of a swap experiment, described once: which node plays which role, with which parameters.

``lingp demo``, the node tests and ``launch/graph.launch.py`` all start this description
(the tests add their overrides to it); :mod:`lingp_mpc_ros.launcher` turns it into processes
(``params/layout.yaml`` groups the lockstep's roles into one), the launch file into
``launch_ros`` actions. ROS-free: parameter values are passed through untouched, so the launch
file can pass its launch-argument substitutions.

Roles: ``recorder``, ``sim_bridge`` (lockstep over both drones), ``gp_force_estimator``,
``linearizer``, ``lower_controller`` (LinMPC-LinGP on the lower drone, the one under the
downwash), ``upper_controller`` (the onboard PID flies the upper drone's reference) and
``mission``.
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


def swap_graph(bag: Any, lower: str, upper: str, preset: Any = "realistic", seed: Any = 0, dz_m: Any = 0.3,
               overrides: Optional[Mapping[str, Mapping[str, Any]]] = None) -> dict[str, NodeSpec]:
    """Role -> node of the swap experiment (see the module docstring).

    Parameters
    ----------
    bag
        The recorder's output (.mcap path).
    lower, upper
        Drone names (params/fly.yaml ``lower_drone``, ``upper_drone``).
    preset, seed, dz_m
        The simulator's downwash preset and seed; the mission's swap height difference (m).
    overrides
        Role -> parameters set on top (e.g. a test's shorter mission).
    """
    graph = {
        "recorder": NodeSpec("recorder", params={"output": bag, "use_sim_time": True}),
        "sim_bridge": NodeSpec("sim_bridge", ("bridge.yaml",), {
            "mode": "lockstep", "downwash_preset": preset, "seed": seed, "lockstep_drones": [lower, upper]}),
        "gp_force_estimator": NodeSpec("gp_force_estimator", ("nodes.yaml",)),
        "linearizer": NodeSpec("linearizer", ("nodes.yaml",)),
        "lower_controller": NodeSpec("mpc_controller", ("nodes.yaml",), {"drone": lower, "neighbour": upper},
                                     namespace=f"/{lower}"),
        "upper_controller": NodeSpec("mpc_controller", ("nodes.yaml",),
                                     {"drone": upper, "neighbour": "", "controller": "pid"}, namespace=f"/{upper}"),
        "mission": NodeSpec("mission", ("nodes.yaml",), {"swap.dz_m": dz_m}),
    }
    for role, params in (overrides or {}).items():
        if role not in graph:
            raise ParameterError(f"swap_graph: overrides for role {role!r}: expected one of {sorted(graph)}")
        graph[role] = graph[role].with_params(**params)
    return graph


def process_args(graph: Mapping[str, NodeSpec], params_dir: Path) -> dict[str, tuple[str, list[str]]]:
    """Role -> (executable, ``--ros-args``), the form :func:`~lingp_mpc_ros.launcher.group_into_processes` takes."""
    return {role: (spec.executable, spec.ros_args(params_dir)) for role, spec in graph.items()}
