"""The lingp_mpc_ros node graph for a real ROS 2 install: ``ros2 launch lingp_mpc_ros graph.launch.py``.

The graph of ``lingp demo`` (:func:`lingp_mpc_ros.graph.swarm_graph`, the one description the
demo and the node tests start too): recorder, sim_bridge (lockstep), gp_force_estimator,
linearizer, one mpc_controller per drone and the mission node, here one process per node;
``lingp demo`` runs the bridge, the linearizer and the controllers in one ``node_container``
process (params/layout.yaml), which is faster on a small machine. Like ``lingp demo``, the
launch ends when the mission node exits: its exit shuts the launch down, which sends SIGINT
to every other node (the recorder then stores what it was sent and closes the bag).
Arguments: scenario (swap | swap_sss | swap_sls | k_over_one: which drones, hence which nodes,
so the graph is built when the arguments are known), preset (realistic|paper), seed, dz (""
= the scenario's own height step), bag (output .mcap path), interface (native | crazyswarm2: what
the graph speaks to the drones) and sim (false: no simulator, for real Crazyflies under
Crazyswarm2, with interface:=crazyswarm2; README "On real Crazyflies").
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from lingp_mpc_ros.graph import swarm_graph

PACKAGE = "lingp_mpc_ros"

#: Wall time (s) a node has after launch's SIGINT before SIGTERM (launch's default: 5 s). The
#: recorder may drain for nodes.recorder.DRAIN_ON_STOP_S (5 s), then writes the bag's summary.
SIGTERM_TIMEOUT_S = "15"


def graph_actions(context) -> list:
    """The scenario's nodes (named by the ``scenario`` launch argument) and the shutdown on the mission's exit.

    No ``name=``: launch_ros passes it as ``-r __node:=<name>``, which renames every node of the
    process; each node's own name is the one ``lingp demo`` runs it with.
    """
    params = os.path.join(get_package_share_directory(PACKAGE), "params")
    dz = LaunchConfiguration("dz") if context.launch_configurations.get("dz") else None
    graph = swarm_graph(LaunchConfiguration("bag"), context.launch_configurations["scenario"],
                        LaunchConfiguration("preset"), LaunchConfiguration("seed"), dz,
                        interface=context.launch_configurations["interface"],
                        sim=context.launch_configurations["sim"].lower() not in ("false", "0"))
    nodes = {role: Node(package=PACKAGE, executable=spec.executable, namespace=spec.namespace or None,
                        parameters=[*(os.path.join(params, f) for f in spec.param_files), dict(spec.params)],
                        sigterm_timeout=SIGTERM_TIMEOUT_S)
             for role, spec in graph.items()}
    mission_ended = OnProcessExit(target_action=nodes["mission"],
                                  on_exit=[EmitEvent(event=Shutdown(reason="the mission node exited"))])
    return [*nodes.values(), RegisterEventHandler(mission_ended)]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="swap", description="swap | swap_sss | swap_sls | k_over_one"),
        DeclareLaunchArgument("preset", default_value="realistic", description="downwash model: realistic | paper"),
        DeclareLaunchArgument("seed", default_value="0"),
        DeclareLaunchArgument("dz", default_value="", description="height step of the scenario [m] ('' = planner.yaml's)"),
        DeclareLaunchArgument("bag", default_value="run.mcap", description="recorder output"),
        DeclareLaunchArgument("interface", default_value="native", description="native | crazyswarm2"),
        DeclareLaunchArgument("sim", default_value="true", description="false: real Crazyflies (interface:=crazyswarm2)"),
        OpaqueFunction(function=graph_actions),
    ])
