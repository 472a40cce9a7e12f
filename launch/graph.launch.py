"""The lingp_mpc_ros node graph for a real ROS 2 install: ``ros2 launch lingp_mpc_ros graph.launch.py``.

The same nodes and parameters as ``lingp demo`` (lingp_mpc_ros/cli/cmd_demo.py), which is
what runs here, where ``ros2 launch`` is not available: recorder, sim_bridge (lockstep),
gp_force_estimator, linearizer, one mpc_controller per drone and the mission node, here one
process per node; ``lingp demo`` runs the bridge, the linearizer and the controllers in one
``node_container`` process (params/layout.yaml), which is faster on a small machine.
Arguments: preset (realistic|paper), seed, dz, bag (output .mcap path).
"""

import os

import yaml

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "lingp_mpc_ros"


def generate_launch_description() -> LaunchDescription:
    params = os.path.join(get_package_share_directory(PACKAGE), "params")
    nodes_yaml = os.path.join(params, "nodes.yaml")
    preset = LaunchConfiguration("preset")
    seed = LaunchConfiguration("seed")
    dz = LaunchConfiguration("dz")
    bag = LaunchConfiguration("bag")
    with open(os.path.join(params, "planner.yaml"), encoding="utf-8") as stream:  # the swap's default height difference
        swap_dz_m = yaml.safe_load(stream)["/planner"]["ros__parameters"]["swap"]["dz_m"]
    return LaunchDescription([
        DeclareLaunchArgument("preset", default_value="realistic", description="downwash model: realistic | paper"),
        DeclareLaunchArgument("seed", default_value="0"),
        DeclareLaunchArgument("dz", default_value=str(swap_dz_m), description="height difference of the swap [m]"),
        DeclareLaunchArgument("bag", default_value="run.mcap", description="recorder output"),
        Node(package=PACKAGE, executable="recorder", name="recorder",
             parameters=[{"output": bag, "use_sim_time": True}]),
        Node(package=PACKAGE, executable="sim_bridge", name="sim_bridge",
             parameters=[os.path.join(params, "bridge.yaml"),
                         {"downwash_preset": preset, "seed": seed, "lockstep_drones": ["cf1", "cf2"]}]),
        Node(package=PACKAGE, executable="gp_force_estimator", name="gp_force_estimator", parameters=[nodes_yaml]),
        Node(package=PACKAGE, executable="linearizer", name="linearizer", parameters=[nodes_yaml]),
        Node(package=PACKAGE, executable="mpc_controller", name="mpc_controller", namespace="cf1",
             parameters=[nodes_yaml, {"drone": "cf1", "neighbour": "cf2"}]),
        Node(package=PACKAGE, executable="mpc_controller", name="mpc_controller", namespace="cf2",
             parameters=[nodes_yaml, {"drone": "cf2", "neighbour": "", "controller": "pid"}]),
        Node(package=PACKAGE, executable="mission", name="mission", parameters=[nodes_yaml, {"swap.dz_m": dz}]),
    ])
