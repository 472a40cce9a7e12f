"""The recorder node: complete bags readable by an independent reader, clean close on
SIGINT/SIGTERM, and recovery of everything but the last ~flush period after SIGKILL."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lingp_mpc_ros.bag import BagInfo, bag_info, read_messages
from tests.foundation import talker
from tests.foundation.msgcompare import assert_same_message
from tests.harness import wait_until

TALKER = Path(talker.__file__)
EXPECTED = {"/test/motors": talker.motor_command, "/test/lingp": talker.lingp, "/test/pose": talker.pose}
FLUSH_PERIOD_S = 0.5


def read_with_rosbags(path: Path) -> dict[str, list]:
    """Every message of the bag, deserialized by rosbags (which shares no code with our writer)."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([path]) as reader:
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    return out


def seq_of(msg) -> int:
    text = msg.header.frame_id if hasattr(msg, "header") else msg.data
    return int(text.split("=")[1])


def record_talker(ros_graph, bag: Path, duration_s: float):
    recorder = ros_graph.start("recorder", "--ros-args", "-p", f"output:={bag}", "-p", f"flush_period_s:={FLUSH_PERIOD_S}")
    source = ros_graph.start_script(
        TALKER, "--rate-hz", "100", "--duration-s", str(duration_s), "--late-after-s", "0.5", "--wait-for-subscribers-s", "30"
    )
    return recorder, source


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_recorded_bag_reads_back_field_for_field_with_rosbags(ros_graph, tmp_path, stop_signal):
    bag = tmp_path / "rec.mcap"
    recorder, source = record_talker(ros_graph, bag, duration_s=1.5)
    source.popen.wait(timeout=90)
    assert recorder.stop(stop_signal) == 0, recorder.output()

    info = bag_info(bag)
    assert info.complete and not info.problem
    assert info.topics["/test/lingp"].type_name == "lingp_mpc_msgs/msg/LinearizedGP"
    messages = read_with_rosbags(bag)
    for topic, make in EXPECTED.items():
        received = messages[topic]
        seqs = [seq_of(m) for m in received]
        # The talker waited for the recorder's subscription: nothing may be missing.
        assert seqs == list(range(len(seqs))) and len(seqs) >= 140, f"{topic}: {seqs[:5]}..{seqs[-5:]}"
        for msg in received:
            assert_same_message(make(seq_of(msg)), msg, skip=frozenset({"header.stamp"}))
    # /test/late appeared 0.5 s after the recorder started; it must be recorded, without gaps.
    late = [seq_of(m) for m in messages["/test/late"]]
    assert late and late == list(range(late[0], late[0] + len(late)))


def test_sigkill_loses_at_most_the_last_flush_period(ros_graph, tmp_path):
    bag = tmp_path / "killed.mcap"
    recorder, source = record_talker(ros_graph, bag, duration_s=60.0)

    def recorded_pose_count() -> int:
        try:
            return sum(1 for _ in read_messages(bag, topics=["/test/pose"]))
        except Exception:
            return 0

    wait_until(lambda: recorded_pose_count() >= 150, timeout_s=60, what="1.5 s of data on disk", poll_s=0.1)
    killed_at_ns = time.time_ns()
    recorder.kill()

    info = BagInfo(path=bag)
    recovered = [m for m in read_messages(bag, info=info) if m.topic == "/test/pose"]
    assert not info.complete
    from rclpy.serialization import deserialize_message
    from geometry_msgs.msg import PoseStamped

    poses = [deserialize_message(m.data, PoseStamped) for m in recovered]
    seqs = [seq_of(p) for p in poses]
    assert seqs == list(range(len(seqs)))
    last = poses[-1].header.stamp
    lost_s = (killed_at_ns - (last.sec * 1_000_000_000 + last.nanosec)) * 1e-9
    # One flush period plus scheduling slack; the issue allows ~1 s.
    assert lost_s <= 1.0, f"{lost_s:.3f} s of data lost"

    info_run = ros_graph.run("lingp", "bag", "info", str(bag))
    assert info_run.returncode != 0
    assert len(info_run.stderr.strip().splitlines()) == 1 and "Traceback" not in info_run.stderr

    fixed = tmp_path / "fixed.mcap"
    assert ros_graph.run("lingp", "bag", "recover", str(bag), str(fixed)).returncode == 0
    assert bag_info(fixed).complete
    assert [seq_of(m) for m in read_with_rosbags(fixed)["/test/pose"]] == seqs


def _complete_bag(path: Path) -> Path:
    from lingp_mpc_ros.bag import BagWriter
    from rclpy.serialization import serialize_message

    with BagWriter(path, chunk_size_bytes=2048) as writer:
        for seq in range(400):
            writer.write("/test/pose", "geometry_msgs/msg/PoseStamped", serialize_message(talker.pose(seq)), 10_000_000 * seq)
    return path


@pytest.mark.parametrize("kind", ["empty", "not_mcap", "truncated", "directory", "missing"])
def test_bag_info_rejects_bad_files_with_one_line(tmp_path, kind):
    if kind == "empty":
        target = tmp_path / "empty.mcap"
        target.write_bytes(b"")
    elif kind == "not_mcap":
        target = tmp_path / "notes.mcap"
        target.write_text("this is a text file\n" * 10)
    elif kind == "truncated":
        whole = _complete_bag(tmp_path / "whole.mcap").read_bytes()
        target = tmp_path / "cut.mcap"
        target.write_bytes(whole[: len(whole) * 6 // 10])
    elif kind == "directory":
        target = tmp_path
    else:
        target = tmp_path / "nothing_here.mcap"
    run = subprocess.run([sys.executable, "-m", "lingp_mpc_ros.cli", "bag", "info", str(target)], capture_output=True, text=True, timeout=60)
    assert run.returncode != 0
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr, run.stderr
    assert str(target.name) in lines[0]


def test_bag_info_reports_topics_counts_and_duration(tmp_path):
    bag = _complete_bag(tmp_path / "ok.mcap")
    run = subprocess.run([sys.executable, "-m", "lingp_mpc_ros.cli", "bag", "info", str(bag)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert "/test/pose" in run.stdout and "400" in run.stdout and "geometry_msgs/msg/PoseStamped" in run.stdout
    assert "3.990 s" in run.stdout  # 399 intervals of 10 ms


@pytest.mark.parametrize("param, value", [("niceness", "40"), ("callback_batch_period_s", "-1.0")])
def test_bad_background_settings_are_named(ros_graph, tmp_path, param, value):
    run = ros_graph.run("recorder", "--ros-args", "-p", f"output:={tmp_path / 'x.mcap'}", "-p", f"{param}:={value}")
    assert run.returncode == 2
    assert f"parameter {param}={value}" in run.stderr, run.stderr
