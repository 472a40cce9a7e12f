"""The ``recorder`` node: every topic of the graph to one MCAP file.

Topics are discovered on a timer, so topics that appear after start-up are recorded
too. Messages are stored as received (CDR bytes, no deserialization), with the node's clock
as log time and the publisher's source timestamp as publish time. The open chunk
is closed and handed to the OS every ``flush_period_s``: a SIGKILLed recorder loses at
most that much; SIGINT/SIGTERM first store what has already been delivered (up to
``DRAIN_ON_STOP_S``), then close the file with its summary.

Parameters (defaults: params/nodes.yaml ``/recorder``)
------------------------------------------------------
output : str
    Output ``.mcap`` path; default ``runs/<UTC timestamp>/run.mcap``.
exclude : string[]
    Topics not to record.
discovery_period_s : float
    How often the graph is searched for new topics [s].
flush_period_s : float
    Longest time a received message stays only in memory [s].
callback_batch_period_s : float, niceness : int
    The recorder is off the lockstep's critical path: it wakes at most every
    ``callback_batch_period_s`` [s] and stores all that arrived, at ``niceness`` (see
    :class:`~lingp_mpc_ros.nodes.common.BackgroundSettings`).
"""

from __future__ import annotations

import sys
import time
from datetime import datetime, timezone
from functools import partial

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from lingp_mpc_ros.bag import BagWriter
from lingp_mpc_ros.nodes.common import (
    WithMessageInfo, background_settings, declare_parameters, import_message_type, qos_matching_publishers, run_node,
)
from lingp_mpc_ros.errors import ParameterError


def default_output_path() -> str:
    return f"runs/{datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')}/run.mcap"


class Recorder(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        p = declare_parameters(self, "nodes.yaml", "recorder")
        output = p["output"] or default_output_path()
        self._exclude = set(p["exclude"]) - {""}
        discovery_period_s = float(p["discovery_period_s"])
        flush_period_s = float(p["flush_period_s"])
        self.background = background_settings(p)
        for name, value in (("discovery_period_s", discovery_period_s), ("flush_period_s", flush_period_s)):
            if not value > 0.0:
                raise ParameterError(f"recorder: parameter {name}={value!r}: expected a positive number of seconds")
        self._bag = BagWriter(output)
        self._recorded: dict[str, object] = {}
        self.messages_handled = 0  # what nodes.common.drain watches on stop
        self._wall_start = time.monotonic()
        self.get_logger().info(f"recording every topic to {self._bag.path}")
        self._discover()
        # Wall-clock timers: under use_sim_time the node clock stands still until /clock moves,
        # and a lockstep simulation may wait for the recorder before it moves.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(discovery_period_s, self._discover, clock=steady)
        self.create_timer(flush_period_s, self._bag.flush, clock=steady)

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._exclude:
                continue
            if not self.get_publishers_info_by_topic(topic):
                continue  # known only from subscribers: wait for a publisher, whose QoS we match
            type_name = types[0]
            try:
                msg_type = import_message_type(type_name)
            except Exception as exc:  # an unknown type must not stop the recording of the others
                self.get_logger().warning(f"not recording {topic}: {exc}")
                self._recorded[topic] = None
                continue
            self._bag.add_channel(topic, type_name)
            self._recorded[topic] = self.create_subscription(
                msg_type, topic, WithMessageInfo(partial(self._on_message, topic, type_name)), qos_matching_publishers(self, topic), raw=True
            )
            self.get_logger().debug(f"recording {topic} [{type_name}]")

    def _on_message(self, topic: str, type_name: str, data: bytes, info: dict) -> None:
        # log time: the node's clock (sim time under use_sim_time); publish time: the
        # publisher's own wall-clock stamp, free of this process's scheduling delays.
        self._bag.write(topic, type_name, data, self.get_clock().now().nanoseconds, info.get("source_timestamp"))
        self.messages_handled += 1

    def close(self) -> None:
        self._bag.close()
        # The context may already be shut down (SIGINT), so the ROS logger cannot be used here.
        print(f"[recorder] closed {self._bag.path} ({self._bag.message_count} messages)", file=sys.stderr)


#: On SIGINT/SIGTERM, how long the recorder may still store what was already delivered to it.
DRAIN_ON_STOP_S = 5.0


def main(args: list[str] | None = None) -> int:
    return run_node(Recorder, args, drain_on_stop_s=DRAIN_ON_STOP_S)


if __name__ == "__main__":
    raise SystemExit(main())
