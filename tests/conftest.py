"""Shared pytest fixtures: the node harness and the real-data location."""

from __future__ import annotations

import contextlib
import fcntl
import io
import os
import shutil
from pathlib import Path
from typing import Callable, Optional

import pytest

from lingp_mpc_ros.cli import main

# Test processes and their children never discover beyond this host.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

REPO_ROOT = Path(__file__).resolve().parent.parent
# The project's shared data sit next to the checkout; a git worktree elsewhere names them with LINGP_REAL_DATA.
REAL_DATA = Path(os.environ.get("LINGP_REAL_DATA", REPO_ROOT.parent / "shared" / "data" / "real"))


def pytest_collection_modifyitems(items) -> None:
    # `node` marks every test that starts ROS 2 processes, so `pytest -m "not node"` is the fast
    # loop: all that use the ros_graph fixture, every test of a module that starts a graph
    # itself (it imports the harness's RosGraph, e.g. for a module-scoped flight), and the
    # modules that start processes otherwise (their own `pytestmark = pytest.mark.node`).
    from tests.harness import RosGraph

    for item in items:
        module = getattr(item, "module", None)
        if "ros_graph" in getattr(item, "fixturenames", ()) or getattr(module, "RosGraph", None) is RosGraph:
            item.add_marker(pytest.mark.node)


def _run_wide_path(tmp_path_factory, name: str) -> Optional[Path]:
    """A path every xdist worker of this run sees (None outside xdist: the run is one process)."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return None
    return tmp_path_factory.getbasetemp().parent / name  # basetemp is <run>/gwN under xdist


@contextlib.contextmanager
def _exclusive(lock_path: Optional[Path]):
    """Hold an exclusive flock on ``lock_path`` (no-op for None); released when the block ends."""
    if lock_path is None:
        yield
        return
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def _built_once(tmp_path_factory, name: str, build: Callable[[Path], None]) -> Path:
    """``build(dir)`` once per test run: under xdist (setup.cfg runs the suite in several workers)
    the first worker that asks builds it and the others wait for it and reuse it."""
    shared = _run_wide_path(tmp_path_factory, name)
    if shared is None:
        root = tmp_path_factory.mktemp(name)
        build(root)
        return root
    with _exclusive(shared.with_suffix(".lock")):
        if not (shared / ".built").exists():
            shutil.rmtree(shared, ignore_errors=True)
            shared.mkdir()
            build(shared)
            (shared / ".built").touch()
    return shared


@pytest.fixture(scope="module", autouse=True)
def _one_graph_at_a_time(request, tmp_path_factory):
    # The node tests were written for a machine that runs one graph at a time: under xdist, a
    # module that starts processes waits until no other worker runs such a module (the other
    # worker goes on with the in-process tests meanwhile).
    module = request.module
    starts_graphs = any(item.get_closest_marker("node") for item in request.session.items
                        if getattr(item, "module", None) is module)
    lock = _run_wide_path(tmp_path_factory, "node_graphs.lock") if starts_graphs else None
    with _exclusive(lock):
        yield


@pytest.fixture
def ros_graph(tmp_path):
    """Node processes plus an in-test probe node on a private DDS domain; all stopped at the end."""
    from tests.harness import RosGraph

    graph = RosGraph(log_dir=tmp_path)
    yield graph
    graph.close()


@pytest.fixture(scope="session")
def real_data_dir() -> Path:
    # The logs are part of the project's shared data; a missing copy is a broken setup, not a skip.
    assert REAL_DATA.is_dir(), f"real flight data expected at {REAL_DATA}"
    return REAL_DATA

def sim_yaml() -> dict:
    """params/sim.yaml's ``ros__parameters`` as the file states them (read with yaml, not through sim_bridge)."""
    import yaml

    with (REPO_ROOT / "params" / "sim.yaml").open(encoding="utf-8") as stream:
        return yaml.safe_load(stream)["/sim_bridge"]["ros__parameters"]


def vehicles_yaml() -> dict:
    """params/vehicles.yaml's ``ros__parameters`` as the file states them (read with yaml, not through the registry)."""
    import yaml

    with (REPO_ROOT / "params" / "vehicles.yaml").open(encoding="utf-8") as stream:
        return yaml.safe_load(stream)["/vehicles"]["ros__parameters"]


def run_cli(capsys, argv: list[str]) -> str:
    capsys.readouterr()
    code = main(argv)
    out = capsys.readouterr().out
    assert code == 0, out
    return out


@pytest.fixture(scope="session")
def collected(tmp_path_factory):
    """(collection dir, fitted model path, their stdout) for preset realistic, seed 0."""

    def build(root: Path) -> None:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            assert main(["collect", "--preset", "realistic", "--seed", "0", "--out", str(root)]) == 0
            assert main(["gp", "fit", "--data", str(root / "collect.mcap"), "--out", str(root / "model.npz")]) == 0
        (root / "stdout.txt").write_text(buf.getvalue(), encoding="utf-8")

    root = _built_once(tmp_path_factory, "collect", build)
    return root, root / "model.npz", (root / "stdout.txt").read_text(encoding="utf-8")


@pytest.fixture(scope="session")
def swaps(collected, tmp_path_factory):
    """Controller -> (stdout of ``lingp fly --json``, its --out dir) for linmpc and linmpc_lingp
    (realistic, dz 0.3, seed 0)."""
    _, model, _ = collected
    controllers = ("linmpc", "linmpc_lingp")

    def build(root: Path) -> None:
        for controller in controllers:
            d = root / controller
            argv = ["fly", "--controller", controller, "--dz", "0.3", "--preset", "realistic", "--seed", "0", "--json",
                    "--out", str(d)]
            if controller == "linmpc_lingp":
                argv += ["--gp", str(model)]
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                assert main(argv) == 0
            (d / "stdout.txt").write_text(buf.getvalue(), encoding="utf-8")

    root = _built_once(tmp_path_factory, "swaps", build)
    return {c: ((root / c / "stdout.txt").read_text(encoding="utf-8"), root / c) for c in controllers}
