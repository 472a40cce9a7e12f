"""``lingp demo`` on Ctrl-C: every process of the graph stops and the bag is closed, with every topic Foxglove's layout reads."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys

import pytest

from lingp_mpc_ros.bag import bag_info
from lingp_mpc_ros.graph import process_args, swarm_graph
from lingp_mpc_ros.launcher import group_into_processes, process_layout
from lingp_mpc_ros.params import params_dir
from tests.foundation.foxglove_layout import assert_layout_fits_bag
from tests.harness import PATIENCE_S, ros_env, next_domain_id, wait_until

pytestmark = pytest.mark.node  # starts ROS 2 processes (or DDS participants) without ros_graph


def _children_alive(pids: list[int]) -> list[int]:
    alive = []
    for pid in pids:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        alive.append(pid)
    return alive


def _descendants(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-eo", "pid=,ppid="], capture_output=True, text=True).stdout.split()
    pairs = list(zip(map(int, out[0::2]), map(int, out[1::2])))
    found, frontier = [], [pid]
    while frontier:
        parent = frontier.pop()
        kids = [p for p, pp in pairs if pp == parent]
        found += kids
        frontier += kids
    return found


def test_ctrl_c_stops_the_whole_graph_and_closes_the_bag_foxglove_can_show(tmp_path):
    # A copy of params/ whose collection sweeps take 20x as long: Ctrl-C lands mid-flight however
    # late a loaded machine notices that the mission flies (once the 40 s demo ended first).
    params = tmp_path / "params"
    shutil.copytree(params_dir(), params)
    fly_yaml = params / "fly.yaml"
    fly_yaml.write_text(fly_yaml.read_text().replace("sweep_time_s: 3.0", "sweep_time_s: 60.0", 1))
    assert "sweep_time_s: 60.0" in fly_yaml.read_text()
    runs = tmp_path / "runs"
    env = {**ros_env(next_domain_id()), "LINGP_PARAMS_DIR": str(params)}
    demo = subprocess.Popen([sys.executable, "-m", "lingp_mpc_ros.cli", "demo", "--out", str(runs)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # Wait until the mission flies (its first phase is logged), then press Ctrl-C.
        def flying() -> bool:
            logs = list(runs.glob("*/logs/mission.log"))
            return bool(logs) and "phase 0:collect" in logs[0].read_text(errors="replace")

        wait_until(flying, timeout_s=120, what="the mission's first phase", poll_s=0.2)
        children = _descendants(demo.pid)
        # recorder, bridge, estimator, linearizer, 2 controllers, mission; a container of params/layout.yaml hosts several
        n_processes = len(group_into_processes(process_args(swarm_graph("run.mcap"), params_dir()), process_layout()))
        assert len(children) >= n_processes, children
        assert demo.poll() is None, "the demo ended before the test pressed Ctrl-C"
        # The graph flies the copy: the logged collection phase ends after its long sweeps (> 5 x 60 s).
        phase = re.search(r"phase 0:collect with \w+: t = [\d.]+ \.\. ([\d.]+) s",
                          next(runs.glob("*/logs/mission.log")).read_text(errors="replace"))
        assert phase and float(phase.group(1)) > 300.0, phase
        demo.send_signal(signal.SIGINT)
        output, _ = demo.communicate(timeout=PATIENCE_S)
    finally:
        if demo.poll() is None:
            demo.kill()
    assert demo.returncode == 130, output
    # Its progress: the first of the mission's 5 events (3 phases, the refit, the end), a line as stdout is a pipe.
    assert re.search(r"^lingp demo \[1/5\] phase 0:collect with linmpc: t = ", output, re.MULTILINE), output
    wait_until(lambda: not _children_alive(children), timeout_s=PATIENCE_S, what="every node process to exit")
    bag = next(runs.glob("*/run.mcap"))
    info = bag_info(bag)
    assert info.complete and info.message_count > 0, info.problem
    # The recorder opens a channel for every topic it discovers, so a flying graph's topics are all there.
    assert_layout_fits_bag({topic: t.type_name for topic, t in info.topics.items()})
