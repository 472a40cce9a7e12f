"""LeanExecutor against rclpy's SingleThreadedExecutor (the independent truth for dispatch).

In one test process, on the test's own domain: the same queued messages must reach the
callbacks in the same order with either executor (one message per ready subscription per
wait, node by node, creation order), and what the lean executor leaves to the stock one
(services, clients and their futures) must still be served.
"""

from __future__ import annotations

import os
import time

import pytest
import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from std_msgs.msg import Int32
from std_srvs.srv import SetBool

from lingp_mpc_ros.nodes.lean_executor import LeanExecutor, poll_until
from tests.harness import next_domain_id

TOPICS = ("/a", "/b", "/c")
N_PER_TOPIC = 5


@pytest.fixture()
def context():
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=next_domain_id())
    yield ctx
    ctx.try_shutdown()


def dispatch_order(context, executor_class, subscribers) -> list[tuple[str, str, int]]:
    """(node, topic, value) in the order the callbacks ran, for 5 messages queued on each of 3
    topics before the executor runs; ``subscribers``: (node name, its topics in creation order)."""
    publisher_node = rclpy.create_node(f"pub_{executor_class.__name__}", context=context)
    qos = QoSProfile(depth=100)
    publishers = {t: publisher_node.create_publisher(Int32, t, qos) for t in TOPICS}
    order: list[tuple[str, str, int]] = []
    nodes = []
    for name, topics in subscribers:
        node = rclpy.create_node(f"{name}_{executor_class.__name__}", context=context)
        for t in topics:
            node.create_subscription(Int32, t, lambda m, n=name, t=t: order.append((n, t, m.data)), qos)
        nodes.append(node)
    executor = executor_class(context=context)
    for node in nodes:
        executor.add_node(node)
    deadline = time.monotonic() + 10.0
    readers = {t: sum(t in topics for _, topics in subscribers) for t in TOPICS}
    while any(p.get_subscription_count() < readers[t] for t, p in publishers.items()):
        assert time.monotonic() < deadline, "subscriptions not matched"
        time.sleep(0.01)
    for k in range(N_PER_TOPIC):
        for t in TOPICS:
            publishers[t].publish(Int32(data=k))
    time.sleep(0.2)  # everything delivered and queued before the first wait
    while len(order) < sum(readers.values()) * N_PER_TOPIC and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown()
    for node in (*nodes, publisher_node):
        node.destroy_node()
    return order


def test_lean_dispatch_order_is_the_stock_executors(context):
    one_node = [("only", ("/b", "/a", "/c"))]
    stock = dispatch_order(context, SingleThreadedExecutor, one_node)
    lean = dispatch_order(context, LeanExecutor, one_node)
    assert len(stock) == 3 * N_PER_TOPIC
    assert lean == stock
    # One message per subscription per wait, in creation order: round k holds every topic's k-th message.
    assert lean == [("only", t, k) for k in range(N_PER_TOPIC) for t in ("/b", "/a", "/c")]


def test_lean_dispatch_goes_node_by_node_in_the_order_they_were_added(context):
    two_nodes = [("second", ("/c", "/a")), ("first", ("/b", "/a"))]
    lean = dispatch_order(context, LeanExecutor, two_nodes)
    assert lean == [(n, t, k) for k in range(N_PER_TOPIC) for n, topics in two_nodes for t in topics]


def test_services_clients_and_timers_are_served(context):
    node = rclpy.create_node("lean_services", context=context)
    node.create_service(SetBool, "/lean/echo", lambda req, res: setattr(res, "success", req.data) or res)
    client = node.create_client(SetBool, "/lean/echo")
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
    executor = LeanExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + 10.0
    while not client.service_is_ready():
        assert time.monotonic() < deadline, "service not discovered"
        executor.spin_once(timeout_sec=0.05)
    done = []
    future = client.call_async(SetBool.Request(data=True))
    future.add_done_callback(lambda f: done.append(f.result().success))  # runs as a task of the executor
    executor.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.done() and future.result().success
    while not done and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert done == [True]
    while len(ticks) < 3 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert len(ticks) >= 3
    executor.shutdown()
    node.destroy_node()


def test_a_coroutine_service_waits_while_the_subscriptions_run(context):
    # The episode runner's pattern: an async service callback polls for what the data callbacks
    # of the same node (same thread) bring; meanwhile the messages keep being handled, and a
    # poll that is still waiting is no progress (run_ready times out instead of spinning).
    node = rclpy.create_node("lean_coroutine", context=context)
    received: list[int] = []
    node.create_subscription(Int32, "/lean/data", lambda m: received.append(m.data), QoSProfile(depth=100))
    publisher = node.create_publisher(Int32, "/lean/data", QoSProfile(depth=100))

    node.create_service(SetBool, "/lean/inner", lambda req, res: setattr(res, "success", True) or res)
    inner = node.create_client(SetBool, "/lean/inner")
    waiting: list[int] = []

    async def answer_after_three(request, response):
        # Like the runner setting the controller's parameter: a client call of its own first.
        asked = inner.call_async(SetBool.Request(data=True))
        if not await poll_until(asked.done, 5.0):
            response.message = "no answer from /lean/inner"
            return response
        start = len(received)
        waiting.append(start)
        response.success = await poll_until(lambda: len(received) >= start + 3, 10.0)
        response.message = f"{len(received) - start} messages while waiting"
        return response

    node.create_service(SetBool, "/lean/after_three", answer_after_three, callback_group=ReentrantCallbackGroup())
    client = node.create_client(SetBool, "/lean/after_three")
    executor = LeanExecutor(context=context, rare_poll_period_s=0.01)
    executor.add_node(node)
    deadline = time.monotonic() + 10.0
    while not (client.service_is_ready() and inner.service_is_ready()) or publisher.get_subscription_count() < 1:
        assert time.monotonic() < deadline, "service or subscription not discovered"
        executor.spin_once(timeout_sec=0.05)
    future = client.call_async(SetBool.Request(data=True))
    while not waiting:  # the request taken, the inner call answered: the coroutine waits for messages
        assert time.monotonic() < deadline, "request not taken or the inner call not answered"
        executor.spin_once(timeout_sec=0.05)
    start = time.monotonic()
    assert executor.run_ready(timeout_sec=0.1) is False
    assert time.monotonic() - start >= 0.09
    for k in range(3):
        publisher.publish(Int32(data=k))
    executor.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.done() and future.result().success, future.result()
    assert future.result().message == "3 messages while waiting"
    assert received == [0, 1, 2]
    executor.shutdown()
    node.destroy_node()


def test_a_wait_with_nothing_ready_times_out(context):
    node = rclpy.create_node("lean_idle", context=context)
    node.create_subscription(Int32, "/lean/nobody", lambda m: None, 10)
    executor = LeanExecutor(context=context, rare_poll_period_s=0.01)
    executor.add_node(node)
    executor.run_ready(timeout_sec=0.0)  # the first call also polls services and events
    start = time.monotonic()
    assert executor.run_ready(timeout_sec=0.1) is False
    assert 0.09 <= time.monotonic() - start < 2.0  # waited (through several rare polls), then gave up
    executor.shutdown()
    node.destroy_node()


def test_bad_rare_poll_period_is_named(context):
    from lingp_mpc_ros.errors import LingpError

    with pytest.raises(LingpError, match="rare_poll_period_s=0.0: expected > 0 s"):
        LeanExecutor(context=context, rare_poll_period_s=0.0)
