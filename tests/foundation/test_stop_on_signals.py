"""Nodes stop cleanly on SIGINT/SIGTERM even while messages stream through their callbacks.

With rclpy's own signal handlers a node that publishes from its callbacks exited with a
traceback and code 1 on 13 of 40 SIGINTs under a flood ("publisher's context is invalid";
in CI, the bridge: "Unable to convert call argument '0' to Python object").
:class:`~lingp_mpc_ros.nodes.common.StopOnSignals` makes every stop finish the running callback
and run ``close()``. Eight stops under a 1 kHz stream: the old handlers pass all eight with a
probability of ~6 % (0.7 ** 8).
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest

from tests.harness import PATIENCE_S, wait_until

HERE = Path(__file__).parent
STOPS = 8


def start_echo(ros_graph, *flags: str):
    node = ros_graph.start_script(HERE / "echo_node.py", *flags)
    wait_until(lambda: "echoing" in node.output() or not node.running, PATIENCE_S, "the echo node's first message")
    assert node.running, node.output()
    return node


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_node_publishing_from_its_callbacks_stops_cleanly_under_a_stream(ros_graph, sig):
    talker = ros_graph.start_script(HERE / "talker.py", "--rate-hz", "1000", "--duration-s", "600")
    for _ in range(STOPS if sig == signal.SIGINT else 2):
        echo = start_echo(ros_graph)
        time.sleep(0.3)  # mid-stream: ~300 messages echoed, more arriving
        code = echo.stop(sig)
        assert code == 0, echo.output()
        assert "closed after" in echo.output(), echo.output()
    talker.stop()


def test_a_second_signal_stops_a_node_stuck_in_a_callback(ros_graph):
    talker = ros_graph.start_script(HERE / "talker.py", "--rate-hz", "100", "--duration-s", "600")
    echo = start_echo(ros_graph, "--stall")
    echo.popen.send_signal(signal.SIGINT)
    time.sleep(0.5)
    assert echo.running, "the first SIGINT must wait for the running callback"
    assert echo.stop() == 0, echo.output()
    assert "closed after 1" in echo.output(), echo.output()
    talker.stop()


def test_a_second_signal_while_closing_lets_close_finish(ros_graph):
    # Once the spin has ended, the nodes drain and close (the recorder writes its bag's summary):
    # a repeated Ctrl-C must not cut that short.
    talker = ros_graph.start_script(HERE / "talker.py", "--rate-hz", "100", "--duration-s", "600")
    echo = start_echo(ros_graph, "--slow-close")
    echo.popen.send_signal(signal.SIGINT)
    wait_until(lambda: "closing" in echo.output() or not echo.running, 10.0, "the echo node's close()")
    assert echo.stop() == 0, echo.output()
    assert "closed after" in echo.output() and "Traceback" not in echo.output(), echo.output()
    talker.stop()
