"""The interface package and the ros2-run layout: custom messages across processes, ament index lookup."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from tests.foundation import talker
from tests.foundation.msgcompare import assert_same_message

TALKER = Path(talker.__file__)
EXECUTABLES = ["sim_bridge", "gp_force_estimator", "linearizer", "mpc_controller", "bo_supervisor", "mission",
               "episode_runner", "recorder", "replayer", "lingp"]


def _seq(msg) -> int:
    return int(msg.header.frame_id.split("=")[1])


def test_custom_messages_cross_two_processes(ros_graph):
    from lingp_mpc_msgs.msg import LinearizedGP, MotorCommand

    ros_graph.start_script(TALKER, "--rate-hz", "50", "--duration-s", "60")
    ros_graph.probe.wait_for_topic("/test/lingp")
    for topic, msg_type, make in (("/test/lingp", LinearizedGP, talker.lingp), ("/test/motors", MotorCommand, talker.motor_command)):
        received = ros_graph.probe.collect(topic, msg_type, count=5)
        for msg in received:
            assert_same_message(make(_seq(msg)), msg, skip=frozenset({"header.stamp"}))


def test_ros2_run_finds_every_executable_through_the_ament_index(monkeypatch):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory
    from catkin_pkg.package import parse_package

    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    prefix = Path(get_package_prefix("lingp_mpc_ros"))
    assert prefix == Path(sys.prefix)
    for exe in EXECUTABLES:
        path = prefix / "lib" / "lingp_mpc_ros" / exe
        assert path.is_file() and path.stat().st_mode & 0o111, f"{path} missing or not executable"
    package = parse_package(Path(get_package_share_directory("lingp_mpc_ros")) / "package.xml")
    assert package.name == "lingp_mpc_ros" and package.package_format == 3
    run = subprocess.run([str(prefix / "lib" / "lingp_mpc_ros" / "lingp"), "--help"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and "replay" in run.stdout, run.stderr
    assert Path(get_package_share_directory("lingp_mpc_msgs"), "msg", "GPModel.msg").is_file()


def test_activation_puts_the_venv_on_the_ament_prefix_path_and_deactivation_restores_it():
    # What a real ros2cli does after `source .venv/bin/activate`: `ros2 pkg executables` lists the
    # executable files of <prefix>/lib/<pkg>/ for the prefix the ament index finds the package in.
    lookup = ("from pathlib import Path; from ament_index_python.packages import get_package_prefix as p; "
              "print(p('lingp_mpc_ros')); "
              "print(' '.join(sorted(f.name for f in (Path(p('lingp_mpc_ros')) / 'lib' / 'lingp_mpc_ros').iterdir())))")
    script = (f'source "{sys.prefix}/bin/activate"; echo "$AMENT_PREFIX_PATH"; python -c "{lookup}"; '
              'deactivate; echo "${AMENT_PREFIX_PATH-<unset>}"')
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "VIRTUAL_ENV")}
    for before, after in ((None, "<unset>"), ("/opt/ros/jazzy", "/opt/ros/jazzy")):
        run = subprocess.run(["bash", "-c", script], env=env if before is None else {**env, "AMENT_PREFIX_PATH": before},
                             capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        path, prefix, executables, restored = run.stdout.strip().splitlines()[-4:]
        assert path.split(":") == [sys.prefix] + ([before] if before else [])
        assert prefix == sys.prefix
        assert set(EXECUTABLES) <= set(executables.split()), executables
        assert restored == after
