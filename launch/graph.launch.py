"""The lingp_mpc_ros node graph for a real ROS 2 install: ``ros2 launch lingp_mpc_ros graph.launch.py``.

The graph of ``lingp demo`` (:func:`lingp_mpc_ros.graph.swap_graph`, the one description the
demo and the node tests start too): recorder, sim_bridge (lockstep), gp_force_estimator,
linearizer, one mpc_controller per drone and the mission node, here one process per node;
``lingp demo`` runs the bridge, the linearizer and the controllers in one ``node_container``
process (params/layout.yaml), which is faster on a small machine.
Arguments: preset (realistic|paper), seed, dz, bag (output .mcap path).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from lingp_mpc_ros.graph import swap_graph
from lingp_mpc_ros.planning import load_planner_params
from lingp_mpc_ros.roles.fly_params import load_fly_params

PACKAGE = "lingp_mpc_ros"


def generate_launch_description() -> LaunchDescription:
    params = os.path.join(get_package_share_directory(PACKAGE), "params")
    fly = load_fly_params()
    swap_dz_m = load_planner_params().swap.dz_m  # the swap's default height difference
    graph = swap_graph(LaunchConfiguration("bag"), fly.lower_drone, fly.upper_drone, LaunchConfiguration("preset"),
                       LaunchConfiguration("seed"), LaunchConfiguration("dz"))
    nodes = [Node(package=PACKAGE, executable=spec.executable, name=spec.executable, namespace=spec.namespace or None,
                  parameters=[*(os.path.join(params, f) for f in spec.param_files), dict(spec.params)])
             for spec in graph.values()]
    return LaunchDescription([
        DeclareLaunchArgument("preset", default_value="realistic", description="downwash model: realistic | paper"),
        DeclareLaunchArgument("seed", default_value="0"),
        DeclareLaunchArgument("dz", default_value=str(swap_dz_m), description="height difference of the swap [m]"),
        DeclareLaunchArgument("bag", default_value="run.mcap", description="recorder output"),
        *nodes,
    ])
