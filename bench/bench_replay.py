"""Benchmark: how closely the replayer keeps a bag's timing on this machine (#20).

The replayer node republishes a generated 2 s bag (three topics, ~150 Hz in all, jittered
log times) with the real clock; its publishers are replaced by recorders of the publication
time, so the figure is the replayer's scheduling alone (DDS adds its own delivery latency).
Baseline in the same invocation: a naive scheduler that sleeps to each log time with
``time.sleep`` alone. Reported per scheduler: the median, p95 and worst timing error after
removing the constant start offset, and the share of messages within 1 ms; the "x naive"
column is the median error over the naive scheduler's.

The end-to-end test (tests/foundation/test_replay.py) checks correctness with bounds that a
loaded machine meets; this benchmark says what precision a given machine achieves.

    .venv/bin/python bench/bench_replay.py [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def make_bag(path: Path, seed: int = 0) -> list[int]:
    """100 rounds of three topics with log times 5-15 ms apart; returns the log times (ns)."""
    from lingp_mpc_msgs.msg import MotorCommand
    from rclpy.serialization import serialize_message

    from lingp_mpc_ros.bag import BagWriter

    rng = np.random.default_rng(seed)
    times = []
    t_ns = 1_000_000_000
    data = serialize_message(MotorCommand())
    with BagWriter(path) as bag:
        for _ in range(100):
            t_ns += int(rng.uniform(5e6, 15e6))
            for k, topic in enumerate(("/bench/a", "/bench/b", "/bench/c")):
                bag.write(topic, "lingp_mpc_msgs/msg/MotorCommand", data, t_ns + k * 1_000_000)
                times.append(t_ns + k * 1_000_000)
    return times


def errors_ms(published_s: list[float], log_ns: list[int]) -> np.ndarray:
    offsets = np.asarray(published_s) - np.asarray(log_ns) * 1e-9
    return np.abs(offsets - np.median(offsets)) * 1e3


def replayer_round(bag: Path) -> list[float]:
    from lingp_mpc_ros.nodes.replayer import Replayer

    node = Replayer(bag=str(bag), wait_for_subscribers_s=0.0)
    published: list[float] = []

    class Stamp:
        def publish(self, data) -> None:
            published.append(time.monotonic())

    node._topic_publishers = {topic: Stamp() for topic in node._topic_publishers}
    node._clock_pub = None
    try:
        node.play()
    finally:
        node.destroy_node()
    return published


def naive_round(log_ns: list[int]) -> list[float]:
    start = time.monotonic()
    published = []
    for t in log_ns:
        remaining = start + (t - log_ns[0]) * 1e-9 - time.monotonic()
        if remaining > 0:
            time.sleep(remaining)
        published.append(time.monotonic())
    return published


def main() -> int:
    import rclpy

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    rclpy.init()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            bag = Path(tmp) / "bench.mcap"
            log_ns = make_bag(bag)
            results = {"naive": [], "replayer": []}
            for _ in range(args.rounds):
                results["naive"].append(errors_ms(naive_round(log_ns), log_ns))
                results["replayer"].append(errors_ms(replayer_round(bag), log_ns))
    finally:
        rclpy.try_shutdown()
    naive_median = float(np.median(np.concatenate(results["naive"])))
    print(f"load average {os.getloadavg()[0]:.2f}, {args.rounds} rounds of {len(log_ns)} messages")
    print(f"{'scheduler':<10} {'median ms':>10} {'p95 ms':>8} {'worst ms':>9} {'<= 1 ms':>8} {'x naive':>8}")
    for name, rounds in results.items():
        e = np.concatenate(rounds)
        print(f"{name:<10} {np.median(e):10.3f} {np.percentile(e, 95):8.3f} {e.max():9.3f} "
              f"{100 * np.mean(e <= 1.0):7.1f}% {np.median(e) / naive_median:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
