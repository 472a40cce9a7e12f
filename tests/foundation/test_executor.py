"""The nodes' run loop on rclpy's EventsExecutor: slices, drains and blocking services.

In one test process, on the test's own domain. The truths are counts and orders of messages
the test itself published, and the answer of a service that can only be right if the data
callbacks ran while it waited.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32
from std_srvs.srv import SetBool

from lingp_mpc_ros.nodes.common import ServiceThread, WithMessageInfo, drain, make_executor, spin_for, wait_until
from tests.conftest import REPO_ROOT
from tests.harness import DOMAIN_LOCK_DIR, next_domain_id, release_domain_id

pytestmark = pytest.mark.node  # starts ROS 2 processes (or DDS participants) without ros_graph

TOPICS = ("/ex/a", "/ex/b", "/ex/c")
LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Generous bound on discovery and delivery within one process (s): a loaded machine is slow.
WAIT_S = 30.0


@pytest.fixture()
def context():
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    domain = next_domain_id()
    rclpy.init(context=ctx, domain_id=domain)
    yield ctx
    ctx.try_shutdown()
    release_domain_id(domain)


def spin_until(executor, predicate, what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        spin_for(executor, 0.05)


def test_every_message_reaches_its_callback_in_publish_order_per_topic(context):
    # Latched messages published before the subscribers exist, and more after the nodes were
    # added: none is lost, each topic's messages arrive in the order they were published.
    publisher_node = rclpy.create_node("ex_pub", context=context)
    publishers = {t: publisher_node.create_publisher(Int32, t, LATCHED) for t in TOPICS}
    for k in range(20):
        for t in TOPICS:
            publishers[t].publish(Int32(data=k))
    received: dict[str, list[int]] = {t: [] for t in TOPICS}
    nodes = []
    for i, t in enumerate(TOPICS):
        node = rclpy.create_node(f"ex_sub{i}", context=context)
        node.create_subscription(Int32, t, lambda m, t=t: received[t].append(m.data), LATCHED)
        nodes.append(node)
    executor = make_executor(context)
    for node in nodes:
        executor.add_node(node)
    spin_until(executor, lambda: all(len(v) == 20 for v in received.values()), "the latched messages")
    for k in range(20, 60):
        for t in TOPICS:
            publishers[t].publish(Int32(data=k))
    spin_until(executor, lambda: all(len(v) >= 60 for v in received.values()), "the later messages")
    assert received == {t: list(range(60)) for t in TOPICS}
    executor.shutdown()
    for node in (*nodes, publisher_node):
        node.destroy_node()


def test_a_blocking_service_on_a_service_thread_answers_while_the_data_callbacks_run(context):
    # The episode runner's and the estimator's pattern: the service waits for what the owner's
    # data callbacks (main thread) collect; it can only answer "3 messages" if they ran meanwhile.
    owner = rclpy.create_node("ex_owner", context=context)
    received: list[int] = []
    owner.create_subscription(Int32, "/ex/data", lambda m: received.append(m.data), QoSProfile(depth=100))
    waiting: list[int] = []
    service = ServiceThread(owner, "blocking")

    def answer_after_three(request, response):
        start = len(received)
        waiting.append(start)
        response.success = wait_until(lambda: len(received) >= start + 3, WAIT_S, stop=service.stopping)
        response.message = f"{len(received) - start} messages while waiting"
        return response

    service.node.create_service(SetBool, "/ex/after_three", answer_after_three)
    service.start()
    publisher = owner.create_publisher(Int32, "/ex/data", QoSProfile(depth=100))
    client = owner.create_client(SetBool, "/ex/after_three")
    executor = make_executor(context)
    executor.add_node(owner)
    spin_until(executor, lambda: client.service_is_ready() and publisher.get_subscription_count() > 0,
               "the service and the subscription")
    future = client.call_async(SetBool.Request(data=True))
    spin_until(executor, lambda: bool(waiting), "the request to be taken")
    for k in range(3):
        publisher.publish(Int32(data=k))
    spin_until(executor, future.done, "the answer")
    assert future.result().success, future.result()
    assert future.result().message == "3 messages while waiting"
    assert received == [0, 1, 2]
    service.close()
    executor.shutdown()
    owner.destroy_node()


def test_drain_handles_the_backlog_and_stops_when_nothing_more_comes(context):
    # The recorder's stop: what was delivered before the drain is all handled, then it returns
    # long before its deadline (the counter stops moving).
    node = rclpy.create_node("ex_drain", context=context)
    node.messages_handled = 0

    def on_message(_msg) -> None:
        node.messages_handled += 1

    node.create_subscription(Int32, "/ex/backlog", on_message, QoSProfile(depth=1000))
    publisher = node.create_publisher(Int32, "/ex/backlog", QoSProfile(depth=1000))
    executor = make_executor(context)
    executor.add_node(node)
    spin_until(executor, lambda: publisher.get_subscription_count() > 0, "the subscription")
    for k in range(500):
        publisher.publish(Int32(data=k))
    start = time.monotonic()
    drain(executor, [node], start + WAIT_S)
    assert node.messages_handled == 500
    assert time.monotonic() - start < WAIT_S / 2  # it stopped on no progress, not at the deadline
    executor.shutdown()
    node.destroy_node()


def _free_window(width: int = 3) -> range:
    """The highest ``width`` domain ids that no live process (this one included) holds now: this
    run's other tests, or another run on the host, may hold any fixed ids (under xdist a worker
    keeps the domains of its earlier graph tests)."""
    DOMAIN_LOCK_DIR.mkdir(exist_ok=True)

    def free(domain: int) -> bool:
        with (DOMAIN_LOCK_DIR / f"{domain}.lock").open("w") as lock:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # an own lock on another fd conflicts too
            except BlockingIOError:
                return False
            fcntl.flock(lock, fcntl.LOCK_UN)
            return True

    for hi in range(101, width - 2, -1):
        window = range(hi - width + 1, hi + 1)
        if all(free(d) for d in window):
            return window
    pytest.fail(f"no {width} consecutive free test domain ids in 0-101")


def test_a_domain_held_by_another_live_process_is_never_handed_out(monkeypatch):
    # Two test runs on one host: a child process claims two domains of a three-domain range and
    # holds them while this process asks; only the third is free, and a fourth request is refused.
    window = _free_window()
    monkeypatch.setenv("LINGP_TEST_DOMAINS", f"{window[0]}-{window[-1]}")
    script = ("from tests.harness import next_domain_id; import sys; "
              "print(next_domain_id(), next_domain_id(), flush=True); sys.stdin.read()")
    child = subprocess.Popen([sys.executable, "-c", script], cwd=REPO_ROOT, stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        held_by_child = {int(v) for v in child.stdout.readline().split()}
        assert len(held_by_child) == 2 and held_by_child <= set(window)
        mine = next_domain_id()
        assert {mine} == set(window) - held_by_child
        with pytest.raises(RuntimeError, match="held by live test processes"):
            next_domain_id()
    finally:
        child.stdin.close()
        child.wait(timeout=30)
        child.stdout.close()
    # The child is gone: its domains are free again (the kernel dropped its locks).
    freed = {next_domain_id(), next_domain_id()}
    assert freed == held_by_child
    for domain in (mine, *freed):
        release_domain_id(domain)


@pytest.mark.parametrize("executor_kind", ["events", "stock"])
def test_a_callback_that_takes_the_message_info_gets_it_through_the_wrapper(context, executor_kind):
    # The recorder stores each message's source timestamp; both of rclpy's executors must hand
    # it over. A plain two-parameter function fails on rclpy 7.1.6's EventsExecutor (the reason
    # for WithMessageInfo): if a newer rclpy calls it right, the first block says so.
    node = rclpy.create_node(f"ex_info_{executor_kind}", context=context)
    got: list[tuple[bytes, dict]] = []
    publisher = node.create_publisher(Int32, "/ex/info", QoSProfile(depth=10))
    executor = make_executor(context) if executor_kind == "events" else SingleThreadedExecutor(context=context)
    executor.add_node(node)
    if executor_kind == "events":
        plain = node.create_subscription(Int32, "/ex/info", lambda data, info: got.append((data, info)),
                                         QoSProfile(depth=10), raw=True)
        spin_until(executor, lambda: publisher.get_subscription_count() > 0, "the plain subscription")
        publisher.publish(Int32(data=6))
        with pytest.raises(SystemError):
            spin_until(executor, lambda: bool(got), "the message to the plain callback")
        node.destroy_subscription(plain)
    node.create_subscription(Int32, "/ex/info", WithMessageInfo(lambda data, info: got.append((data, info))),
                             QoSProfile(depth=10), raw=True)
    spin_until(executor, lambda: publisher.get_subscription_count() > 0, "the subscription")
    before_ns = time.time_ns()
    publisher.publish(Int32(data=7))
    spin_until(executor, lambda: bool(got), "the message")
    data, info = got[0]
    assert isinstance(data, bytes) and before_ns <= info["source_timestamp"] <= time.time_ns()
    executor.shutdown()
    node.destroy_node()


def test_a_slice_ends_on_time_while_the_nodes_keep_each_other_busy(context):
    # The lockstep's nodes in one process feed each other without a pause (a node_container
    # ignored SIGINT because a slice never ended): a node that answers its own topic.
    node = rclpy.create_node("ex_loop", context=context)
    publisher = node.create_publisher(Int32, "/ex/loop", QoSProfile(depth=10))
    count = [0]

    def answer(msg) -> None:
        count[0] += 1
        publisher.publish(Int32(data=msg.data + 1))

    node.create_subscription(Int32, "/ex/loop", answer, QoSProfile(depth=10))
    executor = make_executor(context)
    executor.add_node(node)
    spin_until(executor, lambda: publisher.get_subscription_count() > 0, "the subscription")
    publisher.publish(Int32(data=0))
    spin_until(executor, lambda: count[0] > 10, "the loop to run")
    start, before = time.monotonic(), count[0]
    spin_for(executor, 0.1)
    # Bounded by the deadline plus one callback, far below the time a stuck slice would take.
    assert time.monotonic() - start < 5.0
    assert count[0] > before  # it did run the loop meanwhile
    executor.shutdown()
    node.destroy_node()
