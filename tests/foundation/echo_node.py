"""Test node run by :func:`lingp_mpc_ros.nodes.common.run_node`: republishes every /test/motors
message on /test/echo from inside its callback, the pattern of the bridge and the controllers.

    python echo_node.py [--stall] [--slow-close]

Prints "echoing" at its first message and "closed after <n>" from ``close()``. ``--stall``
sleeps forever in the first callback instead (a node stuck in a callback); ``--slow-close``
prints "closing" and takes 1 s to close (a recorder writing its summary).
"""

import sys
import time

from lingp_mpc_msgs.msg import MotorCommand
from rclpy.node import Node
from rclpy.qos import QoSProfile

from lingp_mpc_ros.nodes.common import run_node

STALL = "--stall" in sys.argv
SLOW_CLOSE = "--slow-close" in sys.argv


class EchoNode(Node):
    def __init__(self) -> None:
        super().__init__("echo")
        self.count = 0
        self._pub = self.create_publisher(MotorCommand, "/test/echo", QoSProfile(depth=1000))
        self.create_subscription(MotorCommand, "/test/motors", self._on_motors, QoSProfile(depth=1000))

    def _on_motors(self, msg: MotorCommand) -> None:
        if self.count == 0:
            print("echoing", flush=True)
        self.count += 1
        while STALL:
            time.sleep(1.0)
        self._pub.publish(msg)

    def close(self) -> None:
        if SLOW_CLOSE:
            print("closing", flush=True)
            time.sleep(1.0)
        print(f"closed after {self.count}", flush=True)


if __name__ == "__main__":
    sys.exit(run_node(EchoNode, [a for a in sys.argv if a not in ("--stall", "--slow-close")]))
