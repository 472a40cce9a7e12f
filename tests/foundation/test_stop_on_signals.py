"""Nodes stop cleanly on SIGINT/SIGTERM even while messages stream through their callbacks.

With rclpy's own signal handlers a node that publishes from its callbacks exited with a
traceback and code 1 on 13 of 40 SIGINTs under a flood ("publisher's context is invalid";
in CI, the bridge: "Unable to convert call argument '0' to Python object").
:class:`~lingp_mpc_ros.nodes.common.StopOnSignals` makes every stop finish the running callback
and run ``close()``. Eight stops under a 1 kHz stream: the old handlers pass all eight with a
probability of ~6 % (0.7 ** 8).

Every executable of the graph, as ``ros2 launch`` starts it, also exits 0 on one SIGINT, on
two within 20 ms (a Ctrl-C in launch's terminal reaches every process, then launch sends its
own), on SIGINTs until it has exited, and on SIGTERM, without a traceback or an abort.
Before, a repeated signal raised ``KeyboardInterrupt`` at once, which aborted the linearizer
and the PID controller of a flying swap graph stopped with two SIGINTs 20 ms apart ("terminate
called after throwing an instance of 'pybind11::error_already_set'", exit -6), and a SIGINT
during the interpreter's teardown killed the sim_bridge (exit -2): the user's report of
``ros2 launch`` (issue 19).
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest

from lingp_mpc_ros.bag import bag_info
from lingp_mpc_ros.nodes.common import INTERRUPTED_EXIT_CODE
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


#: Executable -> its arguments: every executable of lingp demo's graph (graph.swarm_graph),
#: with the parameters that make it start on its own.
EXECUTABLES = {
    "recorder": [],
    "sim_bridge": [],
    "gp_force_estimator": ["--ros-args", "-p", "drones:=['cf1','cf2']"],
    "linearizer": [],
    "mpc_controller": ["--ros-args", "-r", "__ns:=/cf1", "-p", "drone:=cf1"],
    "node_container": ["linearizer", "::", "mpc_controller", "--ros-args", "-r", "__ns:=/cf1", "-p", "drone:=cf1"],
    "mission": [],
}
#: The mission has a job: stopped before it ended, it says so (its exit code is the job's outcome).
EXPECTED_CODE = {"mission": INTERRUPTED_EXIT_CODE}
#: Gap between the two SIGINTs (s): a terminal's Ctrl-C, then launch's own SIGINT to every process.
REPEAT_GAP_S = 0.02


#: How a stop arrives: signals sent to every process, REPEAT_GAP_S apart; "repeatedly": SIGINT
#: every REPEAT_GAP_S until the process has exited (an impatient user; it also lands in the
#: close and in the interpreter's teardown).
STOP_PATTERNS = {"SIGINT": (signal.SIGINT,), "SIGINT-twice": (signal.SIGINT, signal.SIGINT), "SIGTERM": (signal.SIGTERM,),
         "SIGINT-repeatedly": "repeatedly"}
#: Most SIGINTs sent "repeatedly": 200 x 20 ms = 4 s, longer than any close here.
MAX_REPEATS = 200


def _send_until_exit(nodes) -> None:
    for _ in range(MAX_REPEATS):
        running = [n for n in nodes if n.running]
        if not running:
            return
        for node in running:
            node.popen.send_signal(signal.SIGINT)
        time.sleep(REPEAT_GAP_S)


@pytest.mark.parametrize("stop", list(STOP_PATTERNS))
def test_every_executable_of_the_graph_exits_cleanly_on_launch_s_signals(ros_graph, tmp_path, stop):
    args = {**EXECUTABLES, "recorder": ["--ros-args", "-p", f"output:={tmp_path / 'run.mcap'}"]}
    nodes = {exe: ros_graph.start(exe, *a) for exe, a in args.items()}
    for exe, node in nodes.items():
        wait_until(lambda: "ready: spinning" in node.output() or not node.running, 60.0, f"{exe}'s ready line")
        assert node.running, node.output()
    if STOP_PATTERNS[stop] == "repeatedly":
        _send_until_exit(list(nodes.values()))
    for i, sig in enumerate(() if STOP_PATTERNS[stop] == "repeatedly" else STOP_PATTERNS[stop]):
        if i:
            time.sleep(REPEAT_GAP_S)  # the scenario's timing, not a wait for an outcome
        for node in nodes.values():
            node.popen.send_signal(sig)
    for exe, node in nodes.items():
        code = node.popen.wait(timeout=30.0)
        output = node.output()
        assert code == EXPECTED_CODE.get(exe, 0), f"{exe} exited with {code}:\n{output}"
        assert "Traceback" not in output and "terminate called" not in output, output
    info = bag_info(tmp_path / "run.mcap")
    assert info.complete, info.problem  # the recorder closed its bag with its summary
