"""The node graph (issue 6), through the harness: separate processes over DDS, lockstep.

One module-scoped pair of graph flights (same seed) serves most checks; a third flight
with faults injected serves the failsafe checks. The model comes from the in-process
collection flight (session fixture ``collected``).
"""

from __future__ import annotations

import math
import signal
from pathlib import Path

import numpy as np
import pytest

from lingp_mpc_ros.bag import bag_info, read_messages
from lingp_mpc_ros.bag.reader import decode_messages
from lingp_mpc_ros.experiments.runner import run_flight
from lingp_mpc_ros.gp.model import GPModel
from lingp_mpc_ros.interfaces import FAILSAFE_HOLD, FAILSAFE_NOMINAL_MPC, odometry_from_msg, status_from_msg
from lingp_mpc_ros.timing import load_timing
from tests.harness import PATIENCE_S, RosGraph
from lingp_mpc_ros.graph import controller_role
from lingp_mpc_ros.launcher import process_layout, process_of
from tests.nodes.graph import FLY, LOWER, PATIENT_WAITS, UPPER, mission_plan, start_graph, stop_recording

TIMING = load_timing()

MISSION_TIMEOUT_S = 240.0
GRAPH_TYPES = {
    "/clock": "rosgraph_msgs/msg/Clock",
    f"/{LOWER}/pose": "geometry_msgs/msg/PoseStamped",
    f"/{LOWER}/odom": "nav_msgs/msg/Odometry",
    f"/{LOWER}/cmd_motors": "lingp_mpc_msgs/msg/MotorCommand",
    f"/{LOWER}/reference": "lingp_mpc_msgs/msg/TrajectoryReference",
    f"/{LOWER}/lingp": "lingp_mpc_msgs/msg/LinearizedGP",
    f"/{LOWER}/status": "lingp_mpc_msgs/msg/ControllerStatus",
    "/cf2/cmd_position": "lingp_mpc_msgs/msg/PositionSetpoint",
    "/gp/model": "lingp_mpc_msgs/msg/GPForceModel",
}


def fly_graph(tmp_path: Path, model: Path, name: str) -> Path:
    graph = RosGraph(log_dir=tmp_path)
    bag = tmp_path / f"{name}.mcap"
    try:
        procs = start_graph(graph, tmp_path, model, bag, waits=PATIENT_WAITS)
        code = procs["mission"].popen.wait(timeout=MISSION_TIMEOUT_S)
        assert code == 0, procs["mission"].output()
        for proc in procs.values():
            assert proc.running or proc is procs["mission"], f"{proc.exe} died:\n{proc.output()}"
        assert stop_recording(procs) == 0
        # With patient waits no controller may have given up on an input (it says so when it does).
        controller = procs[process_of(controller_role(LOWER), process_layout())]
        assert "going on with the last one" not in controller.output(), controller.output()[-2000:]
    finally:
        graph.close()
    return bag


@pytest.fixture(scope="module")
def graph_bags(collected, tmp_path_factory):
    _, model, _ = collected
    return [fly_graph(tmp_path_factory.mktemp(f"graph{i}"), model, f"run{i}") for i in range(2)]


def stamps(bag: Path, topic: str) -> np.ndarray:
    out = []
    for _, msg in decode_messages(read_messages(bag, topics=[topic])):
        out.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
    return np.asarray(out)


def test_graph_topics_have_the_graph_types_and_rosbags_reads_the_bag(graph_bags):
    from rosbags.highlevel import AnyReader

    info = bag_info(graph_bags[0])
    assert info.complete
    for topic, type_name in GRAPH_TYPES.items():
        assert info.topics[topic].type_name == type_name, topic
    with AnyReader([graph_bags[0]]) as reader:
        count = sum(1 for c, _, raw in reader.messages() if reader.deserialize(raw, c.msgtype) is not None)
    assert count == info.message_count


def test_lingp_arrives_at_10_hz_of_sim_time_and_the_controller_at_its_rate(graph_bags):
    lingp = stamps(graph_bags[0], f"/{LOWER}/lingp")
    rate_hz = (len(lingp) - 1) / (lingp[-1] - lingp[0])
    assert abs(rate_hz - FLY.linearizer.rate_hz) <= 0.1 * FLY.linearizer.rate_hz, rate_hz
    assert np.all(np.abs(np.diff(lingp) - 1.0 / FLY.linearizer.rate_hz) < 0.1 / FLY.linearizer.rate_hz)
    cmd = stamps(graph_bags[0], f"/{LOWER}/cmd_motors")
    np.testing.assert_allclose(np.diff(cmd), TIMING.control_period_s, atol=1e-6)


def _stamp_s(msg) -> float:
    stamp = msg.clock if hasattr(msg, "clock") else msg.header.stamp
    return stamp.sec + stamp.nanosec * 1e-9


def comparable_contents(bag: Path, t_end_s: float) -> dict[str, list]:
    """Every message's fields up to ``t_end_s`` (the graph keeps stepping until it is stopped),
    without the wall-clock ones (solve times, lockstep timeout counts)."""
    out: dict[str, list] = {}
    for message, msg in decode_messages(read_messages(bag)):
        if message.topic.startswith("/mission"):
            out.setdefault(message.topic, []).append(message.data)
            continue
        if _stamp_s(msg) > t_end_s:
            continue
        if message.topic.endswith("/status"):
            s = status_from_msg(msg)
            out.setdefault(message.topic, []).append((s.t_s, tuple(s.tracking_error_m), s.iterations, s.failsafe, s.lingp_used))
        elif message.topic.endswith("/sim_status"):
            out.setdefault(message.topic, []).append((msg.header.stamp.sec, msg.header.stamp.nanosec, msg.mode,
                                                      tuple(msg.rotor_speed_radps)))
        else:
            out.setdefault(message.topic, []).append(message.data)
    return {topic: sorted(values) for topic, values in out.items()}


def test_the_bag_holds_every_tick_of_the_flight(graph_bags):
    # The recorder runs behind the stream (woken in batches) and must still store every sample:
    # a reader that falls behind the writers' history, or is stopped with messages queued, has gaps.
    dt_ns = round(1e9 * TIMING.control_period_s)
    n_ticks = round(mission_plan().duration_s * 1e9 / dt_ns) + 1
    for bag in graph_bags:
        ticks: dict[str, set[int]] = {}
        for message, msg in decode_messages(read_messages(bag)):
            stamp = getattr(msg, "clock", None) or getattr(getattr(msg, "header", None), "stamp", None)
            if stamp is not None and not message.topic.endswith("/pose"):  # poses: mocap timing
                ticks.setdefault(message.topic, set()).add(round((stamp.sec * 1e9 + stamp.nanosec) / dt_ns))
        for topic in ("/clock", f"/{LOWER}/odom", f"/{UPPER}/odom", f"/{LOWER}/cmd_motors", f"/{UPPER}/cmd_position",
                      f"/{LOWER}/status", f"/{LOWER}/sim_status"):
            missing = sorted(set(range(n_ticks)) - ticks.get(topic, set()))
            assert not missing, f"{bag.name} {topic}: {len(missing)} ticks missing, first {missing[:5]}"


def test_patient_lockstep_never_steps_without_an_answer(graph_bags):
    # The determinism below rests on this: every control period waited for every drone's answer.
    for bag in graph_bags:
        for drone in (LOWER, UPPER):
            status = [msg for _, msg in decode_messages(read_messages(bag, topics=[f"/{drone}/sim_status"]))]
            assert status, f"{bag.name}: no /{drone}/sim_status"
            assert status[-1].lockstep_timeouts == 0, (bag.name, drone, status[-1].lockstep_timeouts)


def test_two_lockstep_runs_with_one_seed_give_identical_bags(graph_bags):
    # The mission exits at the plan's end; the last ticks may still be in flight to the recorder.
    t_end_s = mission_plan().duration_s - 0.5
    first, second = (comparable_contents(b, t_end_s) for b in graph_bags)
    assert sorted(first) == sorted(second)
    for topic in first:
        a, b = first[topic], second[topic]
        where = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
        assert a == b, (f"{topic} differs between the runs: {len(a)} vs {len(b)} messages, first difference at "
                        f"#{where}: {a[where] if where < len(a) else None!r:.300} vs {b[where] if where < len(b) else None!r:.300}")


def test_graph_tracking_matches_the_in_process_runner(graph_bags, collected):
    _, model, _ = collected
    plan = mission_plan()
    inproc = run_flight(plan, "linmpc_lingp", "realistic", seed=0, gp_model=GPModel.load(model)).metrics
    w0, w1 = plan.metric_window_s
    ref = plan.tracks[LOWER]
    errs = []
    for _, msg in decode_messages(read_messages(graph_bags[0], topics=[f"/{LOWER}/odom"])):
        t_s, p, *_ = odometry_from_msg(msg)
        if w0 - 1e-9 <= t_s <= w1 + 1e-9:
            errs.append(p[2] - ref.at(t_s)[0, 2])
    graph_rms = math.sqrt(np.mean(np.square(errs)))
    assert abs(graph_rms - inproc.rms_z_error_m) <= 0.05 * inproc.rms_z_error_m, (graph_rms, inproc.rms_z_error_m)


def test_killed_linearizer_and_nan_odometry_are_survived(ros_graph, tmp_path, collected):
    from lingp_mpc_msgs.msg import ControllerStatus
    from nav_msgs.msg import Odometry

    from lingp_mpc_ros.nodes.common import LOCKSTEP_QOS

    _, model, _ = collected
    # One process per node: the linearizer can be killed alone (and this layout is flown too).
    procs = start_graph(ros_graph, tmp_path, model, tmp_path / "faults.mcap", layout={})
    probe = ros_graph.probe
    statuses: list = []
    probe.node.create_subscription(ControllerStatus, f"/{LOWER}/status", lambda m: statuses.append(status_from_msg(m)), 1000)
    probe.spin_until(lambda: statuses and statuses[-1].t_s >= 2.0, timeout_s=120, what="2 s of sim time")
    # A NaN odometry sample for a coming tick (off the 10 Hz LinGP grid, where the controller
    # would first wait for that tick's LinGP): it must hold a safe command and say so.
    bad = Odometry()
    t_bad = round(statuses[-1].t_s + 0.55, 2)
    if abs(t_bad * 10 - round(t_bad * 10)) < 1e-6:
        t_bad = round(t_bad + 0.01, 2)
    bad.header.stamp.sec, bad.header.stamp.nanosec = int(t_bad), int(round((t_bad % 1) * 1e9))
    bad.pose.pose.position.x = math.nan
    bad.pose.pose.orientation.w = 1.0
    publisher = probe.node.create_publisher(Odometry, f"/{LOWER}/odom", LOCKSTEP_QOS)
    probe.spin_until(lambda: publisher.get_subscription_count() > 0, timeout_s=PATIENCE_S, what="subscribers of the fake odometry")
    publisher.publish(bad)
    probe.spin_until(lambda: any(s.failsafe == FAILSAFE_HOLD for s in statuses), timeout_s=60, what="a HOLD status")
    hold = next(s for s in statuses if s.failsafe == FAILSAFE_HOLD)
    assert "not finite" in hold.message
    # Kill the linearizer: within 0.3 s of sim time the controller must fall back to nominal MPC.
    probe.spin_until(lambda: statuses[-1].t_s >= 4.0, timeout_s=120, what="4 s of sim time")
    procs["linearizer"].popen.send_signal(signal.SIGKILL)
    procs["linearizer"].popen.wait()
    last_lingp_t = max(s.t_s - s.lingp_age_s for s in statuses if s.lingp_used)
    probe.spin_until(lambda: statuses[-1].t_s >= last_lingp_t + 1.0, timeout_s=120, what="1 s after the kill")
    after = [s for s in statuses if s.t_s > last_lingp_t + 0.3 + 1e-6]
    assert after and all(s.failsafe == FAILSAFE_NOMINAL_MPC and not s.lingp_used for s in after)
    first_nominal = min(s.t_s for s in statuses if s.t_s > last_lingp_t and s.failsafe == FAILSAFE_NOMINAL_MPC)
    assert first_nominal - last_lingp_t <= 0.3 + 0.011  # the limit, resolved at the 100 Hz control ticks
    assert procs[controller_role(LOWER)].running and procs["sim_bridge"].running
