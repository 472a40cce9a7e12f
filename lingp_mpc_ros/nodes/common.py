"""What every node of this package shares: start-up, the run loop, shutdown, message-type lookup, QoS.

One concurrency model for every node: a process's nodes are spun by one rclpy
``EventsExecutor`` (:func:`make_executor`) on the main thread, so their callbacks never run
concurrently and need no locks among themselves. Work that must wait for data while the data
callbacks go on (a GP fit, a BO episode flown through the graph, a service client waiting for
its answer) runs on a thread of its own: a service callback that blocks is served by a helper
node with its own executor thread (:class:`ServiceThread`); a long job is a worker thread that
waits with :func:`wait_until`. Nothing runs on rclpy's multi-threaded executor.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import inspect
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Iterator, Mapping, Optional, Sequence

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from lingp_mpc_ros.errors import LingpError, ParameterError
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


#: Wall time (s) a repeated signal gives the running callback before it is interrupted.
STUCK_CALLBACK_GRACE_S = 2.0


class StopOnSignals:
    """SIGINT and SIGTERM as a request to stop that the spin loop polls; a context manager.

    rclpy's own handlers shut the context down from another thread while Python raises
    ``KeyboardInterrupt`` wherever the main thread happens to be. A callback that publishes
    meanwhile fails with ``RCLError: ... publisher's context is invalid``; one inside rclpy's
    C++ fails with ``RuntimeError: Unable to convert call argument '0' to Python object`` (the
    bridge, stopped mid-stream by the BO-graph test in CI). Either way the node exits with a
    traceback and code 1 instead of closing; a node flooded with messages did so on 13 of 40
    SIGINTs here. With these handlers the running callback finishes, the loop ends and every
    ``close()`` runs.

    A repeated signal (a Ctrl-C in the terminal of ``ros2 launch``, which then sends its own
    SIGINT) is only noted as well: a ``KeyboardInterrupt`` raised at once lands wherever the
    main thread is, often in rclpy's Python called from the EventsExecutor's C++, which cannot
    pass it on and aborts the process (exit -6, ``terminate called after throwing an instance
    of 'pybind11::error_already_set'``: the linearizer and a controller, on 2 of 7 processes
    of a graph stopped with two SIGINTs 20 ms apart). Only when the spin is still inside
    :meth:`interruptible` ``STUCK_CALLBACK_GRACE_S`` after a repeated signal (a callback that
    does not return) is ``KeyboardInterrupt`` raised there. The drain and every ``close()``
    (the recorder's bag summary) are never interrupted. Use with ``rclpy.init(...,
    signal_handler_options=SignalHandlerOptions.NO)``, around the whole run.

    ``then_ignore``: a process that exits after the block ignores the signals from then on
    instead of restoring the previous handlers. Python's teardown resets a Python handler
    to the default action, so launch's SIGINT arriving while DDS shuts down (a second one
    after the terminal's) killed the sim_bridge by the signal (exit -2, no traceback).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, then_ignore: bool = False) -> None:
        self.received: list[int] = []
        self._previous: dict[int, object] = {}
        self._then_ignore = then_ignore
        self._interruptible = False
        self._interrupt = False
        self._watchdog: Optional[threading.Timer] = None

    def __call__(self) -> bool:
        """Whether a stop was requested."""
        return bool(self.received)

    def _on_signal(self, signum: int, _frame) -> None:
        if self._interrupt and self._interruptible:
            self._interrupt = False
            raise KeyboardInterrupt
        self.received.append(signum)
        if len(self.received) > 1 and self._interruptible and self._watchdog is None:
            self._watchdog = threading.Timer(STUCK_CALLBACK_GRACE_S, self._interrupt_stuck_spin)
            self._watchdog.daemon = True
            self._watchdog.start()

    def _interrupt_stuck_spin(self) -> None:
        if self._interruptible:
            self._interrupt = True
            # A real signal (not _thread.interrupt_main) also wakes a main thread blocked in a system call.
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    @contextlib.contextmanager
    def interruptible(self) -> Iterator[None]:
        """Within: a callback still running ``STUCK_CALLBACK_GRACE_S`` after a repeated signal gets ``KeyboardInterrupt``."""
        self._interruptible = True
        try:
            yield
        finally:
            self._interruptible = False
            if self._watchdog is not None:
                self._watchdog.cancel()

    def __enter__(self) -> "StopOnSignals":
        for sig in self.SIGNALS:
            self._previous[sig] = signal.signal(sig, self._on_signal)
        return self

    def __exit__(self, *_exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, signal.SIG_IGN if self._then_ignore else handler)


def make_executor(context: Optional[Context] = None) -> Executor:
    """The executor of a process's nodes: rclpy's C++ ``EventsExecutor``.

    It dispatches each DDS event as it arrives instead of rebuilding a wait set per callback
    (bench/bench_executor.py: ~2.7x less CPU per message than rclpy's SingleThreadedExecutor).
    Spin it only through :func:`spin_for` (bounded slices): in rclpy 7.1.6 its ``spin()`` never
    releases the GIL, so no other thread runs and no Python signal handler is called, and a
    process that spins it that way neither answers nor stops. It supports no guard conditions
    and no coroutine (``async def``) service callbacks; this package uses neither. A callback
    that takes the message info must be wrapped in :class:`WithMessageInfo`.
    """
    return EventsExecutor(context=context)


class WithMessageInfo:
    """A subscription callback ``fn(message, info)`` that both of rclpy's executors can call.

    rclpy decides from a callback's signature whether it gets the message info; its
    SingleThreadedExecutor then calls ``callback(message, info)``, rclpy 7.1.6's EventsExecutor
    ``callback((message, info))``, one tuple (a two-parameter function fails there with
    ``SystemError: null argument to internal routine``). This wrapper declares the two
    parameters and takes either call.
    """

    __signature__ = inspect.Signature([inspect.Parameter("message", inspect.Parameter.POSITIONAL_ONLY),
                                       inspect.Parameter("info", inspect.Parameter.POSITIONAL_ONLY)])

    def __init__(self, fn: Callable[[object, dict], None]) -> None:
        self._fn = fn

    def __call__(self, *args) -> None:
        message, info = args[0] if len(args) == 1 else args
        self._fn(message, info)


def spin_for(executor: Executor, timeout_s: float) -> None:
    """Run the callbacks that are ready or become ready for ``timeout_s`` (s of wall time, > 0),
    then return. Raises ``ExternalShutdownException`` when the context was shut down.

    The EventsExecutor's own timeout only ends a wait for an event: while events keep coming
    it goes on, and the lockstep's nodes in one process keep each other busy forever (a
    ``node_container`` ignored SIGINT that way). A timer thread completes the future it spins
    on at the deadline, which stops it between two callbacks.
    """
    deadline = Future()
    timer = threading.Timer(timeout_s, deadline.set_result, args=(None,))
    timer.start()
    try:
        executor.spin_until_future_complete(deadline, timeout_sec=timeout_s)
    finally:
        timer.cancel()


def spin_until(executor: Executor, until: Callable[[], bool], settings: BackgroundSettings = BackgroundSettings(0.0, 0)) -> None:
    """Run ``executor``'s callbacks until ``until()`` or the context shuts down.

    ``settings`` of a node off the critical path (:class:`BackgroundSettings`) batch its
    wake-ups and nice the process; by default every message is handled as it arrives. Slices
    last at most ``STOP_POLL_PERIOD_S``, so ``until()`` is seen that soon. A batched node sleeps
    ``batch_period_s``, then handles what arrived, and what arrives, for as long again.
    """
    if settings.niceness:
        os.nice(settings.niceness)
    context = executor.context
    while context.ok() and not until():
        if settings.batch_period_s <= 0.0:
            spin_for(executor, STOP_POLL_PERIOD_S)
            continue
        time.sleep(settings.batch_period_s)
        spin_for(executor, settings.batch_period_s)


def wait_until(predicate: Callable[[], bool], timeout_s: float, stop: Callable[[], bool] = lambda: False,
               poll_s: float = 0.01) -> bool:
    """From a thread other than the executor's (a worker, a :class:`ServiceThread` callback):
    whether ``predicate()`` came true within ``timeout_s`` of wall time, polled every ``poll_s``;
    gives up early once ``stop()``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not stop():
        if predicate():
            return True
        time.sleep(poll_s)
    return predicate()


class ServiceThread:
    """Services whose callbacks block, on a helper node spun by an executor thread of its own.

    E.g. ``/gp/refit`` (a fit of seconds) or ``/bo/run_episode`` (an episode flown through the
    graph): the callback waits with :func:`wait_until` for what the owner's data callbacks
    collect on the main thread, which go on meanwhile. Shared state between the two threads
    needs a lock. Create the services on :attr:`node`, then :meth:`start`; :meth:`close` in the
    owner's ``close()``.
    """

    def __init__(self, owner: Node, suffix: str) -> None:
        # Its own name wins over the process's: ros2 launch's Node(name=...) passes a global
        # `-r __node:=<name>`, which would give this node its owner's name (two nodes of one name:
        # "Publisher already registered for node name"). A node's own arguments take precedence
        # over the global ones, which still apply otherwise (topic and service remaps).
        name = f"{owner.get_name()}_{suffix}"
        self.node = rclpy.create_node(name, namespace=owner.get_namespace(), context=owner.context,
                                      cli_args=["--ros-args", "-r", f"__node:={name}"])
        self._executor = make_executor(owner.context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True, name=f"{owner.get_name()}-{suffix}")

    def start(self) -> None:
        self._thread.start()

    def stopping(self) -> bool:
        """Whether :meth:`close` was called (a waiting callback gives up)."""
        return self._stop.is_set()

    def _spin(self) -> None:
        try:
            while not self._stop.is_set() and self.node.context.ok():
                spin_for(self._executor, STOP_POLL_PERIOD_S)
        except ExternalShutdownException:
            pass

    def close(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=timeout_s)
        self.node.destroy_node()


def drain(executor: Executor, nodes: Sequence[Node], deadline_s: float) -> None:
    """Handle what has already been delivered to ``nodes``, until a slice handles nothing or
    ``time.monotonic()`` passes ``deadline_s``. Progress is what the nodes count in their
    ``messages_handled`` (nodes without it are given one slice)."""
    def handled() -> int:
        return sum(getattr(node, "messages_handled", 0) for node in nodes)

    while time.monotonic() < deadline_s:
        before = handled()
        try:
            spin_for(executor, DRAIN_SLICE_S)
        except ExternalShutdownException:
            return  # the context was shut down meanwhile
        if handled() == before:
            return


#: Wall time of one slice of :func:`drain` (s): what arrives later than this after the last
#: message counts as new traffic, not as the backlog.
DRAIN_SLICE_S = 0.05


def run_node(make_node: Callable[[], Node], args: Sequence[str] | None = None, drain_on_stop_s: float = 0.0) -> int:
    """Create a node, spin it until SIGINT/SIGTERM (or it finishes), then close it (:func:`run_nodes`)."""
    return run_nodes([make_node], args, drain_on_stop_s)


#: Exit code of a node with a job (``exit_code``) that a signal stopped before it finished.
INTERRUPTED_EXIT_CODE = 130


def close_nodes(nodes: Sequence[Node]) -> None:
    """Close (a node's own ``close()``, e.g. the recorder's bag) and destroy ``nodes``, last first."""
    for node in reversed(nodes):
        close = getattr(node, "close", None)
        if close is not None:
            close()
        node.destroy_node()


def run_nodes(make_nodes: Sequence[Callable[[], Node]], args: Sequence[str] | None = None,
              drain_on_stop_s: float = 0.0) -> int:
    """Create nodes in one process, spin them until SIGINT/SIGTERM, then let them finish cleanly.

    The one run loop of every executable. The nodes are spun by one :func:`make_executor` on
    this thread (see the module docstring for the concurrency model). Nodes that hold resources
    define ``close()``; it runs on every exit path so that, e.g., the recorder always writes its
    MCAP summary. A node with a job to finish (the mission) has an ``exit_code`` attribute,
    None while it runs: the loop ends when it is set and returns it (130 when a signal came
    first). A node with ``background`` settings (:func:`background_settings`, alone in its
    process) is spun with them. Every node gets the ``cpus`` parameter (:func:`pin_process`).
    Signals stop the spin between two callbacks (:class:`StopOnSignals`); once the nodes are
    closed the process ignores them (it exits next). The first node logs ``ready: spinning
    <its nodes>`` when the spin starts.

    ``drain_on_stop_s`` > 0 (the recorder): after the signal the nodes first handle what has
    already been delivered to them (:func:`drain`), for up to that long, so a recorder that
    runs behind the stream still stores everything it was sent.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init(args=list(sys.argv if args is None else args), signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Node] = []
    code = 0

    def finished() -> Optional[int]:
        codes = [n.exit_code for n in nodes if getattr(n, "exit_code", None) is not None]
        return codes[0] if codes else None

    with StopOnSignals(then_ignore=True) as stop:
        try:
            for make_node in make_nodes:
                nodes.append(make_node())
            pin_process(*nodes)
            executor = make_executor()
            for node in nodes:
                executor.add_node(node)
            background = [n.background for n in nodes if getattr(n, "background", None) is not None]
            if background and len(nodes) > 1:
                raise LingpError("a node with background settings (callback_batch_period_s, niceness) must run alone in its process")
            nodes[0].get_logger().info(f"ready: spinning {', '.join(n.get_fully_qualified_name() for n in nodes)}")
            with stop.interruptible():
                spin_until(executor, lambda: stop() or finished() is not None, *background)
            if drain_on_stop_s > 0.0:
                drain(executor, nodes, time.monotonic() + drain_on_stop_s)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except LingpError as exc:
            print(f"{os.path.basename(sys.argv[0]) or 'node'}: error: {exc}", file=sys.stderr)
            code = 2
        finally:
            close_nodes(nodes)
            rclpy.try_shutdown()
    if code == 0 and any(hasattr(n, "exit_code") for n in nodes):
        code = finished() if finished() is not None else INTERRUPTED_EXIT_CODE
    return code


def vehicle_types_parameter(node_name: str, drones: Sequence[str], vehicles: Sequence[str]) -> dict[str, str]:
    """Drone -> vehicle type from a node's ``vehicles`` parameter: one type name of
    params/vehicles.yaml per entry of ``drones``, in the same order; ``[""]`` = untyped (``"*"``)."""
    from lingp_mpc_ros.vehicles import load_vehicles

    types = [str(v) for v in vehicles if v]
    if not types:
        return {}
    if len(types) != len(drones):
        raise ParameterError(f"{node_name}: parameter vehicles={types!r}: expected one type per drone of "
                             f"drones={list(drones)!r} ([''] = untyped)")
    registry = load_vehicles()
    for t in types:
        registry.vehicle(t)  # UnknownVehicleError naming the type and the registry file
    return dict(zip(drones, types))
