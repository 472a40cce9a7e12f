"""What every node of this package shares: start-up, shutdown, message-type lookup, QoS."""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import math
import os
import signal
import sys
import time
from typing import Any, Callable, Iterator, Mapping, Sequence

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from lingp_mpc_ros.errors import LingpError, ParameterError
from lingp_mpc_ros.nodes.lean_executor import LeanExecutor
from lingp_mpc_ros.params import flatten, node_params, unflatten


#: Topics every node has; not data of the experiment (not replayed, not awaited in the recorder).
INFRASTRUCTURE_TOPICS = frozenset({"/rosout", "/parameter_events"})

#: QoS of the simulation stream (everything the bridge publishes, the commands answering it, the
#: LinGPs): reliable and latched, so a late subscriber still receives the tick the bridge is
#: waiting on. The depth is the writer's history: a reliable reader (e.g. the recorder while it
#: compresses a chunk) that falls further behind than this loses samples. 1000 samples are 10 s
#: of sim time, ~3 s of wall time at the lockstep's ~3x (100 were 0.3 s: a loaded CI machine's
#: recorder lost 0.29 s of every topic).
LOCKSTEP_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: QoS of state that is published once and must reach late joiners (/gp/model, /cfN/reference).
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


#: Longest wait of a spin loop (s of wall time): how soon it sees a stop request.
STOP_POLL_PERIOD_S = 0.1


def import_message_type(type_name: str) -> type:
    """Return the Python class of ``pkg/msg/Name`` (also ``pkg/Name``)."""
    parts = type_name.split("/")
    package, name = (parts[0], parts[-1])
    kind = parts[1] if len(parts) == 3 else "msg"
    try:
        module = importlib.import_module(f"{package}.{kind}")
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise LingpError(f"message type {type_name!r} is not installed (no {package}.{kind}.{name})") from None


def qos_matching_publishers(node: Node, topic: str, depth: int = 1000) -> QoSProfile:
    """A subscription QoS that receives from every current publisher of ``topic``.

    Transient-local only if all publishers offer it (so latched messages such as
    ``/gp/model`` arrive), reliable only if all publishers are reliable.
    """
    infos = node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


#: Parameters that take any type: ``cpus: 1`` in a YAML file or ``-p cpus:=1`` arrive as integers.
DYNAMICALLY_TYPED = frozenset({"cpus"})


class NodeParameters(dict):
    """A node's parameter values in effect, by dotted name; a name its file lacks is an error naming the file."""

    def __init__(self, values: dict[str, Any], where: str) -> None:
        super().__init__(values)
        self.where = where

    def __missing__(self, name: str) -> Any:
        raise ParameterError(f"{self.where}: no parameter {name!r}; the node's defaults are that file's values")

    def nested(self) -> dict[str, Any]:
        """The values as nested mappings (``ros__parameters`` layout), e.g. for a config dataclass builder."""
        return unflatten(self)


def declare_parameters(node: Node, file: str, section: str, defaults: Mapping[str, Any] | None = None) -> NodeParameters:
    """Declare every parameter of ``section`` in ``params/<file>`` on ``node``, the file's values as defaults.

    The one way a node of this package gets its parameters: a node started without
    ``--params-file`` behaves as the file says, ``--params-file`` and ``-p name:=value`` override
    as usual. Nested mappings become dotted names (``region.min_m``). ``defaults`` replaces
    single file values (a caller's own arguments, e.g. ``lingp replay --rate``; None = keep
    the file's). Returns the values in effect.
    """
    where = f"{file}:/{section}"
    values = flatten(node_params(file, section))
    given = {name: value for name, value in (defaults or {}).items() if value is not None}
    unknown = sorted(set(given) - set(values))
    if unknown:
        raise ParameterError(f"{where}: no parameter(s) {unknown} to take a caller's default; it has {sorted(values)}")
    values.update(given)
    declared = {}
    for name, default in values.items():
        descriptor = ParameterDescriptor(dynamic_typing=name in DYNAMICALLY_TYPED)
        declared[name] = node.declare_parameter(name, default, descriptor).value
    return NodeParameters(declared, where)


@dataclasses.dataclass(frozen=True)
class BackgroundSettings:
    """How a node off the lockstep's critical path (recorder, estimator, mission) is run.

    Attributes
    ----------
    batch_period_s
        Wall time slept between wake-ups, after which everything that arrived is handled
        (0 = wake for every message). rclpy's executor pays ~0.4 ms per wake-up (it rebuilds
        its wait set), so a node with many messages per tick costs a fraction of the CPU this
        way. Messages wait in the subscription queues meanwhile; none is lost as long as a
        queue holds ``batch_period_s`` worth of them.
    niceness
        Added to the process's nice value (0..19): on a loaded machine the bridge and the
        controllers, which the lockstep waits on, get the CPU first. Not for a node that must
        keep up with the stream (the recorder): a starved reader falls behind the writers'
        history and loses samples.
    """

    batch_period_s: float
    niceness: int


def background_settings(params: NodeParameters) -> BackgroundSettings:
    """The checked ``callback_batch_period_s`` and ``niceness`` of a node's parameters (:func:`declare_parameters`)."""
    settings = BackgroundSettings(float(params["callback_batch_period_s"]), int(params["niceness"]))
    if not settings.batch_period_s >= 0.0:
        raise ParameterError(f"{params.where}: parameter callback_batch_period_s={settings.batch_period_s!r}: "
                             "expected >= 0 s (0 = wake for every message)")
    if not 0 <= settings.niceness <= 19:
        raise ParameterError(f"{params.where}: parameter niceness={settings.niceness!r}: expected 0..19 (0 = unchanged)")
    return settings


def parse_cpus(text: str, field: str = "cpus") -> frozenset[int]:
    """Cores in taskset list form (``"0"``, ``"0,2"``, ``"1-3"``); ``""`` = no restriction (empty set)."""
    cores: set[int] = set()
    try:
        for part in filter(None, (p.strip() for p in text.split(","))):
            lo, _, hi = part.partition("-")
            cores.update(range(int(lo), int(hi or lo) + 1))
    except ValueError:
        raise ParameterError(f"parameter {field}={text!r}: expected core numbers like '0', '0,2' or '1-3'") from None
    allowed = os.sched_getaffinity(0)
    if cores and not cores <= allowed:
        raise ParameterError(f"parameter {field}={text!r}: cores {sorted(cores - allowed)} are not available "
                             f"(this process may use {sorted(allowed)})")
    return frozenset(cores)


def pin_process(*nodes: Node) -> None:
    """Restrict this process to the cores of the nodes' ``cpus`` parameter (taskset list, "" = any core).

    E.g. the lockstep's process on a core of its own, spared the migrations and cache misses of
    sharing every core with every process. Nodes that share a process
    (:mod:`~lingp_mpc_ros.nodes.container`) must not ask for different cores. Every node of this
    package has ``cpus`` in its params file; a node without the parameter does not pin.
    """
    wanted = {}
    for node in nodes:
        if not node.has_parameter("cpus"):
            continue
        cores = parse_cpus(str(node.get_parameter("cpus").value), f"{node.get_name()}.cpus")
        if cores:
            wanted[node.get_fully_qualified_name()] = cores
    if len(set(wanted.values())) > 1:
        raise ParameterError(f"parameter cpus: nodes of one process ask for different cores {wanted}; "
                             "expected the same cores, or '' on all but one")
    if wanted:
        os.sched_setaffinity(0, next(iter(wanted.values())))


class StopOnSignals:
    """SIGINT and SIGTERM as a request to stop that the spin loop polls; a context manager.

    rclpy's own handlers shut the context down from another thread while Python raises
    ``KeyboardInterrupt`` wherever the main thread happens to be. A callback that publishes
    meanwhile fails with ``RCLError: ... publisher's context is invalid``; one inside rclpy's
    C++ fails with ``RuntimeError: Unable to convert call argument '0' to Python object`` (the
    bridge, stopped mid-stream by the BO-graph test in CI). Either way the node exits with a
    traceback and code 1 instead of closing; a node flooded with messages did so on 13 of 40
    SIGINTs here. With these handlers the running callback finishes, the loop ends and every
    ``close()`` runs. A second signal raises ``KeyboardInterrupt`` inside :meth:`interruptible`
    (the spin: a callback that does not return) and is only noted outside it, so that the
    drain and every ``close()`` (the recorder's bag summary) complete. Use with
    ``rclpy.init(..., signal_handler_options=SignalHandlerOptions.NO)``, around the whole run.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.received: list[int] = []
        self._previous: dict[int, object] = {}
        self._interruptible = False

    def __call__(self) -> bool:
        """Whether a stop was requested."""
        return bool(self.received)

    def _on_signal(self, signum: int, _frame) -> None:
        if self.received and self._interruptible:
            raise KeyboardInterrupt
        self.received.append(signum)

    @contextlib.contextmanager
    def interruptible(self) -> Iterator[None]:
        """Within: a repeated signal raises ``KeyboardInterrupt``."""
        self._interruptible = True
        try:
            yield
        finally:
            self._interruptible = False

    def __enter__(self) -> "StopOnSignals":
        for sig in self.SIGNALS:
            self._previous[sig] = signal.signal(sig, self._on_signal)
        return self

    def __exit__(self, *_exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def spin_until(executor: Executor, until: Callable[[], bool], settings: BackgroundSettings = BackgroundSettings(0.0, 0)) -> None:
    """Run ``executor``'s callbacks until ``until()`` or the context shuts down.

    ``settings`` of a node off the critical path (:class:`BackgroundSettings`) batch its
    wake-ups and nice the process; by default every message is handled as it arrives. Waits
    last at most ``STOP_POLL_PERIOD_S``, so ``until()`` is seen that soon.
    """
    if settings.niceness:
        os.nice(settings.niceness)
    context = executor.context
    while context.ok() and not until():
        if settings.batch_period_s <= 0.0:
            executor.spin_once(timeout_sec=STOP_POLL_PERIOD_S)
            continue
        time.sleep(settings.batch_period_s)
        run_ready_callbacks(executor)


def wait_until(predicate: Callable[[], bool], timeout_s: float, stop: Callable[[], bool] = lambda: False,
               poll_s: float = 0.01) -> bool:
    """From a thread other than the executor's (a worker, a service's own executor): whether
    ``predicate()`` came true within ``timeout_s`` of wall time, polled every ``poll_s``;
    gives up early once ``stop()``. In a coroutine callback use
    :func:`~lingp_mpc_ros.nodes.lean_executor.poll_until` instead."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not stop():
        if predicate():
            return True
        time.sleep(poll_s)
    return predicate()


def run_ready_callbacks(executor: LeanExecutor, deadline_s: float = math.inf) -> None:
    """Run callbacks until a wait finds nothing ready (one wait takes one message per subscription)
    or ``time.monotonic()`` passes ``deadline_s``."""
    while time.monotonic() < deadline_s:
        try:
            if not executor.run_ready(timeout_sec=0.0):
                return
        except ExternalShutdownException:
            return  # SIGINT/SIGTERM shut the context down between two waits


def run_node(make_node: Callable[[], Node], args: Sequence[str] | None = None, threads: int = 1,
             drain_on_stop_s: float = 0.0) -> int:
    """Create a node, spin it until SIGINT/SIGTERM, then let it finish cleanly (:func:`run_nodes`)."""
    return run_nodes([make_node], args, threads, drain_on_stop_s)


def run_nodes(make_nodes: Sequence[Callable[[], Node]], args: Sequence[str] | None = None, threads: int = 1,
              drain_on_stop_s: float = 0.0) -> int:
    """Create nodes in one process, spin them until SIGINT/SIGTERM, then let them finish cleanly.

    Nodes that hold resources define ``close()``; it runs on every exit path so that,
    e.g., the recorder always writes its MCAP summary. The nodes are spun by one
    :class:`~lingp_mpc_ros.nodes.lean_executor.LeanExecutor`; ``threads > 1`` spins rclpy's
    multi-threaded executor instead (for services that wait on background work); a node with
    ``background`` settings (:func:`background_settings`, alone in its process) is spun with
    them. Every node gets the ``cpus`` parameter (:func:`pin_process`). Signals stop the spin
    between two callbacks (:class:`StopOnSignals`).

    ``drain_on_stop_s`` > 0 (the recorder): after the signal the nodes first handle what has
    already been delivered to them, for up to that long, so a recorder that runs behind the
    stream still stores everything it was sent.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init(args=list(sys.argv if args is None else args), signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Node] = []
    code = 0
    with StopOnSignals() as stop:
        try:
            for make_node in make_nodes:
                nodes.append(make_node())
            pin_process(*nodes)
            executor = MultiThreadedExecutor(num_threads=threads) if threads > 1 else LeanExecutor()
            for node in nodes:
                executor.add_node(node)
            background = [n.background for n in nodes if getattr(n, "background", None) is not None]
            if background and len(nodes) > 1:
                raise LingpError("a node with background settings (callback_batch_period_s, niceness) must run alone in its process")
            with stop.interruptible():
                spin_until(executor, stop, *background)
            if drain_on_stop_s > 0.0:
                run_ready_callbacks(executor, time.monotonic() + drain_on_stop_s)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except LingpError as exc:
            print(f"{os.path.basename(sys.argv[0]) or 'node'}: error: {exc}", file=sys.stderr)
            code = 2
        finally:
            for node in reversed(nodes):
                close = getattr(node, "close", None)
                if close is not None:
                    close()
                node.destroy_node()
            rclpy.try_shutdown()
    return code
