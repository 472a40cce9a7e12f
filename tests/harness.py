"""Node-level test harness: start node processes on a private DDS domain, wait for what
they publish (timeouts, never fixed sleeps), stop them with SIGINT, clean stale shm files.

Usage in a test::

    def test_something(ros_graph):
        rec = ros_graph.start("recorder", "-p", f"output:={tmp_path}/a.mcap")
        msgs = ros_graph.probe.collect("/chatter", String, count=5, timeout_s=10)
        rec.stop()

Every process gets the same ``ROS_DOMAIN_ID`` (unique per test) and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, so tests cannot see each other or the network.
Domains come from ``LINGP_TEST_DOMAINS`` ("lo-hi", default 1-100) and are claimed with a lock
file that no other live test process on this host holds (:func:`next_domain_id`): two test runs
on one host never share a domain.
"""

from __future__ import annotations

import fcntl
import itertools
import os
import tempfile
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

VENV_BIN = Path(sys.executable).parent
_domain_counter = itertools.count()

#: Environment variable with the domain ids the tests may use, "lo-hi" (inclusive).
DOMAINS_ENV = "LINGP_TEST_DOMAINS"
DEFAULT_DOMAINS = "1-100"
#: One lock file per domain id; a process holds the locks of the domains it uses (flock: the
#: kernel drops them when the process dies, so a crashed run frees its domains).
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / "lingp_mpc_ros_test_domains"
_held_domains: dict[int, object] = {}
#: How long a condition wait (a topic, a subscriber, the first messages of a node) waits before the
#: test fails [s]. A limit for failing, never a duration: a passing test waits only as long as the
#: condition takes. With five other jobs on this 2-core machine (load 14), a node took more than
#: 30 s from its start to its first message.
PATIENCE_S = 120.0


def domain_range() -> range:
    """The domain ids of ``LINGP_TEST_DOMAINS`` (ROS 2 allows 0-101 on Linux)."""
    text = os.environ.get(DOMAINS_ENV, DEFAULT_DOMAINS)
    try:
        lo, hi = (int(v) for v in text.split("-"))
    except ValueError:
        raise ValueError(f"{DOMAINS_ENV}={text!r}: expected 'lo-hi', e.g. '1-100'") from None
    if not 0 <= lo <= hi <= 101:
        raise ValueError(f"{DOMAINS_ENV}={text!r}: expected 0 <= lo <= hi <= 101 (ROS 2 domain ids)")
    return range(lo, hi + 1)


def next_domain_id() -> int:
    """A domain id of :func:`domain_range` that no live test process holds, now held by this one
    until :func:`release_domain_id`; consecutive calls start their search at different ids, so
    a test does not inherit the domain the one before it used."""
    domains = domain_range()
    DOMAIN_LOCK_DIR.mkdir(exist_ok=True)
    start = os.getpid() * 7 + next(_domain_counter)
    for k in range(len(domains)):
        domain = domains[(start + k) % len(domains)]
        if domain in _held_domains:
            continue
        lock = (DOMAIN_LOCK_DIR / f"{domain}.lock").open("w")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()  # another live run is on it
            continue
        _held_domains[domain] = lock
        return domain
    raise RuntimeError(f"every domain of {DOMAINS_ENV}={os.environ.get(DOMAINS_ENV, DEFAULT_DOMAINS)!r} is held by "
                       "live test processes; widen the range or wait")


def release_domain_id(domain: int) -> None:
    """Let other test processes use ``domain`` again."""
    lock = _held_domains.pop(domain, None)
    if lock is not None:
        lock.close()


def ros_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the Makefile and the launcher (small matrices)
    env["PYTHONUNBUFFERED"] = "1"
    return env


class NodeProcess:
    """One node (console script) running as a child process; output goes to a log file."""

    def __init__(self, command: Sequence[str], env: dict[str, str], log_dir: Path) -> None:
        self.exe = Path(command[0]).name
        self.log_path = log_dir / f"{self.exe}-{time.monotonic_ns()}.log"
        self._log = self.log_path.open("wb")
        self.popen = subprocess.Popen(list(command), env=env, stdout=self._log, stderr=subprocess.STDOUT)

    @property
    def running(self) -> bool:
        return self.popen.poll() is None

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 10.0) -> int:
        """Send ``sig`` and wait for the exit code; escalate to SIGKILL after ``timeout_s``."""
        if self.running:
            self.popen.send_signal(sig)
            try:
                self.popen.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
                self._log.close()
                raise AssertionError(f"{self.exe} ignored signal {sig} for {timeout_s} s:\n{self.output()}")
        self._log.close()
        return self.popen.returncode

    def kill(self) -> None:
        self.popen.kill()
        self.popen.wait()
        self._log.close()


def wait_until(predicate: Callable[[], bool], timeout_s: float, what: str, poll_s: float = 0.01) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


class Probe:
    """An rclpy node inside the test process, on the test's domain, to publish and listen."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("test_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return
            self.executor.spin_once(timeout_sec=0.01)
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")

    def spin_for(self, duration_s: float) -> None:
        """Process callbacks for a while (for sampling a rate, not for synchronisation)."""
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def topic_types(self) -> dict[str, list[str]]:
        return dict(self.node.get_topic_names_and_types())

    def wait_for_topic(self, topic: str, timeout_s: float = PATIENCE_S) -> list[str]:
        self.spin_until(lambda: topic in self.topic_types(), timeout_s, f"topic {topic} to appear")
        return self.topic_types()[topic]

    def collect(self, topic: str, msg_type: type, count: int, timeout_s: float = PATIENCE_S, qos=None) -> list:
        """Subscribe to ``topic`` and return the first ``count`` messages."""
        from rclpy.qos import QoSProfile

        received: list = []
        sub = self.node.create_subscription(msg_type, topic, received.append, qos or QoSProfile(depth=1000))
        try:
            self.spin_until(lambda: len(received) >= count, timeout_s, f"{count} messages on {topic} (got {len(received)})")
        finally:
            self.node.destroy_subscription(sub)
        return received

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def _shm_files_in_use() -> set[str]:
    in_use: set[str] = set()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            for line in (proc / "maps").read_text().splitlines():
                if "/dev/shm/" in line:
                    in_use.add(line.split()[-1])
            for fd in (proc / "fd").iterdir():
                target = os.readlink(fd)
                if target.startswith("/dev/shm/"):
                    in_use.add(target)
        except (OSError, PermissionError):
            continue
    return in_use


def clean_stale_shm(since_s: float) -> list[str]:
    """Delete Fast DDS shared-memory files created after ``since_s`` (epoch seconds) that no
    live process maps or holds open: what a killed node leaves behind."""
    shm = Path("/dev/shm")
    if not shm.is_dir():
        return []
    in_use = _shm_files_in_use()
    removed = []
    for path in shm.glob("fastrtps_*"):
        try:
            if path.stat().st_mtime >= since_s - 1.0 and str(path) not in in_use:
                path.unlink()
                removed.append(path.name)
        except FileNotFoundError:
            continue
    return removed


class RosGraph:
    """The processes and the probe of one test; see the ``ros_graph`` fixture."""

    def __init__(self, log_dir: Path) -> None:
        self.domain_id = next_domain_id()
        self.env = ros_env(self.domain_id)
        self.log_dir = log_dir
        self.started_s = time.time()
        self.processes: list[NodeProcess] = []
        self._probe: Probe | None = None

    @property
    def probe(self) -> Probe:
        if self._probe is None:
            self._probe = Probe(self.domain_id)
        return self._probe

    def start(self, exe: str, *args: str) -> NodeProcess:
        """Start one of the package's executables (``recorder``, ``sim_bridge``, ...)."""
        return self.start_command([str(VENV_BIN / exe), *args])

    def start_script(self, script: str | Path, *args: str) -> NodeProcess:
        """Start a Python script (e.g. a test talker) with the venv's interpreter."""
        return self.start_command([sys.executable, str(script), *args])

    def start_command(self, command: Sequence[str]) -> NodeProcess:
        process = NodeProcess(command, self.env, self.log_dir)
        self.processes.append(process)
        return process

    def run(self, exe: str, *args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
        """Run a command of the package to completion on the test's domain."""
        return subprocess.run([str(VENV_BIN / exe), *args], env=self.env, capture_output=True, text=True, timeout=timeout_s)

    def close(self) -> None:
        for process in self.processes:
            try:
                process.stop()  # also closes the log of a process that has already exited
            except AssertionError:
                pass
        if self._probe is not None:
            self._probe.close()
        clean_stale_shm(self.started_s)
        release_domain_id(self.domain_id)
