"""An executor for the nodes of the lockstep: rclpy's single-threaded loop without its per-message overhead.

rclpy's :class:`~rclpy.executors.SingleThreadedExecutor` rebuilds its wait set from every
entity of every node for each callback it runs, wraps the callback in a ``Task`` and, for
each one, triggers its own guard condition twice, which makes the next wait return at once
and rebuild the wait set again. Most of those entities are rare: every node has six
parameter services, and every publisher and subscription a QoS-event handler. On this
machine that is ~0.3 ms of CPU per message more than needed (bench/bench_executor.py), and a
lockstep tick moves ~30 messages through the graph on 2 cores.

:class:`LeanExecutor` waits on the subscriptions, timers and guard conditions only, and runs,
itself, one message of every ready subscription and every due timer, in the order the stock
executor would within a node (timers before subscriptions, each in creation order; the
controller relies on it), and node by node in the order they were added (the stock executor
keeps its nodes in a set), then the pending tasks (e.g. the done-callbacks of service calls).
The rare entities (services, clients, QoS events) are polled every ``rare_poll_period_s`` of
wall time and, when one is ready, handed to the stock implementation. Coroutine callbacks
(``async def``, e.g. a service that waits for an episode) are resumed once per round
(:func:`poll_until`).
"""

from __future__ import annotations

import math
import time
from contextlib import ExitStack
from typing import Callable, Optional

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor, TimeoutException, TimeoutObject
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.utilities import timeout_sec_to_nsec

from lingp_mpc_ros.errors import LingpError

# Private members of rclpy's Executor this class relies on (rclpy 7.x, ROS 2 Jazzy).
_EXECUTOR_INTERNALS = ("_context", "_guard", "_sigint_gc", "_is_shutdown", "_tasks", "_tasks_lock")

#: Wall time between two polls of services, clients and QoS events (s): the most a service
#: call (``ros2 param set``, /sim/reset, /gp/refit) waits before it is served.
RARE_POLL_PERIOD_S = 0.05


class LeanExecutor(SingleThreadedExecutor):
    """A :class:`~rclpy.executors.SingleThreadedExecutor` that runs subscriptions and timers itself.

    Same semantics for single-threaded nodes: one message per ready subscription per wait,
    callbacks never concurrent, SIGINT/``shutdown`` end :meth:`spin` as before; services,
    clients and QoS events are served within ``rare_poll_period_s``.
    """

    def __init__(self, rare_poll_period_s: float = RARE_POLL_PERIOD_S, **kwargs) -> None:
        super().__init__(**kwargs)
        missing = [name for name in _EXECUTOR_INTERNALS if not hasattr(self, name)]
        if missing:
            raise LingpError(f"LeanExecutor: this rclpy has no Executor.{', '.join(missing)}; "
                             "use SingleThreadedExecutor (it was written for rclpy 7.x, ROS 2 Jazzy)")
        if not rare_poll_period_s > 0.0:
            raise LingpError(f"LeanExecutor: rare_poll_period_s={rare_poll_period_s!r}: expected > 0 s")
        self.rare_poll_period_s = rare_poll_period_s
        self._next_rare_poll_s = -math.inf
        self._ordered_nodes: list[Node] = []  # rclpy keeps its nodes in a set

    def add_node(self, node: Node) -> bool:
        added = super().add_node(node)
        if node not in self._ordered_nodes:
            self._ordered_nodes.append(node)
        return added

    def remove_node(self, node: Node) -> None:
        super().remove_node(node)
        if node in self._ordered_nodes:
            self._ordered_nodes.remove(node)

    def _nodes_in_order(self) -> list[Node]:
        current = set(self.get_nodes())
        return [node for node in self._ordered_nodes if node in current]

    def spin_once(self, timeout_sec: Optional[float] = None) -> None:
        """Wait up to ``timeout_sec`` (s; ``None`` = forever, 0 = not at all) and run what is ready."""
        self.run_ready(timeout_sec)

    def spin_once_until_future_complete(self, future: Future, timeout_sec=None) -> None:
        """:meth:`spin_once` (``future`` wakes the wait when done); the stock version would run
        the subscriptions through the stock loop."""
        future.add_done_callback(lambda _f: self.wake())
        self.run_ready(timeout_sec.timeout if isinstance(timeout_sec, TimeoutObject) else timeout_sec)

    def run_ready(self, timeout_sec: Optional[float] = 0.0) -> bool:
        """:meth:`spin_once`, returning whether anything ran (False: the wait timed out)."""
        deadline_s = None if timeout_sec is None or timeout_sec < 0 else time.monotonic() + timeout_sec
        while not self._is_shutdown:
            now = time.monotonic()
            ran = False
            if now >= self._next_rare_poll_s:
                self._next_rare_poll_s = now + self.rare_poll_period_s
                ran = self._rare_ready() and self._run_stock()
            wait_s = self._next_rare_poll_s - now
            if deadline_s is not None:
                wait_s = min(wait_s, max(0.0, deadline_s - now))
            ran = self._run_frequent(wait_s) or ran
            if ran or (deadline_s is not None and time.monotonic() >= deadline_s):
                return ran
        return False

    def _run_frequent(self, wait_s: float) -> bool:
        """Wait up to ``wait_s`` for subscriptions, timers and guard conditions; run what is ready."""
        nodes = self._nodes_in_order()
        node_guards = [g for node in nodes for g in node.guards]
        ready = self._wait(wait_s, subscriptions=[s for node in nodes for s in node.subscriptions],
                           timers=[t for node in nodes for t in node.timers],
                           guards=[*node_guards, self._guard, self._sigint_gc])
        if ready is None:
            return False
        ready_subscriptions, ready_timers, ready_guards = ready["subscription"], ready["timer"], ready["guard_condition"]
        ran = False
        for guard in node_guards:
            if guard.handle.pointer in ready_guards and guard.callback is not None:
                guard.callback()
                ran = True
        for node in nodes:
            for timer in node.timers:
                if timer.handle.pointer in ready_timers and timer.handle.is_timer_ready():
                    timer.handle.call_timer()
                    timer.callback()
                    ran = True
            for sub in node.subscriptions:
                if sub.handle.pointer in ready_subscriptions:
                    ran = self._run_subscription(sub) or ran
        if self._tasks:
            # E.g. the done-callback of a service call's future; the executor's own guard
            # condition only wakes the wait for them (or for a node added).
            ran = self._run_tasks() or ran
        return ran

    def _run_tasks(self) -> bool:
        """Run or resume the pending tasks once each (what the stock loop does before it waits);
        whether one of them finished."""
        with self._tasks_lock:
            pending = [task for task, _, _ in self._tasks if not task.executing() and not task.done()]
        for task in pending:
            task()
            if task.exception() is not None:
                raise task.exception()
        with self._tasks_lock:
            self._tasks = [entry for entry in self._tasks if not entry[0].done() and not entry[0].cancelled()]
        # A coroutine that only polled and still waits is no progress: a wait with nothing else
        # ready still times out.
        return any(task.done() for task in pending)

    def _rare_ready(self) -> bool:
        """Whether a service, a client or a QoS event has something (a wait that does not block)."""
        nodes = self.get_nodes()
        ready = self._wait(0.0, clients=[c for node in nodes for c in node.clients],
                           services=[s for node in nodes for s in node.services],
                           waitables=[w for node in nodes for w in node.waitables])
        return ready is not None and any(ready.values())

    def _wait(self, timeout_s: float, subscriptions=(), timers=(), guards=(), clients=(), services=(),
              waitables=()) -> Optional[dict[str, set]]:
        """One wait on these entities: kind -> the handle pointers that are ready ("waitable":
        the ready waitables), or None if the executor was shut down meanwhile."""
        n_events = sum(w.get_num_entities().num_events for w in waitables)
        with ExitStack() as handles:
            # Entering a handle keeps its entity alive until the wait set is done with it.
            for entity in (*subscriptions, *timers, *guards, *clients, *services):
                handles.enter_context(entity.handle)
            for waitable in waitables:
                handles.enter_context(waitable)
            handles.enter_context(self._context.handle)
            wait_set = _rclpy.WaitSet(len(subscriptions), len(guards), len(timers), len(clients), len(services),
                                      n_events, self._context.handle)
            wait_set.clear_entities()
            for kind, entities in (("subscription", subscriptions), ("timer", timers), ("guard_condition", guards),
                                   ("client", clients), ("service", services)):
                add = getattr(wait_set, f"add_{kind}")
                for entity in entities:
                    add(entity.handle)
            for waitable in waitables:
                waitable.add_to_wait_set(wait_set)
            wait_set.wait(timeout_sec_to_nsec(timeout_s))
            if self._is_shutdown:
                return None
            if not self._context.ok():
                raise ExternalShutdownException()
            ready = {kind: set(wait_set.get_ready_entities(kind))
                     for kind in ("subscription", "timer", "guard_condition", "client", "service")}
            ready["waitable"] = {w for w in waitables if w.is_ready(wait_set)}
            return ready

    def _run_stock(self) -> bool:
        """Let the stock executor run whatever it finds ready now; services, clients and events
        stay ready until taken, so it finds what :meth:`_rare_ready` saw.

        The stock generator also yields every pending task (e.g. a coroutine service callback
        that awaits) before it waits, again on each call: one it yields a second time ends this
        pass, and :meth:`_run_tasks` resumes it from then on.
        """
        ran = False
        seen = set()
        while True:
            try:
                handler, _, _ = self.wait_for_ready_callbacks(timeout_sec=0.0)
            except TimeoutException:
                return ran
            if handler in seen:
                return ran
            seen.add(handler)
            handler()
            if handler.exception() is not None:
                raise handler.exception()
            ran = True

    @staticmethod
    def _run_subscription(sub: Subscription) -> bool:
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return False  # e.g. a message the middleware reported and then dropped
        if sub._callback_type is Subscription.CallbackType.MessageOnly:
            sub.callback(taken[0])
        else:
            sub.callback(*taken)
        return True


class _NextRound:
    """Awaiting it hands control back to the executor until its next round (one poll step)."""

    def __await__(self):
        yield


async def poll_until(predicate: Callable[[], bool], timeout_s: float) -> bool:
    """In a coroutine callback: whether ``predicate()`` came true within ``timeout_s`` of wall time.

    E.g. an ``async def`` service callback that waits for the data callbacks: on
    :class:`LeanExecutor` it is checked once per round (each message handled, at least every
    ``rare_poll_period_s``), and the node's other callbacks run meanwhile on the same thread,
    so nothing needs a lock. The waiting callback holds its callback group until it returns
    (rclpy's rule): give it a ``ReentrantCallbackGroup``, or the services and clients of its
    group (e.g. a client it awaits) are not served meanwhile.
    """
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() >= deadline:
            return predicate()
        await _NextRound()
    return True
