"""Start a graph of node processes, watch them, and stop them all cleanly (no ``ros2 launch`` here).

Children get the caller's environment with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and
``OPENBLAS_NUM_THREADS=1`` unless the caller set them. They are stopped in reverse start order with SIGINT (what a
Ctrl-C in a terminal sends), then SIGTERM and SIGKILL for any that ignore it; on Ctrl-C of
the launcher itself the same happens, so the recorder always closes its bag.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

from lingp_mpc_ros.errors import LingpError

VENV_BIN = Path(sys.executable).parent


@dataclasses.dataclass
class Process:
    name: str
    popen: subprocess.Popen
    log_path: Path

    @property
    def running(self) -> bool:
        return self.popen.poll() is None


class Launcher:
    """Processes of one graph; a context manager that stops everything on exit.

    Parameters
    ----------
    log_dir
        One ``<name>.log`` per process (stdout and stderr).
    env
        Extra environment variables for every child (e.g. ``ROS_DOMAIN_ID``).
    """

    def __init__(self, log_dir: Path, env: dict[str, str] | None = None) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ)
        self.env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.env.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: see the Makefile
        self.env["PYTHONUNBUFFERED"] = "1"
        self.env.update(env or {})
        self.processes: list[Process] = []

    def start(self, name: str, exe: str, *args: str) -> Process:
        """Start ``exe`` (a console script of this package) as ``name``."""
        log_path = self.log_dir / f"{name}.log"
        log = log_path.open("wb")
        popen = subprocess.Popen([str(VENV_BIN / exe), *args], env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                 start_new_session=True)  # Ctrl-C reaches the launcher only; it stops the rest in order
        process = Process(name, popen, log_path)
        self.processes.append(process)
        return process

    def wait(self, process: Process, timeout_s: float, on_poll: Callable[[], None] | None = None) -> int:
        """Wait for ``process`` to exit; fail if another process dies first or time runs out.
        ``on_poll()`` runs at every poll (e.g. to follow a log)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if on_poll is not None:
                on_poll()
            code = process.popen.poll()
            if code is not None:
                return code
            for other in self.processes:
                if other is not process and other.popen.poll() is not None:
                    raise LingpError(f"{other.name} exited with code {other.popen.returncode} while waiting for "
                                     f"{process.name}; see {other.log_path}")
            time.sleep(0.05)
        raise LingpError(f"{process.name} did not finish within {timeout_s:.0f} s; see {process.log_path}")

    def stop_all(self, timeout_s: float = 10.0) -> None:
        """SIGINT every running process (last started first), then escalate."""
        for process in reversed(self.processes):
            if process.running:
                process.popen.send_signal(signal.SIGINT)
                try:
                    process.popen.wait(timeout=timeout_s)
                except subprocess.TimeoutExpired:
                    process.popen.terminate()
                    try:
                        process.popen.wait(timeout=timeout_s)
                    except subprocess.TimeoutExpired:
                        process.popen.kill()
                        process.popen.wait()

    def __enter__(self) -> "Launcher":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()


def ros_args(params_files: Sequence[str] = (), params: dict[str, object] | None = None, namespace: str = "") -> list[str]:
    """``--ros-args`` for a node: parameter files, single parameters, a namespace."""
    out = ["--ros-args"]
    for f in params_files:
        out += ["--params-file", str(f)]
    for name, value in (params or {}).items():
        out += ["-p", f"{name}:={_ros_value(value)}"]
    if namespace:
        out += ["-r", f"__ns:={namespace}"]
    return out


def container_args(nodes: Sequence[tuple[str, list[str]]]) -> list[str]:
    """Arguments of ``node_container`` for (node kind, its ``ros_args``) pairs."""
    from lingp_mpc_ros.nodes.container import SEPARATOR

    out: list[str] = []
    for kind, args in nodes:
        out += ([SEPARATOR] if out else []) + [kind, *args]
    return out


def _ros_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(f"'{v}'" if isinstance(v, str) else str(v) for v in value) + "]"
    if value == "":
        return "''"  # `-p name:=` alone does not parse
    return str(value)


#: A layout entry standing for every drone's controller (the graph's ``controller_<drone>`` roles).
CONTROLLERS_GROUP = "controllers"

#: Nodes of the lockstep that may share a process (params/layout.yaml); the rest run alone.
LOCKSTEP_ROLES = ("sim_bridge", "linearizer", CONTROLLERS_GROUP)


def _members(roles: Sequence[str], graph_roles: Sequence[str]) -> list[str]:
    """The graph's roles a container's entries name (``controllers``: every controller role, in graph order)."""
    from lingp_mpc_ros.graph import is_controller_role

    out: list[str] = []
    for role in roles:
        out += [r for r in graph_roles if is_controller_role(r)] if role == CONTROLLERS_GROUP else [role]
    return out


def process_layout(path: Path | None = None) -> dict[str, tuple[str, ...]]:
    """Container name -> the roles (:data:`LOCKSTEP_ROLES`) it hosts, from params/layout.yaml."""
    from lingp_mpc_ros.params import load_yaml, params_dir

    path = path or params_dir() / "layout.yaml"
    containers = load_yaml(path).get("containers") or {}
    if not isinstance(containers, dict):
        raise LingpError(f"{path}: containers={containers!r}: expected a mapping of name -> list of roles")
    layout: dict[str, tuple[str, ...]] = {}
    seen: dict[str, str] = {}
    for name, roles in containers.items():
        if not isinstance(roles, list) or not roles:
            raise LingpError(f"{path}: containers.{name}={roles!r}: expected a non-empty list of roles from {LOCKSTEP_ROLES}")
        for role in roles:
            if role not in LOCKSTEP_ROLES:
                raise LingpError(f"{path}: containers.{name}: role {role!r}: expected one of {LOCKSTEP_ROLES}")
            if role in seen:
                raise LingpError(f"{path}: containers.{name}: role {role!r} is already in container {seen[role]!r}")
            seen[role] = name
        layout[str(name)] = tuple(roles)
    return layout


def group_into_processes(nodes: dict[str, tuple[str, list[str]]],
                         layout: dict[str, tuple[str, ...]]) -> dict[str, tuple[str, list[str]]]:
    """Role -> (executable, its arguments) -> process name -> (executable, arguments).

    The roles of a container of ``layout`` become one ``node_container`` process named after
    the container, in the place of its first role; every other role is a process of its own,
    named after the role.
    """
    from lingp_mpc_ros.nodes.container import NODE_KINDS

    for name, roles in layout.items():
        missing = [r for r in roles if r != CONTROLLERS_GROUP and r not in nodes]
        if missing:
            raise LingpError(f"container {name!r} hosts {missing}, which this graph does not start (it starts {list(nodes)})")
    hosted = {name: _members(roles, list(nodes)) for name, roles in layout.items()}
    container_of = {role: name for name, roles in hosted.items() for role in roles}
    processes: dict[str, tuple[str, list[str]]] = {}
    for role, (exe, args) in nodes.items():
        name = container_of.get(role)
        if name is None:
            processes[role] = (exe, args)
        elif name not in processes:
            members = [nodes[r] for r in hosted[name]]
            unknown = [e for e, _ in members if e not in NODE_KINDS]
            if unknown:
                raise LingpError(f"container {name!r}: executables {unknown} cannot share a process; expected {sorted(NODE_KINDS)}")
            processes[name] = ("node_container", container_args(members))
    return processes


def process_of(role: str, layout: dict[str, tuple[str, ...]]) -> str:
    """Name of the process that runs ``role`` (see :func:`group_into_processes`)."""
    return next((name for name, roles in layout.items() if role in _members(roles, [role])), role)
