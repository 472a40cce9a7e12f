"""Replay -> record round trip: every message comes back, at its original relative time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lingp_mpc_ros.bag import BagWriter, bag_info, read_messages
from tests.foundation import talker

# End to end (replayer -> DDS -> recorder), the timing error after removing the constant start
# offset. The bounds are about correctness, not speed: a replayer that ignored the log times
# (everything at once, or at a wrong rate) has a median error of ~0.5 s on this 2 s bag, while a
# loaded 2-core VM stalls a correct one by milliseconds (median 5.5-6.3 ms measured at load 13,
# ~0.1 ms idle). A single stall of the machine delays the messages behind it: 284 ms was measured
# at load 14 (five other jobs on the 2 cores), so the worst message may be late by up to
# WORST_TOLERANCE_S = 30 % of the bag, while a replayer dumping the bag at once is off by ~50 %.
# The schedule itself is checked exactly with a fake clock below, and the achieved precision on a
# given machine is measured by bench/bench_replay.py.
MEDIAN_TOLERANCE_S = 25e-3
WORST_TOLERANCE_S = 0.6
# The recorder subscribes to each topic when it discovers it: the replayer waits for it, however
# long a busy machine takes to start the recorder (the default wait is 3 s).
WAIT_FOR_SUBSCRIBERS_S = 120.0


def make_bag(path: Path, seed: int = 0) -> list[tuple[str, int, bytes]]:
    """Three topics at ~50 Hz for 2 s with jittered log times; returns (topic, log_time_ns, data)."""
    from rclpy.serialization import serialize_message

    rng = np.random.default_rng(seed)
    written = []
    t_ns = 1_000_000_000
    with BagWriter(path) as bag:
        for seq in range(100):
            t_ns += int(rng.uniform(5e6, 15e6))
            for offset_ns, (topic, type_name, make) in enumerate(
                (
                    ("/cf1/cmd_motors", "lingp_mpc_msgs/msg/MotorCommand", talker.motor_command),
                    ("/cf1/lingp", "lingp_mpc_msgs/msg/LinearizedGP", talker.lingp),
                    ("/cf1/pose", "geometry_msgs/msg/PoseStamped", talker.pose),
                )
            ):
                data = serialize_message(make(seq))
                bag.write(topic, type_name, data, t_ns + offset_ns * 1_000_000)
                written.append((topic, t_ns + offset_ns * 1_000_000, data))
    return written


def test_replay_then_record_keeps_every_message_and_its_timing(ros_graph, tmp_path):
    original = make_bag(tmp_path / "original.mcap")
    copy = tmp_path / "copy.mcap"
    recorder = ros_graph.start("recorder", "--ros-args", "-p", f"output:={copy}", "-p", "exclude:=['/clock','/rosout','/parameter_events']")
    replay = ros_graph.run("lingp", "replay", str(tmp_path / "original.mcap"), "--wait-for-subscribers",
                           str(WAIT_FOR_SUBSCRIBERS_S), timeout_s=WAIT_FOR_SUBSCRIBERS_S + 60)
    assert replay.returncode == 0, replay.stderr
    assert recorder.stop() == 0, recorder.output()

    assert set(bag_info(copy).topics) == {"/cf1/cmd_motors", "/cf1/lingp", "/cf1/pose"}
    # publish_time is the replayer's own stamp at publication: it measures the replay
    # timing without the recorder's scheduling jitter (log_time is its receive time).
    recorded = {(m.topic, m.data): m.publish_time_ns for m in read_messages(copy)}
    assert len(recorded) == len(original)
    offsets_s = []
    for topic, t_ns, data in original:
        assert (topic, data) in recorded, f"message on {topic} at {t_ns} ns was not replayed"
        offsets_s.append((recorded[(topic, data)] - t_ns) * 1e-9)
    # Replay starts at an arbitrary wall time: compare timing after removing the median shift.
    errors_s = np.abs(np.asarray(offsets_s) - np.median(offsets_s))
    assert np.median(errors_s) <= MEDIAN_TOLERANCE_S, f"median timing error {np.median(errors_s) * 1e3:.3f} ms"
    assert errors_s.max() <= WORST_TOLERANCE_S, f"max timing error {errors_s.max() * 1e3:.3f} ms"


class FakeTime:
    """A monotonic clock that only moves when slept on (and by 1 us per reading, so that the
    replayer's final busy-wait ends)."""

    def __init__(self) -> None:
        self.now_s = 1000.0

    def monotonic(self) -> float:
        self.now_s += 1e-6
        return self.now_s

    def sleep(self, duration_s: float) -> None:
        self.now_s += max(0.0, duration_s)


@pytest.mark.parametrize("rate", [1.0, 2.5])
def test_replay_schedule_follows_the_log_times_exactly(tmp_path, monkeypatch, rate):
    import rclpy

    from lingp_mpc_ros.nodes import replayer

    original = make_bag(tmp_path / "original.mcap")
    fake = FakeTime()
    monkeypatch.setattr(replayer, "time", fake)
    rclpy.init()
    try:
        node = replayer.Replayer(bag=str(tmp_path / "original.mcap"), rate=rate)
        node.wait_for_subscribers_s = 0.0
        published = []

        class Capture:
            def __init__(self, topic):
                self.topic = topic

            def publish(self, data):
                published.append((self.topic, fake.now_s, data))

        node._topic_publishers = {topic: Capture(topic) for topic in node._topic_publishers}
        node.play()
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert [(t, d) for t, _, d in published] == [(t, d) for t, _, d in original]
    wall = np.array([w for _, w, _ in published])
    log = np.array([t for _, t, _ in original])
    # Each message leaves at its log time scaled by 1/rate, to the fake clock's 1 us resolution.
    np.testing.assert_allclose(wall - wall[0], (log - log[0]) * 1e-9 / rate, atol=5e-6)


def test_replay_publishes_clock_at_the_bag_times(ros_graph, tmp_path):
    from rosgraph_msgs.msg import Clock

    original = make_bag(tmp_path / "original.mcap")
    ros_graph.start("lingp", "replay", str(tmp_path / "original.mcap"), "--topics", "/cf1/pose", "--loop")
    ros_graph.probe.wait_for_topic("/clock")
    clocks = ros_graph.probe.collect("/clock", Clock, count=20)
    pose_times = {t for topic, t, _ in original if topic == "/cf1/pose"}
    for msg in clocks:
        assert msg.clock.sec * 1_000_000_000 + msg.clock.nanosec in pose_times
