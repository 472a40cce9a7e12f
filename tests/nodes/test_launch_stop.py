"""The graph as ``ros2 launch`` runs it ends cleanly after the mission: one process per node,
the mission exits 0, then a Ctrl-C in launch's terminal (SIGINT to every process) followed by
launch's own SIGINT 20 ms later. Every node exits 0 without a traceback or an abort and the bag
is complete.

The user's report (issue 19): after "mission done", that stop made the sim_bridge and a
controller die by the signal (exit -2) and the estimator abort (exit -6). Here, before the fix,
the linearizer, the PID controller or the sim_bridge aborted in each of 4 runs (exit -6,
"terminate called after throwing an instance of 'pybind11::error_already_set'"): a repeated
signal raised ``KeyboardInterrupt`` inside the EventsExecutor's C++ (nodes/common.py StopOnSignals).
"""

from __future__ import annotations

import signal
import time

from lingp_mpc_ros.bag import bag_info
from lingp_mpc_ros.graph import process_args, swarm_graph
from lingp_mpc_ros.params import params_dir
from tests.harness import wait_until

#: Gap between the terminal's SIGINT and launch's (s): the scenario's timing, not a wait for an outcome.
REPEAT_GAP_S = 0.02


def test_the_launched_graph_stops_cleanly_on_two_sigints_after_the_mission(ros_graph, tmp_path):
    bag = tmp_path / "run.mcap"
    # A short mission (one swap with nominal LinMPC: no GP to wait for). Each node named after its
    # executable, as the user's launch file did (launch_ros Node(name=...): a process-wide
    # `-r __node:=`); without it the old code aborted less often here (in 0 of 3 runs, against 4 of 4).
    graph = swarm_graph(str(bag), overrides={"mission": {"phases": ["swap:linmpc"], "refit_after_collect": False}})
    nodes = {role: ros_graph.start(exe, *args, "-r", f"__node:={exe}")
             for role, (exe, args) in process_args(graph, params_dir()).items()}
    mission = nodes.pop("mission")
    wait_until(lambda: not mission.running or any(not n.running for n in nodes.values()), 600.0,
               "the mission's end", poll_s=0.2)
    assert mission.popen.returncode == 0, mission.output()
    assert "mission done" in mission.output()
    for node in nodes.values():
        assert node.running, node.output()
        node.popen.send_signal(signal.SIGINT)
    time.sleep(REPEAT_GAP_S)
    for node in nodes.values():
        if node.running:
            node.popen.send_signal(signal.SIGINT)
    for role, node in nodes.items():
        code = node.popen.wait(timeout=60.0)
        output = node.output()
        assert code == 0, f"{role} exited with {code}:\n{output}"
        assert "Traceback" not in output and "terminate called" not in output, output
    info = bag_info(bag)
    assert info.complete and info.message_count > 0, info.problem
