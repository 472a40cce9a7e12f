"""The sim_bridge node over ROS 2: topics and types, lockstep with timeouts, setpoint and
motor drones side by side, bad commands counted and warned, unknown drones warned."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from lingp_mpc_msgs.msg import MotorCommand, PositionSetpoint, VehicleStatus
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from lingp_mpc_ros.nodes.common import LOCKSTEP_QOS, WithMessageInfo
from lingp_mpc_ros.interfaces import (
    fill_ros_message, motor_command_msg, position_setpoint_msg, seconds_to_ns, stamp_from_header, state_from_odometry,
)
from sim_bridge.bridge_node import LOCKSTEP_POLL_S
from sim_bridge.config import load_sim_config
from tests.harness import PATIENCE_S

CONFIG = load_sim_config()
DT_S = CONFIG.control_dt_s
HOVER_U = {d.name: d.params.mass_kg * 9.81 / (4.0 * d.params.kf_n_per_radps2) for d in CONFIG.drones}


def start_bridge(ros_graph, *params: str):
    return ros_graph.start("sim_bridge", "--ros-args", "-p", "lockstep_timeout_s:=0.2", *[a for p in params for a in ("-p", p)])


def test_topics_types_and_lockstep_timeouts(ros_graph):
    bridge = start_bridge(ros_graph, "lockstep_drones:=['cf1']")
    probe = ros_graph.probe
    for topic, type_name in (("/clock", "rosgraph_msgs/msg/Clock"), ("/cf1/pose", "geometry_msgs/msg/PoseStamped"),
                             ("/cf1/odom", "nav_msgs/msg/Odometry"), ("/cf2/sim_status", "lingp_mpc_msgs/msg/VehicleStatus")):
        assert probe.wait_for_topic(topic) == [type_name]
    # Before cf1's first answer the bridge waits (deterministic start): sim time stays at 0.
    first = probe.collect("/cf1/odom", Odometry, count=1, qos=LOCKSTEP_QOS)[0]
    assert (first.header.stamp.sec, first.header.stamp.nanosec) == (0, 0)
    # cf1 answers tick 0 once and then falls silent: every later tick waits the 0.2 s timeout,
    # and the timeouts are counted and reported.
    pub = probe.node.create_publisher(MotorCommand, "/cf1/cmd_motors", LOCKSTEP_QOS)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, timeout_s=PATIENCE_S, what="the bridge to subscribe")
    pub.publish(fill_ros_message(MotorCommand(), motor_command_msg(0.0, "cf1", [HOVER_U["cf1"]] * 4)))
    statuses = probe.collect("/cf1/sim_status", VehicleStatus, count=4)
    assert statuses[-1].lockstep_timeouts >= 2
    assert "cf1: no command for tick" in bridge.output()


def test_lockstep_steps_once_per_answer_and_hover_holds(ros_graph):
    start_bridge(ros_graph, "lockstep_drones:=['cf1']", "lockstep_timeout_s:=30.0")
    node = ros_graph.probe.node
    qos = QoSProfile(depth=100)
    cmd_pub = node.create_publisher(MotorCommand, "/cf1/cmd_motors", LOCKSTEP_QOS)
    clocks: list[float] = []
    odoms: list[tuple[float, np.ndarray]] = []
    answered_ns: dict[int, int] = {}  # tick stamp (ns) -> wall time (ns) its answer was sent
    odom_sent_ns: dict[int, int] = {}  # tick stamp (ns) -> the bridge's publish time (ns) of its odometry
    status_sent_ns: dict[int, int] = {}  # tick stamp (ns) -> the bridge's publish time (ns) of its sim_status

    def answer(msg: Odometry, info: dict) -> None:
        t_s, x = state_from_odometry(msg)
        odoms.append((t_s, x))
        odom_sent_ns[seconds_to_ns(t_s)] = info["source_timestamp"]
        answered_ns[seconds_to_ns(t_s)] = time.time_ns()
        cmd_pub.publish(fill_ros_message(MotorCommand(), motor_command_msg(t_s, "cf1", [HOVER_U["cf1"]] * 4)))

    def note_status(msg: VehicleStatus, info: dict) -> None:
        status_sent_ns[seconds_to_ns(stamp_from_header(msg))] = info["source_timestamp"]

    node.create_subscription(Odometry, "/cf1/odom", WithMessageInfo(answer), LOCKSTEP_QOS)
    node.create_subscription(VehicleStatus, "/cf1/sim_status", WithMessageInfo(note_status), LOCKSTEP_QOS)
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec + m.clock.nanosec * 1e-9), qos)
    ros_graph.probe.spin_until(lambda: len(odoms) >= 300, timeout_s=60, what="300 lockstep ticks")
    ticks = np.array(clocks)
    steps = np.diff(ticks[ticks > 0])
    # Sim time advances by exactly one control period per step, never more (nobody timed out).
    np.testing.assert_allclose(steps, DT_S, rtol=0, atol=1e-9)
    # Each answer is used for exactly one tick: odometry stamps are consecutive control periods.
    stamps = np.array([t for t, _ in odoms])
    np.testing.assert_allclose(np.diff(stamps), DT_S, rtol=0, atol=1e-9)
    # Every answered tick's status went out, after the answer (the bridge sends it when it steps
    # on: the controllers answer first), or when this slow answer had kept the tick waiting for
    # the bridge's poll period since the odometry went out (it was sent 0.1 ms after the
    # odometry before). All times are this host's system clock.
    ros_graph.probe.spin_until(lambda: set(answered_ns) <= set(status_sent_ns), timeout_s=PATIENCE_S,
                               what="the status of every answered tick")
    late = [k for k in answered_ns if k > 0 and status_sent_ns[k] < answered_ns[k]
            and status_sent_ns[k] - odom_sent_ns[k] < LOCKSTEP_POLL_S * 1e9]
    assert late == []
    # Nominal hover thrust from the ground: ground effect lifts the drone, and it climbs (as the
    # simulator's own hover test shows in the air, without effects, it would hold); it must climb.
    assert odoms[-1][1][2] > odoms[0][1][2] and all(np.all(np.isfinite(x)) for _, x in odoms)


def test_setpoint_drone_flies_while_motor_commands_are_sanitized(ros_graph):
    bridge = start_bridge(ros_graph, "lockstep_drones:=['']")
    node = ros_graph.probe.node
    qos = QoSProfile(depth=100)
    setpoint = node.create_publisher(PositionSetpoint, "/cf2/cmd_position", LOCKSTEP_QOS)
    motors = node.create_publisher(MotorCommand, "/cf1/cmd_motors", LOCKSTEP_QOS)
    ghost = node.create_publisher(MotorCommand, "/cf9/cmd_motors", qos)
    latest: dict[str, np.ndarray] = {}
    status: dict[str, VehicleStatus] = {}
    node.create_subscription(Odometry, "/cf2/odom", lambda m: latest.__setitem__("cf2", state_from_odometry(m)[1]), qos)
    node.create_subscription(Odometry, "/cf1/odom", lambda m: latest.__setitem__("cf1", state_from_odometry(m)[1]), qos)
    node.create_subscription(VehicleStatus, "/cf1/sim_status", lambda m: status.__setitem__("cf1", m), qos)
    target = np.array([0.5, 0.0, 0.6])

    def send() -> bool:
        setpoint.publish(fill_ros_message(PositionSetpoint(), position_setpoint_msg(0.0, target)))
        bad = MotorCommand()
        bad.omega_sq_rad2_s2 = [math.nan, 1.0, -5.0, 1e12]
        motors.publish(bad)
        ghost.publish(MotorCommand())
        x = latest.get("cf2")
        return x is not None and np.linalg.norm(x[0:3] - target) < 0.05

    ros_graph.probe.spin_until(send, timeout_s=90, what="cf2 within 5 cm of its setpoint")
    ros_graph.probe.spin_until(lambda: "cf1" in status and "non_finite" in status["cf1"].bad_command_reasons,
                               timeout_s=PATIENCE_S, what="non_finite counted for cf1")
    assert np.all(np.isfinite(latest["cf1"]))
    log = bridge.output()
    assert "cf1: bad motor command non_finite" in log
    ros_graph.probe.spin_until(lambda: "cf9" in bridge.output(), timeout_s=PATIENCE_S, what="a warning about cf9")


def test_realtime_mode_paces_sim_time_by_the_wall_clock(ros_graph):
    import time

    start_bridge(ros_graph, "mode:=realtime", "real_time_factor:=2.0")
    probe = ros_graph.probe
    probe.wait_for_topic("/clock")
    wall0 = time.monotonic()
    clocks = probe.collect("/clock", Clock, count=100)  # volatile: no latched backlog
    wall_s = time.monotonic() - wall0
    t = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks]
    # Nobody answers, yet time moves one control period per message (no lockstep), and never
    # faster than 2x the wall clock (one period of slack for where the window starts).
    np.testing.assert_allclose(np.diff(t), DT_S, atol=1e-9)
    assert t[-1] - t[0] <= 2.0 * wall_s + DT_S


def test_realtime_mode_steps_on_a_timer_of_one_period_over_the_factor(ros_graph):
    # The lower side of the pacing, without a wall-clock bound a busy machine could miss: the
    # bridge steps on a timer whose period is the control period divided by real_time_factor.
    import rclpy

    from sim_bridge.bridge_node import SimBridge

    rclpy.init(domain_id=ros_graph.domain_id)  # the test's own domain, in this process
    try:
        node = SimBridge(cli_args=["--ros-args", "-p", "mode:=realtime", "-p", "real_time_factor:=2.0"])
        periods_s = sorted(timer.timer_period_ns * 1e-9 for timer in node.timers)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert periods_s[0] == pytest.approx(DT_S / 2.0, rel=1e-9), periods_s
