"""The graph's crazyswarm2 interface on the wire: a plain rclpy node subscribes with Crazyswarm2's and
motion_capture_tracking's types and receives (issue #19).

Bridge (interface crazyswarm2, lockstep) and both drones' controllers, cf1 LinMPC, cf2 the
onboard PID, each holding a hover point latched by the test's probe; no model is needed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from crazyflie_interfaces.msg import FullState, Position
from lingp_mpc_msgs.msg import TrajectoryReference
from motion_capture_tracking_interfaces.msg import NamedPoseArray
from rclpy.qos import qos_profile_sensor_data

from lingp_mpc_ros.graph import controller_role, process_args, swarm_graph
from lingp_mpc_ros.interfaces import ReferenceTrack, fill_ros_message, trajectory_reference_msg
from lingp_mpc_ros.launcher import group_into_processes
from lingp_mpc_ros.nodes.common import LATCHED_QOS
from lingp_mpc_ros.params import load_yaml, params_dir

HOVER_M = {"cf1": (0.0, 0.0, 0.5), "cf2": (0.5, 0.0, 0.8)}
WIRE_TYPES = {
    "/poses": "motion_capture_tracking_interfaces/msg/NamedPoseArray",
    "/cf1/cmd_full_state": "crazyflie_interfaces/msg/FullState",
    "/cf2/cmd_position": "crazyflie_interfaces/msg/Position",
    "/cf1/pose": "geometry_msgs/msg/PoseStamped",
    "/cf1/odom": "nav_msgs/msg/Odometry",  # the controller's mocap-derived state, for the rest of the graph
}


def _hover_sim_config(tmp_path: Path) -> Path:
    data = load_yaml(params_dir() / "sim.yaml")
    for drone, p in HOVER_M.items():
        data["/sim_bridge"]["ros__parameters"]["drones"][drone]["start_position_m"] = list(p)
    path = tmp_path / "sim_hover.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_crazyswarm2_graph_speaks_crazyswarm2_types_and_flies(ros_graph, tmp_path):
    graph = swarm_graph(str(tmp_path / "unused.mcap"), interface="crazyswarm2", overrides={
        "sim_bridge": {"hover_start": True, "sim_config": str(_hover_sim_config(tmp_path))},
        controller_role("cf1"): {"controller": "linmpc"},
    })
    roles = ("sim_bridge", controller_role("cf1"), controller_role("cf2"))
    nodes = process_args({r: graph[r] for r in roles}, params_dir())
    procs = [ros_graph.start(exe, *args) for exe, args in group_into_processes(nodes, {}).values()]
    probe = ros_graph.probe
    refs = {d: probe.node.create_publisher(TrajectoryReference, f"/{d}/reference", LATCHED_QOS) for d in HOVER_M}
    for d, p in HOVER_M.items():
        track = ReferenceTrack.from_samples(0.0, 0.01, np.tile(np.concatenate([p, np.zeros(6)]), (2, 1)))
        refs[d].publish(fill_ros_message(TrajectoryReference(), trajectory_reference_msg(track)))

    poses = probe.collect("/poses", NamedPoseArray, 100, timeout_s=60.0, qos=qos_profile_sensor_data)
    full_states = probe.collect("/cf1/cmd_full_state", FullState, 50, timeout_s=30.0)
    positions = probe.collect("/cf2/cmd_position", Position, 20, timeout_s=30.0)
    types = probe.topic_types()
    for proc in procs:
        assert proc.running, proc.output()

    for topic, type_name in WIRE_TYPES.items():
        assert types.get(topic) == [type_name], (topic, types.get(topic))
    # Nothing of ours between the graph and the drones: no rotor commands, our setpoint type nowhere.
    assert "/cf1/cmd_motors" not in types and "/cf2/cmd_motors" not in types
    assert not any("PositionSetpoint" in t for ts in types.values() for t in ts)
    # /cfN/odom comes from the controllers alone (Crazyswarm2 publishes none by default).
    assert {i.node_name for i in probe.node.get_publishers_info_by_topic("/cf1/odom")} == {"mpc_controller"}

    # Lockstep over mocap frames: every command answers a frame, stamped with its capture time.
    frame_stamps = {round(_stamp(m), 6) for m in poses}
    answered = [round(_stamp(m), 6) for m in full_states]
    assert answered == sorted(answered) and len(set(answered)) == len(answered)
    assert all(s in frame_stamps for s in answered if s <= max(frame_stamps))
    # And it flies: each drone holds its point (2 cm: mocap noise 0.5 mm, hover start, no downwash
    # between points 0.5 m apart sideways), cf2's setpoint is its reference (yaw 0 degrees).
    last = {e.name: e.pose.position for e in poses[-1].poses}
    for d, p in HOVER_M.items():
        assert np.linalg.norm(np.array([last[d].x, last[d].y, last[d].z]) - p) < 0.02, (d, last[d])
    assert np.allclose([positions[-1].x, positions[-1].y, positions[-1].z, positions[-1].yaw], [*HOVER_M["cf2"], 0.0], atol=1e-6)
    fs = full_states[-1]
    assert abs(fs.pose.position.z - HOVER_M["cf1"][2]) < 0.02 and abs(fs.acc.z) < 0.5
