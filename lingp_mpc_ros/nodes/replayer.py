"""The ``replayer`` node: republish an MCAP bag with its original timing, and ``/clock``.

Messages are republished as recorded (CDR bytes). ``/clock`` carries each message's
log time, so nodes with ``use_sim_time`` run on the bag's clock; a ``/clock`` topic in
the bag is replayed as it is instead. ``/rosout`` and ``/parameter_events`` of the
recorded graph are not replayed unless asked for by ``topics``.

Parameters (defaults: params/nodes.yaml ``/replayer``)
------------------------------------------------------
bag : str
    The ``.mcap`` file.
rate : float
    Playback speed factor (2.0 = twice as fast).
topics : string[]
    Only these topics (all if empty).
loop : bool
    Start again at the end.
wait_for_subscribers_s : float
    Before the first message, wait up to this long until every topic has a subscriber
    (DDS matching takes ~0.5 s); 0 starts at once.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from typing import Callable, Iterator, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from lingp_mpc_ros.bag import BagMessage, bag_info, read_messages
from lingp_mpc_ros.errors import LingpError, ParameterError
from lingp_mpc_ros.nodes.common import INFRASTRUCTURE_TOPICS, StopOnSignals, declare_parameters, import_message_type

# Sleep until this close to a message's time, then busy-wait: on these VMs time.sleep
# overshoots by 0.2 ms typically and by up to ~8 ms at times (measured), while a busy-wait
# keeps the timing error below 0.2 ms. The cost is CPU time during dense playback.
_SPIN_MARGIN_S = 0.010


def _read_ahead(iterator: Iterator[BagMessage], depth: int = 10_000) -> Iterator[BagMessage]:
    """Decompress and parse the bag in a background thread, so that reading a chunk never
    delays a message past its publication time."""
    done = object()
    buffer: queue.Queue = queue.Queue(maxsize=depth)

    def fill() -> None:
        try:
            for item in iterator:
                buffer.put(item)
        finally:
            buffer.put(done)

    threading.Thread(target=fill, daemon=True, name="bag-reader").start()
    while (item := buffer.get()) is not done:
        yield item


def _sleep_until(deadline: float) -> None:
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            return
        if remaining > _SPIN_MARGIN_S:
            time.sleep(remaining - _SPIN_MARGIN_S)


class Replayer(Node):
    def __init__(self, bag: str | None = None, rate: float | None = None, topics: Sequence[str] | None = None,
                 loop: bool | None = None, wait_for_subscribers_s: float | None = None) -> None:
        super().__init__("replayer")
        # The arguments (None = params/nodes.yaml's) are defaults: -p still overrides them.
        p = declare_parameters(self, "nodes.yaml", "replayer",
                               {"bag": bag, "rate": rate, "topics": list(topics) if topics else None, "loop": loop,
                                "wait_for_subscribers_s": wait_for_subscribers_s})
        self.bag_path = p["bag"]
        self.rate = float(p["rate"])
        chosen = list(p["topics"])
        self.loop = bool(p["loop"])
        self.wait_for_subscribers_s = float(p["wait_for_subscribers_s"])
        if not self.bag_path:
            raise ParameterError("replayer: parameter bag='': expected the path of an .mcap file")
        if not self.wait_for_subscribers_s >= 0.0:
            raise ParameterError(f"replayer: parameter wait_for_subscribers_s={self.wait_for_subscribers_s!r}: "
                                 "expected a wait >= 0 s")
        if not self.rate > 0.0:
            raise ParameterError(f"replayer: parameter rate={self.rate!r}: expected a positive speed factor")
        info = bag_info(self.bag_path)
        if info.problem:
            self.get_logger().warning(f"{self.bag_path}: {info.problem}; replaying the {info.message_count} readable messages")
        requested = set(chosen) - {""}
        missing = requested - set(info.topics)
        if missing:
            raise ParameterError(f"replayer: topics {sorted(missing)} are not in {self.bag_path}; it has {sorted(info.topics)}")
        self.topics = requested or (set(info.topics) - INFRASTRUCTURE_TOPICS)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        self._topic_publishers = {
            topic: self.create_publisher(import_message_type(info.topics[topic].type_name), topic, qos)
            for topic in sorted(self.topics)
        }
        self._clock_from_bag = "/clock" in self.topics
        self._clock_pub = None if self._clock_from_bag else self.create_publisher(Clock, "/clock", 10)
        self.published = 0

    def _wait_for_subscribers(self, until: Callable[[], bool]) -> None:
        deadline = time.monotonic() + self.wait_for_subscribers_s
        while time.monotonic() < deadline and rclpy.ok() and not until():
            if all(pub.get_subscription_count() > 0 for pub in self._topic_publishers.values()):
                return
            time.sleep(0.01)

    def play(self, until: Callable[[], bool] = lambda: False) -> None:
        """Publish the bag once (or forever with ``loop``) at ``rate`` times real time, or until ``until()``."""
        self._wait_for_subscribers(until)
        # The reader thread must not hold the GIL for the default 5 ms at a time.
        sys.setswitchinterval(0.0005)
        while rclpy.ok() and not until():
            wall_start = bag_start_ns = None
            for message in _read_ahead(read_messages(self.bag_path, topics=self.topics)):
                if not rclpy.ok() or until():
                    return
                if bag_start_ns is None:
                    wall_start, bag_start_ns = time.monotonic(), message.log_time_ns
                _sleep_until(wall_start + (message.log_time_ns - bag_start_ns) * 1e-9 / self.rate)
                if self._clock_pub is not None:
                    stamp = Clock()
                    stamp.clock.sec, stamp.clock.nanosec = divmod(message.log_time_ns, 1_000_000_000)
                    self._clock_pub.publish(stamp)
                self._topic_publishers[message.topic].publish(message.data)
                self.published += 1
            if not self.loop:
                return


def replay(bag: str | None, rate: float | None = None, topics: Sequence[str] | None = None, loop: bool | None = None,
           args: Sequence[str] | None = None, wait_for_subscribers_s: float | None = None) -> int:
    """Replay ``bag`` in this process (used by ``lingp replay`` and the ``replayer`` executable); None = params/nodes.yaml's."""
    rclpy.init(args=list(args) if args is not None else None, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    with StopOnSignals() as stop:
        try:
            node = Replayer(bag=bag, rate=rate, topics=topics, loop=loop, wait_for_subscribers_s=wait_for_subscribers_s)
            with stop.interruptible():
                node.play(until=stop)
            node.get_logger().info(f"replayed {node.published} messages from {node.bag_path}")
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return 0


def main(args: list[str] | None = None) -> int:
    import sys

    try:
        return replay(bag=None, args=sys.argv if args is None else args)
    except LingpError as exc:
        print(f"replayer: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
