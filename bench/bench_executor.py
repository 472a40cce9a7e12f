"""Benchmark: CPU per message of rclpy's SingleThreadedExecutor vs the nodes' EventsExecutor (#6, #17).

A ping-pong between two processes on this host: this process publishes an Odometry, a child
process (the "ponger", a node like the graph's: parameter services, QoS event handlers)
answers each one with a MotorCommand. Both executors run in the same invocation, the stock
one first, so the ratio is what counts. Reported per executor: the ponger's CPU time per
message (from /proc, user + system) and the round-trip time. (Until #17 a third executor of
ours, LeanExecutor, had a "lean" line here; the nodes now run on "events".)

    .venv/bin/python bench/bench_executor.py [--messages 2000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

EXECUTORS = ("stock", "events")


def pong(executor_name: str) -> None:
    import rclpy
    from lingp_mpc_msgs.msg import MotorCommand
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor

    from lingp_mpc_ros.nodes.common import LOCKSTEP_QOS, make_executor, spin_for

    rclpy.init()
    node = rclpy.create_node("bench_ponger")
    publisher = node.create_publisher(MotorCommand, "/bench/pong", LOCKSTEP_QOS)

    def on_ping(msg: Odometry) -> None:
        answer = MotorCommand()
        answer.header.stamp = msg.header.stamp
        publisher.publish(answer)

    node.create_subscription(Odometry, "/bench/ping", on_ping, LOCKSTEP_QOS)
    node.create_timer(0.05, lambda: None)  # like the controller's wait timer
    executor = make_executor() if executor_name == "events" else SingleThreadedExecutor()
    executor.add_node(node)
    try:
        if executor_name == "events":
            while rclpy.ok():  # as the nodes spin it (nodes.common.spin_until)
                spin_for(executor, 0.1)
        else:
            executor.spin()
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def ping(executor_name: str, n_messages: int) -> tuple[float, np.ndarray]:
    """(ponger CPU s per message, round-trip times in ms) for one executor."""
    import rclpy
    from lingp_mpc_msgs.msg import MotorCommand
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor

    from lingp_mpc_ros.nodes.common import LOCKSTEP_QOS

    child = subprocess.Popen([sys.executable, __file__, "--pong", executor_name])
    node = rclpy.create_node("bench_pinger")
    answered = []
    node.create_subscription(MotorCommand, "/bench/pong", lambda m: answered.append(m.header.stamp.sec), LOCKSTEP_QOS)
    publisher = node.create_publisher(Odometry, "/bench/ping", LOCKSTEP_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while publisher.get_subscription_count() == 0 or node.count_publishers("/bench/pong") == 0:
            executor.spin_once(timeout_sec=0.05)
        round_trip_ms = []
        warmup = 200
        for k in range(warmup + n_messages):
            if k == warmup:
                cpu_start = cpu_s(child.pid)
            msg = Odometry()
            msg.header.stamp.sec = k
            start = time.perf_counter()
            publisher.publish(msg)
            while not answered or answered[-1] != k:
                executor.spin_once(timeout_sec=1.0)
            round_trip_ms.append((time.perf_counter() - start) * 1e3)
        cpu_per_message_s = (cpu_s(child.pid) - cpu_start) / n_messages
    finally:
        child.terminate()
        child.wait(timeout=10)
        executor.shutdown()
        node.destroy_node()
    return cpu_per_message_s, np.array(round_trip_ms[warmup:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=2000)
    parser.add_argument("--pong", choices=EXECUTORS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.pong:
        pong(args.pong)
        return
    import rclpy

    rclpy.init()
    try:
        results = {name: ping(name, args.messages) for name in EXECUTORS}
    finally:
        rclpy.try_shutdown()
    for name, (cpu, rtt) in results.items():
        print(f"{name:5s}: ponger CPU {cpu * 1e3:.3f} ms per message; round trip median {np.median(rtt):.3f} ms, "
              f"p95 {np.percentile(rtt, 95):.3f} ms ({rtt.size} messages)")
    for name in EXECUTORS[1:]:
        ratio = results["stock"][0] / results[name][0]
        speed = np.median(results["stock"][1]) / np.median(results[name][1])
        print(f"{name} / stock: {ratio:.2f}x less CPU per message, round trip {speed:.2f}x faster")


if __name__ == "__main__":
    main()
